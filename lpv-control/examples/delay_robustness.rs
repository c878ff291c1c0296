//! Loop-delay robustness of the shipped designs (README, "Loop delay"): the
//! certified gains of a design, run with the runtime built for a design
//! delay `d` (the design's `model.delay`; the gains do not depend on it,
//! `lpv_control::delay`) against a plant that receives each torque `p`
//! periods after the measurement, for `d, p ∈ {0, 1, 2}`.
//!
//! - TIAGo head (`designs/tiago_head.toml`): T.2 × F.2 and T.1 × F.3, seed 1,
//!   complete scheme, EKF variation and PD + AC: tracking RMSE per joint and
//!   the steps flagged RINGING; then the delay sweep of `lpvkit synth` for
//!   each design delay.
//! - The arms (`designs/arm3.toml`, `designs/arm6.toml`, `--arms`): the hold
//!   scenarios with the complete scheme: the worst joint error over the last
//!   second, and the sweep (arm6's synthesis takes about half a minute).
//!
//! Run: `cargo run --release -p lpv-control --example delay_robustness [-- --arms]`.

#![allow(clippy::print_stdout)]

use lpv_control::delay::delay_sweep;
use lpv_control::gains::{GainSet, Provenance};
use lpv_control::runtime::StepFlags;
use lpv_control::scenario::Scenario;
use lpv_control::sim::{self, ControllerKind, Setup, SimOptions, SimResult};
use lpv_control::synth::{self, SynthOptions};
use lpv_model::{Design, LpvModel};
use std::path::Path;

type Error = Box<dyn std::error::Error>;

fn certified(design: &Design, model: &LpvModel) -> Result<GainSet, Error> {
    let provenance = Provenance {
        lpvkit_version: env!("CARGO_PKG_VERSION").into(),
        design_hash: String::new(),
        design_file: design.path.display().to_string(),
        seed: None,
    };
    let out = synth::synthesize(design, model, provenance, &SynthOptions::default())?;
    out.require_certified()?;
    Ok(out.gains)
}

fn with_delay(gains: &GainSet, d: usize) -> GainSet {
    let mut g = gains.clone();
    g.plant.delay_periods = d;
    g
}

fn ringing_steps(r: &SimResult) -> usize {
    let col = r.trace.column("flags").unwrap_or_default();
    col.iter()
        .filter(|b| StepFlags::from_bits(**b as u64).contains(StepFlags::RINGING))
        .count()
}

fn run(
    design: &Design,
    model: &LpvModel,
    gains: &GainSet,
    scenario: &Scenario,
    kind: ControllerKind,
    plant_delay: usize,
) -> Result<SimResult, Error> {
    let opt = SimOptions {
        seed: 1,
        plant_delay,
        ..SimOptions::default()
    };
    Ok(sim::simulate(
        Setup {
            design,
            lpv: model,
            gains,
        },
        scenario,
        kind,
        &opt,
    )?)
}

fn sweep_line(gains: &GainSet) -> Result<String, Error> {
    let mut s = String::new();
    for d in 0..=2 {
        let m = delay_sweep(&with_delay(gains, d), 6)?;
        let radii: Vec<String> = m
            .spectral_radius
            .iter()
            .map(|r| format!("{r:.4}"))
            .collect();
        s.push_str(&format!(
            "design d = {d}: tolerates {} (spectral radius for p = 0, 1, …: {})\n",
            m.max_tolerated_periods
                .map_or("nothing".to_string(), |p| format!("p ≤ {p}")),
            radii.join(", ")
        ));
    }
    Ok(s)
}

fn head(root: &Path) -> Result<(), Error> {
    let design = Design::from_file(root.join("designs/tiago_head.toml"))?;
    let model = LpvModel::from_design(&design)?;
    let gains = certified(&design, &model)?;
    let jb = sim::joint_box(&design);
    println!("TIAGo head (designs/tiago_head.toml), seed 1; RMSE q1 / q2 in degrees; [n] = steps flagged RINGING\n");
    println!("| scenario | controller | design d | plant p = 0 | p = 1 | p = 2 |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (label, file) in [
        ("T.2 × F.2", "scenarios/t2_variant.toml"),
        ("T.1 × F.3", "scenarios/t1_half_sinus.toml"),
    ] {
        let scenario = Scenario::from_file(root.join(file), &jb)?;
        for kind in [
            ControllerKind::Complete,
            ControllerKind::Ekf,
            ControllerKind::PdAc,
        ] {
            for d in 0..=2 {
                let g = with_delay(&gains, d);
                let mut cells = Vec::new();
                for p in 0..=2 {
                    let cell = match run(&design, &model, &g, &scenario, kind, p) {
                        Ok(r) => {
                            let e = &r.metrics.rmse_deg;
                            let ring = ringing_steps(&r);
                            let sat = r.metrics.saturation_s.iter().sum::<f64>();
                            format!(
                                "{:.2} / {:.2}{}{}",
                                e[0],
                                e[1],
                                if ring > 0 {
                                    format!(" [{ring}]")
                                } else {
                                    String::new()
                                },
                                if sat > 1.0 {
                                    format!(" sat {sat:.0} s")
                                } else {
                                    String::new()
                                }
                            )
                        }
                        Err(e) => format!("error: {e}"),
                    };
                    cells.push(cell);
                }
                println!(
                    "| {label} | {} | {d} | {} |",
                    kind.name(),
                    cells.join(" | ")
                );
            }
        }
    }
    println!("\ndelay sweep of the head's gains (lpvkit synth):");
    print!("{}", sweep_line(&gains)?);
    Ok(())
}

fn arm(root: &Path, name: &str) -> Result<(), Error> {
    let design = Design::from_file(root.join(format!("designs/{name}.toml")))?;
    let model = LpvModel::from_design(&design)?;
    let gains = certified(&design, &model)?;
    let scenario = Scenario::from_file(
        root.join(format!("scenarios/{name}_hold.toml")),
        &sim::joint_box(&design),
    )?;
    let q_ref = scenario.initial_q.clone();
    println!("\n{name}: complete scheme, hold scenario; worst joint error over the last second, degrees; [n] = RINGING steps\n");
    println!("| design d | plant p = 0 | p = 1 | p = 2 |");
    println!("| --- | --- | --- | --- |");
    for d in 0..=2 {
        let g = with_delay(&gains, d);
        let mut cells = Vec::new();
        for p in 0..=2 {
            let cell = match run(&design, &model, &g, &scenario, ControllerKind::Complete, p) {
                Ok(r) => {
                    let n = q_ref.len();
                    let t = r.trace.column("t").unwrap_or_default();
                    let t_end = t.last().copied().unwrap_or(0.0);
                    let mut worst = 0.0f64;
                    for i in 0..n {
                        let q = r.trace.column(&format!("q{}", i + 1)).unwrap_or_default();
                        for (k, v) in q.iter().enumerate() {
                            if t[k] >= t_end - 1.0 {
                                worst = worst.max((v - q_ref[i]).abs());
                            }
                        }
                    }
                    let ring = ringing_steps(&r);
                    format!(
                        "{:.3}{}",
                        worst.to_degrees(),
                        if ring > 0 {
                            format!(" [{ring}]")
                        } else {
                            String::new()
                        }
                    )
                }
                Err(e) => format!("error: {e}"),
            };
            cells.push(cell);
        }
        println!("| {d} | {} |", cells.join(" | "));
    }
    println!("\ndelay sweep of {name}'s gains:");
    print!("{}", sweep_line(&gains)?);
    Ok(())
}

fn main() -> Result<(), Error> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let arms = std::env::args().any(|a| a == "--arms");
    if arms {
        arm(root, "arm3")?;
        arm(root, "arm6")?;
    } else {
        head(root)?;
    }
    Ok(())
}
