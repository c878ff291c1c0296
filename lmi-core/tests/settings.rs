//! The solver settings that `SolverSettings` exposes reach Clarabel, and the
//! iteration observer sees every iteration: on the LQR-by-LMI problem with
//! the trace bound, whose optimum is the Riccati solution (an independent
//! oracle, solved by iteration in `common::dare`), each KKT backend and
//! setting gives the Riccati gain, and the observer's count equals the
//! solver's.

mod common;

use common::*;
use lmi_core::{
    eye, sym_block, Backend, Category, DirectSolveMethod, Expr, Iteration, Observer, Problem,
    SolveObserver, SolveResult, SolverSettings, STAR,
};
use nalgebra::DMatrix;
use std::sync::Mutex;

/// Eq. (32a) for one vertex with the trace bound (its minimiser is `P_are`).
fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> (Problem, Expr, Expr) {
    let (n, m) = (a.nrows(), b.ncols());
    let h = DMatrix::from_diagonal(&q.diagonal().map(f64::sqrt));
    let r_inv = r.clone().try_inverse().unwrap();
    let mut p = Problem::named("lqr");
    p.set_margin(0.0).unwrap();
    let y = p.sym("Y", n);
    let w = p.full("W", m, n);
    let lmi = sym_block![
        [
            -&y,
            &y * a.transpose() - w.t() * b.transpose(),
            &y * h.transpose(),
            w.t()
        ],
        [STAR, -&y, 0, 0],
        [STAR, 0, eye(-1.0), 0],
        [STAR, 0, 0, -&r_inv],
    ]
    .unwrap();
    p.add(lmi.negdef(), "32a", Category::MainLmi).unwrap();
    let x = p.sym("X", n);
    p.add(
        sym_block![[&x, eye(1.0)], [STAR, &y]].unwrap().posdef(),
        "[[X,I],[I,Y]] > 0",
        Category::Definition,
    )
    .unwrap();
    p.minimize(&x.trace()).unwrap();
    (p, y, w)
}

fn case() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let mut g = rng(11);
    let a = rand_with_radius(&mut g, 3, 1.1);
    let b = rand_mat(&mut g, 3, 2);
    let q = DMatrix::from_diagonal(&nalgebra::dvector![2.0, 1.0, 0.5]);
    let r = DMatrix::from_diagonal(&nalgebra::dvector![1.0, 0.2]);
    (a, b, q, r)
}

/// These settings with [`Backend::Clarabel`]: the tests here are about
/// Clarabel's settings (the default backend, `Auto`, would solve these
/// problems with the Schur-complement method, which has no KKT system).
fn clarabel(s: SolverSettings) -> SolverSettings {
    SolverSettings {
        backend: Backend::Clarabel,
        ..s
    }
}

fn gain_error(settings: &SolverSettings) -> (f64, u32) {
    let (a, b, q, r) = case();
    let (_, k_are) = dare(&a, &b, &q, &r);
    let (p, y, w) = lqr(&a, &b, &q, &r);
    let res = p.solve(settings).unwrap();
    let iters = res.stats().iterations;
    let SolveResult::Solved(sol) = res else {
        panic!("{res}")
    };
    let k = sol.value(&w).unwrap() * sol.value(&y).unwrap().try_inverse().unwrap();
    (rel_err(&k, &k_are), iters)
}

#[test]
fn every_backend_and_setting_gives_the_riccati_gain() {
    let tight = clarabel(SolverSettings::tight());
    let variants = [
        (
            "qdldl",
            SolverSettings {
                direct_solve_method: DirectSolveMethod::Qdldl,
                ..tight.clone()
            },
        ),
        (
            "auto",
            SolverSettings {
                direct_solve_method: DirectSolveMethod::Auto,
                ..tight.clone()
            },
        ),
        (
            "no chordal",
            SolverSettings {
                chordal_decomposition: false,
                ..tight.clone()
            },
        ),
        (
            "no equilibration",
            SolverSettings {
                equilibrate: false,
                ..tight.clone()
            },
        ),
        (
            "bounded equilibration",
            SolverSettings {
                equilibrate_max_iter: 3,
                equilibrate_bounds: (1e-2, 1e2),
                ..tight.clone()
            },
        ),
        (
            "no static regularisation",
            SolverSettings {
                static_regularization: None,
                ..tight.clone()
            },
        ),
        (
            "static regularisation 1e-7",
            SolverSettings {
                static_regularization: Some(1e-7),
                ..tight.clone()
            },
        ),
        (
            "2 threads",
            SolverSettings {
                max_threads: 2,
                ..tight.clone()
            },
        ),
    ];
    // The gain is the most sensitive output (measured: 1.4e-6 without the
    // chordal decomposition); 1e-5 still tells a wrong answer from a right one.
    let failed: Vec<String> = variants
        .into_iter()
        .filter_map(|(name, s)| {
            let (e, _) = gain_error(&s);
            (e >= 1e-5).then(|| format!("{name}: gain error {e:e}"))
        })
        .collect();
    assert!(failed.is_empty(), "{failed:?}");
    if DirectSolveMethod::Faer.available() {
        let (e, _) = gain_error(&SolverSettings {
            direct_solve_method: DirectSolveMethod::Faer,
            ..tight
        });
        assert!(e < 1e-5, "faer: gain error {e:e}");
    }
}

#[test]
fn settings_reach_the_solver() {
    // An iteration limit of 3 stops Clarabel before convergence.
    let (a, b, q, r) = case();
    let (p, _, _) = lqr(&a, &b, &q, &r);
    let res = p
        .solve(&SolverSettings {
            max_iter: 3,
            ..clarabel(SolverSettings::default())
        })
        .unwrap();
    assert!(
        matches!(res, SolveResult::NumericalTrouble(_)),
        "with max_iter = 3: {res}"
    );
    assert_eq!(res.stats().status, "MaxIterations");
    // Looser tolerances take fewer iterations (or as many), never more.
    let (_, tight) = gain_error(&clarabel(SolverSettings::tight()));
    let (_, loose) = gain_error(&SolverSettings {
        tol_gap_abs: 1e-5,
        tol_gap_rel: 1e-5,
        tol_feas: 1e-5,
        ..clarabel(SolverSettings::default())
    });
    assert!(loose < tight, "loose {loose} vs tight {tight} iterations");
}

#[test]
fn faer_without_its_feature_is_a_typed_error() {
    if DirectSolveMethod::Faer.available() {
        return;
    }
    let (a, b, q, r) = case();
    let (p, _, _) = lqr(&a, &b, &q, &r);
    let e = p
        .solve(&SolverSettings {
            direct_solve_method: DirectSolveMethod::Faer,
            ..clarabel(SolverSettings::default())
        })
        .unwrap_err();
    assert!(e.to_string().contains("faer-sparse"), "{e}");
}

#[derive(Default)]
struct Log {
    iterations: Mutex<Vec<(String, Iteration)>>,
    finished: Mutex<Vec<(String, u32, bool)>>,
}

impl SolveObserver for Log {
    fn iteration(&self, problem: &str, it: &Iteration) {
        self.iterations
            .lock()
            .unwrap()
            .push((problem.to_string(), *it));
    }
    fn finished(&self, problem: &str, outcome: &SolveResult) {
        self.finished.lock().unwrap().push((
            problem.to_string(),
            outcome.stats().iterations,
            outcome.is_solved(),
        ));
    }
}

#[test]
fn observer_sees_every_iteration_and_the_end() {
    let (a, b, q, r) = case();
    let (p, _, _) = lqr(&a, &b, &q, &r);
    let log = std::sync::Arc::new(Log::default());
    let settings = clarabel(SolverSettings::default()).with_observer(Observer(log.clone()));
    let res = p.solve(&settings).unwrap();
    assert!(res.is_solved(), "{res}");
    let its = log.iterations.lock().unwrap();
    let n = res.stats().iterations;
    // iteration 0 (the initial point) through the last, in order, named
    assert_eq!(
        its.len() as u32,
        n + 1,
        "{} calls for {n} iterations",
        its.len()
    );
    assert_eq!(its.last().unwrap().1.iteration, n);
    for (k, (name, it)) in its.iter().enumerate() {
        assert_eq!(name, "lqr");
        assert_eq!(it.iteration, k as u32);
        assert!(it.elapsed >= 0.0 && it.elapsed.is_finite());
        if k > 0 {
            assert!(it.elapsed >= its[k - 1].1.elapsed);
        }
    }
    // the last iterate is converged
    let last = its.last().unwrap().1;
    assert!(
        last.gap_rel <= 1e-8 || (last.cost_primal - last.cost_dual).abs() <= 1e-8,
        "{last:?}"
    );
    assert_eq!(
        *log.finished.lock().unwrap(),
        vec![("lqr".to_string(), n, true)]
    );
    // without an observer the same solve takes the same path
    let plain = p.solve(&clarabel(SolverSettings::default())).unwrap();
    assert_eq!(plain.stats().iterations, n);
    assert_eq!(
        plain.solution().unwrap().x(),
        res.solution().unwrap().x(),
        "the observer changed the solve"
    );
}

#[test]
fn auto_resolves_to_the_measured_factorisation() {
    for d in [1, 15, 45, 1000] {
        assert_eq!(DirectSolveMethod::Auto.resolve(d), DirectSolveMethod::Qdldl);
        assert_eq!(DirectSolveMethod::Faer.resolve(d), DirectSolveMethod::Faer);
    }
    // The solve reports the method it used.
    let (a, b, q, r) = case();
    let (p, _, _) = lqr(&a, &b, &q, &r);
    let res = p.solve(&clarabel(SolverSettings::default())).unwrap();
    assert_eq!(res.stats().direct_solve_method, DirectSolveMethod::Qdldl);
}

/// The `NumericalError` retry (`SolverSettings::numerical_error_retry`, on by
/// default) leaves a problem that solves at once alone: the same point to the
/// bit as with the retry off, and the stats say no retry ran. (The retry
/// itself runs on the TIAGo head's delay-augmented LQR problem:
/// `lpv-sim/tests/delay.rs`.)
#[test]
fn the_numerical_error_retry_leaves_a_healthy_solve_alone() {
    let (a, b, q, r) = case();
    let (p, _, _) = lqr(&a, &b, &q, &r);
    let on = clarabel(SolverSettings::default());
    assert_eq!(on.numerical_error_retry, Some(1e-7));
    let off = SolverSettings {
        numerical_error_retry: None,
        ..clarabel(SolverSettings::default())
    };
    let (r_on, r_off) = (p.solve(&on).unwrap(), p.solve(&off).unwrap());
    assert_eq!(r_on.stats().numerical_error_retry, None);
    assert_eq!(r_on.stats().iterations, r_off.stats().iterations);
    let (SolveResult::Solved(s_on), SolveResult::Solved(s_off)) = (&r_on, &r_off) else {
        panic!("not solved: {r_on}")
    };
    assert_eq!(s_on.x(), s_off.x());
}
