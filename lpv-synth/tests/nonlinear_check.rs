//! The a-posteriori nonlinear check (`lpv_synth::check`) against
//! independent oracles, on the inertia-normalised model of the 3-DoF arm
//! with the closed-form reference gains (no LMI solve, so the test is fast):
//!
//! - without gravity, at an equilibrium the linearised one-period map of
//!   the URDF loop *is* the linear closed loop of the double integrators
//!   with the RUIO, the disturbance observer and the state feedback, built
//!   here from the gain set's matrices alone: the spectral radii agree;
//! - a deliberately destabilising gain (the feedback's sign flipped) is
//!   flagged: spectral radius > 1, `ok = false`, the failing states listed;
//! - the runtime's torque map is the URDF's inverse dynamics: at an exact
//!   estimate `τ = M(q) v + G(q) + n(q, q̇)`, checked against robot-urdf's
//!   RNEA.

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::{to_dmatrix, GainSet};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel};
use lpv_synth::check::{nonlinear_check, CheckOptions};
use lpv_synth::linalg::spectral_radius;
use nalgebra::DMatrix;
use std::path::Path;

fn design(gravity: &str) -> (Design, LpvModel) {
    let text = format!(
        r#"
[robot]
urdf = "../models/arm3.urdf"
gravity = {gravity}
[model]
ts = "10 ms"
q_min = ["-170 deg", "-45 deg", "-60 deg"]
q_max = ["170 deg", "45 deg", "60 deg"]
qd_max = "2 rad/s"
measured = ["qd1", "qd2", "qd3", "q1", "q2", "q3"]
regulated = ["q1", "q2", "q3"]
input = "inertia_normalised"
[scheduling]
mode = "auto"
[observer]
sigma_p = "1e-4 rad"
sigma_v = "3e-4 rad/s"
process_noise_qd = "3e-4 rad/s"
process_noise_q = "1e-4 rad"
polya_r = 2
formulation = "per_vertex"
speed_factor = 10
[controller]
delta_q = [0.33, 0.33, 0.33, 0.01, 0.01, 0.01]
delta_r = [0.9, 0.9, 0.9]
settling_time = ["0.1 s", "2 s"]
kappa = "2 %"
overlap_p = -1.3
polya_r = 2
shifting = false
"#
    );
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/check-test.toml");
    let d = Design::from_toml_str(&text, &file).unwrap_or_else(|e| panic!("{e}"));
    let m = LpvModel::from_design(&d).unwrap_or_else(|e| panic!("{e}"));
    (d, m)
}

/// The reference gains with one region: the shifting vertex of every ψ at
/// 1 (nothing to compensate), as a non-shifting gain set.
fn gains(d: &Design, m: &LpvModel) -> GainSet {
    let mut g =
        reference_gains(d, m, &ReferenceOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let c = &mut g.controller;
    for v in 0..c.k.len() {
        let (k, s) = (c.k[v].pop().unwrap(), c.s[v].pop().unwrap());
        c.k[v] = vec![k];
        c.s[v] = vec![s];
    }
    c.regions = vec![*c.regions.last().unwrap()];
    c.shifting.names.clear();
    c.shifting.min.clear();
    c.shifting.max.clear();
    g
}

fn mat(rows: &lpv_runtime::gains::Rows) -> DMatrix<f64> {
    to_dmatrix(rows).expect("rectangular")
}

/// The linear closed loop of the normalised scheme in
/// `ξ = [x, z, x̂(k−1), v(k−1)]`, from the gain set's matrices:
/// `x̂ = z − E C x`, `ŵ = B⁺ (x̂ − A x̂(k−1) − B v(k−1))`, `u_c = −K x̂`,
/// `v = u_c − ŵ`, `x⁺ = A x + B v`, `z⁺ = N z + G (v + ŵ) + L C x`.
fn linear_loop(g: &GainSet) -> DMatrix<f64> {
    let (a, b, c) = (mat(&g.plant.a[0]), mat(&g.plant.b[0]), mat(&g.plant.c));
    let (e, nn, gg, l) = (
        mat(&g.observer.e[0]),
        mat(&g.observer.n[0]),
        mat(&g.observer.g[0]),
        mat(&g.observer.l[0]),
    );
    let k = mat(&g.controller.k[0][0]);
    let (nx, nu) = (a.nrows(), b.ncols());
    let bp = (b.transpose() * &b).try_inverse().unwrap() * b.transpose();
    let dim = 3 * nx + nu;
    // Row blocks as linear maps of ξ.
    let mut xh = DMatrix::zeros(nx, dim); // x̂
    xh.view_mut((0, 0), (nx, nx)).copy_from(&(-&e * &c));
    xh.view_mut((0, nx), (nx, nx))
        .copy_from(&DMatrix::identity(nx, nx));
    let mut r = xh.clone(); // x̂ − A x̂(k−1) − B v(k−1)
    r.view_mut((0, 2 * nx), (nx, nx)).copy_from(&(-&a));
    r.view_mut((0, 3 * nx), (nx, nu)).copy_from(&(-&b));
    let w = &bp * &r;
    let uc = -&k * &xh;
    let v = &uc - &w;
    let mut f = DMatrix::zeros(dim, dim);
    let mut xplus = &b * &v;
    xplus.view_mut((0, 0), (nx, nx)).add_assign(&a);
    let mut zplus = &gg * &uc;
    zplus.view_mut((0, nx), (nx, nx)).add_assign(&nn);
    zplus.view_mut((0, 0), (nx, nx)).add_assign(&(&l * &c));
    f.view_mut((0, 0), (nx, dim)).copy_from(&xplus);
    f.view_mut((nx, 0), (nx, dim)).copy_from(&zplus);
    f.view_mut((2 * nx, 0), (nx, dim)).copy_from(&xh);
    f.view_mut((3 * nx, 0), (nu, dim)).copy_from(&v);
    f
}

trait AddAssign {
    fn add_assign(&mut self, m: &DMatrix<f64>);
}
impl AddAssign for nalgebra::DMatrixViewMut<'_, f64> {
    fn add_assign(&mut self, m: &DMatrix<f64>) {
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                self[(i, j)] += m[(i, j)];
            }
        }
    }
}

#[test]
fn without_gravity_the_equilibria_are_the_linear_closed_loop() {
    let (d, m) = design("[0, 0, 0]");
    let g = gains(&d, &m);
    let rho_lin = spectral_radius(&linear_loop(&g));
    assert!(rho_lin < 1.0, "{rho_lin}");
    let opts = CheckOptions {
        equilibria: 4,
        moving: 0,
        ..CheckOptions::default()
    };
    let nc = nonlinear_check(&d, &m, &g, ControlLaw::Shifting, &opts).unwrap();
    assert!(nc.ok, "{nc:?}");
    assert_eq!(nc.samples, 4);
    // Every equilibrium: the same linear loop (M(q) changes, the loop in v
    // does not), up to the central differences' error.
    assert!(
        (nc.max_spectral_radius_equilibria - rho_lin).abs() < 1e-5,
        "check {} vs linear {rho_lin}",
        nc.max_spectral_radius_equilibria
    );
}

#[test]
fn a_destabilising_gain_is_flagged() {
    let (d, m) = design("[0, 0, \"-9.81 m/s^2\"]");
    let mut g = gains(&d, &m);
    let good = nonlinear_check(&d, &m, &g, ControlLaw::Shifting, &CheckOptions::default()).unwrap();
    assert!(good.ok, "{good:?}");
    assert!(good.max_spectral_radius_equilibria < 1.0);
    // Positive feedback.
    for row in &mut g.controller.k[0][0] {
        for v in row.iter_mut() {
            *v = -*v;
        }
    }
    let bad = nonlinear_check(&d, &m, &g, ControlLaw::Shifting, &CheckOptions::default()).unwrap();
    assert!(!bad.ok);
    assert!(bad.max_spectral_radius_equilibria > 1.0, "{bad:?}");
    assert!(bad.n_failures > 0 && !bad.failures.is_empty());
    assert!(bad.worst.spectral_radius >= 1.0);
}

#[test]
fn the_torque_map_is_the_urdf_inverse_dynamics() {
    let (d, m) = design("[0, 0, \"-9.81 m/s^2\"]");
    let g = gains(&d, &m);
    let rm = RuntimeModel::from_lpv(&g, &m, ControlLaw::Shifting).unwrap();
    let mut rd = RuntimeData::new(&rm);
    let robot = &d.robot.model;
    let mut data = robot_urdf::Data::new(robot);
    let (q, qd) = ([0.4, -0.3, 0.5], [0.7, -0.2, 0.9]);
    let x: Vec<f64> = qd.iter().chain(&q).copied().collect();
    runtime::reset(&rm, &mut rd, &x);
    // A feedback acceleration, no disturbance estimate.
    let v = [1.5, -2.0, 3.0];
    rd.u_c.copy_from_slice(&v);
    runtime::compensate_and_saturate(&rm, &mut rd);
    let tau = robot_urdf::rnea(robot, &mut data, &q, &qd, &v).unwrap();
    for i in 0..3 {
        assert!(
            (rd.tau[i] - tau[i]).abs() < 1e-9 * (1.0 + tau[i].abs()),
            "joint {i}: runtime {} vs RNEA {}",
            rd.tau[i],
            tau[i]
        );
    }
    // The model input the disturbance observer sees is v back.
    for (i, vi) in v.iter().enumerate() {
        assert!((rd.u_model[i] - vi).abs() < 1e-9, "{:?}", rd.u_model);
    }
}
