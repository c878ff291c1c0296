//! Shape errors are `Err` (never panics), verification flags violated
//! constraints, and the SDPA export reproduces the lowered matrices.

mod common;

use common::*;
use lmi_core::{
    eye, sym_block, Category, Error, Expr, Problem, Region, Sense, SolveResult, SolverSettings,
    VerifyTolerances, STAR,
};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

#[test]
fn shape_mismatches_are_errors_naming_both_shapes() {
    let mut p = Problem::new();
    let y = p.sym("Y", 3);
    let w = p.full("W", 2, 3);
    let b = DMatrix::<f64>::zeros(3, 2);
    // Y·W is 3×3 times 2×3: wrong, and not affine either
    let e = (&y * &b) * 2.0 + &y; // 3×2 + 3×3
    let msg = p
        .add(e.negdef(), "bad", Category::MainLmi)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("bad") && msg.contains("3×2") && msg.contains("3×3"),
        "{msg}"
    );
    assert!(matches!((&y * &w).shape(), Err(Error::NotAffine { .. })));
    assert!(matches!((&w * &b).shape(), Ok((2, 2))));
    assert!(matches!(
        (&b * &y).shape(),
        Err(Error::ShapeMismatch {
            left: (3, 2),
            right: (3, 3),
            ..
        })
    ));
    // LMI of a non-square or non-symmetric matrix
    assert!(matches!(
        p.add(w.clone().negdef(), "w", Category::MainLmi),
        Err(Error::Constraint { .. })
    ));
    let ns = &y * DMatrix::from_fn(3, 3, |i, j| (i + 2 * j) as f64);
    assert!(p
        .add(ns.posdef(), "ns", Category::MainLmi)
        .unwrap_err()
        .to_string()
        .contains("symmetric"));
    // blocks, regions, objective
    assert!(sym_block![[&y, &w], [STAR, eye(1.0)]].is_err()); // W is 2×3, must be 3×k
    assert!(Region::Disc {
        center: 0.5,
        radius: 0.1
    }
    .lmi(&y, &w)
    .is_err());
    assert!(p.minimize(&y).is_err());
    assert!(p.minimize(&y.trace()).is_ok());
    // expressions of another problem
    let mut other = Problem::new();
    let z = other.sym("Z", 3);
    assert!(matches!(
        (&y + &z).shape(),
        Err(Error::ForeignExpression { .. })
    ));
    assert!(p.add(z.posdef(), "foreign", Category::Definition).is_err());
    // bad margins and arguments
    assert!(p.set_margin(-1.0).is_err());
    assert!((Expr::identity(2) / 0.0).shape().is_err());
    assert!(Expr::zeros(2, 2).times_identity(3).shape().is_err());
    // nothing was added by the failed calls
    assert_eq!(p.constraints().len(), 0);
}

#[test]
fn verification_flags_perturbed_solutions() {
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.3, -0.2, 0.6]);
    let mut p = Problem::new();
    let pv = p.sym("P", 2);
    let s = p.full("S", 2, 1);
    p.add(
        (a.transpose() * &pv * &a - &pv).negdef(),
        "decrease",
        Category::MainLmi,
    )
    .unwrap();
    p.add(pv.clone().posdef(), "P > 0", Category::Definition)
        .unwrap();
    // an equality: S = P·[1, 1]ᵀ
    let ones = DMatrix::from_element(2, 1, 1.0);
    p.add((&s - &pv * &ones).eq0(), "S = P 1", Category::Equality)
        .unwrap();
    p.minimize(&pv.trace()).unwrap();
    let sol = p
        .solve(&SolverSettings::default())
        .unwrap()
        .into_solution()
        .unwrap();
    let tol = VerifyTolerances::default();
    let rep = p.verify(&sol, &tol).unwrap();
    assert!(rep.passed(), "{rep}");
    assert_eq!(rep.checks.len(), 3);
    assert!(rep.worst_margin().unwrap() > 0.0);

    // P shifted so that its smallest eigenvalue is −1e-6: "P > 0" must fail, by the right amount
    let pm = sol.value(&pv).unwrap();
    let shift = sym_eig(&pm)[0] + 1e-6;
    let mut x = sol.x().to_vec();
    p.set_value(&mut x, &pv, &(&pm - DMatrix::identity(2, 2) * shift))
        .unwrap();
    let rep = p.verify(&x, &tol).unwrap();
    let failed: Vec<_> = rep.failures().map(|c| c.label.as_str()).collect();
    assert!(failed.contains(&"P > 0"), "{rep}");
    let c = rep.checks.iter().find(|c| c.label == "P > 0").unwrap();
    assert!((c.value + 1e-6).abs() < 1e-12, "{}", c.value);
    assert!(!rep.passed());

    // an equality residual of 1e-4
    let mut x = sol.x().to_vec();
    let sv = sol.value(&s).unwrap();
    p.set_value(&mut x, &s, &(sv + DMatrix::from_element(2, 1, 1e-4)))
        .unwrap();
    let rep = p.verify(&x, &tol).unwrap();
    assert_eq!(
        rep.failures().map(|c| c.label.clone()).collect::<Vec<_>>(),
        vec!["S = P 1".to_string()]
    );
    assert!((rep.max_eq_residual().unwrap() - 1e-4).abs() < 1e-10);
    // wrong point length
    assert!(p.verify(&x[1..], &tol).is_err());
}

#[test]
fn inspection_counts_and_sizes() {
    let mut p = Problem::new();
    let y = p.sym("Y", 4);
    let w = p.full("W", 2, 4);
    let g = p.scalar("g");
    let a = DMatrix::identity(4, 4) * 0.9;
    let b = DMatrix::from_element(4, 2, 0.1);
    let r_inv = DMatrix::identity(2, 2);
    let lmi = sym_block![
        [-&y, &y * a.transpose() - w.t() * b.transpose(), w.t()],
        [STAR, -&y, 0],
        [STAR, 0, -&r_inv],
    ]
    .unwrap();
    p.add(lmi.negdef(), "main", Category::MainLmi).unwrap();
    p.add(
        sym_block![[g.times_identity(4), eye(1.0)], [STAR, &y]]
            .unwrap()
            .posdef(),
        "bound",
        Category::Definition,
    )
    .unwrap();
    p.add_region(
        &Region::Disc {
            center: 0.9,
            radius: 0.05,
        },
        &y,
        &(&a * &y - &b * &w),
        "disc",
        Category::PolePlacement,
    )
    .unwrap();
    p.add(
        (&w * DMatrix::from_element(4, 1, 1.0)).eq0(),
        "W 1 = 0",
        Category::Equality,
    )
    .unwrap();
    p.add((&y - y.t()).eq0(), "trivial", Category::Equality)
        .unwrap(); // identically zero: no cone
    p.minimize(&g).unwrap();
    let ins = p.inspect();
    assert_eq!(ins.n_scalars, 10 + 8 + 1);
    assert_eq!(
        (
            ins.counts.definition,
            ins.counts.pole_placement,
            ins.counts.main_lmi,
            ins.counts.equality
        ),
        (1, 1, 1, 2)
    );
    assert_eq!(ins.psd_histogram(), vec![(8, 2), (10, 1)]);
    assert_eq!(ins.zero_rows(), 2);
    assert_eq!(ins.n_rows, 55 + 36 + 36 + 2);
    assert_eq!(ins.cones.len(), 4);
    let text = ins.to_string();
    assert!(
        text.contains("1×PSD(10)") && text.contains("zero(2)"),
        "{text}"
    );
}

/// Parses an SDPA sparse file: (m, block sizes, c, entries (matno, blk, i, j, v)).
#[allow(clippy::type_complexity)]
fn parse_sdpa(
    text: &str,
) -> (
    usize,
    Vec<i64>,
    Vec<f64>,
    Vec<(usize, usize, usize, usize, f64)>,
) {
    let mut lines = text
        .lines()
        .filter(|l| !l.starts_with('"') && !l.starts_with('*'));
    let m: usize = lines.next().unwrap().trim().parse().unwrap();
    let nb: usize = lines.next().unwrap().trim().parse().unwrap();
    let sizes: Vec<i64> = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    assert_eq!(sizes.len(), nb);
    let c: Vec<f64> = lines
        .next()
        .unwrap()
        .split_whitespace()
        .map(|s| s.parse().unwrap())
        .collect();
    let mut entries = Vec::new();
    for l in lines {
        let f: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(f.len(), 5, "{l}");
        entries.push((
            f[0].parse().unwrap(),
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[3].parse().unwrap(),
            f[4].parse().unwrap(),
        ));
    }
    (m, sizes, c, entries)
}

#[test]
fn sdpa_export_reproduces_the_constraints() {
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 0.3, -0.2, 0.6]);
    let mut p = Problem::new();
    p.set_margin(1e-3).unwrap();
    let pv = p.sym("P", 2);
    let s = p.full("S", 2, 1);
    let g = p.scalar("g");
    p.add(
        (a.transpose() * &pv * &a - &pv).negdef(),
        "decrease",
        Category::MainLmi,
    )
    .unwrap();
    p.add(
        sym_block![[g.times_identity(2), eye(1.0)], [STAR, &pv]]
            .unwrap()
            .posdef(),
        "bound",
        Category::Definition,
    )
    .unwrap();
    p.add(
        (&s - &pv * DMatrix::from_element(2, 1, 1.0)).eq0(),
        "S = P 1",
        Category::Equality,
    )
    .unwrap();
    p.minimize(&(&g * 2.0 + DMatrix::from_element(1, 1, 5.0)))
        .unwrap();
    let mut buf = Vec::new();
    p.write_sdpa(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let (m, sizes, c, entries) = parse_sdpa(&text);
    assert_eq!(m, p.n_scalars());
    assert_eq!(sizes, vec![2, 4, -4]);
    let mut expect_c = vec![0.0; m];
    expect_c[m - 1] = 2.0;
    assert_eq!(c, expect_c);
    // at a random point, Σ Fₖ xₖ − F₀ must equal the slack matrices
    let mut gen = rng(3);
    let x: Vec<f64> = (0..m)
        .map(|_| rand::RngExt::random_range(&mut gen, -1.0..1.0))
        .collect();
    let mut blocks: BTreeMap<usize, DMatrix<f64>> = BTreeMap::new();
    for (b, sz) in sizes.iter().enumerate() {
        let d = sz.unsigned_abs() as usize;
        blocks.insert(b + 1, DMatrix::zeros(d, d));
    }
    for (mat, blk, i, j, v) in entries {
        assert!(i <= j);
        let coef = if mat == 0 { -1.0 } else { x[mat - 1] };
        let bm = blocks.get_mut(&blk).unwrap();
        bm[(i - 1, j - 1)] += coef * v;
        if i != j {
            bm[(j - 1, i - 1)] += coef * v;
        }
    }
    let cons = p.constraints();
    assert_eq!(cons[0].sense, Sense::NegDef);
    let f0 = (a.transpose() * &pv * &a - &pv).eval(&x).unwrap();
    let s0 = -f0 - DMatrix::identity(2, 2) * 1e-3;
    assert!((&blocks[&1] - s0).amax() < 1e-14);
    let f1 = sym_block![[g.times_identity(2), eye(1.0)], [STAR, &pv]]
        .unwrap()
        .eval(&x)
        .unwrap();
    assert!((&blocks[&2] - (f1 - DMatrix::identity(4, 4) * 1e-3)).amax() < 1e-14);
    let e = (&s - &pv * DMatrix::from_element(2, 1, 1.0))
        .eval(&x)
        .unwrap();
    let lp = &blocks[&3];
    for k in 0..2 {
        assert!((lp[(2 * k, 2 * k)] - e[(k, 0)]).abs() < 1e-14);
        assert!((lp[(2 * k + 1, 2 * k + 1)] + e[(k, 0)]).abs() < 1e-14);
    }
    assert!(text.contains("decrease") && text.contains("5e0"));
}

#[test]
fn dual_infeasible_and_no_values() {
    // minimise g with only g·I ≺ 0: unbounded below
    let mut p = Problem::new();
    let g = p.scalar("g");
    p.add(
        g.times_identity(2).negdef(),
        "g I < 0",
        Category::Definition,
    )
    .unwrap();
    p.minimize(&g).unwrap();
    let res = p.solve(&SolverSettings::default()).unwrap();
    assert!(matches!(res, SolveResult::DualInfeasible(_)), "{res}");
    assert!(res.stats().iterations > 0);
}
