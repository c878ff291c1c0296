//! LMI regions of the complex plane (Chilali, Gahinet and Apkarian 1999).
//!
//! A region `D = { z : f(z) = L + M z + Mᵀ z̄ ≺ 0 }` with real symmetric `L`
//! and real `M` (both d×d). A matrix `A` has all its eigenvalues in `D` if
//! and only if there is `P ≻ 0` with
//!
//! ```text
//! L ⊗ P + M ⊗ (P A) + Mᵀ ⊗ (P A)ᵀ ≺ 0
//! ```
//!
//! (equivalently with `Y = P⁻¹` and `A Y`: the same condition for `Aᵀ`,
//! which has the same eigenvalues). [`Region::lmi`] builds
//! `L ⊗ Y + M ⊗ Z + Mᵀ ⊗ Zᵀ` for any symmetric `Y` and square `Z` — the
//! terms of Eqs. (33), (34b) and (35).
//!
//! Disc convention (see the project's paper notes): the disc of centre `+σ`
//! (on the real axis) and radius `ρ` has `L = [[−ρ, −σ], [−σ, −ρ]]`,
//! `M = [[0, 1], [0, 0]]`, so the LMI reads `[[−ρP, F − σP], [*, −ρP]] ≺ 0`
//! for `F = P A`. The paper prints `+σ` in `L`, which is the disc centred at
//! `−σ`; its regions are in the right half plane, so the centre is `+σ`.

use crate::error::{Error, Result};
use crate::expr::Expr;
use nalgebra::DMatrix;

/// A region of the complex plane, symmetric about the real axis.
#[derive(Clone, Debug, PartialEq)]
pub enum Region {
    /// The open disc `|z − center| < radius`, centre on the real axis
    /// (Table 3's σ, ρ).
    Disc {
        /// Real centre σ.
        center: f64,
        /// Radius ρ > 0.
        radius: f64,
    },
    /// The open half plane `Re z < re` (`L = [−2·re]`, `M = [1]`).
    LeftOf {
        /// Bound on the real part.
        re: f64,
    },
    /// The open half plane `Re z > re` (`L = [2·re]`, `M = [−1]`).
    RightOf {
        /// Bound on the real part.
        re: f64,
    },
    /// The open conic sector `|Im z| < tan(half_angle)·(apex − Re z)`, with
    /// apex on the real axis, opening to the left; `0 < half_angle < π/2`
    /// (radians). `L = −2·apex·sin θ·I₂`, `M = [[sin θ, cos θ], [−cos θ, sin θ]]`.
    Sector {
        /// Real apex.
        apex: f64,
        /// Half opening angle θ in radians, measured from the negative real axis.
        half_angle: f64,
    },
    /// Any LMI region given by its matrices (`L` symmetric, both d×d).
    Custom {
        /// The symmetric matrix `L`.
        l: DMatrix<f64>,
        /// The matrix `M`.
        m: DMatrix<f64>,
    },
}

impl Region {
    /// The characteristic matrices `(L, M)` of the region, validated.
    pub fn lm(&self) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        match self {
            Region::Disc { center, radius } => {
                if !center.is_finite() {
                    return Err(Error::invalid_argument(
                        "disc center",
                        *center,
                        "must be finite",
                    ));
                }
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(Error::invalid_argument(
                        "disc radius",
                        *radius,
                        "must be finite and positive",
                    ));
                }
                let l = DMatrix::from_row_slice(2, 2, &[-radius, -center, -center, -radius]);
                let m = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
                Ok((l, m))
            }
            Region::LeftOf { re } | Region::RightOf { re } => {
                if !re.is_finite() {
                    return Err(Error::invalid_argument(
                        "half-plane bound",
                        *re,
                        "must be finite",
                    ));
                }
                let s = if matches!(self, Region::LeftOf { .. }) {
                    1.0
                } else {
                    -1.0
                };
                Ok((
                    DMatrix::from_element(1, 1, -2.0 * s * re),
                    DMatrix::from_element(1, 1, s),
                ))
            }
            Region::Sector { apex, half_angle } => {
                if !apex.is_finite() {
                    return Err(Error::invalid_argument(
                        "sector apex",
                        *apex,
                        "must be finite",
                    ));
                }
                if !(*half_angle > 0.0 && *half_angle < std::f64::consts::FRAC_PI_2) {
                    return Err(Error::invalid_argument(
                        "sector half angle",
                        *half_angle,
                        "must lie in (0, π/2) rad",
                    ));
                }
                let (s, c) = half_angle.sin_cos();
                let l = DMatrix::identity(2, 2) * (-2.0 * apex * s);
                let m = DMatrix::from_row_slice(2, 2, &[s, c, -c, s]);
                Ok((l, m))
            }
            Region::Custom { l, m } => {
                if l.shape() != m.shape() || l.nrows() != l.ncols() || l.nrows() == 0 {
                    return Err(Error::ShapeMismatch {
                        op: "custom region (L and M must be square and of one size)",
                        left: l.shape(),
                        right: m.shape(),
                    });
                }
                Expr::constant(l.clone()).check()?;
                Expr::constant(m.clone()).check()?;
                crate::expr::Affine::constant(l.clone())
                    .check_symmetric("region matrix L", 1e-12)?;
                Ok((l.clone(), m.clone()))
            }
        }
    }

    /// The region LMI matrix `L ⊗ Y + M ⊗ Z + Mᵀ ⊗ Zᵀ` (to be made `≺ 0`):
    /// `y` symmetric n×n (the Lyapunov matrix, `P` or `Y`), `z` n×n
    /// (`P A` or `A Y`, e.g. `A Y − B W` of Eq. (33)).
    pub fn lmi(&self, y: &Expr, z: &Expr) -> Result<Expr> {
        let (l, m) = self.lm()?;
        let ys = y.shape()?;
        let zs = z.shape()?;
        if ys.0 != ys.1 {
            return Err(Error::NotSquare {
                what: "Lyapunov matrix of a region LMI".into(),
                shape: ys,
            });
        }
        if zs != ys {
            return Err(Error::ShapeMismatch {
                op: "region LMI (Y and Z)",
                left: ys,
                right: zs,
            });
        }
        y.affine()?
            .check_symmetric("Lyapunov matrix of a region LMI", 1e-10)?;
        (y.lkron(&l) + z.lkron(&m) + z.t().lkron(&m.transpose())).check()
    }

    /// Largest eigenvalue of the characteristic matrix `f(z)` at the point
    /// `z = re + i·im`: negative inside the region, positive outside. For a
    /// disc it is `|z − σ| − ρ`. Computed with this crate's own Hermitian
    /// eigen-decomposition (via the real embedding `[[ℜf, −ℑf], [ℑf, ℜf]]`).
    pub fn char_max_eig(&self, re: f64, im: f64) -> Result<f64> {
        let (l, m) = self.lm()?;
        let d = l.nrows();
        // f = L + M z + Mᵀ z̄: real part L + (M + Mᵀ) re, imaginary part (M − Mᵀ) im
        let fr = &l + (&m + m.transpose()) * re;
        let fi = (&m - m.transpose()) * im;
        let mut e = DMatrix::zeros(2 * d, 2 * d);
        e.view_mut((0, 0), (d, d)).copy_from(&fr);
        e.view_mut((d, d), (d, d)).copy_from(&fr);
        e.view_mut((0, d), (d, d)).copy_from(&(-&fi));
        e.view_mut((d, 0), (d, d)).copy_from(&fi);
        let ev = crate::linalg::sym_eigenvalues(&e)?;
        Ok(ev.last().copied().unwrap_or(f64::NEG_INFINITY))
    }

    /// True if `re + i·im` lies in the (open) region.
    pub fn contains(&self, re: f64, im: f64) -> Result<bool> {
        Ok(self.char_max_eig(re, im)? < 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn characteristic_functions() {
        let d = Region::Disc {
            center: 0.96,
            radius: 0.024,
        };
        let v = d.char_max_eig(0.97, 0.01).unwrap();
        assert!((v - ((0.01f64).hypot(0.01) - 0.024)).abs() < 1e-14);
        assert!(d.contains(0.95, 0.0).unwrap() && !d.contains(0.9, 0.0).unwrap());
        assert!(!d.contains(-0.96, 0.0).unwrap(), "centre must be +σ");
        let l = Region::LeftOf { re: 0.5 };
        assert!(l.contains(0.4, 3.0).unwrap() && !l.contains(0.6, 0.0).unwrap());
        let r = Region::RightOf { re: 0.5 };
        assert!(!r.contains(0.4, 3.0).unwrap() && r.contains(0.6, 0.0).unwrap());
        let s = Region::Sector {
            apex: 1.0,
            half_angle: std::f64::consts::FRAC_PI_4,
        };
        assert!(s.contains(0.0, 0.9).unwrap() && !s.contains(0.0, 1.1).unwrap());
        assert!(!s.contains(1.1, 0.0).unwrap());
        assert!(Region::Disc {
            center: 0.0,
            radius: -1.0
        }
        .lm()
        .is_err());
    }
}
