//! A *reference* gain set computed in closed form by Riccati iterations —
//! not the paper's LMI synthesis and not certified.
//!
//! It exists so that the runtime and the simulator can be exercised and
//! tested independently of the LMI synthesis (`lpv_synth`), and as a
//! transparent comparison point. Everything follows the gain-set schema of
//! [`crate::gains`]:
//!
//! - **Controller**: for every scheduling vertex `n` and shifting vertex `m`,
//!   the discrete LQR gain of `(A_n, B_n)` with `Q_c`, `R_c` and a prescribed
//!   degree of stability: the LQR of `(A_n/r_m, B_n/r_m)`, which puts every
//!   closed-loop eigenvalue of `A_n − B_n K` inside `|z| < r_m`, with
//!   `r_m = e^(−α_m Ts)` and `α_m` the slowest decay rate of the region of
//!   Eq. (31) that vertex `m` gets (the reading of `docs/paper-readings.md`, same
//!   vertex-to-region association as `synth::regions`): the vertex with all
//!   ψ = 1 (nothing to compensate) gets the fastest region, the vertex with all
//!   ψ = 0 (compensated torque at the limit) the slowest, i.e. the most
//!   compliant controller (Sec. 5.2). Only the slow edge of each disc is
//!   enforced. `S_{n,m}` by Eq. (23) with `K_{n,m}` (Remark 6).
//! - **Static controllers**: one per `[controller.static.*]` of the design
//!   (or `fast` = [0.5, 1] s and `slow` = [0.5, 20] s if none), the same
//!   construction with `α = −ln κ / T_max` of its settling range.
//! - **Observer**: an unknown-input observer in the RUIO structure (Eq. 16)
//!   per vertex, with *partial* decoupling:
//!   `E_n = −B_n ((C B_n)ᵀ C B_n + ε I)⁻¹ (C B_n)ᵀ`, `N_n = (I + E_n C) A_n − K_n C`
//!   with `K_n` the steady-state Kalman gain of the pair
//!   `((I + E_n C) A_n, C)` for the design's `Q_o`, `R_o`,
//!   `G_n = (I + E_n C) B_n` and `L_n = K_n − N_n E_n` (Eq. 20d). With `ε = 0`
//!   the decoupling is exact, `(I + E_n C) B_n = 0`, but then the invariant
//!   zero of the pan channel (the ZOH sampling zero near z = −1, see
//!   `docs/paper-readings.md`, "RUIO") is an unobservable mode of that pair: the
//!   error dynamics keep an eigenvalue at |z| ≈ 0.999, the noise random-walks
//!   in the q̇₁ estimate and the closed loop diverges (measured). So `ε` is
//!   chosen so that the weakest input direction of `C B_n` (singular value
//!   `σ_min`) is decoupled to the fraction `s` ([`ReferenceOptions::decoupling`],
//!   default ½): `ε = σ_min² (1 − s)/s`; the strong directions (the tilt,
//!   whose velocity is measured) stay decoupled to ~1e-5. The price is a bias
//!   of the q̇₁ estimate proportional to the pan torque of the unknown input
//!   (about 0.4 rad/s per N·m for the head); the disturbance observer, which
//!   differences consecutive estimates, is insensitive to a slowly varying
//!   bias. This is a stand-in for the LMI design, not the paper's observer.
//!
//! The controller `Disc`s record the enforced bound as the disc centred at 0
//! of radius `r` (`sigma = 0`, `rho = r`); the observer's records its largest
//! spectral radius the same way. The single certificate says `certified: false`.

use crate::error::{Error, Result};
use crate::gains::{
    from_dmatrix, Certificate, ControllerGains, Disc, GainSet, ObserverGains, PlantSpec,
    PolytopeSpec, Provenance, StaticControllerGains,
};
use lpv_model::{Design, LpvModel, Polytope};
use nalgebra::DMatrix;

/// Options of the reference gain set.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceOptions {
    /// Cap on the doublings of each Riccati solve (`lpv_linalg::riccati::dare`).
    pub max_iter: usize,
    /// Degree of unknown-input decoupling `s ∈ (0, 1]` of the observer in the
    /// weakest input direction (see the module docs; 1 = exact).
    pub decoupling: f64,
}

impl Default for ReferenceOptions {
    fn default() -> Self {
        ReferenceOptions {
            max_iter: 200,
            decoupling: 0.5,
        }
    }
}

/// Discrete LQR gain `K = (R + BᵀPB)⁻¹ BᵀPA` (`u = −K x`) of `(A, B)` with
/// weights `Q`, `R`, `P` the stabilising solution of the DARE
/// (`lpv_linalg::riccati::dare`, at most `opt.max_iter` doublings).
pub fn dlqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opt: &ReferenceOptions,
) -> Result<DMatrix<f64>> {
    let p =
        lpv_linalg::riccati::dare(a, b, q, r, opt.max_iter).ok_or_else(|| Error::Numerical {
            what: "LQR Riccati equation".into(),
            message: format!(
                "no stabilising solution in {} doublings (R singular or (A, B) not stabilisable)",
                opt.max_iter
            ),
        })?;
    let btp = b.transpose() * &p;
    (r + &btp * b)
        .cholesky()
        .map(|c| c.solve(&(&btp * a)))
        .ok_or_else(|| Error::Numerical {
            what: "LQR gain".into(),
            message: "R + BᵀPB is not positive definite".into(),
        })
}

/// LQR gain with a prescribed degree of stability: the LQR gain of
/// `(A/r, B/r)`, whose closed loop `A − B K` has every eigenvalue in `|z| < r`.
pub fn dlqr_degree(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r_w: &DMatrix<f64>,
    r: f64,
    opt: &ReferenceOptions,
) -> Result<DMatrix<f64>> {
    dlqr(&(a / r), &(b / r), q, r_w, opt)
}

/// Steady-state Kalman (predictor) gain `K = A P Cᵀ (C P Cᵀ + R)⁻¹` of the
/// pair `(A, C)` with process noise `Q` and measurement noise `R`.
pub fn kalman_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    opt: &ReferenceOptions,
) -> Result<DMatrix<f64>> {
    // Dual LQR: K = L(Aᵀ, Cᵀ)ᵀ.
    let l = dlqr(&a.transpose(), &c.transpose(), q, r, opt)?;
    Ok(l.transpose())
}

/// Feedforward scaling of Eq. (23): `S = [C_r (I + B K − A)⁻¹ B]⁻¹`.
pub fn feedforward(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    c_r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let m = DMatrix::<f64>::identity(n, n) + b * k - a;
    let inv = m.try_inverse().ok_or_else(|| Error::Numerical {
        what: "feedforward scaling (Eq. 23)".into(),
        message: "I + BK − A is singular".into(),
    })?;
    (c_r * inv * b)
        .try_inverse()
        .ok_or_else(|| Error::Numerical {
            what: "feedforward scaling (Eq. 23)".into(),
            message: "C_r (I + BK − A)⁻¹ B is singular".into(),
        })
}

use crate::eig::spectral_radius;

/// The reference gain set for `lpv` with the weights of `design`
/// (`Q_c`, `R_c`, `Q_o`, `R_o`) — see the module docs.
pub fn reference_gains(design: &Design, lpv: &LpvModel, opt: &ReferenceOptions) -> Result<GainSet> {
    let n = lpv.n_joints;
    let nx = 2 * n;
    let diag = |v: &[f64], what: &str, len: usize| -> Result<DMatrix<f64>> {
        if v.len() != len {
            return Err(Error::Dimension {
                what: what.into(),
                expected: len,
                got: v.len(),
            });
        }
        Ok(DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(
            v,
        )))
    };
    let qc = diag(&design.controller.q_c(), "Q_c diagonal", nx)?;
    let rc = diag(&design.controller.r_c(), "R_c diagonal", n)?;
    let qo = diag(&design.observer.q_o, "Q_o diagonal", nx)?;
    let ny = lpv.c.nrows();
    let ro = diag(&design.observer.r_o, "R_o diagonal", ny)?;
    let nv = lpv.a.len();
    let c = &lpv.c;
    let psi = Polytope::unit(n)?;
    let n_shift = psi.n_vertices();
    let ctl = &design.controller;
    let ts = lpv.ts;
    let rate = |t: f64| -ctl.kappa.ln() / t;
    let (tau_lo, tau_hi) = (rate(ctl.settling_time[1]), rate(ctl.settling_time[0]));
    let chi_lo = 0.5 * (tau_lo + tau_hi) + ctl.overlap_p;
    let mut k_all = Vec::with_capacity(nv);
    let mut s_all = Vec::with_capacity(nv);
    let mut regions = Vec::with_capacity(n_shift);
    for m in 0..n_shift {
        let lower = (0..n).filter(|&i| !Polytope::is_upper(m, i)).count();
        let s_m = lower as f64 / n as f64;
        regions.push((1.0 - s_m) * chi_lo + s_m * tau_lo);
    }
    for v in 0..nv {
        let (a, b) = (&lpv.a[v], &lpv.b[v]);
        let (mut kv, mut sv) = (Vec::new(), Vec::new());
        for &alpha in &regions {
            let k = dlqr_degree(a, b, &qc, &rc, (-alpha * ts).exp(), opt)?;
            sv.push(from_dmatrix(&feedforward(a, b, &k, &lpv.c_r)?));
            kv.push(from_dmatrix(&k));
        }
        k_all.push(kv);
        s_all.push(sv);
    }
    let mut statics = Vec::new();
    let specs: Vec<(String, f64)> = if ctl.statics.is_empty() {
        vec![("fast".into(), 1.0), ("slow".into(), ctl.settling_time[1])]
    } else {
        ctl.statics
            .iter()
            .map(|(k, v)| (k.clone(), v.settling_time[1]))
            .collect()
    };
    for (name, t_max) in specs {
        let r = (-rate(t_max) * ts).exp();
        let (mut ks, mut ss) = (Vec::new(), Vec::new());
        for v in 0..nv {
            let k = dlqr_degree(&lpv.a[v], &lpv.b[v], &qc, &rc, r, opt)?;
            ss.push(from_dmatrix(&feedforward(
                &lpv.a[v], &lpv.b[v], &k, &lpv.c_r,
            )?));
            ks.push(from_dmatrix(&k));
        }
        statics.push(StaticControllerGains {
            name,
            k: ks,
            s: ss,
            region: Disc { sigma: 0.0, rho: r },
            gamma: 0.0,
        });
    }
    // Observer.
    let (mut e_all, mut n_all, mut g_all, mut l_all) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let eye = DMatrix::<f64>::identity(nx, nx);
    let mut obs_rad = 0.0f64;
    for v in 0..nv {
        let (a, b) = (&lpv.a[v], &lpv.b[v]);
        let cb = c * b;
        let sv = cb.singular_values();
        let smin = sv.iter().fold(f64::INFINITY, |a, v| a.min(*v));
        let s = opt.decoupling.clamp(1e-6, 1.0);
        let eps = smin * smin * (1.0 - s) / s;
        let gram = cb.transpose() * &cb + DMatrix::<f64>::identity(cb.ncols(), cb.ncols()) * eps;
        let inv = gram.try_inverse().ok_or_else(|| Error::Numerical {
            what: format!("observer E at vertex {v}"),
            message: "(CB)ᵀCB is singular: the unknown input is not visible in y".into(),
        })?;
        let e = -(b * inv * cb.transpose());
        let proj = &eye + &e * c;
        let abar = &proj * a;
        let k = kalman_gain(&abar, c, &qo, &ro, opt).map_err(|err| Error::Numerical {
            what: format!("reference RUIO at vertex {v}"),
            message: format!("{err} (the pair ((I + E C) A, C) may not be detectable)"),
        })?;
        let nn = &abar - &k * c;
        obs_rad = obs_rad.max(spectral_radius(&nn));
        let g = &proj * b;
        let l = &k - &nn * &e;
        e_all.push(from_dmatrix(&e));
        n_all.push(from_dmatrix(&nn));
        g_all.push(from_dmatrix(&g));
        l_all.push(from_dmatrix(&l));
    }
    Ok(GainSet {
        provenance: Provenance {
            lpvkit_version: env!("CARGO_PKG_VERSION").to_string(),
            design_hash: String::new(),
            design_file: design.path.display().to_string(),
            seed: None,
        },
        // The reference gains are delay-free (n_u × n_x): the predictor.
        plant: PlantSpec::of_model(
            lpv,
            design.model.delay_periods,
            crate::gains::DelayCompensation::Predictor,
        ),
        observer: ObserverGains {
            formulation: "reference_kalman_uio".into(),
            e: e_all,
            n: n_all,
            g: g_all,
            l: l_all,
            gamma: 0.0,
            region: Disc {
                sigma: 0.0,
                rho: obs_rad,
            },
        },
        controller: ControllerGains {
            shifting: PolytopeSpec {
                names: (1..=n).map(|i| format!("psi{i}")).collect(),
                min: vec![0.0; n],
                max: vec![1.0; n],
            },
            k: k_all,
            s: s_all,
            feedforward: design.controller.feedforward,
            regions: regions
                .iter()
                .map(|&a| Disc {
                    sigma: 0.0,
                    rho: (-a * ts).exp(),
                })
                .collect(),
            gamma: 0.0,
        },
        static_controllers: statics,
        certificates: vec![Certificate {
            problem: "reference (Riccati, not LMI)".into(),
            worst_lmi: f64::NAN.max(0.0),
            worst_equality: 0.0,
            margins: Vec::new(),
            pole_checks: Vec::new(),
            certified: false,
        }],
        nonlinear_check: None,
        delay_margin: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spectral(m: &DMatrix<f64>) -> f64 {
        spectral_radius(m)
    }

    /// The LQR gain satisfies the optimality condition of the DARE
    /// (checked with an independent residual), and the prescribed degree of
    /// stability holds.
    #[test]
    fn dlqr_solves_the_riccati_equation() {
        let ts = 0.01;
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, ts, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[ts / 0.01, ts * ts / 0.02]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[0.1, 0.01]));
        let r = DMatrix::from_element(1, 1, 0.025);
        let opt = ReferenceOptions::default();
        let k = dlqr(&a, &b, &q, &r, &opt).unwrap();
        // P from the closed loop by the Lyapunov sum P = Σ (A−BK)ᵀᵏ (Q + KᵀRK) (A−BK)ᵏ.
        let acl = &a - &b * &k;
        let w = &q + k.transpose() * &r * &k;
        let mut p = DMatrix::zeros(2, 2);
        let mut term = w.clone();
        for _ in 0..200_000 {
            p += &term;
            term = acl.transpose() * &term * &acl;
            if term.amax() < 1e-18 {
                break;
            }
        }
        // Optimality: K = (R + BᵀPB)⁻¹ BᵀPA.
        let k2 = (&r + b.transpose() * &p * &b).try_inverse().unwrap() * b.transpose() * &p * &a;
        assert!((&k - &k2).amax() < 1e-8 * k.amax(), "{k} vs {k2}");
        assert!(spectral(&acl) < 1.0);
        let kd = dlqr_degree(&a, &b, &q, &r, 0.95, &opt).unwrap();
        assert!(spectral(&(&a - &b * &kd)) < 0.95);
    }

    /// Eq. (23): the feedforward makes the steady state track the reference.
    #[test]
    fn feedforward_gives_unit_dc_gain() {
        let a = DMatrix::from_row_slice(2, 2, &[0.99, 0.0, 0.01, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.5, 0.0025]);
        let k = DMatrix::from_row_slice(1, 2, &[0.8, 0.3]);
        let c_r = DMatrix::from_row_slice(1, 2, &[0.0, 1.0]);
        let s = feedforward(&a, &b, &k, &c_r).unwrap();
        // Iterate x⁺ = A x + B(−K x + S r) to steady state.
        let mut x = DMatrix::zeros(2, 1);
        let rr = DMatrix::from_element(1, 1, 0.7);
        for _ in 0..20_000 {
            x = &a * &x + &b * (-(&k * &x) + &s * &rr);
        }
        assert!(((&c_r * &x)[0] - 0.7).abs() < 1e-9);
    }
}
