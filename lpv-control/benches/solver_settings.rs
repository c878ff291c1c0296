//! Clarabel's settings and KKT backend on the TIAGo head's syntheses: for
//! each setting, each problem of the design (the RUIO with its self-scaling
//! solves, the shifting controller, the fast and slow static controllers) is
//! built, solved, verified and certified, and the table gives its thread
//! CPU time (minimum over the runs), interior-point iterations, γ and
//! whether it is certified. This is the measurement behind the defaults of
//! `lmi_core::SolverSettings` (README, "Performance").
//!
//! Run: `nice -n 10 cargo bench -p lpv-control --bench solver_settings`
//! (`-- --runs N`, default 2; `-- --only NAME` for one setting).

use lmi_core::{DirectSolveMethod, SolverSettings};
use lpv_control::synth::{self, synthesize_controller, synthesize_ruio, SynthOptions};
use lpv_model::{Design, LpvModel};

/// CPU time of the calling thread, s.
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; the clock id is a constant
    // supported by Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn variants() -> Vec<(&'static str, SolverSettings)> {
    let base = SolverSettings::default();
    let q = SolverSettings {
        direct_solve_method: DirectSolveMethod::Qdldl,
        ..base.clone()
    };
    let f = SolverSettings {
        direct_solve_method: DirectSolveMethod::Faer,
        ..base.clone()
    };
    vec![
        ("default", base.clone()),
        ("qdldl", q.clone()),
        (
            "qdldl, no chordal",
            SolverSettings {
                chordal_decomposition: false,
                ..q.clone()
            },
        ),
        ("faer", f.clone()),
        (
            "faer, no chordal",
            SolverSettings {
                chordal_decomposition: false,
                ..f.clone()
            },
        ),
        (
            "faer, 2 threads",
            SolverSettings {
                max_threads: 2,
                ..f.clone()
            },
        ),
        (
            "faer, no equilibration",
            SolverSettings {
                equilibrate: false,
                ..f.clone()
            },
        ),
        (
            "faer, static reg. 1e-7",
            SolverSettings {
                static_regularization: Some(1e-7),
                ..f.clone()
            },
        ),
        (
            "faer, no presolve",
            SolverSettings {
                presolve: false,
                ..f.clone()
            },
        ),
        (
            "faer, no iter. refinement",
            SolverSettings {
                iterative_refinement: false,
                ..f.clone()
            },
        ),
        (
            "faer, tolerances 1e-7",
            SolverSettings {
                tol_gap_abs: 1e-7,
                tol_gap_rel: 1e-7,
                tol_feas: 1e-7,
                ..f
            },
        ),
    ]
}

#[allow(clippy::print_stdout)]
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let runs: usize = arg("--runs").and_then(|v| v.parse().ok()).unwrap_or(2);
    let only = arg("--only");
    let path = format!("{}/../designs/tiago_head.toml", env!("CARGO_MANIFEST_DIR"));
    let d = Design::from_file(path).expect("design");
    let m = LpvModel::from_design(&d).expect("model");
    let opts = SynthOptions::default();
    let dp = synth::design_problems(&d, &m, &opts).expect("problems");
    println!("TIAGo head, {runs} run(s) per cell, thread CPU time (min over the runs)");
    println!("| setting | problem | CPU s | iterations | γ | certified |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let names = [
        "ruio (all solves)",
        "shifting",
        "static_fast",
        "static_slow",
    ];
    for (name, settings) in variants() {
        if only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let mut total = 0.0;
        for (problem, pname) in names.iter().enumerate() {
            let mut best = f64::INFINITY;
            let mut cell = String::new();
            for _ in 0..runs {
                let c0 = thread_cpu();
                let r = match problem {
                    0 => synthesize_ruio(&dp.plant, &dp.ruio, &settings, &opts.tol)
                        .map(|r| (r.solve.iterations, r.gamma, r.certificate.certified)),
                    k => {
                        let spec = if k == 1 {
                            &dp.controller
                        } else {
                            &dp.statics[k - 2]
                        };
                        synthesize_controller(&dp.plant, spec, dp.ts, &settings, &opts.tol)
                            .map(|c| (c.solve.iterations, c.gamma, c.certificate.certified))
                    }
                };
                best = best.min(thread_cpu() - c0);
                cell = match r {
                    Ok((it, g, cert)) => {
                        format!("{it} | {g:.6e} | {}", if cert { "yes" } else { "NO" })
                    }
                    Err(e) => format!("— | failed: {e} | NO"),
                };
            }
            total += best;
            println!("| {name} | {pname} | {best:.3} | {cell} |");
        }
        println!("| {name} | **all four** | **{total:.3}** | | | |");
    }
}
