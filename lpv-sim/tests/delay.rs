//! Loop delay on the TIAGo head (issue 14): the delay sweep of the certified
//! gains, the runtime's timing and ringing flags, and the closed-loop
//! robustness of designs for 0, 1, 2 periods against plants with 0, 1, 2
//! periods of input delay (T.2 × F.2 and T.1 × F.3, seed 1; the simulator's
//! plant is the URDF dynamics, `SimOptions::plant_delay` the FIFO).

// The tests print what they measure (visible with --nocapture).
#![allow(clippy::print_stderr)]

mod common;

use common::Head;
use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::{min_diagonal_inertia, DisturbancePrediction, PdGains};
use lpv_runtime::delay::{delay_sweep, loop_spectral_radius};
use lpv_runtime::gains::{from_dmatrix, to_dmatrix, DelayCompensation, GainSet, Provenance};
use lpv_runtime::{self as runtime, ControlLaw, RuntimeData, RuntimeModel, StepFlags};
use lpv_sim::scenario::Scenario;
use lpv_sim::{joint_box, simulate, ControllerKind, Setup, SimOptions, SimResult};
use lpv_synth::check::{nonlinear_check, CheckOptions};
use lpv_synth::{self as synth, delay_augmented, SynthOptions, DELAY_SWEEP_MAX};
use std::sync::OnceLock;

fn fixture() -> &'static Head {
    static F: OnceLock<Head> = OnceLock::new();
    F.get_or_init(|| Head::load(common::certified_gains))
}

/// The delay-free gains with the runtime built for `d` periods: the predictor.
fn with_delay(d: usize) -> GainSet {
    let mut g = fixture().gains.clone();
    g.plant.delay_periods = d;
    g.plant.delay_compensation = (d > 0).then_some(DelayCompensation::Predictor);
    g
}

/// The synthesis options of the augmented tests: the design's, with the
/// controllers' Polya degree 2 instead of the design's 3. Measured on the
/// head at d = 1 (release, shared machine): the same γ_c = 34.677213 to 8
/// digits, 10.8 s instead of 35.4 s for the shifting controller (both with
/// the static regularisation 1e-7 from the start); the assertions below
/// are on the augmented loop, not on the Polya degree.
fn augmented_options() -> SynthOptions {
    SynthOptions {
        controller_relaxation: Some(synth::Relaxation::Polya(2)),
        ..SynthOptions::default()
    }
}

/// The head's gains with the shifting controller solved on the model
/// augmented with `d` inputs in flight ([`augmented_options`]; the RUIO as
/// synthesised without delay, no static controllers), cached per `d`.
fn augmented(d: usize) -> &'static GainSet {
    static G: [OnceLock<GainSet>; 3] = [OnceLock::new(), OnceLock::new(), OnceLock::new()];
    G[d].get_or_init(|| {
        let f = fixture();
        let opts = augmented_options();
        let dp = synth::design_problems(&f.design, &f.lpv, &opts).unwrap();
        let c = delay_augmented::synthesize_augmented_controller(
            &dp.plant,
            &dp.controller,
            d,
            dp.ts,
            &opts.settings,
            &opts.tol,
        )
        .unwrap();
        c.require_certified().unwrap();
        let mut g = f.gains.clone();
        g.plant.delay_periods = d;
        g.plant.delay_compensation = Some(DelayCompensation::Augmented);
        g.controller.k =
            c.k.iter()
                .map(|r| r.iter().map(from_dmatrix).collect())
                .collect();
        g.controller.s =
            c.s.iter()
                .map(|r| r.iter().map(from_dmatrix).collect())
                .collect();
        g.static_controllers.clear();
        g.delay_margin = Some(delay_sweep(&g, DELAY_SWEEP_MAX).unwrap());
        g
    })
}

fn scenario(file: &str) -> Scenario {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    Scenario::from_file(format!("{root}/{file}"), &joint_box(&fixture().design)).unwrap()
}

fn run(s: &Scenario, kind: ControllerKind, design_delay: usize, plant_delay: usize) -> SimResult {
    run_with(s, kind, &with_delay(design_delay), plant_delay)
}

fn run_with(s: &Scenario, kind: ControllerKind, g: &GainSet, plant_delay: usize) -> SimResult {
    run_predicted(s, kind, g, plant_delay, None)
}

/// [`run_with`] with PD + AC's prediction of τ̂_F given (`None`: the rule).
fn run_predicted(
    s: &Scenario,
    kind: ControllerKind,
    g: &GainSet,
    plant_delay: usize,
    pd_ac_prediction: Option<DisturbancePrediction>,
) -> SimResult {
    let f = fixture();
    simulate(
        Setup {
            design: &f.design,
            lpv: &f.lpv,
            gains: g,
        },
        s,
        kind,
        &SimOptions {
            seed: 1,
            plant_delay,
            pd_ac_prediction,
            ..SimOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn ringing_steps(r: &SimResult) -> usize {
    r.trace
        .column("flags")
        .unwrap()
        .iter()
        .filter(|b| StepFlags::from_bits_retain(**b as u64).contains(StepFlags::RINGING))
        .count()
}

/// The synthesis records the sweep; the delay-free design does not survive
/// one period; a runtime that knows the delay puts the loop back where the
/// delay-free one was (predictor oracle: the delayed loop's spectrum is the
/// delay-free one plus poles at 0, so the spectral radius is the same).
#[test]
fn delay_sweep_of_the_certified_head() {
    let g = &fixture().gains;
    let recorded = g.delay_margin.as_ref().expect("synth records the sweep");
    assert_eq!(recorded, &delay_sweep(g, DELAY_SWEEP_MAX).unwrap());
    assert_eq!(recorded.design_delay_periods, 0);
    let rho0 = recorded.spectral_radius[0];
    assert!(rho0 < 1.0, "delay-free loop: {rho0}");
    assert_eq!(
        recorded.max_tolerated_periods,
        Some(0),
        "the delay-free design tolerates no period: {:?}",
        recorded.spectral_radius
    );
    assert!(recorded.spectral_radius[1] >= 1.0);
    for d in 1..=2 {
        let rho = loop_spectral_radius(g, d, d).unwrap();
        assert!(
            (rho - rho0).abs() < 1e-6,
            "d = p = {d}: {rho} vs delay-free {rho0}"
        );
        let m = delay_sweep(&with_delay(d), 4).unwrap();
        assert!(
            m.max_tolerated_periods.is_some_and(|p| p >= d),
            "design d = {d}: {m:?}"
        );
        // A plant one period faster than the design breaks the predictor's
        // loop too (measured in the simulator as well: docs/delay.md).
        assert!(m.spectral_radius[d - 1] >= 1.0, "design d = {d}: {m:?}");
    }
}

/// Timing flag: exact periods and 10 % jitter pass; a step 30 % late or
/// early, a repeated or non-finite timestamp is flagged; untimed steps never are.
#[test]
fn timing_flag_on_measured_periods() {
    let f = fixture();
    let m = RuntimeModel::from_lpv(&f.gains, &f.lpv, ControlLaw::Shifting).unwrap();
    let mut d = RuntimeData::new(&m);
    let y = [0.0, 0.1, 0.05];
    let qr = [0.1, 0.05];
    let ts = m.ts;
    let mut t = 0.0;
    let step = |t: f64, d: &mut RuntimeData| {
        runtime::step_at(&m, d, &y, &qr, t);
        d.flags.contains(StepFlags::TIMING)
    };
    assert!(!step(t, &mut d), "first step is not checked");
    for k in 1..50 {
        t += ts * if k % 2 == 0 { 1.1 } else { 0.9 };
        assert!(!step(t, &mut d), "jitter of 10 % at step {k}");
    }
    t += 1.3 * ts;
    assert!(step(t, &mut d), "30 % late");
    t += 0.7 * ts;
    assert!(step(t, &mut d), "30 % early");
    assert!(step(t, &mut d), "same timestamp");
    assert!(step(f64::NAN, &mut d), "NaN timestamp");
    t += ts;
    assert!(!step(t, &mut d), "back on period");
    let mut d2 = RuntimeData::new(&m);
    for _ in 0..20 {
        runtime::step(&m, &mut d2, &y, &qr);
        assert!(!d2.flags.contains(StepFlags::TIMING));
    }
}

/// Smallest RMSE difference that counts, degrees: the PD + AC tracks T.2 to
/// 0.01°, the size of the position noise (σ_p = 1e-4 rad = 0.006°), where a
/// factor of 2 is noise; 0.1° is 17 σ_p.
const RMSE_FLOOR_DEG: f64 = 0.1;

/// Whether a delayed run's RMSE `o` stays within `factor` × the delay-free
/// RMSE `b`, or within [`RMSE_FLOOR_DEG`] of it where `b` is at the noise level.
fn within(o: f64, b: f64, factor: f64) -> bool {
    o <= (factor * b).max(b + RMSE_FLOOR_DEG)
}

/// Robustness (docs/delay.md): on T.2 × F.2 and T.1 × F.3, a design
/// that knows the delay, against a plant with that delay, stays within 2×
/// of its delay-free RMSE per joint (and below 3° where the delay-free RMSE
/// is below 1.5°: T.1's steps alone give 12° of RMSE), at one period for
/// the complete scheme, the EKF variation and PD + AC; at two periods the
/// complete scheme and the EKF variation stay bounded (within 4×, below 3°
/// where the delay-free RMSE is below 1.5°) without ringing; the
/// delay-free design on a one-period plant is flagged RINGING by the
/// runtime (and by the sweep above).
#[test]
fn designs_that_know_the_delay_hold_and_the_delay_free_one_is_flagged() {
    for file in ["scenarios/t2_variant.toml", "scenarios/t1_half_sinus.toml"] {
        let s = scenario(file);
        for kind in [
            ControllerKind::Complete,
            ControllerKind::Ekf,
            ControllerKind::PdAc,
        ] {
            let base = run(&s, kind, 0, 0);
            let tag = format!("{file} {}", kind.name());
            assert_eq!(ringing_steps(&base), 0, "{tag}: the delay-free loop rings");
            let periods: &[usize] = if kind == ControllerKind::PdAc {
                &[1]
            } else {
                &[1, 2]
            };
            for &d in periods {
                let r = run(&s, kind, d, d);
                eprintln!(
                    "{tag}: d = p = 0 {:?}, d = p = {d} {:?}, ringing steps {}",
                    base.metrics.rmse_deg,
                    r.metrics.rmse_deg,
                    ringing_steps(&r)
                );
                for (b, o) in base.metrics.rmse_deg.iter().zip(&r.metrics.rmse_deg) {
                    if d == 1 {
                        // Issue 14: within 2× of the delay-free RMSE and below 3° at one period.
                        assert!(
                            within(*o, *b, 2.0),
                            "{tag}: {d} period(s): {o}° vs {b}° delay-free"
                        );
                    } else {
                        // At two periods the issue asks for a bounded loop. Measured with F.2
                        // in radians: the complete scheme's q₁ is 1.94° against 0.87°
                        // delay-free (2.2×), so 2× does not hold there; 4× bounds it.
                        assert!(
                            within(*o, *b, 4.0),
                            "{tag}: {d} period(s): {o}° vs {b}° delay-free"
                        );
                    }
                    if *b < 1.5 {
                        assert!(*o < 3.0, "{tag}: {d} period(s): {o}°");
                    }
                }
                if kind != ControllerKind::PdAc {
                    assert_eq!(ringing_steps(&r), 0, "{tag}: the matched loop rings");
                }
            }
            let blind = run(&s, kind, 0, 1);
            eprintln!(
                "{tag}: d = 0, p = 1: {:?}, ringing steps {}",
                blind.metrics.rmse_deg,
                ringing_steps(&blind)
            );
            assert!(
                ringing_steps(&blind) > 100,
                "{tag}: the delay-free design on a one-period plant is not flagged"
            );
        }
    }
}

/// PD + AC against a two-period plant, with the design for two periods:
/// bounded (issue 14). The servo PD's derivative gain is capped for the
/// delay's phase (`PdGains::for_delay`: K_d × 0.61 / 0.66 at two periods);
/// with Table 7's K_d the loop is unstable (measured 52.4° / 17.5° on
/// T.2 × F.2, 60.6° / 19.3° on T.1 × F.3). Measured with the cap, seed 1:
/// T.2 × F.2 0.409° / 0.428° without saturation, T.1 × F.3 23.11° / 5.37°
/// against 21.37° / 6.29° delay-free. Asserted: below 3° where the
/// delay-free RMSE is below 1.5°, within 2× where it is not (T.1's steps),
/// and no saturation on T.2 × F.2.
#[test]
fn pd_ac_at_two_periods_is_bounded() {
    for file in ["scenarios/t2_variant.toml", "scenarios/t1_half_sinus.toml"] {
        let s = scenario(file);
        let base = run(&s, ControllerKind::PdAc, 0, 0);
        let two = run(&s, ControllerKind::PdAc, 2, 2);
        eprintln!(
            "{file} pd-ac: d = p = 0 {:?}, d = p = 2 {:?}, saturation {:?} s, ringing steps {}",
            base.metrics.rmse_deg,
            two.metrics.rmse_deg,
            two.metrics.saturation_s,
            ringing_steps(&two)
        );
        for (b, o) in base.metrics.rmse_deg.iter().zip(&two.metrics.rmse_deg) {
            if *b < 1.5 {
                assert!(*o < 3.0, "{file}: {o}° vs {b}° delay-free");
            } else {
                assert!(within(*o, *b, 2.0), "{file}: {o}° vs {b}° delay-free");
            }
        }
        if file.contains("t2_variant") {
            let sat: f64 = two.metrics.saturation_s.iter().sum();
            assert!(sat < 0.5, "{file}: {sat} s in saturation");
        }
    }
}

/// The complete scheme's two-period bound (4×, `designs_that_know_…`) for PD + AC.
#[test]
#[ignore = "measured with F.2 in radians (seed 1, K_d capped for the delay): PD + AC on T.2 × F.2 at two matched periods is 0.409° / 0.428° against 0.081° / 0.102° delay-free, 5.0× / 4.2×: bounded (pd_ac_at_two_periods_is_bounded) but not within 4×; the disturbance compensation acts three periods after the disturbance it estimates instead of one, and a K_d capped harder (60° of phase) gives 0.504° / 0.477°"]
fn pd_ac_at_two_periods_within_four_times() {
    let s = scenario("scenarios/t2_variant.toml");
    let base = run(&s, ControllerKind::PdAc, 0, 0);
    let two = run(&s, ControllerKind::PdAc, 2, 2);
    for (b, o) in base.metrics.rmse_deg.iter().zip(&two.metrics.rmse_deg) {
        assert!(within(*o, *b, 4.0) && *o < 3.0, "{o}° vs {b}°");
    }
}

/// The delay cap's inertia on the head (`min_diagonal_inertia`): the pan's
/// smallest `M₁₁` is at the tilt's upper bound (45°), the tilt's `M₂₂` does
/// not depend on the pose; the oracle is the mass matrix at those poses.
#[test]
fn pd_delay_cap_uses_the_lightest_pose() {
    let f = fixture();
    let robot = &f.design.robot.model;
    let m_min = min_diagonal_inertia(robot, &f.design.model.q_min, &f.design.model.q_max).unwrap();
    let mut data = robot_urdf::Data::new(robot);
    let up = robot_urdf::crba(robot, &mut data, &[0.0, f.design.model.q_max[1]])
        .unwrap()
        .clone();
    assert!((m_min[0] - up[(0, 0)]).abs() < 1e-15, "{m_min:?} vs {up}");
    assert!((m_min[1] - up[(1, 1)]).abs() < 1e-15, "{m_min:?} vs {up}");
    for q2 in [-1.0, -0.5, 0.0, 0.5] {
        let m = robot_urdf::crba(robot, &mut data, &[0.3, q2]).unwrap();
        assert!(m[(0, 0)] >= m_min[0] && (m[(1, 1)] - m_min[1]).abs() < 1e-12);
    }
    let pd = PdGains::from_design(&f.design).unwrap();
    assert_eq!(pd.for_delay(1, f.design.model.ts, &m_min).unwrap(), pd);
    let two = pd.for_delay(2, f.design.model.ts, &m_min).unwrap();
    assert!(
        two.kd[0] < 0.62 * pd.kd[0] && two.kd[1] < 0.67 * pd.kd[1],
        "{:?}",
        two.kd
    );
    assert!(min_diagonal_inertia(robot, &[0.0], &[1.0]).is_err());
}

/// The 3-DoF arm (`designs/arm3.toml`, hold under a 1 kg tip mass): the
/// sweep flags its delay-free design; the one-period design holds the pose
/// against a one-period plant as the delay-free design does without delay
/// (complete scheme: measured 0.016° vs 0.005° worst over the last second;
/// the EKF variation likewise), and the delay-free design against a
/// one-period plant rings and is flagged.
#[test]
fn arm3_design_that_knows_the_delay_holds() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/arm3.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = common::certified_gains(&design, &lpv);
    let m = gains.delay_margin.as_ref().expect("sweep recorded");
    assert_eq!(m.max_tolerated_periods, Some(0), "{m:?}");
    let s = Scenario::from_file(
        format!("{root}/scenarios/arm3_hold.toml"),
        &joint_box(&design),
    )
    .unwrap();
    let hold = |kind: ControllerKind, d: usize, p: usize| {
        let mut g = gains.clone();
        g.plant.delay_periods = d;
        assert!(delay_sweep(&g, 3).unwrap().max_tolerated_periods >= Some(d));
        let r = simulate(
            Setup {
                design: &design,
                lpv: &lpv,
                gains: &g,
            },
            &s,
            kind,
            &SimOptions {
                plant_delay: p,
                ..SimOptions::default()
            },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let t = r.trace.column("t").unwrap();
        let t_end = *t.last().unwrap();
        let mut worst = 0.0f64;
        for (i, q_ref) in s.initial_q.iter().enumerate() {
            let q = r.trace.column(&format!("q{}", i + 1)).unwrap();
            for (k, v) in q.iter().enumerate() {
                if t[k] >= t_end - 1.0 {
                    worst = worst.max((v - q_ref).abs().to_degrees());
                }
            }
        }
        (worst, ringing_steps(&r))
    };
    // The complete scheme, and the EKF variation (measured 0.006° / 0.018°
    // matched, 85.6° with 781 ringing steps blind: docs/delay.md).
    for kind in [ControllerKind::Complete, ControllerKind::Ekf] {
        let (base, ring0) = hold(kind, 0, 0);
        let (one, ring1) = hold(kind, 1, 1);
        let (blind, ring_blind) = hold(kind, 0, 1);
        let k = kind.name();
        eprintln!("arm3 {k}: d = p = 0 {base:.4}°, d = p = 1 {one:.4}°, d = 0 p = 1 {blind:.3}° ({ring_blind} ringing steps)");
        assert!(base < 0.2 && one < 0.2, "{k}: {base}° / {one}°");
        assert_eq!((ring0, ring1), (0, 0), "{k}");
        assert!(
            ring_blind > 100 && blind > 1.0,
            "{k}: {blind}°, {ring_blind}"
        );
    }
}

/// The 3-DoF arm with `delay_compensation = "augmented"` (docs/delay.md:
/// where the augmented LMIs solve, they are the better loop; measured
/// 0.002° against the predictor's 0.016° at one matched period): the
/// augmented synthesis is certified, its gains have `n_x + n_u` columns, the
/// sweep tolerates the design's period, and the design holds the pose
/// against a one-period plant below 0.2° without ringing.
#[test]
fn arm3_augmented_design_for_one_period_holds() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let mut design = Design::from_file(format!("{root}/designs/arm3.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    design.model.delay_periods = 1;
    design.model.delay_compensation = DelayCompensation::Augmented;
    let g = common::certified_gains(&design, &lpv);
    assert!(g.plant.augmented());
    let (nx, nu) = (6, 3);
    for k in g.controller.k.iter().flatten() {
        assert_eq!((k.len(), k[0].len()), (nu, nx + nu));
    }
    let m = g.delay_margin.as_ref().expect("sweep recorded");
    assert!(m.max_tolerated_periods >= Some(1), "{m:?}");
    let s = Scenario::from_file(
        format!("{root}/scenarios/arm3_hold.toml"),
        &joint_box(&design),
    )
    .unwrap();
    let r = simulate(
        Setup {
            design: &design,
            lpv: &lpv,
            gains: &g,
        },
        &s,
        ControllerKind::Complete,
        &SimOptions {
            plant_delay: 1,
            ..SimOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let t = r.trace.column("t").unwrap();
    let t_end = *t.last().unwrap();
    let mut worst = 0.0f64;
    for (i, q_ref) in s.initial_q.iter().enumerate() {
        let q = r.trace.column(&format!("q{}", i + 1)).unwrap();
        for (k, v) in q.iter().enumerate() {
            if t[k] >= t_end - 1.0 {
                worst = worst.max((v - q_ref).abs().to_degrees());
            }
        }
    }
    assert!(worst < 0.2, "augmented d = p = 1: {worst}°");
    assert_eq!(ringing_steps(&r), 0);
}

/// The delay-free path is unchanged: a d = 0 gain set serialises without a
/// `plant.delay_periods` or `plant.delay_compensation` key. Synthesising the
/// same design with `model.delay = 1` and the predictor (the default) gives
/// byte-identical plant, observer and controllers (only
/// `plant.delay_periods`, the compensation and the sweep differ).
#[test]
fn synthesis_with_a_predictor_delay_changes_only_the_runtime() {
    let f = fixture();
    let json0 = serde_json::to_value(&f.gains).unwrap();
    assert!(json0["plant"].get("delay_periods").is_none());
    assert!(json0["plant"].get("delay_compensation").is_none());
    let mut design1 = f.design.clone();
    design1.model.delay_periods = 1;
    assert_eq!(
        design1.model.delay_compensation,
        DelayCompensation::Predictor,
        "the default"
    );
    let g1 = common::certified_gains(&design1, &f.lpv);
    assert_eq!(g1.plant.delay_periods, 1);
    assert_eq!(
        g1.plant.delay_compensation,
        Some(DelayCompensation::Predictor)
    );
    let m1 = g1.delay_margin.clone().unwrap();
    assert_eq!(
        (m1.design_delay_periods, m1.max_tolerated_periods),
        (1, Some(1))
    );
    assert_eq!(strip(&f.gains), strip(&g1));
}

/// The certificates carry the solver's wall time: everything else of a gain
/// set, without its delay keys.
fn strip(g: &GainSet) -> [String; 4] {
    let mut v = serde_json::to_value(g).unwrap();
    let p = v["plant"].as_object_mut().unwrap();
    p.remove("delay_periods");
    p.remove("delay_compensation");
    ["plant", "observer", "controller", "static_controllers"]
        .map(|k| serde_json::to_string(&v[k]).unwrap())
}

/// With `delay_compensation = "augmented"` the plant and the RUIO are the
/// same bytes as without delay and the controllers' gains have `n_x + n_u`
/// columns ([`augmented_options`]).
#[test]
fn synthesis_with_augmented_gains_changes_only_the_controllers() {
    let f = fixture();
    let mut design1 = f.design.clone();
    design1.model.delay_periods = 1;
    design1.model.delay_compensation = DelayCompensation::Augmented;
    let provenance = Provenance {
        lpvkit_version: "test".into(),
        design_hash: String::new(),
        design_file: design1.path.display().to_string(),
        seed: None,
    };
    let out = synth::synthesize(&design1, &f.lpv, provenance, &augmented_options()).unwrap();
    out.require_certified().unwrap();
    let ga = out.gains;
    assert_eq!(
        ga.plant.delay_compensation,
        Some(DelayCompensation::Augmented)
    );
    let (s0, sa) = (strip(&f.gains), strip(&ga));
    assert_eq!((&s0[0], &s0[1]), (&sa[0], &sa[1]), "plant and RUIO");
    let (nx, nu) = (4, 2);
    for k in ga.controller.k.iter().flatten() {
        assert_eq!((k.len(), k[0].len()), (nu, nx + nu));
    }
    for sc in &ga.static_controllers {
        assert!(sc.k.iter().all(|k| k[0].len() == nx + nu), "{}", sc.name);
    }
    // The full synthesis and the controller alone give the same gains.
    assert_eq!(ga.controller.k, augmented(1).controller.k);
    let ma = ga.delay_margin.clone().unwrap();
    assert!(ma.max_tolerated_periods >= Some(1), "{ma:?}");
}

/// The augmented certificate covers what it says: the closed loops
/// `Ã_n − B̃K̃_{n,m}` of the augmented model (built here by hand, the oracle
/// of `augment_plant`) have their poles in the disc spanning
/// `[0, σ_m + ρ_m]` at every vertex, and are stable; the augmented runtime
/// with the predictor's gains written as augmented gains
/// (`K̃ = K [A^d, B, …, A^{d−1}B]`) has, at every frozen vertex, exactly the
/// predictor's delayed-loop spectrum (the delay sweep agrees to 1e-9).
#[test]
fn augmented_gains_place_the_delayed_loop_and_contain_the_predictor() {
    augmented_placement(1);
}

/// [`augmented_gains_place_the_delayed_loop_and_contain_the_predictor`] at
/// two periods.
#[test]
#[ignore = "measured: the d = 2 augmented shifting synthesis (8 states, Polya r = 2) alone takes 52 s on the shared 2-core machine (297 s at the design's r = 3 through lpvkit synth, certified after the NumericalError retry); run with --ignored"]
fn augmented_gains_place_the_delayed_loop_two_periods() {
    augmented_placement(2);
}

fn augmented_placement(d: usize) {
    let f = fixture();
    let (nx, nu) = (4, 2);
    {
        let g = augmented(d);
        for (n, ks) in g.controller.k.iter().enumerate() {
            let a = to_dmatrix(&f.gains.plant.a[n]).unwrap();
            let b = to_dmatrix(&f.gains.plant.b[n]).unwrap();
            let na = nx + d * nu;
            let mut at = nalgebra::DMatrix::zeros(na, na);
            at.view_mut((0, 0), (nx, nx)).copy_from(&a);
            at.view_mut((0, na - nu), (nx, nu)).copy_from(&b);
            let mut bt = nalgebra::DMatrix::zeros(na, nu);
            for i in 0..nu {
                bt[(nx + i, i)] = 1.0;
                if d == 2 {
                    at[(nx + nu + i, nx + i)] = 1.0;
                }
            }
            for (m, k) in ks.iter().enumerate() {
                let k = to_dmatrix(k).unwrap();
                let disc = g.controller.regions[m];
                let right = disc.sigma + disc.rho;
                for z in (&at - &bt * &k).complex_eigenvalues().iter() {
                    let dist = (z - nalgebra::Complex::new(0.5 * right, 0.0)).norm();
                    assert!(
                        dist < 0.5 * right + 1e-9,
                        "d = {d}, vertex {n}, region {m}: pole {z} outside [0, {right}]"
                    );
                }
            }
        }
        // Predictor as augmented gains: same frozen-vertex spectrum.
        let pred = with_delay(d);
        let mut as_aug = pred.clone();
        as_aug.plant.delay_compensation = Some(DelayCompensation::Augmented);
        for (n, ks) in as_aug.controller.k.iter_mut().enumerate() {
            let a = to_dmatrix(&pred.plant.a[n]).unwrap();
            let b = to_dmatrix(&pred.plant.b[n]).unwrap();
            for k in ks.iter_mut() {
                let kk = to_dmatrix(k).unwrap();
                *k = from_dmatrix(&delay_augmented::predictor_gain(&a, &b, &kk, d));
            }
        }
        for p in 0..=3 {
            let (r0, r1) = (
                loop_spectral_radius(&pred, d, p).unwrap(),
                loop_spectral_radius(&as_aug, d, p).unwrap(),
            );
            assert!((r0 - r1).abs() < 1e-9, "d = {d}, p = {p}: {r0} vs {r1}");
        }
        let m = g.delay_margin.as_ref().unwrap();
        eprintln!("augmented d = {d}: sweep {m:?}");
        assert!(m.max_tolerated_periods >= Some(d), "{m:?}");
    }
}

/// The augmented design in closed loop (complete scheme, seed 1): on
/// T.2 × F.2 and T.1 × F.3 a design for `d` periods against a plant with `d`
/// periods stays within 2× of the delay-free RMSE at one period, 4× at two
/// (0.1° floor), below 3° where the delay-free RMSE is below 1.5°, and does
/// not ring (docs/delay.md, the measured comparison with the
/// predictor).
#[test]
fn augmented_design_holds_the_matched_delay() {
    augmented_closed_loop(1);
}

/// [`augmented_design_holds_the_matched_delay`] at two periods.
#[test]
#[ignore = "measured: the d = 2 augmented shifting synthesis (8 states, Polya r = 2) alone takes 52 s on the shared 2-core machine (297 s at the design's r = 3 through lpvkit synth, certified after the NumericalError retry); run with --ignored"]
fn augmented_design_holds_the_matched_delay_two_periods() {
    augmented_closed_loop(2);
}

fn augmented_closed_loop(d: usize) {
    for file in ["scenarios/t2_variant.toml", "scenarios/t1_half_sinus.toml"] {
        let s = scenario(file);
        let base = run(&s, ControllerKind::Complete, 0, 0);
        {
            let r = run_with(&s, ControllerKind::Complete, augmented(d), d);
            eprintln!(
                "{file} complete, augmented: d = p = 0 {:?}, d = p = {d} {:?}, ringing steps {}",
                base.metrics.rmse_deg,
                r.metrics.rmse_deg,
                ringing_steps(&r)
            );
            let factor = if d == 1 { 2.0 } else { 4.0 };
            for (b, o) in base.metrics.rmse_deg.iter().zip(&r.metrics.rmse_deg) {
                assert!(
                    within(*o, *b, factor),
                    "{file}: d = p = {d}: {o}° vs {b}° delay-free"
                );
                if *b < 1.5 {
                    assert!(*o < 3.0, "{file}: d = p = {d}: {o}°");
                }
            }
            assert_eq!(ringing_steps(&r), 0, "{file}: d = p = {d} rings");
        }
    }
}

/// PD + AC at one matched period (design d = plant p = 1) on `s`: with the
/// shipped prediction of τ̂_F, and with the hold.
fn pd_ac_rule_and_hold(s: &Scenario) -> (SimResult, SimResult) {
    let g = with_delay(1);
    let rule = run_with(s, ControllerKind::PdAc, &g, 1);
    let hold = run_predicted(
        s,
        ControllerKind::PdAc,
        &g,
        1,
        Some(DisturbancePrediction::hold(1)),
    );
    (rule, hold)
}

/// Issue 14's 2× bound for PD + AC at one matched period on T.2 × F.2, and
/// what meets it: with the hold τ̂_F(k) the compensation acts two periods
/// after the disturbance it estimates and q₂ is 2.09× its delay-free RMSE
/// (measured 0.167° / 0.213° against 0.081° / 0.102°); the prediction of
/// τ̂_F over the delay (`DisturbancePrediction::for_delay`, α(1) = 0.373,
/// the central difference) brings it to 0.136° / 0.173° (1.7×). Asserted:
/// the rule within 2× per joint, the hold beyond 2× on q₂ (the oracle is the
/// delay-free run).
#[test]
fn pd_ac_t2_variant_one_period_within_twice() {
    let s = scenario("scenarios/t2_variant.toml");
    let base = run(&s, ControllerKind::PdAc, 0, 0);
    let (rule, hold) = pd_ac_rule_and_hold(&s);
    eprintln!(
        "t2_variant pd-ac: d = p = 0 {:?}, d = p = 1 with the prediction {:?}, with the hold {:?}",
        base.metrics.rmse_deg, rule.metrics.rmse_deg, hold.metrics.rmse_deg
    );
    for (b, o) in base.metrics.rmse_deg.iter().zip(&rule.metrics.rmse_deg) {
        assert!(o <= &(2.0 * b), "{o}° vs {b}° delay-free");
    }
    let (b2, h2) = (base.metrics.rmse_deg[1], hold.metrics.rmse_deg[1]);
    assert!(h2 > 2.0 * b2, "the hold: {h2}° vs {b2}° delay-free");
}

/// PD + AC at one period on plants heavier than the model, where the
/// prediction of τ̂_F costs robustness if any: PAL's head with the
/// controller's PD, without and with PAL's joint friction
/// (`scenarios/pal_inertia_t2_variant.toml`, `pal_friction_…`; model/plant
/// inertia about 0.67; a joint stuck in friction is the limit r → 0, where
/// the plain difference's prediction rings, measured 5992 RINGING steps at
/// α = 0.25), and the paper-like plant (`scenarios/pal_t2_variant.toml`,
/// the servo PD inside the servo, its one period of delay the plant's).
/// Measured, seed 1, design d = plant p = 1, prediction / hold:
/// PAL inertia 0.172° / 0.205° against 0.212° / 0.252°, PAL + friction
/// 0.289° / 0.253° [0 RINGING] against 0.339° / 0.308° [4], paper-like
/// 40.558° / 15.704° [3445] against 40.559° / 15.588° [3446], none
/// saturated. Asserted against the hold (the oracle): bounded (below 3°,
/// or within 10 % of the hold's RMSE where the hold's is above 1.5°: the
/// paper-like pan's 40.6°), no saturation, no more than 100 RINGING steps
/// beyond the hold's.
#[test]
fn pd_ac_one_period_on_heavier_plants_as_the_hold() {
    for (file, own_delay) in [
        ("scenarios/pal_inertia_t2_variant.toml", false),
        ("scenarios/pal_friction_t2_variant.toml", false),
        ("scenarios/pal_t2_variant.toml", true),
    ] {
        let mut s = scenario(file);
        // The plant's delay is the test's: one period.
        if own_delay {
            s.plant.as_mut().unwrap().delay = 0.0;
        }
        let (rule, hold) = pd_ac_rule_and_hold(&s);
        let (ring_rule, ring_hold) = (ringing_steps(&rule), ringing_steps(&hold));
        let sat: f64 = rule.metrics.saturation_s.iter().sum();
        eprintln!(
            "{file} pd-ac d = p = 1: prediction {:?} [{ring_rule}] sat {sat} s, hold {:?} [{ring_hold}]",
            rule.metrics.rmse_deg, hold.metrics.rmse_deg
        );
        for (o, h) in rule.metrics.rmse_deg.iter().zip(&hold.metrics.rmse_deg) {
            if *h < 1.5 {
                assert!(*o < 3.0, "{file}: {o}° (hold {h}°)");
            } else {
                assert!(*o <= 1.1 * h, "{file}: {o}° vs the hold's {h}°");
            }
        }
        assert!(sat < 0.5, "{file}: {sat} s in saturation");
        assert!(
            ring_rule <= ring_hold + 100,
            "{file}: {ring_rule} RINGING steps, the hold {ring_hold}"
        );
    }
}

/// The a-posteriori nonlinear check (`lpv_synth::check`) closes the loop
/// with the delay: by default the design's (the runtime's in-flight inputs
/// and the plant's in-flight torques are part of the checked state), or
/// another plant delay. It accepts the delay-free head without delay and
/// the certified augmented head (d = 1) against its one-period plant, and
/// rejects the delay-free design against a one-period plant (the loop the
/// delay sweep also rejects: `delay_sweep_of_the_certified_head`).
#[test]
fn the_nonlinear_check_models_the_delay() {
    let f = fixture();
    let opts = CheckOptions {
        equilibria: 4,
        moving: 0,
        ..CheckOptions::default()
    };
    let check = |g: &GainSet, plant_delay: Option<usize>| {
        let o = CheckOptions {
            plant_delay,
            ..opts
        };
        nonlinear_check(&f.design, &f.lpv, g, ControlLaw::Shifting, &o).unwrap()
    };
    let free = check(&f.gains, None);
    assert!(free.ok, "delay-free design, no delay: {free:?}");
    let aug = check(augmented(1), None);
    eprintln!(
        "nonlinear check, augmented d = p = 1: equilibria {}, delay-free d = p = 0: {}",
        aug.max_spectral_radius_equilibria, free.max_spectral_radius_equilibria
    );
    assert!(aug.ok, "augmented d = 1 against p = 1: {aug:?}");
    assert!(aug.max_spectral_radius_equilibria < 1.0);
    let blind = check(&f.gains, Some(1));
    eprintln!(
        "nonlinear check, delay-free design against p = 1: {}",
        blind.max_spectral_radius_equilibria
    );
    assert!(
        !blind.ok,
        "delay-free design against p = 1 passes: {blind:?}"
    );
    assert!(blind.max_spectral_radius_equilibria >= 1.0);
    // The predictor's runtime (d = 1, delay-free gains) against its plant.
    let pred = check(&with_delay(1), None);
    assert!(pred.ok, "predictor d = p = 1: {pred:?}");
}
