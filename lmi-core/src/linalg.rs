//! Dense decompositions on faer, taking nalgebra matrices.
//!
//! These are the crate's own decompositions, independent of the solver's:
//! verification and pole checks rely on them.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

fn to_faer(m: &DMatrix<f64>) -> faer::Mat<f64> {
    faer::Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
}

/// Eigenvalues of the symmetric part `(M + Mᵀ)/2` of a square matrix,
/// ascending. Errors if `m` is not square or the decomposition fails.
pub fn sym_eigenvalues(m: &DMatrix<f64>) -> Result<Vec<f64>> {
    if m.nrows() != m.ncols() {
        return Err(Error::NotSquare {
            what: "argument of sym_eigenvalues".into(),
            shape: m.shape(),
        });
    }
    let n = m.nrows();
    if n == 0 {
        return Ok(Vec::new());
    }
    let f = faer::Mat::from_fn(n, n, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let mut ev =
        f.self_adjoint_eigenvalues(faer::Side::Lower)
            .map_err(|_| Error::Decomposition {
                what: format!("a symmetric {n}×{n} matrix"),
            })?;
    ev.sort_by(f64::total_cmp);
    Ok(ev)
}

/// Eigenvalues `(re, im)` of a general square matrix (e.g. closed-loop poles),
/// in the order faer returns them.
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<(f64, f64)>> {
    if m.nrows() != m.ncols() {
        return Err(Error::NotSquare {
            what: "argument of eigenvalues".into(),
            shape: m.shape(),
        });
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    let f = to_faer(m);
    let ev = f.eigenvalues().map_err(|_| Error::Decomposition {
        what: format!("a {0}×{0} matrix", m.nrows()),
    })?;
    Ok(ev.into_iter().map(|c| (c.re, c.im)).collect())
}

/// Spectral radius `max |λᵢ|` of a square matrix.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64> {
    Ok(eigenvalues(m)?
        .into_iter()
        .map(|(re, im)| re.hypot(im))
        .fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn known_spectra() {
        let s = sym_eigenvalues(&dmatrix![2.0, 1.0; 1.0, 2.0]).unwrap();
        assert!((s[0] - 1.0).abs() < 1e-14 && (s[1] - 3.0).abs() < 1e-14);
        let mut e = eigenvalues(&dmatrix![0.0, -2.0; 2.0, 0.0]).unwrap();
        e.sort_by(|a, b| a.1.total_cmp(&b.1));
        assert!(e[0].0.abs() < 1e-14 && (e[0].1 + 2.0).abs() < 1e-14);
        assert!((spectral_radius(&dmatrix![0.5, 1.0; 0.0, -0.9]).unwrap() - 0.9).abs() < 1e-14);
    }
}
