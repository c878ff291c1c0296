//! Polya multi-indices and permutation sums (Appendix C).

use lmi_core::{
    distinct_permutations, multinomial, polya_multi_indices, polya_pair_sums, polya_sums, Expr,
    Problem,
};
use nalgebra::DMatrix;

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
}

fn factorial(n: usize) -> usize {
    (1..=n).product()
}

#[test]
fn multi_index_counts() {
    for r in 1..=6 {
        for h in 1..=5 {
            let idx = polya_multi_indices(r, h);
            assert_eq!(idx.len(), binomial(h + r - 1, r), "r={r} h={h}");
            for i in &idx {
                assert_eq!(i.len(), r);
                assert!(i.windows(2).all(|w| w[0] <= w[1]) && i.iter().all(|&v| v < h));
            }
            let mut sorted = idx.clone();
            sorted.dedup();
            assert_eq!(sorted.len(), idx.len(), "duplicates for r={r} h={h}");
        }
    }
    // the paper's cases: r = 2, 3, 5 over 4 vertices
    assert_eq!(polya_multi_indices(2, 4).len(), 10);
    assert_eq!(polya_multi_indices(3, 4).len(), 20);
    assert_eq!(polya_multi_indices(5, 4).len(), 56);
}

#[test]
fn permutation_counts_are_multinomial() {
    for r in 1..=5 {
        for i in polya_multi_indices(r, 3) {
            let perms = distinct_permutations(&i);
            // multinomial r! / Π cₖ!
            let mut c = [0usize; 3];
            for &v in &i {
                c[v] += 1;
            }
            let expected = factorial(r) / c.iter().map(|&k| factorial(k)).product::<usize>();
            assert_eq!(perms.len(), expected, "{i:?}");
            assert_eq!(multinomial(&i), expected);
            // all distinct, each a permutation of i
            let mut s = perms.clone();
            s.sort();
            s.dedup();
            assert_eq!(s.len(), perms.len());
            for p in &perms {
                let mut q = p.clone();
                q.sort();
                assert_eq!(q, i);
            }
        }
    }
    // every element of I(r,h) is a permutation of exactly one element of I⁺(r,h)
    let total: usize = polya_multi_indices(4, 3)
        .iter()
        .map(|i| distinct_permutations(i).len())
        .sum();
    assert_eq!(total, 3usize.pow(4));
}

#[test]
fn permutation_sums() {
    // Q(j) = e_{j1} e_{j2}ᵀ + its transpose, plus a variable term; checks the sums entry by entry
    let h = 3;
    let mut p = Problem::new();
    let y = p.sym("Y", h);
    let q = |a: usize, b: usize| -> Expr {
        let mut m = DMatrix::zeros(h, h);
        m[(a, b)] += 1.0;
        m[(b, a)] += 1.0;
        &y * (1.0 + a as f64) + m
    };
    for r in 2..=5 {
        let general = polya_sums(r, h, |j| Ok(q(j[0], j[1]))).unwrap();
        let pairs = polya_pair_sums(r, h, |a, b| Ok(q(a, b))).unwrap();
        assert_eq!(general.len(), pairs.len());
        let x: Vec<f64> = (0..p.n_scalars()).map(|k| 0.1 * k as f64 - 0.2).collect();
        for (g, s) in general.iter().zip(&pairs) {
            assert_eq!(g.index, s.index);
            assert_eq!(g.terms, multinomial(&g.index));
            assert_eq!(s.terms, g.terms);
            // direct: sum over the permutations
            let mut direct = DMatrix::zeros(h, h);
            for j in distinct_permutations(&g.index) {
                direct += q(j[0], j[1]).eval(&x).unwrap();
            }
            let eg = g.expr.eval(&x).unwrap();
            let es = s.expr.eval(&x).unwrap();
            assert!((&eg - &direct).amax() < 1e-12 && (&es - &direct).amax() < 1e-12);
        }
    }
    assert_eq!(
        polya_sums(2, 4, |_| Ok(Expr::identity(2))).unwrap()[1].label(),
        "(1,2)"
    );
    assert!(polya_pair_sums(1, 4, |_, _| Ok(Expr::identity(2))).is_err());
}
