//! Clarabel's settings on the TIAGo head's two largest problems (issue 17,
//! lever 3): the RUIO (Polya r = 5 with the disc, per-vertex E, its
//! self-scaled solves) and the shifting controller (Polya r = 3, four
//! regions), each solved once per setting on this thread.
//!
//! For every setting it prints the thread CPU time (`CLOCK_THREAD_CPUTIME_ID`:
//! the time this thread ran, which stays meaningful on a shared machine),
//! Clarabel's iterations, γ and its relative difference from the defaults'
//! γ, and whether lmi-core's verification certified the point. A setting
//! pays only if it is faster on both problems and certified with γ within
//! 1e-3 of the defaults'.
//!
//! Not a criterion bench: one solve per case (the whole sweep takes about a
//! minute of CPU); it prints a table.
//!
//! One warm-up solve of each problem comes first (the first matrix product
//! on a thread makes faer's gemm set up its thread-local buffer).
//!
//! Run: `cargo bench --bench solver_settings`; `SOLVER_SETTINGS_REPEAT=<k>`
//! solves each case k times, round robin over the cases, and keeps the least
//! CPU time of each (default 3).

#![allow(clippy::print_stdout, clippy::print_stderr, missing_docs)]

use lmi_core::{DirectSolveMethod, SolverSettings};
use lpv_model::{Design, LpvModel};
use lpv_synth::{self as synth, synthesize_controller, synthesize_ruio, SynthOptions};

#[path = "../bench-support/thread_clock.rs"]
mod thread_clock;

/// CPU seconds of the calling thread.
fn thread_cpu_s() -> f64 {
    thread_clock::thread_cpu_ns() as f64 * 1e-9
}

/// One measured solve: CPU s, iterations, γ, certified (or the error).
type Outcome = Result<(f64, u32, f64, bool), String>;

fn main() {
    let path = format!("{}/designs/tiago_head.toml", env!("CARGO_MANIFEST_DIR"));
    let d = Design::from_file(&path).expect("design");
    let m = LpvModel::from_design(&d).expect("model");
    let opts = SynthOptions::default();
    let dp = synth::design_problems(&d, &m, &opts).expect("problems");
    let repeat: usize = std::env::var("SOLVER_SETTINGS_REPEAT")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3)
        .max(1);

    let base = opts.settings.clone();
    let with = |f: &dyn Fn(&mut SolverSettings)| {
        let mut s = base.clone();
        f(&mut s);
        s
    };
    let cases: Vec<(&str, SolverSettings)> = vec![
        (
            "defaults (tolerances 1e-8, equilibration, chordal, QDLDL)",
            base.clone(),
        ),
        (
            "no chordal decomposition",
            with(&|s| s.chordal_decomposition = false),
        ),
        ("no equilibration", with(&|s| s.equilibrate = false)),
        (
            "equilibration 3 passes",
            with(&|s| s.equilibrate_max_iter = 3),
        ),
        (
            "equilibration 25 passes",
            with(&|s| s.equilibrate_max_iter = 25),
        ),
        ("no presolve", with(&|s| s.presolve = false)),
        (
            "no iterative refinement",
            with(&|s| s.iterative_refinement = false),
        ),
        (
            "static regularisation 1e-7",
            with(&|s| s.static_regularization = Some(1e-7)),
        ),
        (
            "static regularisation 1e-10",
            with(&|s| s.static_regularization = Some(1e-10)),
        ),
        (
            "tolerances 1e-7 (gap, feasibility)",
            with(&|s| {
                s.tol_gap_abs = 1e-7;
                s.tol_gap_rel = 1e-7;
                s.tol_feas = 1e-7;
            }),
        ),
        (
            "tolerances 1e-6 (gap, feasibility)",
            with(&|s| {
                s.tol_gap_abs = 1e-6;
                s.tol_gap_rel = 1e-6;
                s.tol_feas = 1e-6;
            }),
        ),
        (
            "no iterative refinement, equilibration 3 passes",
            with(&|s| {
                s.iterative_refinement = false;
                s.equilibrate_max_iter = 3;
            }),
        ),
        (
            "direct_solve_method = faer",
            with(&|s| s.direct_solve_method = DirectSolveMethod::Faer),
        ),
    ];

    let ruio_once = |s: &SolverSettings| -> Outcome {
        let t = thread_cpu_s();
        let r = synthesize_ruio(&dp.plant, &dp.ruio, s, &opts.tol).map_err(|e| e.to_string())?;
        Ok((
            thread_cpu_s() - t,
            r.solve.iterations,
            r.gamma,
            r.certificate.certified,
        ))
    };
    let ctl_once = |s: &SolverSettings| -> Outcome {
        let t = thread_cpu_s();
        let k = synthesize_controller(&dp.plant, &dp.controller, dp.ts, s, &opts.tol)
            .map_err(|e| e.to_string())?;
        Ok((
            thread_cpu_s() - t,
            k.solve.iterations,
            k.gamma,
            k.certificate.certified,
        ))
    };
    // Round robin over the cases, `repeat` rounds, the least CPU time of
    // each case kept (the machine's load drifts; interleaving spreads it).
    let keep_min = |best: &mut Option<Outcome>, r: Outcome| {
        let replace = match (&*best, &r) {
            (None, _) => true,
            (Some(Ok(b)), Ok(n)) => n.0 < b.0,
            _ => false,
        };
        if replace {
            *best = Some(r);
        }
    };
    // Warm-up.
    let _ = ruio_once(&base);
    let _ = ctl_once(&base);
    let mut results: Vec<(Option<Outcome>, Option<Outcome>)> = vec![(None, None); cases.len()];
    for _ in 0..repeat {
        for ((_, s), (r, c)) in cases.iter().zip(results.iter_mut()) {
            keep_min(r, ruio_once(s));
            keep_min(c, ctl_once(s));
        }
    }
    let mut reference: Option<(f64, f64)> = None;
    println!(
        "| setting | RUIO CPU s | RUIO iterations | γ_o (rel. diff.) | shifting CPU s | shifting iterations | γ_c (rel. diff.) |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    for ((name, _), (ruio, ctl)) in cases.iter().zip(results) {
        let (Some(ruio), Some(ctl)) = (ruio, ctl) else {
            continue;
        };
        if reference.is_none() {
            if let (Ok(r), Ok(c)) = (&ruio, &ctl) {
                reference = Some((r.2, c.2));
            }
        }
        let cell = |o: &Outcome, g0: Option<f64>| match o {
            Ok((cpu, it, g, cert)) => format!(
                "{cpu:.2} | {it} | {g:.6e} ({}){}",
                g0.map_or("—".into(), |g0| format!(
                    "{:.1e}",
                    (g - g0).abs() / g0.abs()
                )),
                if *cert { "" } else { ", NOT CERTIFIED" }
            ),
            Err(e) => format!("— | — | failed: {e}"),
        };
        println!(
            "| {name} | {} | {} |",
            cell(&ruio, reference.map(|r| r.0)),
            cell(&ctl, reference.map(|r| r.1))
        );
    }
}
