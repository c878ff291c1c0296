//! LAPACK: `?potrf`, `?potrs`, `?syevr`, `?gesdd`, `?gesvd`, `?gesv`.
//!
//! Argument checks follow reference LAPACK (3.12) in order and numbering;
//! `info = -i` flags the i-th argument. Options this crate does not implement
//! are reported the same way (`info = -i` for the option's position), never
//! answered approximately.

use core::ffi::{c_char, c_int};

use faer::diag::DiagMut;
use faer::dyn_stack::StackReq;
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_unit_lower_triangular_in_place,
    solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{MatMut, MatRef, Par};

use crate::util::{
    as_bytes, contained, int, max1, nonnull, opt, req_in_elems, set_info, uplo_flag, val,
    with_stack, ArgResult, Real, INFO_INTERNAL,
};

/// Runs a LAPACK body: `Err(i)` from argument checking becomes `info = -i`,
/// a contained panic becomes [`INFO_INTERNAL`], `Ok(v)` becomes `info = v`.
///
/// # Safety
/// `info` is null or writable.
unsafe fn finish(routine: &'static str, info: *mut c_int, body: impl FnOnce() -> ArgResult<i32>) {
    let value = match contained(routine, body) {
        Some(Ok(v)) => v,
        Some(Err(pos)) => -pos,
        None => INFO_INTERNAL,
    };
    // SAFETY: forwarded
    unsafe { set_info(routine, info, value) };
}

/// Column-major `rows×cols` view with leading dimension `ld`.
///
/// # Safety
/// `p` addresses an `ld×cols` array.
unsafe fn view<'a, T: Real>(p: *const T, rows: usize, cols: usize, ld: usize) -> MatRef<'a, T> {
    // SAFETY: forwarded
    unsafe { MatRef::from_raw_parts(p, rows, cols, 1, ld as isize) }
}

/// Mutable version of [`view`].
///
/// # Safety
/// As [`view`], writable and unaliased.
unsafe fn view_mut<'a, T: Real>(p: *mut T, rows: usize, cols: usize, ld: usize) -> MatMut<'a, T> {
    // SAFETY: forwarded
    unsafe { MatMut::from_raw_parts_mut(p, rows, cols, 1, ld as isize) }
}

/// Writes the workspace size LAPACK reports in `work[0]`.
///
/// # Safety
/// `work` is null or writable.
unsafe fn report_lwork<T: Real>(work: *mut T, lwork: usize) {
    if !work.is_null() {
        // SAFETY: writable by contract
        unsafe { *work = T::from_work_size(lwork) };
    }
}

/// `?potrf`: Cholesky factorisation `A = Uᵀ·U` (`uplo = U`) or `A = L·Lᵀ`
/// (`uplo = L`) in place; the other strict triangle is not referenced.
/// `info = k > 0`: the leading minor of order `k` is not positive definite
/// (or contains NaN/Inf).
///
/// # Safety
/// LAPACK contract.
pub(crate) unsafe fn potrf<T: Real>(
    routine: &'static str,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let upper = uplo_flag(opt(uplo, 1)?, 1)?;
            let n = int(n, 2)?;
            if n < 0 {
                return Err(2);
            }
            let lda = int(lda, 4)?;
            if lda < max1(n) {
                return Err(4);
            }
            if n == 0 {
                return Ok(0);
            }
            nonnull(a, 3)?;
            let (n, lda) = (n as usize, lda as usize);
            let av = view_mut(a, n, n, lda);
            // the upper triangle of A is the lower triangle of Aᵀ, and
            // Aᵀ = L·Lᵀ with L = Uᵀ
            let mut low = if upper { av.transpose_mut() } else { av };
            // faer uses the strict upper triangle of its input as scratch;
            // LAPACK promises not to touch it, and callers (Clarabel) rely on
            // it, so it is saved and restored around the factorisation
            let strict = n * (n - 1) / 2;
            let req = cholesky_in_place_scratch::<T>(n, Par::Seq, Default::default())
                .and(StackReq::new::<T>(strict));
            let res = with_stack(req, &mut [], |stack| {
                let (save, stack) = stack.make_uninit::<T>(strict);
                let mut idx = 0;
                for j in 1..n {
                    for i in 0..j {
                        save[idx].write(*low.rb().get(i, j));
                        idx += 1;
                    }
                }
                let res = cholesky_in_place(
                    low.rb_mut(),
                    Default::default(),
                    Par::Seq,
                    stack,
                    Default::default(),
                );
                let mut idx = 0;
                for j in 1..n {
                    for i in 0..j {
                        // SAFETY: written in the loop above
                        *low.rb_mut().get_mut(i, j) = save[idx].assume_init();
                        idx += 1;
                    }
                }
                res
            });
            Ok(match res {
                Ok(_) => 0,
                Err(faer::linalg::cholesky::llt::factor::LltError::NonPositivePivot { index }) => {
                    index as i32 + 1
                }
            })
        })
    }
}

/// `?potrs`: solves `A·X = B` with the factor from `?potrf` (same `uplo`).
///
/// # Safety
/// LAPACK contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn potrs<T: Real>(
    routine: &'static str,
    uplo: *const c_char,
    n: *const c_int,
    nrhs: *const c_int,
    a: *const T,
    lda: *const c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let upper = uplo_flag(opt(uplo, 1)?, 1)?;
            let n = int(n, 2)?;
            if n < 0 {
                return Err(2);
            }
            let nrhs = int(nrhs, 3)?;
            if nrhs < 0 {
                return Err(3);
            }
            let lda = int(lda, 5)?;
            if lda < max1(n) {
                return Err(5);
            }
            let ldb = int(ldb, 7)?;
            if ldb < max1(n) {
                return Err(7);
            }
            if n == 0 || nrhs == 0 {
                return Ok(0);
            }
            nonnull(a, 4)?;
            nonnull(b, 6)?;
            let (n, nrhs) = (n as usize, nrhs as usize);
            let av = view(a, n, n, lda as usize);
            let mut bv = view_mut(b, n, nrhs, ldb as usize);
            if upper {
                // Uᵀ·(U·X) = B
                solve_lower_triangular_in_place(av.transpose(), bv.rb_mut(), Par::Seq);
                solve_upper_triangular_in_place(av, bv, Par::Seq);
            } else {
                // L·(Lᵀ·X) = B
                solve_lower_triangular_in_place(av, bv.rb_mut(), Par::Seq);
                solve_upper_triangular_in_place(av.transpose(), bv, Par::Seq);
            }
            Ok(0)
        })
    }
}

/// Which eigenvalues `?syevr` returns.
#[derive(Clone, Copy, PartialEq)]
enum Range<T> {
    All,
    /// half-open interval `(vl, vu]`
    Values(T, T),
    /// 1-based indices `il..=iu` in ascending order
    Indices(usize, usize),
}

/// `?syevr`: eigenvalues (ascending) and optionally eigenvectors of a
/// symmetric matrix given by its `uplo` triangle; `range = A/V/I`.
/// `abstol` is accepted and ignored (faer computes to full accuracy).
/// `A` is not modified (LAPACK allows it to be destroyed). `iwork` is only
/// used to report `liwork`.
///
/// # Safety
/// LAPACK contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn syevr<T: Real>(
    routine: &'static str,
    jobz: *const c_char,
    range: *const c_char,
    uplo: *const c_char,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    vl: *const T,
    vu: *const T,
    il: *const c_int,
    iu: *const c_int,
    _abstol: *const T,
    m: *mut c_int,
    w: *mut T,
    z: *mut T,
    ldz: *const c_int,
    isuppz: *mut c_int,
    work: *mut T,
    lwork: *const c_int,
    iwork: *mut c_int,
    liwork: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let wantz = match opt(jobz, 1)? {
                b'V' => true,
                b'N' => false,
                _ => return Err(1),
            };
            let range_c = opt(range, 2)?;
            if !matches!(range_c, b'A' | b'V' | b'I') {
                return Err(2);
            }
            let upper = uplo_flag(opt(uplo, 3)?, 3)?;
            let n = int(n, 4)?;
            if n < 0 {
                return Err(4);
            }
            let lda = int(lda, 6)?;
            if lda < max1(n) {
                return Err(6);
            }
            let rng = match range_c {
                b'V' => {
                    let (vl, vu) = (val(vl, 7)?, val(vu, 8)?);
                    // also rejects NaN bounds
                    if n > 0 && vu.partial_cmp(&vl) != Some(core::cmp::Ordering::Greater) {
                        return Err(8);
                    }
                    Range::Values(vl, vu)
                }
                b'I' => {
                    let il = int(il, 9)?;
                    if il < 1 || il > max1(n) {
                        return Err(9);
                    }
                    let iu = int(iu, 10)?;
                    if iu < n.min(il) || iu > n {
                        return Err(10);
                    }
                    Range::Indices(il as usize, iu as usize)
                }
                _ => Range::All,
            };
            let ldz = int(ldz, 15)?;
            if ldz < 1 || (wantz && ldz < n) {
                return Err(15);
            }
            let lwork = int(lwork, 18)?;
            let liwork = int(liwork, 20)?;
            let lquery = lwork == -1 || liwork == -1;
            let nu = n as usize;
            let lwmin = (26 * nu).max(1);
            let liwmin = (10 * nu).max(1);
            // workspace: [all eigenvalues (n)] [all eigenvectors (n×n)] [faer scratch]
            let temps = match rng {
                Range::All => 0,
                _ => nu + if wantz { nu * nu } else { 0 },
            };
            let compute = if wantz {
                ComputeEigenvectors::Yes
            } else {
                ComputeEigenvectors::No
            };
            let req = self_adjoint_evd_scratch::<T>(nu, compute, Par::Seq, Default::default());
            let lwopt = lwmin.max(temps + req_in_elems::<T>(req));
            report_lwork(work, lwopt);
            if !iwork.is_null() {
                *iwork = liwmin as i32;
            }
            if !lquery {
                if (lwork as i64) < lwmin as i64 {
                    return Err(18);
                }
                if (liwork as i64) < liwmin as i64 {
                    return Err(20);
                }
            } else {
                nonnull(work, 17)?;
                nonnull(iwork, 19)?;
                return Ok(0);
            }
            nonnull(m, 12)?;
            *m = 0;
            if n == 0 {
                return Ok(0);
            }
            nonnull(a, 5)?;
            nonnull(w, 13)?;
            if wantz {
                nonnull(z, 14)?;
            }
            nonnull(work, 17)?;
            let (lda, ldz) = (lda as usize, ldz as usize);
            let av = view(a, nu, nu, lda);
            let low = if upper { av.transpose() } else { av };
            let lwork = lwork as usize;
            // T-typed temporaries (only for subsets) are carved out of work
            // if it is large enough, else the heap
            let mut heap: Vec<T> = Vec::new();
            let (tmp, spare): (*mut T, &mut [core::mem::MaybeUninit<u8>]) = if lwork >= temps {
                (work, as_bytes(work.add(temps), lwork - temps))
            } else {
                heap.resize(temps, T::ZERO);
                (heap.as_mut_ptr(), &mut [])
            };
            let res = with_stack(req, spare, |stack| {
                if let Range::All = rng {
                    let s = DiagMut::from_raw_parts_mut(w, nu, 1);
                    let u = if wantz {
                        Some(view_mut(z, nu, nu, ldz))
                    } else {
                        None
                    };
                    self_adjoint_evd(low, s, u, Par::Seq, stack, Default::default())
                } else {
                    let s = DiagMut::from_raw_parts_mut(tmp, nu, 1);
                    let u = if wantz {
                        Some(view_mut(tmp.add(nu), nu, nu, nu))
                    } else {
                        None
                    };
                    self_adjoint_evd(low, s, u, Par::Seq, stack, Default::default())
                }
            });
            if res.is_err() {
                return Ok(1);
            }
            let (wsrc, zsrc, ldsrc) = match rng {
                Range::All => (w, z, ldz),
                _ => (tmp, tmp.add(nu), nu),
            };
            sort_ascending(wsrc, zsrc, nu, ldsrc, wantz);
            // select
            let (first, count) = match rng {
                Range::All => (0, nu),
                Range::Indices(il, iu) => (il - 1, iu + 1 - il),
                Range::Values(vl, vu) => {
                    let ev = core::slice::from_raw_parts(wsrc, nu);
                    let first = ev
                        .iter()
                        .take_while(|&&x| x.partial_cmp(&vl) != Some(core::cmp::Ordering::Greater))
                        .count();
                    let count = ev[first..].iter().take_while(|&&x| x <= vu).count();
                    (first, count)
                }
            };
            if !matches!(rng, Range::All) {
                for j in 0..count {
                    *w.add(j) = *wsrc.add(first + j);
                    if wantz {
                        let src = core::slice::from_raw_parts(zsrc.add((first + j) * ldsrc), nu);
                        let dst = core::slice::from_raw_parts_mut(z.add(j * ldz), nu);
                        dst.copy_from_slice(src);
                    }
                }
            }
            *m = count as i32;
            let full = match rng {
                Range::All => true,
                Range::Indices(il, iu) => il == 1 && iu == nu,
                Range::Values(..) => false,
            };
            if wantz && full && !isuppz.is_null() {
                for j in 0..count {
                    let col = core::slice::from_raw_parts(z.add(j * ldz), nu);
                    let lo = col.iter().position(|&x| x != T::ZERO).map_or(1, |i| i + 1);
                    let hi = col.iter().rposition(|&x| x != T::ZERO).map_or(0, |i| i + 1);
                    *isuppz.add(2 * j) = lo as i32;
                    *isuppz.add(2 * j + 1) = hi as i32;
                }
            }
            Ok(0)
        })
    }
}

/// Sorts eigenvalues ascending in place (insertion sort; faer already
/// returns them sorted, so this is a linear check in practice), permuting
/// the eigenvector columns alongside.
///
/// # Safety
/// `w` has `n` elements; if `wantz`, `z` is an `ld×n` array.
unsafe fn sort_ascending<T: Real>(w: *mut T, z: *mut T, n: usize, ld: usize, wantz: bool) {
    // SAFETY: forwarded
    unsafe {
        let ev = core::slice::from_raw_parts_mut(w, n);
        for i in 1..n {
            let mut j = i;
            while j > 0 && ev[j - 1] > ev[j] {
                ev.swap(j - 1, j);
                if wantz {
                    let a = core::slice::from_raw_parts_mut(z.add((j - 1) * ld), n);
                    let b = core::slice::from_raw_parts_mut(z.add(j * ld), n);
                    a.swap_with_slice(b);
                }
                j -= 1;
            }
        }
    }
}

/// Which singular vectors an SVD call wants for one side.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Want {
    None,
    Thin,
    Full,
}

impl Want {
    fn faer(self) -> ComputeSvdVectors {
        match self {
            Want::None => ComputeSvdVectors::No,
            Want::Thin => ComputeSvdVectors::Thin,
            Want::Full => ComputeSvdVectors::Full,
        }
    }
}

/// Shared SVD body for `?gesdd` and `?gesvd` after argument checks:
/// `A = U·diag(S)·Vᵀ`, singular values descending.
///
/// # Safety
/// LAPACK contract for the arrays; arguments already validated.
#[allow(clippy::too_many_arguments)]
unsafe fn svd_body<T: Real>(
    m: usize,
    n: usize,
    a: *const T,
    lda: usize,
    s: *mut T,
    u: *mut T,
    ldu: usize,
    wu: Want,
    vt: *mut T,
    ldvt: usize,
    wv: Want,
    work: *mut T,
    lwork: usize,
    req: StackReq,
) -> i32 {
    let k = m.min(n);
    // SAFETY: forwarded contract
    unsafe {
        let av = view(a, m, n, lda);
        let sv = DiagMut::from_raw_parts_mut(s, k, 1);
        // faer 0.24 leaves part of a full U (or V) unwritten in its QR
        // pre-reduction path (the block right of the first min(m, n)
        // columns is assumed zero), so outputs are zero-filled first
        let uv = match wu {
            Want::None => None,
            Want::Thin => Some(view_mut(u, m, k, ldu)),
            Want::Full => Some(view_mut(u, m, m, ldu)),
        }
        .map(|mut x| {
            x.fill(T::ZERO);
            x
        });
        // V = (Vᵀ)ᵀ: write V through the transposed view of VT
        let vv = match wv {
            Want::None => None,
            Want::Thin => Some(view_mut(vt, k, n, ldvt).transpose_mut()),
            Want::Full => Some(view_mut(vt, n, n, ldvt).transpose_mut()),
        }
        .map(|mut x| {
            x.fill(T::ZERO);
            x
        });
        let spare = as_bytes(work, lwork);
        let res = with_stack(req, spare, |stack| {
            svd(av, sv, uv, vv, Par::Seq, stack, Default::default())
        });
        i32::from(res.is_err())
    }
}

/// faer scratch for an SVD as a `StackReq`.
fn svd_req<T: Real>(m: usize, n: usize, wu: Want, wv: Want) -> StackReq {
    svd_scratch::<T>(m, n, wu.faer(), wv.faer(), Par::Seq, Default::default())
}

/// `?gesdd`: SVD with `jobz = A` (full `U`, `Vᵀ`), `S` (thin) or `N`
/// (values only). `jobz = O` is not supported (`info = -1`). `iwork` is not
/// used. `A` is not modified.
///
/// # Safety
/// LAPACK contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gesdd<T: Real>(
    routine: &'static str,
    jobz: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    s: *mut T,
    u: *mut T,
    ldu: *const c_int,
    vt: *mut T,
    ldvt: *const c_int,
    work: *mut T,
    lwork: *const c_int,
    _iwork: *mut c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let job = opt(jobz, 1)?;
            if !matches!(job, b'A' | b'S' | b'O' | b'N') {
                return Err(1);
            }
            let m = int(m, 2)?;
            if m < 0 {
                return Err(2);
            }
            let n = int(n, 3)?;
            if n < 0 {
                return Err(3);
            }
            let lda = int(lda, 5)?;
            if lda < max1(m) {
                return Err(5);
            }
            let minmn = m.min(n);
            let ldu = int(ldu, 8)?;
            let wntqas = matches!(job, b'A' | b'S');
            if ldu < 1 || (wntqas && ldu < m) || (job == b'O' && m < n && ldu < m) {
                return Err(8);
            }
            let ldvt = int(ldvt, 10)?;
            if ldvt < 1
                || (job == b'A' && ldvt < n)
                || (job == b'S' && ldvt < minmn)
                || (job == b'O' && m >= n && ldvt < n)
            {
                return Err(10);
            }
            let lwork = int(lwork, 12)?;
            let lquery = lwork == -1;
            let mn = minmn as usize;
            // the smallest LWORK that reference LAPACK's dgesdd accepts on any
            // of its paths (its documented bounds are larger): never reject
            // what LAPACK would accept
            let lwmin = if mn == 0 {
                1
            } else {
                match job {
                    b'N' => 8 * mn,
                    b'O' => 4 * mn * mn + 7 * mn,
                    _ => 3 * mn * mn + 7 * mn,
                }
            };
            let want = match job {
                b'A' => Want::Full,
                b'S' => Want::Thin,
                _ => Want::None,
            };
            let (mu, nu) = (m as usize, n as usize);
            let req = svd_req::<T>(mu, nu, want, want);
            let lwopt = lwmin.max(req_in_elems::<T>(req));
            report_lwork(work, lwopt);
            if !lquery && (lwork as i64) < lwmin as i64 {
                return Err(12);
            }
            if job == b'O' {
                // valid LAPACK option, not implemented here
                return Err(1);
            }
            if lquery {
                nonnull(work, 11)?;
                return Ok(0);
            }
            if m == 0 || n == 0 {
                return Ok(0);
            }
            nonnull(a, 4)?;
            nonnull(s, 6)?;
            if want != Want::None {
                nonnull(u, 7)?;
                nonnull(vt, 9)?;
            }
            nonnull(work, 11)?;
            Ok(svd_body(
                mu,
                nu,
                a,
                lda as usize,
                s,
                u,
                ldu as usize,
                want,
                vt,
                ldvt as usize,
                want,
                work,
                lwork as usize,
                req,
            ))
        })
    }
}

/// `?gesvd`: SVD with `jobu`, `jobvt` each `A` (full), `S` (thin) or `N`
/// (none), chosen independently. `O` (overwrite `A`) is not supported
/// (`info = -1` / `-2`). `A` is not modified.
///
/// # Safety
/// LAPACK contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gesvd<T: Real>(
    routine: &'static str,
    jobu: *const c_char,
    jobvt: *const c_char,
    m: *const c_int,
    n: *const c_int,
    a: *mut T,
    lda: *const c_int,
    s: *mut T,
    u: *mut T,
    ldu: *const c_int,
    vt: *mut T,
    ldvt: *const c_int,
    work: *mut T,
    lwork: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let ju = opt(jobu, 1)?;
            if !matches!(ju, b'A' | b'S' | b'O' | b'N') {
                return Err(1);
            }
            let jv = opt(jobvt, 2)?;
            if !matches!(jv, b'A' | b'S' | b'O' | b'N') || (ju == b'O' && jv == b'O') {
                return Err(2);
            }
            let m = int(m, 3)?;
            if m < 0 {
                return Err(3);
            }
            let n = int(n, 4)?;
            if n < 0 {
                return Err(4);
            }
            let lda = int(lda, 6)?;
            if lda < max1(m) {
                return Err(6);
            }
            let minmn = m.min(n);
            let ldu = int(ldu, 9)?;
            if ldu < 1 || (matches!(ju, b'A' | b'S') && ldu < m) {
                return Err(9);
            }
            let ldvt = int(ldvt, 11)?;
            if ldvt < 1 || (jv == b'A' && ldvt < n) || (jv == b'S' && ldvt < minmn) {
                return Err(11);
            }
            let lwork = int(lwork, 13)?;
            let lquery = lwork == -1;
            let mn = minmn as usize;
            // the smallest LWORK reference LAPACK's dgesvd accepts on any path
            // (documented: max(3·mn + mx, 5·mn))
            let lwmin = if mn == 0 { 1 } else { 5 * mn };
            let want = |c: u8| match c {
                b'A' => Want::Full,
                b'S' => Want::Thin,
                _ => Want::None,
            };
            let (wu, wv) = (want(ju), want(jv));
            let (mu, nu) = (m as usize, n as usize);
            let req = svd_req::<T>(mu, nu, wu, wv);
            let lwopt = lwmin.max(req_in_elems::<T>(req));
            report_lwork(work, lwopt);
            if !lquery && (lwork as i64) < lwmin as i64 {
                return Err(13);
            }
            if ju == b'O' {
                return Err(1);
            }
            if jv == b'O' {
                return Err(2);
            }
            if lquery {
                nonnull(work, 12)?;
                return Ok(0);
            }
            if m == 0 || n == 0 {
                return Ok(0);
            }
            nonnull(a, 5)?;
            nonnull(s, 7)?;
            if wu != Want::None {
                nonnull(u, 8)?;
            }
            if wv != Want::None {
                nonnull(vt, 10)?;
            }
            nonnull(work, 12)?;
            Ok(svd_body(
                mu,
                nu,
                a,
                lda as usize,
                s,
                u,
                ldu as usize,
                wu,
                vt,
                ldvt as usize,
                wv,
                work,
                lwork as usize,
                req,
            ))
        })
    }
}

/// `?gesv`: solves `A·X = B` by LU with partial pivoting (`A = P·L·U`, the
/// LAPACK `?getf2` algorithm: largest-magnitude pivot, first on ties).
/// On exit `A` holds `L` (unit, strictly below the diagonal) and `U`, `ipiv`
/// the 1-based row interchanges; `info = i > 0` if `U(i,i)` is exactly zero
/// (then `B` is left unchanged, as in LAPACK).
///
/// # Safety
/// LAPACK contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gesv<T: Real>(
    routine: &'static str,
    n: *const c_int,
    nrhs: *const c_int,
    a: *mut T,
    lda: *const c_int,
    ipiv: *mut c_int,
    b: *mut T,
    ldb: *const c_int,
    info: *mut c_int,
) {
    // SAFETY: forwarded contract
    unsafe {
        finish(routine, info, || {
            let n = int(n, 1)?;
            if n < 0 {
                return Err(1);
            }
            let nrhs = int(nrhs, 2)?;
            if nrhs < 0 {
                return Err(2);
            }
            let lda = int(lda, 4)?;
            if lda < max1(n) {
                return Err(4);
            }
            let ldb = int(ldb, 7)?;
            if ldb < max1(n) {
                return Err(7);
            }
            if n == 0 {
                return Ok(0);
            }
            nonnull(a, 3)?;
            nonnull(ipiv, 5)?;
            let (nu, lda, ldb) = (n as usize, lda as usize, ldb as usize);
            let col = |j: usize| a.add(j * lda);
            let mut first_zero = 0i32;
            for j in 0..nu {
                // pivot search in column j, rows j..n
                let cj = core::slice::from_raw_parts_mut(col(j), nu);
                let mut p = j;
                let mut best = cj[j].abs();
                for (i, x) in cj.iter().enumerate().skip(j + 1) {
                    if x.abs() > best {
                        best = x.abs();
                        p = i;
                    }
                }
                *ipiv.add(j) = p as i32 + 1;
                if cj[p] != T::ZERO {
                    if p != j {
                        for c in 0..nu {
                            let cc = core::slice::from_raw_parts_mut(col(c), nu);
                            cc.swap(j, p);
                        }
                    }
                    let cj = core::slice::from_raw_parts_mut(col(j), nu);
                    let piv = cj[j];
                    if piv.abs() >= T::MIN_POSITIVE {
                        let r = T::ONE / piv;
                        for x in &mut cj[j + 1..] {
                            *x *= r;
                        }
                    } else {
                        for x in &mut cj[j + 1..] {
                            *x /= piv;
                        }
                    }
                } else if first_zero == 0 {
                    first_zero = j as i32 + 1;
                }
                // rank-1 update of the trailing block
                if j + 1 < nu {
                    let lcol = core::slice::from_raw_parts(col(j).add(j + 1), nu - j - 1);
                    for c in j + 1..nu {
                        let cc = core::slice::from_raw_parts_mut(col(c), nu);
                        let f = cc[j];
                        if f != T::ZERO {
                            for (x, &l) in cc[j + 1..].iter_mut().zip(lcol) {
                                *x -= l * f;
                            }
                        }
                    }
                }
            }
            if first_zero != 0 {
                return Ok(first_zero);
            }
            let nrhs = nrhs as usize;
            if nrhs == 0 {
                return Ok(0);
            }
            nonnull(b, 6)?;
            // B ← P⁻¹·B (row interchanges in order), then L⁻¹, then U⁻¹
            for j in 0..nu {
                let p = (*ipiv.add(j) - 1) as usize;
                if p != j {
                    for c in 0..nrhs {
                        let bc = core::slice::from_raw_parts_mut(b.add(c * ldb), nu);
                        bc.swap(j, p);
                    }
                }
            }
            let lu = view(a, nu, nu, lda);
            let mut bv = view_mut(b, nu, nrhs, ldb);
            solve_unit_lower_triangular_in_place(lu, bv.rb_mut(), Par::Seq);
            solve_upper_triangular_in_place(lu, bv, Par::Seq);
            Ok(0)
        })
    }
}
