//! The coordinates the RUIO problem is solved in, and the self-scaling loop
//! of [`synthesize_ruio`].
//!
//! # Scaled coordinates
//!
//! `Q_o`, `R_o` are ~1e-8 for the head, so `R_o⁻¹` ~ 1e8 and the SDP is badly
//! conditioned. The problem is solved in exactly transformed coordinates:
//! cost scaling `c` (`Q_o, R_o → cQ_o, cR_o` maps `P → cP`, the gains are
//! unchanged), diagonal state scaling `x = T x̃` and output scaling
//! `y = D ỹ`: `Ã = T⁻¹AT`, `B̃ = T⁻¹B` (columns normalised, which leaves
//! (19b) unchanged), `C̃ = D⁻¹CT`, `Q̃ = cT⁻¹Q_oT⁻¹`, `R̃ = cD⁻¹R_oD⁻¹`.
//! Then `X̃ = T X T / c`, `Ẽ = T⁻¹ E D`, `K̃ = T⁻¹ K D`, and (19c) becomes
//! `[[γ̃ I, T], [T, X̃_n]] ≻ 0` with `γ̃ = c γ_o` — the same bound on `P` in
//! original coordinates. The gains are mapped back exactly:
//! `E = T Ẽ D⁻¹`, `K = T K̃ D⁻¹`. [`RuioScaling::Auto`] normalises the
//! sensor noise (`D = R_o^½`, measured states in their sensor's units) and
//! scales unmeasured states by their admissible range.

use super::{formulation_label, synthesize_ruio_once, RuioDesign, RuioJob, RuioSpec};
use crate::common::{Measurement, Performance, PlantData, Relaxation, SolveInfo};
use crate::error::SynthError;
use crate::linalg;
use lmi_core::{Backend, SolverSettings, VerifyTolerances};
use nalgebra::DMatrix;

/// How the RUIO problem is scaled before solving (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub enum RuioScaling {
    /// Noise-normalised: `D = diag(√R_o,jj)`, `c = 1`; a state measured
    /// directly by output `j` (a row of C that selects it) gets `T_i = D_j`,
    /// the others (unmeasured) `T_i = state_range[i]` — their estimation
    /// error is not known before solving, and the admissible range is a safe
    /// first guess (for the head with both torques decoupled, `T_i = √Q_o,ii`
    /// leaves the SDP unsolvable). An empty `state_range` uses 1. This is
    /// the first solve's scaling; [`synthesize_ruio`] then re-solves in
    /// self-scaled coordinates from its solution.
    Auto {
        /// Half-range of each state (e.g. 3 rad/s, 1.31 rad), used for unmeasured states.
        state_range: Vec<f64>,
    },
    /// No scaling (`T = I`, `D = I`, `c = 1`): the problem as printed.
    None,
    /// Explicit factors.
    Manual {
        /// Cost scaling `c > 0`.
        cost: f64,
        /// State scaling `T` (diagonal, positive), one per state.
        state: Vec<f64>,
        /// Output scaling `D` (diagonal, positive), one per output.
        output: Vec<f64>,
    },
}

pub(super) fn scaling_factors(
    spec: &RuioSpec,
    plant_c: &DMatrix<f64>,
) -> Result<(f64, Vec<f64>, Vec<f64>), SynthError> {
    let (ny, nx) = plant_c.shape();
    let pos = |v: f64| v.is_finite() && v > 0.0;
    match &spec.scaling {
        RuioScaling::None => Ok((1.0, vec![1.0; nx], vec![1.0; ny])),
        RuioScaling::Auto { state_range } => {
            let d: Vec<f64> = (0..ny)
                .map(|j| spec.r_o[(j, j)])
                .map(|r| if pos(r) { r.sqrt() } else { 1.0 })
                .collect();
            let c = &plant_c;
            let t = (0..nx)
                .map(|i| {
                    // an output row that is a pure selector of state i
                    let sel = (0..ny).find(|&j| {
                        (0..nx).all(|k| {
                            if k == i {
                                c[(j, k)] != 0.0
                            } else {
                                c[(j, k)] == 0.0
                            }
                        })
                    });
                    match sel {
                        Some(j) => d[j] / c[(j, i)].abs(),
                        None => state_range
                            .get(i)
                            .copied()
                            .filter(|&v| pos(v))
                            .unwrap_or(1.0),
                    }
                })
                .collect();
            Ok((1.0, t, d))
        }
        RuioScaling::Manual {
            cost,
            state,
            output,
        } => {
            if !pos(*cost)
                || state.len() != nx
                || output.len() != ny
                || !state.iter().chain(output).all(|&v| pos(v))
            {
                return Err(SynthError::Input(format!(
                    "RUIO scaling: cost {cost} must be positive, state scaling needs {nx} and output scaling {ny} positive entries \
                     (got {} and {})",
                    state.len(),
                    output.len()
                )));
            }
            Ok((*cost, state.clone(), output.clone()))
        }
    }
}

/// Symmetric square root of a symmetric PSD matrix (eigen-decomposition;
/// negative eigenvalues from rounding are clipped to zero).
pub(super) fn sym_sqrt(m: &DMatrix<f64>) -> DMatrix<f64> {
    let s = (m + m.transpose()) * 0.5;
    let e = s.symmetric_eigen();
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

/// Most self-scaled solves after the first one ([`RuioScaling::Auto`]).
const MAX_RESCALES: usize = 3;

/// Self-scaling has converged when no factor of the next coordinates
/// (`c`, `T_i`) differs from those solved in by more than this ratio.
const SCALE_RATIO_TOL: f64 = 1.5;

/// The self-scaled coordinates of a solved RUIO: cost `c = 1/γ_o` (so
/// `γ̃ ≈ 1`), `T_i = √(c max_n P_n,ii)` with `P_n = X_n⁻¹` (so the scaled
/// Lyapunov matrices are near the identity) and `D_j = √c D⁰_j` for the
/// first-guess output scaling `D⁰` (so `R̃_o` keeps its unit diagonal).
/// `None` if the solution gives no positive finite scale.
pub(super) fn self_scaling(design: &RuioDesign, d0: &[f64]) -> Option<(f64, Vec<f64>, Vec<f64>)> {
    let nx = design.x.first()?.nrows();
    let mut t = vec![0.0f64; nx];
    for x in &design.x {
        let p = linalg::inverse(x)?;
        for (i, ti) in t.iter_mut().enumerate() {
            *ti = ti.max(p[(i, i)]);
        }
    }
    let c = 1.0 / design.gamma;
    if !(c.is_finite() && c > 0.0 && t.iter().all(|v| v.is_finite() && *v > 0.0)) {
        return None;
    }
    Some((
        c,
        t.iter().map(|v| (v * c).sqrt()).collect(),
        d0.iter().map(|v| v * c.sqrt()).collect(),
    ))
}

/// Largest ratio (≥ 1) between corresponding factors of two scalings.
fn scale_ratio(a: &(f64, Vec<f64>, Vec<f64>), b: &(f64, Vec<f64>, Vec<f64>)) -> f64 {
    std::iter::once((a.0, b.0))
        .chain(a.1.iter().copied().zip(b.1.iter().copied()))
        .map(|(x, y)| (x / y).max(y / x))
        .fold(1.0, f64::max)
}

/// Builds, solves, maps back, and certifies the RUIO. An infeasible problem
/// is an error; a solved one is returned with its certificate, which may
/// have failed ([`RuioDesign::require_certified`]).
///
/// With [`RuioScaling::Auto`] (and the optimal criterion) the problem is
/// solved in self-scaled coordinates (see `self_scaling`: the scaled
/// Lyapunov matrices and γ̃ near one). The scaling comes from a cheap first
/// solve in the first-guess coordinates of [`RuioScaling::Auto`]: the
/// pairwise relaxation (Eq. 19a, `h²` LMIs) when it has fewer LMIs than
/// Polya's `C(h + r − 1, r)` (the TIAGo head: 16 against 56), else the
/// requested problem itself; then the requested problem is solved in the
/// coordinates that solution gives, and solved again from its own solution
/// only while those coordinates still move by more than a factor 1.5 (at
/// most three self-scaled solves). Every solve is exact in its own
/// coordinates and certified; the best certified solve of the requested
/// relaxation is returned. Without self-scaling the optimum a solver
/// reaches depends on the first guess of the unmeasured states' scale (for
/// the TIAGo head with the tilt torque decoupled, fixed q̇₁ scales from
/// 1e-3 to 3 rad/s gave γ_o over more than a decade, all certified); with it
/// different first guesses agree (`lpv-synth/tests/synth_tiago.rs`,
/// `ruio_gamma_is_invariant_under_scaling`).
pub fn synthesize_ruio(
    plant: &PlantData,
    spec: &RuioSpec,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
) -> Result<RuioDesign, SynthError> {
    synthesize_ruio_named(RuioJob {
        plant,
        spec,
        settings,
        tol,
        name: "ruio",
    })
}

/// The first solve, for the scaling only. With [`Backend::Auto`] its point
/// is taken from the Schur backend as soon as that solves it, without
/// lmi-core's `verify` gate of `Auto` (the point is no certificate: it only
/// sets the coordinates of the requested problem, whose solves are verified
/// as always); if the Schur solve fails, the solve is repeated with `Auto`.
/// On the TIAGo head the Schur point of this pairwise problem has entries up
/// to 6.5e4 and LMI margins (1.13e-6) below `verify`'s noise floor
/// (1.68e-6), so `Auto` alone would solve it again with Clarabel
/// (docs/performance.md, "The Schur-complement backend").
fn scaling_solve(job: RuioJob<'_>) -> Result<RuioDesign, SynthError> {
    if job.settings.backend == Backend::Auto {
        let schur = SolverSettings {
            backend: Backend::Schur,
            ..job.settings.clone()
        };
        if let Ok(d) = synthesize_ruio_once(RuioJob {
            settings: &schur,
            ..job
        }) {
            return Ok(d);
        }
    }
    synthesize_ruio_once(job)
}

/// [`synthesize_ruio`] with the solver problems named `name` (and
/// `name (scaling)` for the first solve) in progress reports, e.g. one
/// block of a decomposed synthesis ([`crate::blocks`]).
pub(crate) fn synthesize_ruio_named(job: RuioJob<'_>) -> Result<RuioDesign, SynthError> {
    let RuioJob {
        plant, spec, name, ..
    } = job;
    // Self-scaling needs the covariance bound of the optimal problem.
    if !matches!(spec.scaling, RuioScaling::Auto { .. })
        || spec.performance == Performance::Stability
    {
        return synthesize_ruio_once(job);
    }
    let (_, _, d0) = scaling_factors(spec, &plant.c)?;
    // 1. The cheap first solve, for the scaling only.
    // Pairwise has h² main LMIs, Polya C(h + r − 1, r): the cheaper first.
    let h = plant.a.len();
    let pairwise_is_cheaper = match spec.relaxation {
        Relaxation::Polya(r) => h * h < lmi_core::polya_multi_indices(r, h).len(),
        Relaxation::Pairwise => false,
    };
    let (first, first_is_final) = match spec.relaxation {
        Relaxation::Polya(_) if pairwise_is_cheaper => {
            let pairwise = RuioSpec {
                relaxation: Relaxation::Pairwise,
                ..spec.clone()
            };
            let scaling_name = format!("{name} (scaling)");
            match scaling_solve(RuioJob {
                spec: &pairwise,
                name: &scaling_name,
                ..job
            }) {
                Ok(d) => (d, false),
                // Polya is less conservative: the pairwise form may be infeasible.
                Err(_) => (synthesize_ruio_once(job)?, true),
            }
        }
        _ => (synthesize_ruio_once(job)?, true),
    };
    let mut passes = 1;
    let mut total = first.solve.clone();
    let mut from = first;
    let mut best = first_is_final.then(|| from.clone());
    // 2. The requested problem in self-scaled coordinates.
    for _ in 0..MAX_RESCALES {
        let Some(scale) = self_scaling(&from, &d0) else {
            break;
        };
        let trial = RuioSpec {
            scaling: RuioScaling::Manual {
                cost: scale.0,
                state: scale.1.clone(),
                output: scale.2.clone(),
            },
            ..spec.clone()
        };
        let next = match synthesize_ruio_once(RuioJob {
            spec: &trial,
            ..job
        }) {
            Ok(n) => n,
            Err(e) if best.is_none() => return Err(e),
            Err(_) => break,
        };
        passes += 1;
        total.accumulate(&next.solve);
        let converged =
            self_scaling(&next, &d0).is_some_and(|s| scale_ratio(&s, &scale) <= SCALE_RATIO_TOL);
        let better = match &best {
            None => true,
            Some(b) => {
                next.certificate.certified && (!b.certificate.certified || next.gamma < b.gamma)
            }
        };
        if better {
            best = Some(next.clone());
        }
        from = next;
        if converged {
            break;
        }
    }
    let Some(mut best) = best else {
        return Err(SynthError::NotCertified {
            problem: "ruio".into(),
            formulation: formulation_label(spec),
            detail: "the first solve gave no positive finite self-scaling".into(),
        });
    };
    let m = Measurement::new(
        "RUIO solves (pairwise first solve for the scaling, then self-scaled)",
        passes as f64,
        "the best certified solve of the requested relaxation is kept",
    );
    best.certificate.pole_checks.extend(m.to_margins());
    best.diagnostics.push(m);
    // Timings and iterations summed over every pass (status: the kept solve's).
    let status = std::mem::take(&mut best.solve.status);
    best.solve = SolveInfo {
        status,
        reduced_accuracy: best.solve.reduced_accuracy,
        numerical_error_retry: best.solve.numerical_error_retry,
        backend: best.solve.backend,
        ..total
    };
    Ok(best)
}
