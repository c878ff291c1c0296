//! SDPA sparse export (`.dat-s`), to replay a problem in MOSEK, SDPA, CSDP
//! or SDPT3.
//!
//! SDPA's primal form is: minimise `Σₖ cₖ xₖ` subject to
//! `Σₖ Fₖ xₖ − F₀ ⪰ 0` (block-diagonal). With the lowering's slack matrices
//! `S(x) = G₀ + Σ xₖ Gₖ` (see the crate docs: `−F − εI` for `F ≺ 0`,
//! `F − εI` for `F ≻ 0`, margins included), each LMI constraint is one
//! block with `Fₖ = Gₖ` and `F₀ = −G₀`; its entries are written as
//! `matno blkno i j value` with `i ≤ j`, 1-based.
//!
//! Equalities: SDPA has no free equality block, so each equality entry
//! `e(x) = 0` becomes the pair `e(x) ≥ 0`, `−e(x) ≥ 0` in one diagonal
//! (LP) block, the last block, of size `−2q` for `q` entries (in the order
//! the lowering lists them: the upper triangle of symmetric matrices, all
//! entries otherwise, identically zero entries dropped). Interior-point
//! solvers accept this encoding but such a problem has no strictly feasible
//! point; expect slower convergence.
//!
//! The header comments (`*` lines) list the variables with their scalar
//! ranges and the blocks with their constraint labels; the objective's
//! constant, which SDPA has no field for, is given there too.

use crate::conic::{lower, svec_position};
use crate::error::{Error, Result};
use crate::problem::{ConeKind, Problem, Sense, VarKind};
use std::io::Write;

fn io(e: std::io::Error) -> Error {
    Error::Io {
        what: "SDPA export".into(),
        message: e.to_string(),
    }
}

/// Shortest representation that reads back to the same f64.
fn num(v: f64) -> String {
    format!("{v:e}")
}

impl Problem {
    /// Writes the problem in SDPA sparse format (see the module docs).
    pub fn write_sdpa<W: Write>(&self, w: &mut W) -> Result<()> {
        let conic = lower(self);
        let psd: Vec<_> = conic
            .cones
            .iter()
            .filter(|c| matches!(c.kind, ConeKind::Psd(_)))
            .collect();
        let zero: Vec<_> = conic
            .cones
            .iter()
            .filter(|c| matches!(c.kind, ConeKind::Zero(_)))
            .collect();
        let q: usize = zero.iter().map(|c| c.kind.rows()).sum();
        let nblocks = psd.len() + usize::from(q > 0);

        writeln!(
            w,
            "\"lmi-core export: {} scalar unknowns, {} blocks\"",
            conic.n, nblocks
        )
        .map_err(io)?;
        writeln!(w, "* minimise c'x + {} (objective constant)", num(conic.c0)).map_err(io)?;
        for v in &self.vars {
            let kind = match v.kind {
                VarKind::Symmetric => "symmetric, upper triangle column-major",
                VarKind::Full => "full, column-major",
                VarKind::Scalar => "scalar",
            };
            writeln!(
                w,
                "* x{}..x{}: {} ({}x{}, {})",
                v.offset + 1,
                v.offset + v.len,
                v.name,
                v.rows,
                v.cols,
                kind
            )
            .map_err(io)?;
        }
        for (b, c) in psd.iter().enumerate() {
            let d = &self.constraints[c.constraint];
            let rel = match d.sense {
                Sense::NegDef => "< 0",
                Sense::PosDef => "> 0",
                Sense::Zero => "= 0",
            };
            writeln!(
                w,
                "* block {}: {} [{}, {rel}, margin {}]",
                b + 1,
                d.label,
                d.category,
                num(d.margin)
            )
            .map_err(io)?;
        }
        if q > 0 {
            writeln!(
                w,
                "* block {}: equalities as pairs e >= 0, -e >= 0:",
                psd.len() + 1
            )
            .map_err(io)?;
            let mut r = 0;
            for c in &zero {
                let d = &self.constraints[c.constraint];
                writeln!(
                    w,
                    "*   diagonal {}..{}: {} [{}]",
                    2 * r + 1,
                    2 * (r + c.kind.rows()),
                    d.label,
                    d.category
                )
                .map_err(io)?;
                r += c.kind.rows();
            }
        }
        writeln!(w, "{}", conic.n).map_err(io)?;
        writeln!(w, "{nblocks}").map_err(io)?;
        let mut sizes: Vec<String> = psd
            .iter()
            .filter_map(|c| match c.kind {
                ConeKind::Psd(d) => Some(d.to_string()),
                ConeKind::Zero(_) => None,
            })
            .collect();
        if q > 0 {
            sizes.push(format!("-{}", 2 * q));
        }
        writeln!(w, "{}", sizes.join(" ")).map_err(io)?;
        let cs: Vec<String> = conic.c.iter().map(|&v| num(v)).collect();
        writeln!(w, "{}", cs.join(" ")).map_err(io)?;

        // row -> (block, i, j, sign) for every row of the conic form; an
        // equality row maps to two diagonal entries of the LP block.
        #[derive(Clone, Copy)]
        enum Dest {
            Psd { blk: usize, i: usize, j: usize },
            Lp { blk: usize, k: usize },
        }
        let mut dest = vec![Dest::Lp { blk: 0, k: 0 }; conic.m];
        for (b, c) in psd.iter().enumerate() {
            for r in 0..c.kind.rows() {
                let (i, j) = svec_position(r);
                dest[c.row0 + r] = Dest::Psd {
                    blk: b + 1,
                    i: i + 1,
                    j: j + 1,
                };
            }
        }
        let lp_blk = psd.len() + 1;
        let mut k = 0;
        for c in &zero {
            for r in 0..c.kind.rows() {
                dest[c.row0 + r] = Dest::Lp { blk: lp_blk, k };
                k += 1;
            }
        }
        let put = |w: &mut W, mat: usize, row: usize, v: f64| -> Result<()> {
            if v == 0.0 {
                return Ok(());
            }
            match dest[row] {
                Dest::Psd { blk, i, j } => {
                    writeln!(w, "{mat} {blk} {i} {j} {}", num(v)).map_err(io)
                }
                Dest::Lp { blk, k } => {
                    writeln!(w, "{mat} {blk} {0} {0} {1}", 2 * k + 1, num(v)).map_err(io)?;
                    writeln!(w, "{mat} {blk} {0} {0} {1}", 2 * k + 2, num(-v)).map_err(io)
                }
            }
        };
        for (row, &g) in conic.g0.iter().enumerate() {
            put(w, 0, row, -g)?;
        }
        for (col, entries) in conic.cols.iter().enumerate() {
            for &(row, v) in entries {
                put(w, col + 1, row, v)?;
            }
        }
        Ok(())
    }
}
