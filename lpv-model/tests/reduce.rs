//! `[scheduling] reduce`: the reduced automatic embedding of the 3-DoF arm
//! against independent oracles — the exact continuous model computed here
//! from robot-urdf (`A_vv = −M⁻¹C(q, q̇)`, `B_v = M⁻¹`) and robot-urdf's
//! forward dynamics at fresh random states.

mod common;

use lpv_model::{Design, LpvModel};
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::Path;

fn arm3_with(reduce: &str) -> Design {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm3_auto.toml");
    let text = std::fs::read_to_string(&p)
        .expect("arm3_auto.toml")
        .replace(
            "max_vertices = 64",
            &format!("max_vertices = 64\nreduce = {reduce}"),
        );
    Design::from_toml_str(&text, &p).unwrap_or_else(|e| panic!("{e}"))
}

/// The exact continuous `A(x)`, `B(x)` from robot-urdf directly.
fn exact_ab(
    model: &robot_urdf::Model,
    data: &mut robot_urdf::Data,
    x: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.nv();
    let (qd, q) = x.split_at(n);
    let minv = robot_urdf::crba(model, data, q)
        .expect("crba")
        .clone()
        .try_inverse()
        .expect("M invertible");
    let c = robot_urdf::coriolis_matrix(model, data, q, qd)
        .expect("coriolis")
        .clone();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, 0), (n, n)).copy_from(&(-&minv * c));
    a.view_mut((n, 0), (n, n)).fill_with_identity();
    let mut b = DMatrix::zeros(2 * n, n);
    b.view_mut((0, 0), (n, n)).copy_from(&minv);
    (a, b)
}

struct Fresh {
    a_rel_max: f64,
    a_rel_rms: f64,
    b_rel_max: f64,
    b_rel_rms: f64,
    qdd_rel_rms: f64,
    rho_in_bounds: bool,
    /// Max of ρ(I − M_red M⁻¹), M⁻¹ from robot-urdf's CRBA.
    do_loop_max: f64,
}

/// Spectral radius of a square matrix.
fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max)
}

/// The reduction error measured here, at `count` fresh states and torques.
fn fresh_errors(d: &Design, lpv: &LpvModel, count: usize, seed: u64) -> Fresh {
    let robot = &d.robot.model;
    let n = robot.nv();
    let mut data = robot_urdf::Data::new(robot);
    let mut sched = lpv.scheduler();
    let mut rho = vec![0.0; lpv.params.len()];
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut f = Fresh {
        a_rel_max: 0.0,
        a_rel_rms: 0.0,
        b_rel_max: 0.0,
        b_rel_rms: 0.0,
        qdd_rel_rms: 0.0,
        rho_in_bounds: true,
        do_loop_max: 0.0,
    };
    for _ in 0..count {
        let x: Vec<f64> = (0..2 * n)
            .map(|i| rng.random_range(lpv.state_min[i]..lpv.state_max[i]))
            .collect();
        let u: Vec<f64> = lpv
            .tau_max
            .iter()
            .map(|t| rng.random_range(-t..*t))
            .collect();
        sched.scheduling_state(&x, &mut rho).expect("scheduling");
        for (p, v) in lpv.params.iter().zip(&rho) {
            f.rho_in_bounds &= *v >= p.min - 1e-9 * p.min.abs().max(1.0)
                && *v <= p.max + 1e-9 * p.max.abs().max(1.0);
        }
        let (ar, br) = lpv.continuous_at(&rho).expect("continuous_at");
        let (a, b) = exact_ab(robot, &mut data, &x);
        let ea = (&ar - &a).norm() / a.norm();
        let eb = (&br - &b).norm() / b.norm();
        f.a_rel_max = f.a_rel_max.max(ea);
        f.b_rel_max = f.b_rel_max.max(eb);
        f.a_rel_rms += ea * ea;
        f.b_rel_rms += eb * eb;
        // M_red M⁻¹ = (M_red⁻¹)⁻¹ M⁻¹, the velocity blocks of B.
        let bv_red = br.view((0, 0), (n, n)).into_owned();
        let bv = b.view((0, 0), (n, n)).into_owned();
        let x_red = bv_red.lu().solve(&bv).expect("M_red⁻¹ invertible");
        let loop_m = DMatrix::<f64>::identity(n, n) - x_red;
        f.do_loop_max = f.do_loop_max.max(spectral_radius(&loop_m));
        let (qd, q) = x.split_at(n);
        let qdd = robot_urdf::forward_dynamics(robot, &mut data, q, qd, &u, None)
            .expect("fd")
            .clone();
        let xv = DVector::from_column_slice(&x);
        let uv = DVector::from_column_slice(&u);
        let dq = ((&ar - &a) * &xv + (&br - &b) * &uv).rows(0, n).norm();
        f.qdd_rel_rms += (dq / qdd.norm()).powi(2);
    }
    let k = count as f64;
    f.a_rel_rms = (f.a_rel_rms / k).sqrt();
    f.b_rel_rms = (f.b_rel_rms / k).sqrt();
    f.qdd_rel_rms = (f.qdd_rel_rms / k).sqrt();
    f
}

#[test]
fn keeping_every_parameter_reproduces_the_exact_embedding() {
    for method in ["rank", "pca"] {
        let d = arm3_with(&format!("{{ keep = 13, method = \"{method}\" }}"));
        let lpv = common::build(&d);
        let red = lpv.report.reduction.as_ref().expect("reduction report");
        assert_eq!(red.full_params, 13, "{method}");
        assert_eq!(lpv.params.len(), 13, "{method}");
        // Against robot-urdf's forward dynamics (the exactness report) …
        assert!(
            lpv.exactness.embedding_max_abs < 1e-8,
            "{method}: {:?}",
            lpv.exactness
        );
        assert!(red.qdd_rel_max < 1e-10, "{method}: {red:?}");
        // An exact M⁻¹: the disturbance observer's loop factor vanishes.
        // (M⁻¹ need not be positive definite at every vertex: the box over
        // its entries as independent parameters has corners no
        // configuration reaches.)
        assert!(red.do_loop_max < 1e-8, "{method}: {}", red.do_loop_max);
        // … and against the exact A(x), B(x) computed here.
        let f = fresh_errors(&d, &lpv, 200, 99);
        assert!(f.a_rel_max < 1e-10 && f.b_rel_max < 1e-10, "{method}");
        assert!(f.rho_in_bounds, "{method}");
        if method == "rank" {
            // The same parameters as the unreduced embedding.
            for (i, p) in lpv.params.iter().enumerate() {
                assert_eq!(p.name, format!("phi{}", i + 1));
            }
        }
    }
}

#[test]
fn the_reported_error_holds_on_fresh_samples() {
    for (spec, kept) in [
        ("{ keep = 3, method = \"rank\" }", 3),
        (
            "{ keep = 4, method = \"rank\", samples = 2000, seed = 5 }",
            4,
        ),
        ("{ keep = 2, method = \"pca\" }", 2),
        ("{ keep = 3, method = \"pca\" }", 3),
    ] {
        let d = arm3_with(spec);
        let lpv = common::build(&d);
        assert_eq!(lpv.report.n_params, kept, "{spec}");
        assert_eq!(lpv.report.n_vertices, 1 << kept, "{spec}");
        assert!(lpv.report.non_affine_entries.is_empty(), "{spec}");
        let red = lpv.report.reduction.clone().expect("reduction report");
        // A real reduction has a real, positive error.
        assert!(
            red.a_rel_max > 0.0 && red.qdd_rel_rms > 0.0,
            "{spec}: {red:?}"
        );
        assert!(red.qdd_rel_rms <= red.qdd_rel_max, "{spec}");
        assert!(red.energy_kept > 0.0 && red.energy_kept <= 1.0 + 1e-12);
        let f = fresh_errors(&d, &lpv, 1000, 4242);
        // The maxima (sampled, then refined by compass search) bound the
        // error at states never seen by the reduction.
        assert!(
            f.a_rel_max <= red.a_rel_max * (1.0 + 1e-6) + 1e-12,
            "{spec}: fresh {} > reported {}",
            f.a_rel_max,
            red.a_rel_max
        );
        assert!(
            f.b_rel_max <= red.b_rel_max * (1.0 + 1e-6) + 1e-12,
            "{spec}: fresh {} > reported {}",
            f.b_rel_max,
            red.b_rel_max
        );
        // The RMS values are estimates of the same quantity.
        for (what, fresh, rep) in [
            ("A", f.a_rel_rms, red.a_rel_rms),
            ("B", f.b_rel_rms, red.b_rel_rms),
            ("qdd", f.qdd_rel_rms, red.qdd_rel_rms),
        ] {
            // (B is exact to rounding when every M⁻¹ entry is kept.)
            let exact = rep < 1e-12 && fresh < 1e-12;
            assert!(
                exact || (fresh > 0.6 * rep && fresh < 1.6 * rep),
                "{spec}: {what} RMS fresh {fresh:e} vs reported {rep:e}"
            );
        }
        // The disturbance observer's loop factor, recomputed here from the
        // CRBA: the reported (sampled) max is of the same size.
        // (Zero to rounding when the reduction keeps every M⁻¹ entry.)
        let exact = red.do_loop_max < 1e-9 && f.do_loop_max < 1e-9;
        assert!(
            exact
                || (f.do_loop_max < 1.5 * red.do_loop_max && f.do_loop_max > 0.5 * red.do_loop_max),
            "{spec}: loop factor fresh {} vs reported {}",
            f.do_loop_max,
            red.do_loop_max
        );
        // The bounds of the kept parameters contain every sampled value.
        assert!(f.rho_in_bounds, "{spec}");
        // The exactness report (vs the forward dynamics) sees the same error.
        assert!(lpv.exactness.embedding_max_abs > 0.0);
        assert!(lpv.exactness.embedding_max_abs <= 2.0 * red.qdd_abs_max + 1e-9);
    }
}

#[test]
fn rank_keeps_the_most_influential_and_freezes_the_rest_at_mid_range() {
    let d = arm3_with("{ keep = 4 }");
    let lpv = common::build(&d);
    let red = lpv.report.reduction.as_ref().expect("reduction");
    assert_eq!(red.method, "rank");
    let kept: Vec<&lpv_model::ParamScore> = red.scores.iter().filter(|s| s.kept).collect();
    assert_eq!(kept.len(), 4);
    let min_kept = kept
        .iter()
        .map(|s| s.influence)
        .fold(f64::INFINITY, f64::min);
    for s in red.scores.iter().filter(|s| !s.kept) {
        assert!(s.influence <= min_kept, "{s:?}");
        assert!((s.nominal - 0.5 * (s.min + s.max)).abs() <= 1e-12 * s.max.abs().max(1.0));
    }
    // The kept parameters are the unreduced ones (names and expressions).
    for (p, s) in lpv.params.iter().zip(&kept) {
        assert_eq!(p.name, s.name);
        assert_eq!(p.expr, s.expr);
    }
}

#[test]
fn reduce_keys_are_checked() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/arm3_auto.toml");
    let base = std::fs::read_to_string(&p).expect("arm3_auto.toml");
    for (reduce, key) in [
        ("{ keep = 0 }", "scheduling.reduce.keep"),
        ("{ keep = 3, method = \"svd\" }", "scheduling.reduce"),
        ("{ keep = 3, kept = 2 }", "scheduling.reduce"),
        ("{ keep = 3, samples = 4 }", "scheduling.reduce.samples"),
    ] {
        let text = base.replace(
            "max_vertices = 64",
            &format!("max_vertices = 64\nreduce = {reduce}"),
        );
        let e = Design::from_toml_str(&text, &p)
            .expect_err(reduce)
            .to_string();
        assert!(
            e.contains(key) && e.contains("arm3_auto.toml"),
            "{reduce}: {e}"
        );
    }
    // User mode: reduction is not allowed.
    let head = common::head_text().replace(
        "max_vertices = 64",
        "max_vertices = 64\nreduce = { keep = 1 }",
    );
    let e = common::head_variant(&head)
        .expect_err("user mode")
        .to_string();
    assert!(e.contains("scheduling.reduce") && e.contains("auto"), "{e}");
}

/// The 6-DoF arm's design with its working box widened and 2 principal
/// components: a polytope corner extrapolates to an M⁻¹ that is not
/// positive definite, and the model says so.
#[test]
fn a_vertex_where_a_torque_acts_backwards_is_reported() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/arm6.toml");
    let text = std::fs::read_to_string(&p).expect("designs/arm6.toml");
    let mut out = String::new();
    for line in text.lines() {
        let l = if line.starts_with("q_min = ") {
            "q_min = [\"-180 deg\", \"-45 deg\", \"-60 deg\", \"-90 deg\", \"-90 deg\", \"-180 deg\"]"
                .to_string()
        } else if line.starts_with("q_max = ") {
            "q_max = [\"180 deg\", \"45 deg\", \"60 deg\", \"90 deg\", \"90 deg\", \"180 deg\"]"
                .to_string()
        } else if line.starts_with("reduce = ") {
            "reduce = { keep = 2, method = \"pca\", samples = 4000, seed = 2 }".to_string()
        } else {
            line.to_string()
        };
        out.push_str(&l);
        out.push('\n');
    }
    let d = Design::from_toml_str(&out, &p).unwrap_or_else(|e| panic!("{e}"));
    let lpv = common::build(&d);
    let n = lpv.n_joints;
    // Recomputed here from the vertex matrices.
    let min_eig = lpv
        .bc
        .iter()
        .map(|b| {
            let v = b.view((0, 0), (n, n)).into_owned();
            ((&v + v.transpose()) * 0.5).symmetric_eigenvalues().min()
        })
        .fold(f64::INFINITY, f64::min);
    assert!(min_eig < 0.0, "{min_eig}");
    let rep = lpv.report.vertex_input_min_eig;
    assert!(
        (rep - min_eig).abs() <= 1e-9 * min_eig.abs(),
        "{rep} vs {min_eig}"
    );
    assert!(
        lpv.report
            .warnings
            .iter()
            .any(|w| w.contains("not positive definite")),
        "{:?}",
        lpv.report.warnings
    );
    // The observer's compensation loop diverges somewhere, and is warned.
    let red = lpv.report.reduction.as_ref().expect("reduction");
    assert!(red.do_loop_max > 1.0, "{}", red.do_loop_max);
    assert!(
        lpv.report
            .warnings
            .iter()
            .any(|w| w.contains("compensation loop diverges")),
        "{:?}",
        lpv.report.warnings
    );
}
