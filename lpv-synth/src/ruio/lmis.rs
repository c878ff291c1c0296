//! The RUIO's LMI problem.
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

use super::decoupling::{decoupling_basis, unknown_input_matrix, EliminatedGroup};
use super::scaling::{scaling_factors, self_scaling, sym_sqrt};
use super::{formulation_label, Decoupling, RuioDesign, RuioScaling, RuioSpec};
use crate::common::{lmi_err, Performance, PlantData, Relaxation};
use crate::error::SynthError;
use crate::linalg;
use lmi_core::{eye, sym_block, Category, Expr, Problem, Region, VerifyTolerances, STAR};
use lpv_model::design::ObserverFormulation;
use nalgebra::DMatrix;

/// The observer LMI problem, built but not solved.
pub struct RuioProblem {
    /// The lmi-core problem (in scaled coordinates).
    pub problem: Problem,
    /// A label such as `per_vertex, Polya r = 5, Kalman-optimal`.
    pub formulation: String,
    pub(super) x: Vec<Expr>,
    pub(super) s: Vec<Expr>,
    pub(super) w: Vec<Expr>,
    pub(super) gamma: Expr,
    pub(super) t: Vec<f64>,
    pub(super) d: Vec<f64>,
    pub(super) cost: f64,
    /// Eliminated decoupling: per group of vertices sharing `Z`, the
    /// variable `Z` (if the null space is not empty), `E₀` and the basis `N`.
    pub(super) z: Vec<EliminatedGroup>,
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

/// Builds the RUIO problem (without solving): variables, Eqs. (19a)/(21),
/// (19b), (19c), (35), objective γ_o. For the single-E formulation the rank
/// condition is not checked here (see [`synthesize_ruio`](super::synthesize_ruio)).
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
    for (n, x_n) in x.iter().enumerate().take(n_x_vars) {
        let m = match spec.performance {
            Performance::Optimal => {
                sym_block![[gamma.times_identity(nx), &tm], [STAR, x_n]].map_err(e)?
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

/// Evaluates the LMIs of `spec` on `plant` ((19a)/(21), (19b) if kept as
/// equalities, (19c), (35)) at the point a design gives, in original
/// coordinates (`X_n`, `E_n`, `K_n = X_n⁻¹W_n`, γ_o), with lmi-core's own
/// eigenvalue checks, without solving. The problem is written in the
/// coordinates the design itself self-scales to (as [`synthesize_ruio`](super::synthesize_ruio)'s
/// last solve would be, for [`RuioScaling::Auto`] with the optimal
/// criterion), else in `spec.scaling`'s; the point is mapped exactly:
/// `X̃ = TXT/c`, `Ẽ = T⁻¹ED`, `K̃ = T⁻¹KD`, `W̃ = X̃K̃`, `S̃ = X̃Ẽ`, and for
/// the eliminated decoupling `Z̃ = (S̃ − X̃E₀)N` (N has orthonormal columns;
/// exact when the design decouples). Used to certify a design assembled
/// from smaller problems ([`crate::blocks`]).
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
