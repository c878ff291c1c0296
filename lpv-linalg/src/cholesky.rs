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

/// Overwrites the lower triangle of the square matrix `a` with the lower
/// Cholesky factor `L` of `a` (`A = L Lᵀ`, only the lower triangle of `a`
/// is read). The strict upper triangle is left as it was. Allocates
/// nothing.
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
    // On the column-major storage directly (entry `(i, j)` at `j·n + i`):
    // the same operations in the same order as indexing by `(i, j)`,
    // without its two-dimensional bounds checks (this runs at every RK4
    // stage of a simulation).
    let n = a.nrows();
    let a = a.as_mut_slice();
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            let ajk = a[k * n + j];
            d -= ajk * ajk;
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(NotPositiveDefinite { pivot: j, value: d });
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[j * n + i];
            for k in 0..j {
                s -= a[k * n + i] * a[k * n + j];
            }
            a[j * n + i] = s / d;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place (`b` ← `x`), `L` the lower triangle of `l`
/// as [`factor_in_place`] leaves it. Allocates nothing.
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
    let l = l.as_slice();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[i * n + k] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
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
