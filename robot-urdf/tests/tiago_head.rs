//! The shipped TIAGo head against the paper's closed form, Eq. (2a–2d).
//!
//! With the geometry of Appendix A (pan about Z0; frame {2} at L along Z1,
//! rotated +π/2 about X1 so the tilt axis Z2 is −Y0 at the zero pose) the
//! dynamics give Eq. (2a) M, (2b) B and (2d) G exactly as printed. Eq. (2c) as
//! printed lacks a term: the consistent centrifugal coefficient is
//! `C21 = −½ ∂M11/∂q2 = −½ B11`, which differs from the print by
//! `−(Ixx2 − Iyy2) s2 c2`. The test asserts the consistent form and shows the
//! difference separately.

mod common;

use common::*;
use nalgebra::Vector3;
use rand::RngExt;
use robot_urdf::{
    coriolis_centrifugal, coriolis_matrix, crba, forward_kinematics, gravity, rnea, Data, Model,
};

const M2: f64 = 0.661;
const D2X: f64 = 0.047;
const D2Y: f64 = 0.055;
const IZZ1: f64 = 0.889e-3;
const IXX2: f64 = 4.620e-3;
const IYY2: f64 = 4.861e-3;
const IZZ2: f64 = 3.132e-3;
const G: f64 = 9.81;

fn tiago() -> Model {
    load(&manifest_path("../models/tiago_head.urdf"))
}

struct Closed {
    m11: f64,
    m22: f64,
    b11: f64,
    c21_consistent: f64,
    c21_printed: f64,
    g2: f64,
}

fn closed_form(q2: f64) -> Closed {
    let (s2, c2) = q2.sin_cos();
    let m11 = IZZ1 + M2 * (s2 * D2Y - c2 * D2X).powi(2) + IXX2 * s2 * s2 + IYY2 * c2 * c2;
    let m22 = IZZ2 + M2 * (D2X * D2X + D2Y * D2Y);
    let b11 =
        2.0 * M2 * (s2 * D2X + c2 * D2Y) * (s2 * D2Y - c2 * D2X) + 2.0 * (IXX2 - IYY2) * s2 * c2;
    let c21_printed = M2 * (c2 * D2X - s2 * D2Y) * (s2 * D2X + c2 * D2Y);
    Closed {
        m11,
        m22,
        b11,
        c21_consistent: -0.5 * b11,
        c21_printed,
        g2: M2 * (c2 * D2X - s2 * D2Y) * G,
    }
}

#[test]
fn zero_pose_frames_follow_appendix_a() {
    let model = tiago();
    assert_eq!(model.nv(), 2);
    assert_eq!(model.joint_names(), ["head_1_joint", "head_2_joint"]);
    let mut data = Data::new(&model);
    let poses = forward_kinematics(&model, &mut data, &[0.0, 0.0]).unwrap();
    let r1 = poses[1].rotation.matrix();
    let r2 = poses[2].rotation.matrix();
    let x0 = Vector3::x();
    let z0 = Vector3::z();
    // X1 and X2 aligned with X0; Y2 and Z1 aligned with Z0; tilt axis Z2 = -Y0.
    assert!((r1 * Vector3::x() - x0).norm() < 1e-15);
    assert!((r2 * Vector3::x() - x0).norm() < 1e-15);
    assert!((r1 * Vector3::z() - z0).norm() < 1e-15);
    assert!((r2 * Vector3::y() - z0).norm() < 1e-15);
    assert!((r2 * Vector3::z() + Vector3::y()).norm() < 1e-15);
    // Frame {2} at L = 0.098 m along Z1.
    assert!((poses[2].translation.vector - Vector3::new(0.0, 0.0, 0.098)).norm() < 1e-15);
    // CoG of link 2 in frame {2} and the masses of Table 1.
    let b2 = model.body_index("head_2_link").unwrap();
    assert_eq!(b2, 2);
    assert!((model.body_com(b2).unwrap() - Vector3::new(D2X, D2Y, 0.0)).norm() < 1e-15);
    assert_eq!(model.body_mass(1).unwrap(), 0.622);
    assert_eq!(model.body_mass(2).unwrap(), M2);
    // Table 2 limits.
    let l = model.joint_limits();
    assert!((l[0].lower.to_degrees() + 75.0).abs() < 1e-12);
    assert!((l[0].upper.to_degrees() - 75.0).abs() < 1e-12);
    assert!((l[1].lower.to_degrees() + 60.0).abs() < 1e-12);
    assert!((l[1].upper.to_degrees() - 45.0).abs() < 1e-12);
    for li in l {
        assert_eq!(li.velocity, 3.0);
        assert_eq!(li.effort, 6.0);
    }
}

#[test]
fn dynamics_match_eq2_closed_form() {
    let model = tiago();
    let mut data = Data::new(&model);
    let mut r = rng(2);
    let mut max_print_gap: f64 = 0.0;
    for _ in 0..500 {
        let q = [r.random_range(-3.2..3.2), r.random_range(-3.2..3.2)];
        let cf = closed_form(q[1]);
        let (s2, c2) = q[1].sin_cos();

        let m = crba(&model, &mut data, &q).unwrap().clone();
        assert!((m[(0, 0)] - cf.m11).abs() < 1e-12, "M11");
        assert!((m[(1, 1)] - cf.m22).abs() < 1e-12, "M22");
        assert!(m[(0, 1)].abs() < 1e-12 && m[(1, 0)].abs() < 1e-12, "M12");

        let g = gravity(&model, &mut data, &q).unwrap().clone();
        assert!(g[0].abs() < 1e-12, "G1");
        assert!((g[1] - cf.g2).abs() < 1e-12, "G2");

        let (b, c) = coriolis_centrifugal(&model, &mut data, &q).unwrap();
        assert_eq!((b.nrows(), b.ncols()), (2, 1));
        assert!((b[(0, 0)] - cf.b11).abs() < 1e-12, "B11");
        assert!(b[(1, 0)].abs() < 1e-12, "B21");
        assert!(c[(0, 0)].abs() < 1e-12 && c[(0, 1)].abs() < 1e-12 && c[(1, 1)].abs() < 1e-12);
        // The consistent C21 (= −½ ∂M11/∂q2 = −½ B11) ...
        assert!((c[(1, 0)] - cf.c21_consistent).abs() < 1e-12, "C21");
        // ... differs from the printed Eq. (2c) by exactly −(Ixx2 − Iyy2) s2 c2.
        let gap = c[(1, 0)] - cf.c21_printed;
        assert!(
            (gap + (IXX2 - IYY2) * s2 * c2).abs() < 1e-12,
            "printed C21 gap"
        );
        max_print_gap = max_print_gap.max(gap.abs());

        // ∂M11/∂q2 by finite differences equals B11 (the Christoffel reading).
        let h = 1e-6;
        let mp = crba(&model, &mut data, &[q[0], q[1] + h]).unwrap()[(0, 0)];
        let mm = crba(&model, &mut data, &[q[0], q[1] - h]).unwrap()[(0, 0)];
        assert!(((mp - mm) / (2.0 * h) - cf.b11).abs() < 1e-9);

        // Full Eq. (1) against the RNEA.
        let qd = [r.random_range(-3.0..3.0), r.random_range(-3.0..3.0)];
        let qdd = [r.random_range(-10.0..10.0), r.random_range(-10.0..10.0)];
        let tau = rnea(&model, &mut data, &q, &qd, &qdd).unwrap().clone();
        let t1 = cf.m11 * qdd[0] + cf.b11 * qd[0] * qd[1];
        let t2 = cf.m22 * qdd[1] + cf.c21_consistent * qd[0] * qd[0] + cf.g2;
        assert!((tau[0] - t1).abs() < 1e-12 && (tau[1] - t2).abs() < 1e-12);
        // And the Coriolis matrix reproduces the velocity terms.
        let cm = coriolis_matrix(&model, &mut data, &q, &qd).unwrap();
        let cq = cm * nalgebra::Vector2::new(qd[0], qd[1]);
        assert!((cq[0] - cf.b11 * qd[0] * qd[1]).abs() < 1e-12);
        assert!((cq[1] - cf.c21_consistent * qd[0] * qd[0]).abs() < 1e-12);
    }
    // The printed term is really missing something (not a rounding artefact).
    assert!(max_print_gap > 1e-4, "gap {max_print_gap}");
}

#[test]
fn paper_identity_b11_equals_minus_two_c21() {
    // Sec. 2.3 uses B11 = −2 C21 to define Φ; it holds with the consistent C21.
    let model = tiago();
    let mut data = Data::new(&model);
    for k in 0..50 {
        let q2 = -1.2 + 0.05 * k as f64;
        let (b, c) = coriolis_centrifugal(&model, &mut data, &[0.3, q2]).unwrap();
        assert!((b[(0, 0)] + 2.0 * c[(1, 0)]).abs() < 1e-15);
    }
}
