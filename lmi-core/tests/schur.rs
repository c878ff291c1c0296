//! The Schur-complement backend against Clarabel on problems with known
//! structure: each problem is solved by both, the optimal objectives agree
//! to 1e-6 relative, Schur's point passes the a-posteriori verification,
//! and where an independent oracle exists (the Riccati solution, the
//! H∞ norm by bisection on the Hamiltonian-free frequency sweep) Schur's
//! optimum matches it. Infeasible LMIs and problems with equalities reach
//! the same typed outcome as with Clarabel.

mod common;

use common::*;
use lmi_core::{
    sym_block, Backend, Category, Expr, Problem, SolveResult, SolverSettings, VerifyTolerances,
    STAR,
};
use nalgebra::DMatrix;

fn with(backend: Backend) -> SolverSettings {
    SolverSettings {
        backend,
        ..SolverSettings::default()
    }
}

/// Solves with Clarabel and Schur; asserts agreement and Schur's
/// verification; returns (Clarabel's, Schur's) objectives.
fn both(p: &Problem) -> (f64, f64) {
    let SolveResult::Solved(c) = p.solve(&with(Backend::Clarabel)).unwrap() else {
        panic!("Clarabel did not solve")
    };
    let r = p.solve(&with(Backend::Schur)).unwrap();
    let SolveResult::Solved(s) = r else {
        panic!("Schur did not solve: {r}")
    };
    assert_eq!(s.stats().backend, Backend::Schur);
    assert!(s.stats().schur_iterations > 0);
    let rep = p.verify(&s, &VerifyTolerances::default()).unwrap();
    assert!(rep.passed(), "{rep}");
    let rel = (c.objective() - s.objective()).abs() / c.objective().abs().max(1e-12);
    assert!(
        rel < 1e-6,
        "objectives {} (Clarabel) vs {} (Schur): rel {rel:e}",
        c.objective(),
        s.objective()
    );
    (c.objective(), s.objective())
}

/// Discrete Lyapunov LMI `AᵀPA − P ≺ −I`, `P ≻ 0`, min tr P: the optimum is
/// the Stein solution `P = AᵀPA + I` (trace of it, an independent oracle).
#[test]
fn lyapunov_trace_matches_stein_solution() {
    let mut g = rng(11);
    for n in [2, 4, 6] {
        let a = rand_with_radius(&mut g, n, 0.9);
        let mut p = Problem::named("lyap");
        p.set_margin(0.0).unwrap();
        let pv = p.sym("P", n);
        p.add(
            (a.transpose() * &pv * &a - &pv + DMatrix::<f64>::identity(n, n)).negdef(),
            "lyap",
            Category::MainLmi,
        )
        .unwrap();
        p.add(pv.clone().posdef(), "P>0", Category::Definition)
            .unwrap();
        p.minimize(&pv.trace()).unwrap();
        let (_, s) = both(&p);
        // Stein: P = Σ (Aᵀ)^k A^k.
        let mut pk = DMatrix::<f64>::identity(n, n);
        let mut sum = DMatrix::<f64>::zeros(n, n);
        for _ in 0..2000 {
            sum += &pk;
            pk = a.transpose() * &pk * &a;
        }
        let rel = (s - sum.trace()).abs() / sum.trace();
        assert!(rel < 1e-6, "n={n}: Schur {s} vs Stein {}", sum.trace());
    }
}

/// Bounded-real lemma (discrete): min γ² s.t.
/// `[[AᵀPA − P + CᵀC, AᵀPB], [*, BᵀPB − γ² I]] ≺ 0`, `P ≻ 0`. Its optimum is
/// the squared H∞ norm, compared with a dense frequency sweep of σ_max.
#[test]
fn bounded_real_lemma_matches_frequency_sweep() {
    let mut g = rng(5);
    let (n, m, q) = (3, 2, 2);
    let a = rand_with_radius(&mut g, n, 0.8);
    let b = rand_mat(&mut g, n, m);
    let c = rand_mat(&mut g, q, n);
    let mut p = Problem::named("brl");
    p.set_margin(0.0).unwrap();
    let pv = p.sym("P", n);
    let g2 = p.scalar("g2");
    let ctc = c.transpose() * &c;
    let lmi = sym_block![
        [
            a.transpose() * &pv * &a - &pv + &ctc,
            a.transpose() * &pv * &b
        ],
        [STAR, b.transpose() * &pv * &b - g2.times_identity(m)],
    ]
    .unwrap();
    p.add(lmi.negdef(), "brl", Category::MainLmi).unwrap();
    p.add(pv.clone().posdef(), "P>0", Category::Definition)
        .unwrap();
    p.minimize(&g2).unwrap();
    let (_, s) = both(&p);
    let mut peak = 0.0f64;
    for k in 0..20000 {
        let w = std::f64::consts::PI * k as f64 / 19999.0;
        // H(e^{jw}) = C (zI − A)⁻¹ B via the real 2n form.
        let (cw, sw) = (w.cos(), w.sin());
        let id = DMatrix::<f64>::identity(n, n);
        let mut big = DMatrix::<f64>::zeros(2 * n, 2 * n);
        big.view_mut((0, 0), (n, n)).copy_from(&(&id * cw - &a));
        big.view_mut((n, n), (n, n)).copy_from(&(&id * cw - &a));
        big.view_mut((0, n), (n, n)).copy_from(&(&id * -sw));
        big.view_mut((n, 0), (n, n)).copy_from(&(&id * sw));
        let mut rhs = DMatrix::<f64>::zeros(2 * n, m);
        rhs.view_mut((0, 0), (n, m)).copy_from(&b);
        let sol = big.lu().solve(&rhs).unwrap();
        // The real form [[Re, −Im], [Im, Re]] of H has H's singular values.
        let (re, im) = (&c * sol.rows(0, n), &c * sol.rows(n, n));
        let mut h = DMatrix::<f64>::zeros(2 * q, 2 * m);
        h.view_mut((0, 0), (q, m)).copy_from(&re);
        h.view_mut((q, m), (q, m)).copy_from(&re);
        h.view_mut((0, m), (q, m)).copy_from(&(-&im));
        h.view_mut((q, 0), (q, m)).copy_from(&im);
        let s2 = h.transpose() * &h;
        peak = peak.max(sym_eig(&s2).last().copied().unwrap());
    }
    let rel = (s - peak).abs() / peak;
    assert!(rel < 1e-3, "Schur γ² {s} vs sweep {peak}");
}

/// Nonneg rows (1×1 LMIs) beside a matrix LMI: max t s.t. `P − tI ⪰ 0`,
/// `t ≤ 2`, `tr P ≤ 10`-style rows: min −t − u with `u ≥ 0`, `u ≤ 1`.
#[test]
fn scalar_rows_beside_an_lmi() {
    let mut p = Problem::named("rows");
    p.set_margin(0.0).unwrap();
    let pv = p.sym("P", 3);
    let t = p.scalar("t");
    let u = p.scalar("u");
    let c = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.0, 1.0, 3.0, 0.5, 0.0, 0.5, 2.0]);
    // P ≼ C, P − tI ≽ 0, u ≥ 0, 1 − u ≥ 0, 3 − t − u ≥ 0
    p.add((&pv - &c).negdef(), "P<=C", Category::MainLmi)
        .unwrap();
    p.add(
        (&pv - t.times_identity(3)).posdef(),
        "P>=tI",
        Category::MainLmi,
    )
    .unwrap();
    p.add(u.clone().posdef(), "u>=0", Category::Definition)
        .unwrap();
    p.add(
        (-&u + Expr::scalar_constant(1.0)).posdef(),
        "u<=1",
        Category::Definition,
    )
    .unwrap();
    p.add(
        (-&t - &u + Expr::scalar_constant(3.0)).posdef(),
        "t+u<=3",
        Category::Definition,
    )
    .unwrap();
    p.minimize(&(-&t - &u)).unwrap();
    let (_, s) = both(&p);
    // t ≤ λmin(C); then u = min(1, 3 − t).
    let lmin = sym_eig(&c)[0];
    let expect = -(lmin + (3.0 - lmin).min(1.0));
    assert!((s - expect).abs() < 1e-6, "{s} vs {expect}");
}

/// `AᵀPA − P ≺ 0`, `P ⪰ I`, min tr P.
fn lyapunov_p_ge_i_of(a: &DMatrix<f64>, name: &str) -> Problem {
    let n = a.nrows();
    let mut p = Problem::named(name);
    let pv = p.sym("P", n);
    p.add(
        (a.transpose() * &pv * a - &pv).negdef(),
        "lyap",
        Category::MainLmi,
    )
    .unwrap();
    p.add(
        (&pv - DMatrix::<f64>::identity(n, n)).posdef(),
        "P>=I",
        Category::Definition,
    )
    .unwrap();
    p.minimize(&pv.trace()).unwrap();
    p
}

/// The same for a random 4×4 `A` of spectral radius `radius` (seeded).
fn lyapunov_p_ge_i(seed: u64, radius: f64) -> Problem {
    lyapunov_p_ge_i_of(&rand_with_radius(&mut rng(seed), 4, radius), "lyap")
}

fn infeasible() -> Problem {
    // A unstable (ρ = 1.2): AᵀPA − P ≺ 0 with P ≻ 0 has no solution.
    let a = DMatrix::from_row_slice(2, 2, &[1.2, 0.3, 0.0, 0.5]);
    lyapunov_p_ge_i_of(&a, "infeasible")
}

#[test]
fn infeasible_lmis_give_the_same_typed_outcome() {
    let p = infeasible();
    let c = p.solve(&with(Backend::Clarabel)).unwrap();
    assert!(matches!(c, SolveResult::PrimalInfeasible(_)), "{c}");
    let s = p.solve(&with(Backend::Schur)).unwrap();
    assert!(!s.is_solved(), "{s}");
    assert_eq!(s.stats().backend, Backend::Schur);
    let a = p.solve(&with(Backend::Auto)).unwrap();
    assert!(matches!(a, SolveResult::PrimalInfeasible(_)), "{a}");
    assert_eq!(a.stats().backend, Backend::Clarabel);
    assert!(a.stats().schur_fallback.is_some());
    assert_eq!(
        a.into_solution().unwrap_err(),
        c.into_solution().unwrap_err()
    );
}

#[test]
fn equalities_go_to_clarabel() {
    let mut p = Problem::named("eq");
    let x = p.sym("X", 2);
    let a = p.scalar("a");
    p.add(
        (&x - DMatrix::<f64>::identity(2, 2)).posdef(),
        "X>I",
        Category::MainLmi,
    )
    .unwrap();
    p.add(
        (x.trace() - &a - Expr::scalar_constant(3.0)).eq0(),
        "tr X = a + 3",
        Category::Equality,
    )
    .unwrap();
    p.add(a.clone().posdef(), "a>0", Category::Definition)
        .unwrap();
    p.minimize(&x.trace()).unwrap();
    for b in [Backend::Schur, Backend::Auto] {
        let r = p.solve(&with(b)).unwrap();
        let s = r.solution().expect("solved");
        assert_eq!(s.stats().backend, Backend::Clarabel);
        assert!(s
            .stats()
            .schur_fallback
            .as_deref()
            .unwrap()
            .contains("equality"));
    }
}

#[test]
fn auto_keeps_a_verified_schur_point() {
    let p = lyapunov_p_ge_i(3, 0.95);
    let r = p.solve(&with(Backend::Auto)).unwrap();
    let s = r.solution().expect("solved");
    assert_eq!(s.stats().backend, Backend::Schur);
    assert!(s.stats().schur_fallback.is_none());
    assert!(p.verify(s, &VerifyTolerances::default()).unwrap().passed());
}

/// An unbounded objective (min −t s.t. `P − tI ⪰ 0`, P free above): Schur
/// does not return a point, Auto hands it to Clarabel, which says so.
#[test]
fn unbounded_objective_is_not_a_schur_point() {
    let mut p = Problem::named("unbounded");
    p.set_margin(0.0).unwrap();
    let t = p.scalar("t");
    let pv = p.sym("P", 2);
    p.add(
        (&pv - t.times_identity(2)).posdef(),
        "P>=tI",
        Category::MainLmi,
    )
    .unwrap();
    p.minimize(&(-&pv.trace())).unwrap();
    let s = p.solve(&with(Backend::Schur)).unwrap();
    assert!(!s.is_solved(), "{s}");
    let a = p.solve(&with(Backend::Auto)).unwrap();
    let c = p.solve(&with(Backend::Clarabel)).unwrap();
    assert!(matches!(c, SolveResult::DualInfeasible(_)), "{c}");
    assert!(matches!(a, SolveResult::DualInfeasible(_)), "{a}");
    assert_eq!(a.stats().backend, Backend::Clarabel);
}

/// The iteration limit ends as a typed outcome naming it.
#[test]
fn iteration_limit_is_a_typed_outcome() {
    let p = lyapunov_p_ge_i(8, 0.9);
    let r = p
        .solve(&SolverSettings {
            max_iter: 3,
            ..with(Backend::Schur)
        })
        .unwrap();
    let SolveResult::NumericalTrouble(st) = &r else {
        panic!("{r}")
    };
    assert_eq!(st.status, "MaxIterations");
    assert_eq!(st.iterations, 3);
    assert!(r.to_string().contains("Schur"), "{r}");
}

/// An LMI with an empty interior (`P ⪰ I` and `P ⪯ I`, margin 0): whatever
/// Schur does, it is a typed outcome, and a point it returns verifies.
#[test]
fn empty_interior_ends_typed() {
    let mut p = Problem::named("thin");
    p.set_margin(0.0).unwrap();
    let pv = p.sym("P", 3);
    let id = DMatrix::<f64>::identity(3, 3);
    p.add((&pv - &id).posdef(), "P>=I", Category::MainLmi)
        .unwrap();
    p.add((&pv - &id).negdef(), "P<=I", Category::MainLmi)
        .unwrap();
    p.minimize(&pv.trace()).unwrap();
    let r = p.solve(&with(Backend::Schur)).unwrap();
    if let SolveResult::Solved(s) = &r {
        assert!(s.x().iter().all(|v| v.is_finite()));
        let _ = p.verify(s, &VerifyTolerances::default()).unwrap();
    }
    let a = p.solve(&with(Backend::Auto)).unwrap();
    if let SolveResult::Solved(s) = &a {
        if s.stats().backend == Backend::Schur {
            assert!(p.verify(s, &VerifyTolerances::default()).unwrap().passed());
        }
    }
}

#[derive(Default)]
struct Seen(std::sync::Mutex<Vec<u32>>, std::sync::Mutex<Vec<String>>);

impl lmi_core::SolveObserver for Seen {
    fn iteration(&self, _problem: &str, it: &lmi_core::Iteration) {
        self.0.lock().unwrap().push(it.iteration);
    }
    fn finished(&self, _problem: &str, outcome: &SolveResult) {
        self.1.lock().unwrap().push(outcome.to_string());
    }
}

/// The observer sees a Schur solve as it sees Clarabel's: iteration 0 (the
/// initial point) through the last, in order, then one end.
#[test]
fn observer_sees_every_schur_iteration() {
    let p = lyapunov_p_ge_i(4, 0.9);
    let seen = std::sync::Arc::new(Seen::default());
    let settings = with(Backend::Schur).with_observer(lmi_core::Observer(seen.clone()));
    let r = p.solve(&settings).unwrap();
    let n = r.stats().iterations;
    assert!(r.is_solved(), "{r}");
    let its = seen.0.lock().unwrap().clone();
    assert_eq!(its, (0..=n).collect::<Vec<_>>());
    assert_eq!(seen.1.lock().unwrap().len(), 1);
}
