//! Loop-delay robustness of the shipped designs (docs/delay.md): the
//! delay-free design, and for `d = 1, 2` periods the two delay
//! compensations (`model.delay_compensation`): the predictor (the
//! delay-free gains on `x̂(k+d|k)`) and the controller LMIs solved on the
//! delay-augmented model (a synthesis that fails is printed with its error),
//! each against a plant that receives each torque `p` periods after the
//! measurement, `p ∈ {0, 1, 2}`.
//!
//! - TIAGo head (`designs/tiago_head.toml`): T.2 × F.2 and T.1 × F.3, seed 1,
//!   on the ideal plant (the design's URDF) and on the paper-like plant
//!   (`scenarios/pal_*.toml`: PAL's URDF, friction, effort limits, the servo
//!   PD inside the servo; its `[plant] delay` replaced by `p`); complete
//!   scheme, EKF variation and PD + AC: tracking RMSE per joint, the steps
//!   flagged RINGING and the seconds in saturation; then the delay sweep of
//!   `lpvkit synth` for each design.
//! - The arms (`designs/arm3.toml`, `designs/arm6.toml`, `--arms`): the hold
//!   scenarios with the complete scheme (every design), the EKF variation
//!   and PD + AC (the predictor designs): the worst joint error over the
//!   last second, and the sweep (arm6's synthesis takes about half a minute).
//!
//!   With `-- --pd-ac`, the head's PD + AC rows alone (no augmented
//!   synthesis; PD + AC does not use the law's gains).
//! - PD + AC's prediction of τ̂_F (`-- --prediction`): the hold, the shipped
//!   rule and other gains α and low-pass poles β
//!   (`lpv_runtime::baselines::DisturbancePrediction`) at design delay =
//!   plant delay `d = 1, 2` and one mismatched pair (design 1, plant 2), on
//!   the ideal plant (T.2 × F.2, T.1 × F.3), PAL's head with the
//!   controller's PD (`scenarios/pal_inertia_t2_variant.toml`,
//!   `scenarios/pal_friction_t2_variant.toml`) and the paper-like plant
//!   (`scenarios/pal_t2_variant.toml`, its delay set to `p`).
//! - Any design and hold scenario (`-- --arm DESIGN SCENARIO`, paths from
//!   the repository root): the same table, e.g. for the inertia-normalised
//!   design `lpvkit init --urdf models/arm6.urdf` writes.
//!
//! Run: `cargo run --release -p lpv-sim --example delay_robustness [-- --arms | --pd-ac | --prediction]`.

#![allow(clippy::print_stdout)]

use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::{
    prediction_gain, DisturbancePrediction, PREDICTION_INERTIA_RANGE, PREDICTION_RADIUS_MAX,
};
use lpv_runtime::delay::delay_sweep;
use lpv_runtime::gains::{DelayCompensation, GainSet, Provenance};
use lpv_runtime::StepFlags;
use lpv_sim::scenario::Scenario;
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions, SimResult};
use lpv_synth::{self as synth, SynthOptions};
use rayon::prelude::*;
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

/// The delay-free gains with the runtime built for `d` periods: the
/// predictor (its gains do not depend on `d`).
fn with_delay(gains: &GainSet, d: usize) -> GainSet {
    let mut g = gains.clone();
    g.plant.delay_periods = d;
    g.plant.delay_compensation = (d > 0).then_some(DelayCompensation::Predictor);
    g
}

/// A compared design: its label and its gains, or the synthesis error.
type Labelled = (String, Result<GainSet, String>);

/// The designs compared: `(label, gains)` for the delay-free design, and
/// for `d = 1, 2` the predictor and the augmented synthesis
/// (`model.delay_compensation = "augmented"`, unless `predictor_only`); a
/// synthesis that fails is kept with its error, so the table says so.
fn designs(
    design: &Design,
    model: &LpvModel,
    predictor_only: bool,
) -> Result<Vec<Labelled>, Error> {
    let g0 = certified(design, model)?;
    let mut out = vec![("0".to_string(), Ok(g0.clone()))];
    for d in 1..=2 {
        out.push((format!("{d} predictor"), Ok(with_delay(&g0, d))));
        if predictor_only {
            continue;
        }
        let mut dd = design.clone();
        dd.model.delay_periods = d;
        dd.model.delay_compensation = DelayCompensation::Augmented;
        out.push((
            format!("{d} augmented"),
            certified(&dd, model).map_err(|e| e.to_string()),
        ));
    }
    Ok(out)
}

fn ringing_steps(r: &SimResult) -> usize {
    let col = r.trace.column("flags").unwrap_or_default();
    col.iter()
        .filter(|b| StepFlags::from_bits_retain(**b as u64).contains(StepFlags::RINGING))
        .count()
}

/// One run, seed 1, with PD + AC's prediction of τ̂_F given (`None`: the
/// shipped rule).
fn run(
    design: &Design,
    model: &LpvModel,
    gains: &GainSet,
    scenario: &Scenario,
    kind: ControllerKind,
    plant_delay: usize,
    pd_ac_prediction: Option<DisturbancePrediction>,
) -> Result<SimResult, Error> {
    let opt = SimOptions {
        seed: 1,
        plant_delay,
        pd_ac_prediction,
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

fn sweep_lines(designs: &[(String, Result<GainSet, String>)]) -> Result<String, Error> {
    let mut s = String::new();
    for (label, g) in designs {
        let Ok(g) = g else {
            continue;
        };
        let m = delay_sweep(g, 6)?;
        let radii: Vec<String> = m
            .spectral_radius
            .iter()
            .map(|r| format!("{r:.4}"))
            .collect();
        s.push_str(&format!(
            "| {label} | {} | {} |\n",
            radii.join(", "),
            m.max_tolerated_periods
                .map_or("none".to_string(), |p| p.to_string()),
        ));
    }
    Ok(s)
}

/// One cell of the head's table: RMSE q1 / q2, ringing steps, saturation.
fn head_cell(r: Result<SimResult, Error>) -> String {
    cell(r, 2)
}

/// [`head_cell`] with `digits` decimals.
fn cell(r: Result<SimResult, Error>, digits: usize) -> String {
    match r {
        Ok(r) => {
            let e = &r.metrics.rmse_deg;
            let ring = ringing_steps(&r);
            let sat = r.metrics.saturation_s.iter().sum::<f64>();
            format!(
                "{:.digits$} / {:.digits$}{}{}",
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
    }
}

/// The head's table (only its PD + AC rows with `pd_ac_only`) and sweep.
fn head(root: &Path, pd_ac_only: bool) -> Result<(), Error> {
    let design = Design::from_file(root.join("designs/tiago_head.toml"))?;
    let model = LpvModel::from_design(&design)?;
    let all = designs(&design, &model, pd_ac_only)?;
    let jb = sim::joint_box(&design);
    println!("TIAGo head (designs/tiago_head.toml), seed 1; RMSE q1 / q2 in degrees; [n] = steps flagged RINGING; sat = seconds in saturation\n");
    for (label, g) in &all {
        if let Err(e) = g {
            println!("design d = {label}: synthesis failed: {e}\n");
        }
    }
    println!("| plant | scenario | controller | design d | plant p = 0 | p = 1 | p = 2 |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    // The paper-like scenario files state one period of delay in their
    // `[plant]`: it is set to 0 here so that `p` is the plant's whole delay.
    let mut rows = Vec::new();
    for (world, label, file) in [
        ("ideal", "T.2 × F.2", "scenarios/t2_variant.toml"),
        ("ideal", "T.1 × F.3", "scenarios/t1_half_sinus.toml"),
        ("paper-like", "T.2 × F.2", "scenarios/pal_t2_variant.toml"),
        (
            "paper-like",
            "T.1 × F.3",
            "scenarios/pal_t1_half_sinus.toml",
        ),
    ] {
        let mut scenario = Scenario::from_file(root.join(file), &jb)?;
        if let Some(p) = scenario.plant.as_mut() {
            p.delay = 0.0;
        }
        let kinds: &[ControllerKind] = if pd_ac_only {
            &[ControllerKind::PdAc]
        } else {
            &[
                ControllerKind::Complete,
                ControllerKind::Ekf,
                ControllerKind::PdAc,
            ]
        };
        for &kind in kinds {
            for (label_d, g) in &all {
                // PD + AC does not use K: its augmented rows are its predictor rows.
                if kind == ControllerKind::PdAc && label_d.ends_with("augmented") {
                    continue;
                }
                if let Ok(g) = g {
                    rows.push((world, label, scenario.clone(), kind, label_d.clone(), g));
                }
            }
        }
    }
    // The runs are independent: rayon's pool, printed in order.
    let lines: Vec<String> = rows
        .par_iter()
        .map(|(world, label, scenario, kind, label_d, g)| {
            let cells: Vec<String> = (0..=2)
                .map(|p| head_cell(run(&design, &model, g, scenario, *kind, p, None)))
                .collect();
            format!(
                "| {world} | {label} | {} | {label_d} | {} |",
                kind.name(),
                cells.join(" | ")
            )
        })
        .collect();
    for l in lines {
        println!("{l}");
    }
    println!("\ndelay sweep (lpvkit synth's `delay_margin`), spectral radius for plant delay p = 0 … 6:\n");
    println!("| design d | spectral radius, p = 0 … 6 | largest tolerated p ≥ d |");
    println!("| --- | --- | --- |");
    print!("{}", sweep_lines(&all)?);
    Ok(())
}

/// PD + AC's prediction of τ̂_F (module docs, `--prediction`): each
/// candidate `(α, β)` at each `(design d, plant p)` on each plant.
fn prediction(root: &Path) -> Result<(), Error> {
    let design = Design::from_file(root.join("designs/tiago_head.toml"))?;
    let model = LpvModel::from_design(&design)?;
    let g0 = certified(&design, &model)?;
    let jb = sim::joint_box(&design);
    let (lo, hi) = PREDICTION_INERTIA_RANGE;
    let rho = PREDICTION_RADIUS_MAX;
    let gain = |d: usize, beta: f64, span: usize| prediction_gain(d, beta, span, lo, hi, rho);
    println!("PD + AC, TIAGo head (designs/tiago_head.toml), seed 1; RMSE q1 / q2 in degrees; [n] = steps flagged RINGING; sat = seconds in saturation");
    println!(
        "rule: α(d) = the largest α whose loop radius ≤ max(hold's, {rho}) over r ∈ [{lo}, {hi}]; s = 2, β = 0: α(1) = {:.4}, α(2) = {:.4}; s = 2, β = 0.5: {:.4}, {:.4}; s = 1, β = 0: {:.4}, {:.4}\n",
        gain(1, 0.0, 2),
        gain(2, 0.0, 2),
        gain(1, 0.5, 2),
        gain(2, 0.5, 2),
        gain(1, 0.0, 1),
        gain(2, 0.0, 1),
    );
    let plants = [
        ("ideal T.2 × F.2", "scenarios/t2_variant.toml"),
        ("ideal T.1 × F.3", "scenarios/t1_half_sinus.toml"),
        (
            "PAL inertia T.2 × F.2",
            "scenarios/pal_inertia_t2_variant.toml",
        ),
        (
            "PAL + friction T.2 × F.2",
            "scenarios/pal_friction_t2_variant.toml",
        ),
        ("paper-like T.2 × F.2", "scenarios/pal_t2_variant.toml"),
    ];
    // (label, None = the shipped rule, Some((α, β, s)); α = NaN: the rule's α for β, s).
    type Candidate = (String, Option<(f64, f64, usize)>);
    let candidates: Vec<Candidate> = vec![
        ("hold".into(), Some((0.0, 0.0, 2))),
        ("shipped rule (s = 2, β = 0)".into(), None),
        ("s = 2, α = 0.25".into(), Some((0.25, 0.0, 2))),
        ("s = 2, α = 0.3".into(), Some((0.3, 0.0, 2))),
        ("s = 2, α = 0.35".into(), Some((0.35, 0.0, 2))),
        ("s = 2, α = 0.4".into(), Some((0.4, 0.0, 2))),
        ("s = 2, α = 0.45".into(), Some((0.45, 0.0, 2))),
        ("s = 2, α = 1".into(), Some((1.0, 0.0, 2))),
        ("s = 2, β = 0.5, rule".into(), Some((f64::NAN, 0.5, 2))),
        ("s = 2, β = 0.5, α = 1".into(), Some((1.0, 0.5, 2))),
        ("s = 1, α = 0.25".into(), Some((0.25, 0.0, 1))),
        ("s = 1, α = 1".into(), Some((1.0, 0.0, 1))),
    ];
    let pairs = [(1usize, 1usize), (2, 2), (1, 2)];
    let mut scenarios = Vec::new();
    for (label, file) in plants {
        let mut sc = Scenario::from_file(root.join(file), &jb)?;
        if let Some(p) = sc.plant.as_mut() {
            p.delay = 0.0;
        }
        scenarios.push((label, sc));
    }
    print!("| candidate | plant |");
    for (d, p) in pairs {
        print!(" d = {d}, p = {p} |");
    }
    println!("\n| --- | --- |{}", " --- |".repeat(pairs.len()));
    let mut rows = Vec::new();
    for (c, ab) in &candidates {
        for (label, sc) in &scenarios {
            rows.push((c.clone(), *ab, *label, sc));
        }
    }
    let lines: Vec<String> = rows
        .par_iter()
        .map(|(c, ab, label, sc)| {
            let cells: Vec<String> = pairs
                .iter()
                .map(|&(d, p)| {
                    let pred = ab.map(|(a, beta, span)| {
                        let alpha = if a.is_nan() { gain(d, beta, span) } else { a };
                        DisturbancePrediction {
                            delay: d,
                            alpha,
                            beta,
                            span,
                        }
                    });
                    cell(
                        run(
                            &design,
                            &model,
                            &with_delay(&g0, d),
                            sc,
                            ControllerKind::PdAc,
                            p,
                            pred,
                        ),
                        3,
                    )
                })
                .collect();
            format!("| {c} | {label} | {} |", cells.join(" | "))
        })
        .collect();
    for l in lines {
        println!("{l}");
    }
    Ok(())
}

/// The hold table's cells for plant delays `p = 0, 1, 2`: the worst joint
/// error over the last second (degrees) and the steps flagged RINGING.
fn hold_cells(
    design: &Design,
    model: &LpvModel,
    g: &GainSet,
    scenario: &Scenario,
    kind: ControllerKind,
) -> Vec<String> {
    let q_ref = &scenario.initial_q;
    (0..=2)
        .map(|p| match run(design, model, g, scenario, kind, p, None) {
            Ok(r) => {
                let t = r.trace.column("t").unwrap_or_default();
                let t_end = t.last().copied().unwrap_or(0.0);
                let mut worst = 0.0f64;
                for (i, q_ref_i) in q_ref.iter().enumerate() {
                    let q = r.trace.column(&format!("q{}", i + 1)).unwrap_or_default();
                    for (k, v) in q.iter().enumerate() {
                        if t[k] >= t_end - 1.0 {
                            worst = worst.max((v - q_ref_i).abs());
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
        })
        .collect()
}

/// The hold table and the sweep of the design file `design_file` on the
/// scenario file `scenario_file` (paths relative to the repository root).
fn arm(root: &Path, design_file: &str, scenario_file: &str) -> Result<(), Error> {
    let name = design_file;
    let design = Design::from_file(root.join(design_file))?;
    let model = LpvModel::from_design(&design)?;
    let all = designs(&design, &model, false)?;
    let scenario = Scenario::for_design(root.join(scenario_file), &design)?;
    println!("\n{name} on {scenario_file}: complete scheme; worst joint error over the last second, degrees; [n] = RINGING steps\n");
    println!("| design d | plant p = 0 | p = 1 | p = 2 |");
    println!("| --- | --- | --- | --- |");
    for (d, g) in &all {
        let g = match g {
            Ok(g) => g,
            Err(e) => {
                println!("| {d} | synthesis failed: {e} | | |");
                continue;
            }
        };
        println!(
            "| {d} | {} |",
            hold_cells(&design, &model, g, &scenario, ControllerKind::Complete).join(" | ")
        );
    }
    // The baselines that share the runtime (predictor designs: PD + AC does
    // not use the law's gains).
    println!("\n{name} on {scenario_file}: the EKF variation and PD + AC, same measure\n");
    println!("| controller | design d | plant p = 0 | p = 1 | p = 2 |");
    println!("| --- | --- | --- | --- | --- |");
    for kind in [ControllerKind::Ekf, ControllerKind::PdAc] {
        for (d, g) in &all {
            let Ok(g) = g else {
                continue;
            };
            if d.ends_with("augmented") {
                continue;
            }
            let cells = hold_cells(&design, &model, g, &scenario, kind);
            println!("| {} | {d} | {} |", kind.name(), cells.join(" | "));
        }
    }
    println!("\ndelay sweep of {name}'s gains:\n");
    println!("| design d | spectral radius, p = 0 … 6 | largest tolerated p ≥ d |");
    println!("| --- | --- | --- |");
    print!("{}", sweep_lines(&all)?);
    Ok(())
}

fn main() -> Result<(), Error> {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."));
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--arms") {
        arm(root, "designs/arm3.toml", "scenarios/arm3_hold.toml")?;
        arm(root, "designs/arm6.toml", "scenarios/arm6_hold.toml")?;
    } else if let Some(i) = args.iter().position(|a| a == "--arm") {
        // `--arm DESIGN SCENARIO`, relative to the repository root (e.g. a
        // design written by `lpvkit init --urdf models/arm6.urdf`).
        let (Some(d), Some(s)) = (args.get(i + 1), args.get(i + 2)) else {
            return Err("usage: --arm DESIGN SCENARIO".into());
        };
        arm(root, d, s)?;
    } else if args.iter().any(|a| a == "--prediction") {
        prediction(root)?;
    } else {
        head(root, args.iter().any(|a| a == "--pd-ac"))?;
    }
    Ok(())
}
