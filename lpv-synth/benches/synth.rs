//! Speed of the TIAGo syntheses: build + solve + verify (+ gain extraction
//! and pole checks) of the RUIO (Polya r = 5) and of the shifting controller
//! (Polya r = 3, four regions), with the time inside Clarabel reported
//! beside it (criterion measures the whole; the Clarabel share is printed
//! from the solver's own timings of one extra run per problem).
//!
//! Run: `cargo bench -p lpv-synth --bench synth`.

use criterion::{criterion_group, criterion_main, Criterion};
use lpv_model::{Design, LpvModel};
use lpv_synth::{self as synth, synthesize_controller, synthesize_ruio, SolveInfo, SynthOptions};
use std::hint::black_box;
use std::time::{Duration, Instant};

fn load() -> (Design, LpvModel) {
    let path = format!("{}/../designs/tiago_head.toml", env!("CARGO_MANIFEST_DIR"));
    let d = Design::from_file(path).expect("design");
    let m = LpvModel::from_design(&d).expect("model");
    (d, m)
}

#[allow(clippy::print_stderr)]
fn share(name: &str, total: Duration, s: &SolveInfo) {
    let inside = s.setup_time + s.solve_time;
    let total = total.as_secs_f64();
    eprintln!(
        "{name}: total {:.1} ms; Clarabel setup+solve {:.1} ms (Clarabel's own time {:.1} ms, {} iterations); \
         outside Clarabel {:.1} ms = {:.1} % (build {:.1} ms, lowering {:.1} ms, verify {:.1} ms)",
        total * 1e3,
        inside * 1e3,
        s.clarabel_time * 1e3,
        s.iterations,
        (total - inside) * 1e3,
        100.0 * (total - inside) / total,
        s.build_time * 1e3,
        s.model_time * 1e3,
        s.verify_time * 1e3,
    );
}

fn bench(c: &mut Criterion) {
    let (d, m) = load();
    let opts = SynthOptions::default();
    let dp = synth::design_problems(&d, &m, &opts).expect("problems");

    // One timed run each for the Clarabel share.
    let t = Instant::now();
    let r = synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol).expect("ruio");
    share("ruio (Polya r = 5)", t.elapsed(), &r.solve);
    let t = Instant::now();
    let k = synthesize_controller(&dp.plant, &dp.controller, dp.ts, &opts.settings, &opts.tol)
        .expect("controller");
    share(
        "shifting controller (Polya r = 3, 4 regions)",
        t.elapsed(),
        &k.solve,
    );

    let mut g = c.benchmark_group("synth");
    g.sample_size(20);
    g.bench_function("ruio_polya5_build_solve_verify", |b| {
        b.iter(|| {
            black_box(
                synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol).expect("ruio"),
            )
        })
    });
    g.bench_function("shifting_polya3_4regions_build_solve_verify", |b| {
        b.iter(|| {
            black_box(
                synthesize_controller(&dp.plant, &dp.controller, dp.ts, &opts.settings, &opts.tol)
                    .expect("ctl"),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
