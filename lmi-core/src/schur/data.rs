//! The block-sparse data of the dual-form SDP `min cᵀx s.t. Z = F₀ + Σᵢ xᵢ Fᵢ ⪰ 0`
//! built from the lowering's conic form, and its scaling.
//!
//! Each PSD cone of the lowering is one block; its constant `g₀` becomes
//! `F₀` (dense, symmetric) and each column of `G` becomes the sparse
//! symmetric `Fᵢ` of the unknowns that touch the block (upper-triangle
//! entries `(a, b, v)`, `a ≤ b`: the matrix has `v` at `(a, b)` and `(b, a)`).
//!
//! Scaling (both leave the feasible set and the minimiser unchanged):
//! every unknown `xᵢ = dᵢ x̃ᵢ` (column scaling, `dᵢ = 1 / maxᵦ ‖Fᵢᵦ‖_max`),
//! then every block `Z̃ᵦ = sᵦ Zᵦ` (`sᵦ = 1 / max(‖F₀ᵦ‖_max, maxᵢ ‖F̃ᵢᵦ‖_max)`,
//! `Zᵦ ⪰ 0 ⇔ sᵦ Zᵦ ⪰ 0`), and the objective `c̃ = D c / ‖D c‖_∞`.

use crate::conic::{svec_position, Conic};
use crate::problem::ConeKind;
use nalgebra::DMatrix;

/// One block `b` of the SDP.
#[derive(Clone, Debug)]
pub(crate) struct Block {
    /// Dimension d of the block.
    pub(crate) d: usize,
    /// `F₀ᵦ` (scaled).
    pub(crate) f0: DMatrix<f64>,
    /// The unknowns that touch the block, increasing.
    pub(crate) vars: Vec<usize>,
    /// `Fᵢᵦ` of `vars[l]` (scaled): upper-triangle entries `(a, b, v)`.
    pub(crate) ent: Vec<Vec<(usize, usize, f64)>>,
    /// The columns where `Fᵢᵦ` of `vars[l]` has entries, increasing.
    pub(crate) cols: Vec<Vec<usize>>,
}

/// The scaled SDP.
#[derive(Clone, Debug)]
pub(crate) struct SdpData {
    /// Number of unknowns.
    pub(crate) n: usize,
    /// Scaled objective `c̃`.
    pub(crate) c: Vec<f64>,
    /// The blocks.
    pub(crate) blocks: Vec<Block>,
    /// `dᵢ`: the lowering's unknown is `xᵢ = dᵢ x̃ᵢ`.
    pub(crate) col_scale: Vec<f64>,
    /// The objective's scale: `cᵀx = obj_scale · c̃ᵀx̃`.
    pub(crate) obj_scale: f64,
}

/// Why the data cannot be handled by the Schur backend.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Unsupported {
    /// The lowering has equality (zero-cone) rows.
    Equalities(usize),
    /// No unknowns, or no PSD block.
    Empty,
}

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unsupported::Equalities(k) => write!(f, "{k} equality rows"),
            Unsupported::Empty => write!(f, "no unknowns or no LMI"),
        }
    }
}

impl SdpData {
    /// Builds the scaled SDP from the lowering.
    pub(crate) fn from_conic(conic: &Conic) -> Result<SdpData, Unsupported> {
        let eq: usize = conic
            .cones
            .iter()
            .map(|c| match c.kind {
                ConeKind::Zero(k) => k,
                ConeKind::Psd(_) => 0,
            })
            .sum();
        if eq > 0 {
            return Err(Unsupported::Equalities(eq));
        }
        if conic.n == 0 || conic.cones.is_empty() {
            return Err(Unsupported::Empty);
        }
        // Row → (block, a, b).
        let mut row_block = vec![(0usize, 0usize, 0usize); conic.m];
        let mut blocks = Vec::with_capacity(conic.cones.len());
        for (bi, cone) in conic.cones.iter().enumerate() {
            let ConeKind::Psd(d) = cone.kind else {
                unreachable!("zero cones rejected above")
            };
            let mut f0 = DMatrix::zeros(d, d);
            for r in 0..d * (d + 1) / 2 {
                let (a, b) = svec_position(r);
                row_block[cone.row0 + r] = (bi, a, b);
                f0[(a, b)] = conic.g0[cone.row0 + r];
                f0[(b, a)] = conic.g0[cone.row0 + r];
            }
            blocks.push(Block {
                d,
                f0,
                vars: Vec::new(),
                ent: Vec::new(),
                cols: Vec::new(),
            });
        }
        // Column scaling.
        let col_scale: Vec<f64> = conic
            .cols
            .iter()
            .map(|col| {
                let m = col.iter().fold(0.0f64, |m, &(_, v)| m.max(v.abs()));
                if m > 0.0 {
                    1.0 / m
                } else {
                    1.0
                }
            })
            .collect();
        for (k, col) in conic.cols.iter().enumerate() {
            for &(r, v) in col {
                let (bi, a, b) = row_block[r];
                let blk = &mut blocks[bi];
                if blk.vars.last() != Some(&k) {
                    blk.vars.push(k);
                    blk.ent.push(Vec::new());
                }
                blk.ent
                    .last_mut()
                    .expect("pushed above")
                    .push((a, b, v * col_scale[k]));
            }
        }
        for blk in &mut blocks {
            blk.cols = blk
                .ent
                .iter()
                .map(|e| {
                    let mut c: Vec<usize> = e.iter().flat_map(|&(a, b, _)| [a, b]).collect();
                    c.sort_unstable();
                    c.dedup();
                    c
                })
                .collect();
        }
        // Block scaling.
        for blk in &mut blocks {
            let mut m = blk.f0.amax();
            for e in &blk.ent {
                m = e.iter().fold(m, |m, &(_, _, v)| m.max(v.abs()));
            }
            let s = if m > 0.0 { 1.0 / m } else { 1.0 };
            blk.f0 *= s;
            for e in &mut blk.ent {
                for t in e.iter_mut() {
                    t.2 *= s;
                }
            }
        }
        let dc: Vec<f64> = conic.c.iter().zip(&col_scale).map(|(c, d)| c * d).collect();
        let cmax = dc.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let obj_scale = if cmax > 0.0 { cmax } else { 1.0 };
        Ok(SdpData {
            n: conic.n,
            c: dc.iter().map(|v| v / obj_scale).collect(),
            blocks,
            col_scale,
            obj_scale,
        })
    }

    /// Total dimension `Σᵦ dᵦ` (the μ normaliser).
    pub(crate) fn total_dim(&self) -> usize {
        self.blocks.iter().map(|b| b.d).sum()
    }
}

impl Block {
    /// `F₀ᵦ + Σᵢ xᵢ Fᵢᵦ` (with `with_f0`), or `Σᵢ xᵢ Fᵢᵦ`, into `out`.
    pub(crate) fn eval(&self, x: &[f64], with_f0: bool, out: &mut DMatrix<f64>) {
        if with_f0 {
            out.copy_from(&self.f0);
        } else {
            out.fill(0.0);
        }
        for (l, &k) in self.vars.iter().enumerate() {
            let xk = x[k];
            if xk == 0.0 {
                continue;
            }
            for &(a, b, v) in &self.ent[l] {
                out[(a, b)] += xk * v;
                if a != b {
                    out[(b, a)] += xk * v;
                }
            }
        }
    }

    /// `tr(Fᵢᵦ T)` of local unknown `l` for any (not necessarily
    /// symmetric) `T`.
    #[inline]
    pub(crate) fn trace_with(&self, l: usize, t: &DMatrix<f64>) -> f64 {
        self.ent[l]
            .iter()
            .map(|&(a, b, v)| {
                if a == b {
                    v * t[(a, a)]
                } else {
                    v * (t[(a, b)] + t[(b, a)])
                }
            })
            .sum()
    }

    /// Frobenius norm of `Fᵢᵦ` of local unknown `l`.
    pub(crate) fn norm_f(&self, l: usize) -> f64 {
        self.ent[l]
            .iter()
            .map(|&(a, b, v)| if a == b { v * v } else { 2.0 * v * v })
            .sum::<f64>()
            .sqrt()
    }
}
