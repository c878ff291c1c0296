//! The primal–dual path-following iteration with the HKM direction and
//! Mehrotra's predictor–corrector, on the scaled data of [`SdpData`].
//!
//! Pair of problems (the lowering's LMIs are the "dual" form in SDPA's
//! naming):
//!
//! * `min c̃ᵀx s.t. Z = F₀ + Σᵢ xᵢ Fᵢ ⪰ 0`, x free;
//! * `max −⟨F₀, X⟩ s.t. ⟨Fᵢ, X⟩ = c̃ᵢ, X ⪰ 0`;
//!
//! with gap `c̃ᵀx + ⟨F₀, X⟩ = ⟨X, Z⟩` at feasible points. Infeasible start
//! `X = ξI`, `Z = ηI`, `x = 0`; residuals `r_p = c̃ − 𝒜(X)`,
//! `R_d = F(x) − Z`; `μ = ⟨X, Z⟩ / Σᵦ dᵦ`.
//!
//! The direction (Helmberg, Rendl, Vanderbei, Wolkowicz, "An interior-point
//! method for semidefinite programming", SIAM J. Optim. 1996; Kojima,
//! Shindoh, Hara, "Interior-point methods for the monotone semidefinite
//! linear complementarity problem in symmetric matrices", SIAM J. Optim.
//! 1997; Monteiro, "Primal–dual path-following algorithms for semidefinite
//! programming", SIAM J. Optim. 1997) linearises `XZ = σμI`:
//! `ΔX = sym(T − X (𝒜ᵀΔx) Z⁻¹)` with
//! `T = σμZ⁻¹ − X − (X R_d + C) Z⁻¹` (`C = ΔX_aff ΔZ_aff` in the corrector,
//! 0 in the predictor), `ΔZ = 𝒜ᵀΔx + R_d`, and `Δx` from the Schur system
//! `M Δx = 𝒜(T) − r_p`, `M_ij = Σᵦ tr(Fᵢ X Fⱼ Z⁻¹)`.
//! `M` is formed per block from the sparse `Fᵢ` of the unknowns that touch
//! it (`Gᵢ = X Fᵢ Z⁻¹` as a sum of outer products, then `M_ij += tr(Fⱼ Gᵢ)`),
//! factored once by Cholesky and reused by the corrector. Predictor–corrector
//! and the centring exponent follow Mehrotra ("On the implementation of a
//! primal–dual interior point method", SIAM J. Optim. 1992) as used for SDP
//! by Todd, Toh, Tütüncü ("On the Nesterov–Todd direction in semidefinite
//! programming", SIAM J. Optim. 1998) and in SDPT3: `σ = (μ_aff/μ)^e`,
//! `e = max(1, 3 min(α_p, α_d)²)`. Separate primal and dual step lengths,
//! the largest `α` with `X + αΔX ⪰ 0` from `λ_min(L⁻¹ ΔX L⁻ᵀ)`, `X = LLᵀ`,
//! times a fraction to the boundary `0.9 + 0.09 min(α_p, α_d)` (in the
//! predictor with the last iteration's steps, as SDPT3).

use super::data::{Block, SdpData};
use crate::solve::SolverSettings;
use lpv_linalg::cholesky;
use nalgebra::{Cholesky, DMatrix, DVector};

/// How the iteration ended.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum IpmStatus {
    /// Converged, and `F(x)` is positive definite in every block.
    Solved,
    /// The Schur system became too ill-conditioned to go on, at a point
    /// that meets the reduced tolerances (gap 5e-5, residuals 1e-4) with
    /// `F(x)` positive definite.
    AlmostSolved,
    /// A Farkas certificate `X ⪰ 0`, `𝒜(X) ≈ 0`, `⟨F₀, X⟩ < 0`: the LMIs
    /// have no solution.
    Infeasible,
    /// The iteration limit or the time limit.
    MaxIterations,
    /// The Schur matrix lost definiteness, a step vanished, or a value
    /// became non-finite.
    Numerical(&'static str),
}

/// The end of the iteration.
#[derive(Clone, Debug)]
pub(crate) struct IpmResult {
    pub(crate) status: IpmStatus,
    /// The point (scaled unknowns x̃; `schur::solve` unscales it).
    pub(crate) x: Vec<f64>,
    pub(crate) iterations: u32,
    /// `c̃ᵀx̃` and `−⟨F₀, X⟩` (scaled; `schur::solve` unscales them).
    pub(crate) pobj: f64,
    pub(crate) dobj: f64,
    /// Relative residuals at the end.
    pub(crate) res_primal: f64,
    pub(crate) res_dual: f64,
}

/// Per-block iterates, `Z⁻¹`, directions and scratch, all allocated once
/// per solve (the iteration itself allocates only in the rare paths:
/// eigenvalues of a step-limiting block, the end).
struct BlockState {
    x: DMatrix<f64>,
    z: DMatrix<f64>,
    zi: DMatrix<f64>,
    rd: DMatrix<f64>,
    dx: DMatrix<f64>,
    dz: DMatrix<f64>,
    /// The predictor's `ΔX`, `ΔZ` (the corrector's `C = ΔX_aff ΔZ_aff`).
    dx_aff: DMatrix<f64>,
    dz_aff: DMatrix<f64>,
    t: DMatrix<f64>,
    g: DMatrix<f64>,
    xf: DMatrix<f64>,
    /// Scratch: products, Cholesky factors, `L⁻¹`.
    w: DMatrix<f64>,
    lf: DMatrix<f64>,
}

impl BlockState {
    fn new(d: usize, xi: f64, eta: f64) -> BlockState {
        let id = DMatrix::<f64>::identity(d, d);
        let zero = DMatrix::<f64>::zeros(d, d);
        BlockState {
            x: &id * xi,
            z: &id * eta,
            zi: &id / eta,
            rd: zero.clone(),
            dx: zero.clone(),
            dz: zero.clone(),
            dx_aff: zero.clone(),
            dz_aff: zero.clone(),
            t: zero.clone(),
            g: zero.clone(),
            xf: zero.clone(),
            w: zero.clone(),
            lf: zero,
        }
    }
}

fn frob(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    a.iter().zip(b.iter()).map(|(u, v)| u * v).sum()
}

/// `y += a·x`.
fn axpy(y: &mut DMatrix<f64>, a: f64, x: &DMatrix<f64>) {
    for (u, v) in y.iter_mut().zip(x.iter()) {
        *u += a * v;
    }
}

fn sym(a: &mut DMatrix<f64>) {
    let d = a.nrows();
    for j in 0..d {
        for i in 0..j {
            let v = 0.5 * (a[(i, j)] + a[(j, i)]);
            a[(i, j)] = v;
            a[(j, i)] = v;
        }
    }
}

/// `L⁻¹` of the lower triangle `L` of `l` into `out` (lower triangular,
/// zeros above); false if a value is not finite.
fn lower_inverse(l: &DMatrix<f64>, out: &mut DMatrix<f64>) -> bool {
    let d = l.nrows();
    let lv = l.as_slice();
    out.fill(0.0);
    let o = out.as_mut_slice();
    for j in 0..d {
        // Column j of L⁻¹: forward substitution on e_j.
        let x = &mut o[j * d..(j + 1) * d];
        x[j] = 1.0;
        for k in j..d {
            let xk = x[k] / lv[k + k * d];
            x[k] = xk;
            if xk != 0.0 {
                for (xi, li) in x[k + 1..d].iter_mut().zip(&lv[k * d + k + 1..k * d + d]) {
                    *xi -= li * xk;
                }
            }
        }
    }
    o.iter().all(|v| v.is_finite())
}

/// The largest `α ≤ cap` with `P + αD ⪰ 0`, `P ≻ 0`, from
/// `λ_min(L⁻¹ D L⁻ᵀ)`, `P = LLᵀ`. A Cholesky test of `P + cap·D` (in
/// `scratch`) first: where it passes, the block does not limit the step
/// and neither `L⁻¹` nor eigenvalues are needed.
fn max_step(p: &DMatrix<f64>, d: &DMatrix<f64>, cap: f64, scratch: &mut DMatrix<f64>) -> f64 {
    scratch.copy_from(p);
    axpy(scratch, cap, d);
    if cholesky::factor_in_place(scratch).is_ok() {
        return cap;
    }
    // The block limits the step (rare): W = L⁻¹ D L⁻ᵀ and its eigenvalues.
    let Some(ch) = Cholesky::new(p.clone()) else {
        return 0.0;
    };
    let Some(li) = ch
        .l_dirty()
        .solve_lower_triangular(&DMatrix::identity(p.nrows(), p.nrows()))
    else {
        return 0.0;
    };
    let mut w = &li * d * li.transpose();
    sym(&mut w);
    let lmin = w.symmetric_eigenvalues().min();
    if !lmin.is_finite() {
        0.0
    } else if lmin < 0.0 {
        (-1.0 / lmin).min(cap)
    } else {
        cap
    }
}

/// Adds `Σᵦ tr(Fᵢ X Fⱼ Z⁻¹)` of block `b` to the upper triangle of `m`.
fn schur_block(b: &Block, s: &mut BlockState, m: &mut DMatrix<f64>) {
    let d = b.d;
    for (l, &k) in b.vars.iter().enumerate() {
        // XF = X Fₗ, only in the columns Fₗ touches.
        let cols = &b.cols[l];
        {
            let xs = s.x.as_slice();
            let xf = s.xf.as_mut_slice();
            for &c in cols {
                xf[c * d..(c + 1) * d].fill(0.0);
            }
            for &(a, c, v) in &b.ent[l] {
                for i in 0..d {
                    xf[i + c * d] += v * xs[i + a * d];
                }
                if a != c {
                    for i in 0..d {
                        xf[i + a * d] += v * xs[i + c * d];
                    }
                }
            }
            // G = (X Fₗ) Z⁻¹ = Σ_c XF[:, c] ⊗ Z⁻¹[c, :]
            let zi = s.zi.as_slice();
            let g = s.g.as_mut_slice();
            g.fill(0.0);
            for j in 0..d {
                let gj = &mut g[j * d..(j + 1) * d];
                for &c in cols {
                    let w = zi[c + j * d];
                    let xc = &xf[c * d..(c + 1) * d];
                    for (gi, xi) in gj.iter_mut().zip(xc) {
                        *gi += w * xi;
                    }
                }
            }
        }
        for (l2, &k2) in b.vars.iter().enumerate().skip(l) {
            m[(k, k2)] += b.trace_with(l2, &s.g);
        }
    }
}

/// Per block, `𝒜ᵀΔx` into `dz` and `ΔX = sym(T − X (𝒜ᵀΔx) Z⁻¹)` into `dx`.
fn directions(data: &SdpData, st: &mut [BlockState], dxv: &DVector<f64>) {
    for (b, s) in data.blocks.iter().zip(st.iter_mut()) {
        b.eval(dxv.as_slice(), false, &mut s.dz);
        s.w.gemm(1.0, &s.x, &s.dz, 0.0);
        s.dx.copy_from(&s.t);
        s.dx.gemm(-1.0, &s.w, &s.zi, 1.0);
        sym(&mut s.dx);
    }
}

/// Reduced tolerances (Clarabel's `reduced_tol_*` defaults) for a point
/// returned when the iteration cannot go on ([`IpmStatus::AlmostSolved`]).
const REDUCED_GAP: f64 = 5e-5;
const REDUCED_FEAS: f64 = 1e-4;
/// The initial `X = ξI` of each block is SDPT3's `ξ` times this. Measured
/// on the Schur problems of the TIAGo head's and the 3- and 6-DoF arms'
/// designs (8 problems written by `lpvkit synth --sdpa`, each solved alone
/// by a scratch harness, not kept):
/// 203 iterations in all with 1, 192 with 3, 191 with 10, 184 with 30;
/// with SDPT3's predictor step as well, 181 with 10 (the head's shifting
/// problem 28 → 23) and 187 with 30.
const X0_SCALE: f64 = 10.0;

/// Iterative refinement of each Schur solve on the operator itself: at most
/// this many steps, each kept only if it lowers the residual of
/// `𝒜(ΔX(Δx)) = r_p`, none once that residual is below
/// `REFINE_BELOW · tol_feas`. Near the end a step lowers the residual by
/// only 10–15 % (lmi-core's 4-vertex bench problem: 2.3e-8 → 1.1e-8 in
/// three steps, so with 3 it ended `AlmostSolved` at a gap of 1.5e-8; with 8
/// it ends `Solved`); the steps are cheap beside the Schur complement.
const REFINE_STEPS: usize = 8;
const REFINE_BELOW: f64 = 1e-3;

/// `r_p − 𝒜(ΔX)` into `out`; returns its norm.
fn refine_residual(data: &SdpData, st: &[BlockState], rp: &[f64], out: &mut DVector<f64>) -> f64 {
    out.iter_mut().zip(rp).for_each(|(r, p)| *r = *p);
    for (b, s) in data.blocks.iter().zip(st.iter()) {
        for (l, &k) in b.vars.iter().enumerate() {
            out[k] -= b.trace_with(l, &s.dx);
        }
    }
    out.norm()
}

/// True if `F(x) = Z + R_d` is positive definite in every block.
fn fx_is_pd(st: &[BlockState]) -> bool {
    st.iter().all(|s| Cholesky::new(&s.z + &s.rd).is_some())
}

/// True if every block of `F(x)` has its smallest eigenvalue beyond
/// [`Problem::verify`](crate::Problem::verify)'s noise floor at the default
/// tolerances, `eig_rel · d · maxᵢⱼ (|F₀| + Σₖ |xₖ| |Fₖ|)ᵢⱼ` (invariant
/// under the column and block scaling); a Cholesky test of `F(x) − floor·I`.
/// Uses the blocks' scratch.
fn clears_verify_floor(data: &SdpData, x: &[f64], st: &mut [BlockState]) -> bool {
    let eig_rel = crate::verify::VerifyTolerances::default().eig_rel;
    data.blocks.iter().zip(st.iter_mut()).all(|(b, s)| {
        s.w.copy_from(&b.f0);
        s.w.iter_mut().for_each(|v| *v = v.abs());
        for (l, &k) in b.vars.iter().enumerate() {
            let xk = x[k].abs();
            for &(a, c, v) in &b.ent[l] {
                s.w[(a, c)] += xk * v.abs();
                if a != c {
                    s.w[(c, a)] += xk * v.abs();
                }
            }
        }
        let floor = eig_rel * b.d as f64 * s.w.amax();
        b.eval(x, true, &mut s.lf);
        for i in 0..b.d {
            s.lf[(i, i)] -= floor;
        }
        cholesky::factor_in_place(&mut s.lf).is_ok()
    })
}

/// Runs the iteration. `progress(iteration, pobj, dobj, gap_rel, res_p,
/// res_d, step)` is called at the initial point (iteration 0) and after
/// every iteration. Of `set` it reads the iteration and time limits and
/// the gap, feasibility and infeasibility tolerances (the looser of the
/// absolute and relative infeasibility tolerances).
pub(crate) fn run(
    data: &SdpData,
    set: &SolverSettings,
    progress: &mut dyn FnMut(u32, f64, f64, f64, f64, f64, f64),
) -> IpmResult {
    let t_start = std::time::Instant::now();
    let tol_infeas = set.tol_infeas_rel.max(set.tol_infeas_abs);
    let n = data.n;
    let nd = data.total_dim() as f64;
    let cnorm = 1.0 + data.c.iter().map(|v| v * v).sum::<f64>().sqrt();
    let f0norm = 1.0
        + data
            .blocks
            .iter()
            .map(|b| b.f0.norm_squared())
            .sum::<f64>()
            .sqrt();
    // Initial point (Todd–Toh–Tütüncü / SDPT3's choice, per block, X
    // scaled by `X0_SCALE`).
    let mut st: Vec<BlockState> = data
        .blocks
        .iter()
        .map(|b| {
            let d = b.d;
            let sd = (d as f64).sqrt();
            let mut xi = 10.0f64.max(sd);
            let mut eta = 10.0f64.max(sd).max(b.f0.norm());
            for (l, &k) in b.vars.iter().enumerate() {
                let nf = b.norm_f(l);
                xi = xi.max(d as f64 * (1.0 + data.c[k].abs()) / (1.0 + nf));
                eta = eta.max(nf);
            }
            xi *= X0_SCALE;
            BlockState::new(d, xi, eta)
        })
        .collect();
    let mut x = vec![0.0; n];
    let mut x_prev = vec![0.0; n];
    let mut m = DMatrix::<f64>::zeros(n, n);
    let mut rp = vec![0.0; n];
    // Σᵦ |⟨Fᵢᵦ, Xᵦ⟩|: the size of the terms whose sum is c̃ᵢ.
    let mut ax_abs = vec![0.0; n];
    let mut small_steps = 0u32;
    let mut rhs = DVector::<f64>::zeros(n);
    let mut dxv = DVector::<f64>::zeros(n);
    let mut dxv_prev = DVector::<f64>::zeros(n);
    let mut it = 0u32;
    let mut last_step = 0.0;
    let mut extra = 0u32; // iterations after convergence while F(x) is not PD
    loop {
        // Residuals and objectives.
        rp.copy_from_slice(&data.c);
        let mut rd2 = 0.0;
        let mut xz = 0.0;
        let mut dobj = 0.0;
        let mut trx = 0.0;
        ax_abs.fill(0.0);
        for (b, s) in data.blocks.iter().zip(st.iter_mut()) {
            for (l, &k) in b.vars.iter().enumerate() {
                let v = b.trace_with(l, &s.x);
                rp[k] -= v;
                ax_abs[k] += v.abs();
            }
            b.eval(&x, true, &mut s.rd);
            s.rd -= &s.z;
            rd2 += s.rd.norm_squared();
            xz += frob(&s.x, &s.z);
            dobj -= frob(&b.f0, &s.x);
            trx += s.x.trace();
        }
        let pobj: f64 = data.c.iter().zip(&x).map(|(c, x)| c * x).sum();
        let res_p = rd2.sqrt() / f0norm;
        // Relative to the terms of 𝒜(X) as well as c̃: X grows large where
        // the LMIs are nearly singular, and its residual is then rounding.
        let ax_norm = ax_abs.iter().map(|v| v * v).sum::<f64>().sqrt();
        let res_d = rp.iter().map(|v| v * v).sum::<f64>().sqrt() / (cnorm + ax_norm);
        // The duality gap ⟨X, Z⟩ (SDPT3's measure). The objectives'
        // difference c̃ᵀx + ⟨F₀, X⟩ = ⟨X, Z⟩ + x̃ᵀr_p + ⟨X, R_d⟩ adds the
        // residuals' terms, which the feasibility tolerances bound: near the
        // optimum x̃ᵀr_p at the rounding floor of 𝒜(X) = c̃ (a few 1e-9
        // relative) can exceed 1e-8 |c̃ᵀx| on its own (the 6-DoF arm's
        // shifting problem), and stopping on it made convergence luck.
        let gap_abs = xz * data.obj_scale;
        let gap_rel = gap_abs / (data.obj_scale * pobj.abs().min(dobj.abs())).max(1e-300);
        let mu = xz / nd;
        let end = |status| IpmResult {
            status,
            x: x.clone(),
            iterations: it,
            pobj,
            dobj,
            res_primal: res_p,
            res_dual: res_d,
        };
        if !(mu.is_finite() && pobj.is_finite() && dobj.is_finite()) {
            return end(IpmStatus::Numerical("non-finite iterate"));
        }
        progress(it, pobj, dobj, gap_rel, res_p, res_d, last_step);
        let converged = (gap_abs <= set.tol_gap_abs || gap_rel <= set.tol_gap_rel)
            && res_p <= set.tol_feas
            && res_d <= set.tol_feas;
        if converged {
            // F(x) = Z + R_d itself must be positive definite.
            if fx_is_pd(&st) {
                // Where the LMIs have no margin, the optimum is on the
                // boundary and the last point within about μ of it, which
                // may be inside verify's noise floor. Then step back toward
                // the previous (more interior) point, as far as the gap
                // tolerance allows: λ_min of F is concave along the segment.
                if it > 0 && !clears_verify_floor(data, &x, &mut st) {
                    let denom = (data.obj_scale * pobj.abs().min(dobj.abs())).max(1e-300);
                    for t in [1.0 / 32.0, 1.0 / 16.0, 1.0 / 8.0, 1.0 / 4.0] {
                        let xt: Vec<f64> = x
                            .iter()
                            .zip(&x_prev)
                            .map(|(a, b)| a + t * (b - a))
                            .collect();
                        let pt: f64 = data.c.iter().zip(&xt).map(|(c, x)| c * x).sum();
                        let g = gap_abs + (pt - pobj).max(0.0) * data.obj_scale;
                        let within = g <= set.tol_gap_abs || g / denom <= set.tol_gap_rel;
                        if within && clears_verify_floor(data, &xt, &mut st) {
                            return IpmResult {
                                status: IpmStatus::Solved,
                                x: xt,
                                iterations: it,
                                pobj: pt,
                                dobj,
                                res_primal: res_p,
                                res_dual: res_d,
                            };
                        }
                    }
                }
                return end(IpmStatus::Solved);
            }
            extra += 1;
            if extra > 5 {
                return end(IpmStatus::Numerical(
                    "F(x) not positive definite at convergence",
                ));
            }
        }
        // Farkas certificate of infeasibility: X/tr X with 𝒜(X) ≈ 0, ⟨F₀, X⟩ < 0.
        if trx > 1e8 && dobj > 0.0 {
            let ax = (rp
                .iter()
                .zip(&data.c)
                .map(|(r, c)| (c - r) * (c - r))
                .sum::<f64>())
            .sqrt();
            if ax / trx <= tol_infeas * (dobj / trx) && dobj / trx > tol_infeas {
                return end(IpmStatus::Infeasible);
            }
        }
        if small_steps >= 8 {
            return end(IpmStatus::Numerical("stalled (8 steps below 1e-3)"));
        }
        if it >= set.max_iter || t_start.elapsed().as_secs_f64() > set.time_limit {
            return end(IpmStatus::MaxIterations);
        }
        // Schur matrix.
        m.fill(0.0);
        for (b, s) in data.blocks.iter().zip(st.iter_mut()) {
            schur_block(b, s, &mut m);
        }
        for j in 0..n {
            for i in 0..j {
                m[(j, i)] = m[(i, j)];
            }
        }
        let dmax = (0..n).map(|i| m[(i, i)]).fold(0.0f64, f64::max);
        let mut chol = Cholesky::new(m.clone());
        if chol.is_none() {
            let mut mr = m.clone();
            for i in 0..n {
                mr[(i, i)] += 1e-13 * dmax.max(1e-300);
            }
            chol = Cholesky::new(mr);
        }
        let Some(chol) = chol else {
            return end(IpmStatus::Numerical("Schur matrix not positive definite"));
        };
        // Predictor (σ = 0, C = 0), then corrector.
        let mut aff = false;
        let mut sigma_mu = 0.0;
        let mut gamma = 0.9;
        let (mut ap, mut ad) = (0.0, 0.0);
        for pass in 0..2 {
            rhs.iter_mut().zip(&rp).for_each(|(r, p)| *r = -p);
            for (b, s) in data.blocks.iter().zip(st.iter_mut()) {
                // T = σμZ⁻¹ − X − (X R_d + C) Z⁻¹, C = ΔX_aff ΔZ_aff
                s.w.gemm(1.0, &s.x, &s.rd, 0.0);
                if aff {
                    s.w.gemm(1.0, &s.dx_aff, &s.dz_aff, 1.0);
                }
                s.t.copy_from(&s.x);
                s.t.gemm(1.0, &s.w, &s.zi, 1.0);
                s.t.neg_mut();
                if sigma_mu != 0.0 {
                    axpy(&mut s.t, sigma_mu, &s.zi);
                }
                for (l, &k) in b.vars.iter().enumerate() {
                    rhs[k] += b.trace_with(l, &s.t);
                }
            }
            dxv.copy_from(&chol.solve(&rhs));
            if dxv.iter().any(|v| !v.is_finite()) {
                return end(IpmStatus::Numerical("non-finite direction"));
            }
            // Steps beyond these caps are cut to 1 anyway.
            let cap: f64 = if pass == 0 { 1.0 } else { 1.0 / gamma };
            let (mut amax_p, mut amax_d) = (cap, cap);
            // Iterative refinement on the operator itself (`REFINE_STEPS`):
            // e = r_p − 𝒜(ΔX(Δx)), Δx ← Δx − M⁻¹e. Near the end M is
            // ill-conditioned and 𝒜(ΔX) = r_p would otherwise hold only to
            // M's accuracy, which lets X drift off ⟨Fᵢ, X⟩ = c̃ᵢ.
            directions(data, &mut st, &dxv);
            let mut res = refine_residual(data, &st, &rp, &mut rhs) / (cnorm + ax_norm);
            for _ in 0..REFINE_STEPS {
                if res <= REFINE_BELOW * set.tol_feas {
                    break;
                }
                let corr = chol.solve(&rhs);
                if !corr.iter().all(|v| v.is_finite()) {
                    break;
                }
                dxv_prev.copy_from(&dxv);
                dxv -= corr;
                directions(data, &mut st, &dxv);
                let r = refine_residual(data, &st, &rp, &mut rhs) / (cnorm + ax_norm);
                if r < res {
                    res = r;
                } else {
                    // The step did not help (M's accuracy reached): back.
                    dxv.copy_from(&dxv_prev);
                    directions(data, &mut st, &dxv);
                    break;
                }
            }
            // Where even the refined direction misses 𝒜(ΔX) = r_p by more
            // than the feasibility tolerance, M is too ill-conditioned for
            // another step to improve the point: end here, with this point
            // if it meets the reduced tolerances.
            if res > set.tol_feas {
                let reduced = (gap_abs <= REDUCED_GAP || gap_rel <= REDUCED_GAP)
                    && res_p <= REDUCED_FEAS
                    && res_d <= REDUCED_FEAS
                    && fx_is_pd(&st);
                let status = if reduced {
                    IpmStatus::AlmostSolved
                } else {
                    IpmStatus::Numerical("Schur system too ill-conditioned")
                };
                return end(status);
            }
            for s in st.iter_mut() {
                // ΔZ = 𝒜ᵀΔx + R_d
                s.dz += &s.rd;
                amax_p = amax_p.min(max_step(&s.x, &s.dx, amax_p, &mut s.lf));
                amax_d = amax_d.min(max_step(&s.z, &s.dz, amax_d, &mut s.lf));
            }
            if pass == 0 {
                // SDPT3's predictor step: the fraction to the boundary of
                // the last iteration's steps, as the corrector's.
                let g = 0.9 + 0.09 * last_step;
                ap = (g * amax_p).min(1.0);
                ad = (g * amax_d).min(1.0);
                // ⟨X + α_p ΔX, Z + α_d ΔZ⟩ expanded.
                let mut mu_aff = 0.0;
                for s in &st {
                    mu_aff += frob(&s.x, &s.z)
                        + ad * frob(&s.x, &s.dz)
                        + ap * frob(&s.dx, &s.z)
                        + ap * ad * frob(&s.dx, &s.dz);
                }
                mu_aff /= nd;
                let e = (3.0 * ap.min(ad).powi(2)).max(1.0);
                let sigma = (mu_aff.max(0.0) / mu).powf(e).min(1.0);
                sigma_mu = sigma * mu;
                gamma = 0.9 + 0.09 * ap.min(ad);
                for s in st.iter_mut() {
                    s.dx_aff.copy_from(&s.dx);
                    s.dz_aff.copy_from(&s.dz);
                }
                aff = true;
            } else {
                ap = (gamma * amax_p).min(1.0);
                ad = (gamma * amax_d).min(1.0);
            }
        }
        // The new iterates must have Cholesky factors; backtrack where
        // rounding leaves one without (very ill-conditioned blocks near the
        // end). Z's factor gives Z⁻¹ = L⁻ᵀL⁻¹.
        let step = |st: &mut [BlockState], a0: f64, primal: bool| {
            let mut a = a0;
            while a > 1e-12 {
                let all = st.iter_mut().all(|s| {
                    let (p, d) = if primal { (&s.x, &s.dx) } else { (&s.z, &s.dz) };
                    s.lf.copy_from(p);
                    axpy(&mut s.lf, a, d);
                    cholesky::factor_in_place(&mut s.lf).is_ok()
                        && (primal || lower_inverse(&s.lf, &mut s.w))
                });
                if all {
                    return Some(a);
                }
                a *= 0.8;
            }
            None
        };
        let Some(ap) = step(&mut st, ap, true) else {
            return end(IpmStatus::Numerical("step lengths vanished"));
        };
        let Some(ad) = step(&mut st, ad, false) else {
            return end(IpmStatus::Numerical("step lengths vanished"));
        };
        for s in st.iter_mut() {
            axpy(&mut s.x, ap, &s.dx);
            axpy(&mut s.z, ad, &s.dz);
            // s.w holds L⁻¹ of the new Z (the last block test above).
            s.zi.gemm_tr(1.0, &s.w, &s.w, 0.0);
        }
        x_prev.copy_from_slice(&x);
        for (xi, d) in x.iter_mut().zip(dxv.iter()) {
            *xi += ad * d;
        }
        last_step = ap.min(ad);
        if last_step < 1e-3 {
            small_steps += 1;
        } else {
            small_steps = 0;
        }
        it += 1;
    }
}
