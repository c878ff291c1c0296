//! Discrete Lyapunov LMI `AᵀPA − P ≺ 0, P ≻ 0`: feasible exactly for
//! Schur-stable `A`; the certificate is checked with nalgebra's eigenvalues.
//!
//! Both LMIs are homogeneous in `P`, so `P ≻ 0` is written `P − I ≻ 0`
//! (any solution can be scaled to satisfy it). Without such a
//! normalisation the only "infeasibility" left for an unstable `A` is at the
//! scale of the margin ε, and Clarabel may stop with insufficient progress
//! instead of returning a certificate.

mod common;

use common::*;
use lmi_core::{Category, Problem, SolveResult, SolverSettings, VerifyTolerances};
use nalgebra::DMatrix;

fn lyapunov(a: &DMatrix<f64>) -> (Problem, lmi_core::Expr) {
    let n = a.nrows();
    let mut p = Problem::new();
    let pv = p.sym("P", n);
    p.add(
        (a.transpose() * &pv * a - &pv).negdef(),
        "A'PA - P < 0",
        Category::MainLmi,
    )
    .unwrap();
    p.add(
        (&pv - DMatrix::identity(n, n)).posdef(),
        "P - I > 0",
        Category::Definition,
    )
    .unwrap();
    (p, pv)
}

#[test]
fn feasible_for_schur_stable() {
    let mut g = rng(11);
    for (n, radius) in [(2, 0.5), (4, 0.9), (6, 0.99)] {
        let a = rand_with_radius(&mut g, n, radius);
        let (p, pv) = lyapunov(&a);
        let res = p.solve(&SolverSettings::default()).unwrap();
        let SolveResult::Solved(sol) = res else {
            panic!("n={n} ρ={radius}: {res}")
        };
        let rep = p.verify(&sol, &VerifyTolerances::default()).unwrap();
        assert!(rep.passed(), "n={n}: {rep}");
        // independent check of the certificate
        let pm = sol.value(&pv).unwrap();
        assert!(sym_eig(&pm)[0] > 0.0);
        let dec = a.transpose() * &pm * &a - &pm;
        assert!(*sym_eig(&dec).last().unwrap() < 0.0);
        // the report agrees with nalgebra's eigenvalues
        let lmax = rep.checks[0].value;
        assert!((lmax - sym_eig(&dec).last().unwrap()).abs() <= 1e-9 * dec.amax().max(1.0));
    }
}

#[test]
fn infeasible_for_unstable() {
    let mut g = rng(12);
    for (n, radius) in [(2, 1.5), (4, 1.1), (3, 1.02)] {
        let a = rand_with_radius(&mut g, n, radius);
        let (p, _) = lyapunov(&a);
        let res = p.solve(&SolverSettings::default()).unwrap();
        assert!(
            matches!(res, SolveResult::PrimalInfeasible(_)),
            "n={n} ρ={radius}: {res}"
        );
        assert!(res.solution().is_none());
        assert!(res.into_solution().is_err());
    }
}
