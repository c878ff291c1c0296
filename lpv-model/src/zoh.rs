//! Zero-order-hold discretisation (Sec. 6.1).

use crate::error::Error;
use nalgebra::DMatrix;

/// ZOH discretisation of `ẋ = A x + B u` at sampling time `ts` (s):
/// `A_d = e^{A Ts}`, `B_d = ∫₀^{Ts} e^{A s} ds · B`, both read off the
/// exponential of the augmented matrix `[[A, B], [0, 0]]·Ts` (nalgebra's
/// scaling-and-squaring Padé `exp`).
///
/// Errors if `A` is not square, `B` has another row count, `ts` is not
/// positive and finite, or an entry is not finite.
pub fn zoh(
    ac: &DMatrix<f64>,
    bc: &DMatrix<f64>,
    ts: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), Error> {
    let n = ac.nrows();
    if ac.ncols() != n {
        return Err(Error::Dimension {
            what: "columns of A (square)",
            expected: n,
            got: ac.ncols(),
        });
    }
    if bc.nrows() != n {
        return Err(Error::Dimension {
            what: "rows of B",
            expected: n,
            got: bc.nrows(),
        });
    }
    if !(ts.is_finite() && ts > 0.0) {
        return Err(Error::Invalid(format!(
            "sampling time {ts} s is not positive"
        )));
    }
    if ac.iter().chain(bc.iter()).any(|v| !v.is_finite()) {
        return Err(Error::Invalid(
            "a matrix to discretise has a non-finite entry".into(),
        ));
    }
    let m = bc.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(ac * ts));
    aug.view_mut((0, n), (n, m)).copy_from(&(bc * ts));
    let e = aug.exp();
    let a = e.view((0, 0), (n, n)).into_owned();
    let b = e.view((0, n), (n, m)).into_owned();
    if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
        return Err(Error::Invalid("the matrix exponential overflowed".into()));
    }
    Ok((a, b))
}
