//! A-posteriori verification: every constraint evaluated at a point with
//! this crate's own dense eigen-decomposition (faer), not the solver's.
//!
//! For `F ≺ 0` the check is the largest eigenvalue `λmax(F(x))`, for `F ≻ 0`
//! the smallest; the constraint passes if it is strictly on the right side
//! of zero by more than `required = min_margin + eig_rel · scale`, where
//! `scale = d · max_ij (|C| + Σ |xₖ| |Fₖ|)_ij` bounds the size of the
//! evaluated matrix and its rounding (d its dimension): an eigenvalue closer
//! to zero than that cannot be told from zero. For `F = 0` the check is
//! `max |F_ij(x)|`, which must not exceed `eq_abs + eq_rel · scale`.
//! The solver's margin ε is reported beside, not required: certification
//! is about the strict inequality, not the solver's margin.

use crate::error::{Error, Result};
use crate::linalg::sym_eigenvalues;
use crate::problem::{Category, Problem, Sense};
use std::fmt;

/// Tolerances of [`Problem::verify`].
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyTolerances {
    /// Absolute margin an LMI must have beyond the noise floor (default 0).
    pub min_margin: f64,
    /// Noise floor of an eigenvalue, relative to the evaluated matrix's
    /// scale (default 1e-12; the symmetric eigensolver's backward error is
    /// about d·2.2e-16·scale).
    pub eig_rel: f64,
    /// Absolute residual allowed for an equality entry (default 1e-9).
    pub eq_abs: f64,
    /// Residual allowed for an equality entry, relative to its scale (default 1e-7).
    pub eq_rel: f64,
}

impl Default for VerifyTolerances {
    fn default() -> Self {
        VerifyTolerances {
            min_margin: 0.0,
            eig_rel: 1e-12,
            eq_abs: 1e-9,
            eq_rel: 1e-7,
        }
    }
}

/// The check of one constraint.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintCheck {
    /// The constraint's label.
    pub label: String,
    /// Its category.
    pub category: Category,
    /// Its relation.
    pub sense: Sense,
    /// Rows of its matrix.
    pub rows: usize,
    /// The measured value: `λmax(F)` for `≺ 0`, `λmin(F)` for `≻ 0`,
    /// `max |F_ij|` for `= 0`.
    pub value: f64,
    /// Signed distance to violation: `−λmax`, `λmin`, or `allowed − residual`;
    /// positive means satisfied.
    pub margin: f64,
    /// What the margin had to exceed (LMIs) or the allowed residual (equalities).
    pub required: f64,
    /// Scale of the evaluated matrix (see the module docs).
    pub scale: f64,
    /// The solver margin ε that was imposed (0 for equalities).
    pub solver_margin: f64,
    /// Pass or fail.
    pub passed: bool,
}

/// The verification of all constraints of a problem at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct VerifyReport {
    /// One check per constraint, in insertion order.
    pub checks: Vec<ConstraintCheck>,
}

impl VerifyReport {
    /// True if every constraint passed.
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// The checks that failed.
    pub fn failures(&self) -> impl Iterator<Item = &ConstraintCheck> {
        self.checks.iter().filter(|c| !c.passed)
    }

    /// The LMI (≺ 0 or ≻ 0) with the smallest margin, if any.
    pub fn worst_lmi(&self) -> Option<&ConstraintCheck> {
        self.checks
            .iter()
            .filter(|c| c.sense != Sense::Zero)
            .min_by(|a, b| a.margin.total_cmp(&b.margin))
    }

    /// The smallest LMI margin (`−λmax` for `≺ 0`, `λmin` for `≻ 0`), if any LMI.
    pub fn worst_margin(&self) -> Option<f64> {
        self.worst_lmi().map(|c| c.margin)
    }

    /// The largest equality residual, if any equality.
    pub fn max_eq_residual(&self) -> Option<f64> {
        self.checks
            .iter()
            .filter(|c| c.sense == Sense::Zero)
            .map(|c| c.value)
            .reduce(f64::max)
    }
}

impl fmt::Display for VerifyReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let w = self
            .checks
            .iter()
            .map(|c| c.label.chars().count())
            .max()
            .unwrap_or(5)
            .max(10);
        writeln!(
            f,
            "{:<w$}  {:<14} {:>4} {:>4}  {:>13}  {:>11}  {:>10}  result",
            "constraint", "category", "rel.", "dim", "value", "margin", "required"
        )?;
        for c in &self.checks {
            let what = match c.sense {
                Sense::NegDef => "λmax",
                Sense::PosDef => "λmin",
                Sense::Zero => "|res|",
            };
            writeln!(
                f,
                "{:<w$}  {:<14} {:>4} {:>4}  {:>5} {:>+10.3e}  {:>+11.3e}  {:>10.3e}  {}",
                c.label,
                c.category.to_string(),
                c.sense.to_string(),
                c.rows,
                what,
                c.value,
                c.margin,
                c.required,
                if c.passed { "pass" } else { "FAIL" }
            )?;
        }
        let n_fail = self.failures().count();
        write!(f, "{} constraints, {} failed", self.checks.len(), n_fail)?;
        if let Some(c) = self.worst_lmi() {
            write!(f, "; worst LMI margin {:.3e} ({})", c.margin, c.label)?;
        }
        if let Some(r) = self.max_eq_residual() {
            write!(f, "; max equality residual {r:.3e}")?;
        }
        Ok(())
    }
}

impl Problem {
    /// Verifies every constraint at a point (a [`Solution`](crate::Solution),
    /// or any slice of all scalar unknowns) with own eigen-decompositions.
    pub fn verify<P: AsRef<[f64]> + ?Sized>(
        &self,
        point: &P,
        tol: &VerifyTolerances,
    ) -> Result<VerifyReport> {
        let x = point.as_ref();
        if x.len() != self.n {
            return Err(Error::PointLength {
                expected: self.n,
                got: x.len(),
            });
        }
        let mut checks = Vec::with_capacity(self.constraints.len());
        for c in &self.constraints {
            let f = c.expr.eval(x);
            let mag = c.expr.eval_magnitude(x);
            let d = c.expr.rows.max(1) as f64;
            let (value, margin, required, scale) = match c.sense {
                Sense::NegDef | Sense::PosDef => {
                    let ev = sym_eigenvalues(&f).map_err(|e| Error::Constraint {
                        label: c.label.clone(),
                        source: Box::new(e),
                    })?;
                    let scale = d * mag.amax();
                    let required = tol.min_margin + tol.eig_rel * scale;
                    let (value, margin) = if c.sense == Sense::NegDef {
                        let v = ev.last().copied().unwrap_or(f64::NEG_INFINITY);
                        (v, -v)
                    } else {
                        let v = ev.first().copied().unwrap_or(f64::INFINITY);
                        (v, v)
                    };
                    (value, margin, required, scale)
                }
                Sense::Zero => {
                    let scale = mag.amax();
                    let allowed = tol.eq_abs + tol.eq_rel * scale;
                    let res = f.amax();
                    (res, allowed - res, allowed, scale)
                }
            };
            let passed = match c.sense {
                Sense::Zero => value.is_finite() && value <= required,
                _ => margin.is_finite() && margin > required,
            };
            checks.push(ConstraintCheck {
                label: c.label.clone(),
                category: c.category,
                sense: c.sense,
                rows: c.expr.rows,
                value,
                margin,
                required,
                scale,
                solver_margin: c.margin,
                passed,
            });
        }
        Ok(VerifyReport { checks })
    }
}
