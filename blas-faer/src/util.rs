//! Argument reading, error recording, panic containment and workspace
//! plumbing shared by every exported routine.

use core::ffi::{c_char, c_int};
use core::mem::MaybeUninit;
use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};

use crate::Error;

/// The real scalar types the routines are generic over (`f64` for the `d…_`
/// symbols, `f32` for the `s…_` symbols).
pub(crate) trait Real:
    faer::traits::RealField
    + Copy
    + PartialOrd
    + core::ops::Add<Output = Self>
    + core::ops::Sub<Output = Self>
    + core::ops::Mul<Output = Self>
    + core::ops::Div<Output = Self>
    + core::ops::Neg<Output = Self>
    + 'static
{
    const ZERO: Self;
    const ONE: Self;
    const NAN: Self;
    /// Smallest positive normal number (LAPACK's `sfmin` up to a factor).
    const MIN_POSITIVE: Self;
    fn abs(self) -> Self;
    /// A workspace size as LAPACK reports it in `work[0]`: rounded up so that
    /// converting the value back to an integer never gives less than `n`.
    fn from_work_size(n: usize) -> Self;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAN: Self = f64::NAN;
    const MIN_POSITIVE: Self = f64::MIN_POSITIVE;
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    fn from_work_size(n: usize) -> Self {
        // every i32 is exact in f64
        n.min(i32::MAX as usize) as f64
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const NAN: Self = f32::NAN;
    const MIN_POSITIVE: Self = f32::MIN_POSITIVE;
    #[inline]
    fn abs(self) -> Self {
        f32::abs(self)
    }
    fn from_work_size(n: usize) -> Self {
        // like LAPACK's SROUNDUP_LWORK: never round below n
        let n = n.min(1 << 30);
        let mut x = n as f32;
        if (x as usize) < n {
            x = f32::from_bits(x.to_bits() + 1);
        }
        x
    }
}

/// Calls per exported symbol, in the order of
/// [`crate::EXPORTED_SYMBOLS`].
static CALLS: [AtomicU64; 22] = [const { AtomicU64::new(0) }; 22];

/// Counts one call of the exported symbol with index `i`.
#[inline]
pub(crate) fn count(i: usize) {
    CALLS[i].fetch_add(1, Ordering::Relaxed);
}

/// Calls so far of the exported symbol with index `i` (all threads).
pub(crate) fn calls(i: usize) -> u64 {
    CALLS[i].load(Ordering::Relaxed)
}

thread_local! {
    static LAST_ERROR: Cell<Option<Error>> = const { Cell::new(None) };
}

/// Records the most recent failure of this thread (read by
/// [`crate::take_last_error`]).
pub(crate) fn record(e: Error) {
    LAST_ERROR.with(|c| c.set(Some(e)));
}

/// Takes the most recent failure of this thread.
pub(crate) fn take() -> Option<Error> {
    LAST_ERROR.with(|c| c.take())
}

/// Result of argument checking: `Err(i)` names the 1-based position of the
/// first bad argument (LAPACK's `info = -i`).
pub(crate) type ArgResult<T> = Result<T, i32>;

/// Reads a character option (case-insensitive, like LAPACK's `LSAME`).
///
/// # Safety
/// `p` is null or points to a readable `c_char`.
#[inline]
pub(crate) unsafe fn opt(p: *const c_char, pos: i32) -> ArgResult<u8> {
    if p.is_null() {
        return Err(pos);
    }
    // SAFETY: non-null, readable by the caller's contract
    Ok((unsafe { *p } as u8).to_ascii_uppercase())
}

/// Reads a scalar argument passed by reference (Fortran convention).
///
/// # Safety
/// `p` is null or points to a readable `T`.
#[inline]
pub(crate) unsafe fn val<T: Copy>(p: *const T, pos: i32) -> ArgResult<T> {
    if p.is_null() {
        return Err(pos);
    }
    // SAFETY: non-null, readable by the caller's contract
    Ok(unsafe { *p })
}

/// Reads an integer argument passed by reference.
///
/// # Safety
/// `p` is null or points to a readable `c_int`.
#[inline]
pub(crate) unsafe fn int(p: *const c_int, pos: i32) -> ArgResult<i32> {
    // SAFETY: forwarded contract
    unsafe { val(p, pos) }
}

/// Checks that an array pointer that is about to be dereferenced is non-null.
#[inline]
pub(crate) fn nonnull<T>(p: *const T, pos: i32) -> ArgResult<()> {
    if p.is_null() {
        Err(pos)
    } else {
        Ok(())
    }
}

/// `max(1, n)` as LAPACK writes it in leading-dimension checks.
#[inline]
pub(crate) fn max1(n: i32) -> i32 {
    n.max(1)
}

/// Transposition option of a BLAS routine: `N` → false, `T`/`C` → true.
#[inline]
pub(crate) fn trans_flag(c: u8, pos: i32) -> ArgResult<bool> {
    match c {
        b'N' => Ok(false),
        b'T' | b'C' => Ok(true),
        _ => Err(pos),
    }
}

/// Triangle option: `U` → true (upper), `L` → false (lower).
#[inline]
pub(crate) fn uplo_flag(c: u8, pos: i32) -> ArgResult<bool> {
    match c {
        b'U' => Ok(true),
        b'L' => Ok(false),
        _ => Err(pos),
    }
}

/// Runs `f`, containing any panic so that it never unwinds across the C ABI.
/// Returns `None` (and records [`Error::Internal`]) if `f` panicked.
pub(crate) fn contained<R>(routine: &'static str, f: impl FnOnce() -> R) -> Option<R> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => Some(r),
        Err(_) => {
            record(Error::Internal { routine });
            None
        }
    }
}

/// Runs the body of a BLAS routine (which has no `info`) with panics
/// contained. A bad argument (`Err(i)`) is recorded for
/// [`crate::take_last_error`] and the outputs are left untouched, as OpenBLAS
/// does after its `xerbla` message.
pub(crate) fn blas_entry(routine: &'static str, body: impl FnOnce() -> ArgResult<()>) {
    if let Some(Err(position)) = contained(routine, body) {
        record(Error::BadArgument { routine, position });
    }
}

/// Writes a LAPACK `info` value (if the pointer is usable) and records
/// negative ones.
///
/// # Safety
/// `info` is null or points to a writable `c_int`.
pub(crate) unsafe fn set_info(routine: &'static str, info: *mut c_int, value: i32) {
    if value < 0 {
        record(if value == INFO_INTERNAL {
            Error::Internal { routine }
        } else {
            Error::BadArgument {
                routine,
                position: -value,
            }
        });
    }
    if !info.is_null() {
        // SAFETY: non-null, writable by the caller's contract
        unsafe { *info = value };
    }
}

/// `info` value returned when an internal panic was contained (a bug in this
/// crate or in faer): far outside the range of argument positions.
pub(crate) const INFO_INTERNAL: i32 = -1000;

/// Size of the on-stack buffer used for small faer scratch requirements.
const INLINE_SCRATCH: usize = 16 * 1024;

/// Number of `T` elements that hold `req` bytes whatever the alignment of the
/// buffer start.
pub(crate) fn req_in_elems<T>(req: StackReq) -> usize {
    req.unaligned_bytes_required()
        .div_ceil(core::mem::size_of::<T>())
}

/// Calls `f` with a `MemStack` satisfying `req`, taken from `spare` (the
/// unused part of a caller's LAPACK workspace) if large enough, else from an
/// on-stack buffer for small requests, else from the heap.
pub(crate) fn with_stack<R>(
    req: StackReq,
    spare: &mut [MaybeUninit<u8>],
    f: impl FnOnce(&mut MemStack) -> R,
) -> R {
    let need = req.unaligned_bytes_required();
    if spare.len() >= need {
        f(MemStack::new(spare))
    } else if need <= INLINE_SCRATCH {
        let mut buf = [MaybeUninit::<u8>::uninit(); INLINE_SCRATCH];
        f(MemStack::new(&mut buf))
    } else {
        let mut buf = MemBuffer::new(req);
        f(MemStack::new(&mut buf))
    }
}

/// Views `len` elements of a `T` array as raw bytes for a `MemStack`.
///
/// # Safety
/// `p` points to `len` writable elements that no other live reference covers.
pub(crate) unsafe fn as_bytes<'a, T>(p: *mut T, len: usize) -> &'a mut [MaybeUninit<u8>] {
    if len == 0 || p.is_null() {
        return &mut [];
    }
    // SAFETY: forwarded contract; u8 has alignment 1
    unsafe {
        core::slice::from_raw_parts_mut(p as *mut MaybeUninit<u8>, len * core::mem::size_of::<T>())
    }
}

/// Element offset of logical index `i` of a strided BLAS vector of length
/// `len` and increment `inc` (negative increments run backwards).
#[inline]
pub(crate) fn vec_offset(i: usize, len: usize, inc: i32) -> isize {
    if inc > 0 {
        (i as isize) * inc as isize
    } else {
        ((len - 1 - i) as isize) * (-(inc as isize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_sizes_never_round_down() {
        for n in [
            0usize,
            1,
            26,
            16_777_216,
            16_777_217,
            33_554_435,
            123_456_789,
        ] {
            assert!(<f32 as Real>::from_work_size(n) as usize >= n, "f32 {n}");
            assert_eq!(<f64 as Real>::from_work_size(n) as usize, n, "f64 {n}");
        }
    }

    #[test]
    fn negative_increments_run_backwards() {
        assert_eq!(vec_offset(0, 4, 2), 0);
        assert_eq!(vec_offset(3, 4, 2), 6);
        assert_eq!(vec_offset(0, 4, -2), 6);
        assert_eq!(vec_offset(3, 4, -2), 0);
    }
}
