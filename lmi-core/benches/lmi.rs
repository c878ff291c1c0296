//! Building and solving a pairwise LMI problem of the paper's size: 4
//! vertices, 4 states, 2 inputs — the 16 pairwise (32a) blocks, a disc
//! region (33) per pair, and the bound (32b); 43 scalar unknowns.
//!
//! Reported separately: the model build (expressions, blocks), the
//! lowering (svec, sparse assembly, Clarabel matrices) and Clarabel's own
//! setup and iterations. Run with `cargo bench -p lmi-core --bench lmi`.

use criterion::{criterion_group, criterion_main, Criterion};
use lmi_core::{
    eye, sym_block, Backend, Category, Expr, Problem, Region, SolveResult, SolverSettings,
    VerifyTolerances, STAR,
};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// A random polytopic system: `A₀` random with spectral radius 0.95, `B₀`
/// random, and per vertex `Aₙ = A₀ + δA`, `Bₙ = B₀ + δB` with entries of
/// `δ` uniform in ±0.02 (seeded).
fn polytope(seed: u64) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
    let mut g = ChaCha8Rng::seed_from_u64(seed);
    let mut rnd =
        |r: usize, c: usize, s: f64| DMatrix::from_fn(r, c, |_, _| s * g.random_range(-1.0..1.0));
    let a0 = rnd(4, 4, 1.0);
    let radius = a0
        .complex_eigenvalues()
        .iter()
        .map(|c| c.norm())
        .fold(0.0, f64::max);
    let a0 = a0 * (0.95 / radius);
    let b0 = rnd(4, 2, 1.0);
    let a = (0..4).map(|_| &a0 + rnd(4, 4, 0.02)).collect();
    let b = (0..4).map(|_| &b0 + rnd(4, 2, 0.02)).collect();
    (a, b)
}

struct Built {
    p: Problem,
}

/// Eqs. (32a), (33) for all 16 vertex pairs (i₁, i₂), and (32b); margin
/// ε = 1e-6 (the default).
fn build(a: &[DMatrix<f64>], b: &[DMatrix<f64>]) -> Built {
    let h = DMatrix::<f64>::identity(4, 4); // Q = HᵀH = I
    let r_inv = DMatrix::<f64>::identity(2, 2); // R = I
    let disc = Region::Disc {
        center: 0.5,
        radius: 0.45,
    };
    let mut p = Problem::new();
    let y = p.sym("Y", 4);
    let w: Vec<Expr> = (0..4)
        .map(|i| p.full(&format!("W_{}", i + 1), 2, 4))
        .collect();
    let g = p.scalar("gamma_c");
    let yh = &y * h.transpose();
    for i1 in 0..4 {
        for (i2, b2) in b.iter().enumerate() {
            let f = &y * a[i1].transpose() - w[i1].t() * b2.transpose();
            let lmi = sym_block![
                [-&y, &f, &yh, w[i1].t()],
                [STAR, -&y, 0, 0],
                [STAR, 0, eye(-1.0), 0],
                [STAR, 0, 0, -&r_inv],
            ]
            .expect("well-formed block");
            p.add(
                lmi.negdef(),
                format!("32a i=({},{})", i1 + 1, i2 + 1),
                Category::MainLmi,
            )
            .expect("symmetric");
            p.add_region(
                &disc,
                &y,
                &f.t(),
                format!("33 i=({},{})", i1 + 1, i2 + 1),
                Category::PolePlacement,
            )
            .expect("square");
        }
    }
    p.add(
        sym_block![[g.times_identity(4), eye(1.0)], [STAR, &y]]
            .expect("well-formed block")
            .posdef(),
        "32b",
        Category::Definition,
    )
    .expect("symmetric");
    p.minimize(&g).expect("1×1");
    Built { p }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn min(v: &[f64]) -> f64 {
    v.iter().copied().fold(f64::INFINITY, f64::min)
}

/// CPU time of the calling thread in seconds (Linux: /proc/thread-self/schedstat),
/// so that the split is meaningful on a loaded machine; None elsewhere.
fn thread_cpu() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Wall and CPU time of `f`, in seconds.
fn timed<T>(f: impl FnOnce() -> T) -> (T, f64, Option<f64>) {
    let c0 = thread_cpu();
    let t0 = Instant::now();
    let r = f();
    let wall = t0.elapsed().as_secs_f64();
    let cpu = match (c0, thread_cpu()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    (r, wall, cpu)
}

#[allow(clippy::print_stdout)]
fn breakdown(a: &[DMatrix<f64>], b: &[DMatrix<f64>], settings: &SolverSettings, name: &str) {
    let runs = 15;
    let (mut build_w, mut low_w, mut sol_w, mut sol_c) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut setup_w, mut iter_w) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..runs {
        let (built, w, _) = timed(|| build(a, b));
        build_w.push(w);
        let (_, w, _) = timed(|| built.p.assemble());
        low_w.push(w);
        let (res, w, c) = timed(|| built.p.solve(settings).expect("valid problem"));
        sol_w.push(w);
        sol_c.push(c.unwrap_or(f64::NAN));
        setup_w.push(res.stats().setup_time);
        iter_w.push(res.stats().solve_time);
        last = Some((built, res));
    }
    let (built, res) = last.expect("ran");
    let SolveResult::Solved(sol) = &res else {
        panic!("benchmark problem not solved: {res}")
    };
    let rep = built
        .p
        .verify(sol, &VerifyTolerances::default())
        .expect("point matches");
    let ins = built.p.inspect();
    println!("[{name}] {}", ins.to_string().replace('\n', "; "));
    println!(
        "[{name}] {} iterations ({}), verified: {} (worst LMI margin {:.2e}), gamma = {:.6}",
        res.stats().iterations,
        res.stats().status,
        rep.passed(),
        rep.worst_margin().unwrap_or(f64::NAN),
        sol.objective()
    );
    // The machine is shared: wall times are inflated by preemption. The
    // minimum over the runs estimates the cost of the short phases; for the
    // solver, the thread's CPU time (scheduler statistics) is reported too.
    let (bw, lw, sw) = (min(&build_w), min(&low_w), min(&sol_w));
    let clarabel_cpu = median(sol_c.iter().zip(&low_w).map(|(s, l)| s - l).collect());
    println!(
        "[{name}] wall, min of {runs}: build {:.3} ms, lowering {:.3} ms, solve() {:.1} ms \
         (median Clarabel setup {:.1} ms + iterations {:.1} ms); modelling/Clarabel {:.2} %, whole {:.1} ms",
        bw * 1e3,
        lw * 1e3,
        sw * 1e3,
        median(setup_w) * 1e3,
        median(iter_w) * 1e3,
        100.0 * (bw + lw) / (sw - lw),
        (bw + sw) * 1e3
    );
    println!(
        "[{name}] Clarabel thread CPU time, median of {runs}: {:.1} ms; modelling/Clarabel {:.2} %, whole {:.1} ms",
        clarabel_cpu * 1e3,
        100.0 * (bw + lw) / clarabel_cpu,
        (bw + lw + clarabel_cpu) * 1e3
    );
}

fn benches(c: &mut Criterion) {
    let (a, b) = polytope(7);
    // Clarabel named: the default `Backend::Auto` hands this problem to
    // Clarabel only when the Schur solve does not end solved (so until
    // session 11, which made it end solved).
    let default = SolverSettings {
        backend: Backend::Clarabel,
        ..SolverSettings::default()
    };
    let no_chordal = SolverSettings {
        chordal_decomposition: false,
        ..default.clone()
    };
    let schur = SolverSettings {
        backend: Backend::Schur,
        ..SolverSettings::default()
    };
    breakdown(&a, &b, &default, "chordal on");
    breakdown(&a, &b, &no_chordal, "chordal off");
    breakdown(&a, &b, &schur, "schur");

    let mut group = c.benchmark_group("pairwise_4v_4x_2u");
    group.sample_size(20);
    group.bench_function("build", |bch| bch.iter(|| black_box(build(&a, &b))));
    let built = build(&a, &b);
    group.bench_function("lowering", |bch| bch.iter(|| black_box(built.p.assemble())));
    group.bench_function("build+solve (chordal on)", |bch| {
        bch.iter(|| black_box(build(&a, &b).p.solve(&default).expect("valid")))
    });
    group.bench_function("build+solve (chordal off)", |bch| {
        bch.iter(|| black_box(build(&a, &b).p.solve(&no_chordal).expect("valid")))
    });
    group.bench_function("build+solve (schur)", |bch| {
        bch.iter(|| black_box(build(&a, &b).p.solve(&schur).expect("valid")))
    });
    group.finish();
}

criterion_group!(lmi, benches);
criterion_main!(lmi);
