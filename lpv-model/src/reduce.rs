//! Reduction of the automatic scheduling parameters (`[scheduling] reduce`).
//!
//! The automatic embedding (`mode = "auto"`) is exact but gives one parameter
//! per non-constant entry of `−M⁻¹C(q, q̇)` and `M⁻¹`: 13 for a 3-DoF arm,
//! 2¹³ vertices. Its matrices are affine in Φ,
//! `A(Φ) = A₀ + Σ_p φ_p A_p`, `B(Φ) = B₀ + Σ_p φ_p B_p`, so any affine map
//! `Φ ≈ c + T ρ` of fewer parameters ρ gives a reduced model that is again
//! affine (hence exactly represented by its polytope over ρ):
//! `A_red(ρ) = A₀ + Σ_p c_p A_p + Σ_j (Σ_p A_p T_pj) ρ_j`.
//!
//! Both methods measure on `samples` random states `x` of the box and
//! torques `u` within the limits. The *sensitivity* of parameter `p` at a
//! sample is `v_p = A_p x + B_p u` (its q̈ rows: the change of q̈ per unit of
//! φ_p), and its *influence* is the RMS over the samples of
//! `|φ_p(x) − φ̄_p| · ‖v_p‖₂`, the q̈ error of freezing φ_p at its mid-range
//! value φ̄_p (rad/s²).
//!
//! - `method = "rank"`: keep the `keep` parameters of largest influence
//!   (unchanged: same names, expressions and bounds), freeze the others at φ̄_p.
//! - `method = "pca"` (Kwiatkowski & Werner's PCA-based LPV parameter
//!   reduction): the samples of `g_p (φ_p − mean_p)`, weighted by the RMS
//!   sensitivity `g_p` so that the Euclidean metric approximates the q̈ error,
//!   are decomposed by an eigen-decomposition of their covariance (the SVD of
//!   the data matrix); the new parameters are the projections on the `keep`
//!   leading directions, `ρ_j = Σ_p U_pj g_p (φ_p(x) − mean_p)`, and
//!   `Φ ≈ mean + G⁻¹ U_k ρ`. Their bounds are then computed over the state box
//!   like any parameter's.
//!
//! The error is always measured, on fresh samples (seed + 1), against the
//! unreduced embedding and robot-urdf's forward dynamics: see
//! [`ReductionReport`]. The maxima of the matrix errors are refined by the
//! same compass search as the parameter bounds ([`crate::bounds`]).

use crate::bounds::bound_functions;
use crate::design::{ParamDef, ReduceMethod, ReduceSpec, UserScheduling};
use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::scheduling::{ModelEval, Needs};
use crate::vars::VarLayout;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One parameter of the unreduced automatic embedding, with its influence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamScore {
    /// Name in the unreduced embedding (`phi1`, …).
    pub name: String,
    /// Its expression.
    pub expr: String,
    /// Smallest value over the reduction samples.
    pub min: f64,
    /// Largest value over the reduction samples.
    pub max: f64,
    /// The value it is frozen at when not kept (`rank`): the mid-range
    /// `(min + max)/2`; for `pca`, the sample mean (the centre of the projection).
    pub nominal: f64,
    /// RMS over the samples of `|φ − φ̄|·‖A_p x + B_p u‖₂`, rad/s²: the q̈
    /// error of freezing this parameter alone at its mid-range value.
    pub influence: f64,
    /// Kept as a parameter of the reduced model (`rank`; always false for `pca`).
    pub kept: bool,
}

/// What the reduction did and the error it introduces over the state box.
///
/// Errors compare the reduced quasi-LPV model `A_red(ρ(x)), B_red(ρ(x))`
/// with the exact automatic embedding `A(Φ(x)), B(Φ(x))` at fresh random
/// states `x` and torques `u` (not the ones the reduction was fitted on).
/// Matrix norms are Frobenius norms of the continuous `2N × 2N` and `2N × N`
/// matrices (state `[q̇; q]`, Eq. 3; `A` includes its constant identity block).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReductionReport {
    /// `"rank"` or `"pca"`.
    pub method: String,
    /// Parameters of the exact automatic embedding.
    pub full_params: usize,
    /// Parameters of the reduced model.
    pub kept: usize,
    /// Every parameter of the exact embedding, in its order.
    pub scores: Vec<ParamScore>,
    /// `pca`: singular values of the weighted, centred sample matrix divided
    /// by √samples (rad/s², descending); `rank`: the influences, descending.
    pub singular_values: Vec<f64>,
    /// Fraction of the total squared singular values (pca) or squared
    /// influences (rank) that the kept parameters carry.
    pub energy_kept: f64,
    /// Fresh random states of the error measurement.
    pub samples: usize,
    /// Seed of those states.
    pub seed: u64,
    /// Max of `‖A_red(x) − A(x)‖_F / ‖A(x)‖_F`: over the samples, then
    /// refined by compass search from the worst samples.
    pub a_rel_max: f64,
    /// RMS over the samples of the same ratio.
    pub a_rel_rms: f64,
    /// Max of `‖B_red(x) − B(x)‖_F / ‖B(x)‖_F` (sampled, then refined).
    pub b_rel_max: f64,
    /// RMS over the samples of the same ratio.
    pub b_rel_rms: f64,
    /// Max over the samples of `‖q̈_red − q̈‖₂ / ‖q̈‖₂`, where `q̈` is
    /// robot-urdf's forward dynamics and `q̈_red − q̈` the q̈ rows of
    /// `(A_red − A) x + (B_red − B) u` (gravity is exact in both).
    pub qdd_rel_max: f64,
    /// RMS over the samples of the same ratio.
    pub qdd_rel_rms: f64,
    /// Max over the samples of `‖q̈_red − q̈‖∞`, rad/s².
    pub qdd_abs_max: f64,
    /// The state `[q̇; q]` of the largest q̈ relative error.
    pub worst_state: Vec<f64>,
    /// Max over the samples of the spectral radius of `I − M_red M⁻¹`
    /// (`M_red⁻¹` the reduced model's velocity block of `B`, `M⁻¹` the
    /// exact one; `∞` where `M_red⁻¹` is singular). The disturbance
    /// observer (Eq. 13) inverts the model's `B`, so with the active
    /// compensation (Eq. 27) a torque it misjudges returns as
    /// `−(I − M_red M⁻¹)` times itself at the next step: below 1 the
    /// compensation loop converges, above 1 it diverges, alternating sign.
    pub do_loop_max: f64,
}

/// The affine coefficients `(A_p, B_p)` of one parameter.
type Coef = (DMatrix<f64>, DMatrix<f64>);

/// Small deterministic generator (SplitMix64).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        lo + u * (hi - lo)
    }
}

/// `A(Φ)`, `B(Φ)` of a scheduling whose entries read only the Φ slots.
fn eval_ab(user: &UserScheduling, phi: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let r = user.a.len();
    let a = DMatrix::from_fn(r, r, |i, j| user.a[i][j].eval(phi));
    let b = DMatrix::from_fn(r, user.b[0].len(), |i, j| user.b[i][j].eval(phi));
    (a, b)
}

/// Random states and torques of the box.
fn samples(
    lo: &[f64],
    hi: &[f64],
    tau_max: &[f64],
    count: usize,
    seed: u64,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = Rng(seed);
    (0..count)
        .map(|_| {
            let x: Vec<f64> = lo
                .iter()
                .zip(hi)
                .map(|(l, h)| rng.uniform(*l, *h))
                .collect();
            let u: Vec<f64> = tau_max.iter().map(|t| rng.uniform(-t, *t)).collect();
            (x, u)
        })
        .collect()
}

fn fmt_affine(c0: f64, terms: &[(f64, String)]) -> String {
    let mut s = if c0 != 0.0 || terms.is_empty() {
        format!("{c0:.6e}")
    } else {
        String::new()
    };
    for (c, name) in terms {
        if s.is_empty() {
            s = format!("{c:.6e}*{name}");
        } else if *c < 0.0 {
            s.push_str(&format!(" - {:.6e}*{name}", -c));
        } else {
            s.push_str(&format!(" + {c:.6e}*{name}"));
        }
    }
    s
}

/// Reduces an automatic scheduling (entries reading only Φ slots) to
/// `spec.keep` parameters. Returns the reduced scheduling and the report
/// without its error fields (see [`measure`]).
pub(crate) fn reduce(
    full: &UserScheduling,
    spec: &ReduceSpec,
    eval: &mut ModelEval,
    lo: &[f64],
    hi: &[f64],
    tau_max: &[f64],
) -> Result<(UserScheduling, ReductionReport)> {
    let np = full.params.len();
    let n = lo.len() / 2;
    let nx = 2 * n;
    let keep = spec.keep.min(np);
    // Affine coefficients A_p, B_p.
    let zeros = vec![0.0; np];
    let (a0, b0) = eval_ab(full, &zeros);
    let mut coef: Vec<Coef> = Vec::with_capacity(np);
    for p in 0..np {
        let mut e = zeros.clone();
        e[p] = 1.0;
        let (a, b) = eval_ab(full, &e);
        coef.push((a - &a0, b - &b0));
    }
    // Samples of Φ(x) and of the sensitivities ‖A_p x + B_p u‖ (q̈ rows).
    let layout = VarLayout::new(n);
    let param_exprs: Vec<Expr> = full.params.iter().map(|p| p.compiled.clone()).collect();
    let needs = Needs::of(&layout, &param_exprs, 0);
    let smp = samples(lo, hi, tau_max, spec.samples, spec.seed);
    let ns = smp.len();
    let mut phis = vec![vec![0.0; np]; ns];
    let mut sens = vec![vec![0.0; np]; ns];
    for (s, (x, u)) in smp.iter().enumerate() {
        let (qd, q) = x.split_at(n);
        eval.fill(q, qd, needs)?;
        for (p, e) in param_exprs.iter().enumerate() {
            phis[s][p] = e.eval(eval.slots());
        }
        let xv = DVector::from_column_slice(x);
        let uv = DVector::from_column_slice(u);
        for (p, (ap, bp)) in coef.iter().enumerate() {
            let v = ap * &xv + bp * &uv;
            sens[s][p] = v.rows(0, n).norm();
        }
    }
    if phis.iter().flatten().any(|v| !v.is_finite()) {
        return Err(Error::Invalid(
            "scheduling.reduce: a parameter of the automatic embedding is not finite on the state box"
                .into(),
        ));
    }
    let mut scores: Vec<ParamScore> = Vec::with_capacity(np);
    let mut g = vec![0.0; np];
    let mut mean = vec![0.0; np];
    for p in 0..np {
        let (mn, mx) = phis
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |m, v| {
                (m.0.min(v[p]), m.1.max(v[p]))
            });
        let mid = 0.5 * (mn + mx);
        mean[p] = phis.iter().map(|v| v[p]).sum::<f64>() / ns as f64;
        g[p] = (sens.iter().map(|v| v[p] * v[p]).sum::<f64>() / ns as f64).sqrt();
        let infl = (phis
            .iter()
            .zip(&sens)
            .map(|(v, w)| ((v[p] - mid) * w[p]).powi(2))
            .sum::<f64>()
            / ns as f64)
            .sqrt();
        scores.push(ParamScore {
            name: full.params[p].name.clone(),
            expr: full.params[p].expr.clone(),
            min: mn,
            max: mx,
            nominal: mid,
            influence: infl,
            kept: false,
        });
    }
    // Φ ≈ c + T ρ, and ρ's definitions.
    let mut c = vec![0.0; np];
    let mut t = DMatrix::<f64>::zeros(np, keep);
    let mut params: Vec<ParamDef> = Vec::with_capacity(keep);
    let (singular_values, energy_kept) = match spec.method {
        ReduceMethod::Rank => {
            let mut order: Vec<usize> = (0..np).collect();
            order.sort_by(|&i, &j| scores[j].influence.total_cmp(&scores[i].influence));
            let mut kept: Vec<usize> = order[..keep].to_vec();
            kept.sort_unstable();
            for (p, sc) in scores.iter_mut().enumerate() {
                if !kept.contains(&p) {
                    c[p] = sc.nominal;
                }
            }
            for (j, &p) in kept.iter().enumerate() {
                scores[p].kept = true;
                t[(p, j)] = 1.0;
                params.push(full.params[p].clone());
            }
            let sv: Vec<f64> = order.iter().map(|&p| scores[p].influence).collect();
            let total: f64 = sv.iter().map(|v| v * v).sum();
            let kept_e: f64 = sv[..keep].iter().map(|v| v * v).sum();
            (sv, if total > 0.0 { kept_e / total } else { 1.0 })
        }
        ReduceMethod::Pca => {
            for gp in g.iter_mut() {
                if !(*gp > 0.0 && gp.is_finite()) {
                    *gp = 1.0;
                }
            }
            let mut cov = DMatrix::<f64>::zeros(np, np);
            for v in &phis {
                let d = DVector::from_iterator(np, (0..np).map(|p| g[p] * (v[p] - mean[p])));
                cov.ger(1.0 / ns as f64, &d, &d, 1.0);
            }
            let eig = cov.symmetric_eigen();
            let mut order: Vec<usize> = (0..np).collect();
            order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
            for (p, sc) in scores.iter_mut().enumerate() {
                sc.nominal = mean[p];
                c[p] = mean[p];
            }
            for (j, &k) in order[..keep].iter().enumerate() {
                let mut u = eig.eigenvectors.column(k).into_owned();
                // Deterministic sign: the largest component positive.
                let imax = u.iamax();
                if u[imax] < 0.0 {
                    u = -u;
                }
                let w: Vec<f64> = (0..np).map(|p| u[p] * g[p]).collect();
                let d0 = -(0..np).map(|p| w[p] * mean[p]).sum::<f64>();
                let terms: Vec<(f64, &Expr)> = (0..np)
                    .filter(|&p| w[p] != 0.0)
                    .map(|p| (w[p], &full.params[p].compiled))
                    .collect();
                let label: Vec<(f64, String)> = (0..np)
                    .filter(|&p| w[p] != 0.0)
                    .map(|p| (w[p], full.params[p].name.clone()))
                    .collect();
                let name = format!("pc{}", j + 1);
                let src = fmt_affine(d0, &label);
                params.push(ParamDef {
                    name,
                    expr: src.clone(),
                    compiled: Expr::affine(d0, &terms, src),
                    bounds: None,
                });
                for p in 0..np {
                    t[(p, j)] = u[p] / g[p];
                }
            }
            let sv: Vec<f64> = order
                .iter()
                .map(|&k| eig.eigenvalues[k].max(0.0).sqrt())
                .collect();
            let total: f64 = sv.iter().map(|v| v * v).sum();
            let kept_e: f64 = sv[..keep].iter().map(|v| v * v).sum();
            (sv, if total > 0.0 { kept_e / total } else { 1.0 })
        }
    };
    // Reduced entries: E₀ + Σ_j E_j ρ_j.
    let names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
    let slot_exprs: Vec<Expr> = names
        .iter()
        .enumerate()
        .map(|(j, nm)| Expr::slot(j, nm))
        .collect();
    let entry = |pick: &dyn Fn(&Coef) -> f64, base: f64| -> Expr {
        let e0 = base + coef.iter().zip(&c).map(|(m, cp)| cp * pick(m)).sum::<f64>();
        let ej: Vec<f64> = (0..keep)
            .map(|j| {
                coef.iter()
                    .enumerate()
                    .map(|(p, m)| pick(m) * t[(p, j)])
                    .sum()
            })
            .collect();
        if ej.iter().all(|v| *v == 0.0) {
            return Expr::constant(e0);
        }
        let terms: Vec<(f64, &Expr)> = ej
            .iter()
            .zip(&slot_exprs)
            .filter(|(v, _)| **v != 0.0)
            .map(|(v, e)| (*v, e))
            .collect();
        let label: Vec<(f64, String)> = ej
            .iter()
            .zip(&names)
            .filter(|(v, _)| **v != 0.0)
            .map(|(v, nm)| (*v, nm.clone()))
            .collect();
        Expr::affine(e0, &terms, fmt_affine(e0, &label))
    };
    // The reduced entries of A (`pick` = the first of a coefficient pair)
    // or B (the second), `base` its value at zero.
    let matrix = |pick: fn(&Coef) -> &DMatrix<f64>, base: &DMatrix<f64>| -> Vec<Vec<Expr>> {
        (0..nx)
            .map(|i| {
                (0..base.ncols())
                    .map(|j| entry(&|m| pick(m)[(i, j)], base[(i, j)]))
                    .collect()
            })
            .collect()
    };
    let a = matrix(|m| &m.0, &a0);
    let b = matrix(|m| &m.1, &b0);
    let report = ReductionReport {
        method: match spec.method {
            ReduceMethod::Rank => "rank".into(),
            ReduceMethod::Pca => "pca".into(),
        },
        full_params: np,
        kept: keep,
        scores,
        singular_values,
        energy_kept,
        samples: 0,
        seed: spec.seed.wrapping_add(1),
        a_rel_max: 0.0,
        a_rel_rms: 0.0,
        b_rel_max: 0.0,
        b_rel_rms: 0.0,
        qdd_rel_max: 0.0,
        qdd_rel_rms: 0.0,
        qdd_abs_max: 0.0,
        worst_state: vec![0.0; nx],
        do_loop_max: 0.0,
    };
    Ok((UserScheduling { params, a, b }, report))
}

/// `ρ(I − M_red M⁻¹)` from the velocity blocks of the exact `B` (`M⁻¹`) and
/// the reduced one (`M_red⁻¹`); `∞` if `M_red⁻¹` is singular.
fn do_loop_factor(b_full: &DMatrix<f64>, b_red: &DMatrix<f64>, n: usize) -> f64 {
    let bf = b_full.view((0, 0), (n, n)).into_owned();
    let br = b_red.view((0, 0), (n, n)).into_owned();
    match br.lu().solve(&bf) {
        // M_red M⁻¹ = (M_red⁻¹)⁻¹ M⁻¹
        Some(x) => {
            let m = DMatrix::<f64>::identity(n, n) - x;
            lpv_linalg::eig::spectral_radius(&m)
        }
        None => f64::INFINITY,
    }
}

/// Measures the error of a reduced scheduling against the full one at
/// `spec.samples` fresh states (seed `spec.seed + 1`), into `rep`.
/// `starts` compass-search refinements per matrix error refine the maxima.
#[allow(clippy::too_many_arguments)]
pub(crate) fn measure(
    full: &UserScheduling,
    red: &UserScheduling,
    spec: &ReduceSpec,
    eval: &mut ModelEval,
    lo: &[f64],
    hi: &[f64],
    tau_max: &[f64],
    starts: usize,
    rep: &mut ReductionReport,
) -> Result<()> {
    let n = lo.len() / 2;
    let layout = VarLayout::new(n);
    let full_exprs: Vec<Expr> = full.params.iter().map(|p| p.compiled.clone()).collect();
    let red_exprs: Vec<Expr> = red.params.iter().map(|p| p.compiled.clone()).collect();
    let needs = {
        let a = Needs::of(&layout, &full_exprs, 0);
        let b = Needs::of(&layout, &red_exprs, 0);
        a.union(b)
    };
    let mut phi = vec![0.0; full_exprs.len()];
    let mut rho = vec![0.0; red_exprs.len()];
    type Mats = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);
    let mut both = |eval: &mut ModelEval, x: &[f64]| -> Result<Mats> {
        let (qd, q) = x.split_at(n);
        eval.fill(q, qd, needs)?;
        for (v, e) in phi.iter_mut().zip(&full_exprs) {
            *v = e.eval(eval.slots());
        }
        for (v, e) in rho.iter_mut().zip(&red_exprs) {
            *v = e.eval(eval.slots());
        }
        let (af, bf) = eval_ab(full, &phi);
        let (ar, br) = eval_ab(red, &rho);
        Ok((af, bf, ar, br))
    };
    let smp = samples(lo, hi, tau_max, spec.samples, spec.seed.wrapping_add(1));
    let ns = smp.len();
    let (mut a2, mut b2, mut q2) = (0.0, 0.0, 0.0);
    let mut qdd = vec![0.0; n];
    for (x, u) in &smp {
        let (af, bf, ar, br) = both(eval, x)?;
        let ar_rel = (&ar - &af).norm() / af.norm().max(f64::MIN_POSITIVE);
        let br_rel = (&br - &bf).norm() / bf.norm().max(f64::MIN_POSITIVE);
        let xv = DVector::from_column_slice(x);
        let uv = DVector::from_column_slice(u);
        let dq = (&ar - &af) * &xv + (&br - &bf) * &uv;
        let dq = dq.rows(0, n);
        let (qd, q) = x.split_at(n);
        eval.forward_dynamics(q, qd, u, &mut qdd)?;
        let qn = qdd.iter().map(|v| v * v).sum::<f64>().sqrt();
        let q_rel = dq.norm() / qn.max(f64::MIN_POSITIVE);
        rep.do_loop_max = rep.do_loop_max.max(do_loop_factor(&bf, &br, n));
        rep.a_rel_max = rep.a_rel_max.max(ar_rel);
        rep.b_rel_max = rep.b_rel_max.max(br_rel);
        rep.qdd_abs_max = rep.qdd_abs_max.max(dq.amax());
        if q_rel > rep.qdd_rel_max {
            rep.qdd_rel_max = q_rel;
            rep.worst_state.clone_from(x);
        }
        a2 += ar_rel * ar_rel;
        b2 += br_rel * br_rel;
        q2 += q_rel * q_rel;
    }
    rep.samples = ns;
    rep.seed = spec.seed.wrapping_add(1);
    rep.a_rel_rms = (a2 / ns as f64).sqrt();
    rep.b_rel_rms = (b2 / ns as f64).sqrt();
    rep.qdd_rel_rms = (q2 / ns as f64).sqrt();
    // Refine the matrix maxima over the box.
    let mut f = |x: &[f64], out: &mut [f64]| -> Result<()> {
        let (af, bf, ar, br) = both(eval, x)?;
        out[0] = (&ar - &af).norm() / af.norm().max(f64::MIN_POSITIVE);
        out[1] = (&br - &bf).norm() / bf.norm().max(f64::MIN_POSITIVE);
        Ok(())
    };
    let (ranges, _) = bound_functions(lo, hi, 2, spec.samples, starts, &mut f)?;
    if ranges[0].max.value.is_finite() {
        rep.a_rel_max = rep.a_rel_max.max(ranges[0].max.value);
    }
    if ranges[1].max.value.is_finite() {
        rep.b_rel_max = rep.b_rel_max.max(ranges[1].max.value);
    }
    Ok(())
}
