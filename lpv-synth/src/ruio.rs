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
//! # The LMIs, as we read them (`docs/paper-readings.md`)
//!
//! Variables per vertex `X_n ≻ 0`, `W_n`, `S_n = X_n E_n`, and γ_o:
//!
//! * main LMI (19a) for every ordered pair `(j₁, j₂)`, or its Polya sums (21)
//!   over `I⁺(r, 2^nΦ)` (`A_i` of Eq. (21) read as `A_{j₁}`):
//!   `[[−X_{j₁}, X_{j₁}A_{j₁} + S_{j₁}CA_{j₁} − W_{j₁}C, X_{j₁}H_oᵀ, W_{j₁}],
//!     [*, −X_{j₂}, 0, 0], [*, 0, −I, 0], [*, 0, 0, −R_o⁻¹]] ≺ 0`;
//!   by the Schur complement this is the Kalman-filter Riccati inequality
//!   `N P_{j₂} Nᵀ − P_{j₁} + Q_o + K R_o Kᵀ ≺ 0` with `P = X⁻¹`;
//! * decoupling (19b) per vertex `(X_n + S_n C) B_n = 0`;
//! * bound (19c) per vertex `[[γ_o I, I], [I, X_n]] ≻ 0` (i.e. `P_n ≺ γ_o I`);
//!   without the optimality criterion ([`Performance::Stability`], the
//!   "standard" RUIO) the main LMI is homogeneous and minimising γ_o is
//!   unbounded (γ_o → 0 as `X_n` grows), so that problem is normalised by
//!   `I ≼ X̃_n ≼ γ I` instead (one constraint per vertex, as Table 6 counts);
//! * D-region (35) per vertex in the Lyapunov form
//!   `L_o ⊗ X_n + M_o ⊗ (X_n N_n) + M_oᵀ ⊗ (X_n N_n)ᵀ ≺ 0` with
//!   `X_n N_n = X_n A_n + S_n C A_n − W_n C` (linear), disc centred at `+σ_o`;
//! * minimise γ_o.
//!
//! ## One E or one per vertex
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

use super::common::{
    cert_from_report, lmi_err, solve_problem, Measurement, Performance, PlantData, Relaxation,
    SolveInfo,
};
use super::error::SynthError;
use super::linalg;
use lmi_core::{
    eye, sym_block, Category, Expr, Problem, Region, SolverSettings, VerifyTolerances, STAR,
};
use lpv_model::design::ObserverFormulation;
use lpv_runtime::gains::{Certificate, Disc, Margin};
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

/// How the decoupling condition (19b) enters the problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Decoupling {
    /// As printed: variables `S_n` and the equality constraints (19b).
    Equality,
    /// Eliminated exactly: every solution of (19b) is `S_n = X_n E₀,n + Z_n N_nᵀ`
    /// with `E₀,n = −B_n (C B_n)⁺` and `N_n` a basis of the left null space
    /// of `C B_n`, so `X_n + S_n C = X_n P₀,n + Z_n N_nᵀ C` with the constant
    /// projection `P₀,n = I + E₀,n C`. The feasible set in `(X, E, W)` is the
    /// same, there are no equality constraints, and the large terms of `X A`
    /// and `S C A` that cancel in `(X + S C) A` cancel in the data instead of
    /// inside the solver (for the TIAGo head this is what makes the SDP
    /// solvable to certification).
    Eliminated,
}

/// `(E₀, N)`: the minimum-norm solution `E₀ = −R (C R)⁺` of `E C R = −R`,
/// and a basis `N` (n_y × q) of the left null space of `C R`; `None` if
/// `rank(C R) < rank(R)` (no E exists).
pub fn decoupling_basis(
    r: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    if r.ncols() == 0 {
        // Nothing to decouple: E₀ = 0 and every E is free.
        return Some((
            DMatrix::zeros(r.nrows(), c.nrows()),
            DMatrix::identity(c.nrows(), c.nrows()),
        ));
    }
    let cr = c * r;
    let rank_cr = linalg::rank(&cr, 1e-9);
    if rank_cr < linalg::rank(r, 1e-9) {
        return None;
    }
    let pinv = cr.clone().pseudo_inverse(1e-12 * linalg::norm2(&cr)).ok()?;
    let e0 = -(r * pinv);
    let ny = c.nrows();
    // Left null space of C R: the columns of U (in C R = U Σ Vᵀ, with C R
    // padded to ny columns) beyond the rank, by decreasing singular value.
    let mut full = DMatrix::zeros(ny, cr.ncols().max(ny));
    full.view_mut((0, 0), (ny, cr.ncols())).copy_from(&cr);
    let svd = full.svd(true, false);
    let u = svd.u?;
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let cols: Vec<usize> = order.into_iter().skip(rank_cr).take(ny - rank_cr).collect();
    let mut null = DMatrix::zeros(ny, cols.len());
    for (j, &k) in cols.iter().enumerate() {
        null.set_column(j, &u.column(k));
    }
    Some((e0, null))
}

/// The columns `cols` of `b` (the unknown-input matrix `R_n` of Eq. 15).
pub fn unknown_input_matrix(b: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(b.nrows(), cols.len(), |i, j| b[(i, cols[j])])
}

/// The observer LMI problem, built but not solved.
pub struct RuioProblem {
    /// The lmi-core problem (in scaled coordinates).
    pub problem: Problem,
    /// A label such as `per_vertex, Polya r = 5, Kalman-optimal`.
    pub formulation: String,
    x: Vec<Expr>,
    s: Vec<Expr>,
    w: Vec<Expr>,
    gamma: Expr,
    t: Vec<f64>,
    d: Vec<f64>,
    cost: f64,
    /// Eliminated decoupling: per group of vertices sharing `Z`, the
    /// variable `Z` (if the null space is not empty), `E₀` and the basis `N`.
    z: Vec<EliminatedGroup>,
}

/// One group of the eliminated decoupling (`S_n = X_n E₀ + Z Nᵀ` for every
/// vertex `n` of the group).
struct EliminatedGroup {
    vertices: Vec<usize>,
    z: Option<Expr>,
    e0: DMatrix<f64>,
    null: DMatrix<f64>,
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

fn scaling_factors(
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
fn sym_sqrt(m: &DMatrix<f64>) -> DMatrix<f64> {
    let s = (m + m.transpose()) * 0.5;
    let e = s.symmetric_eigen();
    let d = DMatrix::from_diagonal(&e.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &e.eigenvectors * d * e.eigenvectors.transpose()
}

fn check_spec(plant: &PlantData, spec: &RuioSpec) -> Result<(), SynthError> {
    let (nx, ny) = (plant.nx(), plant.c.nrows());
    if spec.q_o.shape() != (nx, nx) {
        return Err(SynthError::Input(format!(
            "observer Q_o is {}×{}, expected {nx}×{nx}",
            spec.q_o.nrows(),
            spec.q_o.ncols()
        )));
    }
    if spec.r_o.shape() != (ny, ny) {
        return Err(SynthError::Input(format!(
            "observer R_o is {}×{}, expected {ny}×{ny}",
            spec.r_o.nrows(),
            spec.r_o.ncols()
        )));
    }
    if linalg::sym_min_eig(&spec.r_o) <= 0.0 || !spec.r_o.iter().all(|v| v.is_finite()) {
        return Err(SynthError::Input(
            "observer R_o must be symmetric positive definite".into(),
        ));
    }
    if linalg::sym_min_eig(&spec.q_o) < -1e-12 * linalg::max_abs(&spec.q_o)
        || !spec.q_o.iter().all(|v| v.is_finite())
    {
        return Err(SynthError::Input(
            "observer Q_o must be symmetric positive semidefinite".into(),
        ));
    }
    let nu = plant.nu();
    if spec.unknown_input.iter().any(|&j| j >= nu)
        || spec.unknown_input.windows(2).any(|w| w[0] >= w[1])
    {
        return Err(SynthError::Input(format!(
            "observer unknown-input columns {:?} must be increasing and below n_u = {nu}",
            spec.unknown_input
        )));
    }
    if let Some(d) = spec.region {
        if !(d.rho > 0.0 && d.sigma.is_finite()) {
            return Err(SynthError::Input(format!(
                "observer region σ = {}, ρ = {} is not a disc",
                d.sigma, d.rho
            )));
        }
    }
    Ok(())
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

/// Ranks of the single-E existence condition: `(rank(C R), rank(R))` with
/// `R = [R₁ … R_h]`, `R_n` the columns `cols` of `B_n`. A single E with
/// `(I + E C) R_n = 0` for all n exists iff they are equal.
pub fn single_e_ranks(plant: &PlantData, cols: &[usize]) -> (usize, usize) {
    let nu = cols.len();
    let h = plant.b.len();
    let mut r = DMatrix::zeros(plant.nx(), nu * h);
    for (n, b) in plant.b.iter().enumerate() {
        r.view_mut((0, n * nu), (plant.nx(), nu))
            .copy_from(&unknown_input_matrix(b, cols));
    }
    (linalg::rank(&(&plant.c * &r), 1e-9), linalg::rank(&r, 1e-9))
}

/// Builds the RUIO problem (without solving): variables, Eqs. (19a)/(21),
/// (19b), (19c), (35), objective γ_o. For the single-E formulation the rank
/// condition is not checked here (see [`synthesize_ruio`]).
pub fn build_ruio(plant: &PlantData, spec: &RuioSpec) -> Result<RuioProblem, SynthError> {
    plant.check()?;
    check_spec(plant, spec)?;
    let (nx, ny, h) = (plant.nx(), plant.c.nrows(), plant.a.len());
    let (cost, t, d) = scaling_factors(spec, &plant.c)?;
    let tm = linalg::diag(&t);
    let tinv = linalg::diag(&t.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let dinv = linalg::diag(&d.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let a_s: Vec<DMatrix<f64>> = plant.a.iter().map(|a| &tinv * a * &tm).collect();
    let b_s: Vec<DMatrix<f64>> = plant
        .b
        .iter()
        .map(|b| {
            let mut bs = &tinv * b;
            for mut col in bs.column_iter_mut() {
                let nrm = col.norm();
                if nrm > 0.0 {
                    col /= nrm;
                }
            }
            bs
        })
        .collect();
    let ui_s: Vec<DMatrix<f64>> = b_s
        .iter()
        .map(|b| unknown_input_matrix(b, &spec.unknown_input))
        .collect();
    let c_s = &dinv * &plant.c * &tm;
    let q_s = (&tinv * &spec.q_o * &tinv) * cost;
    let r_s = (&dinv * &spec.r_o * &dinv) * cost;
    let h_s = sym_sqrt(&q_s); // H̃ᵀH̃ = Q̃ (symmetric root)
    let r_inv = linalg::inverse(&r_s)
        .ok_or_else(|| SynthError::Input("observer R_o is singular".into()))?;
    let r_inv = (&r_inv + r_inv.transpose()) * 0.5;

    let formulation = formulation_label(spec);
    let mut p = Problem::named("ruio");
    p.set_margin(spec.margin).map_err(|e| lmi_err("ruio", e))?;
    let single = spec.formulation == ObserverFormulation::SingleE;
    let e = |e: lmi_core::Error| lmi_err("ruio", e);
    let x: Vec<Expr> = if single {
        vec![p.sym("X", nx); h]
    } else {
        (0..h).map(|n| p.sym(&format!("X_{}", n + 1), nx)).collect()
    };
    // S_n, and the part X_n A_n + S_n C A_n of X_n N_n (scaled coordinates).
    let (s, xa, z_groups): (Vec<Expr>, Vec<Expr>, Vec<EliminatedGroup>) = match spec.decoupling {
        Decoupling::Equality => {
            let s: Vec<Expr> = if single {
                vec![p.full("S", nx, ny); h]
            } else {
                (0..h)
                    .map(|n| p.full(&format!("S_{}", n + 1), nx, ny))
                    .collect()
            };
            let xa = (0..h)
                .map(|n| &x[n] * &a_s[n] + &s[n] * (&c_s * &a_s[n]))
                .collect();
            (s, xa, vec![])
        }
        Decoupling::Eliminated => {
            // Every solution of S C R = −X R is S = X E₀ + Z Nᵀ with E₀ = −R (C R)⁺
            // and N a basis of the left null space of C R; then X + S C = X P₀ + Z Nᵀ C
            // with P₀ = I + E₀ C computed here, in the constant data.
            let groups: Vec<Vec<usize>> = if single {
                vec![(0..h).collect()]
            } else {
                (0..h).map(|n| vec![n]).collect()
            };
            let mut s_all = vec![Expr::zeros(nx, ny); h];
            let mut z_groups = vec![];
            let mut xa_all = vec![Expr::zeros(nx, nx); h];
            let nu = ui_s[0].ncols();
            for (gi, g) in groups.iter().enumerate() {
                let mut r = DMatrix::zeros(nx, nu * g.len());
                for (j, &n) in g.iter().enumerate() {
                    r.view_mut((0, j * nu), (nx, nu)).copy_from(&ui_s[n]);
                }
                let (e0, null) = decoupling_basis(&r, &c_s).ok_or_else(|| SynthError::Infeasible {
                    problem: "ruio".into(),
                    formulation: formulation.clone(),
                    status: format!(
                        "not solved: no E decouples the unknown input at {}, rank(C R) < rank(R)",
                        if single { "all vertices".to_string() } else { format!("vertex {}", g[0] + 1) }
                    ),
                    relax: "measure outputs that see every unknown-input direction (model.measured)".into(),
                })?;
                let p0 = DMatrix::<f64>::identity(nx, nx) + &e0 * &c_s;
                let z = (null.ncols() > 0).then(|| {
                    let name = if single {
                        "Z".to_string()
                    } else {
                        format!("Z_{}", gi + 1)
                    };
                    p.full(&name, nx, null.ncols())
                });
                for &n in g {
                    let mut sn = &x[n] * &e0;
                    let mut xan = &x[n] * (&p0 * &a_s[n]);
                    if let Some(z) = &z {
                        sn = sn + z * null.transpose();
                        xan = xan + z * (null.transpose() * &c_s * &a_s[n]);
                    }
                    s_all[n] = sn;
                    xa_all[n] = xan;
                }
                z_groups.push(EliminatedGroup {
                    vertices: g.clone(),
                    z,
                    e0,
                    null,
                });
            }
            (s_all, xa_all, z_groups)
        }
    };
    let w: Vec<Expr> = (0..h)
        .map(|n| p.full(&format!("W_{}", n + 1), nx, ny))
        .collect();
    let gamma = p.scalar("gamma_o");
    // X_n N_n = X_n A_n + S_n C A_n − W_n C
    let xn: Vec<Expr> = (0..h).map(|n| &xa[n] - &w[n] * &c_s).collect();

    let q_block = |j1: usize, j2: usize| -> Result<Expr, lmi_core::Error> {
        match spec.performance {
            Performance::Optimal => sym_block![
                [-&x[j1], &xn[j1], &x[j1] * h_s.transpose(), &w[j1]],
                [STAR, -&x[j2], 0, 0],
                [STAR, 0, eye(-1.0), 0],
                [STAR, 0, 0, -&r_inv],
            ],
            Performance::Stability => sym_block![[-&x[j1], &xn[j1]], [STAR, -&x[j2]]],
        }
    };
    match spec.relaxation {
        Relaxation::Pairwise => {
            for j1 in 0..h {
                for j2 in 0..h {
                    let m = q_block(j1, j2).map_err(e)?;
                    p.add(
                        m.negdef(),
                        format!("(19a) pair ({},{})", j1 + 1, j2 + 1),
                        Category::MainLmi,
                    )
                    .map_err(e)?;
                }
            }
        }
        Relaxation::Polya(r) => {
            for ps in lmi_core::polya_pair_sums(r, h, q_block).map_err(e)? {
                let label = format!("(21) Polya r={r} {}", ps.label());
                p.add(ps.expr.negdef(), label, Category::MainLmi)
                    .map_err(e)?;
            }
        }
    }
    let n_x_vars = if single { 1 } else { h };
    // (19b) decoupling, per vertex (B_n differ even for a common X, S); the
    // eliminated form satisfies it by construction.
    if spec.decoupling == Decoupling::Equality {
        for n in 0..h {
            let eq = (&x[n] + &s[n] * &c_s) * &ui_s[n];
            let label = format!("(19b) decoupling vertex {}", n + 1);
            p.add(eq.eq0(), label, Category::Equality).map_err(e)?;
        }
    }
    // (19c) bound, per Lyapunov matrix: [[γ̃ I, T], [T, X̃]] ≻ 0. Without the
    // optimality criterion the main LMI is homogeneous in the variables and
    // γ_o → 0 as X grows without bound; the stability-only problem is then
    // normalised instead, I ≼ X̃_n ≼ γ̃ I (γ̃ bounds the condition number).
    for n in 0..n_x_vars {
        let m = match spec.performance {
            Performance::Optimal => {
                sym_block![[gamma.times_identity(nx), &tm], [STAR, &x[n]]].map_err(e)?
            }
            Performance::Stability => sym_block![
                [&x[n] - DMatrix::<f64>::identity(nx, nx), 0],
                [STAR, gamma.times_identity(nx) - &x[n]],
            ]
            .map_err(e)?,
        };
        let label = if single {
            "(19c) bound".to_string()
        } else {
            format!("(19c) bound vertex {}", n + 1)
        };
        p.add(m.posdef(), label, Category::Definition).map_err(e)?;
    }
    // (35) D-region per vertex.
    if let Some(disc) = spec.region {
        let region = Region::Disc {
            center: disc.sigma,
            radius: disc.rho,
        };
        for n in 0..h {
            p.add_region(
                &region,
                &x[n],
                &xn[n],
                format!("(35) region vertex {}", n + 1),
                Category::PolePlacement,
            )
            .map_err(e)?;
        }
    }
    p.minimize(&gamma).map_err(e)?;
    Ok(RuioProblem {
        problem: p,
        formulation,
        x,
        s,
        w,
        gamma,
        t,
        d,
        cost,
        z: z_groups,
    })
}

/// What to relax when the observer is infeasible.
const RUIO_RELAX: &str =
    "raise observer.polya_r, widen the observer disc (observer.region or a smaller \
                          observer.speed_factor), or use formulation = \"per_vertex\"";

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
fn self_scaling(design: &RuioDesign, d0: &[f64]) -> Option<(f64, Vec<f64>, Vec<f64>)> {
    let nx = design.x.first()?.nrows();
    let mut t = vec![0.0f64; nx];
    for x in &design.x {
        let p = linalg::inverse(x)?;
        for (i, ti) in t.iter_mut().enumerate() {
            *ti = ti.max(p[(i, i)]);
        }
    }
    let c = 1.0 / design.gamma;
    if !(c.is_finite() && c > 0.0) || !t.iter().all(|v| v.is_finite() && *v > 0.0) {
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
    synthesize_ruio_named(plant, spec, settings, tol, "ruio")
}

/// [`synthesize_ruio`] with the solver problems named `name` (and
/// `name (scaling)` for the first solve) in progress reports, e.g. one
/// block of a decomposed synthesis ([`super::blocks`]).
pub(crate) fn synthesize_ruio_named(
    plant: &PlantData,
    spec: &RuioSpec,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
    name: &str,
) -> Result<RuioDesign, SynthError> {
    // Self-scaling needs the covariance bound of the optimal problem.
    if !matches!(spec.scaling, RuioScaling::Auto { .. })
        || spec.performance == Performance::Stability
    {
        return synthesize_ruio_once(plant, spec, settings, tol, name);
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
            match synthesize_ruio_once(plant, &pairwise, settings, tol, &scaling_name) {
                Ok(d) => (d, false),
                // Polya is less conservative: the pairwise form may be infeasible.
                Err(_) => (
                    synthesize_ruio_once(plant, spec, settings, tol, name)?,
                    true,
                ),
            }
        }
        _ => (
            synthesize_ruio_once(plant, spec, settings, tol, name)?,
            true,
        ),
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
        let next = match synthesize_ruio_once(plant, &trial, settings, tol, name) {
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
        ..total
    };
    Ok(best)
}

/// One solve of the RUIO in the coordinates of `spec.scaling`.
fn synthesize_ruio_once(
    plant: &PlantData,
    spec: &RuioSpec,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
    name: &str,
) -> Result<RuioDesign, SynthError> {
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

/// Evaluates the LMIs of `spec` on `plant` ((19a)/(21), (19b) if kept as
/// equalities, (19c), (35)) at the point a design gives, in original
/// coordinates (`X_n`, `E_n`, `K_n = X_n⁻¹W_n`, γ_o), with lmi-core's own
/// eigenvalue checks, without solving. The problem is written in the
/// coordinates the design itself self-scales to (as [`synthesize_ruio`]'s
/// last solve would be, for [`RuioScaling::Auto`] with the optimal
/// criterion), else in `spec.scaling`'s; the point is mapped exactly:
/// `X̃ = TXT/c`, `Ẽ = T⁻¹ED`, `K̃ = T⁻¹KD`, `W̃ = X̃K̃`, `S̃ = X̃Ẽ`, and for
/// the eliminated decoupling `Z̃ = (S̃ − X̃E₀)N` (N has orthonormal columns;
/// exact when the design decouples). Used to certify a design assembled
/// from smaller problems ([`super::blocks`]).
pub fn verify_ruio(
    plant: &PlantData,
    spec: &RuioSpec,
    design: &RuioDesign,
    tol: &VerifyTolerances,
) -> Result<lmi_core::VerifyReport, SynthError> {
    let h = plant.a.len();
    if design.x.len() != h || design.e.len() != h || design.k.len() != h {
        return Err(SynthError::Input(format!(
            "ruio: the design to verify has {} X_n, {} E_n, {} K_n for {h} vertices",
            design.x.len(),
            design.e.len(),
            design.k.len()
        )));
    }
    let scaled = match &spec.scaling {
        RuioScaling::Auto { .. } if spec.performance == Performance::Optimal => {
            let (_, _, d0) = scaling_factors(spec, &plant.c)?;
            self_scaling(design, &d0).map(|(cost, state, output)| RuioSpec {
                scaling: RuioScaling::Manual {
                    cost,
                    state,
                    output,
                },
                ..spec.clone()
            })
        }
        _ => None,
    };
    let spec = scaled.as_ref().unwrap_or(spec);
    let rp = build_ruio(plant, spec)?;
    let e = |e: lmi_core::Error| lmi_err("ruio", e);
    let tm = linalg::diag(&rp.t);
    let tinv = linalg::diag(&rp.t.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let dm = linalg::diag(&rp.d);
    let mut pt = vec![0.0; rp.problem.n_scalars()];
    let mut xs_all = vec![];
    let mut ss_all = vec![];
    for n in 0..h {
        let xs = &tm * &design.x[n] * &tm / rp.cost;
        let xs = (&xs + xs.transpose()) * 0.5;
        let es = &tinv * &design.e[n] * &dm;
        let ks = &tinv * &design.k[n] * &dm;
        let ws = &xs * ks;
        let ss = &xs * es;
        // a single E has one X (and S): set once, from the first vertex
        let first = spec.formulation != ObserverFormulation::SingleE || n == 0;
        if first {
            rp.problem.set_value(&mut pt, &rp.x[n], &xs).map_err(e)?;
            if spec.decoupling == Decoupling::Equality {
                rp.problem.set_value(&mut pt, &rp.s[n], &ss).map_err(e)?;
            }
        }
        rp.problem.set_value(&mut pt, &rp.w[n], &ws).map_err(e)?;
        xs_all.push(xs);
        ss_all.push(ss);
    }
    for g in &rp.z {
        if let Some(z) = &g.z {
            let n = g.vertices[0];
            let zs = (&ss_all[n] - &xs_all[n] * &g.e0) * &g.null;
            rp.problem.set_value(&mut pt, z, &zs).map_err(e)?;
        }
    }
    let gamma = match spec.performance {
        Performance::Optimal => design.gamma * rp.cost,
        Performance::Stability => design.gamma,
    };
    rp.problem
        .set_value(&mut pt, &rp.gamma, &DMatrix::from_element(1, 1, gamma))
        .map_err(e)?;
    rp.problem.verify(&pt, tol).map_err(e)
}

impl RuioDesign {
    /// `Ok` if the certificate passed, else [`SynthError::NotCertified`]
    /// naming the first failed check.
    pub fn require_certified(&self) -> Result<(), SynthError> {
        super::common::require_certified(&self.certificate, &self.formulation)
    }
}

/// Normalised interior sample points of a box of `np` parameters: the
/// centre, the mid-edges and a 5-point grid per axis (0.1 … 0.9).
pub(crate) fn interior_points(np: usize) -> Vec<Vec<f64>> {
    let levels = [0.1, 0.3, 0.5, 0.7, 0.9];
    let mut pts = vec![];
    let total = levels.len().pow(np as u32);
    for mut k in 0..total {
        let mut p = Vec::with_capacity(np);
        for _ in 0..np {
            p.push(levels[k % levels.len()]);
            k /= levels.len();
        }
        pts.push(p);
    }
    pts
}

/// Steady-state covariance `Σ = N Σ Nᵀ + W` of a Schur-stable N (Kronecker solve).
pub(crate) fn dlyap(n: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let k = n.nrows();
    let nn = n.kronecker(n);
    let lhs = DMatrix::<f64>::identity(k * k, k * k) - nn;
    let rhs = DMatrix::from_column_slice(k * k, 1, w.as_slice());
    let sol = lhs.lu().solve(&rhs)?;
    let s = DMatrix::from_column_slice(k, k, sol.as_slice());
    Some((&s + s.transpose()) * 0.5)
}

/// Pole checks and measurements of a solved RUIO (fills the certificate).
pub(crate) fn check_ruio(plant: &PlantData, spec: &RuioSpec, d: &mut RuioDesign) {
    let h = plant.a.len();
    let nx = plant.nx();
    let eye = DMatrix::<f64>::identity(nx, nx);
    let cert = &mut d.certificate;
    let r: Vec<DMatrix<f64>> = plant
        .b
        .iter()
        .map(|b| unknown_input_matrix(b, &spec.unknown_input))
        .collect();
    let rel = |m: &DMatrix<f64>, of: &DMatrix<f64>| {
        if of.ncols() == 0 {
            0.0
        } else {
            linalg::norm2(m) / linalg::norm2(of).max(f64::MIN_POSITIVE)
        }
    };
    // Decoupling at every vertex (Eq. 19b in original coordinates), relative to ‖R_n‖.
    for n in 0..h {
        let res = rel(&((&eye + &d.e[n] * &plant.c) * &r[n]), &r[n]);
        cert.pole_checks.push(Margin {
            label: format!(
                "decoupling ‖(I + E_{0} C) R_{0}‖/‖R_{0}‖ at vertex {0}",
                n + 1
            ),
            value: res,
            ok: res < 1e-6,
        });
    }
    // Eigenvalues of every N_n inside the observer disc.
    for n in 0..h {
        let ev = linalg::eigenvalues(&d.n[n]);
        let rho = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if let Some(disc) = spec.region {
            let exc = ev
                .iter()
                .map(|&z| linalg::disc_excess(z, disc.sigma, disc.rho))
                .fold(f64::NEG_INFINITY, linalg::nan_max);
            cert.pole_checks.push(Margin {
                label: format!("eig(N_{}) in observer disc (max |z − σ_o| − ρ_o)", n + 1),
                value: exc,
                ok: exc < 0.0,
            });
        }
        cert.pole_checks.push(Margin {
            label: format!("spectral radius of N_{}", n + 1),
            value: rho,
            ok: rho < 1.0,
        });
    }
    // Interior of the polytope: decoupling residual and N(μ) poles (measured, not certified).
    let np = plant.n_params();
    let mut worst_dec = 0.0f64;
    let mut worst_dec_at = vec![];
    let mut worst_rho = 0.0f64;
    let mut worst_exc = f64::NEG_INFINITY;
    for t in interior_points(np) {
        let mu = linalg::box_weights(&t);
        let e_mu = linalg::combine(&mu, &d.e);
        let r_mu = linalg::combine(&mu, &r);
        let n_mu = linalg::combine(&mu, &d.n);
        let res = rel(&((&eye + e_mu * &plant.c) * &r_mu), &r_mu);
        if res > worst_dec {
            worst_dec = res;
            worst_dec_at = t.clone();
        }
        let ev = linalg::eigenvalues(&n_mu);
        worst_rho = worst_rho.max(ev.iter().map(|z| z.norm()).fold(0.0, f64::max));
        if let Some(disc) = spec.region {
            worst_exc = worst_exc.max(
                ev.iter()
                    .map(|&z| linalg::disc_excess(z, disc.sigma, disc.rho))
                    .fold(f64::NEG_INFINITY, linalg::nan_max),
            );
        }
    }
    let centre = vec![0.5; np];
    let mu_c = linalg::box_weights(&centre);
    let r_c = linalg::combine(&mu_c, &r);
    let res_c = rel(
        &((&eye + linalg::combine(&mu_c, &d.e) * &plant.c) * &r_c),
        &r_c,
    );
    let mut diag = vec![
        Measurement::new(
            "decoupling residual ‖(I + E(μ)C)R(μ)‖/‖R(μ)‖ at the polytope centre",
            res_c,
            "relative; 0 at the vertices",
        ),
        Measurement::new(
            "decoupling residual ‖(I + E(μ)C)R(μ)‖/‖R(μ)‖, worst on the interior grid",
            worst_dec,
            &format!("relative; at normalised Φ = {worst_dec_at:?}"),
        ),
        Measurement::new(
            "spectral radius of N(μ) = Σ μ_n N_n, worst on the interior grid",
            worst_rho,
            "",
        ),
    ];
    if spec.region.is_some() {
        diag.push(Measurement::new(
            "eig(N(μ)) outside the observer disc by, worst on the interior grid (negative: inside)",
            worst_exc,
            "max |z − σ_o| − ρ_o",
        ));
    }
    // Noise gains at each vertex: steady-state estimation error std.
    for n in 0..h {
        let lrl = &d.l[n] * &spec.r_o * d.l[n].transpose();
        let ere = &d.e[n] * &spec.r_o * d.e[n].transpose();
        let p_n = &eye + &d.e[n] * &plant.c;
        let pqp = &p_n * &spec.q_o * p_n.transpose();
        if let Some(sig) = dlyap(&d.n[n], &lrl) {
            let cov = sig + &ere;
            let std: Vec<f64> = (0..nx).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
            diag.push(Measurement::vector(
                &format!(
                    "estimation error std from sensor noise R_o, vertex {}",
                    n + 1
                ),
                &std,
                "per state [q̇ (rad/s)…, q (rad)…]",
            ));
        }
        if let Some(sig) = dlyap(&d.n[n], &(&lrl + &pqp)) {
            let cov = sig + &ere;
            let std: Vec<f64> = (0..nx).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
            diag.push(Measurement::vector(
                &format!(
                    "estimation error std from sensor and process noise (R_o, Q_o), vertex {}",
                    n + 1
                ),
                &std,
                "per state",
            ));
        }
        let gmax = linalg::max_abs(&d.e[n]).max(linalg::max_abs(&d.l[n]));
        diag.push(Measurement::new(
            &format!("largest |entry| of E_{0}, L_{0}", n + 1),
            gmax,
            "",
        ));
    }
    cert.pole_checks
        .extend(diag.iter().flat_map(Measurement::to_margins));
    d.diagnostics = diag;
    cert.certified = cert.certified && cert.pole_checks.iter().all(|m| m.ok);
}
