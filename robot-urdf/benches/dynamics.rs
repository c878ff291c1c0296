//! Speed of the dynamics on the 7-DoF Panda-like arm (tests/data/panda_like.urdf):
//! RNEA, M(q) (CRBA), G(q), the Coriolis matrix C(q, q̇), and, for reference,
//! the nonlinear effects, the paper's B(q)/C(q) factors and the forward dynamics;
//! and the forward dynamics, RNEA and CRBA of the TIAGo head (2 joints, the
//! design's and PAL's URDF), the call a simulation makes at every RK4 stage,
//! beside the closed form the simulators take for it (`TwoJointDynamics`).
//!
//! Run: `cargo bench -p robot-urdf`. Two groups: `panda7` measures wall-clock
//! time (criterion's default); on Linux `panda7_cpu` measures the same
//! functions in thread CPU time (`CLOCK_THREAD_CPUTIME_ID`), which does not
//! count the time the benchmark thread is descheduled, so it stays meaningful on
//! a machine shared with other jobs. On an idle machine the two agree.

use criterion::measurement::Measurement;
use criterion::{BenchmarkGroup, Criterion};
use robot_urdf::{
    coriolis_centrifugal, coriolis_matrix, crba, forward_dynamics, gravity, nonlinear_effects,
    rnea, Data, Model, TwoJointDynamics,
};
use std::hint::black_box;

/// RNEA, CRBA and forward dynamics of `model` at `(q, q̇)`, with `a` the
/// RNEA's `q̈` and the forward dynamics' `τ`, named `{prefix}rnea`, ….
fn bench_core<M: Measurement>(
    g: &mut BenchmarkGroup<'_, M>,
    prefix: &str,
    model: &Model,
    q: &[f64],
    qd: &[f64],
    a: &[f64],
) {
    let mut data = Data::new(model);
    g.bench_function(format!("{prefix}rnea"), |b| {
        b.iter(|| {
            rnea(model, &mut data, black_box(q), black_box(qd), black_box(a))
                .map(|t| t[0])
                .unwrap_or(0.0)
        })
    });
    g.bench_function(format!("{prefix}crba"), |b| {
        b.iter(|| {
            crba(model, &mut data, black_box(q))
                .map(|m| m[(0, 0)])
                .unwrap_or(0.0)
        })
    });
    g.bench_function(format!("{prefix}forward_dynamics"), |b| {
        b.iter(|| {
            forward_dynamics(
                model,
                &mut data,
                black_box(q),
                black_box(qd),
                black_box(a),
                None,
            )
            .map(|x| x[0])
            .unwrap_or(0.0)
        })
    });
}

fn bench_all<M: Measurement + 'static>(c: &mut Criterion<M>, group: &str) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/panda_like.urdf");
    let model = Model::from_urdf_file(path, None, None).expect("panda_like.urdf");
    let mut data = Data::new(&model);
    let q = [0.1, -0.4, 0.3, -1.8, 0.2, 1.5, -0.6];
    let qd = [0.5, -0.3, 0.8, 0.2, -0.9, 0.4, 1.1];
    let qdd = [1.0, -2.0, 0.5, 0.3, 2.0, -1.0, 0.7];
    let mut g = c.benchmark_group(group);
    bench_core(&mut g, "", &model, &q, &qd, &qdd);
    g.bench_function("gravity", |b| {
        b.iter(|| {
            gravity(&model, &mut data, black_box(&q))
                .map(|t| t[0])
                .unwrap_or(0.0)
        })
    });
    g.bench_function("coriolis_matrix", |b| {
        b.iter(|| {
            coriolis_matrix(&model, &mut data, black_box(&q), black_box(&qd))
                .map(|m| m[(0, 0)])
                .unwrap_or(0.0)
        })
    });
    g.bench_function("nonlinear_effects", |b| {
        b.iter(|| {
            nonlinear_effects(&model, &mut data, black_box(&q), black_box(&qd))
                .map(|t| t[0])
                .unwrap_or(0.0)
        })
    });
    g.bench_function("coriolis_centrifugal_paper_b_c", |b| {
        b.iter(|| {
            coriolis_centrifugal(&model, &mut data, black_box(&q))
                .map(|(bm, _)| bm[(0, 0)])
                .unwrap_or(0.0)
        })
    });
    g.finish();
}

/// The plant's call of a simulation step on the TIAGo head (2 joints): the
/// forward dynamics (CRBA, RNEA, Cholesky) of the design's URDF and of PAL's
/// (the paper-like plant), and its RNEA and CRBA alone.
fn bench_head<M: Measurement + 'static>(c: &mut Criterion<M>, group: &str) {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
    let mut g = c.benchmark_group(group);
    for (name, file) in [
        ("head_", "tiago_head.urdf"),
        ("head_pal_", "tiago_head_pal.urdf"),
    ] {
        let model =
            Model::from_urdf_file(format!("{dir}/{file}"), None, None).expect("the head's URDF");
        bench_core(
            &mut g,
            name,
            &model,
            &[0.3, -0.2],
            &[0.5, -0.8],
            &[0.1, 0.4],
        );
        // The closed form the simulators take for two joints (it evaluates
        // its sines at every call; the general path above reuses them for a
        // repeated `q`, which a simulation's RK4 stages never give it).
        let two = TwoJointDynamics::new(&model).expect("two joints");
        g.bench_function(format!("{name}two_joint_forward_dynamics"), |b| {
            b.iter(|| {
                let a = two
                    .forward_dynamics(
                        black_box(&[0.3, -0.2]),
                        black_box(&[0.5, -0.8]),
                        &[0.1, 0.4],
                    )
                    .expect("forward dynamics");
                black_box(a[0]);
            })
        });
    }
    g.finish();
}

#[path = "../../bench-support/thread_cpu_time.rs"]
#[macro_use]
mod cpu;

wall_and_cpu_main!(bench_all => "panda7", bench_head => "tiago_head");
