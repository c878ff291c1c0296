//! Polytope vertices (Eq. 10) and weights μ (Eqs. 9, 10): properties.

use lpv_model::Polytope;
use proptest::prelude::*;

fn boxes() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    prop::collection::vec((-10.0f64..10.0, 0.001f64..5.0), 1..6).prop_map(|v| {
        (
            v.iter().map(|(l, _)| *l).collect(),
            v.iter().map(|(l, w)| l + w).collect(),
        )
    })
}

proptest! {
    #[test]
    fn weights_reproduce_phi_inside((lo, hi) in boxes(), t in prop::collection::vec(0.0f64..=1.0, 6)) {
        let p = Polytope::new(lo.clone(), hi.clone()).unwrap();
        let phi: Vec<f64> = (0..lo.len()).map(|m| lo[m] + t[m] * (hi[m] - lo[m])).collect();
        let mut mu = vec![0.0; p.n_vertices()];
        let flags = p.weights(&phi, &mut mu).unwrap();
        prop_assert!(flags.is_clean());
        prop_assert!(mu.iter().all(|w| *w >= 0.0));
        prop_assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Σ μ_n ω_n = Φ, computed here from the vertices themselves.
        let verts = p.vertices();
        for m in 0..lo.len() {
            let s: f64 = verts.iter().zip(&mu).map(|(v, w)| w * v[m]).sum();
            prop_assert!((s - phi[m]).abs() < 1e-12 * (1.0 + phi[m].abs()), "m={} {} vs {}", m, s, phi[m]);
        }
        let mut back = vec![0.0; lo.len()];
        p.combine(&mu, &mut back).unwrap();
        for m in 0..lo.len() {
            prop_assert!((back[m] - phi[m]).abs() < 1e-12 * (1.0 + phi[m].abs()));
        }
    }

    #[test]
    fn outside_is_clamped_and_flagged((lo, hi) in boxes(), t in prop::collection::vec(-2.0f64..3.0, 6)) {
        let p = Polytope::new(lo.clone(), hi.clone()).unwrap();
        let n = lo.len();
        let phi: Vec<f64> = (0..n).map(|m| lo[m] + t[m] * (hi[m] - lo[m])).collect();
        let clamped: Vec<f64> = (0..n).map(|m| phi[m].clamp(lo[m], hi[m])).collect();
        let mut mu = vec![0.0; p.n_vertices()];
        let mut mu_c = vec![0.0; p.n_vertices()];
        let flags = p.weights(&phi, &mut mu).unwrap();
        p.weights(&clamped, &mut mu_c).unwrap();
        prop_assert_eq!(&mu, &mu_c);
        for m in 0..n {
            prop_assert_eq!((flags.below >> m) & 1 == 1, phi[m] < lo[m]);
            prop_assert_eq!((flags.above >> m) & 1 == 1, phi[m] > hi[m]);
            prop_assert_eq!(flags.is_flagged(m), phi[m] < lo[m] || phi[m] > hi[m]);
        }
        prop_assert!(mu.iter().all(|w| *w >= 0.0));
        prop_assert!((mu.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn vertex_weights_are_unit_vectors((lo, hi) in boxes()) {
        let p = Polytope::new(lo, hi).unwrap();
        let mut mu = vec![0.0; p.n_vertices()];
        for (j, v) in p.vertices().iter().enumerate() {
            p.weights(v, &mut mu).unwrap();
            for (k, w) in mu.iter().enumerate() {
                let want = if k == j { 1.0 } else { 0.0 };
                prop_assert!((w - want).abs() < 1e-15);
            }
        }
    }
}

#[test]
fn eq10_literal_ordering() {
    // Vertex n (1-based) takes the lower bound of parameter m (1-based) iff
    // mod(n, 2^m) ∈ {1, …, 2^(m−1)}.
    let p = Polytope::new(vec![-1.0, -2.0, -3.0, -4.0], vec![1.0, 2.0, 3.0, 4.0]).unwrap();
    for n in 1..=16usize {
        let v = p.vertex(n - 1);
        for m in 1..=4usize {
            let r = n % (1 << m);
            let lower = (1..=(1usize << (m - 1))).contains(&r);
            assert_eq!(v[m - 1] < 0.0, lower, "n={n} m={m}");
        }
    }
}

#[test]
fn shifting_box_and_nan() {
    // Ψ ∈ [0, 1]^2 with ν (Eqs. 28, 30): ψ = (1, 0) is vertex 2.
    let p = Polytope::unit(2).unwrap();
    let mut nu = [0.0; 4];
    assert!(p.weights(&[1.0, 0.0], &mut nu).unwrap().is_clean());
    assert_eq!(nu, [0.0, 1.0, 0.0, 0.0]);
    let f = p.weights(&[f64::NAN, 0.25], &mut nu).unwrap();
    assert_eq!(f.invalid, 1);
    assert!(nu.iter().all(|w| w.is_finite() && *w >= 0.0));
    assert!((nu.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    assert!(p.weights(&[0.5], &mut nu).is_err());
    assert!(p.weights(&[0.5, 0.5], &mut [0.0; 3]).is_err());
}
