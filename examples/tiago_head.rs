//! The paper's pipeline in code, top to bottom: the TIAGo head's design file
//! and URDF → the polytopic LPV model (Sec. 2) → LMI synthesis of the optimal
//! RUIO and the shifting LQR controller (Secs. 4, 5), verified a posteriori →
//! one closed-loop run of scenario T.2 × F.1 (curve references, a 1 kg mass
//! on the tilt link from 25 s to 35 s) with the complete scheme (Sec. 6).
//!
//! Run: `cargo run --release --example tiago_head`. Exits non-zero if a
//! certificate fails or the run does not track.

#![allow(clippy::print_stdout)]

use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::Provenance;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions};
use lpv_synth::{self as synth, SynthOptions};
use sha2::{Digest, Sha256};
use std::path::Path;

type Error = Box<dyn std::error::Error>;

fn main() -> Result<(), Error> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));

    // 1. The design file names the URDF, the state box, the scheduling (Eq. 4)
    //    and the tuning (Tables 2-4).
    let design_path = root.join("designs/tiago_head.toml");
    let design = Design::from_file(&design_path)?;
    println!(
        "robot: {} joints ({}), Ts = {} s",
        design.n_joints(),
        design.robot.model.joint_names().join(", "),
        design.model.ts
    );

    // 2. The polytopic LPV model: scheduling bounds over the box, 2^nΦ vertices, ZOH.
    let model = LpvModel::from_design(&design)?;
    for p in &model.params {
        println!(
            "  {} = {}  in [{:.4e}, {:.4e}]",
            p.name, p.expr, p.min, p.max
        );
    }
    println!(
        "LPV model: {} vertices, max relative interpolation error {:.2e}",
        model.vertices.len(),
        model.exactness.continuous_max_rel
    );

    // 3. LMI synthesis (Clarabel) of the RUIO and the shifting controller, each
    //    verified with an independent eigen-decomposition.
    let hash = Sha256::digest(design.source_text.as_bytes());
    let provenance = Provenance {
        lpvkit_version: env!("CARGO_PKG_VERSION").to_string(),
        design_hash: hash.iter().map(|b| format!("{b:02x}")).collect(),
        design_file: design_path.display().to_string(),
        seed: None,
    };
    let out = synth::synthesize(&design, &model, provenance, &SynthOptions::default())?;
    let g = &out.gains;
    println!(
        "RUIO: gamma_o = {:.4e}, disc sigma = {:.4}, rho = {:.4}",
        g.observer.gamma, g.observer.region.sigma, g.observer.region.rho
    );
    println!(
        "shifting controller: gamma_c = {:.4e}, {} regions; observer/controller speed {:.1}",
        g.controller.gamma,
        g.controller.regions.len(),
        out.speed_ratio
    );
    for c in &g.certificates {
        println!(
            "  certificate {:<12} {} (worst LMI eigenvalue {:+.2e})",
            c.problem,
            if c.certified { "ok" } else { "FAILED" },
            c.worst_lmi
        );
    }
    out.require_certified()?;

    // 4. One closed-loop run against the nonlinear dynamics: T.2 references,
    //    F.1 mass force, the complete scheme (RUIO + disturbance observer +
    //    shifting LQR + active compensation).
    let scenario = Scenario::for_design(root.join("scenarios/t2_mass.toml"), &design)?;
    let setup = Setup {
        design: &design,
        lpv: &model,
        gains: &out.gains,
    };
    let run = sim::simulate(
        setup,
        &scenario,
        ControllerKind::Complete,
        &SimOptions::default(),
    )?;
    let m = &run.metrics;
    println!(
        "{} with the complete scheme ({:.0} s): RMSE q1 {:.3} deg, q2 {:.3} deg; saturated {:.2} s",
        scenario.name,
        m.duration_s,
        m.rmse_deg[0],
        m.rmse_deg[1],
        m.saturation_s.iter().sum::<f64>()
    );
    // The references sweep up to 0.7 of the joint range; a loop that tracks
    // stays far below that (the run above: about 1 deg).
    if m.rmse_deg.iter().any(|e| !(e.is_finite() && *e < 5.0)) {
        return Err("the closed loop does not track (RMSE >= 5 deg)".into());
    }
    Ok(())
}
