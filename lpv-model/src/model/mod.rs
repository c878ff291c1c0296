//! [`LpvModel`]: the polytopic quasi-LPV model of a design (Sec. 2.3–2.4, 6.1).

mod build;
mod exactness;
mod normalised;

use crate::bounds::{bound_functions, dense_samples, BoundStats, FunctionRange};
use crate::design::{Design, InputScheme, SchedulingMode, UserScheduling};
use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::polytope::Polytope;
use crate::reduce::ReductionReport;
use crate::scheduling::{ModelEval, Needs, Scheduler};
use crate::vars::{Block, VarLayout};
use crate::zoh::zoh;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// How the scheduling parameters were chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EmbeddingKind {
    /// From the design's expressions (`mode = "user"`).
    User,
    /// Every non-constant entry of `−M⁻¹C(q,q̇)` and `M⁻¹` (`mode = "auto"`).
    Auto,
}

/// One scheduling parameter with its bounds over the state box.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SchedulingParam {
    /// Name (`phi1`, …).
    pub name: String,
    /// Expression as written (user mode) or generated (auto mode).
    pub expr: String,
    /// Lower bound φ̲ of the polytope: the computed minimum, or the design's
    /// `bounds` override.
    pub min: f64,
    /// Upper bound φ̄ of the polytope (computed, or the override).
    pub max: f64,
    /// The minimum over the state box as computed (dense sampling + refinement).
    pub computed_min: f64,
    /// The maximum over the state box as computed.
    pub computed_max: f64,
    /// State `[q̇; q]` where the minimum is attained.
    pub argmin: Vec<f64>,
    /// State `[q̇; q]` where the maximum is attained.
    pub argmax: Vec<f64>,
}

/// What was built, and warnings a user should read.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelReport {
    /// The embedding kind.
    pub kind: EmbeddingKind,
    /// Number of scheduling parameters nΦ.
    pub n_params: usize,
    /// Number of polytope vertices 2^nΦ.
    pub n_vertices: usize,
    /// Dense samples of the state box used for the bounds.
    pub bound_samples: usize,
    /// Points per coordinate of the bound grid (None: corners + Halton).
    pub bound_grid_points: Option<usize>,
    /// Evaluations of the local refinement.
    pub bound_refine_evals: usize,
    /// Entries of A(Φ), B(Φ) that are not multi-affine in Φ, e.g.
    /// `"A[0][1] = 2*phi2/phi1"`: there the polytopic model interpolates
    /// between vertices instead of reproducing A(Φ).
    pub non_affine_entries: Vec<String>,
    /// Warnings (too many vertices, degenerate parameters, …). Not printed by the library.
    pub warnings: Vec<String>,
    /// The parameter reduction (`[scheduling] reduce`) and its measured error
    /// over the state box; `None` without reduction.
    pub reduction: Option<ReductionReport>,
    /// Smallest eigenvalue, over the vertices, of the symmetric part of the
    /// continuous input matrix's velocity block (`M⁻¹` at the vertex),
    /// 1/(kg·m²). `B(μ)` is affine in μ, so a positive value means every
    /// model of the polytope accelerates each joint the way its torque
    /// pushes; a value ≤ 0 means some vertex model does not, and a
    /// controller robust over the polytope may not exist (warned). It
    /// happens where the polytope's corners combine parameter extremes no
    /// configuration reaches: after a reduction (its box over the principal
    /// components), and even for the exact automatic embedding of a 3-DoF
    /// arm over its full limits (each entry of M⁻¹ a parameter of its own).
    pub vertex_input_min_eig: f64,
}

/// Comparison of the polytopic model with the true nonlinear dynamics at
/// random states of the box and random torques within the limits.
///
/// Continuous: `f(x, u) = [M⁻¹(u − n(q, q̇)); q̇]` against
/// `Σ μ_n(Φ(x)) (A^c_n x + B^c_n u) + g(x)` with `g(x) = [−M⁻¹G(q); 0]`.
/// Discrete: one RK4-integrated step of `f` over Ts (20 substeps) from `x` with
/// `u` held, against `Σ μ_n (A_n x + B_n (u − G(q)))`, i.e. gravity treated as
/// an input torque held over the step, as the active compensation treats it.
/// The discrete error of one step has two parts: Ts times the continuous
/// interpolation error (O(Ts); zero for an exact embedding such as the
/// automatic one), and the ZOH's frozen-parameter error — Φ(x) and G(q) are
/// held over the step while the state moves — which is O(Ts²) and present
/// even for an exact continuous embedding. It is also given
/// as the equivalent input torque `B(μ)⁺ e` that a model-based disturbance
/// observer (Eq. 13) would wrongly attribute to an external force.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExactnessReport {
    /// Random states compared.
    pub samples: usize,
    /// Seed of the states.
    pub seed: u64,
    /// Max |error| of the quasi-LPV model `A(Φ(x))x + B(Φ(x))u + g(x)` itself
    /// (no polytope): the embedding's exactness, rad/s².
    pub embedding_max_abs: f64,
    /// Max |error| of the continuous polytopic model, per state row (rad/s², then rad/s).
    pub continuous_row_max_abs: Vec<f64>,
    /// Max over samples of the continuous polytopic error.
    pub continuous_max_abs: f64,
    /// Max over samples of ‖error‖∞ / ‖q̈‖∞ (continuous, polytopic).
    pub continuous_max_rel: f64,
    /// Mean over samples of the same relative error.
    pub continuous_mean_rel: f64,
    /// Max |error| of the discrete polytopic step, per state row (rad/s, then rad).
    pub discrete_row_max_abs: Vec<f64>,
    /// Max over samples of the discrete error.
    pub discrete_max_abs: f64,
    /// Max over samples of ‖e‖∞ / ‖x⁺ − x‖∞ (error relative to the step's change).
    pub discrete_max_rel: f64,
    /// Max |B(μ)⁺ e| over samples: the discrete error as an input torque, N·m.
    pub discrete_equivalent_torque: f64,
    /// The state `[q̇; q]` of the largest continuous relative error.
    pub worst_state: Vec<f64>,
    /// Samples at which Φ(x) fell outside the polytope and was clamped: the
    /// bounds missed an extreme (0 expected; otherwise raise
    /// `scheduling.bounds.samples` / `starts`).
    pub clamped_samples: usize,
    /// Largest excursion of Φ(x) beyond its bounds, relative to the
    /// parameter's range (0 when nothing was clamped).
    pub max_clamp_excursion: f64,
}

impl ExactnessReport {
    /// A report of `samples` samples (seed `seed`) over `nx` states with
    /// every error still zero, to be accumulated into.
    fn empty(samples: usize, seed: u64, nx: usize) -> ExactnessReport {
        ExactnessReport {
            samples,
            seed,
            embedding_max_abs: 0.0,
            continuous_row_max_abs: vec![0.0; nx],
            continuous_max_abs: 0.0,
            continuous_max_rel: 0.0,
            continuous_mean_rel: 0.0,
            discrete_row_max_abs: vec![0.0; nx],
            discrete_max_abs: 0.0,
            discrete_max_rel: 0.0,
            discrete_equivalent_torque: 0.0,
            worst_state: vec![0.0; nx],
            clamped_samples: 0,
            max_clamp_excursion: 0.0,
        }
    }
}

/// The polytopic discrete-time LPV model of a design: `x(k+1) = Σ μ_n(Φ)
/// (A_n x(k) + B_n u(k))` (Eq. 8), with its continuous vertices, outputs and
/// the scheduling function.
#[derive(Debug, Clone)]
pub struct LpvModel {
    /// Number of joints N (state dimension 2N, input dimension N).
    pub n_joints: usize,
    /// Joint names, base to tip.
    pub joint_names: Vec<String>,
    /// The scheduling parameters with their bounds (Eq. 4, Table 2).
    pub params: Vec<SchedulingParam>,
    /// The box of Φ.
    pub polytope: Polytope,
    /// The vertices ω_n in Eq. (10) order.
    pub vertices: Vec<Vec<f64>>,
    /// Continuous vertex matrices A^c(ω_n) (2N × 2N, state `[q̇; q]`, Eq. 3).
    pub ac: Vec<DMatrix<f64>>,
    /// Continuous vertex matrices B^c(ω_n) (2N × N).
    pub bc: Vec<DMatrix<f64>>,
    /// ZOH-discrete vertex matrices A_n = e^{A^c_n Ts}.
    pub a: Vec<DMatrix<f64>>,
    /// ZOH-discrete vertex matrices B_n = ∫₀^Ts e^{A^c_n s} ds B^c_n.
    pub b: Vec<DMatrix<f64>>,
    /// Output matrix C (`y = C x`, Eq. 14).
    pub c: DMatrix<f64>,
    /// Regulated-output matrix C_r (Eq. 23).
    pub c_r: DMatrix<f64>,
    /// Sampling time, s.
    pub ts: f64,
    /// Lower corner of the state box `[q̇; q]`.
    pub state_min: Vec<f64>,
    /// Upper corner of the state box `[q̇; q]`.
    pub state_max: Vec<f64>,
    /// Torque limits ū, N·m.
    pub tau_max: Vec<f64>,
    /// Construction report.
    pub report: ModelReport,
    /// Exactness report (with the design's sample count and seed).
    pub exactness: ExactnessReport,
    /// The model's input (`[model] input`): torque (the paper's) or the
    /// inertia-normalised acceleration `v`.
    pub input: InputScheme,
    /// `[model] nle_compensation` (inertia-normalised only).
    pub nle_compensation: bool,
    /// Inputs sampled by the inertia-normalised exactness report (rad/s²).
    v_max: Vec<f64>,
    entries: MatrixExprs,
    scheduler: Scheduler,
}

/// What a model's embedding gives, the part of an [`LpvModel`] that is not
/// read off the design: the parameters, the polytope and its vertex
/// matrices (Eq. 8), the construction report, A(Φ), B(Φ) and the scheduling
/// function.
struct Embedding {
    params: Vec<SchedulingParam>,
    polytope: Polytope,
    vertices: Vec<Vec<f64>>,
    ac: Vec<DMatrix<f64>>,
    bc: Vec<DMatrix<f64>>,
    a: Vec<DMatrix<f64>>,
    b: Vec<DMatrix<f64>>,
    report: ModelReport,
    entries: MatrixExprs,
    scheduler: Scheduler,
}

impl LpvModel {
    /// The model of `design` with the embedding `e`: the joints, C, C_r,
    /// Ts, the state box, ū and the input scheme come from the design (the
    /// NLE compensation and the sampled inputs `controller.d_r` only for an
    /// inertia-normalised one), and the exactness report is measured with
    /// the design's sample count and seed.
    fn assemble(design: &Design, e: Embedding) -> Result<LpvModel> {
        let normalised = design.model.input == InputScheme::InertiaNormalised;
        let robot = &design.robot.model;
        let sched = &design.scheduling;
        let mut model = LpvModel {
            n_joints: robot.nv(),
            joint_names: robot.joint_names().to_vec(),
            params: e.params,
            polytope: e.polytope,
            vertices: e.vertices,
            ac: e.ac,
            bc: e.bc,
            a: e.a,
            b: e.b,
            c: design.c(),
            c_r: design.c_r(),
            ts: design.model.ts,
            state_min: design.model.state_min(),
            state_max: design.model.state_max(),
            tau_max: design.model.tau_max.clone(),
            report: e.report,
            exactness: ExactnessReport::empty(0, 0, 0),
            input: design.model.input,
            nle_compensation: normalised && design.model.nle_compensation,
            v_max: if normalised {
                design.controller.d_r.clone()
            } else {
                vec![]
            },
            entries: e.entries,
            scheduler: e.scheduler,
        };
        model.exactness = model.exactness_report(sched.exactness_samples, sched.exactness_seed)?;
        Ok(model)
    }
}

/// A(Φ), B(Φ) as compiled expressions over the slots `[Φ, VarLayout]`.
#[derive(Debug, Clone)]
struct MatrixExprs {
    a: Vec<Vec<Expr>>,
    b: Vec<Vec<Expr>>,
    /// Constant model slots (box centre), appended after Φ.
    constants: Vec<f64>,
}

impl MatrixExprs {
    fn eval(&self, phi: &[f64], slots: &mut Vec<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
        slots.clear();
        slots.extend_from_slice(phi);
        slots.extend_from_slice(&self.constants);
        let r = self.a.len();
        let a = DMatrix::from_fn(r, r, |i, j| self.a[i][j].eval(slots));
        let b = DMatrix::from_fn(r, self.b[0].len(), |i, j| self.b[i][j].eval(slots));
        (a, b)
    }
}

/// Small deterministic generator (SplitMix64) for report sampling.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + u * (hi - lo)
    }
}

/// Scale of a block's entries (for "is constant" tolerances): max |value|.
fn block_scale(layout: &VarLayout, block: Block, slots: &[f64]) -> f64 {
    let (r, c) = layout.shape(block);
    let o = layout.offset(block);
    slots[o..o + r * c]
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
}

impl LpvModel {
    /// A fresh scheduling workspace: `scheduler.scheduling(q, qd, &mut phi)`
    /// evaluates Φ without allocation (each control loop keeps its own).
    pub fn scheduler(&self) -> Scheduler {
        self.scheduler.clone()
    }

    /// The shifting-parameter box Ψ ∈ [0, 1]^N (one ψ per joint, Eq. 30) whose
    /// weights ν (Eq. 28) are [`Polytope::weights`].
    pub fn shifting_polytope(&self) -> Polytope {
        // N ≤ MAX_PARAMS holds for any robot this crate builds a model for.
        Polytope::unit(self.n_joints.min(crate::polytope::MAX_PARAMS))
            .unwrap_or_else(|_| self.polytope.clone())
    }

    /// A^c(Φ), B^c(Φ) evaluated directly (not interpolated): the quasi-LPV
    /// model of Eq. (3). Allocates; for analysis.
    pub fn continuous_at(&self, phi: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        if phi.len() != self.params.len() {
            return Err(Error::Dimension {
                what: "scheduling vector Φ",
                expected: self.params.len(),
                got: phi.len(),
            });
        }
        let mut slots = Vec::new();
        Ok(self.entries.eval(phi, &mut slots))
    }

    /// Σ μ_n M_n of a list of vertex matrices. Allocates; for analysis.
    pub fn interpolate(mats: &[DMatrix<f64>], mu: &[f64]) -> DMatrix<f64> {
        let mut out = DMatrix::zeros(mats[0].nrows(), mats[0].ncols());
        for (m, w) in mats.iter().zip(mu) {
            out += m * *w;
        }
        out
    }
}
