//! Speed of the run-time pieces a control step calls every Ts: Φ(q, q̇) for
//! the TIAGo head (the paper's user embedding and the automatic one), the
//! weights μ(Φ), the gravity term g(x); and, for reference, building the model.
//!
//! Run: `cargo bench -p lpv-model --bench scheduling`. Two groups:
//! `tiago_head` in wall-clock time (criterion's default) and, on Linux,
//! `tiago_head_cpu` in thread CPU time (`CLOCK_THREAD_CPUTIME_ID`), which does
//! not count the time the thread is descheduled on a shared machine.

use criterion::measurement::Measurement;
use criterion::Criterion;
use lpv_model::{Design, LpvModel};
use std::hint::black_box;

fn designs() -> (Design, Design) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../designs/tiago_head.toml");
    let text = std::fs::read_to_string(path).expect("designs/tiago_head.toml");
    let user = Design::from_file(path).expect("head design");
    let t = text.replace("mode = \"user\"", "mode = \"auto\"");
    let (a, b) = (
        t.find("param = [").expect("param"),
        t.find("[scheduling.bounds]").expect("bounds"),
    );
    let auto_text = format!("{}{}", &t[..a], &t[b..]);
    let auto = Design::from_toml_str(&auto_text, std::path::Path::new(path)).expect("auto design");
    (user, auto)
}

fn bench_all<M: Measurement + 'static>(c: &mut Criterion<M>, group: &str) {
    let (user, auto) = designs();
    let mut g = c.benchmark_group(group);
    for (name, d) in [("user", &user), ("auto", &auto)] {
        let lpv = LpvModel::from_design(d).expect("model");
        let mut s = lpv.scheduler();
        let mut phi = vec![0.0; lpv.params.len()];
        let mut mu = vec![0.0; lpv.polytope.n_vertices()];
        let (q, qd) = ([0.2, -0.3], [1.0, -0.5]);
        g.bench_function(format!("scheduling_{name}"), |b| {
            b.iter(|| {
                s.scheduling(black_box(&q), black_box(&qd), &mut phi)
                    .expect("phi")
            })
        });
        s.scheduling(&q, &qd, &mut phi).expect("phi");
        g.bench_function(format!("weights_{name}"), |b| {
            b.iter(|| lpv.polytope.weights(black_box(&phi), &mut mu).expect("mu"))
        });
    }
    let lpv = LpvModel::from_design(&user).expect("model");
    let mut s = lpv.scheduler();
    let mut gx = [0.0; 4];
    let x = [1.0, -0.5, 0.2, -0.3];
    g.bench_function("gravity_term", |b| {
        b.iter(|| s.gravity_term(black_box(&x), &mut gx).expect("g"))
    });
    g.sample_size(10);
    g.bench_function("from_design_user", |b| {
        b.iter(|| LpvModel::from_design(black_box(&user)).expect("model"))
    });
    g.finish();
}

#[path = "../../bench-support/thread_cpu_time.rs"]
#[macro_use]
mod cpu;

wall_and_cpu_main!(bench_all => "tiago_head");
