//! Controller synthesis on the delay-augmented LPV model (issue 14, item 3):
//! `[model] delay_compensation = "augmented"`.
//!
//! # The augmented model
//! With `d` periods of loop delay the torque computed at `t_k` acts over
//! `[t_{k+d}, t_{k+d+1})`. The exact discrete-time form of the LPV model
//! (Eq. 8) is, with the inputs in flight as extra states,
//!
//! ```text
//! x̃(k) = [x(k); u(k−1); …; u(k−d)]            (n_x + d n_u)
//! Ã_n = [[A_n, 0, …, 0, B_n],                  x(k+1)   = A_n x + B_n u(k−d)
//!        [0,   0, …, 0, 0  ],                  u(k)     ← the new command
//!        [0,   I, …, 0, 0  ],                  u(k−1)   ← u(k−1) …
//!        [0,   0, …, I, 0  ]],
//! B̃ = [0; I; 0; …; 0],   C̃_r = [C_r, 0].
//! ```
//!
//! # The cost
//! The controller LMIs (Eqs. 32–34, 28) are solved on `(Ã_n, B̃)` with
//! `Q̃_c = diag(Q_c, R_c/(d+1), …, R_c/(d+1))` and `R̃_c = R_c/(d+1)`: each
//! command is charged `R_c` in all, a share when it is commanded and one in
//! each period it is in flight ([`augment_spec`]; a zero weight on the
//! in-flight states makes `Q̃_c` singular and the LQR block of (32a)
//! degenerate in those directions). This gives `K̃_{n,m} = [K_x, K_u1, …, K_ud]` and the feedforward of Eq. (23)
//! on the augmented model, `S̃ = [C̃_r (I + B̃K̃ − Ã)⁻¹ B̃]⁻¹`. The runtime
//! applies `u_c = −K̃(μ, ν) [x̂; v₁; …; v_d] + S̃(μ, ν) q_r` with the inputs in
//! flight as the LPV model sees them, `v_j = u(k−j) + τ̂_F + ĝ` (the same
//! inputs the predictor forwards; [`lpv_runtime::delay`]).
//!
//! **The predictor is one point of this family.** The predictor's law
//! `u = −K x̂(k+d|k)` at a frozen vertex is the augmented gain
//! `K̃ = K [A^d, B, AB, …, A^{d−1}B]` ([`predictor_gain`]), and the loop
//! `Ã − B̃K̃` then has the spectrum of `A − BK` plus `d n_u` poles at 0 (the
//! inputs leave the buffer after `d` periods). For the unconstrained LQR the
//! two coincide: the discrete Riccati gain of `(Ã, B̃, Q̃_c, R_c)` is the
//! predictor gain of the Riccati gain of `(A, B, Q_c, R_c)` (a test checks
//! it to 1e-8). What the augmented LMIs add is the certificate: one common
//! `Y` over the vertices of the *augmented* polytope, so quadratic
//! stability, the cost bound and the regions hold for the delayed
//! state-feedback loop under arbitrary parameter variation, where the
//! predictor inherits the delay-free certificate only at a frozen vertex
//! (its forwarding uses `A(μ(k))` for the next `d` periods).
//!
//! # The pole regions
//! An LMI region (Eq. 33) constrains *every* eigenvalue of `Ã_n − B̃K̃`:
//! `L ⊗ Y + M ⊗ (ÃY − B̃W) + (·)ᵀ ≺ 0` is a condition on the whole closed
//! loop. A region for "the robot's modes only" is not an LMI: the closed
//! loop's eigenvalues are not split into x-modes and in-flight modes by any
//! fixed similarity (the feedback mixes them), and a constraint on a chosen
//! subset of the spectrum is not convex in `(Y, W)`. So the region must
//! hold all `n_x + d n_u` poles, and it must admit the loops we want to be
//! feasible. The predictor's loop has `d n_u` poles at 0, and Eq. (31)'s
//! discs `D_k` (real-axis span `[e^(−β_k Ts), e^(−α_k Ts)]`, 0.92…0.97 for
//! the head's fastest region) do not contain 0. With `D_k` itself the
//! in-flight modes would have to become as slow as the robot's: the
//! controller would low-pass its own commands. We take instead
//!
//! ```text
//! D̃_k = the disc spanning [0, e^(−α_k Ts)] (centre = radius = e^(−α_k Ts)/2),
//! ```
//!
//! the smallest disc centred on the real axis that contains both `D_k` and
//! 0 (any such disc contains the span `[0, e^(−α_k Ts)]`, and this one is
//! internally tangent to `D_k` at its right edge, `|σ_k − r_k/2| + ρ_k =
//! r_k/2`, so `D_k ⊂ D̃_k`). It keeps Eq. (31)'s slow edge: every mode of the
//! delayed loop decays at least at `α_k` (`|z| ≤ e^(−α_k Ts)`), i.e. settles
//! within the region's slowest settling time, and no pole has a negative
//! real part (no alternating modes). It drops the fast edge `β_k`, which the
//! in-flight modes of any delay compensation violate; the aggressiveness
//! that edge bounded is left to the LQR cost (`R_c`) and the common `Y`.
//! Consequently the shifting regions differ only in their slow edge: the
//! compliant regions no longer forbid fast modes (docs/delay.md,
//! measured). 0 lies on the boundary of `D̃_k`, so the predictor's exact
//! loop is a limit point of the feasible set, and the solver returns
//! in-flight poles just inside.
//!
//! # The RUIO
//! The RUIO is not augmented: the inputs in flight are the controller's own
//! past commands, known exactly, so the observer of `x̃` with output
//! `ỹ = [y; u(k−1); …; u(k−d)]` has zero error on them and its error
//! dynamics on `x` are those of the delay-free RUIO with known input
//! `u(k−d)` (Eq. 16a), which the runtime feeds it. Its LMIs (Eqs. 19–21,
//! 35) and gains are the delay-free ones.
//!
//! # Status (measured, README "Loop delay")
//! On the TIAGo head's polytope (4 scheduling vertices, Polya r = 3) the
//! augmented shifting LQR problem ends in Clarabel `NumericalError` for
//! `d = 1` at Clarabel's default settings, with the regions `D̃_k`, with a
//! region whose left edge is below 0, without regions, in balanced
//! coordinates, and with the in-flight cost set to 0; the stability-only
//! problem solves. The cause is the solver's KKT factorisation, not the
//! problem: with the static regularisation raised from 1e-8 to 1e-7, or
//! with Ruiz equilibration off, or with chordal decomposition off, the same
//! problem ends "almost solved" after 28–34 iterations at γ_c = 34.68 and
//! passes the a-posteriori verification (worst LMI −1.0e-6); the balanced
//! or unscaled coordinates and a smaller margin do not help. So a
//! `NumericalError` is retried once at 1e-7 by lmi-core itself
//! ([`SolverSettings::numerical_error_retry`], on by default, for every
//! synthesis), and the certificate records it. The
//! default compensation stays the predictor.
//!
//! # What the certificate covers
//! The controller certificate covers the LPV model with `d` periods of input
//! delay under *state* feedback on `x̃`, for arbitrarily fast variation of
//! the scheduling and shifting weights inside their polytopes. It does not
//! cover the observer–controller interconnection (no separation principle
//! for LPV observers), the disturbance observer and compensation (Eq. 13,
//! 27), saturation, or a plant delay different from `d`; the frozen-vertex
//! delay sweep ([`lpv_runtime::delay::delay_sweep`]) measures the complete loop.

use super::common::PlantData;
use super::controller::{synthesize_controller, ControllerDesign, ControllerSpec};
use super::error::SynthError;
use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_runtime::gains::Disc;
use nalgebra::DMatrix;

/// The delay-augmented plant of `plant` for `d` periods (module docs):
/// `Ã_n`, `B̃` (one per vertex, all equal), `C̃ = [C, 0]`, `C̃_r = [C_r, 0]`.
/// `d = 0` returns the plant unchanged.
pub fn augment_plant(plant: &PlantData, d: usize) -> PlantData {
    if d == 0 {
        return plant.clone();
    }
    let (nx, nu) = (plant.nx(), plant.nu());
    let na = nx + d * nu;
    let a = plant
        .a
        .iter()
        .zip(&plant.b)
        .map(|(a, b)| {
            let mut m = DMatrix::zeros(na, na);
            m.view_mut((0, 0), (nx, nx)).copy_from(a);
            m.view_mut((0, nx + (d - 1) * nu), (nx, nu)).copy_from(b);
            for j in 1..d {
                // u(k−j−1)⁺ = u(k−j): block row j, block column j − 1.
                for i in 0..nu {
                    m[(nx + j * nu + i, nx + (j - 1) * nu + i)] = 1.0;
                }
            }
            m
        })
        .collect();
    let mut bt = DMatrix::zeros(na, nu);
    for i in 0..nu {
        bt[(nx + i, i)] = 1.0;
    }
    let widen = |c: &DMatrix<f64>| {
        let mut m = DMatrix::zeros(c.nrows(), na);
        m.view_mut((0, 0), (c.nrows(), nx)).copy_from(c);
        m
    };
    PlantData {
        a,
        b: vec![bt; plant.b.len()],
        c: widen(&plant.c),
        c_r: widen(&plant.c_r),
    }
}

/// The region of the augmented closed loop for a region `disc` of the
/// delay-free one (module docs): the disc spanning `[0, σ + ρ]`, the
/// smallest real-centred disc that contains `disc` and the origin (for a
/// disc whose left edge `σ − ρ` is already ≤ 0, the disc itself).
pub fn augmented_region(disc: Disc) -> Disc {
    let right = disc.sigma + disc.rho;
    if disc.sigma - disc.rho <= 0.0 {
        return disc;
    }
    Disc {
        sigma: 0.5 * right,
        rho: 0.5 * right,
    }
}

/// A controller spec for the augmented plant (module docs, "The cost"):
/// `Q̃_c = diag(Q_c, R_c/(d+1), …, R_c/(d+1))`, `R̃_c = R_c/(d+1)`, the same
/// relaxation, bound, margin and scaling, and each region replaced by
/// `region`.
pub fn augment_spec(
    spec: &ControllerSpec,
    nu: usize,
    d: usize,
    region: impl Fn(Disc) -> Disc,
) -> ControllerSpec {
    let nx = spec.q_c.nrows();
    let share = &spec.r_c / (d as f64 + 1.0);
    let mut q = DMatrix::zeros(nx + d * nu, nx + d * nu);
    q.view_mut((0, 0), (nx, nx)).copy_from(&spec.q_c);
    for j in 0..d {
        q.view_mut((nx + j * nu, nx + j * nu), (nu, nu))
            .copy_from(&share);
    }
    ControllerSpec {
        q_c: q,
        r_c: share,
        regions: spec.regions.iter().map(|r| r.map(&region)).collect(),
        ..spec.clone()
    }
}

/// The predictor's law as an augmented gain (module docs):
/// `K̃ = K [A^d, B, AB, …, A^{d−1}B]`, so that `−K̃ x̃ = −K x̂(k+d|k)` with
/// `x̂(k+d|k) = A^d x + Σ_{j=1..d} A^{j−1} B u(k−j)`.
pub fn predictor_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    k: &DMatrix<f64>,
    d: usize,
) -> DMatrix<f64> {
    let (nx, nu) = (a.nrows(), b.ncols());
    let mut t = DMatrix::zeros(nx, nx + d * nu);
    let mut ap = DMatrix::<f64>::identity(nx, nx);
    for j in 1..=d {
        // A^{j−1} B multiplies u(k−j).
        t.view_mut((0, nx + (j - 1) * nu), (nx, nu))
            .copy_from(&(&ap * b));
        ap = &ap * a;
    }
    t.view_mut((0, 0), (nx, nx)).copy_from(&ap);
    k * t
}

/// Solves `spec` (written for the delay-free `plant`) on the plant augmented
/// with `d` periods of input delay ([`augment_plant`], [`augment_spec`]), and
/// certifies it there: the certificate's LMIs and pole checks are those of
/// the augmented closed loops `Ã_n − B̃K̃_{n,k}` in the regions `D̃_k`. The
/// gains are `n_u × (n_x + d n_u)`. With `d = 0` this is
/// [`synthesize_controller`] on `plant` and `spec` unchanged (the same bits).
pub fn synthesize_augmented_controller(
    plant: &PlantData,
    spec: &ControllerSpec,
    d: usize,
    ts: f64,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
) -> Result<ControllerDesign, SynthError> {
    if d == 0 {
        return synthesize_controller(plant, spec, ts, settings, tol);
    }
    let aug = augment_plant(plant, d);
    let spec = augment_spec(spec, plant.nu(), d, augmented_region);
    synthesize_controller(&aug, &spec, ts, settings, tol)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg;

    fn plant() -> PlantData {
        // A ZOH double integrator pair with a coupling, Ts = 0.01.
        let ts = 0.01;
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 0.02, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, ts, 0.0, 1.0, 0.0, 0.0, ts, 0.0, 1.0,
            ],
        );
        let b = DMatrix::from_row_slice(
            4,
            2,
            &[
                ts / 0.007,
                0.0,
                0.0,
                ts / 0.004,
                0.5 * ts * ts / 0.007,
                0.0,
                0.0,
                0.5 * ts * ts / 0.004,
            ],
        );
        PlantData {
            a: vec![a],
            b: vec![b],
            c: DMatrix::identity(4, 4),
            c_r: DMatrix::from_row_slice(2, 4, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        }
    }

    /// The augmented model reproduces the delayed simulation: x(k+1) =
    /// A x(k) + B u(k−d), for d = 1, 2, 3.
    #[test]
    fn augmented_model_is_the_delayed_plant() {
        let p = plant();
        for d in 1..=3 {
            let aug = augment_plant(&p, d);
            let (nx, nu) = (4, 2);
            let mut xt = DMatrix::zeros(nx + d * nu, 1);
            let mut x = DMatrix::zeros(nx, 1);
            let mut hist: Vec<DMatrix<f64>> = vec![DMatrix::zeros(nu, 1); d];
            for k in 0..20 {
                let u =
                    DMatrix::from_column_slice(2, 1, &[(k as f64).sin(), (0.3 * k as f64).cos()]);
                let old = hist.pop().unwrap(); // u(k−d)
                x = &p.a[0] * &x + &p.b[0] * old;
                hist.insert(0, u.clone());
                xt = &aug.a[0] * &xt + &aug.b[0] * &u;
                assert!((xt.rows(0, nx) - &x).amax() < 1e-12, "d = {d}, k = {k}");
                for (j, u) in hist.iter().enumerate().take(d) {
                    assert!((xt.rows(nx + j * nu, nu) - u).amax() < 1e-15);
                }
            }
        }
    }

    /// Oracle: the discrete LQR of the augmented model is the predictor gain
    /// of the delay-free LQR (the optimal delayed LQR acts on x(k+d|k)), and
    /// the predictor's augmented loop has eig(A − BK) plus poles at 0.
    #[test]
    fn augmented_lqr_is_the_predictor_of_the_lqr() {
        let p = plant();
        let q = linalg::diag(&[0.1, 0.1, 0.01, 0.01]);
        let r = linalg::diag(&[0.025, 0.025]);
        let riccati_gain = |a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>| {
            let pm = linalg::dare(a, b, q, &r, 2000).expect("DARE");
            let btp = b.transpose() * &pm;
            linalg::solve(&(&r + &btp * b), &(&btp * a)).expect("solve")
        };
        let k = riccati_gain(&p.a[0], &p.b[0], &q);
        for d in 1..=2 {
            let aug = augment_plant(&p, d);
            let mut qa = DMatrix::zeros(4 + 2 * d, 4 + 2 * d);
            qa.view_mut((0, 0), (4, 4)).copy_from(&q);
            let ka = riccati_gain(&aug.a[0], &aug.b[0], &qa);
            let kp = predictor_gain(&p.a[0], &p.b[0], &k, d);
            let err = (&ka - &kp).amax() / kp.amax();
            assert!(err < 1e-8, "d = {d}: relative difference {err:e}");
            let mut ev: Vec<f64> = linalg::eigenvalues(&(&aug.a[0] - &aug.b[0] * &kp))
                .iter()
                .map(|z| z.norm())
                .collect();
            ev.sort_by(f64::total_cmp);
            let mut ev0: Vec<f64> = linalg::eigenvalues(&(&p.a[0] - &p.b[0] * &k))
                .iter()
                .map(|z| z.norm())
                .collect();
            ev0.sort_by(f64::total_cmp);
            assert!(ev[..2 * d].iter().all(|m| *m < 1e-5), "{ev:?}");
            for (a, b) in ev[2 * d..].iter().zip(&ev0) {
                assert!((a - b).abs() < 1e-8, "{ev:?} vs {ev0:?}");
            }
        }
    }

    #[test]
    fn augmented_region_contains_the_disc_and_the_origin() {
        let d = Disc {
            sigma: 0.95,
            rho: 0.024,
        };
        let a = augmented_region(d);
        assert!((a.sigma - a.rho).abs() < 1e-15 && (a.sigma + a.rho - 0.974).abs() < 1e-12);
        // D ⊂ D̃: |σ − σ̃| + ρ ≤ ρ̃ (tangent at the right edge).
        assert!((d.sigma - a.sigma).abs() + d.rho <= a.rho + 1e-12);
        let c = Disc {
            sigma: 0.3,
            rho: 0.29,
        };
        assert_eq!(
            augmented_region(Disc {
                sigma: 0.2,
                rho: 0.3
            }),
            Disc {
                sigma: 0.2,
                rho: 0.3
            }
        );
        assert!(augmented_region(c).sigma - augmented_region(c).rho == 0.0);
    }

    /// On one vertex (the inertia-normalised models' case) the augmented
    /// LMIs solve and certify for d = 1, 2: every pole of `Ã − B̃K̃` lies in
    /// the disc `D̃` spanning `[0, σ + ρ]` (an independent eigenvalue check
    /// of the returned gains), so the delayed loop is stable.
    #[test]
    fn augmented_controller_on_one_vertex_is_certified_and_placed() {
        let p = plant();
        let disc = Disc {
            sigma: 0.95,
            rho: 0.03,
        };
        let spec = ControllerSpec {
            name: "toy".into(),
            q_c: linalg::diag(&[0.1, 0.1, 1.0, 1.0]),
            r_c: linalg::diag(&[0.04, 0.04]),
            regions: vec![Some(disc)],
            relaxation: crate::Relaxation::Pairwise,
            performance: crate::Performance::Optimal,
            bound: super::super::controller::CostBound::LambdaMax,
            margin: 1e-6,
            scaling: super::super::controller::ControllerScaling::Auto,
        };
        for d in 1..=2 {
            let c = synthesize_augmented_controller(
                &p,
                &spec,
                d,
                0.01,
                &SolverSettings::default(),
                &VerifyTolerances::default(),
            )
            .unwrap_or_else(|e| panic!("d = {d}: {e}"));
            c.require_certified().unwrap();
            let k = &c.k[0][0];
            assert_eq!((k.nrows(), k.ncols()), (2, 4 + 2 * d));
            let aug = augment_plant(&p, d);
            let big = augmented_region(disc);
            for z in linalg::eigenvalues(&(&aug.a[0] - &aug.b[0] * k)).iter() {
                let dist = (z - nalgebra::Complex::new(big.sigma, 0.0)).norm();
                assert!(dist < big.rho + 1e-9, "d = {d}: pole {z} outside D̃");
            }
        }
    }
}
