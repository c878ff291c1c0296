//! BLAS levels 2 and 3: `?gemm`, `?syrk`, `?syr2k`, `?gemv`, `?symv`.
//!
//! Argument checks follow the reference BLAS in order and numbering. The
//! `beta` convention is the reference one: `beta = 0` overwrites the output
//! without reading it (NaN/Inf in it are discarded), `alpha = 0` (or an
//! empty inner dimension) does not read `A`/`B`/`x`.

use core::ffi::{c_char, c_int};

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{matmul as tri_matmul, BlockStructure};
use faer::reborrow::ReborrowMut;
use faer::{Accum, ColMut, ColRef, MatMut, MatRef, Par};

use crate::util::{
    blas_entry, contained, int, max1, nonnull, opt, trans_flag, uplo_flag, val, vec_offset,
    ArgResult, Real,
};

/// Which part of a square output matrix a routine owns.
#[derive(Clone, Copy)]
enum Part {
    /// every entry
    Full,
    /// upper triangle including the diagonal
    Upper,
    /// lower triangle including the diagonal
    Lower,
}

impl Part {
    fn structure(self) -> BlockStructure {
        match self {
            Part::Full => BlockStructure::Rectangular,
            Part::Upper => BlockStructure::TriangularUpper,
            Part::Lower => BlockStructure::TriangularLower,
        }
    }
    /// Row range of column `j` owned by this part in an `m`-row matrix.
    fn rows(self, j: usize, m: usize) -> core::ops::Range<usize> {
        match self {
            Part::Full => 0..m,
            Part::Upper => 0..(j + 1).min(m),
            Part::Lower => j.min(m)..m,
        }
    }
}

/// `C[part] ← beta·C[part]` on a column-major `m×n` array with leading
/// dimension `ldc`; `beta = 0` stores zeros without reading. `beta = NaN`
/// poisons the part (used after a contained panic).
///
/// # Safety
/// `c` addresses an `ldc×n` column-major array (`ldc ≥ m`).
unsafe fn scale_part<T: Real>(c: *mut T, m: usize, n: usize, ldc: usize, part: Part, beta: T) {
    for j in 0..n {
        // SAFETY: column j lies inside the caller's array
        let col = unsafe { core::slice::from_raw_parts_mut(c.add(j * ldc), m) };
        let rows = part.rows(j, m);
        if beta == T::ZERO {
            col[rows].fill(T::ZERO);
        } else if beta != T::ONE {
            for x in &mut col[rows] {
                *x = beta * *x;
            }
        }
    }
}

/// Scales `C[part]` by `beta` and returns the accumulation mode for the
/// product that follows (`Replace` when `beta = 0`, so C is never read).
///
/// # Safety
/// As [`scale_part`].
unsafe fn prepare_output<T: Real>(
    c: *mut T,
    m: usize,
    n: usize,
    ldc: usize,
    part: Part,
    beta: T,
) -> Accum {
    if beta == T::ZERO {
        if let Part::Full = part {
            return Accum::Replace;
        }
        // faer's triangular Replace only writes the owned part, but zero it
        // explicitly so the contract does not depend on that detail
        // SAFETY: forwarded
        unsafe { scale_part(c, m, n, ldc, part, T::ZERO) };
        return Accum::Add;
    }
    if beta != T::ONE {
        // SAFETY: forwarded
        unsafe { scale_part(c, m, n, ldc, part, beta) };
    }
    Accum::Add
}

/// Column-major `rows×cols` view, optionally transposed (`op(X)`).
///
/// # Safety
/// `p` addresses an `ld×cols` (or `ld×rows` when `trans`) column-major array.
unsafe fn op_view<'a, T: Real>(
    p: *const T,
    rows: usize,
    cols: usize,
    ld: usize,
    trans: bool,
) -> MatRef<'a, T> {
    // SAFETY: forwarded
    unsafe {
        if trans {
            MatRef::from_raw_parts(p, cols, rows, 1, ld as isize).transpose()
        } else {
            MatRef::from_raw_parts(p, rows, cols, 1, ld as isize)
        }
    }
}

/// `?gemm`: `C ← alpha·op(A)·op(B) + beta·C`, `op(X) = X` or `Xᵀ`.
///
/// # Safety
/// Fortran BLAS contract: all pointers valid for the sizes given.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gemm<T: Real>(
    routine: &'static str,
    transa: *const c_char,
    transb: *const c_char,
    m: *const c_int,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    b: *const T,
    ldb: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: forwarded contract
    blas_entry(routine, || unsafe {
        (|| -> ArgResult<()> {
            let ta = trans_flag(opt(transa, 1)?, 1)?;
            let tb = trans_flag(opt(transb, 2)?, 2)?;
            let m = int(m, 3)?;
            let n = int(n, 4)?;
            let k = int(k, 5)?;
            if m < 0 {
                return Err(3);
            }
            if n < 0 {
                return Err(4);
            }
            if k < 0 {
                return Err(5);
            }
            let nrowa = if ta { k } else { m };
            let nrowb = if tb { n } else { k };
            let lda = int(lda, 8)?;
            if lda < max1(nrowa) {
                return Err(8);
            }
            let ldb = int(ldb, 10)?;
            if ldb < max1(nrowb) {
                return Err(10);
            }
            let ldc = int(ldc, 13)?;
            if ldc < max1(m) {
                return Err(13);
            }
            if m == 0 || n == 0 {
                return Ok(());
            }
            let alpha = val(alpha, 6)?;
            let beta = val(beta, 11)?;
            if (alpha == T::ZERO || k == 0) && beta == T::ONE {
                return Ok(());
            }
            nonnull(c, 12)?;
            let (m, n, k) = (m as usize, n as usize, k as usize);
            let (lda, ldb, ldc) = (lda as usize, ldb as usize, ldc as usize);
            if alpha == T::ZERO || k == 0 {
                scale_part(c, m, n, ldc, Part::Full, beta);
                return Ok(());
            }
            nonnull(a, 7)?;
            nonnull(b, 9)?;
            let done = contained(routine, || {
                let acc = prepare_output(c, m, n, ldc, Part::Full, beta);
                let av = op_view(a, m, k, lda, ta);
                let bv = op_view(b, k, n, ldb, tb);
                let cv = MatMut::from_raw_parts_mut(c, m, n, 1, ldc as isize);
                matmul(cv, acc, av, bv, alpha, Par::Seq);
            });
            if done.is_none() {
                scale_part(c, m, n, ldc, Part::Full, T::NAN);
            }
            Ok(())
        })()
    });
}

/// `?syrk`: `C ← alpha·A·Aᵀ + beta·C` (`trans = N`, `A` is `n×k`) or
/// `C ← alpha·Aᵀ·A + beta·C` (`trans = T/C`, `A` is `k×n`); only the `uplo`
/// triangle of `C` is read or written.
///
/// # Safety
/// Fortran BLAS contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn syrk<T: Real>(
    routine: &'static str,
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: forwarded contract
    blas_entry(routine, || unsafe {
        (|| -> ArgResult<()> {
            let upper = uplo_flag(opt(uplo, 1)?, 1)?;
            let t = trans_flag(opt(trans, 2)?, 2)?;
            let n = int(n, 3)?;
            let k = int(k, 4)?;
            if n < 0 {
                return Err(3);
            }
            if k < 0 {
                return Err(4);
            }
            let nrowa = if t { k } else { n };
            let lda = int(lda, 7)?;
            if lda < max1(nrowa) {
                return Err(7);
            }
            let ldc = int(ldc, 10)?;
            if ldc < max1(n) {
                return Err(10);
            }
            if n == 0 {
                return Ok(());
            }
            let alpha = val(alpha, 5)?;
            let beta = val(beta, 8)?;
            if (alpha == T::ZERO || k == 0) && beta == T::ONE {
                return Ok(());
            }
            nonnull(c, 9)?;
            let part = if upper { Part::Upper } else { Part::Lower };
            let (n, k, lda, ldc) = (n as usize, k as usize, lda as usize, ldc as usize);
            if alpha == T::ZERO || k == 0 {
                scale_part(c, n, n, ldc, part, beta);
                return Ok(());
            }
            nonnull(a, 6)?;
            let done = contained(routine, || {
                let acc = prepare_output(c, n, n, ldc, part, beta);
                let av = op_view(a, n, k, lda, t); // op(A): n×k
                let cv = MatMut::from_raw_parts_mut(c, n, n, 1, ldc as isize);
                tri_matmul(
                    cv,
                    part.structure(),
                    acc,
                    av,
                    BlockStructure::Rectangular,
                    av.transpose(),
                    BlockStructure::Rectangular,
                    alpha,
                    Par::Seq,
                );
            });
            if done.is_none() {
                scale_part(c, n, n, ldc, part, T::NAN);
            }
            Ok(())
        })()
    });
}

/// `?syr2k`: `C ← alpha·(A·Bᵀ + B·Aᵀ) + beta·C` (`trans = N`, `A`, `B` are
/// `n×k`) or `C ← alpha·(Aᵀ·B + Bᵀ·A) + beta·C` (`trans = T/C`, `k×n`);
/// only the `uplo` triangle of `C` is read or written.
///
/// # Safety
/// Fortran BLAS contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn syr2k<T: Real>(
    routine: &'static str,
    uplo: *const c_char,
    trans: *const c_char,
    n: *const c_int,
    k: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    b: *const T,
    ldb: *const c_int,
    beta: *const T,
    c: *mut T,
    ldc: *const c_int,
) {
    // SAFETY: forwarded contract
    blas_entry(routine, || unsafe {
        (|| -> ArgResult<()> {
            let upper = uplo_flag(opt(uplo, 1)?, 1)?;
            let t = trans_flag(opt(trans, 2)?, 2)?;
            let n = int(n, 3)?;
            let k = int(k, 4)?;
            if n < 0 {
                return Err(3);
            }
            if k < 0 {
                return Err(4);
            }
            let nrowa = if t { k } else { n };
            let lda = int(lda, 7)?;
            if lda < max1(nrowa) {
                return Err(7);
            }
            let ldb = int(ldb, 9)?;
            if ldb < max1(nrowa) {
                return Err(9);
            }
            let ldc = int(ldc, 12)?;
            if ldc < max1(n) {
                return Err(12);
            }
            if n == 0 {
                return Ok(());
            }
            let alpha = val(alpha, 5)?;
            let beta = val(beta, 10)?;
            if (alpha == T::ZERO || k == 0) && beta == T::ONE {
                return Ok(());
            }
            nonnull(c, 11)?;
            let part = if upper { Part::Upper } else { Part::Lower };
            let (n, k) = (n as usize, k as usize);
            let (lda, ldb, ldc) = (lda as usize, ldb as usize, ldc as usize);
            if alpha == T::ZERO || k == 0 {
                scale_part(c, n, n, ldc, part, beta);
                return Ok(());
            }
            nonnull(a, 6)?;
            nonnull(b, 8)?;
            let done = contained(routine, || {
                let acc = prepare_output(c, n, n, ldc, part, beta);
                let av = op_view(a, n, k, lda, t); // op(A): n×k
                let bv = op_view(b, n, k, ldb, t); // op(B): n×k
                let mut cv = MatMut::from_raw_parts_mut(c, n, n, 1, ldc as isize);
                let st = part.structure();
                let rect = BlockStructure::Rectangular;
                tri_matmul(
                    cv.rb_mut(),
                    st,
                    acc,
                    av,
                    rect,
                    bv.transpose(),
                    rect,
                    alpha,
                    Par::Seq,
                );
                tri_matmul(
                    cv,
                    st,
                    Accum::Add,
                    bv,
                    rect,
                    av.transpose(),
                    rect,
                    alpha,
                    Par::Seq,
                );
            });
            if done.is_none() {
                scale_part(c, n, n, ldc, part, T::NAN);
            }
            Ok(())
        })()
    });
}

/// Strided BLAS vector of length `len` as a faer column (negative increments
/// run backwards from the end of the array, as in the reference BLAS).
///
/// # Safety
/// `p` addresses `1 + (len-1)·|inc|` elements.
unsafe fn vec_ref<'a, T: Real>(p: *const T, len: usize, inc: i32) -> ColRef<'a, T> {
    // SAFETY: forwarded
    unsafe { ColRef::from_raw_parts(p.offset(vec_offset(0, len, inc)), len, inc as isize) }
}

/// Mutable version of [`vec_ref`].
///
/// # Safety
/// As [`vec_ref`], writable and unaliased.
unsafe fn vec_mut<'a, T: Real>(p: *mut T, len: usize, inc: i32) -> ColMut<'a, T> {
    // SAFETY: forwarded
    unsafe { ColMut::from_raw_parts_mut(p.offset(vec_offset(0, len, inc)), len, inc as isize) }
}

/// `y ← beta·y` on a strided vector (`beta = 0` stores zeros, `NaN` poisons).
///
/// # Safety
/// As [`vec_mut`].
unsafe fn scale_vec<T: Real>(y: *mut T, len: usize, inc: i32, beta: T) {
    if beta == T::ONE {
        return;
    }
    for i in 0..len {
        // SAFETY: index inside the strided vector
        let e = unsafe { &mut *y.offset(vec_offset(i, len, inc)) };
        *e = if beta == T::ZERO { T::ZERO } else { beta * *e };
    }
}

/// `?gemv`: `y ← alpha·op(A)·x + beta·y`, `A` is `m×n`.
///
/// # Safety
/// Fortran BLAS contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn gemv<T: Real>(
    routine: &'static str,
    trans: *const c_char,
    m: *const c_int,
    n: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    x: *const T,
    incx: *const c_int,
    beta: *const T,
    y: *mut T,
    incy: *const c_int,
) {
    // SAFETY: forwarded contract
    blas_entry(routine, || unsafe {
        (|| -> ArgResult<()> {
            let t = trans_flag(opt(trans, 1)?, 1)?;
            let m = int(m, 2)?;
            let n = int(n, 3)?;
            if m < 0 {
                return Err(2);
            }
            if n < 0 {
                return Err(3);
            }
            let lda = int(lda, 6)?;
            if lda < max1(m) {
                return Err(6);
            }
            let incx = int(incx, 8)?;
            if incx == 0 {
                return Err(8);
            }
            let incy = int(incy, 11)?;
            if incy == 0 {
                return Err(11);
            }
            if m == 0 || n == 0 {
                return Ok(());
            }
            let alpha = val(alpha, 4)?;
            let beta = val(beta, 9)?;
            if alpha == T::ZERO && beta == T::ONE {
                return Ok(());
            }
            nonnull(y, 10)?;
            let (m, n, lda) = (m as usize, n as usize, lda as usize);
            let (lenx, leny) = if t { (m, n) } else { (n, m) };
            if alpha == T::ZERO {
                scale_vec(y, leny, incy, beta);
                return Ok(());
            }
            nonnull(a, 5)?;
            nonnull(x, 7)?;
            let done = contained(routine, || {
                let acc = if beta == T::ZERO {
                    Accum::Replace
                } else {
                    scale_vec(y, leny, incy, beta);
                    Accum::Add
                };
                let av = op_view(a, leny, lenx, lda, t);
                let xv = vec_ref(x, lenx, incx).as_mat();
                let yv = vec_mut(y, leny, incy).as_mat_mut();
                matmul(yv, acc, av, xv, alpha, Par::Seq);
            });
            if done.is_none() {
                scale_vec(y, leny, incy, T::NAN);
            }
            Ok(())
        })()
    });
}

/// `?symv`: `y ← alpha·A·x + beta·y`, `A` symmetric `n×n` given by its `uplo`
/// triangle (the other strict triangle is never read).
///
/// # Safety
/// Fortran BLAS contract.
#[allow(clippy::too_many_arguments)]
pub(crate) unsafe fn symv<T: Real>(
    routine: &'static str,
    uplo: *const c_char,
    n: *const c_int,
    alpha: *const T,
    a: *const T,
    lda: *const c_int,
    x: *const T,
    incx: *const c_int,
    beta: *const T,
    y: *mut T,
    incy: *const c_int,
) {
    // SAFETY: forwarded contract
    blas_entry(routine, || unsafe {
        (|| -> ArgResult<()> {
            let upper = uplo_flag(opt(uplo, 1)?, 1)?;
            let n = int(n, 2)?;
            if n < 0 {
                return Err(2);
            }
            let lda = int(lda, 5)?;
            if lda < max1(n) {
                return Err(5);
            }
            let incx = int(incx, 7)?;
            if incx == 0 {
                return Err(7);
            }
            let incy = int(incy, 10)?;
            if incy == 0 {
                return Err(10);
            }
            if n == 0 {
                return Ok(());
            }
            let alpha = val(alpha, 3)?;
            let beta = val(beta, 8)?;
            if alpha == T::ZERO && beta == T::ONE {
                return Ok(());
            }
            nonnull(y, 9)?;
            let (n, lda) = (n as usize, lda as usize);
            if alpha == T::ZERO {
                scale_vec(y, n, incy, beta);
                return Ok(());
            }
            nonnull(a, 4)?;
            nonnull(x, 6)?;
            let done = contained(routine, || {
                let acc = if beta == T::ZERO {
                    Accum::Replace
                } else {
                    scale_vec(y, n, incy, beta);
                    Accum::Add
                };
                let av = op_view(a, n, n, lda, false);
                let xv = vec_ref(x, n, incx).as_mat();
                let mut yv = vec_mut(y, n, incy);
                // A = T + Sᵀ with T the stored triangle (with diagonal) and
                // S its strict part
                let (tri, strict_t) = if upper {
                    (
                        BlockStructure::TriangularUpper,
                        BlockStructure::StrictTriangularLower,
                    )
                } else {
                    (
                        BlockStructure::TriangularLower,
                        BlockStructure::StrictTriangularUpper,
                    )
                };
                let rect = BlockStructure::Rectangular;
                tri_matmul(
                    yv.rb_mut().as_mat_mut(),
                    rect,
                    acc,
                    av,
                    tri,
                    xv,
                    rect,
                    alpha,
                    Par::Seq,
                );
                tri_matmul(
                    yv.as_mat_mut(),
                    rect,
                    Accum::Add,
                    av.transpose(),
                    strict_t,
                    xv,
                    rect,
                    alpha,
                    Par::Seq,
                );
            });
            if done.is_none() {
                scale_vec(y, n, incy, T::NAN);
            }
            Ok(())
        })()
    });
}
