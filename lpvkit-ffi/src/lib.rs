//! The C ABI of the lpvkit runtime: load a self-contained `controller.json`
//! (written by `lpvkit synth`) and run the paper's complete scheme — RUIO
//! (Eq. 16), disturbance observer (Eq. 13), shifting state feedback
//! (Eqs. 23–28) with active compensation (Eq. 27) and saturation (Eq. 29) —
//! one step per sampling period, from C or C++.
//!
//! Built as `liblpvkit.so` and `liblpvkit.a`; the header
//! `include/lpvkit.h` is generated from this file by cbindgen
//! (`lpvkit-ffi/cbindgen.toml`; `tests/header.rs` checks it is current).
//! The library depends on `lpv-runtime` only (without its `design`
//! feature: no solver, no BLAS, no TOML), so it exports no Fortran
//! BLAS/LAPACK symbol that could shadow a host's (`tests/symbols.rs`).
//!
//! # Conventions
//! - Every function but [`lpvkit_controller_free`] and [`lpvkit_version`]
//!   returns an `int`: [`LPVKIT_OK`] (0) on success, one of the
//!   `LPVKIT_ERR_*` codes otherwise. A null pointer argument is rejected
//!   with [`LPVKIT_ERR_NULL`] and nothing is written.
//! - Arrays are `double` in SI units (rad, rad/s, N·m) with the lengths of
//!   [`lpvkit_controller_dims`]: `y` has `n_y` entries (the design's
//!   measured outputs, in the order of its `C` matrix, state
//!   `x = [q̇₁..q̇ₙ, q₁..qₙ]`), `q_ref` has `n_ref` (the regulated joint
//!   angles), `q0` and `tau` have `n_u` (one per joint).
//! - No panic crosses the boundary: each call runs under `catch_unwind`; a
//!   caught panic returns [`LPVKIT_ERR_INTERNAL`] and marks the handle
//!   unusable until the next successful [`lpvkit_controller_reset`].
//! - A handle is not thread-safe: one thread at a time per handle. Distinct
//!   handles are independent.
//! - [`lpvkit_controller_step`] allocates nothing (tested with a counting
//!   allocator).

use std::ffi::{c_char, c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use lpv_runtime::Controller;

/// Success.
pub const LPVKIT_OK: c_int = 0;
/// A pointer argument was NULL (nothing was read or written).
pub const LPVKIT_ERR_NULL: c_int = 1;
/// The handle is not ready for this call: [`lpvkit_controller_step`] before
/// the first [`lpvkit_controller_reset`], or after a call that failed with
/// [`LPVKIT_ERR_INTERNAL`]. Reset it.
pub const LPVKIT_ERR_STATE: c_int = 2;
/// An argument's values are refused (e.g. a non-finite `q0` in
/// [`lpvkit_controller_reset`]). A non-finite or implausible *measurement*
/// in [`lpvkit_controller_step`] is not an error: the step holds the last
/// estimate, returns a safe torque and sets [`LPVKIT_FLAG_FAULT`].
pub const LPVKIT_ERR_BAD_INPUT: c_int = 3;
/// Internal error: a panic inside the library was caught. The handle must be
/// reset before the next step.
pub const LPVKIT_ERR_INTERNAL: c_int = 4;

/// A measurement (or reference) was NaN, infinite or implausible: the last
/// estimate was held and the torque comes from it (`StepFlags::FAULT`).
pub const LPVKIT_FLAG_FAULT: u32 = 1 << 0;
/// The scheduling vector Φ left its polytope and was clamped to it.
pub const LPVKIT_FLAG_PHI_CLAMPED: u32 = 1 << 1;
/// A shifting parameter ψᵢ of Eq. (30) left `[0, 1]` and was clamped.
pub const LPVKIT_FLAG_PSI_CLAMPED: u32 = 1 << 2;
/// First good step after a fault: the estimator was re-initialised from the
/// measurement.
pub const LPVKIT_FLAG_RECOVERED: u32 = 1 << 3;
/// (Simulator only) a joint hit its position limit; never set by this library.
pub const LPVKIT_FLAG_HARD_STOP: u32 = 1 << 4;
/// The state estimate left the plausibility box and was projected back.
pub const LPVKIT_FLAG_ESTIMATE_CLAMPED: u32 = 1 << 5;
/// (Timed steps) the period since the last step was off Ts; this ABI has no
/// timed step, so it is never set here.
pub const LPVKIT_FLAG_TIMING: u32 = 1 << 6;
/// The disturbance estimate τ̂_F is ringing (non-decaying alternation above
/// 2 % of ū for three cycles): the sign of a loop delay the design does not
/// know.
pub const LPVKIT_FLAG_RINGING: u32 = 1 << 7;
/// Some joint's torque was saturated at its limit ū (Eq. 29); set for any
/// joint, including those past the 16 with their own bit.
pub const LPVKIT_FLAG_SATURATED: u32 = 1 << 15;
/// Joint `i < 16` was saturated: bit `LPVKIT_FLAG_SATURATED_SHIFT + i`.
pub const LPVKIT_FLAG_SATURATED_SHIFT: u32 = 16;

/// An opaque controller handle: the constant model and the workspace of one
/// controller loaded from a `controller.json`.
#[allow(non_camel_case_types)] // the C name, as the header spells it
pub struct lpvkit_controller {
    inner: Controller,
    n_y: usize,
    n_ref: usize,
    n_u: usize,
    /// Whether a step may run: set by a successful reset, cleared by a
    /// caught panic.
    ready: bool,
}

/// Copies `msg` into the caller's buffer `err` of `err_len` bytes, truncated
/// at a UTF-8 boundary and always NUL-terminated (nothing if `err` is null or
/// `err_len` is 0).
///
/// # Safety
/// `err` is null or points to `err_len` writable bytes.
unsafe fn write_err(err: *mut c_char, err_len: usize, msg: &str) {
    if err.is_null() || err_len == 0 {
        return;
    }
    let mut n = msg.len().min(err_len - 1);
    while !msg.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `n + 1 <= err_len` bytes of `err` are writable (caller's
    // contract) and `msg` does not overlap a buffer the caller owns.
    unsafe {
        std::ptr::copy_nonoverlapping(msg.as_ptr(), err.cast::<u8>(), n);
        *err.add(n) = 0;
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> &str {
    p.downcast_ref::<&str>()
        .copied()
        .or_else(|| p.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown panic")
}

/// Loads the controller file at `path` (a NUL-terminated path to a
/// `controller.json`; no other file is read).
///
/// Returns a handle to pass to the other functions and to free with
/// [`lpvkit_controller_free`], or NULL on error with a one-sentence message
/// (naming the file and the key at fault) in `err`, truncated to
/// `err_len − 1` bytes and NUL-terminated; `err` may be NULL. The handle's
/// estimator is not initialised: call [`lpvkit_controller_reset`] before the
/// first step.
///
/// # Safety
/// `path` is null or a NUL-terminated string; `err` is null or points to
/// `err_len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn lpvkit_controller_open(
    path: *const c_char,
    err: *mut c_char,
    err_len: usize,
) -> *mut lpvkit_controller {
    let result = catch_unwind(|| {
        if path.is_null() {
            return Err("lpvkit_controller_open: path is NULL".to_string());
        }
        // SAFETY: non-null and NUL-terminated by the caller's contract.
        let bytes = unsafe { CStr::from_ptr(path) }.to_bytes();
        let path = path_from_bytes(bytes)?;
        let inner = Controller::from_file(&path).map_err(|e| e.to_string())?;
        let (n_y, n_ref, n_u) = (inner.n_y(), inner.n_ref(), inner.n_u());
        Ok(Box::new(lpvkit_controller {
            inner,
            n_y,
            n_ref,
            n_u,
            ready: false,
        }))
    });
    let message = match result {
        Ok(Ok(handle)) => return Box::into_raw(handle),
        Ok(Err(message)) => message,
        Err(p) => format!(
            "lpvkit_controller_open: internal error (code {LPVKIT_ERR_INTERNAL}): {}",
            panic_message(&*p)
        ),
    };
    // SAFETY: the caller's contract on `err`.
    unsafe { write_err(err, err_len, &message) };
    std::ptr::null_mut()
}

#[cfg(unix)]
fn path_from_bytes(bytes: &[u8]) -> Result<std::path::PathBuf, String> {
    use std::os::unix::ffi::OsStrExt;
    Ok(std::ffi::OsStr::from_bytes(bytes).into())
}

#[cfg(not(unix))]
fn path_from_bytes(bytes: &[u8]) -> Result<std::path::PathBuf, String> {
    std::str::from_utf8(bytes)
        .map(Into::into)
        .map_err(|_| "lpvkit_controller_open: path is not valid UTF-8".to_string())
}

/// Writes the controller's dimensions: `n_y` measured outputs, `n_ref`
/// regulated outputs (entries of `q_ref`), `n_u` joint torques (entries of
/// `q0` and `tau`).
///
/// Returns [`LPVKIT_OK`], or [`LPVKIT_ERR_NULL`] if any pointer is NULL.
///
/// # Safety
/// Each pointer is null or valid (`c` from [`lpvkit_controller_open`], not
/// yet freed; the others writable).
#[no_mangle]
pub unsafe extern "C" fn lpvkit_controller_dims(
    c: *const lpvkit_controller,
    n_y: *mut usize,
    n_ref: *mut usize,
    n_u: *mut usize,
) -> c_int {
    if c.is_null() || n_y.is_null() || n_ref.is_null() || n_u.is_null() {
        return LPVKIT_ERR_NULL;
    }
    // SAFETY: all non-null and valid by the caller's contract; plain reads
    // and writes of integers cannot panic.
    unsafe {
        let c = &*c;
        *n_y = c.n_y;
        *n_ref = c.n_ref;
        *n_u = c.n_u;
    }
    LPVKIT_OK
}

/// Re-initialises the estimator at the joint angles `q0` (`n_u` entries,
/// rad): estimates `q̂ = q0`, zero velocity, zero disturbance estimate, no
/// previous input. Call before the first step and whenever the loop
/// restarts (e.g. on activation after a pause).
///
/// Returns [`LPVKIT_OK`]; [`LPVKIT_ERR_NULL`]; [`LPVKIT_ERR_BAD_INPUT`] if
/// `q0` is refused (non-finite), the handle then stays as it was;
/// [`LPVKIT_ERR_INTERNAL`].
///
/// # Safety
/// `c` is null or a live handle; `q0` is null or points to `n_u` doubles.
#[no_mangle]
pub unsafe extern "C" fn lpvkit_controller_reset(
    c: *mut lpvkit_controller,
    q0: *const f64,
) -> c_int {
    if c.is_null() || q0.is_null() {
        return LPVKIT_ERR_NULL;
    }
    // SAFETY: a live handle, used by one thread (the caller's contract).
    let c = unsafe { &mut *c };
    // SAFETY: `q0` points to `n_u` doubles.
    let q0 = unsafe { std::slice::from_raw_parts(q0, c.n_u) };
    if q0.iter().any(|v| !v.is_finite()) {
        return LPVKIT_ERR_BAD_INPUT;
    }
    match catch_unwind(AssertUnwindSafe(|| c.inner.reset(q0))) {
        Ok(Ok(())) => {
            c.ready = true;
            LPVKIT_OK
        }
        Ok(Err(_)) => LPVKIT_ERR_BAD_INPUT,
        Err(_) => {
            c.ready = false;
            LPVKIT_ERR_INTERNAL
        }
    }
}

/// One control step for the measurement `y` (`n_y`) and the reference
/// `q_ref` (`n_ref`, rad): writes the torque to apply over the coming period
/// into `tau` (`n_u`, N·m, within the design's limits) and the step's
/// `LPVKIT_FLAG_*` bits into `flags`. Call once per sampling period Ts of the
/// design. Allocates nothing.
///
/// Returns [`LPVKIT_OK`] (check `flags`: a bad measurement is flagged, not an
/// error); [`LPVKIT_ERR_NULL`]; [`LPVKIT_ERR_STATE`] before the first reset
/// (nothing written); [`LPVKIT_ERR_INTERNAL`] (the handle needs a reset;
/// `tau` is set to zero and `flags` to [`LPVKIT_FLAG_FAULT`]).
///
/// # Safety
/// `c` is null or a live handle; `y`, `q_ref` and `tau` are null or point to
/// `n_y`, `n_ref` and `n_u` doubles (`tau` writable and not overlapping the
/// inputs); `flags` is null or writable.
#[no_mangle]
pub unsafe extern "C" fn lpvkit_controller_step(
    c: *mut lpvkit_controller,
    y: *const f64,
    q_ref: *const f64,
    tau: *mut f64,
    flags: *mut u32,
) -> c_int {
    if c.is_null() || y.is_null() || q_ref.is_null() || tau.is_null() || flags.is_null() {
        return LPVKIT_ERR_NULL;
    }
    // SAFETY: a live handle, used by one thread (the caller's contract).
    let c = unsafe { &mut *c };
    if !c.ready {
        return LPVKIT_ERR_STATE;
    }
    // SAFETY: the lengths are the handle's dimensions (the caller's
    // contract); `tau` does not overlap `y` or `q_ref`.
    let (y, q_ref, tau, flags) = unsafe {
        (
            std::slice::from_raw_parts(y, c.n_y),
            std::slice::from_raw_parts(q_ref, c.n_ref),
            std::slice::from_raw_parts_mut(tau, c.n_u),
            &mut *flags,
        )
    };
    let n_u = c.n_u;
    let inner = &mut c.inner;
    match catch_unwind(AssertUnwindSafe(|| inner.step(y, q_ref, tau))) {
        Ok(Ok(f)) => {
            *flags = f.c_word(n_u);
            LPVKIT_OK
        }
        Ok(Err(_)) | Err(_) => {
            // The lengths are the handle's own, so the step cannot refuse
            // them: any error here is internal.
            c.ready = false;
            tau.fill(0.0);
            *flags = LPVKIT_FLAG_FAULT;
            LPVKIT_ERR_INTERNAL
        }
    }
}

/// Frees a handle from [`lpvkit_controller_open`]. NULL is a no-op.
///
/// # Safety
/// `c` is null or a live handle, not used after this call.
#[no_mangle]
pub unsafe extern "C" fn lpvkit_controller_free(c: *mut lpvkit_controller) {
    if c.is_null() {
        return;
    }
    // SAFETY: `c` came from `Box::into_raw` in `lpvkit_controller_open`. A
    // panic in a destructor is caught so it cannot cross the boundary.
    // `free` returns nothing: a panic while dropping is contained here and dropped.
    catch_unwind(AssertUnwindSafe(|| drop(unsafe { Box::from_raw(c) }))).ok();
}

/// The library's version, a static NUL-terminated string (e.g. `"0.1.0"`);
/// never NULL, never to be freed.
#[no_mangle]
pub extern "C" fn lpvkit_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr().cast()
}

#[cfg(test)]
mod tests;
