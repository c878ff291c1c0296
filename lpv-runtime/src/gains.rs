//! The gain set that leaves synthesis and enters the runtime: the schema of
//! `gains.json`.
//!
//! Everything a controller needs at run time is here, so a `gains.json` is
//! self-contained: the discrete vertex systems, the polytopes of the
//! scheduling (Φ) and shifting (Ψ) parameters, the RUIO gains per vertex, the
//! shifting controller's gains per (vertex, region), the feedforward scaling,
//! the static comparison controllers, and the a-posteriori margins.
//!
//! Conventions: state `x = [q̇₁..q̇ₙ, q₁..qₙ]` (Eq. 3), input `u = τ` in N·m,
//! output `y = C x`, sampling time `ts` in s. Matrices are stored row-major as
//! arrays of rows (`Vec<Vec<f64>>`); [`to_dmatrix`] converts. Vertex indices
//! are 0-based in Eq. (10) order (the paper's n = index + 1).

pub use lpv_model::design::{DelayCompensation, Feedforward, InputScheme};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

fn is_false(b: &bool) -> bool {
    !*b
}

/// A matrix as an array of rows (row-major), the JSON form.
pub type Rows = Vec<Vec<f64>>;

/// Convert an array of rows to a nalgebra matrix; `None` if the rows are ragged.
pub fn to_dmatrix(rows: &Rows) -> Option<DMatrix<f64>> {
    let nrows = rows.len();
    let ncols = rows.first().map_or(0, Vec::len);
    if rows.iter().any(|r| r.len() != ncols) {
        return None;
    }
    Some(DMatrix::from_fn(nrows, ncols, |i, j| rows[i][j]))
}

/// Convert a nalgebra matrix to an array of rows.
pub fn from_dmatrix(m: &DMatrix<f64>) -> Rows {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

/// Provenance of a gain set.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    /// lpvkit version that produced the file.
    pub lpvkit_version: String,
    /// SHA-256 of the design file's bytes, hex.
    pub design_hash: String,
    /// Path of the design file as given by the user.
    pub design_file: String,
    /// The random seed of the run that wrote the file: the sensor-noise seed
    /// of `lpvkit reproduce` / `simulate`; `None` (JSON `null`) for
    /// `lpvkit synth`, which draws no random numbers (the synthesis is
    /// deterministic: the same design gives the same bytes).
    #[serde(default)]
    pub seed: Option<u64>,
}

/// A box polytope over parameters: `min[m] ≤ p_m ≤ max[m]`, vertices in Eq. (10) order.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PolytopeSpec {
    /// Parameter names (e.g. `phi1`, `phi2`, or `psi1`, `psi2`).
    pub names: Vec<String>,
    /// Lower bounds.
    pub min: Vec<f64>,
    /// Upper bounds.
    pub max: Vec<f64>,
}

/// The discrete polytopic plant the gains were designed for (Eq. 8, ZOH at `ts`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PlantSpec {
    /// Sampling time, s.
    pub ts: f64,
    /// Joint names in chain order.
    pub joints: Vec<String>,
    /// Scheduling polytope Φ.
    pub scheduling: PolytopeSpec,
    /// Discrete state matrices `A_n`, one per vertex.
    pub a: Vec<Rows>,
    /// Discrete input matrices `B_n`, one per vertex.
    pub b: Vec<Rows>,
    /// Measured output matrix `C` (Eq. 14).
    pub c: Rows,
    /// Regulated output matrix `C_r` (Eq. 23).
    pub c_r: Rows,
    /// Symmetric torque limits `ū_i`, N·m (Eq. 29).
    pub torque_limits: Vec<f64>,
    /// The model's input (`[model] input`): `"torque"` (the paper's `u = τ`;
    /// omitted from the JSON) or `"inertia_normalised"` (the model's input
    /// is the joint acceleration `v`, rad/s², and the runtime maps it to
    /// `τ = M(q̂) v + G(q̂) [+ n(q̂, q̂̇)] − τ̂_F` with the URDF model).
    #[serde(default, skip_serializing_if = "InputScheme::is_torque")]
    pub input: InputScheme,
    /// With `input = "inertia_normalised"`: whether the runtime adds the
    /// Coriolis/centrifugal torques `n(q̂, q̂̇)` (omitted when false).
    #[serde(default, skip_serializing_if = "is_false")]
    pub nle_compensation: bool,
    /// The loop delay the runtime is built for, whole periods `d` (design key
    /// `model.delay`): the torque computed at `t_k` acts over
    /// `[t_{k+d}, t_{k+d+1})`. Absent from the file when 0, so a delay-free
    /// gain set keeps its bytes.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub delay_periods: usize,
    /// How the controller accounts for the `delay_periods` inputs in flight
    /// (design key `model.delay_compensation`, [`crate::delay`]):
    /// `"augmented"`, the gains `K̃ = [K_x, K_u1 … K_ud]` of the controller
    /// LMIs solved on the delay-augmented model (`controller.k` and the
    /// static controllers' `k` are then n_u × (n_x + d n_u)), or
    /// `"predictor"`, delay-free gains (n_u × n_x) acting on `x̂(k+d|k)`.
    /// Absent (`None`) when `delay_periods = 0`, so a delay-free gain set
    /// keeps its bytes; an absent key with `delay_periods > 0` (a gain set
    /// written before the key existed) means the predictor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_compensation: Option<DelayCompensation>,
}

impl PlantSpec {
    /// The plant of `model`: its Ts, joints, scheduling polytope Φ, vertex
    /// matrices, outputs, torque limits and input scheme, for a loop delay
    /// of `delay_periods` compensated by `delay_compensation` (recorded only
    /// when `delay_periods > 0`, so a delay-free gain set keeps its bytes).
    #[cfg(feature = "design")]
    pub fn of_model(
        model: &lpv_model::LpvModel,
        delay_periods: usize,
        delay_compensation: DelayCompensation,
    ) -> PlantSpec {
        PlantSpec {
            ts: model.ts,
            joints: model.joint_names.clone(),
            scheduling: PolytopeSpec {
                names: model.params.iter().map(|p| p.name.clone()).collect(),
                min: model.polytope.lower().to_vec(),
                max: model.polytope.upper().to_vec(),
            },
            a: model.a.iter().map(from_dmatrix).collect(),
            b: model.b.iter().map(from_dmatrix).collect(),
            c: from_dmatrix(&model.c),
            c_r: from_dmatrix(&model.c_r),
            torque_limits: model.tau_max.clone(),
            input: model.input,
            nle_compensation: model.nle_compensation,
            delay_periods,
            delay_compensation: (delay_periods > 0).then_some(delay_compensation),
        }
    }

    /// Whether the controllers' gains are on the delay-augmented state
    /// (`delay_periods > 0` with `delay_compensation = "augmented"`).
    pub fn augmented(&self) -> bool {
        self.delay_periods > 0 && self.delay_compensation == Some(DelayCompensation::Augmented)
    }
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

/// The delay sweep of a gain set (`lpvkit synth`): the spectral radius of the
/// linear closed loop plant + RUIO + disturbance observer (Eq. 13) +
/// compensation (Eq. 27) + shifting law, frozen at every scheduling vertex and
/// every shifting vertex, when the plant receives the torque `p` periods
/// after the measurement it was computed from, for `p = 0, 1, …`
/// ([`crate::delay::delay_sweep`]).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DelayMargin {
    /// The delay the runtime assumes (the design's `model.delay`), periods.
    pub design_delay_periods: usize,
    /// Largest plant delay `p ≥ design_delay_periods` (periods) such that
    /// every frozen closed loop with a plant delay in
    /// `design_delay_periods ..= p` has spectral radius < 1; `None` (JSON
    /// `null`) if the loop is not stable even at the design's delay.
    pub max_tolerated_periods: Option<usize>,
    /// `spectral_radius[p]`: the worst spectral radius over the vertices at
    /// plant delay `p`, for `p = 0 ..= 8` (a plant faster than the design,
    /// `p < design_delay_periods`, included).
    pub spectral_radius: Vec<f64>,
}

/// A circular LMI region: centre `sigma` on the real axis, radius `rho` (Eq. 31, Table 3).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct Disc {
    /// Centre on the real axis.
    pub sigma: f64,
    /// Radius.
    pub rho: f64,
}

/// Optimal RUIO gains (Eqs. 16, 20), one set per scheduling vertex.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ObserverGains {
    /// Formulation used: `"per_vertex"` (E_n per vertex, interpolated by μ) or `"single_e"`.
    pub formulation: String,
    /// `E_n` (n_x × n_y), one per vertex (all equal for `single_e`).
    pub e: Vec<Rows>,
    /// `N_n` (n_x × n_x).
    pub n: Vec<Rows>,
    /// `G_n` (n_x × n_u).
    pub g: Vec<Rows>,
    /// `L_n` (n_x × n_y).
    pub l: Vec<Rows>,
    /// Optimal bound γ_o.
    pub gamma: f64,
    /// The D-region of the error dynamics.
    pub region: Disc,
}

/// Shifting state-feedback controller (Eqs. 22–28, Remark 6).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ControllerGains {
    /// Shifting polytope Ψ (per-joint ψ_i ∈ [0, 1], Eq. 30).
    pub shifting: PolytopeSpec,
    /// `K[n][m]` (n_u × n_x) for scheduling vertex n and shifting vertex m; `u_fb = −K x̂`.
    pub k: Vec<Vec<Rows>>,
    /// Feedforward scaling `S[n][m]` (n_u × n_r), Eq. (23) with Remark 6.
    pub s: Vec<Vec<Rows>>,
    /// Region of each shifting vertex m.
    pub regions: Vec<Disc>,
    /// Optimal bound γ_c.
    pub gamma: f64,
    /// The reference feedforward the law adds (`[controller] feedforward`;
    /// `"none"`, the paper's Eq. 24, is omitted from the JSON).
    #[serde(default, skip_serializing_if = "Feedforward::is_none")]
    pub feedforward: Feedforward,
}

/// A static (non-shifting) state-feedback controller of Sec. 6.2.3.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StaticControllerGains {
    /// Name (`fast`, `slow`).
    pub name: String,
    /// `K[n]` (n_u × n_x) per scheduling vertex.
    pub k: Vec<Rows>,
    /// `S[n]` (n_u × n_r) per scheduling vertex.
    pub s: Vec<Rows>,
    /// Its single region.
    pub region: Disc,
    /// Optimal bound γ.
    pub gamma: f64,
}

/// One verified constraint: label and margin.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Margin {
    /// Constraint label.
    pub label: String,
    /// Largest eigenvalue of an `≺ 0` LMI (negative = satisfied), or residual of an equality.
    pub value: f64,
    /// Whether it passed the tolerance.
    pub ok: bool,
}

/// The a-posteriori certificate of one synthesis problem.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Certificate {
    /// Problem name (`ruio`, `shifting`, `static_fast`, ...).
    pub problem: String,
    /// Worst LMI margin (largest eigenvalue over all `≺ 0` constraints; negative = certified).
    pub worst_lmi: f64,
    /// Worst equality residual (max-abs).
    pub worst_equality: f64,
    /// Every constraint's margin.
    pub margins: Vec<Margin>,
    /// Free-form pole checks: label and spectral radius / region distance.
    pub pole_checks: Vec<Margin>,
    /// Overall verdict.
    pub certified: bool,
}

/// The whole gain set: the content of `gains.json`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct GainSet {
    /// Where it came from.
    pub provenance: Provenance,
    /// The plant it was designed for.
    pub plant: PlantSpec,
    /// RUIO gains.
    pub observer: ObserverGains,
    /// Shifting controller gains.
    pub controller: ControllerGains,
    /// Static comparison controllers.
    pub static_controllers: Vec<StaticControllerGains>,
    /// Certificates of every problem.
    pub certificates: Vec<Certificate>,
    /// The measured delay tolerance of the complete loop (`lpvkit synth`
    /// records it; older files and hand-made gain sets have none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delay_margin: Option<DelayMargin>,
    /// The a-posteriori check of the sampled closed loop on the nonlinear
    /// URDF model (what the LMI certificate, which covers the LPV model
    /// over its box, does not); `None` (omitted) when not run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub nonlinear_check: Option<NonlinearCheck>,
}

/// One sampled state of the [`NonlinearCheck`].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NonlinearSample {
    /// The plant state `x = [q̇; q]` linearised about (rad/s, rad).
    pub state: Vec<f64>,
    /// Whether it is an equilibrium (`q̇ = 0`, reference `q_r = q`).
    pub equilibrium: bool,
    /// Spectral radius of the Jacobian of the one-period closed-loop map.
    pub spectral_radius: f64,
}

/// The a-posteriori nonlinear check of a gain set: the coupled sampled
/// closed loop (URDF plant integrated over Ts by RK4 with the runtime's
/// torque held, the complete runtime step: RUIO, disturbance observer,
/// shifting law, compensation) linearised numerically about sampled states
/// of the design's box; the spectral radius of each one-period Jacobian.
/// At an equilibrium `< 1` means the nonlinear loop is locally
/// asymptotically stable there; at a moving state it is the local growth
/// rate of perturbations over one period (an indicator, not a proof).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct NonlinearCheck {
    /// Samples (equilibria + moving states).
    pub samples: usize,
    /// Largest spectral radius over the equilibria.
    pub max_spectral_radius_equilibria: f64,
    /// Largest spectral radius over the moving states.
    pub max_spectral_radius_moving: f64,
    /// The sample of the largest spectral radius.
    pub worst: NonlinearSample,
    /// Samples whose spectral radius is ≥ 1 (at most 10 listed).
    pub failures: Vec<NonlinearSample>,
    /// Number of samples with spectral radius ≥ 1.
    pub n_failures: usize,
    /// Seed of the sampled states.
    pub seed: u64,
    /// Whether every equilibrium sample has spectral radius < 1.
    pub ok: bool,
}
