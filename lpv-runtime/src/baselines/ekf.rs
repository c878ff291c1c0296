//! # The EKF variation (Sec. 6.2.2)
//!
//! An extended Kalman filter on the augmented state `ξ = [q̇; q; τ_F]` with the
//! constant-disturbance model `τ̇_F = 0` (Mohammadi et al., as the paper
//! assumes), the nonlinear dynamics of `robot-urdf`
//! `q̈ = M⁻¹(τ + τ_F − n(q, q̇))` (gravity included) integrated by RK4 over
//! `Ts` (two sub-steps) with `τ = u(k−1)` held, and the Jacobian of that
//! discrete map by forward finite differences (for a two-joint robot, the
//! head, the dynamics in closed form, [`robot_urdf::InnerLoopDynamics`]:
//! the same to rounding; any other size takes `robot_urdf::forward_dynamics`).
//! Measurement `y = [C 0] ξ`.
//! Tuning, from the same noise covariances as the RUIO:
//! `R = R_o` (the sensor variances), the `[q̇; q]` block of `Q` = `Q_o` (the
//! design's observer process noise), and for `τ_F` a random walk whose
//! per-step standard deviation is `ū_i · Ts / T_rise` with `T_rise = 1 s`:
//! the disturbance torque may sweep its whole admissible range ū in one
//! second, the fastest rise among the paper's forces (F.1's 1 s). This rule
//! is fixed before any comparison and not tuned; the design's
//! `[baselines.ekf] disturbance_noise` overrides it. Initial covariance:
//! `diag(q̇_max², σ_p², ū²)` (velocity unknown within its box, positions as
//! measured, disturbance unknown within the torque range). A bad
//! measurement skips the update (prediction only) and flags a fault.

#![allow(clippy::needless_range_loop)] // index loops over small dense arrays read like the maths

use crate::error::{Error, Result};
use crate::linalg::{all_finite, cholesky, cholesky_solve};
use lpv_linalg::ode::Rk4;
#[cfg(feature = "design")]
use lpv_model::Design;
use robot_urdf::{Data, InnerLoopDynamics, Model};

/// Tuning of the EKF variation (see the module docs for the defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct EkfTuning {
    /// Process noise variances of `[q̇; q]` per step.
    pub q_state: Vec<f64>,
    /// Process noise variance of the τ_F random walk per step, (N·m)².
    pub q_disturbance: Vec<f64>,
    /// Measurement noise variances (one per output).
    pub r: Vec<f64>,
    /// Initial covariance diagonal of `ξ = [q̇; q; τ_F]`.
    pub p0: Vec<f64>,
}

impl EkfTuning {
    /// The documented default tuning from the design (`Q_o`, `R_o`, ū, Ts, the
    /// velocity box), with the design's `[baselines.ekf]` overrides.
    #[cfg(feature = "design")]
    pub fn from_design(design: &Design) -> Result<EkfTuning> {
        let m = &design.model;
        let n = m.n_joints();
        let o = &design.observer;
        if o.q_o.len() != 2 * n {
            return Err(Error::Dimension {
                what: "observer Q_o diagonal".into(),
                expected: 2 * n,
                got: o.q_o.len(),
            });
        }
        let ekf = design.baselines.ekf.clone().unwrap_or_default();
        let mut q_state = o.q_o.clone();
        if let Some(v) = &ekf.process_noise_qd {
            for (i, s) in v.iter().enumerate().take(n) {
                q_state[i] = s * s;
            }
        }
        if let Some(v) = &ekf.process_noise_q {
            for (i, s) in v.iter().enumerate().take(n) {
                q_state[n + i] = s * s;
            }
        }
        const T_RISE: f64 = 1.0;
        let q_disturbance: Vec<f64> = match &ekf.disturbance_noise {
            Some(v) if v.len() == n => v.iter().map(|s| s * s).collect(),
            Some(v) => {
                return Err(Error::Dimension {
                    what: "[baselines.ekf] disturbance_noise".into(),
                    expected: n,
                    got: v.len(),
                })
            }
            None => m
                .tau_max
                .iter()
                .map(|u| (u * m.ts / T_RISE).powi(2))
                .collect(),
        };
        let mut p0 = Vec::with_capacity(3 * n);
        for i in 0..n {
            p0.push(m.qd_max[i].abs().max(m.qd_min[i].abs()).powi(2));
        }
        for _ in 0..n {
            p0.push(o.sigma_p * o.sigma_p);
        }
        for i in 0..n {
            let s = ekf
                .initial_disturbance_std
                .as_ref()
                .and_then(|v| v.get(i).copied())
                .unwrap_or(m.tau_max[i]);
            p0.push(s * s);
        }
        Ok(EkfTuning {
            q_state,
            q_disturbance,
            r: o.r_o.clone(),
            p0,
        })
    }
}

/// Constant data of the EKF.
#[derive(Debug, Clone)]
pub struct EkfModel {
    /// Joints N.
    pub n: usize,
    /// Augmented state size 3N.
    pub ns: usize,
    /// Outputs.
    pub ny: usize,
    /// Sampling time, s.
    pub ts: f64,
    /// RK4 sub-steps per Ts.
    pub substeps: usize,
    c: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
    p0: Vec<f64>,
    robot: Model,
    /// The closed form of a two-joint robot (the same dynamics to rounding,
    /// a fraction of the cost), else the general algorithms.
    dynamics: InnerLoopDynamics,
}

/// Workspace and state of the EKF. After construction nothing allocates.
#[derive(Debug, Clone)]
pub struct EkfData {
    robot: Data,
    /// Augmented estimate `ξ = [q̇; q; τ_F]`.
    pub xi: Vec<f64>,
    /// Covariance (row-major, ns × ns).
    pub p: Vec<f64>,
    f: Vec<f64>,
    tmp: Vec<f64>,
    k: Vec<f64>,
    s: Vec<f64>,
    pht: Vec<f64>,
    innov: Vec<f64>,
    x0: Vec<f64>,
    x1: Vec<f64>,
    rk4: Rk4,
    tau_buf: Vec<f64>,
    col: Vec<f64>,
}

impl EkfModel {
    /// An EKF for `robot` with output matrix `c` (row-major `ny × 2N`),
    /// sampling time `ts` and tuning `tuning`.
    pub fn new(
        robot: &Model,
        c: &[f64],
        ny: usize,
        ts: f64,
        tuning: &EkfTuning,
    ) -> Result<EkfModel> {
        let n = robot.nv();
        let ns = 3 * n;
        if c.len() != ny * 2 * n {
            return Err(Error::Dimension {
                what: "EKF output matrix C".into(),
                expected: ny * 2 * n,
                got: c.len(),
            });
        }
        if tuning.q_state.len() != 2 * n
            || tuning.q_disturbance.len() != n
            || tuning.r.len() != ny
            || tuning.p0.len() != ns
        {
            return Err(Error::Invalid {
                what: "EKF tuning".into(),
                message: "covariance diagonals do not match the state/output sizes".into(),
            });
        }
        let mut cx = vec![0.0; ny * ns];
        for i in 0..ny {
            for j in 0..2 * n {
                cx[i * ns + j] = c[i * 2 * n + j];
            }
        }
        let mut q = tuning.q_state.clone();
        q.extend_from_slice(&tuning.q_disturbance);
        Ok(EkfModel {
            n,
            ns,
            ny,
            ts,
            substeps: 2,
            c: cx,
            q,
            r: tuning.r.clone(),
            p0: tuning.p0.clone(),
            robot: robot.clone(),
            dynamics: InnerLoopDynamics::for_model(robot),
        })
    }
}

impl EkfData {
    /// A workspace for `model`, at ξ = 0 with the initial covariance.
    pub fn new(model: &EkfModel) -> EkfData {
        let (n, ns, ny) = (model.n, model.ns, model.ny);
        let mut d = EkfData {
            robot: Data::new(&model.robot),
            xi: vec![0.0; ns],
            p: vec![0.0; ns * ns],
            f: vec![0.0; ns * ns],
            tmp: vec![0.0; ns * ns],
            k: vec![0.0; ns * ny],
            s: vec![0.0; ny * ny],
            pht: vec![0.0; ns * ny],
            innov: vec![0.0; ny],
            x0: vec![0.0; ns],
            x1: vec![0.0; ns],
            rk4: Rk4::new(2 * n),
            tau_buf: vec![0.0; n],
            col: vec![0.0; ns],
        };
        ekf_reset(model, &mut d, &vec![0.0; 2 * n]);
        d
    }
}

/// Restarts the EKF at state estimate `x0 = [q̇; q]` with `τ̂_F = 0` and the
/// initial covariance.
pub fn ekf_reset(model: &EkfModel, data: &mut EkfData, x0: &[f64]) {
    let ns = model.ns;
    data.xi.fill(0.0);
    if x0.len() == 2 * model.n && all_finite(x0) {
        data.xi[..2 * model.n].copy_from_slice(x0);
    }
    data.p.fill(0.0);
    for i in 0..ns {
        data.p[i * ns + i] = model.p0[i];
    }
}

/// `ẋ = [q̈; q̇]` at `x = [q̇; q]` with total joint torque `tau` (by the
/// closed form of a two-joint robot, else by `robot_urdf`'s forward
/// dynamics).
fn deriv(model: &EkfModel, robot: &mut Data, x: &[f64], tau: &[f64], out: &mut [f64]) -> bool {
    let n = model.n;
    let (qd, q) = (&x[..n], &x[n..2 * n]);
    match model
        .dynamics
        .forward_dynamics(&model.robot, robot, q, qd, tau)
    {
        Ok(qdd) => out[..n].copy_from_slice(qdd.as_slice()),
        Err(_) => return false,
    }
    out[n..2 * n].copy_from_slice(qd);
    true
}

/// The discrete prediction map: `ξ⁺ = f(ξ, u)` (RK4 over Ts, τ_F constant).
fn predict_map(model: &EkfModel, d: &mut EkfData, xi_in_is_x0: bool, u: &[f64]) -> bool {
    let n = model.n;
    let src = if xi_in_is_x0 { &d.x0 } else { &d.xi };
    d.x1.copy_from_slice(src);
    for i in 0..n {
        d.tau_buf[i] = u[i] + d.x1[2 * n + i];
    }
    let h = model.ts / model.substeps as f64;
    for _ in 0..model.substeps {
        let EkfData {
            robot,
            rk4,
            x1,
            tau_buf,
            ..
        } = d;
        // deriv reads x[..2n] only: the state [q̇; q], τ_F held in tau_buf.
        let stepped = rk4.step(&mut x1[..2 * n], h, |xs, dx| {
            if deriv(model, robot, xs, tau_buf, dx) {
                Ok(())
            } else {
                Err(())
            }
        });
        if stepped.is_err() {
            return false;
        }
    }
    all_finite(&d.x1)
}

/// One EKF cycle at step k: predict from ξ(k−1|k−1) with the applied torque
/// `u_prev` = u(k−1), then update with `y(k)` (skipped, and `false`
/// returned, if `y` is not finite). Does not allocate. On a numerical
/// failure the estimate is held.
pub fn ekf_step(model: &EkfModel, data: &mut EkfData, y: &[f64], u_prev: &[f64]) -> bool {
    let (ns, ny) = (model.ns, model.ny);
    // Jacobian by forward differences around ξ.
    data.x0.copy_from_slice(&data.xi);
    if !predict_map(model, data, true, u_prev) {
        return false;
    }
    data.col.copy_from_slice(&data.x1);
    for j in 0..ns {
        let hstep = 1e-6 * data.xi[j].abs().max(1.0);
        data.x0.copy_from_slice(&data.xi);
        data.x0[j] += hstep;
        if !predict_map(model, data, true, u_prev) {
            return false;
        }
        for i in 0..ns {
            data.f[i * ns + j] = (data.x1[i] - data.col[i]) / hstep;
        }
    }
    data.xi.copy_from_slice(&data.col);
    // P = F P Fᵀ + Q
    crate::linalg::matmul(&mut data.tmp, &data.f, &data.p, ns, ns, ns);
    crate::linalg::matmul_bt(&mut data.p, &data.tmp, &data.f, ns, ns, ns);
    for i in 0..ns {
        data.p[i * ns + i] += model.q[i];
    }
    if y.len() != ny || !all_finite(y) {
        return false;
    }
    // S = C P Cᵀ + R, PCᵀ
    crate::linalg::matmul_bt(&mut data.pht, &data.p, &model.c, ns, ns, ny);
    crate::linalg::matmul(&mut data.s, &model.c, &data.pht, ny, ns, ny);
    for i in 0..ny {
        data.s[i * ny + i] += model.r[i];
    }
    if !cholesky(&mut data.s, ny) {
        return false;
    }
    // K = P Cᵀ S⁻¹ (row by row: S kᵢᵀ = (PCᵀ)ᵢᵀ)
    for i in 0..ns {
        let row = &mut data.k[i * ny..(i + 1) * ny];
        row.copy_from_slice(&data.pht[i * ny..(i + 1) * ny]);
        cholesky_solve(&data.s, ny, row);
    }
    // innovation
    for i in 0..ny {
        let mut s = y[i];
        for j in 0..ns {
            s -= model.c[i * ns + j] * data.xi[j];
        }
        data.innov[i] = s;
    }
    for i in 0..ns {
        let mut s = 0.0;
        for j in 0..ny {
            s += data.k[i * ny + j] * data.innov[j];
        }
        data.xi[i] += s;
    }
    // Joseph form: P = (I − K C) P (I − K C)ᵀ + K R Kᵀ
    for i in 0..ns {
        for j in 0..ns {
            let mut v = if i == j { 1.0 } else { 0.0 };
            for r in 0..ny {
                v -= data.k[i * ny + r] * model.c[r * ns + j];
            }
            data.f[i * ns + j] = v;
        }
    }
    crate::linalg::matmul(&mut data.tmp, &data.f, &data.p, ns, ns, ns);
    crate::linalg::matmul_bt(&mut data.p, &data.tmp, &data.f, ns, ns, ns);
    for i in 0..ns {
        for j in 0..ns {
            let mut v = 0.0;
            for r in 0..ny {
                v += data.k[i * ny + r] * model.r[r] * data.k[j * ny + r];
            }
            data.p[i * ns + j] += v;
        }
    }
    // symmetrise
    for i in 0..ns {
        for j in 0..i {
            let v = 0.5 * (data.p[i * ns + j] + data.p[j * ns + i]);
            data.p[i * ns + j] = v;
            data.p[j * ns + i] = v;
        }
    }
    true
}
