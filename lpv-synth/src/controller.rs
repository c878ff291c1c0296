//! The shifting state-feedback LQR controller (Sec. 5, Eqs. 22–34,
//! Remark 6) and the static comparison controllers (Sec. 6.2.3).
//!
//! # The LMIs
//!
//! Common `Y ≻ 0`, `W_{n,k}` for every scheduling vertex `n` and shifting
//! vertex `k`, and γ_c:
//!
//! * main LMI (32a) for every ordered pair `(j₁, j₂)` and every `k`, or its
//!   Polya sums (34a) over `I⁺(r, 2^nΦ)`:
//!   `[[−Y, YA_{j₁}ᵀ − W_{j₁,k}ᵀB_{j₂}ᵀ, YH_cᵀ, W_{j₁,k}ᵀ], [*, −Y, 0, 0],
//!     [*, 0, −I, 0], [*, 0, 0, −R_c⁻¹]] ≺ 0` (the last block is `−R_c⁻¹` as
//!   in (32a); (34a) prints `+R_c⁻¹`). By the Schur complement this is
//!   `A_clᵀ P A_cl − P + Q_c + Kᵀ R_c K ≺ 0` with `P = Y⁻¹`,
//!   `A_cl = A_{j₁} − B_{j₂} K_{j₁,k}`, `K = W Y⁻¹`; summed with the weights
//!   `μ_{j₁} μ_{j₂}` it is the LQR inequality of `A(μ) − B(μ) K_k(μ)`;
//! * bound (32b) `[[γ_c I, I], [I, Y]] ≻ 0`, i.e. `P ≺ γ_c I`, so
//!   `J_c ≤ γ_c ‖x₀‖²`;
//! * pole placement (33) / (34b) for every pair (or Polya sum) and every `k`:
//!   `L_{c,k} ⊗ Y + M_c ⊗ (A_{j₁}Y − B_{j₂}W_{j₁,k}) + (·)ᵀ ≺ 0` (the printed
//!   `W_{i₁,k} B_{i₂}` read as `B_{i₂} W_{i₁,k}`), disc centred at `+σ_k`;
//! * minimise γ_c.
//!
//! `K_{fb,n,k} = W_{n,k} Y⁻¹`, `u_fb = −K x̂`. Feedforward (Eq. 23 with
//! Remark 6): `S_{n,k} = [C_r (I + B_n K_{n,k} − A_n)⁻¹ B_n]⁻¹`.
//!
//! # Uniqueness
//!
//! With the `λmax` bound (32b) the minimiser is not unique (any `P ⪰ P*` with
//! the same largest eigenvalue is optimal), so gains from different solvers
//! may differ while γ_c agrees. [`CostBound::Trace`] bounds `P ≺ Γ` and
//! minimises `tr Γ`; its minimiser is the Riccati solution `P*` (the
//! smallest `P` in the PSD order), so with one vertex, one region and no pole
//! constraint it reproduces the discrete LQR gain.

use super::common::{
    cert_from_report, lmi_err, solve_problem, Measurement, Performance, PlantData, Relaxation,
    SolveInfo,
};
use super::error::SynthError;
use super::linalg;
use lmi_core::{
    eye, sym_block, Category, Expr, Problem, Region, SolverSettings, VerifyTolerances, STAR,
};
use lpv_runtime::gains::{Certificate, Disc, Margin};
use nalgebra::DMatrix;

/// The bound on the cost matrix `P = Y⁻¹` that is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CostBound {
    /// Eq. (32b): `P ≺ γ I`, minimise γ (the paper).
    LambdaMax,
    /// `P ≺ Γ`, minimise `tr Γ` (unique minimiser; used to compare with Riccati).
    Trace,
}

/// Everything the controller synthesis needs besides the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerSpec {
    /// Problem name in certificates and errors (`shifting`, `static_fast`, …).
    pub name: String,
    /// State weight `Q_c` (n_x × n_x, symmetric ⪰ 0; Eq. 26).
    pub q_c: DMatrix<f64>,
    /// Input weight `R_c` (n_u × n_u, symmetric ≻ 0; Eq. 26).
    pub r_c: DMatrix<f64>,
    /// One entry per shifting vertex `k` (the second gain index): its disc,
    /// or `None` for no pole constraint. A static controller has one entry.
    pub regions: Vec<Option<Disc>>,
    /// Pairwise (32a)/(33) or Polya (34a)/(34b).
    pub relaxation: Relaxation,
    /// LQR (32a) or plain stability (Table 5's "Stability" row).
    pub performance: Performance,
    /// The bound minimised.
    pub bound: CostBound,
    /// Strictness margin ε of the `≺ 0` / `≻ 0` constraints (`F ≼ −εI`),
    /// applied in the coordinates the problem is solved in.
    pub margin: f64,
    /// Cost scaling of the SDP (see [`ControllerScaling`]).
    pub scaling: ControllerScaling,
}

/// Exact cost scaling of the controller SDP: `Q_c, R_c → c Q_c, c R_c` maps
/// `P → c P`, `Y → Y/c`, `W → W/c`, `γ → c γ` and leaves `K = W Y⁻¹`, the
/// regions and feasibility unchanged; it only moves the problem to a scale
/// where the strictness margin ε is negligible against the LMI entries
/// (the region LMIs scale with `ρ_k Y`, ρ_k ≈ 0.024 for the head).
///
/// [`ControllerScaling::Balanced`] adds an exact diagonal change of
/// coordinates `x = T x̃`, `u = S ũ`: `Ã_n = T⁻¹A_nT`, `B̃_n = T⁻¹B_nS`,
/// `Q̃ = TQ_cT`, `R̃ = SR_cS`, `Ỹ = T⁻¹YT⁻¹`, `W̃ = S⁻¹WT⁻¹`. The main and
/// pole-placement LMIs are congruent to the unscaled ones (similarity
/// leaves the poles where they are) and the bound (32b) is written as
/// `[[γ T², I], [I, Ỹ]] ≻ 0` (`P ≺ γI ⇔ P̃ ≺ γT²`), so γ_c and the set of
/// feasible gains are unchanged; only the conditioning of the SDP is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerScaling {
    /// `c = 1/λmax(P*)` with `P*` the Riccati (LQR) solution of the
    /// vertex-averaged plant, so that the scaled γ is of order 1.
    Auto,
    /// [`ControllerScaling::Auto`] in balanced coordinates:
    /// `T_i = 1/√P*_ii` (unit diagonal of the scaled Riccati matrix) and
    /// `S_j = 1/√R_c,jj` (`R̃ = I` for a diagonal `R_c`: the Bryson-normalised
    /// torques, so the `−R_c⁻¹` block of (32a) is `−I`). For arms whose
    /// joints differ by orders of magnitude in inertia and torque limit (a
    /// 6-DoF arm's shoulder against its wrist), where the unscaled `R_c⁻¹`
    /// reaches 1e4 and the strictness margin drowns in the verifier's noise
    /// floor.
    Balanced,
    /// `c = 1`.
    None,
    /// An explicit `c > 0`.
    Cost(f64),
}

/// The vertex-averaged `(Ā, B̄)` of a plant.
fn averaged(plant: &PlantData) -> (DMatrix<f64>, DMatrix<f64>) {
    let h = plant.a.len() as f64;
    let a = plant
        .a
        .iter()
        .fold(DMatrix::zeros(plant.nx(), plant.nx()), |s, m| s + m)
        / h;
    let b = plant
        .b
        .iter()
        .fold(DMatrix::zeros(plant.nx(), plant.nu()), |s, m| s + m)
        / h;
    (a, b)
}

/// The cost scaling `c` of a spec (see [`ControllerScaling`]), in the
/// coordinates of the plant and spec given.
pub fn cost_scale(plant: &PlantData, spec: &ControllerSpec) -> f64 {
    match spec.scaling {
        ControllerScaling::None => 1.0,
        ControllerScaling::Cost(c) if c.is_finite() && c > 0.0 => c,
        ControllerScaling::Cost(_) => 1.0,
        ControllerScaling::Auto | ControllerScaling::Balanced => {
            let (a, b) = averaged(plant);
            match linalg::dare(&a, &b, &spec.q_c, &spec.r_c, 200) {
                Some(p) => {
                    let l = linalg::sym_max_eig(&p);
                    if l.is_finite() && l > 0.0 {
                        1.0 / l
                    } else {
                        1.0
                    }
                }
                None => 1.0,
            }
        }
    }
}

/// The diagonal coordinates `(T, S)` of a spec (`x = T x̃`, `u = S ũ`; see
/// [`ControllerScaling::Balanced`]); all ones unless balanced. Falls back
/// to `T = I` if the averaged plant has no Riccati solution.
pub fn coordinates(plant: &PlantData, spec: &ControllerSpec) -> (Vec<f64>, Vec<f64>) {
    let (nx, nu) = (plant.nx(), plant.nu());
    if spec.scaling != ControllerScaling::Balanced {
        return (vec![1.0; nx], vec![1.0; nu]);
    }
    let inv_sqrt = |v: f64| {
        if v > 0.0 && v.is_finite() {
            1.0 / v.sqrt()
        } else {
            1.0
        }
    };
    let (a, b) = averaged(plant);
    let t = match linalg::dare(&a, &b, &spec.q_c, &spec.r_c, 200) {
        Some(p) => (0..nx).map(|i| inv_sqrt(p[(i, i)])).collect(),
        None => vec![1.0; nx],
    };
    (t, (0..nu).map(|j| inv_sqrt(spec.r_c[(j, j)])).collect())
}

/// The plant and spec in the coordinates `(T, S)` of [`coordinates`]
/// (`Ã_n = T⁻¹A_nT`, `B̃_n = T⁻¹B_nS`, `Q̃ = TQ_cT`, `R̃ = SR_cS`; `C`, `C_r`
/// unchanged), and `(T, S)`.
pub(crate) fn in_coordinates(
    plant: &PlantData,
    spec: &ControllerSpec,
) -> (PlantData, ControllerSpec, Vec<f64>, Vec<f64>) {
    let (ts, ss) = coordinates(plant, spec);
    let t_m = linalg::diag(&ts);
    let t_inv = linalg::diag(&ts.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let s_m = linalg::diag(&ss);
    let scaled_plant = PlantData {
        a: plant.a.iter().map(|a| &t_inv * a * &t_m).collect(),
        b: plant.b.iter().map(|b| &t_inv * b * &s_m).collect(),
        c: plant.c.clone(),
        c_r: plant.c_r.clone(),
    };
    let scaled_spec = ControllerSpec {
        q_c: &t_m * &spec.q_c * &t_m,
        r_c: &s_m * &spec.r_c * &s_m,
        ..spec.clone()
    };
    (scaled_plant, scaled_spec, ts, ss)
}

/// `(c Q)^{1/2}`, the symmetric square root of the symmetrised `c Q`
/// (negative eigenvalues clipped to 0): the `H_c` of (32a).
pub(crate) fn cost_sqrt(q: &DMatrix<f64>, c: f64) -> DMatrix<f64> {
    let s = (q + q.transpose()) * (0.5 * c);
    let eg = s.symmetric_eigen();
    let d = DMatrix::from_diagonal(&eg.eigenvalues.map(|v| v.max(0.0).sqrt()));
    &eg.eigenvectors * d * eg.eigenvectors.transpose()
}

/// The controller LMI problem, built but not solved.
pub struct ControllerProblem {
    /// The lmi-core problem.
    pub problem: Problem,
    /// A label such as `Polya r = 3, LQR, 4 regions`.
    pub formulation: String,
    /// The cost scaling `c` the problem is written in.
    pub cost: f64,
    /// The state coordinates `T` (`x = T x̃`, diagonal; ones unless balanced).
    pub state_scale: Vec<f64>,
    /// The input coordinates `S` (`u = S ũ`, diagonal; ones unless balanced).
    pub input_scale: Vec<f64>,
    y: Expr,
    w: Vec<Vec<Expr>>,
    objective: Expr,
}

/// A solved, certified controller.
#[derive(Debug, Clone)]
pub struct ControllerDesign {
    /// Problem name.
    pub name: String,
    /// `K[n][k]` (n_u × n_x), `u_fb = −K x̂`.
    pub k: Vec<Vec<DMatrix<f64>>>,
    /// `S[n][k]` (n_r × n_u... i.e. n_u × n_r), Eq. (23).
    pub s: Vec<Vec<DMatrix<f64>>>,
    /// The common `Y` (`P = Y⁻¹`).
    pub y: DMatrix<f64>,
    /// γ_c (for [`CostBound::Trace`], the optimal `tr Γ`).
    pub gamma: f64,
    /// The regions, per shifting vertex.
    pub regions: Vec<Option<Disc>>,
    /// The formulation label.
    pub formulation: String,
    /// The a-posteriori certificate.
    pub certificate: Certificate,
    /// Measured, not certified quantities.
    pub diagnostics: Vec<Measurement>,
    /// Largest decay rate `−ln|z|/Ts` of any certified closed-loop pole, s⁻¹ (set by the caller's `ts`).
    pub fastest_pole_modulus: f64,
    /// Solver status and timings.
    pub solve: SolveInfo,
}

/// The formulation label of a spec.
pub fn formulation_label(spec: &ControllerSpec) -> String {
    let perf = match spec.performance {
        Performance::Optimal => "LQR",
        Performance::Stability => "stability only",
    };
    let nreg = spec.regions.iter().filter(|r| r.is_some()).count();
    let bound = match spec.bound {
        CostBound::LambdaMax => "",
        CostBound::Trace => ", trace bound",
    };
    format!(
        "{}, {perf}, {} gain set(s), {nreg} region(s){bound}",
        spec.relaxation.label(),
        spec.regions.len()
    )
}

fn check_spec(plant: &PlantData, spec: &ControllerSpec) -> Result<(), SynthError> {
    let (nx, nu) = (plant.nx(), plant.nu());
    let name = &spec.name;
    if spec.q_c.shape() != (nx, nx) || spec.r_c.shape() != (nu, nu) {
        return Err(SynthError::Input(format!(
            "{name}: Q_c is {:?} and R_c is {:?}, expected ({nx}, {nx}) and ({nu}, {nu})",
            spec.q_c.shape(),
            spec.r_c.shape()
        )));
    }
    if linalg::sym_min_eig(&spec.r_c) <= 0.0 || !spec.r_c.iter().all(|v| v.is_finite()) {
        return Err(SynthError::Input(format!(
            "{name}: R_c must be symmetric positive definite"
        )));
    }
    if linalg::sym_min_eig(&spec.q_c) < -1e-12 * linalg::max_abs(&spec.q_c)
        || !spec.q_c.iter().all(|v| v.is_finite())
    {
        return Err(SynthError::Input(format!(
            "{name}: Q_c must be symmetric positive semidefinite"
        )));
    }
    if spec.regions.is_empty() {
        return Err(SynthError::Input(format!(
            "{name}: at least one gain set (region) is needed"
        )));
    }
    for (k, d) in spec.regions.iter().enumerate() {
        if let Some(d) = d {
            if !(d.rho > 0.0 && d.sigma.is_finite()) {
                return Err(SynthError::Input(format!(
                    "{name}: region {} σ = {}, ρ = {} is not a disc",
                    k + 1,
                    d.sigma,
                    d.rho
                )));
            }
        }
    }
    Ok(())
}

/// Builds the controller problem (without solving).
pub fn build_controller(
    plant: &PlantData,
    spec: &ControllerSpec,
) -> Result<ControllerProblem, SynthError> {
    plant.check()?;
    check_spec(plant, spec)?;
    let (nx, nu, h, nk) = (plant.nx(), plant.nu(), plant.a.len(), spec.regions.len());
    let name = spec.name.as_str();
    let e = |e: lmi_core::Error| lmi_err(name, e);
    // Balanced coordinates (identity unless ControllerScaling::Balanced).
    let (scaled_plant, scaled_spec, ts, ss) = in_coordinates(plant, spec);
    let (plant, spec) = (&scaled_plant, &scaled_spec);
    let cost = cost_scale(plant, spec);
    let h_c = cost_sqrt(&spec.q_c, cost);
    let r_inv = linalg::inverse(&(&spec.r_c * cost))
        .ok_or_else(|| SynthError::Input(format!("{name}: R_c is singular")))?;
    let r_inv = (&r_inv + r_inv.transpose()) * 0.5;
    let at: Vec<DMatrix<f64>> = plant.a.iter().map(|a| a.transpose()).collect();
    let bt: Vec<DMatrix<f64>> = plant.b.iter().map(|b| b.transpose()).collect();

    let mut p = Problem::named(name);
    p.set_margin(spec.margin).map_err(|e| lmi_err(name, e))?;
    let y = p.sym("Y", nx);
    let w: Vec<Vec<Expr>> = (0..h)
        .map(|n| {
            (0..nk)
                .map(|k| p.full(&format!("W_{},{}", n + 1, k + 1), nu, nx))
                .collect()
        })
        .collect();
    let objective = match spec.bound {
        CostBound::LambdaMax => {
            let g = p.scalar("gamma_c");
            // P ≺ γI  ⇔  P̃ ≺ γT² (T = I unless balanced).
            let t2 = linalg::diag(&ts.iter().map(|v| v * v).collect::<Vec<_>>());
            let m = sym_block![[g.rkron(&t2), eye(1.0)], [STAR, &y]].map_err(e)?;
            p.add(m.posdef(), "(32b) bound", Category::Definition)
                .map_err(e)?;
            g
        }
        CostBound::Trace => {
            // P ≺ Γ  ⇔  P̃ ≺ Γ̃ = TΓT, tr Γ = tr(Γ̃ T⁻²).
            let g = p.sym("Gamma_c", nx);
            let m = sym_block![[&g, eye(1.0)], [STAR, &y]].map_err(e)?;
            p.add(m.posdef(), "(32b') trace bound", Category::Definition)
                .map_err(e)?;
            let t_inv2 = linalg::diag(&ts.iter().map(|v| 1.0 / (v * v)).collect::<Vec<_>>());
            (&g * &t_inv2).trace()
        }
    };
    let yh = &y * h_c.transpose();
    for (k, region_k) in spec.regions.iter().enumerate() {
        let wk: Vec<&Expr> = w.iter().map(|w_n| &w_n[k]).collect();
        let main = |j1: usize, j2: usize| -> Result<Expr, lmi_core::Error> {
            let off = &y * &at[j1] - wk[j1].t() * &bt[j2];
            match spec.performance {
                Performance::Optimal => sym_block![
                    [-&y, off, &yh, wk[j1].t()],
                    [STAR, -&y, 0, 0],
                    [STAR, 0, eye(-1.0), 0],
                    [STAR, 0, 0, -&r_inv],
                ],
                Performance::Stability => sym_block![[-&y, off], [STAR, -&y]],
            }
        };
        let region = region_k.map(|d| Region::Disc {
            center: d.sigma,
            radius: d.rho,
        });
        let pole = |j1: usize, j2: usize| -> Result<Expr, lmi_core::Error> {
            let z = &plant.a[j1] * &y - &plant.b[j2] * wk[j1];
            match &region {
                Some(r) => r.lmi(&y, &z),
                None => Ok(z),
            }
        };
        let ks = if nk > 1 {
            format!(" region {}", k + 1)
        } else {
            String::new()
        };
        match spec.relaxation {
            Relaxation::Pairwise => {
                // every ordered pair (j₁, j₂) of vertices, `what` (j₁, j₂) ≺ 0
                let mut pairs = |what: &dyn Fn(usize, usize) -> Result<Expr, lmi_core::Error>,
                                 eq: &str,
                                 cat: Category|
                 -> Result<(), SynthError> {
                    for j1 in 0..h {
                        for j2 in 0..h {
                            let m = what(j1, j2).map_err(e)?;
                            let label = format!("({eq}){ks} pair ({},{})", j1 + 1, j2 + 1);
                            p.add(m.negdef(), label, cat).map_err(e)?;
                        }
                    }
                    Ok(())
                };
                pairs(&main, "32a", Category::MainLmi)?;
                if region.is_some() {
                    pairs(&pole, "33", Category::PolePlacement)?;
                }
            }
            Relaxation::Polya(r) => {
                for ps in lmi_core::polya_pair_sums(r, h, main).map_err(e)? {
                    let label = format!("(34a){ks} Polya r={r} {}", ps.label());
                    p.add(ps.expr.negdef(), label, Category::MainLmi)
                        .map_err(e)?;
                }
                if region.is_some() {
                    for ps in lmi_core::polya_pair_sums(r, h, pole).map_err(e)? {
                        let label = format!("(34b){ks} Polya r={r} {}", ps.label());
                        p.add(ps.expr.negdef(), label, Category::PolePlacement)
                            .map_err(e)?;
                    }
                }
            }
        }
    }
    p.minimize(&objective).map_err(e)?;
    Ok(ControllerProblem {
        cost,
        state_scale: ts,
        input_scale: ss,
        problem: p,
        formulation: formulation_label(spec),
        y,
        w,
        objective,
    })
}

const CTRL_RELAX: &str =
    "raise controller.polya_r, widen the settling-time range (controller.settling_time), \
                          or lower controller.overlap_p (more overlap between the regions)";

/// The feedforward scaling `[C_r (I + B K − A)⁻¹ B]⁻¹` (Eq. 23); `None` if singular.
pub fn feedforward(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    c_r: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let nx = a.nrows();
    let m = DMatrix::<f64>::identity(nx, nx) + b * k - a;
    let dc = c_r * linalg::solve(&m, b)?;
    if dc.is_square() {
        linalg::inverse(&dc)
    } else {
        dc.pseudo_inverse(1e-12).ok()
    }
}

/// Builds, solves, extracts and certifies a controller. `ts` (s) converts
/// pole moduli to decay rates in the diagnostics. An infeasible problem is an
/// error; a solved one is returned with its certificate, which may have
/// failed ([`ControllerDesign::require_certified`]).
pub fn synthesize_controller(
    plant: &PlantData,
    spec: &ControllerSpec,
    ts: f64,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
) -> Result<ControllerDesign, SynthError> {
    let t0 = std::time::Instant::now();
    let cp = build_controller(plant, spec)?;
    let build_time = t0.elapsed().as_secs_f64();
    let name = spec.name.clone();
    let (sol, report, mut info) = solve_problem(
        &cp.problem,
        &name,
        &cp.formulation,
        settings,
        tol,
        CTRL_RELAX,
    )?;
    info.build_time = build_time;
    let ev = |ex: &Expr| sol.value(ex).map_err(|e| lmi_err(&name, e));
    // back from the scaled problem: Y = c T Ỹ T, W = c S W̃ T (K = S W̃ Ỹ⁻¹ T⁻¹), γ = γ̃ / c
    let t_m = linalg::diag(&cp.state_scale);
    let s_m = linalg::diag(&cp.input_scale);
    let y = ev(&cp.y)?;
    let y = &t_m * (&y + y.transpose()) * &t_m * (0.5 * cp.cost);
    let gamma = sol.scalar(&cp.objective).map_err(|e| lmi_err(&name, e))? / cp.cost;
    let (h, nk) = (plant.a.len(), spec.regions.len());
    let mut k_all = vec![];
    let mut s_all = vec![];
    for n in 0..h {
        let mut kr = vec![];
        let mut sr = vec![];
        for k in 0..nk {
            let w = &s_m * ev(&cp.w[n][k])? * &t_m * cp.cost;
            // K = W Y⁻¹  ⇔  Y Kᵀ = Wᵀ (Y symmetric)
            let kt = linalg::solve(&y, &w.transpose()).ok_or_else(|| SynthError::NotCertified {
                problem: name.clone(),
                formulation: cp.formulation.clone(),
                detail: "Y is singular at the solution".into(),
            })?;
            let kk = kt.transpose();
            let s = feedforward(&plant.a[n], &plant.b[n], &kk, &plant.c_r).ok_or_else(|| {
                SynthError::NotCertified {
                    problem: name.clone(),
                    formulation: cp.formulation.clone(),
                    detail: format!(
                        "the feedforward S_{},{} of Eq. (23) is singular",
                        n + 1,
                        k + 1
                    ),
                }
            })?;
            kr.push(kk);
            sr.push(s);
        }
        k_all.push(kr);
        s_all.push(sr);
    }
    let mut d = ControllerDesign {
        name: name.clone(),
        k: k_all,
        s: s_all,
        y,
        gamma,
        regions: spec.regions.clone(),
        formulation: cp.formulation.clone(),
        certificate: cert_from_report(&name, &cp.formulation, &report, Some(&info)),
        diagnostics: vec![],
        fastest_pole_modulus: 1.0,
        solve: info,
    };
    check_controller(plant, spec, ts, &mut d);
    Ok(d)
}

/// Evaluates the LMIs of `spec` on `plant` ((32a)/(34a), (32b), (33)/(34b),
/// built by [`build_controller`] in the coordinates it chooses) at a given
/// point in original coordinates — the common `Y` (n_x × n_x), the gains
/// `K[n][k]` (n_u × n_x, `W_{n,k} = K_{n,k} Y`) and γ_c — with lmi-core's
/// own eigenvalue checks, without solving. The point is mapped into the
/// problem's coordinates exactly as [`synthesize_controller`] maps a
/// solution back (`Ỹ = T⁻¹YT⁻¹/c`, `W̃ = S⁻¹WT⁻¹/c`, `γ̃ = cγ`). Used to
/// certify a solution assembled from smaller problems
/// ([`super::blocks`]). Only the [`CostBound::LambdaMax`] bound (the
/// paper's) has a scalar γ to map; [`CostBound::Trace`] is an input error.
pub fn verify_controller(
    plant: &PlantData,
    spec: &ControllerSpec,
    y: &DMatrix<f64>,
    k: &[Vec<DMatrix<f64>>],
    gamma: f64,
    tol: &VerifyTolerances,
) -> Result<lmi_core::VerifyReport, SynthError> {
    let name = spec.name.as_str();
    if spec.bound != CostBound::LambdaMax {
        return Err(SynthError::Input(format!(
            "{name}: a given point can be verified for the λmax bound (32b) only"
        )));
    }
    let cp = build_controller(plant, spec)?;
    let (h, nk) = (plant.a.len(), spec.regions.len());
    if y.shape() != (plant.nx(), plant.nx())
        || k.len() != h
        || k.iter()
            .any(|r| r.len() != nk || r.iter().any(|m| m.shape() != (plant.nu(), plant.nx())))
    {
        return Err(SynthError::Input(format!(
            "{name}: the point to verify needs Y of {0}×{0} and {h}×{nk} gains of {1}×{0}",
            plant.nx(),
            plant.nu()
        )));
    }
    let e = |e: lmi_core::Error| lmi_err(name, e);
    let inv = |v: &[f64]| linalg::diag(&v.iter().map(|x| 1.0 / x).collect::<Vec<_>>());
    let t_inv = inv(&cp.state_scale);
    let s_inv = inv(&cp.input_scale);
    let mut x = vec![0.0; cp.problem.n_scalars()];
    let y_s = &t_inv * y * &t_inv / cp.cost;
    cp.problem
        .set_value(&mut x, &cp.y, &((&y_s + y_s.transpose()) * 0.5))
        .map_err(e)?;
    for (n, k_n) in k.iter().enumerate().take(h) {
        for (kk, k_nk) in k_n.iter().enumerate().take(nk) {
            let w_s = &s_inv * (k_nk * y) * &t_inv / cp.cost;
            cp.problem
                .set_value(&mut x, &cp.w[n][kk], &w_s)
                .map_err(e)?;
        }
    }
    cp.problem
        .set_value(
            &mut x,
            &cp.objective,
            &DMatrix::from_element(1, 1, gamma * cp.cost),
        )
        .map_err(e)?;
    cp.problem.verify(&x, tol).map_err(e)
}

impl ControllerDesign {
    /// `Ok` if the certificate passed, else [`SynthError::NotCertified`]
    /// naming the first failed check.
    pub fn require_certified(&self) -> Result<(), SynthError> {
        super::common::require_certified(&self.certificate, &self.formulation)
    }
}

/// Worst disc excess `max |z − σ| − ρ` and spectral radius of a matrix.
fn pole_stats(m: &DMatrix<f64>, disc: Option<Disc>) -> (f64, f64, f64) {
    let ev = linalg::eigenvalues(m);
    let rho = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let min_mod = ev.iter().map(|z| z.norm()).fold(f64::INFINITY, f64::min);
    let exc = disc.map_or(f64::NEG_INFINITY, |d| {
        ev.iter()
            .map(|&z| linalg::disc_excess(z, d.sigma, d.rho))
            .fold(f64::NEG_INFINITY, linalg::nan_max)
    });
    (exc, rho, min_mod)
}

/// Pole checks: the closed loops the LMIs cover must have their poles in
/// region `k`; the others are measured.
pub(crate) fn check_controller(
    plant: &PlantData,
    spec: &ControllerSpec,
    ts: f64,
    d: &mut ControllerDesign,
) {
    let (h, nk) = (plant.a.len(), spec.regions.len());
    let np = plant.n_params();
    let cert = &mut d.certificate;
    let mut diag = vec![];
    let mut fastest = f64::INFINITY; // smallest pole modulus among covered loops
    let ks = |k: usize| {
        if nk > 1 {
            format!(" region {}", k + 1)
        } else {
            String::new()
        }
    };
    for k in 0..nk {
        let disc = spec.regions[k];
        // Covered: A_n − B_n K_{n,k} at every vertex …
        let mut worst_exc = f64::NEG_INFINITY;
        let mut worst_rho = 0.0f64;
        for n in 0..h {
            let acl = &plant.a[n] - &plant.b[n] * &d.k[n][k];
            let (exc, rho, mm) = pole_stats(&acl, disc);
            worst_exc = worst_exc.max(exc);
            worst_rho = worst_rho.max(rho);
            fastest = fastest.min(mm);
        }
        // … and A(μ) − B(μ) K_k(μ) inside the polytope.
        for t in super::ruio::interior_points(np) {
            let mu = linalg::box_weights(&t);
            let kmu = linalg::combine(&mu, &d.k.iter().map(|r| r[k].clone()).collect::<Vec<_>>());
            let acl = linalg::combine(&mu, &plant.a) - linalg::combine(&mu, &plant.b) * kmu;
            let (exc, rho, mm) = pole_stats(&acl, disc);
            worst_exc = worst_exc.max(exc);
            worst_rho = worst_rho.max(rho);
            fastest = fastest.min(mm);
        }
        if let Some(dd) = disc {
            cert.pole_checks.push(Margin {
                label: format!(
                    "eig(A(μ) − B(μ)K{}(μ)) in disc σ = {:.4}, ρ = {:.4} at the vertices and interior grid (max |z − σ| − ρ)",
                    ks(k),
                    dd.sigma,
                    dd.rho
                ),
                value: worst_exc,
                ok: worst_exc < 0.0,
            });
        }
        cert.pole_checks.push(Margin {
            label: format!(
                "spectral radius of A(μ) − B(μ)K{}(μ), vertices and interior grid",
                ks(k)
            ),
            value: worst_rho,
            ok: worst_rho < 1.0,
        });
        // Cross combinations A_n − B_m K_{n,k}, n ≠ m: covered pairwise only.
        let mut cross_exc = f64::NEG_INFINITY;
        let mut cross_rho = 0.0f64;
        for n in 0..h {
            for m in 0..h {
                if n != m {
                    let acl = &plant.a[n] - &plant.b[m] * &d.k[n][k];
                    let (exc, rho, _) = pole_stats(&acl, disc);
                    cross_exc = cross_exc.max(exc);
                    cross_rho = cross_rho.max(rho);
                }
            }
        }
        if h > 1 {
            if spec.relaxation == Relaxation::Pairwise {
                if disc.is_some() {
                    cert.pole_checks.push(Margin {
                        label: format!("eig(A_n − B_m K_n{}) in its disc for n ≠ m (pairwise form covers them)", ks(k)),
                        value: cross_exc,
                        ok: cross_exc < 0.0,
                    });
                }
            } else {
                diag.push(Measurement::new(
                    &format!("eig(A_n − B_m K_n{}) for n ≠ m outside its disc by (not covered by Polya sums)", ks(k)),
                    cross_exc,
                    "max |z − σ| − ρ; negative = inside",
                ));
            }
            diag.push(Measurement::new(
                &format!("spectral radius of A_n − B_m K_n{}, n ≠ m", ks(k)),
                cross_rho,
                "",
            ));
        }
        let kmax = (0..h)
            .map(|n| linalg::norm2(&d.k[n][k]))
            .fold(0.0, f64::max);
        diag.push(Measurement::new(
            &format!("largest ‖K_n{}‖₂", ks(k)),
            kmax,
            "N·m per state unit",
        ));
    }
    let rate = if fastest > 0.0 {
        -fastest.ln() / ts
    } else {
        f64::INFINITY
    };
    diag.push(Measurement::new(
        "fastest certified closed-loop pole: decay rate −ln|z|/Ts",
        rate,
        &format!("1/s; |z| = {fastest:.6}"),
    ));
    d.fastest_pole_modulus = fastest;
    cert.pole_checks
        .extend(diag.iter().flat_map(Measurement::to_margins));
    d.diagnostics = diag;
    cert.certified = cert.certified && cert.pole_checks.iter().all(|m| m.ok);
}
