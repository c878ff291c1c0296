//! Shared test helpers: the Fortran declarations (as `blas-sys`/`lapack-sys`
//! declare them, so the same tests also run against a system OpenBLAS with
//! `--no-default-features --features system-openblas`), column-major arrays
//! with padding, random matrices and nalgebra conversions.

#![allow(dead_code, clippy::too_many_arguments)]

use core::ffi::{c_char, c_int};

use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

// links the faer-based symbols (with the default feature) or libopenblas
// (with `system-openblas`, through blas-faer's build script)
use blas_faer as _;

extern "C" {
    pub fn dgemm_(
        transa: *const c_char,
        transb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    pub fn sgemm_(
        transa: *const c_char,
        transb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        b: *const f32,
        ldb: *const c_int,
        beta: *const f32,
        c: *mut f32,
        ldc: *const c_int,
    );
    pub fn dgemv_(
        trans: *const c_char,
        m: *const c_int,
        n: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        x: *const f64,
        incx: *const c_int,
        beta: *const f64,
        y: *mut f64,
        incy: *const c_int,
    );
    pub fn sgemv_(
        trans: *const c_char,
        m: *const c_int,
        n: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        x: *const f32,
        incx: *const c_int,
        beta: *const f32,
        y: *mut f32,
        incy: *const c_int,
    );
    pub fn dsymv_(
        uplo: *const c_char,
        n: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        x: *const f64,
        incx: *const c_int,
        beta: *const f64,
        y: *mut f64,
        incy: *const c_int,
    );
    pub fn ssymv_(
        uplo: *const c_char,
        n: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        x: *const f32,
        incx: *const c_int,
        beta: *const f32,
        y: *mut f32,
        incy: *const c_int,
    );
    pub fn dsyrk_(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    pub fn ssyrk_(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        beta: *const f32,
        c: *mut f32,
        ldc: *const c_int,
    );
    pub fn dsyr2k_(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    pub fn ssyr2k_(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        b: *const f32,
        ldb: *const c_int,
        beta: *const f32,
        c: *mut f32,
        ldc: *const c_int,
    );
    pub fn dpotrf_(
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        info: *mut c_int,
    );
    pub fn spotrf_(
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        info: *mut c_int,
    );
    pub fn dpotrs_(
        uplo: *const c_char,
        n: *const c_int,
        nrhs: *const c_int,
        a: *const f64,
        lda: *const c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    pub fn spotrs_(
        uplo: *const c_char,
        n: *const c_int,
        nrhs: *const c_int,
        a: *const f32,
        lda: *const c_int,
        b: *mut f32,
        ldb: *const c_int,
        info: *mut c_int,
    );
    pub fn dsyevr_(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        vl: *const f64,
        vu: *const f64,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const f64,
        m: *mut c_int,
        w: *mut f64,
        z: *mut f64,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    pub fn ssyevr_(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        vl: *const f32,
        vu: *const f32,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const f32,
        m: *mut c_int,
        w: *mut f32,
        z: *mut f32,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut f32,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    pub fn dgesdd_(
        jobz: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        s: *mut f64,
        u: *mut f64,
        ldu: *const c_int,
        vt: *mut f64,
        ldvt: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        info: *mut c_int,
    );
    pub fn sgesdd_(
        jobz: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        s: *mut f32,
        u: *mut f32,
        ldu: *const c_int,
        vt: *mut f32,
        ldvt: *const c_int,
        work: *mut f32,
        lwork: *const c_int,
        iwork: *mut c_int,
        info: *mut c_int,
    );
    pub fn dgesvd_(
        jobu: *const c_char,
        jobvt: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        s: *mut f64,
        u: *mut f64,
        ldu: *const c_int,
        vt: *mut f64,
        ldvt: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        info: *mut c_int,
    );
    pub fn sgesvd_(
        jobu: *const c_char,
        jobvt: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        s: *mut f32,
        u: *mut f32,
        ldu: *const c_int,
        vt: *mut f32,
        ldvt: *const c_int,
        work: *mut f32,
        lwork: *const c_int,
        info: *mut c_int,
    );
    pub fn dgesv_(
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        ipiv: *mut c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    pub fn sgesv_(
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        ipiv: *mut c_int,
        b: *mut f32,
        ldb: *const c_int,
        info: *mut c_int,
    );
}

/// A character argument.
pub fn ch(c: u8) -> c_char {
    c as c_char
}

/// Value stored in the padding rows (`rows..ld`) of every test array and in
/// triangles a routine must not touch: finite, so "untouched" is checked by
/// exact equality.
pub const PAD: f64 = -7777.25;

/// Deterministic generator for a test.
pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// A column-major `rows×cols` array with leading dimension `ld ≥ rows`.
#[derive(Clone, Debug)]
pub struct Cm {
    pub rows: usize,
    pub cols: usize,
    pub ld: usize,
    pub data: Vec<f64>,
}

impl Cm {
    /// All entries (and padding) set to `v`.
    pub fn filled(rows: usize, cols: usize, ld: usize, v: f64) -> Cm {
        assert!(ld >= rows.max(1));
        Cm {
            rows,
            cols,
            ld,
            data: vec![v; ld * cols.max(1)],
        }
    }

    /// Uniform entries in `[-1, 1)`, padding set to [`PAD`].
    pub fn random(rows: usize, cols: usize, ld: usize, r: &mut ChaCha8Rng) -> Cm {
        let mut m = Cm::filled(rows, cols, ld, PAD);
        for j in 0..cols {
            for i in 0..rows {
                m.set(i, j, r.random_range(-1.0..1.0));
            }
        }
        m
    }

    /// From a nalgebra matrix, padding set to [`PAD`].
    pub fn from_na(a: &DMatrix<f64>, ld: usize) -> Cm {
        let mut m = Cm::filled(a.nrows(), a.ncols(), ld, PAD);
        for j in 0..a.ncols() {
            for i in 0..a.nrows() {
                m.set(i, j, a[(i, j)]);
            }
        }
        m
    }

    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i + j * self.ld]
    }

    pub fn set(&mut self, i: usize, j: usize, v: f64) {
        self.data[i + j * self.ld] = v;
    }

    pub fn to_na(&self) -> DMatrix<f64> {
        DMatrix::from_fn(self.rows, self.cols, |i, j| self.get(i, j))
    }

    /// True iff every padding entry still equals [`PAD`].
    pub fn padding_intact(&self) -> bool {
        (0..self.cols).all(|j| (self.rows..self.ld).all(|i| self.data[i + j * self.ld] == PAD))
    }

    pub fn ld_i(&self) -> i32 {
        self.ld as i32
    }

    pub fn ptr(&self) -> *const f64 {
        self.data.as_ptr()
    }

    pub fn mptr(&mut self) -> *mut f64 {
        self.data.as_mut_ptr()
    }

    /// `f32` copy of the data (same layout).
    pub fn to_f32(&self) -> Vec<f32> {
        self.data.iter().map(|&x| x as f32).collect()
    }
}

/// Random symmetric positive definite `n×n` matrix `M·Mᵀ + n·I`.
pub fn random_spd(n: usize, r: &mut ChaCha8Rng) -> DMatrix<f64> {
    let m = Cm::random(n, n, n, r).to_na();
    &m * m.transpose() + DMatrix::identity(n, n) * n as f64
}

/// Random symmetric `n×n` matrix.
pub fn random_sym(n: usize, r: &mut ChaCha8Rng) -> DMatrix<f64> {
    let m = Cm::random(n, n, n, r).to_na();
    (&m + m.transpose()) * 0.5
}

/// `max |a - b|`.
pub fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    a.iter()
        .zip(b.iter())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Asserts `max |a - b| ≤ tol·(1 + max |b|)`.
#[track_caller]
pub fn assert_close(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64, what: &str) {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let d = max_diff(a, b);
    assert!(
        d <= tol * scale,
        "{what}: max diff {d:e} > {tol:e}·{scale}\n got {a}\n want {b}"
    );
}

/// Triangle selector: `upper` keeps `i ≤ j`.
pub fn in_tri(i: usize, j: usize, upper: bool) -> bool {
    if upper {
        i <= j
    } else {
        i >= j
    }
}
