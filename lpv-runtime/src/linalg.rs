//! Small dense kernels on row-major flat slices, used by the control step.
//!
//! Every function works in caller-provided storage and allocates nothing.
//! Dimensions are the caller's responsibility (checked once at construction
//! of the runtime models); the kernels index with `get`-free loops over the
//! given sizes and never panic for consistent sizes.

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

use lpv_linalg::cholesky::Layout;

/// `out = Σ_j w[j] · mats[j]`, each matrix `len` entries long, stored back to back.
///
/// Summed from zero in the order of `j`, terms of weight 0 skipped; the first
/// term is written as `0 + w·m` (the sum from zero, also for a `−0`), so no
/// pass clears `out` first.
#[inline]
pub(crate) fn blend(out: &mut [f64], mats: &[f64], weights: &[f64], len: usize) {
    let out = &mut out[..len];
    if len == 0 {
        return;
    }
    let mut first = true;
    for (m, &w) in mats.chunks_exact(len).zip(weights) {
        if w == 0.0 {
            continue;
        }
        if first {
            for (o, v) in out.iter_mut().zip(m) {
                *o = 0.0 + w * v;
            }
            first = false;
        } else {
            for (o, v) in out.iter_mut().zip(m) {
                *o += w * v;
            }
        }
    }
    if first {
        out.fill(0.0);
    }
}

/// `y = alpha · A x + beta · y` for `A` (`rows × cols`, row-major).
#[inline]
pub(crate) fn gemv(
    y: &mut [f64],
    alpha: f64,
    a: &[f64],
    rows: usize,
    cols: usize,
    x: &[f64],
    beta: f64,
) {
    for i in 0..rows {
        let row = &a[i * cols..(i + 1) * cols];
        let mut s = 0.0;
        for (r, v) in row.iter().zip(&x[..cols]) {
            s += r * v;
        }
        y[i] = alpha * s + if beta == 0.0 { 0.0 } else { beta * y[i] };
    }
}

/// `C = Aᵀ A` for `A` (`rows × cols`); `C` is `cols × cols`.
#[inline]
pub(crate) fn gram(c: &mut [f64], a: &[f64], rows: usize, cols: usize) {
    for i in 0..cols {
        for j in 0..=i {
            let mut s = 0.0;
            for r in 0..rows {
                s += a[r * cols + i] * a[r * cols + j];
            }
            c[i * cols + j] = s;
            c[j * cols + i] = s;
        }
    }
}

/// In-place Cholesky `A = L Lᵀ` of an `n × n` symmetric row-major matrix
/// (lower triangle overwritten by `L`; `lpv_linalg::cholesky::factor`).
/// Returns `false` if a pivot is not positive and finite (then `A` is left
/// partially factored).
#[inline]
pub(crate) fn cholesky(a: &mut [f64], n: usize) -> bool {
    lpv_linalg::cholesky::factor(a, n, Layout::RowMajor).is_ok()
}

/// Solves `L Lᵀ x = b` in place (`b ← x`) with the row-major factor from
/// [`cholesky`] (`lpv_linalg::cholesky::solve`).
#[inline]
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    lpv_linalg::cholesky::solve(l, n, Layout::RowMajor, b);
}

/// `C = A B` with `A` (`m × k`), `B` (`k × n`), row-major; `C` is `m × n`.
#[inline]
pub(crate) fn matmul(c: &mut [f64], a: &[f64], b: &[f64], m: usize, k: usize, n: usize) {
    product(c, a, b, (m, k, n), (n, 1));
}

/// `C = A Bᵀ` with `A` (`m × k`), `B` (`n × k`), row-major; `C` is `m × n`.
#[inline]
pub(crate) fn matmul_bt(c: &mut [f64], a: &[f64], b: &[f64], m: usize, k: usize, n: usize) {
    product(c, a, b, (m, k, n), (1, k));
}

/// `C = A F` for `A` (`m × k`, row-major) and the `k × n` factor `F` read
/// from `b` with strides: `F[p, j] = b[p · sp + j · sj]` (`(n, 1)`: `F = B`
/// row-major; `(1, k)`: `F = Bᵀ` of a row-major `n × k` `B`). Each entry is
/// summed from zero in the order of `p`.
#[inline(always)]
fn product(
    c: &mut [f64],
    a: &[f64],
    b: &[f64],
    (m, k, n): (usize, usize, usize),
    (sp, sj): (usize, usize),
) {
    for i in 0..m {
        for j in 0..n {
            let mut s = 0.0;
            for p in 0..k {
                s += a[i * k + p] * b[p * sp + j * sj];
            }
            c[i * n + j] = s;
        }
    }
}

/// Whether every entry is finite.
#[inline]
pub(crate) fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn kernels_match_nalgebra() {
        let a = DMatrix::from_fn(3, 2, |i, j| (i * 2 + j) as f64 * 0.7 - 1.1);
        let b = DMatrix::from_fn(2, 4, |i, j| (i + 3 * j) as f64 * 0.3 + 0.2);
        let flat = |m: &DMatrix<f64>| -> Vec<f64> {
            (0..m.nrows())
                .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)]))
                .collect()
        };
        let (fa, fb) = (flat(&a), flat(&b));
        let mut c = vec![0.0; 12];
        matmul(&mut c, &fa, &fb, 3, 2, 4);
        assert!(c
            .iter()
            .zip(flat(&(&a * &b)))
            .all(|(x, y)| (x - y).abs() < 1e-14));
        let bt = b.transpose();
        matmul_bt(&mut c, &fa, &flat(&bt), 3, 2, 4);
        assert!(c
            .iter()
            .zip(flat(&(&a * &b)))
            .all(|(x, y)| (x - y).abs() < 1e-14));
        let x = [0.5, -2.0];
        let mut y = [1.0; 3];
        gemv(&mut y, 2.0, &fa, 3, 2, &x, 0.5);
        let want = &a * nalgebra::DVector::from_row_slice(&x) * 2.0
            + nalgebra::DVector::from_element(3, 0.5);
        assert!(y
            .iter()
            .zip(want.iter())
            .all(|(p, q)| (p - q).abs() < 1e-14));
        // `Aᵀ x` as the row vector `xᵀ A` (the disturbance observer's `Bᵀ r`).
        let mut yt = [0.0; 2];
        matmul(&mut yt, &[1.0, 2.0, 3.0], &fa, 1, 3, 2);
        let want = a.transpose() * nalgebra::DVector::from_row_slice(&[1.0, 2.0, 3.0]);
        assert!(yt
            .iter()
            .zip(want.iter())
            .all(|(p, q)| (p - q).abs() < 1e-14));
        let mut g = [0.0; 4];
        gram(&mut g, &fa, 3, 2);
        let want = a.transpose() * &a;
        assert!(g
            .iter()
            .zip(flat(&want))
            .all(|(p, q)| (p - q).abs() < 1e-12));
        assert!(cholesky(&mut g, 2));
        let mut rhs = [1.0, -1.0];
        cholesky_solve(&g, 2, &mut rhs);
        let sol = want
            .clone()
            .lu()
            .solve(&nalgebra::DVector::from_row_slice(&[1.0, -1.0]))
            .unwrap();
        assert!((rhs[0] - sol[0]).abs() < 1e-10 && (rhs[1] - sol[1]).abs() < 1e-10);
        let mut bad = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(&mut bad, 2));
        let mut out = [0.0; 2];
        blend(&mut out, &[1.0, 2.0, 10.0, 20.0], &[0.25, 0.75], 2);
        assert_eq!(out, [7.75, 15.5]);
        // Zero weights are skipped, the sum starts from +0 (so −0 terms give +0).
        blend(&mut out, &[1.0, 2.0, -0.0, 4.0], &[0.0, 0.5], 2);
        assert_eq!((out[0].to_bits(), out[1]), (0.0f64.to_bits(), 2.0));
        blend(&mut out, &[1.0, 2.0, 3.0, 4.0], &[0.0, 0.0], 2);
        assert_eq!(out, [0.0, 0.0]);
    }
}
