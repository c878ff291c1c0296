//! Cholesky factorisation `A = L Lᵀ` of a symmetric positive-definite
//! matrix, in place and allocation-free (the mass matrix of every dynamics
//! step, the scheduling's `M⁻¹`).

use nalgebra::DMatrix;
use std::fmt;

/// The matrix is not (numerically) positive definite: the pivot `pivot`
/// (0-based) of the factorisation was `value` (≤ 0, NaN or infinite).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotPositiveDefinite {
    /// 0-based index of the failing pivot.
    pub pivot: usize,
    /// The pivot's value before its square root.
    pub value: f64,
}

impl fmt::Display for NotPositiveDefinite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "matrix not positive definite (pivot {} = {:e})",
            self.pivot, self.value
        )
    }
}

impl std::error::Error for NotPositiveDefinite {}

/// How an `n × n` matrix is laid out in a flat slice: entry `(i, j)` at
/// `j·n + i` (column-major, nalgebra's storage) or at `i·n + j` (row-major,
/// the runtime's flattened gain matrices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Entry `(i, j)` at `j·n + i`.
    ColMajor,
    /// Entry `(i, j)` at `i·n + j`.
    RowMajor,
}

/// The index of entry `(i, j)` of an `n × n` matrix, column-major if `COL`.
#[inline(always)]
fn at<const COL: bool>(n: usize, i: usize, j: usize) -> usize {
    if COL {
        j * n + i
    } else {
        i * n + j
    }
}

#[inline(always)]
fn factor_kernel<const COL: bool>(a: &mut [f64], n: usize) -> Result<(), NotPositiveDefinite> {
    for j in 0..n {
        let mut d = a[at::<COL>(n, j, j)];
        for k in 0..j {
            let ajk = a[at::<COL>(n, j, k)];
            d -= ajk * ajk;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(NotPositiveDefinite { pivot: j, value: d });
        }
        let d = d.sqrt();
        a[at::<COL>(n, j, j)] = d;
        for i in j + 1..n {
            let mut s = a[at::<COL>(n, i, j)];
            for k in 0..j {
                s -= a[at::<COL>(n, i, k)] * a[at::<COL>(n, j, k)];
            }
            a[at::<COL>(n, i, j)] = s / d;
        }
    }
    Ok(())
}

#[inline(always)]
fn solve_kernel<const COL: bool>(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[at::<COL>(n, i, k)] * b[k];
        }
        b[i] = s / l[at::<COL>(n, i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[at::<COL>(n, k, i)] * b[k];
        }
        b[i] = s / l[at::<COL>(n, i, i)];
    }
}

/// Overwrites the lower triangle of the `n × n` matrix stored in `a` with
/// `layout` by its lower Cholesky factor `L` (`A = L Lᵀ`; only the lower
/// triangle is read, the strict upper triangle is left as it was). On a
/// failing pivot `a` is left partially factored. Allocates nothing.
///
/// # Panics
/// If `a` does not hold `n × n` entries (the message gives both).
#[track_caller]
#[inline]
pub fn factor(a: &mut [f64], n: usize, layout: Layout) -> Result<(), NotPositiveDefinite> {
    assert!(
        a.len() == n * n,
        "cholesky::factor: {} entries for a {n}×{n} matrix",
        a.len()
    );
    match layout {
        Layout::ColMajor => factor_kernel::<true>(a, n),
        Layout::RowMajor => factor_kernel::<false>(a, n),
    }
}

/// Solves `L Lᵀ x = b` in place (`b` ← `x`), `L` the lower triangle of the
/// `n × n` factor `l` stored with `layout`, as [`factor`] leaves it.
/// Allocates nothing.
///
/// # Panics
/// If `l` does not hold `n × n` entries or `b` not `n` (the message gives
/// the sizes).
#[track_caller]
#[inline]
pub fn solve(l: &[f64], n: usize, layout: Layout, b: &mut [f64]) {
    assert!(
        l.len() == n * n && b.len() == n,
        "cholesky::solve: factor of {} entries for {n}×{n}, right-hand side of {} entries",
        l.len(),
        b.len()
    );
    match layout {
        Layout::ColMajor => solve_kernel::<true>(l, n, b),
        Layout::RowMajor => solve_kernel::<false>(l, n, b),
    }
}

/// [`factor`] of a square `DMatrix` (column-major).
///
/// # Panics
/// If `a` is not square (the message gives its shape).
#[track_caller]
pub fn factor_in_place(a: &mut DMatrix<f64>) -> Result<(), NotPositiveDefinite> {
    assert!(
        a.is_square(),
        "cholesky::factor_in_place: the matrix is {}×{}, not square",
        a.nrows(),
        a.ncols()
    );
    let n = a.nrows();
    factor_kernel::<true>(a.as_mut_slice(), n)
}

/// [`solve`] with the factor `l` that [`factor_in_place`] leaves.
///
/// # Panics
/// If `l` is not square or `b` does not have one entry per row of `l`.
#[track_caller]
pub fn solve_in_place(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    assert!(
        l.is_square() && b.len() == n,
        "cholesky::solve_in_place: factor {}×{}, right-hand side of {} entries",
        l.nrows(),
        l.ncols(),
        b.len()
    );
    solve_kernel::<true>(l.as_slice(), n, b);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_and_solves_against_nalgebra() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = m.clone();
        factor_in_place(&mut l).unwrap();
        let want = m.clone().cholesky().unwrap();
        let mut b = [1.0, -2.0, 0.5];
        solve_in_place(&l, &mut b);
        let x = want.solve(&nalgebra::DVector::from_column_slice(&[1.0, -2.0, 0.5]));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{i}: {} vs {}", b[i], x[i]);
            for j in 0..=i {
                assert!((l[(i, j)] - want.l()[(i, j)]).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn both_layouts_give_the_same_factor_and_solution() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut col = m.as_slice().to_vec();
        let mut row = m.transpose().as_slice().to_vec();
        factor(&mut col, 3, Layout::ColMajor).unwrap();
        factor(&mut row, 3, Layout::RowMajor).unwrap();
        for i in 0..3 {
            for j in 0..=i {
                assert_eq!(
                    col[j * 3 + i].to_bits(),
                    row[i * 3 + j].to_bits(),
                    "L({i},{j})"
                );
            }
        }
        let (mut bc, mut br) = ([1.0, -2.0, 0.5], [1.0, -2.0, 0.5]);
        solve(&col, 3, Layout::ColMajor, &mut bc);
        solve(&row, 3, Layout::RowMajor, &mut br);
        assert_eq!(bc, br);
        let x = m
            .clone()
            .cholesky()
            .unwrap()
            .solve(&nalgebra::DVector::from_column_slice(&[1.0, -2.0, 0.5]));
        for i in 0..3 {
            assert!((bc[i] - x[i]).abs() < 1e-14);
        }
    }

    #[test]
    #[should_panic(expected = "cholesky::factor: 5 entries for a 2×2 matrix")]
    fn slice_shape_bug_names_both_sizes() {
        let _ = factor(&mut [1.0; 5], 2, Layout::RowMajor);
    }

    #[test]
    fn rejects_indefinite_and_nan() {
        let mut m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let e = factor_in_place(&mut m).unwrap_err();
        assert_eq!(e.pivot, 1);
        assert!(e.value < 0.0);
        let mut m = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        assert_eq!(factor_in_place(&mut m).unwrap_err().pivot, 0);
    }

    #[test]
    #[should_panic(expected = "factor 2×2, right-hand side of 3 entries")]
    fn shape_bug_names_both_shapes() {
        let l = DMatrix::identity(2, 2);
        solve_in_place(&l, &mut [1.0, 2.0, 3.0]);
    }
}
