//! The exported `#[no_mangle] extern "C"` symbols, with exactly the
//! signatures that `blas-sys 0.7` and `lapack-sys 0.14` declare (Fortran
//! calling convention: every argument by pointer, no hidden string lengths,
//! `c_int` = 32-bit LP64 integers). Each forwards to the generic
//! implementation in [`crate::blas`] / [`crate::lapack`] for `f64` (`d…_`)
//! and `f32` (`s…_`).

#![allow(clippy::too_many_arguments)]

use core::ffi::{c_char, c_int};

macro_rules! export_real {
    ($t:ty, $base:expr, $gemm:ident, $gemv:ident, $symv:ident, $syrk:ident, $syr2k:ident,
     $potrf:ident, $potrs:ident, $syevr:ident, $gesdd:ident, $gesvd:ident, $gesv:ident) => {
        #[doc = concat!("`", stringify!($gemm), "`: `C ← alpha·op(A)·op(B) + beta·C`, `op` = `N` or `T`/`C` (transpose).")]
        ///
        /// # Safety
        /// Reference BLAS contract: every pointer valid for the sizes passed.
        #[no_mangle]
        pub unsafe extern "C" fn $gemm(
            transa: *const c_char,
            transb: *const c_char,
            m: *const c_int,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            b: *const $t,
            ldb: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            crate::util::count($base);
            // SAFETY: forwarded contract
            unsafe {
                crate::blas::gemm::<$t>(
                    stringify!($gemm), transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c,
                    ldc,
                )
            }
        }

        #[doc = concat!("`", stringify!($gemv), "`: `y ← alpha·op(A)·x + beta·y`, any non-zero increments.")]
        ///
        /// # Safety
        /// Reference BLAS contract.
        #[no_mangle]
        pub unsafe extern "C" fn $gemv(
            trans: *const c_char,
            m: *const c_int,
            n: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            x: *const $t,
            incx: *const c_int,
            beta: *const $t,
            y: *mut $t,
            incy: *const c_int,
        ) {
            crate::util::count($base + 1);
            // SAFETY: forwarded contract
            unsafe {
                crate::blas::gemv::<$t>(
                    stringify!($gemv), trans, m, n, alpha, a, lda, x, incx, beta, y, incy,
                )
            }
        }

        #[doc = concat!("`", stringify!($symv), "`: `y ← alpha·A·x + beta·y`, `A` symmetric from its `uplo` triangle.")]
        ///
        /// # Safety
        /// Reference BLAS contract.
        #[no_mangle]
        pub unsafe extern "C" fn $symv(
            uplo: *const c_char,
            n: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            x: *const $t,
            incx: *const c_int,
            beta: *const $t,
            y: *mut $t,
            incy: *const c_int,
        ) {
            crate::util::count($base + 2);
            // SAFETY: forwarded contract
            unsafe {
                crate::blas::symv::<$t>(
                    stringify!($symv), uplo, n, alpha, a, lda, x, incx, beta, y, incy,
                )
            }
        }

        #[doc = concat!("`", stringify!($syrk), "`: `C ← alpha·A·Aᵀ + beta·C` (`N`) or `alpha·Aᵀ·A + beta·C` (`T`/`C`), `uplo` triangle only.")]
        ///
        /// # Safety
        /// Reference BLAS contract.
        #[no_mangle]
        pub unsafe extern "C" fn $syrk(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            crate::util::count($base + 3);
            // SAFETY: forwarded contract
            unsafe {
                crate::blas::syrk::<$t>(
                    stringify!($syrk), uplo, trans, n, k, alpha, a, lda, beta, c, ldc,
                )
            }
        }

        #[doc = concat!("`", stringify!($syr2k), "`: `C ← alpha·(A·Bᵀ + B·Aᵀ) + beta·C` (`N`) or with `Aᵀ·B + Bᵀ·A` (`T`/`C`), `uplo` triangle only.")]
        ///
        /// # Safety
        /// Reference BLAS contract.
        #[no_mangle]
        pub unsafe extern "C" fn $syr2k(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $t,
            a: *const $t,
            lda: *const c_int,
            b: *const $t,
            ldb: *const c_int,
            beta: *const $t,
            c: *mut $t,
            ldc: *const c_int,
        ) {
            crate::util::count($base + 4);
            // SAFETY: forwarded contract
            unsafe {
                crate::blas::syr2k::<$t>(
                    stringify!($syr2k), uplo, trans, n, k, alpha, a, lda, b, ldb, beta, c, ldc,
                )
            }
        }

        #[doc = concat!("`", stringify!($potrf), "`: Cholesky `A = Uᵀ·U` / `L·Lᵀ` in place; `info = k > 0` if the order-`k` leading minor is not positive definite.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $potrf(
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 5);
            // SAFETY: forwarded contract
            unsafe { crate::lapack::potrf::<$t>(stringify!($potrf), uplo, n, a, lda, info) }
        }

        #[doc = concat!("`", stringify!($potrs), "`: solves `A·X = B` from the `", stringify!($potrf), "` factor.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $potrs(
            uplo: *const c_char,
            n: *const c_int,
            nrhs: *const c_int,
            a: *const $t,
            lda: *const c_int,
            b: *mut $t,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 6);
            // SAFETY: forwarded contract
            unsafe {
                crate::lapack::potrs::<$t>(stringify!($potrs), uplo, n, nrhs, a, lda, b, ldb, info)
            }
        }

        #[doc = concat!("`", stringify!($syevr), "`: symmetric eigenvalues (ascending) and optionally eigenvectors; `jobz` N/V, `range` A/V/I, workspace queries.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $syevr(
            jobz: *const c_char,
            range: *const c_char,
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            vl: *const $t,
            vu: *const $t,
            il: *const c_int,
            iu: *const c_int,
            abstol: *const $t,
            m: *mut c_int,
            w: *mut $t,
            z: *mut $t,
            ldz: *const c_int,
            isuppz: *mut c_int,
            work: *mut $t,
            lwork: *const c_int,
            iwork: *mut c_int,
            liwork: *const c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 7);
            // SAFETY: forwarded contract
            unsafe {
                crate::lapack::syevr::<$t>(
                    stringify!($syevr), jobz, range, uplo, n, a, lda, vl, vu, il, iu, abstol, m,
                    w, z, ldz, isuppz, work, lwork, iwork, liwork, info,
                )
            }
        }

        #[doc = concat!("`", stringify!($gesdd), "`: SVD `A = U·S·Vᵀ` (values descending), `jobz` A/S/N (`O` → `info = -1`), workspace queries.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $gesdd(
            jobz: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            s: *mut $t,
            u: *mut $t,
            ldu: *const c_int,
            vt: *mut $t,
            ldvt: *const c_int,
            work: *mut $t,
            lwork: *const c_int,
            iwork: *mut c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 8);
            // SAFETY: forwarded contract
            unsafe {
                crate::lapack::gesdd::<$t>(
                    stringify!($gesdd), jobz, m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork,
                    iwork, info,
                )
            }
        }

        #[doc = concat!("`", stringify!($gesvd), "`: SVD `A = U·S·Vᵀ` (values descending), `jobu`/`jobvt` A/S/N each (`O` → negative `info`), workspace queries.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $gesvd(
            jobu: *const c_char,
            jobvt: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            s: *mut $t,
            u: *mut $t,
            ldu: *const c_int,
            vt: *mut $t,
            ldvt: *const c_int,
            work: *mut $t,
            lwork: *const c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 9);
            // SAFETY: forwarded contract
            unsafe {
                crate::lapack::gesvd::<$t>(
                    stringify!($gesvd), jobu, jobvt, m, n, a, lda, s, u, ldu, vt, ldvt, work,
                    lwork, info,
                )
            }
        }

        #[doc = concat!("`", stringify!($gesv), "`: solves `A·X = B` by LU with partial pivoting; `info = i > 0` if `U(i,i) = 0`.")]
        ///
        /// # Safety
        /// Reference LAPACK contract.
        #[no_mangle]
        pub unsafe extern "C" fn $gesv(
            n: *const c_int,
            nrhs: *const c_int,
            a: *mut $t,
            lda: *const c_int,
            ipiv: *mut c_int,
            b: *mut $t,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            crate::util::count($base + 10);
            // SAFETY: forwarded contract
            unsafe {
                crate::lapack::gesv::<$t>(stringify!($gesv), n, nrhs, a, lda, ipiv, b, ldb, info)
            }
        }
    };
}

export_real!(
    f64, 0, dgemm_, dgemv_, dsymv_, dsyrk_, dsyr2k_, dpotrf_, dpotrs_, dsyevr_, dgesdd_, dgesvd_,
    dgesv_
);
export_real!(
    f32, 11, sgemm_, sgemv_, ssymv_, ssyrk_, ssyr2k_, spotrf_, spotrs_, ssyevr_, sgesdd_, sgesvd_,
    sgesv_
);

/// Names of every symbol this crate exports (for documentation and tests).
pub const EXPORTED_SYMBOLS: [&str; 22] = [
    "dgemm_", "dgemv_", "dsymv_", "dsyrk_", "dsyr2k_", "dpotrf_", "dpotrs_", "dsyevr_", "dgesdd_",
    "dgesvd_", "dgesv_", "sgemm_", "sgemv_", "ssymv_", "ssyrk_", "ssyr2k_", "spotrf_", "spotrs_",
    "ssyevr_", "sgesdd_", "sgesvd_", "sgesv_",
];

/// Takes the address of every exported symbol, so that a crate calling this
/// keeps all of them in its link even with linkers that only pull archive
/// members on demand in command-line order (GNU ld). Returns the number of
/// symbols (always 22); the addresses go through `black_box` so the
/// references survive optimisation.
#[inline(never)]
pub fn link_all() -> usize {
    let ptrs: [*const (); 22] = [
        dgemm_ as *const (),
        dgemv_ as *const (),
        dsymv_ as *const (),
        dsyrk_ as *const (),
        dsyr2k_ as *const (),
        dpotrf_ as *const (),
        dpotrs_ as *const (),
        dsyevr_ as *const (),
        dgesdd_ as *const (),
        dgesvd_ as *const (),
        dgesv_ as *const (),
        sgemm_ as *const (),
        sgemv_ as *const (),
        ssymv_ as *const (),
        ssyrk_ as *const (),
        ssyr2k_ as *const (),
        spotrf_ as *const (),
        spotrs_ as *const (),
        ssyevr_ as *const (),
        sgesdd_ as *const (),
        sgesvd_ as *const (),
        sgesv_ as *const (),
    ];
    core::hint::black_box(&ptrs).len()
}
