//! With one vertex, one gain set and no pole constraint the controller LMI
//! (32a) is the discrete LQR problem: its gain must equal the one from the
//! discrete algebraic Riccati equation, solved independently by iterating it
//! to convergence.
//!
//! With the paper's bound (32b), `P ≺ γ I`, the minimiser is not unique (any
//! `P ⪰ P*` with the same largest eigenvalue is optimal), so the gain is
//! compared with the trace bound (`P ≺ Γ`, minimise `tr Γ`), whose unique
//! minimiser is the Riccati solution; for (32b) the test checks γ_c = λmax(P*).

use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_synth::{
    synthesize_controller, ControllerScaling, ControllerSpec, CostBound, Performance, PlantData,
    Relaxation,
};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// P = AᵀPA − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q iterated to convergence; K = (R + BᵀPB)⁻¹BᵀPA.
fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut p = q.clone();
    for _ in 0..200_000 {
        let s = r + b.transpose() * &p * b;
        let k = s.clone().try_inverse().unwrap() * b.transpose() * &p * a;
        let next = a.transpose() * &p * a - a.transpose() * &p * b * &k + q;
        let next = (&next + next.transpose()) * 0.5;
        let diff = (&next - &p).amax();
        p = next;
        if diff <= 1e-15 * p.amax() {
            break;
        }
    }
    let s = r + b.transpose() * &p * b;
    let k = s.try_inverse().unwrap() * b.transpose() * &p * a;
    (p, k)
}

fn random_system(
    seed: u64,
    nx: usize,
    nu: usize,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = || rng.random_range(-1.0..1.0);
    let mut a = DMatrix::from_fn(nx, nx, |_, _| u());
    // scale to spectral radius 1.05 (mildly unstable open loop)
    let rho = a
        .clone()
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    a *= 1.05 / rho;
    let b = DMatrix::from_fn(nx, nu, |_, _| u());
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(nx, |i, _| 0.5 + i as f64 * 0.3));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_fn(nu, |i, _| 0.2 + i as f64 * 0.5));
    (a, b, q, r)
}

fn spec(
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    bound: CostBound,
    scaling: ControllerScaling,
) -> ControllerSpec {
    ControllerSpec {
        name: "lqr".into(),
        q_c: q,
        r_c: r,
        regions: vec![None],
        relaxation: Relaxation::Pairwise,
        performance: Performance::Optimal,
        bound,
        margin: 1e-9,
        scaling,
    }
}

/// A random one-vertex plant with the first `nu` states as outputs, its
/// weights, and its Riccati solution `(P*, K*)`.
#[allow(clippy::type_complexity)]
fn lqr_case(
    seed: u64,
    nx: usize,
    nu: usize,
) -> (
    PlantData,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
) {
    let (a, b, q, r) = random_system(seed, nx, nu);
    let (p_star, k_star) = dare(&a, &b, &q, &r);
    let c_r = DMatrix::from_fn(nu, nx, |i, j| if i == j { 1.0 } else { 0.0 });
    let plant = PlantData {
        a: vec![a],
        b: vec![b],
        c: c_r.clone(),
        c_r,
    };
    (plant, q, r, p_star, k_star)
}

#[test]
fn lmi_gain_equals_riccati_gain() {
    for (seed, nx, nu) in [(1u64, 3usize, 1usize), (2, 4, 2), (3, 2, 1)] {
        let (plant, q, r, p_star, k_star) = lqr_case(seed, nx, nu);
        // The trace bound has a unique minimiser, solved to 1e-12; the λmax bound is
        // degenerate (many optimal P), solved to the usual tight 1e-10.
        let very_tight = SolverSettings {
            tol_gap_abs: 1e-12,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-12,
            ..SolverSettings::tight()
        };
        let settings = SolverSettings::tight();
        let tol = VerifyTolerances::default();
        for scaling in [
            ControllerScaling::None,
            ControllerScaling::Auto,
            ControllerScaling::Balanced,
        ] {
            let mut sp = spec(q.clone(), r.clone(), CostBound::Trace, scaling);
            if scaling == ControllerScaling::Balanced {
                // A 1e-9 margin is at the solver's accuracy: in balanced
                // coordinates seed 2 misses it by 2e-10 (its gain still
                // matches Riccati to 1e-6), so this run asks for 1e-8.
                sp.margin = 1e-8;
            }
            let tr = synthesize_controller(&plant, &sp, 0.01, &very_tight, &tol).unwrap();
            tr.require_certified().unwrap();
            let k = &tr.k[0][0];
            let rel = (k - &k_star).norm() / k_star.norm();
            assert!(rel < 1e-6, "seed {seed}, {scaling:?}: LMI gain {k} vs Riccati {k_star}: relative error {rel:e}");
            let rel_tr = (tr.gamma - p_star.trace()).abs() / p_star.trace();
            assert!(
                rel_tr < 1e-6,
                "seed {seed}, {scaling:?}: tr Γ = {} vs tr P* = {}",
                tr.gamma,
                p_star.trace()
            );

            let sp = spec(q.clone(), r.clone(), CostBound::LambdaMax, scaling);
            let lm = synthesize_controller(&plant, &sp, 0.01, &settings, &tol).unwrap();
            lm.require_certified().unwrap();
            let lmax = p_star.symmetric_eigenvalues().max();
            let rel_g = (lm.gamma - lmax).abs() / lmax;
            assert!(
                rel_g < 1e-6,
                "seed {seed}, {scaling:?}: γ_c = {} vs λmax(P*) = {lmax}",
                lm.gamma
            );
        }
    }
}

/// `SolverSettings::refinement_fallback` (solve without Clarabel's iterative
/// refinement first, keep that point if it verifies): the gain is still the
/// Riccati gain and the point certified, in every scaling.
#[test]
fn the_refinement_fallback_still_gives_the_riccati_gain() {
    for (seed, nx, nu) in [(1u64, 3usize, 1usize), (2, 4, 2)] {
        let (plant, q, r, p_star, k_star) = lqr_case(seed, nx, nu);
        let settings = SolverSettings {
            tol_gap_abs: 1e-12,
            tol_gap_rel: 1e-12,
            tol_feas: 1e-12,
            refinement_fallback: true,
            ..SolverSettings::tight()
        };
        let tol = VerifyTolerances::default();
        for scaling in [ControllerScaling::None, ControllerScaling::Auto] {
            let sp = spec(q.clone(), r.clone(), CostBound::Trace, scaling);
            let tr = synthesize_controller(&plant, &sp, 0.01, &settings, &tol).unwrap();
            tr.require_certified().unwrap();
            let rel = (&tr.k[0][0] - &k_star).norm() / k_star.norm();
            assert!(
                rel < 1e-6,
                "seed {seed}, {scaling:?}: gain relative error {rel:e}"
            );
            let rel_tr = (tr.gamma - p_star.trace()).abs() / p_star.trace();
            assert!(
                rel_tr < 1e-6,
                "seed {seed}, {scaling:?}: tr Γ off by {rel_tr:e}"
            );
        }
    }
}
