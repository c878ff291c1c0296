//! LQR by LMI in the form of Eq. (32a–b) with one vertex, against the
//! discrete algebraic Riccati equation solved independently by iteration.
//!
//! Eq. (32a) with `K = W Y⁻¹` (u = −Kx) is, by Schur complements and the
//! congruence with `P = Y⁻¹`, the Riccati inequality
//! `A_clᵀ P A_cl − P + Q + KᵀRK ≼ 0`, `A_cl = A − BK`. Every feasible `P`
//! satisfies `P ≽ P_are`, with equality attainable. Hence:
//!
//! * with the paper's bound (32b) `[[γI, I], [I, Y]] ≻ 0` (γ ≥ λmax(Y⁻¹)),
//!   the optimum is `γ = λmax(P_are)`, but the minimiser is not unique
//!   (only the top eigen-direction of `P` is pinned), so the gain is not
//!   determined;
//! * with the trace bound `[[X, I], [I, Y]] ≻ 0` (X ≽ Y⁻¹), minimising
//!   trace(X) gives `P = P_are` uniquely: `γ = trace(P_are)` and `K = K_are`.
//!
//! The gain test therefore uses the trace bound, with tight solver
//! tolerances and margin ε = 0 (the optimum lies on the boundary).

mod common;

use common::*;
use lmi_core::{
    eye, sym_block, Category, Expr, Problem, Region, SolveResult, SolverSettings, VerifyTolerances,
    STAR,
};
use nalgebra::DMatrix;

struct Lqr {
    p: Problem,
    y: Expr,
    w: Expr,
    bound: Expr,
}

/// Eq. (32a) for one vertex, and a bound: trace form if `trace`, else
/// (32b); strictness margin `margin`.
fn lqr_problem(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    h: &DMatrix<f64>,
    r: &DMatrix<f64>,
    trace: bool,
    margin: f64,
) -> Lqr {
    let (n, m) = (a.nrows(), b.ncols());
    let r_inv = r.clone().try_inverse().unwrap();
    let mut p = Problem::new();
    p.set_margin(margin).unwrap();
    let y = p.sym("Y", n);
    let w = p.full("W", m, n);
    let lmi = sym_block![
        [
            -&y,
            &y * a.transpose() - w.t() * b.transpose(),
            &y * h.transpose(),
            w.t()
        ],
        [STAR, -&y, 0, 0],
        [STAR, 0, eye(-1.0), 0],
        [STAR, 0, 0, -&r_inv],
    ]
    .unwrap();
    p.add(lmi.negdef(), "32a", Category::MainLmi).unwrap();
    p.add(y.clone().posdef(), "Y > 0", Category::Definition)
        .unwrap();
    let bound = if trace {
        let x = p.sym("X", n);
        p.add(
            sym_block![[&x, eye(1.0)], [STAR, &y]].unwrap().posdef(),
            "[[X,I],[I,Y]] > 0",
            Category::Definition,
        )
        .unwrap();
        x.trace()
    } else {
        let g = p.scalar("gamma");
        p.add(
            sym_block![[g.times_identity(n), eye(1.0)], [STAR, &y]]
                .unwrap()
                .posdef(),
            "32b",
            Category::Definition,
        )
        .unwrap();
        g
    };
    p.minimize(&bound).unwrap();
    Lqr { p, y, w, bound }
}

/// (A, B, Q, R).
type Case = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

fn cases() -> Vec<Case> {
    let (a, b) = double_integrator(0.1);
    let q = DMatrix::from_diagonal(&nalgebra::dvector![1.0, 0.5]);
    let r = DMatrix::from_element(1, 1, 0.3);
    let mut g = rng(5);
    // 3 states, 2 inputs, one unstable open-loop mode
    let a3 = rand_with_radius(&mut g, 3, 1.2);
    let b3 = rand_mat(&mut g, 3, 2);
    let q3 = DMatrix::from_diagonal(&nalgebra::dvector![2.0, 1.0, 0.5]);
    let r3 = DMatrix::from_diagonal(&nalgebra::dvector![1.0, 0.2]);
    vec![(a, b, q, r), (a3, b3, q3, r3)]
}

fn sqrt_diag(q: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_diagonal(&q.diagonal().map(f64::sqrt))
}

#[test]
fn trace_bound_gives_the_riccati_gain() {
    for (a, b, q, r) in cases() {
        let (p_are, k_are) = dare(&a, &b, &q, &r);
        let h = sqrt_diag(&q); // H_c = Q^½, HᵀH = Q
        let lqr = lqr_problem(&a, &b, &h, &r, true, 0.0);
        let res = lqr.p.solve(&SolverSettings::tight()).unwrap();
        let SolveResult::Solved(sol) = res else {
            panic!("{res}")
        };
        let yv = sol.value(&lqr.y).unwrap();
        let k = sol.value(&lqr.w).unwrap() * yv.clone().try_inverse().unwrap();
        let e = rel_err(&k, &k_are);
        assert!(e < 1e-6, "gain error {e:e}: K = {k}, K_are = {k_are}");
        let gamma = sol.scalar(&lqr.bound).unwrap();
        let eg = (gamma - p_are.trace()).abs() / p_are.trace();
        assert!(eg < 1e-6, "γ = {gamma}, trace(P_are) = {}", p_are.trace());
        assert!((sol.objective() - gamma).abs() <= 1e-12 * gamma.abs());
        // the closed loop is stable
        assert!(rho(&(&a - &b * &k)) < 1.0);
    }
}

#[test]
fn gamma_bound_gives_lambda_max_of_riccati_solution() {
    for (a, b, q, r) in cases() {
        let (p_are, _) = dare(&a, &b, &q, &r);
        let lmax = *sym_eig(&p_are).last().unwrap();
        let lqr = lqr_problem(&a, &b, &sqrt_diag(&q), &r, false, 0.0);
        let sol = lqr
            .p
            .solve(&SolverSettings::tight())
            .unwrap()
            .into_solution()
            .unwrap();
        let gamma = sol.scalar(&lqr.bound).unwrap();
        assert!(
            (gamma - lmax).abs() / lmax < 1e-6,
            "γ = {gamma}, λmax(P_are) = {lmax}"
        );
        let k = sol.value(&lqr.w).unwrap() * sol.value(&lqr.y).unwrap().try_inverse().unwrap();
        assert!(rho(&(&a - &b * k)) < 1.0);
    }
}

#[test]
fn disc_region_places_all_closed_loop_poles() {
    let (a, b) = double_integrator(0.1);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::from_element(1, 1, 1.0);
    let (center, radius) = (0.8, 0.1);
    let disc = Region::Disc { center, radius };
    // without the region the LQR poles are not all in the disc (else the test proves nothing)
    let (_, k_are) = dare(&a, &b, &q, &r);
    let free = eig(&(&a - &b * &k_are));
    assert!(
        free.iter()
            .any(|&(re, im)| (re - center).hypot(im) >= radius),
        "{free:?}"
    );

    let mut lqr = lqr_problem(&a, &b, &q, &r, true, 1e-7);
    let z = &a * &lqr.y - &b * &lqr.w; // A Y − B W, Eq. (33)
    lqr.p
        .add_region(&disc, &lqr.y, &z, "33 disc", Category::PolePlacement)
        .unwrap();
    let sol = lqr
        .p
        .solve(&SolverSettings::default())
        .unwrap()
        .into_solution()
        .unwrap();
    let rep = lqr.p.verify(&sol, &VerifyTolerances::default()).unwrap();
    assert!(rep.passed(), "{rep}");
    let k = sol.value(&lqr.w).unwrap() * sol.value(&lqr.y).unwrap().try_inverse().unwrap();
    for (re, im) in eig(&(&a - &b * &k)) {
        let d = (re - center).hypot(im);
        assert!(d < radius, "pole {re}+{im}i at distance {d} from {center}");
        assert!(disc.contains(re, im).unwrap());
    }
}

#[test]
fn disc_region_in_lyapunov_form_is_exact() {
    // A's eigenvalues in the disc iff ∃ P ≻ 0: [[−ρP, PA − σP], [*, −ρP]] ≺ 0.
    // The LMIs are homogeneous in P; P ≽ I normalises them so that the
    // infeasible case has a well-posed certificate.
    let disc = Region::Disc {
        center: 0.5,
        radius: 0.3,
    };
    let mut g = rng(21);
    for (inside, scale) in [(true, 0.25), (false, 0.35)] {
        // eigenvalues 0.5 ± scale·(random with spectral radius 1)
        let n = 3;
        let a = DMatrix::identity(n, n) * 0.5 + rand_with_radius(&mut g, n, 1.0) * scale;
        let ev = eig(&a);
        let all_in = ev.iter().all(|&(re, im)| (re - 0.5).hypot(im) < 0.3);
        assert_eq!(all_in, inside, "{ev:?}");
        let mut p = Problem::new();
        let pv = p.sym("P", n);
        p.add(
            (&pv - DMatrix::identity(n, n)).posdef(),
            "P - I > 0",
            Category::Definition,
        )
        .unwrap();
        p.add_region(&disc, &pv, &(&pv * &a), "disc", Category::PolePlacement)
            .unwrap();
        let res = p.solve(&SolverSettings::default()).unwrap();
        if inside {
            let sol = res.solution().unwrap_or_else(|| panic!("{res}"));
            assert!(p
                .verify(sol, &VerifyTolerances::default())
                .unwrap()
                .passed());
        } else {
            assert!(matches!(res, SolveResult::PrimalInfeasible(_)), "{res}");
        }
    }
}
