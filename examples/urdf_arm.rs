//! A 3-DoF arm from its URDF to certified gains and a closed loop.
//!
//! `cargo run --release --example urdf_arm`
//!
//! 1. Load `designs/arm3.toml` (models/arm3.urdf, automatic scheduling
//!    reduced to a few parameters) and build its polytopic LPV model.
//! 2. Synthesise the RUIO and the LQR controller and check every certificate.
//! 3. Hold a pose while a 1 kg mass hangs at the tool, with the complete
//!    scheme (RUIO + disturbance observer + LQR + compensation) and with the
//!    joint PD alone; print the steady pose error of both.
//!
//! Exits non-zero if a certificate or the pose check fails.
#![allow(clippy::print_stdout, clippy::print_stderr)]

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::Provenance;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions};
use lpv_synth::{self as synth, SynthOptions};
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    match run() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<bool, Box<dyn std::error::Error>> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/arm3.toml");

    // 1. Design and model.
    let design = Design::from_file(&path)?;
    let model = LpvModel::from_design(&design)?;
    let r = &model.report;
    println!(
        "model: {} joints, {} scheduling parameters, {} vertices",
        model.n_joints, r.n_params, r.n_vertices
    );
    if let Some(red) = &r.reduction {
        println!(
            "reduction ({}): {} of {} parameters; over the state box ({} fresh samples)",
            red.method, red.kept, red.full_params, red.samples
        );
        println!(
            "  |A_red - A|/|A| max {:.3}, RMS {:.3};  |B_red - B|/|B| max {:.3}, RMS {:.3}",
            red.a_rel_max, red.a_rel_rms, red.b_rel_max, red.b_rel_rms
        );
        println!(
            "  |qdd_red - qdd|/|qdd| max {:.3}, RMS {:.3} (max {:.2} rad/s^2)",
            red.qdd_rel_max, red.qdd_rel_rms, red.qdd_abs_max
        );
    }

    // 2. Synthesis and certificates.
    let t0 = std::time::Instant::now();
    let out = synth::synthesize(
        &design,
        &model,
        Provenance {
            lpvkit_version: env!("CARGO_PKG_VERSION").into(),
            design_hash: String::new(),
            design_file: "designs/arm3.toml".into(),
            seed: None,
        },
        &SynthOptions::default(),
    )?;
    println!(
        "synthesis: {:.1} s, gamma_o = {:.3e}, gamma_c = {:.3e}",
        t0.elapsed().as_secs_f64(),
        out.gains.observer.gamma,
        out.gains.controller.gamma
    );
    let mut ok = true;
    for c in &out.gains.certificates {
        println!(
            "  certificate {:<14} {}",
            c.problem,
            if c.certified { "certified" } else { "FAILED" }
        );
        for m in synth::failures(c) {
            println!("    failing: {} ({:.3e})", m.label, m.value);
        }
        ok &= c.certified;
    }

    // 3. Hold a pose under a tip mass: complete scheme vs joint PD.
    // Hold q = (0.3, 0.5, -0.8) rad; from t = 2 s a 1 kg mass (9.81 N down)
    // hangs at the tool, ramped in over 0.5 s; the arm starts at rest there.
    let scenario = Scenario::for_design(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/arm3_hold.toml"),
        &design,
    )?;
    let setup = Setup {
        design: &design,
        lpv: &model,
        gains: &out.gains,
    };
    let q_ref = [0.3, 0.5, -0.8];
    let mut errs = vec![];
    for kind in [ControllerKind::Complete, ControllerKind::Pd] {
        let res = sim::simulate(setup, &scenario, kind, &SimOptions::default())?;
        let before = pose_error(&res.trace, &q_ref, 1.0, 2.0);
        let after = pose_error(&res.trace, &q_ref, 7.0, 8.0);
        println!(
            "{:<9} pose error (max over joints): {:.4} deg before the mass, {:.4} deg with it (last second)",
            kind.name(),
            before.to_degrees(),
            after.to_degrees()
        );
        errs.push(after);
    }
    let holds = errs[0] < 0.2f64.to_radians() && errs[1] > 20.0 * errs[0];
    println!(
        "complete scheme holds the pose and PD does not: {}",
        if holds { "yes" } else { "NO" }
    );
    Ok(ok && holds)
}

/// Max over joints of the mean |q_i − q_ref,i| over `t ∈ [t0, t1)`, rad.
fn pose_error(trace: &sim::Trace, q_ref: &[f64], t0: f64, t1: f64) -> f64 {
    let t = trace.column("t").unwrap_or_default();
    let mut worst: f64 = 0.0;
    for (i, qr) in q_ref.iter().enumerate() {
        let q = trace.column(&format!("q{}", i + 1)).unwrap_or_default();
        let (s, k) = t
            .iter()
            .zip(&q)
            .filter(|(ti, _)| **ti >= t0 && **ti < t1)
            .fold((0.0, 0usize), |(s, k), (_, qi)| {
                (s + (qi - qr).abs(), k + 1)
            });
        worst = worst.max(if k > 0 { s / k as f64 } else { f64::INFINITY });
    }
    worst
}
