use super::metrics::*;
use super::plots::*;
use crate::report::case::{Run, ScenarioId, Variant, World};
use lpv_sim::ControllerKind as K;
use lpv_sim::{Columns, Metrics, SimResult, Trace};
use nalgebra::DMatrix;

fn run_with(t: &[f64], q2: &[f64], r2: &[f64]) -> Run {
    let names: Vec<String> = ["t", "q1", "q2", "q_ref1", "q_ref2"]
        .map(String::from)
        .to_vec();
    let mut values = Vec::new();
    for i in 0..t.len() {
        values.extend([t[i], 0.0, q2[i], 0.0, r2[i]]);
    }
    let trace = Trace {
        columns: Columns { names },
        values,
        rows: t.len(),
    };
    let metrics = Metrics {
        rmse_deg: vec![0.0, 0.0],
        estimate_rmse: None,
        saturation_s: vec![0.0, 0.0],
        plant_saturation_s: vec![0.0, 0.0],
        hard_stop_s: 0.0,
        fault_steps: 0,
        phi_clamped_steps: 0,
        psi_clamped_steps: 0,
        max_abs_tau: 0.0,
        duration_s: 0.0,
    };
    Run {
        world: World::Ideal,
        scenario: ScenarioId::T2Mass,
        variant: Variant::Kind(K::Pd),
        result: SimResult { trace, metrics },
        wall_s: 0.0,
    }
}

#[test]
fn mean_error_is_taken_over_the_window_only_and_in_degrees() {
    let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
    // Error 0.1 rad inside [20, 29], 5 rad outside.
    let q2: Vec<f64> = t
        .iter()
        .map(|&x| if (20.0..=29.0).contains(&x) { 0.1 } else { 5.0 })
        .collect();
    let r = run_with(&t, &q2, &vec![0.0; t.len()]);
    let m = mean_error_deg(Some(&r), 1, 20.0, 29.0).unwrap();
    assert!((m - 0.1f64.to_degrees()).abs() < 1e-12, "{m}");
    assert_eq!(mean_error_deg(Some(&r), 1, 200.0, 300.0), None);
    assert_eq!(mean_error_deg(None, 1, 0.0, 1.0), None);
}

#[test]
fn eigenvalues_match_a_known_rotation() {
    // [[a, -b], [b, a]] has eigenvalues a ± i b.
    let m = DMatrix::from_row_slice(2, 2, &[0.9, -0.2, 0.2, 0.9]);
    let mut e = eig(&m);
    e.sort_by(|x, y| x.1.total_cmp(&y.1));
    assert!(
        (e[0].0 - 0.9).abs() < 1e-12 && (e[0].1 + 0.2).abs() < 1e-12,
        "{e:?}"
    );
    assert!(
        (e[1].0 - 0.9).abs() < 1e-12 && (e[1].1 - 0.2).abs() < 1e-12,
        "{e:?}"
    );
    assert!(eig(&DMatrix::from_row_slice(1, 1, &[f64::NAN])).is_empty());
}
