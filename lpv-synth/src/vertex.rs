//! Vertex-dependent Lyapunov shifting for one joint block: the extended
//! (slack-variable) LMIs of de Oliveira, Bernussou and Geromel (1999) and
//! Daafouz and Bernussou (2001), with a common slack `G`, per-vertex
//! `S_i`, `W_i` and gains `K_i = W_i G⁻¹` (see `docs/arms.md`, "Vertex
//! Lyapunov matrices").
//!
//! # The LMIs
//!
//! For a block with constant `A`, `B` (one scheduling vertex) and shifting
//! vertices `i` (a one-joint block: `i ∈ {slow, fast}`, ψ_i ∈ {0, 1}), with
//! `W_i` the variable `K_i G`:
//!
//! * decrease with cost, for every ordered pair `(i, j)` (ψ at step k and
//!   at k + 1):
//!   `[[G + Gᵀ − S_i, (A G − B W_i)ᵀ, Gᵀ Q_c^{1/2}, W_iᵀ], [*, S_j, 0, 0],
//!     [*, 0, I, 0], [*, 0, 0, R_c⁻¹]] ≻ 0`. By the Schur complement it is
//!   `G + Gᵀ − S_i ≻ Gᵀ (A_iᵀ S_j⁻¹ A_i + Q_c + K_iᵀ R_c K_i) G`
//!   (`A_i = A − B K_i`), and `Gᵀ S_i⁻¹ G ⪰ G + Gᵀ − S_i` (expand
//!   `(G − S_i)ᵀ S_i⁻¹ (G − S_i) ⪰ 0`), so `G` is nonsingular and
//!   `A_iᵀ S_j⁻¹ A_i − S_i⁻¹ ≺ −(Q_c + K_iᵀ R_c K_i)`: `V(x, ψ) =
//!   xᵀ S(ψ)⁻¹ x` decreases along `x⁺ = (A − B K(ψ_k)) x` by at least the
//!   LQR stage cost of Eq. (26). The LMI is affine in `(S_i, W_i)` and in
//!   `S_j` separately, so with `S(ψ) = Σ ν_m S_m`, `W(ψ) = Σ ν_m W_m` it
//!   holds for every `(ψ_k, ψ_{k+1})` in the box once it holds at the
//!   corners, and `W(ψ) G⁻¹ = Σ ν_m K_m` is the runtime's blend of Eq. (28):
//!   the certificate holds for arbitrarily fast ψ;
//! * the cost bound (the role of Eq. 32b) at every vertex,
//!   `[[γ_c I, I], [I, S_i]] ≻ 0`, i.e. `S_i⁻¹ ≺ γ_c I`, so that
//!   `J_c ≤ V(x₀, ψ₀) ≤ γ_c ‖x₀‖²`;
//! * the pole region of vertex i (the disc `(σ_i, ρ_i)` of Eq. 31, the role
//!   of Eq. 33) with its own `S^D_i ≻ 0`:
//!   `[[ρ_i S^D_i, (A − σ_i I) G − B W_i], [*, ρ_i (G + Gᵀ − S^D_i)]] ≻ 0`,
//!   the extended Schur condition on `M_i = (A − B K_i − σ_i I)/ρ_i` (as
//!   above, `Gᵀ (S^D_i⁻¹ − M_iᵀ S^D_i⁻¹ M_i) G ≻ 0`): the poles of the
//!   frozen vertex loop `A − B K_i` lie in disc i;
//! * minimise γ_c.
//!
//! There is no common Lyapunov matrix, so one `Y` no longer pulls both
//! gains together; but the common slack keeps the necessary condition of
//! `docs/arms.md` for one input per block: the two discs must intersect
//! (`G` takes the role of `Y` in the argument; derivation there).
//!
//! The problem is solved in the coordinates of
//! [`super::controller::coordinates`] with the cost scaling of
//! [`super::controller::cost_scale`] (`S̃ = T⁻¹ S T⁻¹ / c`, `G̃ = T⁻¹ G
//! T⁻¹ / c`, `W̃ = S_u⁻¹ W T⁻¹ / c`, `γ̃ = c γ`; the bound is then
//! `[[γ̃ T², I], [I, S̃_i]] ≻ 0`), and checked a posteriori in the plant's
//! coordinates with this module's own eigenvalues
//! ([`vertex_checks`]).

use super::common::{cert_from_report, lmi_err, solve_problem, Performance, PlantData, SolveInfo};
use super::controller::{
    cost_scale, cost_sqrt, feedforward, formulation_label, in_coordinates, ControllerDesign,
    ControllerSpec, CostBound,
};
use super::error::SynthError;
use super::linalg;
use lmi_core::{eye, sym_block, Category, Expr, Problem, SolverSettings, VerifyTolerances, STAR};
use lpv_runtime::gains::Margin;
use nalgebra::DMatrix;

/// The Lyapunov function the per-joint shifting controller is certified
/// with (`[controller] lyapunov`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ShiftingLyapunov {
    /// One `Y` common to every shifting vertex (Eqs. 32–34 as the paper
    /// writes them; `V = xᵀ Y⁻¹ x`).
    #[default]
    Common,
    /// One `S_i` per shifting vertex and a common slack `G` (this module;
    /// `V = xᵀ S(ψ)⁻¹ x`).
    Vertex,
}

/// A solved vertex-Lyapunov block: the design (gains, feedforward, γ_c,
/// certificate; its `y` is the slow vertex's `S_1`) and the per-vertex
/// Lyapunov matrices `S_i` and slack `G`, in the plant's coordinates.
#[derive(Debug, Clone)]
pub struct VertexDesign {
    /// The design as the shifting assembly uses it.
    pub design: ControllerDesign,
    /// `S_i` (n_x × n_x, symmetric ≻ 0), one per shifting vertex.
    pub s: Vec<DMatrix<f64>>,
    /// The common slack `G` (n_x × n_x).
    pub g: DMatrix<f64>,
}

/// Solves the vertex-Lyapunov problem of the module docs for one block:
/// `plant` with one scheduling vertex, `spec` with the LQR performance, the
/// λmax bound and one disc per shifting vertex. Certified by lmi-core's
/// check of the solved LMIs and by [`vertex_checks`] in the plant's
/// coordinates.
pub fn synthesize_vertex_block(
    plant: &PlantData,
    spec: &ControllerSpec,
    ts: f64,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
) -> Result<VertexDesign, SynthError> {
    plant.check()?;
    let name = spec.name.as_str();
    let discs: Option<Vec<_>> = spec.regions.iter().copied().collect();
    let discs = match discs {
        Some(d)
            if plant.a.len() == 1
                && spec.performance == Performance::Optimal
                && spec.bound == CostBound::LambdaMax
                && spec.q_c.shape() == (plant.nx(), plant.nx())
                && spec.r_c.shape() == (plant.nu(), plant.nu())
                && d.iter().all(|d| d.rho > 0.0 && d.sigma.is_finite()) =>
        {
            d
        }
        _ => {
            return Err(SynthError::Input(format!(
                "{name}: the vertex Lyapunov form (`controller.lyapunov = \"vertex\"`) needs \
                 a block with constant A, B (one scheduling vertex; got {}), the LQR \
                 performance, the λmax bound (32b), Q_c and R_c of the block's sizes and a \
                 disc for every shifting vertex",
                plant.a.len()
            )))
        }
    };
    if linalg::sym_min_eig(&spec.r_c) <= 0.0 {
        return Err(SynthError::Input(format!(
            "{name}: R_c must be symmetric positive definite"
        )));
    }
    let nk = discs.len();
    let t0 = std::time::Instant::now();
    // Coordinates and cost scaling, as the common-Y problem's.
    let (scaled, scaled_spec, tv, sv) = in_coordinates(plant, spec);
    let t_m = linalg::diag(&tv);
    let t_inv = linalg::diag(&tv.iter().map(|v| 1.0 / v).collect::<Vec<_>>());
    let s_m = linalg::diag(&sv);
    let cost = cost_scale(&scaled, &scaled_spec);
    let (a, b) = (scaled.a[0].clone(), scaled.b[0].clone());
    let h_c = cost_sqrt(&scaled_spec.q_c, cost);
    let r_inv = linalg::inverse(&(&scaled_spec.r_c * cost))
        .ok_or_else(|| SynthError::Input(format!("{name}: R_c is singular")))?;
    let r_inv = (&r_inv + r_inv.transpose()) * 0.5;
    let t2 = linalg::diag(&tv.iter().map(|v| v * v).collect::<Vec<_>>());
    let data = Scaled {
        a,
        b,
        h_c,
        r_inv,
        t2,
        discs: &discs,
    };
    let formulation = format!(
        "{}, vertex Lyapunov S_i, common slack G",
        formulation_label(spec)
    );
    let relax = "lower controller.overlap_p (more overlap between the regions) or widen \
                 controller.settling_time";
    // Phase 1: minimise γ_c (the paper's objective).
    let (p, hd) = build(name, &data, spec.margin, Mode::MinGamma)?;
    let build_time = t0.elapsed().as_secs_f64();
    let mut info = SolveInfo::default();
    // γ̃ fixed, the common margin maximised: Some if solved and verified.
    let centre = |g: f64, info: &mut SolveInfo| -> Result<Option<Point>, SynthError> {
        let (p, hd) = build(name, &data, spec.margin, Mode::Centre(g))?;
        Ok(
            match solve_problem(&p, name, &formulation, settings, tol, relax) {
                Ok((sol, report, i)) => {
                    info.accumulate(&i);
                    info.status = i.status.clone();
                    info.reduced_accuracy = i.reduced_accuracy;
                    // t ≥ 0: F ≻ tI + εI ⪰ εI, the LMIs themselves hold
                    let t = hd.t.as_ref().map_or(Ok(0.0), |t| sol.scalar(t));
                    let t = t.map_err(|er| lmi_err(name, er))?;
                    (report.passed() && t >= 0.0).then_some((sol, report, hd, g))
                }
                Err(_) => None,
            },
        )
    };
    let mut how = String::new();
    let mut first_err = None;
    let mut best: Option<Point> = None;
    let mut uncertified: Option<Point> = None;
    let mut start = 1.0;
    match solve_problem(&p, name, &formulation, settings, tol, relax) {
        Ok((sol, report, i)) => {
            info = i;
            let g = sol.scalar(&hd.gamma).map_err(|er| lmi_err(name, er))?;
            if report.passed() {
                best = Some((sol, report, hd, g));
            } else {
                // Phase 2: the optimum sits on the boundary of the LMIs,
                // where a reduced-accuracy solve leaves them violated by
                // ~1e-6: γ_c backed off by GAMMA_BACKOFF and fixed, maximise
                // a common margin t ≤ 1 (`F − tI ≻ 0` for every LMI).
                let fixed = g * (1.0 + GAMMA_BACKOFF);
                best = centre(fixed, &mut info)?;
                how = format!(", centred at γ_c + {:.0} %", 100.0 * GAMMA_BACKOFF);
                start = fixed;
                uncertified = Some((sol, report, hd, g));
            }
        }
        Err(e) => first_err = Some(e),
    }
    if best.is_none() {
        // Phase 3 (Clarabel stopped short of the optimum, or the centred
        // point failed): the smallest γ̃ at which the centred problem is
        // solved and verified, by doubling then geometric bisection to 1 %.
        how = ", γ_c by bisection on centred problems".into();
        let (mut lo, mut hi) = (0.0f64, start);
        for _ in 0..BISECTION_STEPS {
            if let Some(pt) = centre(hi, &mut info)? {
                best = Some(pt);
                break;
            }
            (lo, hi) = (hi, 2.0 * hi);
        }
        for _ in 0..BISECTION_STEPS {
            if best.is_none() || (lo > 0.0 && hi / lo < 1.01) {
                break;
            }
            let mid = if lo > 0.0 { (lo * hi).sqrt() } else { 0.5 * hi };
            match centre(mid, &mut info)? {
                Some(pt) => (best, hi) = (Some(pt), mid),
                None => lo = mid,
            }
        }
    }
    info.build_time = build_time;
    let (sol, report, hd, gamma_s) = match (best, uncertified, first_err) {
        (Some(pt), _, _) => pt,
        // solved, not verified: returned with its failed certificate
        (None, Some(pt), _) => {
            how.clear();
            pt
        }
        (None, None, Some(e)) => return Err(e),
        (None, None, None) => {
            return Err(SynthError::NotCertified {
                problem: name.to_string(),
                formulation,
                detail: "no γ_c found at which the vertex LMIs are solved and verified".into(),
            })
        }
    };
    let formulation = format!("{formulation}{how}");
    let (g, s, w) = (&hd.g, &hd.s, &hd.w);
    let ev = |ex: &Expr| sol.value(ex).map_err(|er| lmi_err(name, er));
    // Back to the plant's coordinates: G = c T G̃ T, S = c T S̃ T,
    // K = S_u K̃ T⁻¹ with K̃ = W̃ G̃⁻¹, γ = γ̃ / c.
    let g_s = ev(g)?;
    let singular = |what: &str| SynthError::NotCertified {
        problem: name.to_string(),
        formulation: formulation.clone(),
        detail: format!("{what} is singular at the solution"),
    };
    let g_inv = linalg::inverse(&g_s).ok_or_else(|| singular("G"))?;
    let gamma_v = gamma_s / cost;
    let mut k = vec![];
    let mut ff = vec![];
    let mut s_out = vec![];
    for i in 0..nk {
        let kk = &s_m * (ev(&w[i])? * &g_inv) * &t_inv;
        let si = ev(&s[i])?;
        s_out.push(&t_m * (&si + si.transpose()) * &t_m * (0.5 * cost));
        let sf = feedforward(&plant.a[0], &plant.b[0], &kk, &plant.c_r)
            .ok_or_else(|| singular(&format!("the feedforward S_1,{} of Eq. (23)", i + 1)))?;
        k.push(kk);
        ff.push(sf);
    }
    // γ_c as certified: the LMI's, or the largest λmax(S_i⁻¹) where that is
    // larger (the bound LMI's margin is absolute, in coordinates where
    // its entries can be large; the decrease alone gives J_c ≤ x₀ᵀS(ψ₀)⁻¹x₀
    // and S(ψ)⁻¹ ≼ Σ ν_i S_i⁻¹, so the largest λmax(S_i⁻¹) is a bound).
    let p_max = s_out
        .iter()
        .map(|si| linalg::inverse(si).map_or(f64::INFINITY, |p| linalg::sym_max_eig(&p)))
        .fold(0.0, linalg::nan_max);
    let gamma_v = gamma_v.max(p_max);
    let mut certificate = cert_from_report(name, &formulation, &report, Some(&info));
    certificate.pole_checks.push(Margin {
        label: format!(
            "measured: γ_c of the LMI (V-b) {:.6e}; certified γ_c = max(that, max_i λmax(S_i⁻¹)) \
             (value)",
            gamma_s / cost
        ),
        value: gamma_v,
        ok: true,
    });
    let checks = vertex_checks(plant, spec, &k, &s_out, gamma_v);
    certificate.certified = certificate.certified && checks.iter().all(|m| m.ok);
    certificate.pole_checks.extend(checks);
    let mut design = ControllerDesign {
        name: name.to_string(),
        k: vec![k],
        s: vec![ff],
        y: s_out[0].clone(),
        gamma: gamma_v,
        regions: spec.regions.clone(),
        formulation,
        certificate,
        diagnostics: vec![],
        fastest_pole_modulus: 1.0,
        solve: info,
    };
    super::controller::check_controller(plant, spec, ts, &mut design);
    Ok(VertexDesign {
        design,
        s: s_out,
        g: &t_m * g_s * &t_m * cost,
    })
}

/// Relative back-off of γ_c for the centring solve of
/// [`synthesize_vertex_block`] (run when the γ-optimal point fails its
/// verification).
pub const GAMMA_BACKOFF: f64 = 0.05;

/// A block's data in the problem's coordinates.
struct Scaled<'a> {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// `(c Q̃)^{1/2}`.
    h_c: DMatrix<f64>,
    /// `(c R̃)⁻¹`.
    r_inv: DMatrix<f64>,
    /// `T²` of the bound.
    t2: DMatrix<f64>,
    discs: &'a [lpv_runtime::gains::Disc],
}

/// The variables of one vertex problem.
struct Handles {
    g: Expr,
    s: Vec<Expr>,
    w: Vec<Expr>,
    /// γ̃ (a variable, or the fixed constant of the centring solve).
    gamma: Expr,
    /// The common margin t of the centring solve (`F − tI ≻ 0`; the LMIs
    /// themselves hold where t ≥ 0).
    t: Option<Expr>,
}

/// The most doublings, and the most bisection steps, of the search for γ_c
/// in [`synthesize_vertex_block`]'s third phase.
pub const BISECTION_STEPS: usize = 40;

/// A solved and verified point: the solution, its report, its variables
/// and γ̃.
type Point = (lmi_core::Solution, lmi_core::VerifyReport, Handles, f64);

/// What a vertex problem optimises.
#[derive(Clone, Copy)]
enum Mode {
    /// Minimise γ̃ (the paper's objective).
    MinGamma,
    /// γ̃ fixed at this value, maximise the common margin t ≤ 1.
    Centre(f64),
}

/// The LMIs of the module docs, with the objective of `mode`.
fn build(
    name: &str,
    d: &Scaled<'_>,
    margin: f64,
    mode: Mode,
) -> Result<(Problem, Handles), SynthError> {
    let e = |e: lmi_core::Error| lmi_err(name, e);
    let (nx, nu, nk) = (d.a.nrows(), d.b.ncols(), d.discs.len());
    let mut p = Problem::named(name);
    p.set_margin(margin).map_err(e)?;
    let g = p.full("G", nx, nx);
    let s: Vec<Expr> = (0..nk)
        .map(|i| p.sym(&format!("S_{}", i + 1), nx))
        .collect();
    let sd: Vec<Expr> = (0..nk)
        .map(|i| p.sym(&format!("S^D_{}", i + 1), nx))
        .collect();
    let w: Vec<Expr> = (0..nk)
        .map(|i| p.full(&format!("W_{}", i + 1), nu, nx))
        .collect();
    let (gamma, t) = match mode {
        Mode::MinGamma => (p.scalar("gamma_c"), None),
        Mode::Centre(v) => (Expr::scalar_constant(v), Some(p.scalar("t"))),
    };
    // F − tI (centring) or F
    let less = |m: Expr, n: usize| match &t {
        Some(t) => m - t.rkron(&DMatrix::identity(n, n)),
        None => m,
    };
    let gg = &g + g.t();
    let gq = g.t() * &d.h_c;
    for i in 0..nk {
        let acl_g = &d.a * &g - &d.b * &w[i];
        for j in 0..nk {
            let m = sym_block![
                [&gg - &s[i], acl_g.t(), &gq, w[i].t()],
                [STAR, &s[j], 0, 0],
                [STAR, 0, eye(1.0), 0],
                [STAR, 0, 0, &d.r_inv],
            ]
            .map_err(e)?;
            p.add(
                less(m, 3 * nx + nu).posdef(),
                format!("(V-a) decrease, vertex {} → {}", i + 1, j + 1),
                Category::MainLmi,
            )
            .map_err(e)?;
        }
        let m = sym_block![[gamma.rkron(&d.t2), eye(1.0)], [STAR, &s[i]]].map_err(e)?;
        p.add(
            less(m, 2 * nx).posdef(),
            format!("(V-b) bound, vertex {}", i + 1),
            Category::Definition,
        )
        .map_err(e)?;
        let disc = d.discs[i];
        let off = &acl_g - &g * disc.sigma;
        let m =
            sym_block![[&sd[i] * disc.rho, off], [STAR, (&gg - &sd[i]) * disc.rho]].map_err(e)?;
        p.add(
            less(m, 2 * nx).posdef(),
            format!("(V-c) disc, vertex {}", i + 1),
            Category::PolePlacement,
        )
        .map_err(e)?;
    }
    if let Some(t) = &t {
        p.add(
            (Expr::scalar_constant(1.0) - t).posdef(),
            "common margin t ≤ 1",
            Category::Definition,
        )
        .map_err(e)?;
    }
    match (mode, &t) {
        (Mode::MinGamma, _) | (_, None) => p.minimize(&gamma).map_err(e)?,
        (Mode::Centre(_), Some(t)) => p.minimize(&(-t)).map_err(e)?,
    }
    Ok((p, Handles { g, s, w, gamma, t }))
}

/// The a-posteriori checks of a vertex-Lyapunov block, in the plant's
/// coordinates with this module's own eigenvalues (constant `A = A_1`,
/// `B = B_1`; `k[i]`, `s[i]` per shifting vertex, `regions[i]` its disc):
///
/// * for every pair `(i, j)`: `λmax(A_iᵀ S_j⁻¹ A_i − S_i⁻¹ + Q_c + K_iᵀ R_c
///   K_i) < 0`, `A_i = A − B K_i` (relative to `λmax(S_i⁻¹)`);
/// * `λmax(S_i⁻¹) ≤ γ_c` and `λmin(S_i) > 0` at every vertex;
/// * the eigenvalues of `A − B K_i` in disc i.
///
/// A value < 0 passes.
pub fn vertex_checks(
    plant: &PlantData,
    spec: &ControllerSpec,
    k: &[DMatrix<f64>],
    s: &[DMatrix<f64>],
    gamma: f64,
) -> Vec<Margin> {
    let (a, b) = (&plant.a[0], &plant.b[0]);
    let p: Vec<Option<DMatrix<f64>>> = s.iter().map(linalg::inverse).collect();
    let mut decrease = f64::NEG_INFINITY;
    let mut bound = f64::NEG_INFINITY;
    let mut disc = f64::NEG_INFINITY;
    for (i, ki) in k.iter().enumerate() {
        let acl = a - b * ki;
        let stage = &spec.q_c + ki.transpose() * &spec.r_c * ki;
        match &p[i] {
            Some(pi) if linalg::sym_min_eig(&s[i]) > 0.0 => {
                let pmax = linalg::sym_max_eig(pi);
                bound = linalg::nan_max(bound, pmax / gamma - 1.0);
                for pj in &p {
                    let v = match pj {
                        Some(pj) => {
                            let m = acl.transpose() * pj * &acl - pi + &stage;
                            linalg::sym_max_eig(&((&m + m.transpose()) * 0.5)) / pmax
                        }
                        None => f64::INFINITY,
                    };
                    decrease = linalg::nan_max(decrease, v);
                }
            }
            _ => {
                bound = f64::INFINITY;
                decrease = f64::INFINITY;
            }
        }
        if let Some(Some(d)) = spec.regions.get(i) {
            for z in linalg::eigenvalues(&acl) {
                disc = linalg::nan_max(disc, linalg::disc_excess(z, d.sigma, d.rho));
            }
        }
    }
    let n = k.len();
    vec![
        Margin {
            label: format!(
                "own check: λmax(A_iᵀ S_j⁻¹ A_i − S_i⁻¹ + Q_c + K_iᵀ R_c K_i) / λmax(S_i⁻¹) at all \
                 {} vertex pairs (i, j)",
                n * n
            ),
            value: decrease,
            ok: decrease < 0.0,
        },
        Margin {
            label: format!("own check: λmax(S_i⁻¹)/γ_c − 1 at the {n} vertices (S_i ≻ 0)"),
            value: bound,
            ok: bound <= 0.0,
        },
        Margin {
            label: format!(
                "own check: eig(A − B K_i) in disc i at the {n} vertices (max |z − σ| − ρ)"
            ),
            value: disc,
            ok: disc < 0.0,
        },
    ]
}
