//! The optimal Robust Unknown Input Observer (Sec. 4, Proposition 1,
//! Eqs. 15–21, 35).
//!
//! # Observer and error dynamics
//!
//! `z(k+1) = Σ μ_n [N_n z + G_n u + L_n y]`, `x̂ = z − E y` (Eq. 16, with
//! `z = x̂ + E y`). With `P_n = I + E_n C`, `K_n = X_n⁻¹ W_n` and the gains of
//! Eq. (20) — `G_n = P_n B_n`, `N_n = P_n A_n − K_n C`, `L_n = K_n − N_n E_n`
//! — the error `ẽ = P x − z` obeys `ẽ(k+1) = N ẽ(k) − L v(k) + P w(k)` at a
//! frozen vertex, independently of the unknown input `f` (`R_n = B_n`), once
//! `P_n B_n = 0` (Eq. 19b); `e = x − x̂ = ẽ + E v` (`v` the sensor noise).
//!
//! # One E or one per vertex
//!
//! Eq. (16b) prints a single E, Eq. (20a) `E = X_n⁻¹ S_n` and Table 6 counts
//! one equality per vertex. [`ObserverFormulation::PerVertex`] (the default)
//! designs `E_n` per vertex, interpolated at run time as `E(μ) = Σ μ_n E_n`.
//! Then `(I + E(μ) C) B(Φ) = Σ_{n,m} μ_n μ_m (I + E_n C) B_m` is zero at the
//! vertices only; [`RuioDesign::diagnostics`] measures it inside the polytope.
//! [`ObserverFormulation::SingleE`] uses a common `X` and `S` (so `E = X⁻¹S`
//! is one matrix, linearly) and first checks the existence condition
//! `rank(C R) = rank(R)` for `R = [B₁ … B_h]`; when it fails (the TIAGo head:
//! 3 < 4) the design is reported infeasible without solving.
//!
//!
//! # Files
//!
//! `scaling.rs`: the coordinates the SDP is solved in and the self-scaling
//! loop; `decoupling.rs`: Eq. (19b) and its exact elimination; `lmis.rs`:
//! the problem of Eqs. (19a)/(21), (19c), (35) and its verification at a
//! given point; `checks.rs`: the a-posteriori measurements of a solved
//! observer.

mod checks;
mod decoupling;
mod lmis;
mod scaling;

pub(crate) use checks::{check_ruio, interior_points};
pub use decoupling::{decoupling_basis, single_e_ranks, unknown_input_matrix, Decoupling};
pub use lmis::{build_ruio, verify_ruio, RuioProblem};
pub(crate) use scaling::synthesize_ruio_named;
pub use scaling::{synthesize_ruio, RuioScaling};

use super::common::{
    cert_from_report, lmi_err, solve_problem, Measurement, Performance, PlantData, Relaxation,
    SolveInfo,
};
use super::error::SynthError;
use super::linalg;
use lmi_core::{Expr, SolverSettings, VerifyTolerances};
use lpv_model::design::ObserverFormulation;
use lpv_runtime::gains::{Certificate, Disc};
use nalgebra::DMatrix;

/// Everything the RUIO synthesis needs besides the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct RuioSpec {
    /// Process-noise weight `Q_o` (n_x × n_x, symmetric ⪰ 0).
    pub q_o: DMatrix<f64>,
    /// Sensor-noise weight `R_o` (n_y × n_y, symmetric ≻ 0; Table 4).
    pub r_o: DMatrix<f64>,
    /// The observer's D-region (35); `None` drops the pole constraint.
    pub region: Option<Disc>,
    /// Pairwise (19a) or Polya sums (21).
    pub relaxation: Relaxation,
    /// Kalman-optimal (19a) or plain stability (no `H_o`, `R_o` blocks; Table 6's "Stability" row).
    pub performance: Performance,
    /// `E_n` per vertex or a single `E`.
    pub formulation: ObserverFormulation,
    /// Coordinates the SDP is solved in.
    pub scaling: RuioScaling,
    /// Decoupling (19b) as equalities (as printed) or eliminated (default).
    pub decoupling: Decoupling,
    /// The columns of `B_n` that form the unknown-input matrix `R_n` of
    /// Eq. (15) and are decoupled by (19b), in increasing order: every column
    /// is the paper's `R_n = B_n`; see [`lpv_model::design::UnknownInput`]
    /// for why a design may decouple fewer. The known input enters through
    /// `G_n = (I + E_n C) B_n`, which is zero only on the decoupled columns.
    pub unknown_input: Vec<usize>,
    /// Strictness margin ε of the `≺ 0` / `≻ 0` constraints (`F ≼ −εI`),
    /// applied in the coordinates the problem is solved in.
    pub margin: f64,
}

/// A solved, certified RUIO.
#[derive(Debug, Clone)]
pub struct RuioDesign {
    /// `E_n` (n_x × n_y) per vertex (all equal for a single E).
    pub e: Vec<DMatrix<f64>>,
    /// `N_n` (n_x × n_x).
    pub n: Vec<DMatrix<f64>>,
    /// `G_n = (I + E_n C) B_n` (n_x × n_u).
    pub g: Vec<DMatrix<f64>>,
    /// `L_n = K_n − N_n E_n` (n_x × n_y).
    pub l: Vec<DMatrix<f64>>,
    /// `K_n = X_n⁻¹ W_n` (n_x × n_y), original coordinates.
    pub k: Vec<DMatrix<f64>>,
    /// `X_n` in original coordinates (Lyapunov matrices; `P_n = X_n⁻¹`).
    pub x: Vec<DMatrix<f64>>,
    /// γ_o in original coordinates: the bound `P_n ≺ γ_o I` of (19c) on the
    /// estimation-error covariance. For [`Performance::Stability`], which has
    /// no covariance, the bound on the condition number of the scaled
    /// Lyapunov matrices (`I ≼ X̃_n ≼ γ I`) instead.
    pub gamma: f64,
    /// The region imposed (if any).
    pub region: Option<Disc>,
    /// The formulation label.
    pub formulation: String,
    /// The a-posteriori certificate (problem `ruio`).
    pub certificate: Certificate,
    /// Measurements inside the polytope: decoupling residuals, noise gains,
    /// interior poles (also in the certificate).
    pub diagnostics: Vec<Measurement>,
    /// Solver status and timings.
    pub solve: SolveInfo,
}

/// The formulation label of a spec.
pub fn formulation_label(spec: &RuioSpec) -> String {
    let f = match spec.formulation {
        ObserverFormulation::PerVertex => "per_vertex",
        ObserverFormulation::SingleE => "single_e",
    };
    let p = match spec.performance {
        Performance::Optimal => "Kalman-optimal",
        Performance::Stability => "stability only",
    };
    let r = if spec.unknown_input.is_empty() {
        "no torque decoupled".to_string()
    } else {
        let cols: Vec<String> = spec
            .unknown_input
            .iter()
            .map(|j| (j + 1).to_string())
            .collect();
        format!("R_n = columns [{}] of B_n", cols.join(", "))
    };
    format!("{f}, {}, {p}, {r}", spec.relaxation.label())
}

/// What to relax when the observer is infeasible.
const RUIO_RELAX: &str =
    "raise observer.polya_r, widen the observer disc (observer.region or a smaller \
                          observer.speed_factor), or use formulation = \"per_vertex\"";

/// The inputs of one RUIO synthesis: the plant, the observer's spec, the
/// solver settings, the verification tolerances, and the name of its solver
/// problems in progress reports. The self-scaling loop varies the spec, the
/// settings and the name of one job (`RuioJob { spec: &trial, ..job }`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct RuioJob<'a> {
    /// The plant (vertices, C, noise).
    pub(crate) plant: &'a PlantData,
    /// The observer to synthesise.
    pub(crate) spec: &'a RuioSpec,
    /// The solver's settings.
    pub(crate) settings: &'a SolverSettings,
    /// lmi-core's verification tolerances.
    pub(crate) tol: &'a VerifyTolerances,
    /// The solver problems' name in progress reports.
    pub(crate) name: &'a str,
}

/// One solve of the RUIO in the coordinates of `spec.scaling`.
fn synthesize_ruio_once(job: RuioJob<'_>) -> Result<RuioDesign, SynthError> {
    let RuioJob {
        plant,
        spec,
        settings,
        tol,
        name,
    } = job;
    let formulation = formulation_label(spec);
    if spec.formulation == ObserverFormulation::SingleE {
        plant.check()?;
        let (rcr, rr) = single_e_ranks(plant, &spec.unknown_input);
        if rcr < rr {
            return Err(SynthError::Infeasible {
                problem: "ruio".into(),
                formulation,
                status: format!(
                    "not solved: no single E decouples every B_n, the existence condition rank(C [B_1 … B_h]) = \
                     rank([B_1 … B_h]) fails ({rcr} < {rr})"
                ),
                relax: "use formulation = \"per_vertex\" (one E_n per vertex)".into(),
            });
        }
    }
    let t0 = std::time::Instant::now();
    let mut rp = build_ruio(plant, spec)?;
    rp.problem.set_name(name);
    let build_time = t0.elapsed().as_secs_f64();
    let (sol, report, mut info) =
        solve_problem(&rp.problem, "ruio", &formulation, settings, tol, RUIO_RELAX)?;
    info.build_time = build_time;
    let ev = |ex: &Expr| sol.value(ex).map_err(|e| lmi_err("ruio", e));
    let (nx, h) = (plant.nx(), plant.a.len());
    let tm = linalg::diag(&rp.t);
    let tinv = linalg::diag(&rp.t.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let dinv = linalg::diag(&rp.d.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let gamma = match spec.performance {
        Performance::Optimal => sol.scalar(&rp.gamma).map_err(|e| lmi_err("ruio", e))? / rp.cost,
        // the condition-number bound of the scaled X̃_n (see `build_ruio`)
        Performance::Stability => sol.scalar(&rp.gamma).map_err(|e| lmi_err("ruio", e))?,
    };
    let eye = DMatrix::<f64>::identity(nx, nx);
    let mut out = RuioDesign {
        e: vec![],
        n: vec![],
        g: vec![],
        l: vec![],
        k: vec![],
        x: vec![],
        gamma,
        region: spec.region,
        formulation: formulation.clone(),
        certificate: cert_from_report("ruio", &formulation, &report, Some(&info)),
        diagnostics: vec![],
        solve: info,
    };
    for n in 0..h {
        let xs = ev(&rp.x[n])?;
        let xs = (&xs + xs.transpose()) * 0.5;
        let ss = ev(&rp.s[n])?;
        let ws = ev(&rp.w[n])?;
        let fail = || SynthError::NotCertified {
            problem: "ruio".into(),
            formulation: formulation.clone(),
            detail: format!("X_{} is singular at the solution", n + 1),
        };
        let e_s = linalg::solve(&xs, &ss).ok_or_else(fail)?;
        let k_s = linalg::solve(&xs, &ws).ok_or_else(fail)?;
        let e_n = &tm * e_s * &dinv;
        let k_n = &tm * k_s * &dinv;
        let p_n = &eye + &e_n * &plant.c;
        let n_n = &p_n * &plant.a[n] - &k_n * &plant.c;
        let l_n = &k_n - &n_n * &e_n;
        out.g.push(&p_n * &plant.b[n]);
        out.x.push(&tinv * xs * &tinv * rp.cost);
        out.e.push(e_n);
        out.n.push(n_n);
        out.l.push(l_n);
        out.k.push(k_n);
    }
    check_ruio(plant, spec, &mut out);
    Ok(out)
}

impl RuioDesign {
    /// `Ok` if the certificate passed, else [`SynthError::NotCertified`]
    /// naming the first failed check.
    pub fn require_certified(&self) -> Result<(), SynthError> {
        super::common::require_certified(&self.certificate, &self.formulation)
    }
}
