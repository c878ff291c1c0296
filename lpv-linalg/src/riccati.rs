//! The discrete algebraic Riccati equation (DARE) of the LQR and of the
//! steady-state Kalman filter, solved once for the synthesis and the
//! runtime's reference gains.

use nalgebra::DMatrix;

/// Stabilising solution `P` of the discrete algebraic Riccati equation
/// `P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q` (`A`: `n × n`, `B`: `n × m`, `Q`:
/// `n × n` symmetric positive semidefinite, `R`: `m × m` symmetric positive
/// definite) by the structure-preserving doubling algorithm (quadratic
/// convergence; stops when an iterate changes `P` by at most `1e-14·‖P‖_max`).
/// `None` if `R` is singular, an iterate is not finite, or it does not
/// converge in `max_iter` doublings (e.g. (A, B) not stabilisable).
///
/// # Panics
/// If the shapes disagree (the message gives them).
#[track_caller]
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    max_iter: usize,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    assert!(
        a.ncols() == n
            && b.nrows() == n
            && q.shape() == (n, n)
            && r.shape() == (b.ncols(), b.ncols()),
        "riccati::dare: A {:?}, B {:?}, Q {:?}, R {:?}",
        a.shape(),
        b.shape(),
        q.shape(),
        r.shape()
    );
    let eye = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = b * r.clone().try_inverse()? * b.transpose();
    let mut hk = q.clone();
    for _ in 0..max_iter {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let w_a = lu.solve(&ak)?; // W⁻¹ A
        let w_g = lu.solve(&gk)?; // W⁻¹ G
        let h_next = &hk + ak.transpose() * &hk * &w_a;
        let g_next = &gk + &ak * &w_g * ak.transpose();
        let a_next = &ak * &w_a;
        let diff = (&h_next - &hk).amax();
        hk = (&h_next + h_next.transpose()) * 0.5;
        gk = (&g_next + g_next.transpose()) * 0.5;
        ak = a_next;
        if !hk.iter().all(|v| v.is_finite()) {
            return None;
        }
        if diff <= 1e-14 * hk.amax() {
            return Some(hk);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dare_solves_the_riccati_equation() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.01, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 0.01]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::from_element(1, 1, 0.1);
        let p = dare(&a, &b, &q, &r, 100).unwrap();
        let s = &r + b.transpose() * &p * &b;
        let res = a.transpose() * &p * &a
            - a.transpose() * &p * &b * s.try_inverse().unwrap() * b.transpose() * &p * &a
            + &q
            - &p;
        assert!(res.amax() < 1e-9 * p.amax(), "{res}");
    }

    #[test]
    fn unstabilisable_pair_does_not_converge() {
        // An unstable mode the input cannot reach: no stabilising solution.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(dare(&a, &b, &q, &r, 100).is_none());
    }

    #[test]
    #[should_panic(expected = "riccati::dare: A (2, 2), B (3, 1)")]
    fn shape_bug_names_the_shapes() {
        let a = DMatrix::identity(2, 2);
        let b = DMatrix::zeros(3, 1);
        let _ = dare(&a, &b, &a, &DMatrix::identity(1, 1), 10);
    }
}
