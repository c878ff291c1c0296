//! Fortran BLAS/LAPACK symbols implemented on faer, so that Clarabel's SDP
//! support builds and links with nothing but Rust.
//!
//! Clarabel 0.11 with features `sdp`, `blas-src`, `lapack-src` and no provider
//! calls BLAS/LAPACK through the `blas`/`lapack` crates, i.e. through the
//! `extern "C"` declarations of `blas-sys 0.7` and `lapack-sys 0.14`. Its
//! dense-algebra traits (`clarabel::algebra::dense::blas::traits`) reference
//! eleven routines, each in `f64` and `f32`. With the default feature
//! `faer-provider`, this crate defines all of them as
//! `#[no_mangle] pub unsafe extern "C" fn` with exactly those signatures:
//!
//! | symbols | operation | options supported |
//! |---|---|---|
//! | `dgemm_`, `sgemm_` | `C ← α·op(A)·op(B) + β·C` | `transa`, `transb` ∈ {N, T, C} |
//! | `dgemv_`, `sgemv_` | `y ← α·op(A)·x + β·y` | `trans` ∈ {N, T, C}; any non-zero `incx`, `incy` (negative run backwards) |
//! | `dsymv_`, `ssymv_` | `y ← α·A·x + β·y`, `A` symmetric | `uplo` ∈ {U, L}; any non-zero increments |
//! | `dsyrk_`, `ssyrk_` | `C ← α·A·Aᵀ + β·C` or `α·Aᵀ·A + β·C` | `uplo` ∈ {U, L}, `trans` ∈ {N, T, C} |
//! | `dsyr2k_`, `ssyr2k_` | `C ← α·(A·Bᵀ + B·Aᵀ) + β·C` or `α·(Aᵀ·B + Bᵀ·A) + β·C` | `uplo` ∈ {U, L}, `trans` ∈ {N, T, C} |
//! | `dpotrf_`, `spotrf_` | Cholesky `A = Uᵀ·U` / `L·Lᵀ` in place | `uplo` ∈ {U, L} |
//! | `dpotrs_`, `spotrs_` | solve `A·X = B` from the Cholesky factor | `uplo` ∈ {U, L} |
//! | `dsyevr_`, `ssyevr_` | symmetric eigenvalues / eigenvectors | `jobz` ∈ {N, V}, `range` ∈ {A, V, I}, `uplo` ∈ {U, L}; `abstol` ignored |
//! | `dgesdd_`, `sgesdd_` | SVD `A = U·S·Vᵀ` | `jobz` ∈ {A, S, N}; **`O` unsupported** (`info = -1`) |
//! | `dgesvd_`, `sgesvd_` | SVD `A = U·S·Vᵀ` | `jobu`, `jobvt` ∈ {A, S, N} independently; **`O` unsupported** (`info = -1` / `-2`) |
//! | `dgesv_`, `sgesv_` | solve `A·X = B` by LU with partial pivoting | — |
//!
//! Clarabel itself passes: `gemm` with N/T on either side, `syrk` with
//! `uplo = U`, `syr2k` with `U`, `N`; `potrf`/`potrs` with `L`; `syevr` with
//! `jobz` N or V, `range = A`, `uplo = U`; `gesdd`/`gesvd` with `S`, each
//! preceded by a workspace query; `gesv` (its `LuSolver`, which the 0.11.1
//! solver never calls). Its SDP solves (PSD
//! cones of dimension ≥ 4; smaller ones use closed forms) call `dgemm_`,
//! `dsyrk_`, `dsyr2k_`, `dpotrf_`, `dsyevr_` and `dgesdd_` ([`call_count`]
//! shows which). The `s…_` symbols are referenced by Clarabel's `f32`
//! trait impls and exported so that no linker configuration can miss them.
//!
//! # Conventions
//! - Column-major storage with leading dimensions (`lda ≥ max(1, rows)`),
//!   32-bit `c_int` integers (LP64), characters case-insensitive, no hidden
//!   Fortran string-length arguments (as `blas-sys`/`lapack-sys` declare).
//! - Argument checks follow the reference BLAS/LAPACK order and numbering.
//!   A LAPACK routine returns `info = -i` for a bad i-th argument, and also
//!   for a valid LAPACK option this crate does not implement (never an
//!   approximate answer). A BLAS routine (no `info`) leaves its output
//!   untouched on a bad argument. In both cases nothing is printed and the
//!   process is not stopped (unlike reference `xerbla`); the failure is
//!   recorded for [`take_last_error`].
//! - `beta = 0` overwrites the output without reading it (NaN/Inf in it are
//!   discarded); `alpha = 0` or an empty inner dimension does not read
//!   `A`/`B`/`x`; `syrk`/`syr2k`/`symv`/`potrf`/`potrs`/`syevr` never read or
//!   write the other strict triangle.
//! - `potrf`: `info = k > 0` when the leading minor of order `k` is not
//!   positive definite (a NaN or infinite pivot counts as such).
//! - `syevr`: eigenvalues ascending; `range = V` selects the half-open
//!   interval `(vl, vu]`, `range = I` the 1-based indices `il..=iu`. When
//!   all eigenvalues are wanted with vectors, `isuppz` receives the first and
//!   last non-zero row (1-based) of each returned eigenvector (reference
//!   LAPACK fills it in the same cases but in its tridiagonal basis; Clarabel
//!   ignores it). `A` is left unmodified.
//! - SVD: singular values descending, `A = U·diag(S)·Vᵀ`, `A` unmodified,
//!   `iwork` of `gesdd` unused. `info = 1` if faer's iteration does not
//!   converge (`syevr` likewise).
//! - Workspace queries (`lwork = -1`, or `liwork = -1` for `syevr`) write
//!   an `lwork` in `work[0]` (and `liwork` in `iwork[0]`) that is at least the
//!   LAPACK minimum and large enough for faer's scratch, so a caller that
//!   allocates what the query returns causes no heap allocation here. A
//!   smaller (but LAPACK-valid) `lwork` still works, faer's scratch then
//!   comes from the stack or the heap. An `lwork` below the smallest value
//!   reference LAPACK accepts is an argument error, as in LAPACK: `26·n`
//!   (`liwork`: `10·n`) for `syevr`; for `gesdd` `3·k² + 7·k` with
//!   `jobz = S/A`, `8·k` with `N`; `5·k` for `gesvd` (`k = min(m, n)`; these
//!   are the least of the bounds LAPACK's code applies on its various paths,
//!   below its documented ones, so nothing LAPACK accepts is refused).
//! - Everything runs sequentially (`faer::Par::Seq`). Panics never cross the
//!   C ABI: an internal panic (a bug) is caught, a LAPACK routine then returns
//!   `info = -1000`, a BLAS routine fills its output with NaN (the standard
//!   panic hook still reports the panic on stderr).
//!
//! # Linking
//! Symbols in an rlib are only linked if the crate is part of the final
//! link: a crate that needs them (here `lmi-core`) must mention this crate,
//! e.g. `use blas_faer as _;`. That is sufficient with rust-lld (the default
//! linker of the Linux toolchain this workspace uses), which resolves
//! archive members in any order; GNU ld (`-C link-arg=-fuse-ld=bfd`) also
//! linked a Clarabel SDP binary with only that line, as rustc put the
//! `clarabel` archive before this one. A dependent crate that wants to be
//! independent of that order calls [`link_all`], which references every
//! symbol.
//!
//! # Features
//! - `faer-provider` (default): export the symbols above.
//! - `system-openblas`: export nothing and link the system's `libopenblas`
//!   (which contains LAPACK) from `build.rs`. It takes precedence when both
//!   features are on, so a user who has OpenBLAS installed just enables
//!   `lmi-core`'s `system-openblas` feature (which forwards to this one),
//!   e.g. `cargo build --release --features lmi-core/system-openblas`; no
//!   need to turn off `lmi-core`'s default `faer-blas`.

#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
mod blas;
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
mod exports;
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
mod lapack;
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
mod util;

#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
pub use exports::*;

/// A failed call of one of the exported routines, as recorded for
/// [`take_last_error`].
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Error {
    /// The argument at 1-based `position` was invalid, or names an option
    /// this crate does not implement (LAPACK's `info = -position`).
    #[error("{routine}: argument {position} is invalid or names an unsupported option")]
    BadArgument {
        /// exported symbol name, e.g. `"dgesdd_"`
        routine: &'static str,
        /// 1-based argument position
        position: i32,
    },
    /// An internal panic was caught at the C boundary (a bug in this crate or
    /// in faer); LAPACK routines return `info = -1000`.
    #[error("{routine}: internal failure (panic contained at the C boundary)")]
    Internal {
        /// exported symbol name
        routine: &'static str,
    },
}

/// Takes (and clears) the most recent failure recorded by an exported routine
/// on the calling thread: a bad or unsupported argument, or a contained
/// internal panic. Successful calls do not clear it.
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
pub fn take_last_error() -> Option<Error> {
    util::take()
}

/// Number of calls (on all threads, since process start) of the exported
/// symbol `symbol` (e.g. `"dsyevr_"`), or `None` if this crate does not
/// export that name. Lets a caller check which routines a solver actually
/// used; counting costs one relaxed atomic increment per call.
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
pub fn call_count(symbol: &str) -> Option<u64> {
    EXPORTED_SYMBOLS
        .iter()
        .position(|&s| s == symbol)
        .map(util::calls)
}
