//! Types shared by the observer and controller syntheses: the plant data,
//! the relaxation, solving with a typed outcome, and certificates.

use super::error::SynthError;
use lmi_core::{Problem, Solution, SolveResult, SolverSettings, VerifyReport, VerifyTolerances};
use lpv_runtime::gains::{Certificate, Margin};
use nalgebra::DMatrix;
use std::time::Instant;

/// The polytopic discrete-time plant the syntheses work on (Eq. 8): vertex
/// matrices in Eq. (10) order, all of one shape.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantData {
    /// `A_n` (n_x × n_x), one per vertex.
    pub a: Vec<DMatrix<f64>>,
    /// `B_n` (n_x × n_u), one per vertex.
    pub b: Vec<DMatrix<f64>>,
    /// Measured output `C` (n_y × n_x, Eq. 14).
    pub c: DMatrix<f64>,
    /// Regulated output `C_r` (n_r × n_x, Eq. 23).
    pub c_r: DMatrix<f64>,
}

impl PlantData {
    /// State dimension.
    pub fn nx(&self) -> usize {
        self.a.first().map_or(0, DMatrix::nrows)
    }
    /// Input dimension.
    pub fn nu(&self) -> usize {
        self.b.first().map_or(0, DMatrix::ncols)
    }
    /// Number of scheduling parameters `log₂(h)` (the vertex count is a power of two).
    pub fn n_params(&self) -> usize {
        self.a.len().trailing_zeros() as usize
    }
    /// Checks shapes, finiteness and that the vertex count is a power of two.
    pub fn check(&self) -> Result<(), SynthError> {
        let h = self.a.len();
        if h == 0 || !h.is_power_of_two() || self.b.len() != h {
            return Err(SynthError::Input(format!(
                "the plant needs 2^nΦ vertices with one A_n and one B_n each, got {} A and {} B matrices",
                h,
                self.b.len()
            )));
        }
        let (nx, nu) = (self.nx(), self.nu());
        for n in 0..h {
            if self.a[n].shape() != (nx, nx) || self.b[n].shape() != (nx, nu) {
                return Err(SynthError::Input(format!(
                    "vertex {}: A is {:?} and B is {:?}, expected ({nx}, {nx}) and ({nx}, {nu})",
                    n + 1,
                    self.a[n].shape(),
                    self.b[n].shape()
                )));
            }
            if !self.a[n]
                .iter()
                .chain(self.b[n].iter())
                .all(|v| v.is_finite())
            {
                return Err(SynthError::Input(format!(
                    "vertex {}: A or B has a non-finite entry",
                    n + 1
                )));
            }
        }
        if self.c.ncols() != nx || self.c_r.ncols() != nx {
            return Err(SynthError::Input(format!(
                "C is {:?} and C_r is {:?}, both need {nx} columns",
                self.c.shape(),
                self.c_r.shape()
            )));
        }
        Ok(())
    }
}

/// How the parameter-dependent LMIs are turned into finitely many.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relaxation {
    /// The standard form: one LMI per ordered vertex pair `(j₁, j₂) ∈ I(2, h)`
    /// (Eqs. (19a), (32a), (33)): `h²` LMIs.
    Pairwise,
    /// Polya's relaxation of degree `r ≥ 2` (Appendix C; Eqs. (21), (34)):
    /// one LMI per multi-index of `I⁺(r, h)`, `C(h + r − 1, r)` of them. Each
    /// is a sum of pairwise LMIs with positive multiplicities, so every design
    /// feasible in the standard form is feasible here.
    Polya(usize),
}

impl Relaxation {
    /// A short label, e.g. `Polya r = 5` or `standard (pairwise)`.
    pub fn label(&self) -> String {
        match self {
            Relaxation::Pairwise => "standard (pairwise)".into(),
            Relaxation::Polya(r) => format!("Polya r = {r}"),
        }
    }
}

/// Which main LMI (Tables 5 and 6 distinguish them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Performance {
    /// The optimal (Riccati) LMI: Eq. (19a) with `H_o`, `R_o` (RUIO) or
    /// Eq. (32a) with `H_c`, `R_c` (controller).
    Optimal,
    /// Plain quadratic stability: the same LMI without the `H`, `R` blocks
    /// (Tables 5 and 6, rows "Stability").
    Stability,
}

/// A quantity measured a posteriori that is reported, not certified
/// (interior decoupling residuals, noise gains, interior poles).
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// What was measured.
    pub label: String,
    /// The value(s).
    pub values: Vec<f64>,
    /// Units, where, how.
    pub note: String,
}

impl Measurement {
    /// A scalar measurement.
    pub fn new(label: &str, value: f64, note: &str) -> Measurement {
        Measurement {
            label: label.into(),
            values: vec![value],
            note: note.into(),
        }
    }
    /// A vector measurement.
    pub fn vector(label: &str, values: &[f64], note: &str) -> Measurement {
        Measurement {
            label: label.into(),
            values: values.to_vec(),
            note: note.into(),
        }
    }
    /// As certificate entries (`measured: …`, always `ok`: informational).
    pub fn to_margins(&self) -> Vec<Margin> {
        let note = if self.note.is_empty() {
            String::new()
        } else {
            format!(" [{}]", self.note)
        };
        if self.values.len() == 1 {
            vec![Margin {
                label: format!("measured: {}{note}", self.label),
                value: self.values[0],
                ok: true,
            }]
        } else {
            self.values
                .iter()
                .enumerate()
                .map(|(i, &v)| Margin {
                    label: format!("measured: {} #{}{note}", self.label, i + 1),
                    value: v,
                    ok: true,
                })
                .collect()
        }
    }
}

/// Solver status and timings of one synthesis (seconds).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SolveInfo {
    /// Clarabel's status.
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Scalar unknowns.
    pub n_scalars: usize,
    /// Rows of the conic constraint matrix.
    pub rows: usize,
    /// Building the problem (this module and lmi-core's expressions).
    pub build_time: f64,
    /// lmi-core's lowering to Clarabel's form.
    pub model_time: f64,
    /// Clarabel's setup.
    pub setup_time: f64,
    /// Clarabel's iterations.
    pub solve_time: f64,
    /// Clarabel's own reported solve time.
    pub clarabel_time: f64,
    /// lmi-core's a-posteriori verification.
    pub verify_time: f64,
    /// Whether Clarabel stopped at reduced accuracy.
    pub reduced_accuracy: bool,
    /// `Some(δ)`: Clarabel's first solve ended in `NumericalError` and the
    /// kept one is the retry with static regularisation δ
    /// ([`SolverSettings::numerical_error_retry`]); gains.json records it in
    /// the certificate's `pole_checks` ("measured: solver retried …").
    pub numerical_error_retry: Option<f64>,
    /// The interior-point method whose point was kept
    /// ([`lmi_core::Backend::Schur`] or [`lmi_core::Backend::Clarabel`];
    /// under the default [`lmi_core::Backend::Auto`], Clarabel means the
    /// Schur solve fell back).
    pub backend: lmi_core::Backend,
}

impl SolveInfo {
    /// Adds the timings and iterations of another solve of the same problem
    /// (the RUIO's self-scaling passes); status and sizes stay this one's.
    pub fn accumulate(&mut self, other: &SolveInfo) {
        self.iterations += other.iterations;
        self.build_time += other.build_time;
        self.model_time += other.model_time;
        self.setup_time += other.setup_time;
        self.solve_time += other.solve_time;
        self.clarabel_time += other.clarabel_time;
        self.verify_time += other.verify_time;
    }
}

pub(crate) fn lmi_err(problem: &str, source: lmi_core::Error) -> SynthError {
    SynthError::Lmi {
        problem: problem.into(),
        source,
    }
}

/// Solves and verifies; an infeasible or failed solve is a typed error.
///
/// With `settings.refinement_fallback` and `settings.iterative_refinement`
/// the problem is first solved without Clarabel's iterative refinement of
/// the KKT solves, and that point is kept if lmi-core's verification passes
/// (on the TIAGo head 17 % (RUIO) and 28 % (shifting controller) less CPU at
/// the same iteration counts ±3, γ within 5e-7: docs/performance.md,
/// "Synthesis speed"); otherwise (not solved, or a point that fails
/// verification) it is solved again with the refinement, and the iterations
/// and times of a solved-but-rejected first attempt are added to that
/// solve's.
pub(crate) fn solve_problem(
    p: &Problem,
    problem: &str,
    formulation: &str,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
    relax: &str,
) -> Result<(Solution, VerifyReport, SolveInfo), SynthError> {
    // One solve with `attempt`'s settings, then verification.
    let solve_once = |attempt: &SolverSettings| -> Result<_, SynthError> {
        let res = p.solve(attempt).map_err(|e| lmi_err(problem, e))?;
        let stats = res.stats().clone();
        let mut info = SolveInfo {
            status: stats.status.clone(),
            iterations: stats.iterations,
            n_scalars: p.n_scalars(),
            rows: stats.rows,
            model_time: stats.model_time,
            setup_time: stats.setup_time,
            solve_time: stats.solve_time,
            clarabel_time: stats.clarabel_time,
            numerical_error_retry: stats.numerical_error_retry,
            backend: stats.backend,
            ..SolveInfo::default()
        };
        let sol = match res {
            SolveResult::Solved(sol) => sol,
            other => {
                return Err(SynthError::Infeasible {
                    problem: problem.into(),
                    formulation: formulation.into(),
                    status: other.to_string(),
                    relax: relax.into(),
                })
            }
        };
        info.reduced_accuracy = sol.reduced_accuracy();
        let t = Instant::now();
        let report = p.verify(&sol, tol).map_err(|e| lmi_err(problem, e))?;
        info.verify_time = t.elapsed().as_secs_f64();
        Ok((sol, report, info))
    };
    let mut spent = None;
    if settings.iterative_refinement && settings.refinement_fallback {
        let fast = SolverSettings {
            iterative_refinement: false,
            ..settings.clone()
        };
        match solve_once(&fast) {
            Ok(r) if r.1.passed() => return Ok(r),
            Ok((_, _, info)) => spent = Some(info),
            Err(_) => {}
        }
    }
    let (sol, report, mut info) = solve_once(settings)?;
    if let Some(s) = spent {
        info.accumulate(&s);
    }
    Ok((sol, report, info))
}

/// A certificate from lmi-core's verification: per constraint `λmax` of a
/// `≺ 0` LMI, `−λmin` of a `≻ 0` LMI (so negative = satisfied for both), or
/// the max-abs residual of an equality.
pub(crate) fn cert_from_report(
    problem: &str,
    formulation: &str,
    report: &VerifyReport,
    info: Option<&SolveInfo>,
) -> Certificate {
    let mut margins = Vec::with_capacity(report.checks.len());
    let mut worst_lmi = f64::NEG_INFINITY;
    let mut worst_eq = 0.0f64;
    for c in &report.checks {
        let value = match c.sense {
            lmi_core::Sense::Zero => {
                worst_eq = worst_eq.max(c.value);
                c.value
            }
            _ => {
                worst_lmi = worst_lmi.max(-c.margin);
                -c.margin
            }
        };
        margins.push(Margin {
            label: c.label.clone(),
            value,
            ok: c.passed,
        });
    }
    let mut pole_checks = vec![Margin {
        label: format!("measured: formulation {formulation}"),
        value: report.checks.len() as f64,
        ok: true,
    }];
    if let Some(i) = info {
        pole_checks.push(Margin {
            label: format!(
                "measured: solver {}{} (value: interior-point iterations)",
                i.status,
                if i.reduced_accuracy {
                    " (reduced accuracy)"
                } else {
                    ""
                },
            ),
            value: f64::from(i.iterations),
            ok: true,
        });
        if let Some(delta) = i.numerical_error_retry {
            pole_checks.push(Margin {
                label:
                    "measured: solver retried after Clarabel NumericalError with a larger static \
                        regularisation (value: the regularisation)"
                        .into(),
                value: delta,
                ok: true,
            });
        }
    }
    Certificate {
        problem: problem.into(),
        worst_lmi: if worst_lmi.is_finite() {
            worst_lmi
        } else {
            0.0
        },
        worst_equality: worst_eq,
        certified: report.passed(),
        margins,
        pole_checks,
    }
}

/// `Ok` if the certificate passed, else [`SynthError::NotCertified`] naming
/// the first failed check.
pub(crate) fn require_certified(c: &Certificate, formulation: &str) -> Result<(), SynthError> {
    if c.certified {
        return Ok(());
    }
    let detail = c
        .margins
        .iter()
        .chain(&c.pole_checks)
        .find(|m| !m.ok)
        .map(|m| format!("`{}` has value {:.3e}", m.label, m.value))
        .unwrap_or_else(|| "a check failed".into());
    Err(SynthError::NotCertified {
        problem: c.problem.clone(),
        formulation: formulation.into(),
        detail,
    })
}
