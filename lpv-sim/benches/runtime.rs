//! Speed of the run-time control step and of a whole simulated scenario.
//!
//! `cargo bench -p lpv-sim --bench runtime`
//!
//! - `complete_step`: one complete control step (RUIO, disturbance observer,
//!   shifting law, compensation, saturation, RUIO update) on the TIAGo head,
//!   cycling over a set of synthetic measurements (target ≤ 2 µs).
//! - `controller_step`: the same step through `runtime::Controller` loaded
//!   from the head's controller.json (what the C ABI and Python call).
//! - `scenario_60s_complete_1khz`: the 60 s T.2 × F.2 scenario at a 1 kHz
//!   plant rate (RK4) with the complete scheme (target ≤ 50 ms).
//! - `scenario_60s_ekf_1khz`: the same with the EKF variation.
//! - `scenario_60s_paper_like_pd_ac_1khz`: `scenarios/pal_t2_variant.toml`
//!   (PAL's URDF, friction, effort limits, the servo PD, one period of
//!   delay) with PD + AC.
//!
//! Group `tiago_runtime` measures wall time (criterion's default); on Linux
//! `tiago_runtime_cpu` measures the same in thread CPU time
//! (`CLOCK_THREAD_CPUTIME_ID`), which stays meaningful when the shared
//! machine deschedules the benchmark thread.
//!
//! The gains are the closed-form reference set (the cost of a step depends
//! on the sizes of the gains, not on their values).
#![allow(missing_docs)]

use criterion::measurement::Measurement;
use criterion::Criterion;
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::GainSet;
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::{self as runtime, ControlLaw, Controller, RuntimeData, RuntimeModel};
use lpv_sim::scenario::Scenario;
use lpv_sim::{simulate, ControllerKind, Setup, SimOptions};
use std::hint::black_box;

fn setup() -> (Design, LpvModel, GainSet) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).expect("design");
    let lpv = LpvModel::from_design(&design).expect("lpv model");
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).expect("gains");
    (design, lpv, gains)
}

fn bench_all<M: Measurement + 'static>(c: &mut Criterion<M>, group: &str) {
    let (design, lpv, gains) = setup();
    let model = RuntimeModel::from_lpv(&gains, &lpv, ControlLaw::Shifting).expect("runtime model");
    let mut data = RuntimeData::new(&model);
    let ys: Vec<[f64; 3]> = (0..64)
        .map(|k| {
            let t = k as f64 * 0.01;
            [
                0.3 * (2.0 * t).cos(),
                0.5 * (0.7 * t).sin(),
                0.2 * (1.3 * t).sin(),
            ]
        })
        .collect();
    let qr = [0.6, 0.3];
    let mut k = 0usize;
    let mut g = c.benchmark_group(group);
    g.bench_function("complete_step", |b| {
        b.iter(|| {
            let y = &ys[k & 63];
            k += 1;
            let tau = runtime::step(&model, &mut data, black_box(y), black_box(&qr));
            black_box(tau[0]);
        })
    });
    // The same step through the facade of a loaded controller.json (length
    // checks, then the step; the measurement and torque slices are the
    // caller's).
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let urdf = std::fs::read_to_string(&design.robot.urdf).expect("urdf");
    let text = lpv_synth::export::controller_file(&gains, &lpv, &urdf, "head.urdf")
        .and_then(|f| f.to_json_string())
        .expect("controller file");
    let mut ctl = Controller::from_json_str(&text).expect("controller");
    ctl.reset(&[0.0, 0.0]).expect("reset");
    let mut tau = [0.0; 2];
    g.bench_function("controller_step", |b| {
        b.iter(|| {
            let y = &ys[k & 63];
            k += 1;
            let flags = ctl
                .step(black_box(y), black_box(&qr), &mut tau)
                .expect("step");
            black_box((tau[0], flags));
        })
    });
    let scen = Scenario::for_design(format!("{root}/scenarios/t2_variant.toml"), &design)
        .expect("scenario");
    let setup = Setup {
        design: &design,
        lpv: &lpv,
        gains: &gains,
    };
    g.sample_size(10);
    g.bench_function("scenario_60s_complete_1khz", |b| {
        b.iter(|| {
            let r = simulate(
                setup,
                &scen,
                ControllerKind::Complete,
                &SimOptions::default(),
            )
            .expect("simulate");
            black_box(r.metrics.rmse_deg[0]);
        })
    });
    // The costliest kinds of `lpvkit reproduce`'s runs: the EKF (its
    // Jacobian by differences: 7 predictions of 2 RK4 steps per period),
    // and the paper-like plant (PAL's URDF, friction, servo, delay) with
    // PD + AC.
    g.bench_function("scenario_60s_ekf_1khz", |b| {
        b.iter(|| {
            let r = simulate(setup, &scen, ControllerKind::Ekf, &SimOptions::default())
                .expect("simulate");
            black_box(r.metrics.rmse_deg[0]);
        })
    });
    let pal = Scenario::for_design(format!("{root}/scenarios/pal_t2_variant.toml"), &design)
        .expect("paper-like scenario");
    g.bench_function("scenario_60s_paper_like_pd_ac_1khz", |b| {
        b.iter(|| {
            let r = simulate(setup, &pal, ControllerKind::PdAc, &SimOptions::default())
                .expect("simulate");
            black_box(r.metrics.rmse_deg[0]);
        })
    });
    g.finish();
}

#[path = "../../bench-support/thread_cpu_time.rs"]
#[macro_use]
mod cpu;

wall_and_cpu_main!(bench_all => "tiago_runtime");
