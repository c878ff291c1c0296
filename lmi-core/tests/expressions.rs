//! Expressions evaluate to the same matrix as a direct dense computation at
//! random variable values (proptest over seeds, shapes and constants).

mod common;

use common::*;
use lmi_core::{eye, full_block, sym_block, Expr, Problem, Region, STAR};
use nalgebra::DMatrix;
use proptest::prelude::*;
use rand::RngExt;

fn close(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
    a.shape() == b.shape() && (a - b).amax() <= 1e-12 * (1.0 + b.amax())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn expressions_match_dense(seed in any::<u64>(), n in 1usize..5, m in 1usize..4) {
        let mut g = rng(seed);
        let mut p = Problem::new();
        let y = p.sym("Y", n);
        let w = p.full("W", m, n);
        let s = p.scalar("s");
        // random point, and the variables' values read back through the expressions
        let x: Vec<f64> = (0..p.n_scalars()).map(|_| g.random_range(-2.0..2.0)).collect();
        let yv = y.eval(&x).unwrap();
        let wv = w.eval(&x).unwrap();
        let sv = s.eval(&x).unwrap()[(0, 0)];
        prop_assert!(close(&yv, &yv.transpose()));
        // set_value round trip
        let mut x2 = vec![0.0; p.n_scalars()];
        p.set_value(&mut x2, &y, &yv).unwrap();
        p.set_value(&mut x2, &w, &wv).unwrap();
        p.set_value(&mut x2, &s, &DMatrix::from_element(1, 1, sv)).unwrap();
        prop_assert_eq!(&x2, &x);

        let a = rand_mat(&mut g, n, n);
        let b = rand_mat(&mut g, n, m);
        let c = rand_mat(&mut g, n, n);
        let k: f64 = g.random_range(-3.0..3.0);

        // sums, differences, negation, scalar multiples, constant products, transpose
        let e1 = a.transpose() * &y * &a - &y + (&b * &w).t() * k - -(&w.t() * b.transpose()) + &c;
        let d1 = a.transpose() * &yv * &a - &yv + (&b * &wv).transpose() * k + wv.transpose() * b.transpose() + &c;
        prop_assert!(close(&e1.eval(&x).unwrap(), &d1));

        // scalar variable times identity, division, trace, he
        let e2 = s.times_identity(n) * 2.0 - &y / 4.0 + Expr::constant(c.clone()) * &y;
        let d2 = DMatrix::identity(n, n) * (2.0 * sv) - &yv / 4.0 + &c * &yv;
        prop_assert!(close(&e2.eval(&x).unwrap(), &d2));
        prop_assert!((e2.trace().eval(&x).unwrap()[(0, 0)] - d2.trace()).abs() < 1e-12 * (1.0 + d2.amax()));
        prop_assert!(close(&e2.he().eval(&x).unwrap(), &(&d2 + d2.transpose())));

        // Kronecker products and the region term
        let l = rand_mat(&mut g, 2, 2);
        prop_assert!(close(&y.lkron(&l).eval(&x).unwrap(), &l.kronecker(&yv)));
        prop_assert!(close(&w.rkron(&l).eval(&x).unwrap(), &wv.kronecker(&l)));
        let z = &a * &y - &b * &w;
        let zv = &a * &yv - &b * &wv;
        let disc = Region::Disc { center: 0.9, radius: 0.05 };
        let (ld, md) = disc.lm().unwrap();
        let dr = ld.kronecker(&yv) + md.kronecker(&zv) + md.transpose().kronecker(&zv.transpose());
        prop_assert!(close(&disc.lmi(&y, &z).unwrap().eval(&x).unwrap(), &dr));
        // the disc term is [[−ρY, Z − σY], [*, −ρY]]
        let mut direct = DMatrix::zeros(2 * n, 2 * n);
        direct.view_mut((0, 0), (n, n)).copy_from(&(&yv * -0.05));
        direct.view_mut((n, n), (n, n)).copy_from(&(&yv * -0.05));
        direct.view_mut((0, n), (n, n)).copy_from(&(&zv - &yv * 0.9));
        direct.view_mut((n, 0), (n, n)).copy_from(&(&zv - &yv * 0.9).transpose());
        prop_assert!(close(&dr, &direct));

        // symmetric block with (*) completion and constant blocks
        let f = &y * a.transpose() - w.t() * b.transpose();
        let fv = &yv * a.transpose() - wv.transpose() * b.transpose();
        let blk = sym_block![[-&y, &f, w.t()], [STAR, -&y, 0], [STAR, 0, eye(-1.0)]].unwrap();
        let mut bd = DMatrix::zeros(2 * n + m, 2 * n + m);
        bd.view_mut((0, 0), (n, n)).copy_from(&-&yv);
        bd.view_mut((0, n), (n, n)).copy_from(&fv);
        bd.view_mut((n, 0), (n, n)).copy_from(&fv.transpose());
        bd.view_mut((n, n), (n, n)).copy_from(&-&yv);
        bd.view_mut((0, 2 * n), (n, m)).copy_from(&wv.transpose());
        bd.view_mut((2 * n, 0), (m, n)).copy_from(&wv);
        bd.view_mut((2 * n, 2 * n), (m, m)).copy_from(&-DMatrix::<f64>::identity(m, m));
        prop_assert!(close(&blk.eval(&x).unwrap(), &bd));

        // general blocks
        let fb = full_block![[&w, 0], [&a, &y]].unwrap();
        let mut fd = DMatrix::zeros(m + n, 2 * n);
        fd.view_mut((0, 0), (m, n)).copy_from(&wv);
        fd.view_mut((m, 0), (n, n)).copy_from(&a);
        fd.view_mut((m, n), (n, n)).copy_from(&yv);
        prop_assert!(close(&fb.eval(&x).unwrap(), &fd));

        // Sum
        let total: Expr = (0..3).map(|i| &y * (i as f64)).sum();
        prop_assert!(close(&total.eval(&x).unwrap(), &(&yv * 3.0)));
    }
}
