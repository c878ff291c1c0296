//! Building and solving a pairwise LMI problem of the paper's size: 4
//! vertices, 4 states, 2 inputs — the 16 pairwise (32a) blocks, a disc
//! region (33) per pair, and the bound (32b); 43 scalar unknowns.
//!
//! Reported separately: the model build (expressions, blocks), the
//! lowering (svec, sparse assembly, Clarabel matrices) and Clarabel's own
//! setup and iterations. Run with `cargo bench -p lmi-core --bench lmi`.

use criterion::{criterion_group, criterion_main, Criterion};
use lmi_core::{eye, sym_block, Category, Expr, Problem, Region, SolveResult, SolverSettings, VerifyTolerances, STAR};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// A 2-joint mechanical system (state [q̇₁, q̇₂, q₁, q₂], input torques),
/// Euler-discretised at 10 ms, with random inertia and coupling at 4 vertices.
fn polytope(seed: u64) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
    let mut g = ChaCha8Rng::seed_from_u64(seed);
    let ts = 0.01;
    let mut a = Vec::new();
    let mut b = Vec::new();
    for _ in 0..4 {
        let m11: f64 = g.random_range(0.8..1.2) * 0.05;
        let m22: f64 = g.random_range(0.8..1.2) * 0.03;
        let m12: f64 = g.random_range(-0.1..0.1) * 0.02;
        let minv = DMatrix::from_row_slice(2, 2, &[m11, m12, m12, m22]).try_inverse().expect("inertia invertible");
        let damp = DMatrix::from_fn(2, 2, |i, j| if i == j { -0.1 } else { g.random_range(-0.05..0.05) });
        let mut ac = DMatrix::zeros(4, 4);
        ac.view_mut((0, 0), (2, 2)).copy_from(&(&minv * damp));
        ac.view_mut((2, 0), (2, 2)).copy_from(&DMatrix::identity(2, 2));
        let mut bc = DMatrix::zeros(4, 2);
        bc.view_mut((0, 0), (2, 2)).copy_from(&minv);
        a.push(DMatrix::identity(4, 4) + ac * ts);
        b.push(bc * ts);
    }
    (a, b)
}

struct Built {
    p: Problem,
}

/// Eqs. (32a), (33) for all 16 vertex pairs (i₁, i₂), and (32b).
fn build(a: &[DMatrix<f64>], b: &[DMatrix<f64>]) -> Built {
    let q = DMatrix::from_diagonal(&nalgebra::dvector![0.99 / 9.0, 0.99 / 9.0, 0.01 / 1.31f64.powi(2), 0.01 / 1.05f64.powi(2)]);
    let h = q.map(f64::sqrt);
    let r_inv = DMatrix::from_diagonal(&nalgebra::dvector![36.0 / 0.9, 36.0 / 0.9]);
    let disc = Region::Disc { center: 0.96, radius: 0.024 };
    let mut p = Problem::new();
    let y = p.sym("Y", 4);
    let w: Vec<Expr> = (0..4).map(|i| p.full(&format!("W_{}", i + 1), 2, 4)).collect();
    let g = p.scalar("gamma_c");
    let yh = &y * h.transpose();
    for i1 in 0..4 {
        for i2 in 0..4 {
            let f = &y * a[i1].transpose() - w[i1].t() * b[i2].transpose();
            let lmi = sym_block![
                [-&y, &f, &yh, w[i1].t()],
                [STAR, -&y, 0, 0],
                [STAR, 0, eye(-1.0), 0],
                [STAR, 0, 0, -&r_inv],
            ]
            .expect("well-formed block");
            p.add(lmi.negdef(), format!("32a i=({},{})", i1 + 1, i2 + 1), Category::MainLmi).expect("symmetric");
            p.add_region(&disc, &y, &f.t(), format!("33 i=({},{})", i1 + 1, i2 + 1), Category::PolePlacement)
                .expect("square");
        }
    }
    p.add(
        sym_block![[g.times_identity(4), eye(1.0)], [STAR, &y]].expect("well-formed block").posdef(),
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

#[allow(clippy::print_stdout)]
fn breakdown(a: &[DMatrix<f64>], b: &[DMatrix<f64>], settings: &SolverSettings, name: &str) {
    let mut build_t = Vec::new();
    let mut model = Vec::new();
    let mut setup = Vec::new();
    let mut iter = Vec::new();
    let mut last = None;
    for _ in 0..15 {
        let t0 = Instant::now();
        let built = build(a, b);
        build_t.push(t0.elapsed().as_secs_f64());
        let res = built.p.solve(settings).expect("valid problem");
        let s = res.stats().clone();
        model.push(s.model_time);
        setup.push(s.setup_time);
        iter.push(s.solve_time);
        last = Some((built, res));
    }
    let (built, res) = last.expect("ran");
    let SolveResult::Solved(sol) = &res else { panic!("benchmark problem not solved: {res}") };
    let rep = built.p.verify(sol, &VerifyTolerances::default()).expect("point matches");
    let ins = built.p.inspect();
    let (bt, mt, st, it) = (median(build_t), median(model), median(setup), median(iter));
    let clarabel = st + it;
    println!("[{name}] {}", ins.to_string().replace('\n', "; "));
    println!(
        "[{name}] {} iterations, verified: {}; medians over 15 runs: build {:.3} ms, lowering {:.3} ms, \
         Clarabel setup {:.2} ms + iterations {:.2} ms; modelling/solver = {:.1} %, whole = {:.1} ms",
        res.stats().iterations,
        rep.passed(),
        bt * 1e3,
        mt * 1e3,
        st * 1e3,
        it * 1e3,
        100.0 * (bt + mt) / clarabel,
        (bt + mt + clarabel) * 1e3
    );
}

fn benches(c: &mut Criterion) {
    let (a, b) = polytope(7);
    let default = SolverSettings::default();
    let no_chordal = SolverSettings { chordal_decomposition: false, ..SolverSettings::default() };
    breakdown(&a, &b, &default, "chordal on");
    breakdown(&a, &b, &no_chordal, "chordal off");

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
    group.finish();
}

criterion_group!(lmi, benches);
criterion_main!(lmi);
