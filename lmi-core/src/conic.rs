//! Lowering of a [`Problem`] to the conic standard form shared by the
//! Clarabel backend and the SDPA export.
//!
//! Every constraint becomes one cone over the stacked "slack" matrices
//! `S(x) = G₀ + Σₖ xₖ Gₖ`:
//!
//! * `F ≺ 0` with margin ε: `S = −F − εI ⪰ 0`;
//! * `F ≻ 0` with margin ε: `S = F − εI ⪰ 0`;
//! * `F = 0`: `S = F = 0` (every entry; the upper triangle if `F` is
//!   exactly symmetric; entries that are identically zero are dropped).
//!
//! A PSD cone of dimension d occupies d(d+1)/2 rows, the upper triangle in
//! column-major order (Clarabel's svec order: row `j(j+1)/2 + i` holds entry
//! `(i, j)`, `i ≤ j`). The values stored here are unscaled matrix entries; the
//! √2 of Clarabel's svec is applied only when building its matrices, and the
//! SDPA writer uses the entries as they are. No other scaling is applied.

use crate::problem::{ConeKind, Problem, Sense};

/// One cone of the lowered problem.
#[derive(Clone, Debug)]
pub(crate) struct ConeRows {
    /// Index of the constraint in the problem.
    pub(crate) constraint: usize,
    pub(crate) kind: ConeKind,
    /// First row.
    pub(crate) row0: usize,
}

/// The conic form: minimise `cᵀx + c₀` subject to `S(x) = g₀ + G x ∈ K`.
#[derive(Clone, Debug)]
pub(crate) struct Conic {
    pub(crate) n: usize,
    pub(crate) m: usize,
    pub(crate) c: Vec<f64>,
    pub(crate) c0: f64,
    pub(crate) cones: Vec<ConeRows>,
    /// Constant of each row (unscaled).
    pub(crate) g0: Vec<f64>,
    /// Whether each row is an off-diagonal entry of a PSD cone.
    pub(crate) offdiag: Vec<bool>,
    /// Column k of G: (row, value), rows increasing.
    pub(crate) cols: Vec<Vec<(usize, f64)>>,
}

pub(crate) fn lower(p: &Problem) -> Conic {
    let mut g0 = Vec::new();
    let mut offdiag = Vec::new();
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); p.n];
    let mut cones = Vec::with_capacity(p.constraints.len());
    for (ci, c) in p.constraints.iter().enumerate() {
        let a = &c.expr;
        let row0 = g0.len();
        match c.sense {
            Sense::NegDef | Sense::PosDef => {
                let d = a.rows;
                let s = if c.sense == Sense::NegDef { -1.0 } else { 1.0 };
                for j in 0..d {
                    for i in 0..=j {
                        let eps = if i == j { c.margin } else { 0.0 };
                        g0.push(s * a.constant[(i, j)] - eps);
                        offdiag.push(i != j);
                    }
                }
                for (k, m) in &a.terms {
                    let col = &mut cols[*k];
                    let mut r = row0;
                    for j in 0..d {
                        for i in 0..=j {
                            let v = m[(i, j)];
                            if v != 0.0 {
                                col.push((r, s * v));
                            }
                            r += 1;
                        }
                    }
                }
                cones.push(ConeRows {
                    constraint: ci,
                    kind: ConeKind::Psd(d),
                    row0,
                });
            }
            Sense::Zero => {
                let mut entries = Vec::new();
                for j in 0..a.cols {
                    let i_end = if c.eq_upper_only { j + 1 } else { a.rows };
                    for i in 0..i_end {
                        let trivial = a.constant[(i, j)] == 0.0
                            && a.terms.iter().all(|(_, m)| m[(i, j)] == 0.0);
                        if !trivial {
                            entries.push((i, j));
                        }
                    }
                }
                if entries.is_empty() {
                    continue;
                }
                for &(i, j) in &entries {
                    g0.push(a.constant[(i, j)]);
                    offdiag.push(false);
                }
                for (k, m) in &a.terms {
                    let col = &mut cols[*k];
                    for (r, &(i, j)) in entries.iter().enumerate() {
                        let v = m[(i, j)];
                        if v != 0.0 {
                            col.push((row0 + r, v));
                        }
                    }
                }
                cones.push(ConeRows {
                    constraint: ci,
                    kind: ConeKind::Zero(entries.len()),
                    row0,
                });
            }
        }
    }
    let mut c = vec![0.0; p.n];
    let mut c0 = 0.0;
    if let Some(obj) = &p.objective {
        c0 = obj.constant[(0, 0)];
        for (k, m) in &obj.terms {
            c[*k] = m[(0, 0)];
        }
    }
    Conic {
        n: p.n,
        m: g0.len(),
        c,
        c0,
        cones,
        g0,
        offdiag,
        cols,
    }
}

/// Row index → (i, j) of a PSD cone's svec (upper triangle, column-major).
pub(crate) fn svec_position(r: usize) -> (usize, usize) {
    // largest j with j(j+1)/2 <= r
    let mut j = ((((8 * r + 1) as f64).sqrt() - 1.0) / 2.0) as usize;
    while j * (j + 1) / 2 > r {
        j -= 1;
    }
    while (j + 1) * (j + 2) / 2 <= r {
        j += 1;
    }
    (r - j * (j + 1) / 2, j)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svec_positions() {
        let mut r = 0;
        for j in 0..20 {
            for i in 0..=j {
                assert_eq!(svec_position(r), (i, j));
                r += 1;
            }
        }
    }
}
