//! scratch
#![allow(missing_docs, clippy::print_stdout)]
use lmi_core::{eye, sym_block, Category, Expr, Problem, Region, SolveResult, SolverSettings, VerifyTolerances, STAR};
use nalgebra::DMatrix;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
    y: Expr,
}

/// Eqs. (32a), (33) for all 16 vertex pairs (i₁, i₂), and (32b).
fn build(a: &[DMatrix<f64>], b: &[DMatrix<f64>]) -> Built {
    let random = std::env::var("RANDOM").is_ok();
    let q = if random { DMatrix::identity(4, 4) } else { DMatrix::from_diagonal(&nalgebra::dvector![0.99 / 9.0, 0.99 / 9.0, 0.01 / 1.31f64.powi(2), 0.01 / 1.05f64.powi(2)]) };
    let h = q.map(f64::sqrt);
    let r_inv = if random { DMatrix::identity(2, 2) } else { DMatrix::from_diagonal(&nalgebra::dvector![36.0 / 0.9, 36.0 / 0.9]) };
    let (c, r) = if random { let c: f64 = std::env::var("C").map(|s| s.parse().unwrap()).unwrap_or(0.5); (c, std::env::var("R").map(|s| s.parse().unwrap()).unwrap_or(0.45)) } else { (0.96, 0.024) };
    let disc = Region::Disc { center: c, radius: r };
    let mut p = Problem::new();
    p.set_margin(std::env::var("MARGIN").map(|s| s.parse().unwrap()).unwrap_or(1e-8)).unwrap();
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
    Built { p, y }
}


fn random_polytope(seed: u64) -> (Vec<DMatrix<f64>>, Vec<DMatrix<f64>>) {
    let mut g = ChaCha8Rng::seed_from_u64(seed);
    let rnd = |g: &mut ChaCha8Rng, r: usize, c: usize| DMatrix::from_fn(r, c, |_, _| g.random_range(-1.0..1.0));
    let a0 = rnd(&mut g, 4, 4);
    let ev = a0.complex_eigenvalues().iter().map(|c| c.norm()).fold(0.0, f64::max);
    let rad: f64 = std::env::var("RAD").map(|s| s.parse().unwrap()).unwrap_or(1.05); let pa: f64 = std::env::var("PA").map(|s| s.parse().unwrap()).unwrap_or(0.05); let pb: f64 = std::env::var("PB").map(|s| s.parse().unwrap()).unwrap_or(0.1);
    let a0 = a0 * (rad / ev);
    let b0 = rnd(&mut g, 4, 2);
    let mut a = Vec::new();
    let mut b = Vec::new();
    for _ in 0..4 {
        a.push(&a0 + rnd(&mut g, 4, 4) * pa);
        b.push(&b0 + rnd(&mut g, 4, 2) * pb);
    }
    (a, b)
}

#[test]
fn scratch() {
    let (a, b) = if std::env::var("RANDOM").is_ok() { random_polytope(7) } else { polytope(7) };
    let cfg = std::env::var("CFG").unwrap_or_default();
    let all = [(true, 0), (false, 0), (true, 0), (false, 0)];
    let refine = std::env::var("NOREFINE").is_err();
    let equil = std::env::var("NOEQUIL").is_err();
    let sel: Vec<_> = match cfg.as_str() { "" => all.to_vec(), c => vec![all[c.parse::<usize>().unwrap()]; 5] };
    for (chordal, kkt) in sel {
        let built = build(&a, &b);
        let s = SolverSettings { chordal_decomposition: chordal, tol_feas: std::env::var("FEAS").map(|s| s.parse().unwrap()).unwrap_or(1e-8), tol_gap_abs: std::env::var("GAP").map(|s| s.parse().unwrap()).unwrap_or(1e-8), tol_gap_rel: std::env::var("GAP").map(|s| s.parse().unwrap()).unwrap_or(1e-8), iterative_refinement: refine, equilibrate: equil, verbose: std::env::var("VERBOSE").is_ok(), ..SolverSettings::default() };
        let res = built.p.solve(&s).unwrap();
        let st = res.stats();
        println!("chordal {chordal} {kkt}: {res} model {:.3} ms setup {:.3} ms solve {:.3} ms", st.model_time*1e3, st.setup_time*1e3, st.solve_time*1e3);
        if let SolveResult::Solved(sol) = &res {
            let rep = built.p.verify(sol, &VerifyTolerances::default()).unwrap();
            for c in rep.failures() { println!("  FAIL {} value {:e} margin {:e} required {:e}", c.label, c.value, c.margin, c.required); }
            println!("  worst {:?}", rep.worst_lmi().map(|c| (c.label.clone(), c.margin)));
            println!("  gamma {} Y eig {:?} |x|max {:e}", sol.objective(), sol.value(&built.y).unwrap().symmetric_eigenvalues(), sol.x().iter().fold(0.0f64, |m, v| m.max(v.abs())));
        }
    }
}
