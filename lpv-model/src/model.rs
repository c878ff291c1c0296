//! [`LpvModel`]: the polytopic quasi-LPV model of a design (Sec. 2.3–2.4, 6.1).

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
    /// Builds the model of a design: parameters and bounds, vertices, continuous
    /// and ZOH vertex matrices, outputs, and the exactness report.
    pub fn from_design(design: &Design) -> Result<LpvModel> {
        if design.model.input == InputScheme::InertiaNormalised {
            return Self::inertia_normalised(design);
        }
        let robot = &design.robot.model;
        let n = robot.nv();
        let layout = VarLayout::new(n);
        let sched = &design.scheduling;
        let lo = design.model.state_min();
        let hi = design.model.state_max();
        let center: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
        let mut eval = ModelEval::new(robot);
        // Slot values at the box centre: the constants of A/B entries.
        {
            let (qd, q) = center.split_at(n);
            eval.fill(q, qd, Needs::all())?;
        }
        let center_slots = eval.slots().to_vec();

        let (kind, user) = match &sched.mode {
            SchedulingMode::User(u) => (EmbeddingKind::User, u.clone()),
            SchedulingMode::Auto => (
                EmbeddingKind::Auto,
                Self::auto_scheduling(design, &mut eval, &lo, &hi)?,
            ),
        };
        // Optional reduction of the automatic parameters (crate::reduce).
        let (user, reduction) = match (&sched.reduce, kind) {
            (Some(spec), EmbeddingKind::Auto) => {
                let (red, mut rep) =
                    crate::reduce::reduce(&user, spec, &mut eval, &lo, &hi, &design.model.tau_max)?;
                crate::reduce::measure(
                    &user,
                    &red,
                    spec,
                    &mut eval,
                    &lo,
                    &hi,
                    &design.model.tau_max,
                    sched.bound_starts,
                    &mut rep,
                )?;
                (red, Some(rep))
            }
            _ => (user, None),
        };
        let np = user.params.len();

        // Bounds of the parameters, plus (user mode) whole blocks of the model
        // entries that A/B read, to check that those are constant.
        let mut check_blocks: Vec<Block> = Vec::new();
        if kind == EmbeddingKind::User {
            for e in user.a.iter().chain(&user.b).flatten() {
                for s in e.slots().filter(|s| *s >= np) {
                    if let Some(b) = layout.block_of(s - np) {
                        if !check_blocks.contains(&b) {
                            check_blocks.push(b);
                        }
                    }
                }
            }
        }
        let check_slots: Vec<usize> = check_blocks
            .iter()
            .flat_map(|&b| {
                let (r, c) = layout.shape(b);
                let o = layout.offset(b);
                o..o + r * c
            })
            .collect();
        let param_exprs: Vec<Expr> = user.params.iter().map(|p| p.compiled.clone()).collect();
        let needs_params = Needs::of(&layout, &param_exprs, 0);
        let needs_check = Needs::of(
            &layout,
            &check_slots
                .iter()
                .map(|&s| Expr::slot(s, ""))
                .collect::<Vec<_>>(),
            0,
        );
        let needs = Needs {
            mass: needs_params.mass || needs_check.mass,
            inverse: needs_params.inverse || needs_check.inverse,
            paper_bc: needs_params.paper_bc || needs_check.paper_bc,
            gravity: needs_params.gravity || needs_check.gravity,
            coriolis: needs_params.coriolis || needs_check.coriolis,
        };
        let n_out = np + check_slots.len();
        let mut f = |x: &[f64], out: &mut [f64]| -> Result<()> {
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            let s = eval.slots();
            for (o, e) in out.iter_mut().zip(&param_exprs) {
                *o = e.eval(s);
            }
            for (o, &k) in out[np..].iter_mut().zip(&check_slots) {
                *o = s[k];
            }
            Ok(())
        };
        let (ranges, stats): (Vec<FunctionRange>, BoundStats) = bound_functions(
            &lo,
            &hi,
            n_out,
            sched.bound_samples,
            sched.bound_starts,
            &mut f,
        )?;

        // Constant-entry check (user mode).
        if kind == EmbeddingKind::User {
            for (k, &slot) in check_slots.iter().enumerate() {
                let r = &ranges[np + k];
                let block = layout.block_of(slot).unwrap_or(Block::M);
                let scale = block_scale(&layout, block, &center_slots).max(f64::MIN_POSITIVE);
                let spread = r.max.value - r.min.value;
                if spread > sched.constant_tol * scale.max(r.max.value.abs()).max(r.min.value.abs())
                {
                    // Find the first entry that reads it, for the message.
                    let name = layout.name_of(slot);
                    for (mch, mat) in [('a', &user.a), ('b', &user.b)] {
                        for (i, row) in mat.iter().enumerate() {
                            for (j, e) in row.iter().enumerate() {
                                if e.slots().any(|s| s == np + slot) {
                                    return Err(design.key_error(
                                        Design::entry_key(mch, i, j),
                                        format!(
                                            "`{}` reads `{name}`, which is not constant over the state box (it ranges over [{:.6e}, {:.6e}]); an A/B entry may only use scheduling parameters and constant model entries — define a parameter for it",
                                            e.source(),
                                            r.min.value,
                                            r.max.value
                                        ),
                                    ));
                                }
                            }
                        }
                    }
                }
            }
        }

        let mut params: Vec<SchedulingParam> = Vec::with_capacity(np);
        for (i, (p, r)) in user.params.iter().zip(&ranges).enumerate() {
            if !(r.min.value.is_finite() && r.max.value.is_finite()) {
                return Err(design.key_error(
                    format!("scheduling.param[{i}].expr"),
                    format!(
                        "parameter `{}` = `{}` is not finite everywhere on the state box",
                        p.name, p.expr
                    ),
                ));
            }
            let (min, max) = match p.bounds {
                None => (r.min.value, r.max.value),
                Some([lo_b, hi_b]) => {
                    let slack = 1e-9 * r.min.value.abs().max(r.max.value.abs());
                    if lo_b > r.min.value + slack || hi_b < r.max.value - slack {
                        return Err(design.key_error(
                            format!("scheduling.param[{i}].bounds"),
                            format!(
                                "[{lo_b}, {hi_b}] does not contain the range of `{}` over the state box, [{:.6e}, {:.6e}]: the polytope must contain every reachable Φ",
                                p.expr, r.min.value, r.max.value
                            ),
                        ));
                    }
                    (lo_b, hi_b)
                }
            };
            params.push(SchedulingParam {
                name: p.name.clone(),
                expr: p.expr.clone(),
                min,
                max,
                computed_min: r.min.value,
                computed_max: r.max.value,
                argmin: r.min.point.clone(),
                argmax: r.max.point.clone(),
            });
        }
        let polytope = Polytope::new(
            params.iter().map(|p| p.min).collect(),
            params.iter().map(|p| p.max).collect(),
        )?;
        let vertices = polytope.vertices();

        let entries = MatrixExprs {
            a: user.a.clone(),
            b: user.b.clone(),
            constants: center_slots.clone(),
        };
        let mut slots = Vec::with_capacity(np + center_slots.len());
        let mut ac = Vec::with_capacity(vertices.len());
        let mut bc = Vec::with_capacity(vertices.len());
        let mut a = Vec::with_capacity(vertices.len());
        let mut b = Vec::with_capacity(vertices.len());
        for (j, w) in vertices.iter().enumerate() {
            let (ac_n, bc_n) = entries.eval(w, &mut slots);
            if ac_n.iter().chain(bc_n.iter()).any(|v| !v.is_finite()) {
                return Err(design.key_error(
                    "scheduling.a",
                    format!("A or B is not finite at vertex {} (Φ = {w:?}); does an entry divide by a parameter whose range contains 0?", j + 1),
                ));
            }
            let (a_n, b_n) = zoh(&ac_n, &bc_n, design.model.ts)?;
            ac.push(ac_n);
            bc.push(bc_n);
            a.push(a_n);
            b.push(b_n);
        }

        // Report.
        let mut warnings = Vec::new();
        let n_vertices = polytope.n_vertices();
        if n_vertices > sched.max_vertices {
            warnings.push(format!(
                "{np} scheduling parameters give 2^{np} = {n_vertices} vertices (more than scheduling.max_vertices = {}): LMI synthesis over so many vertices (and Polya multi-indices over them) is likely impractical",
                sched.max_vertices
            ));
        }
        for p in &params {
            if p.max - p.min <= 1e-12 * p.max.abs().max(p.min.abs()).max(f64::MIN_POSITIVE) {
                warnings.push(format!("parameter `{}` is constant over the state box ({:e}); it only doubles the vertices", p.name, p.min));
            }
        }
        if let Some(r) = &reduction {
            if r.do_loop_max >= 1.0 || r.do_loop_max.is_nan() {
                warnings.push(format!(
                    "the reduced model's M⁻¹ is off by so much that the disturbance observer's compensation loop diverges somewhere in the state box (ρ(I − M_red M⁻¹) up to {:.2}, needs < 1): narrow the state box or raise scheduling.reduce.keep",
                    r.do_loop_max
                ));
            }
            if r.qdd_rel_rms > 0.1 {
                warnings.push(format!(
                    "the reduction to {} of {} parameters changes q̈ by {:.1} % RMS (max {:.1} %) over the state box: raise scheduling.reduce.keep or try method = \"pca\"",
                    r.kept,
                    r.full_params,
                    100.0 * r.qdd_rel_rms,
                    100.0 * r.qdd_rel_max
                ));
            }
        }
        let mut vertex_input_min_eig = f64::INFINITY;
        let mut worst_vertex = 0;
        for (j, bc_n) in bc.iter().enumerate() {
            let v = bc_n.rows(0, n).into_owned();
            let sym = (&v + v.transpose()) * 0.5;
            let l = sym.symmetric_eigenvalues().min();
            if l < vertex_input_min_eig {
                vertex_input_min_eig = l;
                worst_vertex = j;
            }
        }
        if vertex_input_min_eig <= 0.0 {
            warnings.push(format!(
                "at vertex {} the velocity block of B (M⁻¹ there) is not positive definite (smallest eigenvalue of its symmetric part {vertex_input_min_eig:.3e}): the polytope contains models a torque accelerates backwards, and a controller robust over it may not exist; narrow the state box (with a reduction: or raise scheduling.reduce.keep)",
                worst_vertex + 1
            ));
        }
        let non_affine = non_affine_entries(&entries, &polytope, &user);
        let report = ModelReport {
            kind,
            n_params: np,
            n_vertices,
            bound_samples: stats.samples,
            bound_grid_points: stats.grid_points,
            bound_refine_evals: stats.refine_evals,
            non_affine_entries: non_affine,
            warnings,
            reduction,
            vertex_input_min_eig,
        };
        let scheduler = Scheduler::new(robot, param_exprs);
        let mut model = LpvModel {
            n_joints: n,
            joint_names: robot.joint_names().to_vec(),
            params,
            polytope,
            vertices,
            ac,
            bc,
            a,
            b,
            c: design.c(),
            c_r: design.c_r(),
            ts: design.model.ts,
            state_min: lo,
            state_max: hi,
            tau_max: design.model.tau_max.clone(),
            report,
            input: InputScheme::Torque,
            nle_compensation: false,
            v_max: vec![],
            exactness: ExactnessReport {
                samples: 0,
                seed: 0,
                embedding_max_abs: 0.0,
                continuous_row_max_abs: vec![],
                continuous_max_abs: 0.0,
                continuous_max_rel: 0.0,
                continuous_mean_rel: 0.0,
                discrete_row_max_abs: vec![],
                discrete_max_abs: 0.0,
                discrete_max_rel: 0.0,
                discrete_equivalent_torque: 0.0,
                worst_state: vec![],
                clamped_samples: 0,
                max_clamp_excursion: 0.0,
            },
            entries,
            scheduler,
        };
        model.exactness = model.exactness_report(sched.exactness_samples, sched.exactness_seed)?;
        Ok(model)
    }

    /// The model of an inertia-normalised design (`[model] input =
    /// "inertia_normalised"`): with `τ = M(q̂) v + G(q̂) [+ n(q̂, q̂̇)] − τ̂_F`
    /// the dynamics in `v` are, up to the estimation errors, N decoupled
    /// double integrators `q̈ = v`: `A^c = [[0, 0], [I, 0]]`, `B^c = [I; 0]`
    /// in `x = [q̇; q]` (Eq. 3's ordering), ZOH-exact at Ts
    /// (`A = [[I, 0], [Ts I, I]]`, `B = [Ts I; Ts²/2 I]`). No scheduling
    /// parameter: one vertex whatever N. The exactness report measures
    /// what the model leaves out at random states and inputs `v` within
    /// `controller.d_r` (see [`LpvModel::exactness_report`]).
    fn inertia_normalised(design: &Design) -> Result<LpvModel> {
        let robot = &design.robot.model;
        let n = robot.nv();
        let nx = 2 * n;
        let lo = design.model.state_min();
        let hi = design.model.state_max();
        let mut ac = DMatrix::zeros(nx, nx);
        let mut bc = DMatrix::zeros(nx, n);
        for i in 0..n {
            ac[(n + i, i)] = 1.0;
            bc[(i, i)] = 1.0;
        }
        let (a, b) = zoh(&ac, &bc, design.model.ts)?;
        let polytope = Polytope::new(vec![], vec![])?;
        let constants = vec![0.0; 0];
        let entries = MatrixExprs {
            a: (0..nx)
                .map(|i| (0..nx).map(|j| Expr::constant(ac[(i, j)])).collect())
                .collect(),
            b: (0..nx)
                .map(|i| (0..n).map(|j| Expr::constant(bc[(i, j)])).collect())
                .collect(),
            constants,
        };
        let report = ModelReport {
            kind: EmbeddingKind::Auto,
            n_params: 0,
            n_vertices: 1,
            bound_samples: 0,
            bound_grid_points: None,
            bound_refine_evals: 0,
            non_affine_entries: vec![],
            warnings: vec![],
            reduction: None,
            vertex_input_min_eig: 1.0,
        };
        let sched = &design.scheduling;
        let mut model = LpvModel {
            n_joints: n,
            joint_names: robot.joint_names().to_vec(),
            params: vec![],
            polytope,
            vertices: vec![vec![]],
            ac: vec![ac],
            bc: vec![bc],
            a: vec![a],
            b: vec![b],
            c: design.c(),
            c_r: design.c_r(),
            ts: design.model.ts,
            state_min: lo,
            state_max: hi,
            tau_max: design.model.tau_max.clone(),
            report,
            exactness: ExactnessReport {
                samples: 0,
                seed: 0,
                embedding_max_abs: 0.0,
                continuous_row_max_abs: vec![],
                continuous_max_abs: 0.0,
                continuous_max_rel: 0.0,
                continuous_mean_rel: 0.0,
                discrete_row_max_abs: vec![],
                discrete_max_abs: 0.0,
                discrete_max_rel: 0.0,
                discrete_equivalent_torque: 0.0,
                worst_state: vec![],
                clamped_samples: 0,
                max_clamp_excursion: 0.0,
            },
            input: InputScheme::InertiaNormalised,
            nle_compensation: design.model.nle_compensation,
            v_max: design.controller.d_r.clone(),
            entries,
            scheduler: Scheduler::new(robot, vec![]),
        };
        model.exactness = model.exactness_report(sched.exactness_samples, sched.exactness_seed)?;
        Ok(model)
    }

    /// The exactness report of an inertia-normalised model: at random states
    /// of the box and random inputs `|v_i| ≤ a_i` (`a` = the admissible
    /// accelerations `controller.d_r`), the torque
    /// `τ = M(q) v + G(q) [+ n(q, q̇)]` (the runtime's map at an exact
    /// estimate) is applied to the URDF dynamics and the result compared
    /// with the double integrators. With `nle_compensation` the continuous
    /// error is zero up to rounding; without, it is `−M⁻¹ n(q, q̇)`, the
    /// Coriolis/centrifugal acceleration left to the disturbance observer.
    /// The discrete rows compare one RK4 step of the true dynamics with the
    /// torque held (the ZOH the runtime applies) against `A x + B v`; that
    /// error is the frozen-`M`, frozen-`G` error of the held torque, O(Ts²).
    /// `discrete_equivalent_torque` is `M B⁺ e` at its largest, N·m.
    fn exactness_normalised(&self, samples: usize, seed: u64) -> Result<ExactnessReport> {
        let a_max = &self.v_max;
        let n = self.n_joints;
        let nx = 2 * n;
        let mut rng = SplitMix(seed);
        let mut eval = ModelEval::new(self.scheduler.clone().model_eval().model());
        let mut rep = ExactnessReport {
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
        };
        let mut qdd = vec![0.0; n];
        let pinv = self.b[0]
            .clone()
            .pseudo_inverse(1e-12)
            .map_err(|e| Error::Invalid(e.to_string()))?;
        let needs = Needs {
            mass: true,
            inverse: false,
            paper_bc: false,
            gravity: true,
            coriolis: true,
        };
        for _ in 0..samples {
            let x: Vec<f64> = (0..nx)
                .map(|i| rng.uniform(self.state_min[i], self.state_max[i]))
                .collect();
            let v: Vec<f64> = a_max.iter().map(|a| rng.uniform(-a, *a)).collect();
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            let s = eval.slots();
            let l = *eval.layout();
            let m = DMatrix::from_fn(n, n, |i, j| s[l.offset(Block::M) + i * n + j]);
            let cor = DMatrix::from_fn(n, n, |i, j| s[l.offset(Block::Cor) + i * n + j]);
            let g = DVector::from_fn(n, |i, _| s[l.offset(Block::G) + i]);
            let qdv = DVector::from_column_slice(qd);
            let vv = DVector::from_column_slice(&v);
            let mut tau = &m * &vv + &g;
            if self.nle_compensation {
                tau += &cor * &qdv;
            }
            eval.forward_dynamics(q, qd, tau.as_slice(), &mut qdd)?;
            let mut e = DVector::zeros(nx);
            for i in 0..n {
                e[i] = v[i] - qdd[i];
            }
            for i in 0..nx {
                rep.continuous_row_max_abs[i] = rep.continuous_row_max_abs[i].max(e[i].abs());
            }
            rep.embedding_max_abs = rep.embedding_max_abs.max(e.amax());
            let acc_norm = qdd
                .iter()
                .fold(0.0f64, |a, b| a.max(b.abs()))
                .max(f64::MIN_POSITIVE);
            let rel = e.amax() / acc_norm;
            rep.continuous_mean_rel += rel / samples.max(1) as f64;
            if rel > rep.continuous_max_rel {
                rep.continuous_max_rel = rel;
                rep.worst_state.clone_from(&x);
            }
            let x_next = self.rk4_step(&mut eval, &x, tau.as_slice(), 20)?;
            let xv = DVector::from_column_slice(&x);
            let xd = &self.a[0] * &xv + &self.b[0] * &vv;
            let ed = &xd - &x_next;
            for i in 0..nx {
                rep.discrete_row_max_abs[i] = rep.discrete_row_max_abs[i].max(ed[i].abs());
            }
            let step = (&x_next - &xv).amax().max(f64::MIN_POSITIVE);
            rep.discrete_max_rel = rep.discrete_max_rel.max(ed.amax() / step);
            let w = &pinv * &ed;
            rep.discrete_equivalent_torque = rep.discrete_equivalent_torque.max((&m * w).amax());
        }
        rep.continuous_max_abs = rep
            .continuous_row_max_abs
            .iter()
            .fold(0.0, |m, v| m.max(*v));
        rep.discrete_max_abs = rep.discrete_row_max_abs.iter().fold(0.0, |m, v| m.max(*v));
        Ok(rep)
    }

    /// Auto mode: candidates are the entries of `−M⁻¹C(q,q̇)` (velocity block
    /// of A^c) and of `M⁻¹` (velocity rows of B^c, one per symmetric pair).
    /// A candidate constant over the box (spread ≤ constant_tol × the block's
    /// scale) stays a constant; the others become parameters, one per distinct
    /// function (entries equal or opposite over the samples share one).
    fn auto_scheduling(
        design: &Design,
        eval: &mut ModelEval,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<UserScheduling> {
        let n = design.n_joints();
        let layout = VarLayout::new(n);
        let tol = design.scheduling.constant_tol;
        let name = |s: usize| layout.name_of(s);
        let minv = |i: usize, j: usize| layout.offset(Block::Minv) + i * n + j;
        let cor = |i: usize, j: usize| layout.offset(Block::Cor) + i * n + j;
        // Candidate (matrix, row, col, expression source).
        let mut cands: Vec<(char, usize, usize, String)> = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let terms: Vec<String> = (0..n)
                    .map(|k| format!("{}*{}", name(minv(i, k)), name(cor(k, j))))
                    .collect();
                cands.push(('a', i, j, format!("-({})", terms.join(" + "))));
            }
        }
        for i in 0..n {
            for j in i..n {
                cands.push(('b', i, j, name(minv(i, j))));
            }
        }
        let compiled: Vec<Expr> = cands
            .iter()
            .map(|(_, _, _, s)| Expr::compile(s, &mut |v| layout.resolve(v)))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| {
                Error::Invalid(format!(
                    "internal: auto-mode expression failed to compile: {e}"
                ))
            })?;
        let needs = Needs {
            mass: true,
            inverse: true,
            paper_bc: false,
            gravity: false,
            coriolis: true,
        };
        // Samples for constancy and de-duplication.
        let (samples, _) = dense_samples(lo, hi, design.scheduling.bound_samples.min(4096));
        let mut vals = vec![vec![0.0; samples.len()]; cands.len()];
        for (s, x) in samples.iter().enumerate() {
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            for (c, e) in compiled.iter().enumerate() {
                vals[c][s] = e.eval(eval.slots());
            }
        }
        let scale_a = cands
            .iter()
            .zip(&vals)
            .filter(|(c, _)| c.0 == 'a')
            .flat_map(|(_, v)| v.iter())
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let scale_b = cands
            .iter()
            .zip(&vals)
            .filter(|(c, _)| c.0 == 'b')
            .flat_map(|(_, v)| v.iter())
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(f64::MIN_POSITIVE);
        let center: Vec<f64> = lo.iter().zip(hi).map(|(a, b)| 0.5 * (a + b)).collect();
        {
            let (qd, q) = center.split_at(n);
            eval.fill(q, qd, needs)?;
        }
        let center_vals: Vec<f64> = compiled.iter().map(|e| e.eval(eval.slots())).collect();

        let mut params: Vec<crate::design::ParamDef> = Vec::new();
        let mut param_vals: Vec<usize> = Vec::new(); // candidate index of each parameter
        let mut a = vec![vec![Expr::constant(0.0); 2 * n]; 2 * n];
        let mut b = vec![vec![Expr::constant(0.0); n]; 2 * n];
        for i in 0..n {
            a[n + i][i] = Expr::constant(1.0);
        }
        for (c, (mch, i, j, src)) in cands.iter().enumerate() {
            let scale = if *mch == 'a' { scale_a } else { scale_b };
            let (mn, mx) = vals[c]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            let entry: Expr = if mx - mn <= tol * scale {
                let v = center_vals[c];
                Expr::constant(if v.abs() <= tol * scale { 0.0 } else { v })
            } else {
                // Same function as an existing parameter (or its negative)?
                let same = param_vals.iter().position(|&p| {
                    vals[p]
                        .iter()
                        .zip(&vals[c])
                        .all(|(x, y)| (x - y).abs() <= tol * scale)
                });
                let opposite = param_vals.iter().position(|&p| {
                    vals[p]
                        .iter()
                        .zip(&vals[c])
                        .all(|(x, y)| (x + y).abs() <= tol * scale)
                });
                match (same, opposite) {
                    (Some(k), _) => Expr::slot(k, &params[k].name),
                    (None, Some(k)) => {
                        Expr::compile(&format!("-{}", params[k].name), &mut |_| Ok(k))
                            .map_err(|e| Error::Invalid(format!("internal: {e}")))?
                    }
                    (None, None) => {
                        let k = params.len();
                        let pname = format!("phi{}", k + 1);
                        params.push(crate::design::ParamDef {
                            name: pname.clone(),
                            expr: src.clone(),
                            compiled: compiled[c].clone(),
                            bounds: None,
                        });
                        param_vals.push(c);
                        Expr::slot(k, &pname)
                    }
                }
            };
            if *mch == 'a' {
                a[*i][*j] = entry;
            } else {
                b[*i][*j] = entry.clone();
                b[*j][*i] = entry;
            }
        }
        // Shift constant/param slots: entries read only Φ slots (0..np) here, so
        // no model-slot offset is needed.
        Ok(UserScheduling { params, a, b })
    }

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

    /// The exactness report at `samples` random states (seeded); for an
    /// inertia-normalised model, the report of its double integrators
    /// against the URDF dynamics under the runtime's torque map.
    pub fn exactness_report(&self, samples: usize, seed: u64) -> Result<ExactnessReport> {
        if self.input == InputScheme::InertiaNormalised {
            return self.exactness_normalised(samples, seed);
        }
        let n = self.n_joints;
        let nx = 2 * n;
        let mut rng = SplitMix(seed);
        let mut sched = self.scheduler.clone();
        let mut eval = ModelEval::new(sched.model_eval().model());
        let np = self.params.len();
        let mut phi = vec![0.0; np];
        let mut mu = vec![0.0; self.polytope.n_vertices()];
        let mut slots = Vec::new();
        let mut rep = ExactnessReport {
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
        };
        let mut qdd = vec![0.0; n];
        let mut g = vec![0.0; n];
        for _ in 0..samples {
            let x: Vec<f64> = (0..nx)
                .map(|i| rng.uniform(self.state_min[i], self.state_max[i]))
                .collect();
            let u: Vec<f64> = self.tau_max.iter().map(|t| rng.uniform(-t, *t)).collect();
            let (qd, q) = x.split_at(n);
            // True continuous dynamics.
            eval.forward_dynamics(q, qd, &u, &mut qdd)?;
            let mut f_true = DVector::zeros(nx);
            for i in 0..n {
                f_true[i] = qdd[i];
                f_true[n + i] = qd[i];
            }
            // Gravity term g(x) = [−M⁻¹G; 0] and G.
            eval.fill(
                q,
                qd,
                Needs {
                    mass: true,
                    inverse: true,
                    paper_bc: false,
                    gravity: true,
                    coriolis: false,
                },
            )?;
            let s = eval.slots();
            let layout = *eval.layout();
            for i in 0..n {
                g[i] = s[layout.offset(Block::G) + i];
            }
            let mut gx = DVector::zeros(nx);
            for i in 0..n {
                gx[i] = -(0..n)
                    .map(|k| s[layout.offset(Block::Minv) + i * n + k] * g[k])
                    .sum::<f64>();
            }
            sched.scheduling(q, qd, &mut phi)?;
            let flags = self.polytope.weights(&phi, &mut mu)?;
            if !flags.is_clean() {
                rep.clamped_samples += 1;
                for (m, p) in phi.iter().enumerate() {
                    let (l, h) = (self.polytope.lower()[m], self.polytope.upper()[m]);
                    let exc = (l - p).max(p - h).max(0.0) / (h - l).max(f64::MIN_POSITIVE);
                    rep.max_clamp_excursion = rep.max_clamp_excursion.max(exc);
                }
            }
            let xv = DVector::from_column_slice(&x);
            let uv = DVector::from_column_slice(&u);
            // Quasi-LPV (direct) embedding.
            let (a_phi, b_phi) = self.entries.eval(&phi, &mut slots);
            let f_emb = &a_phi * &xv + &b_phi * &uv + &gx;
            rep.embedding_max_abs = rep.embedding_max_abs.max((&f_emb - &f_true).amax());
            // Polytopic continuous.
            let a_mu = Self::interpolate(&self.ac, &mu);
            let b_mu = Self::interpolate(&self.bc, &mu);
            let f_poly = &a_mu * &xv + &b_mu * &uv + &gx;
            let e = &f_poly - &f_true;
            for i in 0..nx {
                rep.continuous_row_max_abs[i] = rep.continuous_row_max_abs[i].max(e[i].abs());
            }
            let acc_norm = f_true.rows(0, n).amax().max(f64::MIN_POSITIVE);
            let rel = e.amax() / acc_norm;
            rep.continuous_mean_rel += rel / samples.max(1) as f64;
            if rel > rep.continuous_max_rel {
                rep.continuous_max_rel = rel;
                rep.worst_state.clone_from(&x);
            }
            // Discrete: RK4 of the true dynamics over Ts with u held.
            let x_next = self.rk4_step(&mut eval, &x, &u, 20)?;
            let ad = Self::interpolate(&self.a, &mu);
            let bd = Self::interpolate(&self.b, &mu);
            let ug = DVector::from_iterator(n, (0..n).map(|i| u[i] - g[i]));
            let xd = &ad * &xv + &bd * &ug;
            let ed = &xd - &x_next;
            for i in 0..nx {
                rep.discrete_row_max_abs[i] = rep.discrete_row_max_abs[i].max(ed[i].abs());
            }
            let step = (&x_next - &xv).amax().max(f64::MIN_POSITIVE);
            rep.discrete_max_rel = rep.discrete_max_rel.max(ed.amax() / step);
            if let Ok(pinv) = bd.clone().pseudo_inverse(1e-12) {
                rep.discrete_equivalent_torque =
                    rep.discrete_equivalent_torque.max((pinv * &ed).amax());
            }
        }
        rep.continuous_max_abs = rep
            .continuous_row_max_abs
            .iter()
            .fold(0.0, |m, v| m.max(*v));
        rep.discrete_max_abs = rep.discrete_row_max_abs.iter().fold(0.0, |m, v| m.max(*v));
        Ok(rep)
    }

    /// One RK4 step of the true dynamics over Ts with `substeps` substeps.
    fn rk4_step(
        &self,
        eval: &mut ModelEval,
        x: &[f64],
        u: &[f64],
        substeps: usize,
    ) -> Result<DVector<f64>> {
        let n = self.n_joints;
        let h = self.ts / substeps as f64;
        let mut qdd = vec![0.0; n];
        let mut f = |eval: &mut ModelEval, x: &DVector<f64>| -> Result<DVector<f64>> {
            let (qd, q) = x.as_slice().split_at(n);
            eval.forward_dynamics(q, qd, u, &mut qdd)?;
            Ok(DVector::from_iterator(
                2 * n,
                qdd.iter().copied().chain(qd.iter().copied()),
            ))
        };
        let mut xs = DVector::from_column_slice(x);
        for _ in 0..substeps {
            let k1 = f(eval, &xs)?;
            let k2 = f(eval, &(&xs + &k1 * (0.5 * h)))?;
            let k3 = f(eval, &(&xs + &k2 * (0.5 * h)))?;
            let k4 = f(eval, &(&xs + &k3 * h))?;
            xs += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        Ok(xs)
    }
}

/// Entries of A(Φ), B(Φ) that are not multi-affine in Φ: compared with their
/// multilinear interpolation Σ μ_n e(ω_n) at interior points of the box.
fn non_affine_entries(
    entries: &MatrixExprs,
    poly: &Polytope,
    user: &UserScheduling,
) -> Vec<String> {
    let np = poly.n_params();
    let nv = poly.n_vertices();
    let mut slots = Vec::new();
    let verts: Vec<(DMatrix<f64>, DMatrix<f64>)> = (0..nv)
        .map(|j| entries.eval(&poly.vertex(j), &mut slots))
        .collect();
    let mut rng = SplitMix(12345);
    let mut mu = vec![0.0; nv];
    let mut bad: Vec<String> = Vec::new();
    for _ in 0..16 {
        let phi: Vec<f64> = (0..np)
            .map(|m| rng.uniform(poly.lower()[m], poly.upper()[m]))
            .collect();
        if poly.weights(&phi, &mut mu).is_err() {
            continue;
        }
        let (a, b) = entries.eval(&phi, &mut slots);
        for (mch, m, idx) in [('A', &a, 0usize), ('B', &b, 1usize)] {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    let interp: f64 = verts
                        .iter()
                        .zip(&mu)
                        .map(|(v, w)| w * if idx == 0 { v.0[(i, j)] } else { v.1[(i, j)] })
                        .sum();
                    let scale = verts
                        .iter()
                        .map(|v| if idx == 0 { v.0[(i, j)] } else { v.1[(i, j)] })
                        .fold(m[(i, j)].abs(), |s, x| s.max(x.abs()))
                        .max(f64::MIN_POSITIVE);
                    if (interp - m[(i, j)]).abs() > 1e-9 * scale {
                        let src = if idx == 0 {
                            user.a[i][j].source()
                        } else {
                            user.b[i][j].source()
                        };
                        let label = format!("{mch}[{i}][{j}] = {src}");
                        if !bad.contains(&label) {
                            bad.push(label);
                        }
                    }
                }
            }
        }
    }
    bad
}
