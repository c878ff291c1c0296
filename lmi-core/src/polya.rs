//! Polya's relaxation of parameter-dependent LMIs (Appendix C; Sala and
//! Ariño 2007).
//!
//! For a family `Q(j₁, …, j_r)` indexed by vertices, the conditions
//!
//! ```text
//! Σ_{j ∈ P(i)} Q(j) ≺ 0   for every i ∈ I⁺(r, h)        (C.2)
//! ```
//!
//! are sufficient for `Σ μ_{j₁}⋯μ_{j_r} Q(j) ≺ 0` on the simplex, where
//! `I⁺(r, h)` are the non-decreasing multi-indices of length `r` over `h`
//! vertices (there are `C(h + r − 1, r)` of them) and `P(i)` the set of
//! distinct permutations of `i` (`r! / Π cₖ!` of them, `cₖ` the multiplicities).
//! For the paper's pairwise LMIs `Q(j)` depends on `j₁, j₂` only (Eqs. (21),
//! (34a), (34b)); [`polya_pair_sums`] then evaluates each `Q(a, b)` once and
//! weighs it by [`pair_multiplicities`].
//!
//! Indices here are 0-based: vertex `n` of the paper is `n − 1`.

use crate::error::{Error, Result};
use crate::expr::{Affine, Expr};
use std::collections::BTreeMap;

/// The non-decreasing multi-indices `I⁺(r, h)`: all `i = (i₁ ≤ … ≤ i_r)` with
/// `0 ≤ iₖ < h`, in lexicographic order. Their number is `C(h + r − 1, r)`
/// (e.g. 56 for `r = 5`, `h = 4`). `r = 0` gives the one empty index; `h = 0`
/// with `r > 0` gives none.
pub fn polya_multi_indices(r: usize, h: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    if r == 0 {
        out.push(Vec::new());
        return out;
    }
    if h == 0 {
        return out;
    }
    let mut i = vec![0usize; r];
    loop {
        out.push(i.clone());
        // advance: rightmost position that can grow
        let Some(p) = (0..r).rev().find(|&p| i[p] + 1 < h) else {
            return out;
        };
        let v = i[p] + 1;
        for x in &mut i[p..] {
            *x = v;
        }
    }
}

/// The distinct permutations `P(i)` of a multi-index, in lexicographic order
/// (`r! / Π cₖ!` of them).
pub fn distinct_permutations(i: &[usize]) -> Vec<Vec<usize>> {
    let mut cur = i.to_vec();
    cur.sort_unstable();
    let mut out = vec![cur.clone()];
    loop {
        // next permutation (lexicographic)
        let Some(k) = (0..cur.len().saturating_sub(1))
            .rev()
            .find(|&k| cur[k] < cur[k + 1])
        else {
            return out;
        };
        let Some(l) = (k + 1..cur.len()).rev().find(|&l| cur[k] < cur[l]) else {
            return out;
        };
        cur.swap(k, l);
        cur[k + 1..].reverse();
        out.push(cur.clone());
    }
}

/// `r! / Π cₖ!`: the number of distinct permutations of `i` (saturating at `usize::MAX`).
pub fn multinomial(i: &[usize]) -> usize {
    let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
    for &v in i {
        *counts.entry(v).or_default() += 1;
    }
    multinomial_counts(counts.values().copied())
}

fn multinomial_counts(counts: impl Iterator<Item = usize>) -> usize {
    // product of binomials C(n₁+…+nₖ, nₖ), exact in u128 for the sizes used
    let mut total: u128 = 1;
    let mut n: u128 = 0;
    for c in counts {
        for t in 1..=c as u128 {
            n += 1;
            total = total.saturating_mul(n) / t;
        }
    }
    usize::try_from(total).unwrap_or(usize::MAX)
}

/// For a multi-index `i` of length `r ≥ 2`: each ordered pair `(a, b)` that
/// occurs as `(j₁, j₂)` among the distinct permutations `j` of `i`, with the
/// number of such permutations; sorted by `(a, b)`. The counts add up to
/// [`multinomial`]`(i)`.
pub fn pair_multiplicities(i: &[usize]) -> Result<Vec<((usize, usize), usize)>> {
    if i.len() < 2 {
        return Err(Error::invalid_argument(
            "multi-index length",
            i.len(),
            "pair multiplicities need r ≥ 2",
        ));
    }
    let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
    for &v in i {
        *counts.entry(v).or_default() += 1;
    }
    let keys: Vec<usize> = counts.keys().copied().collect();
    let mut out = Vec::new();
    for &a in &keys {
        let mut without_a = counts.clone();
        if let Some(x) = without_a.get_mut(&a) {
            *x -= 1;
        }
        for &b in &keys {
            let mut rest = without_a.clone();
            match rest.get_mut(&b) {
                Some(x) if *x > 0 => *x -= 1,
                _ => continue,
            }
            out.push(((a, b), multinomial_counts(rest.values().copied())));
        }
    }
    Ok(out)
}

/// One Polya condition: the multi-index `i ∈ I⁺(r, h)`, the number of
/// permutations summed, and the sum `Σ_{j ∈ P(i)} Q(j)`.
#[derive(Clone, Debug)]
pub struct PolyaSum {
    /// The non-decreasing multi-index (0-based vertices).
    pub index: Vec<usize>,
    /// Number of distinct permutations summed (`r! / Π cₖ!`).
    pub terms: usize,
    /// The summed expression, to be constrained like `Q`.
    pub expr: Expr,
}

impl PolyaSum {
    /// The multi-index printed 1-based as in the paper, e.g. `"(1,1,3)"`.
    pub fn label(&self) -> String {
        let parts: Vec<String> = self.index.iter().map(|v| (v + 1).to_string()).collect();
        format!("({})", parts.join(","))
    }
}

/// For every `i ∈ I⁺(r, h)`, `Σ_{j ∈ P(i)} q(j)` with a general family `q`
/// (called once per permutation). Errors from `q` or from summing are returned.
pub fn polya_sums<F>(r: usize, h: usize, mut q: F) -> Result<Vec<PolyaSum>>
where
    F: FnMut(&[usize]) -> Result<Expr>,
{
    let empty = || Error::invalid_argument("r", r, "no permutations");
    sums_over(r, h, empty, |i| {
        let perms = distinct_permutations(i);
        let mut acc: Option<Affine> = None;
        for j in &perms {
            let e = q(j)?;
            let a = e.affine()?;
            match &mut acc {
                None => acc = Some(a.clone()),
                Some(s) => s.axpy(1.0, a, "Polya sum")?,
            }
        }
        Ok((acc, perms.len()))
    })
}

/// For every `i ∈ I⁺(r, h)` (`r ≥ 2`), `Σ_{j ∈ P(i)} q(j₁, j₂)` for a family
/// that depends on the first two indices only (the paper's case). Each
/// `q(a, b)` is evaluated once (at most `h²` calls) and weighed by its
/// [`pair_multiplicities`]; the result equals [`polya_sums`] with
/// `|j| q(j[0], j[1])`.
pub fn polya_pair_sums<F>(r: usize, h: usize, mut q: F) -> Result<Vec<PolyaSum>>
where
    F: FnMut(usize, usize) -> Result<Expr>,
{
    if r < 2 {
        return Err(Error::invalid_argument(
            "r",
            r,
            "pairwise Polya sums need r ≥ 2",
        ));
    }
    let mut cache: BTreeMap<(usize, usize), Expr> = BTreeMap::new();
    let empty = || Error::invalid_argument("h", h, "no vertex pairs");
    sums_over(r, h, empty, |i| {
        let mut acc: Option<Affine> = None;
        let mut terms = 0;
        for ((a, b), count) in pair_multiplicities(i)? {
            let qa = match cache.entry((a, b)) {
                std::collections::btree_map::Entry::Occupied(o) => o.into_mut(),
                std::collections::btree_map::Entry::Vacant(v) => v.insert(q(a, b)?.check()?),
            }
            .affine()?;
            terms += count;
            match &mut acc {
                None => {
                    let mut s = qa.clone();
                    s.axpy(count as f64 - 1.0, qa, "Polya sum")?;
                    acc = Some(s);
                }
                Some(s) => s.axpy(count as f64, qa, "Polya sum")?,
            }
        }
        Ok((acc, terms))
    })
}

/// The Polya sums over `I⁺(r, h)`, in its order: `sum(i)` gives the sum of
/// multi-index `i` (`None` if it had no term, the error `empty()`) and its
/// number of terms.
fn sums_over(
    r: usize,
    h: usize,
    empty: impl Fn() -> Error,
    mut sum: impl FnMut(&[usize]) -> Result<(Option<Affine>, usize)>,
) -> Result<Vec<PolyaSum>> {
    let mut out = Vec::new();
    for i in polya_multi_indices(r, h) {
        let (acc, terms) = sum(&i)?;
        let expr = Expr::ok(acc.ok_or_else(&empty)?);
        out.push(PolyaSum {
            index: i,
            terms,
            expr,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pair_counts_add_up() {
        for i in polya_multi_indices(4, 3) {
            let pm = pair_multiplicities(&i).unwrap();
            let total: usize = pm.iter().map(|x| x.1).sum();
            assert_eq!(total, multinomial(&i));
            // against brute force over distinct permutations
            let perms = distinct_permutations(&i);
            for ((a, b), c) in pm {
                assert_eq!(c, perms.iter().filter(|j| j[0] == a && j[1] == b).count());
            }
        }
    }
}
