//! Polya's relaxation is never more conservative than the standard pairwise
//! form: for a family of random polytopic systems (seeded), every controller
//! and observer problem feasible in standard form is feasible with Polya
//! r = 3, and its optimal γ is not larger (up to solver tolerance).
//!
//! This holds by construction (each Polya sum is a positive combination of
//! the pairwise LMIs, so every standard solution is a Polya solution); the
//! test checks that the implementation keeps it.

use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_model::design::ObserverFormulation;
use lpv_runtime::gains::Disc;
use lpv_synth::{
    synthesize_controller, synthesize_ruio, ControllerScaling, ControllerSpec, CostBound,
    Decoupling, Performance, PlantData, Relaxation, RuioScaling, RuioSpec, SynthError,
};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random 4-vertex (2-parameter) discrete polytopic system around a
/// lightly damped nominal, `nx = 3`, `nu = 1`, `y = [x₁, x₂]`.
fn random_plant(seed: u64, spread: f64) -> PlantData {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut u = move || rng.random_range(-1.0..1.0);
    let mut a0 = DMatrix::from_fn(3, 3, |_, _| u());
    let rho = a0
        .clone()
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    a0 *= 1.0 / rho;
    let b0 = DMatrix::from_fn(3, 1, |_, _| u());
    let da: Vec<DMatrix<f64>> = (0..2)
        .map(|_| DMatrix::from_fn(3, 3, |_, _| spread * u()))
        .collect();
    let db: Vec<DMatrix<f64>> = (0..2)
        .map(|_| DMatrix::from_fn(3, 1, |_, _| spread * u()))
        .collect();
    let mut a = vec![];
    let mut b = vec![];
    for n in 0..4usize {
        let s0 = if n & 1 == 1 { 1.0 } else { -1.0 };
        let s1 = if n & 2 == 2 { 1.0 } else { -1.0 };
        a.push(&a0 + &da[0] * s0 + &da[1] * s1);
        b.push(&b0 + &db[0] * s0 + &db[1] * s1);
    }
    let c = DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let c_r = DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 0.0]);
    PlantData { a, b, c, c_r }
}

fn gamma_or_none<T>(r: Result<T, SynthError>, g: impl Fn(&T) -> f64) -> Option<f64> {
    match r {
        Ok(d) => Some(g(&d)),
        Err(SynthError::Infeasible { .. }) => None,
        Err(e) => panic!("unexpected error {e}"),
    }
}

#[test]
fn polya_is_never_more_conservative() {
    let settings = SolverSettings::default();
    let tol = VerifyTolerances::default();
    let mut std_feasible = [0usize; 2];
    let mut polya_only = [0usize; 2];
    for seed in 0..8u64 {
        let spread = 0.04 + 0.03 * (seed % 4) as f64;
        let plant = random_plant(seed, spread);
        // Controller: LQR with a disc region (the shape of Eqs. 32–34).
        let ctl = |relaxation| ControllerSpec {
            name: format!("random {seed}"),
            q_c: DMatrix::identity(3, 3),
            r_c: DMatrix::identity(1, 1),
            regions: vec![Some(Disc {
                sigma: 0.3,
                rho: 0.65,
            })],
            relaxation,
            performance: Performance::Optimal,
            bound: CostBound::LambdaMax,
            margin: 1e-8,
            scaling: ControllerScaling::Auto,
        };
        let s = gamma_or_none(
            synthesize_controller(&plant, &ctl(Relaxation::Pairwise), 0.01, &settings, &tol),
            |d| d.gamma,
        );
        let p = gamma_or_none(
            synthesize_controller(&plant, &ctl(Relaxation::Polya(3)), 0.01, &settings, &tol),
            |d| d.gamma,
        );
        match (s, p) {
            (Some(gs), Some(gp)) => {
                std_feasible[0] += 1;
                assert!(gp <= gs * (1.0 + 1e-6) + 1e-9, "seed {seed}: controller Polya γ {gp} > standard γ {gs}");
            }
            (Some(gs), None) => panic!("seed {seed}: controller feasible in standard form (γ = {gs}) but not with Polya r = 3"),
            (None, Some(_)) => polya_only[0] += 1,
            (None, None) => {}
        }
        // Observer: Kalman-optimal RUIO with a disc.
        let obs = |relaxation| RuioSpec {
            q_o: DMatrix::identity(3, 3) * 0.1,
            r_o: DMatrix::identity(2, 2) * 0.01,
            region: Some(Disc {
                sigma: 0.2,
                rho: 0.75,
            }),
            relaxation,
            performance: Performance::Optimal,
            formulation: ObserverFormulation::PerVertex,
            scaling: RuioScaling::Auto {
                state_range: vec![],
            },
            decoupling: Decoupling::Eliminated,
            unknown_input: vec![0],
            margin: 1e-8,
        };
        let s = gamma_or_none(
            synthesize_ruio(&plant, &obs(Relaxation::Pairwise), &settings, &tol),
            |d| d.gamma,
        );
        let p = gamma_or_none(
            synthesize_ruio(&plant, &obs(Relaxation::Polya(3)), &settings, &tol),
            |d| d.gamma,
        );
        match (s, p) {
            (Some(gs), Some(gp)) => {
                std_feasible[1] += 1;
                assert!(
                    gp <= gs * (1.0 + 1e-6) + 1e-12,
                    "seed {seed}: RUIO Polya γ {gp} > standard γ {gs}"
                );
            }
            (Some(gs), None) => panic!(
                "seed {seed}: RUIO feasible in standard form (γ = {gs}) but not with Polya r = 3"
            ),
            (None, Some(_)) => polya_only[1] += 1,
            (None, None) => {}
        }
    }
    // The family must exercise the claim, not pass vacuously.
    assert!(
        std_feasible[0] >= 3,
        "only {} controller problems feasible in standard form",
        std_feasible[0]
    );
    assert!(
        std_feasible[1] >= 3,
        "only {} observer problems feasible in standard form",
        std_feasible[1]
    );
    let _ = polya_only;
}
