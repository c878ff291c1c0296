//! Automatic scheduling of a 3-DoF arm: exact continuous embedding.

mod common;

use common::*;

#[test]
fn arm3_auto_embedding_is_exact() {
    let d = arm3_design();
    assert_eq!(d.n_joints(), 3);
    let lpv = build(&d);
    let r = &lpv.report;
    assert_eq!(r.n_params, lpv.params.len());
    assert_eq!(r.n_vertices, 1 << r.n_params);
    assert!(
        r.non_affine_entries.is_empty(),
        "{:?}",
        r.non_affine_entries
    );
    // Far more than 64 vertices: the report warns (without printing).
    assert!(r.n_vertices > 64);
    assert!(
        r.warnings.iter().any(|w| w.contains("vertices")),
        "{:?}",
        r.warnings
    );
    let e = &lpv.exactness;
    assert!(e.embedding_max_abs < 1e-10, "{e:?}");
    assert!(e.continuous_max_abs < 1e-10, "{e:?}");
    assert!(e.continuous_max_rel < 1e-12, "{e:?}");
    // Vertex systems are finite and the ZOH is consistent with Ts.
    for (a, ac) in lpv.a.iter().zip(&lpv.ac) {
        assert!(a.iter().all(|v| v.is_finite()));
        let approx = lpv_model::DMatrix::identity(6, 6) + ac * lpv.ts;
        assert!((a - approx).amax() < 1e-2);
    }
}
