//! Block matrices of expressions, in particular symmetric ones given by their
//! upper blocks with `(*)` completion — the Schur-complement LMIs of the
//! paper, e.g. Eq. (32a):
//!
//! ```text
//! [ −Y   YAᵀ − WᵀBᵀ   YH_cᵀ   Wᵀ   ]
//! [ (*)  −Y           0       0    ]
//! [ (*)  0            −I      0    ]  ≺ 0
//! [ (*)  0            0       −R⁻¹ ]
//! ```
//!
//! is written
//!
//! ```
//! # use lmi_core::{Problem, sym_block, eye, STAR};
//! # use nalgebra::DMatrix;
//! # fn main() -> Result<(), lmi_core::Error> {
//! # let (a, b, h) = (DMatrix::<f64>::identity(4, 4), DMatrix::<f64>::zeros(4, 2), DMatrix::<f64>::identity(4, 4));
//! # let r_inv = DMatrix::<f64>::identity(2, 2);
//! # let mut p = Problem::new();
//! let y = p.sym("Y", 4);
//! let w = p.full("W", 2, 4);
//! let lmi = sym_block![
//!     [-&y, &y * a.transpose() - w.t() * b.transpose(), &y * h.transpose(), w.t()],
//!     [STAR, -&y,      0,         0],
//!     [STAR, 0,        eye(-1.0), 0],
//!     [STAR, 0,        0,         -&r_inv],
//! ]?;
//! assert_eq!(lmi.shape()?, (14, 14));
//! # Ok(()) }
//! ```
//!
//! Each block row either lists all blocks (those below the diagonal being
//! [`STAR`], or given explicitly — then they must equal the transpose of
//! their mirror), or only the blocks on and above the diagonal. `0` is a zero
//! block and [`eye`]`(s)` is `s·I`, both shaped from the other blocks of
//! their block row and column.

use crate::error::{Error, Result};
use crate::expr::{Affine, Expr};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// One block of a block matrix.
#[derive(Clone, Debug)]
pub enum Entry {
    /// An expression (constant or not).
    Expr(Expr),
    /// A zero block, shaped from its block row and column.
    Zero,
    /// `s·I`, shaped from its block row and column (must be square).
    Identity(f64),
    /// `(*)`: the transpose of the block in the mirrored position.
    Star,
    /// An entry that cannot be a block (e.g. the integer 2), with a description.
    Invalid(String),
}

/// The `(*)` entry of a symmetric block matrix.
pub const STAR: Entry = Entry::Star;

/// The block `s·I`, its size taken from its block row and column (e.g. `eye(-1.0)` for `−I`).
pub fn eye(s: f64) -> Entry {
    Entry::Identity(s)
}

/// Anything that can be a block: expressions, constant matrices, the
/// integer `0` (zero block), [`STAR`], [`eye`].
pub trait IntoEntry {
    /// Converts into a block entry.
    fn into_entry(self) -> Entry;
}

impl IntoEntry for Entry {
    fn into_entry(self) -> Entry {
        self
    }
}
impl IntoEntry for Expr {
    fn into_entry(self) -> Entry {
        Entry::Expr(self)
    }
}
impl IntoEntry for &Expr {
    fn into_entry(self) -> Entry {
        Entry::Expr(self.clone())
    }
}
impl IntoEntry for DMatrix<f64> {
    fn into_entry(self) -> Entry {
        Entry::Expr(Expr::constant(self))
    }
}
impl IntoEntry for &DMatrix<f64> {
    fn into_entry(self) -> Entry {
        Entry::Expr(Expr::constant(self.clone()))
    }
}
impl IntoEntry for i32 {
    fn into_entry(self) -> Entry {
        if self == 0 {
            Entry::Zero
        } else {
            Entry::Invalid(format!("the integer {self} (only 0 denotes a block)"))
        }
    }
}

/// Builds a symmetric block matrix: `sym_block![[a, b], [STAR, c]]` is
/// [`Block::sym`] of the converted rows; returns `Result<Expr, Error>`.
#[macro_export]
macro_rules! sym_block {
    ($( [ $($e:expr),* $(,)? ] ),* $(,)?) => {
        $crate::Block::sym(::std::vec![ $( ::std::vec![ $( $crate::IntoEntry::into_entry($e) ),* ] ),* ])
    };
}

/// Builds a general block matrix: `full_block![[a, b], [c, 0]]` is
/// [`Block::full`] of the converted rows; returns `Result<Expr, Error>`.
#[macro_export]
macro_rules! full_block {
    ($( [ $($e:expr),* $(,)? ] ),* $(,)?) => {
        $crate::Block::full(::std::vec![ $( ::std::vec![ $( $crate::IntoEntry::into_entry($e) ),* ] ),* ])
    };
}

/// Constructors of block matrices (see the module docs).
pub struct Block;

/// Relative tolerance for "symmetric" diagonal blocks and for explicit lower
/// blocks equal to the transpose of their mirror.
const SYM_TOL: f64 = 1e-10;

fn size_conflict(i: usize, j: usize, what: &str, had: usize, got: usize) -> Error {
    Error::BlockLayout {
        detail: format!("block ({i},{j}) gives {what} {got}, but another block of that block {what} gives {had}"),
    }
}

/// Records that block row/column `k` has size `s`.
fn set_size(
    sizes: &mut [Option<usize>],
    k: usize,
    s: usize,
    i: usize,
    j: usize,
    what: &str,
) -> Result<()> {
    match sizes[k] {
        Some(h) if h != s => Err(size_conflict(i, j, what, h, s)),
        _ => {
            sizes[k] = Some(s);
            Ok(())
        }
    }
}

fn unknown_size(k: usize, what: &str) -> Error {
    Error::BlockLayout {
        detail: format!(
            "the size of block {what} {k} cannot be inferred: it has only zero or identity blocks"
        ),
    }
}

/// Accumulates `Σ` of blocks placed at offsets.
struct Assembler {
    rows: usize,
    cols: usize,
    owner: Option<u64>,
    constant: DMatrix<f64>,
    terms: BTreeMap<usize, DMatrix<f64>>,
}

impl Assembler {
    fn new(rows: usize, cols: usize) -> Self {
        Assembler {
            rows,
            cols,
            owner: None,
            constant: DMatrix::zeros(rows, cols),
            terms: BTreeMap::new(),
        }
    }

    fn place(&mut self, r0: usize, c0: usize, a: &Affine, transpose: bool) -> Result<()> {
        match (self.owner, a.owner) {
            (Some(x), Some(y)) if x != y => {
                return Err(Error::ForeignExpression {
                    what: "block matrix".into(),
                })
            }
            (None, o) => self.owner = o,
            _ => {}
        }
        let put = |dst: &mut DMatrix<f64>, src: &DMatrix<f64>| {
            if transpose {
                dst.view_mut((r0, c0), (src.ncols(), src.nrows()))
                    .tr_copy_from(src);
            } else {
                dst.view_mut((r0, c0), (src.nrows(), src.ncols()))
                    .copy_from(src);
            }
        };
        put(&mut self.constant, &a.constant);
        let (rows, cols) = (self.rows, self.cols);
        for (k, m) in &a.terms {
            let dst = self
                .terms
                .entry(*k)
                .or_insert_with(|| DMatrix::zeros(rows, cols));
            put(dst, m);
        }
        Ok(())
    }

    fn finish(self) -> Affine {
        Affine {
            rows: self.rows,
            cols: self.cols,
            owner: self.owner,
            constant: self.constant,
            terms: self.terms.into_iter().collect(),
            var: None,
        }
    }
}

fn entry_affine(e: &Entry, i: usize, j: usize) -> Result<Option<&Affine>> {
    match e {
        Entry::Expr(x) => x.affine().map(Some).map_err(|err| Error::BlockLayout {
            detail: format!("block ({i},{j}): {err}"),
        }),
        Entry::Invalid(what) => Err(Error::BlockLayout {
            detail: format!("block ({i},{j}) is {what}"),
        }),
        _ => Ok(None),
    }
}

fn materialize(e: &Entry, rows: usize, cols: usize, i: usize, j: usize) -> Result<Option<Affine>> {
    match e {
        Entry::Identity(s) => {
            if rows != cols {
                return Err(Error::BlockLayout {
                    detail: format!(
                        "block ({i},{j}) is an identity but its block is {rows}×{cols}"
                    ),
                });
            }
            if !s.is_finite() {
                return Err(Error::NonFinite {
                    what: format!("identity block ({i},{j})"),
                    row: 0,
                    col: 0,
                });
            }
            Ok(Some(Affine::constant(DMatrix::identity(rows, rows) * *s)))
        }
        _ => Ok(None),
    }
}

impl Block {
    /// A symmetric block matrix from its block rows (see the module docs):
    /// row `i` has either `n` entries (entries left of the diagonal are
    /// [`STAR`] or explicit transposes of their mirror) or `n − i` entries
    /// (diagonal and above). Diagonal blocks must be symmetric (relative
    /// tolerance 1e-10; they are then symmetrised). Errors name the block.
    pub fn sym(rows: Vec<Vec<Entry>>) -> Result<Expr> {
        let n = rows.len();
        if n == 0 {
            return Err(Error::BlockLayout {
                detail: "no block rows".into(),
            });
        }
        // upper[i][j - i] for j >= i; lower: explicit entries left of the diagonal
        let mut upper: Vec<Vec<Entry>> = Vec::with_capacity(n);
        let mut lower: Vec<(usize, usize, Entry)> = Vec::new();
        for (i, row) in rows.into_iter().enumerate() {
            if row.len() == n {
                let mut it = row.into_iter();
                for j in 0..i {
                    match it.next() {
                        Some(Entry::Star) => {}
                        Some(e) => lower.push((i, j, e)),
                        None => unreachable!(),
                    }
                }
                upper.push(it.collect());
            } else if row.len() == n - i {
                upper.push(row);
            } else {
                return Err(Error::BlockLayout {
                    detail: format!(
                        "block row {i} has {} blocks; expected {n} (full row) or {} (diagonal and right of it)",
                        row.len(),
                        n - i
                    ),
                });
            }
        }
        // sizes
        let mut size: Vec<Option<usize>> = vec![None; n];
        for (i, row) in upper.iter().enumerate() {
            for (d, e) in row.iter().enumerate() {
                let j = i + d;
                if let Entry::Star = e {
                    return Err(Error::BlockLayout {
                        detail: format!("block ({i},{j}) is (*) but lies on or above the diagonal"),
                    });
                }
                if let Some(a) = entry_affine(e, i, j)? {
                    set_size(&mut size, i, a.rows, i, j, "row")?;
                    set_size(&mut size, j, a.cols, i, j, "column")?;
                }
            }
        }
        for (i, j, e) in &lower {
            if let Some(a) = entry_affine(e, *i, *j)? {
                set_size(&mut size, *i, a.rows, *i, *j, "row")?;
                set_size(&mut size, *j, a.cols, *i, *j, "column")?;
            }
        }
        let mut sizes = Vec::with_capacity(n);
        for (k, s) in size.iter().enumerate() {
            sizes.push(s.ok_or_else(|| unknown_size(k, "row"))?);
        }
        let mut off = vec![0; n + 1];
        for k in 0..n {
            off[k + 1] = off[k] + sizes[k];
        }
        let total = off[n];
        let mut asm = Assembler::new(total, total);
        for (i, row) in upper.iter().enumerate() {
            for (d, e) in row.iter().enumerate() {
                let j = i + d;
                let owned;
                let a = match entry_affine(e, i, j)? {
                    Some(a) => a,
                    None => match materialize(e, sizes[i], sizes[j], i, j)? {
                        Some(a) => {
                            owned = a;
                            &owned
                        }
                        None => continue,
                    },
                };
                if i == j {
                    a.check_symmetric(&format!("diagonal block ({i},{i})"), SYM_TOL)?;
                    let mut s = a.clone();
                    s.symmetrize();
                    asm.place(off[i], off[i], &s, false)?;
                } else {
                    asm.place(off[i], off[j], a, false)?;
                    asm.place(off[j], off[i], a, true)?;
                }
            }
        }
        let mut result = asm.finish();
        // explicit lower blocks must equal the transpose of their mirror
        for (i, j, e) in &lower {
            let owned;
            let given = match entry_affine(e, *i, *j)? {
                Some(a) => a,
                None => match materialize(e, sizes[*i], sizes[*j], *i, *j)? {
                    Some(a) => {
                        owned = a;
                        &owned
                    }
                    None => {
                        owned = Affine::zeros(sizes[*i], sizes[*j]);
                        &owned
                    }
                },
            };
            let mirror = extract(&result, off[*i], off[*j], sizes[*i], sizes[*j]);
            let mut diff = mirror.clone();
            diff.axpy(-1.0, given, "block comparison")?;
            let scale = max_abs(&mirror).max(max_abs(given)).max(f64::MIN_POSITIVE);
            if max_abs(&diff) > SYM_TOL * scale {
                return Err(Error::BlockLayout {
                    detail: format!(
                        "block ({i},{j}) is given explicitly but is not the transpose of block ({j},{i}); use STAR"
                    ),
                });
            }
        }
        result.var = None;
        Ok(Expr::ok(result))
    }

    /// A general block matrix: every block given (no [`STAR`]); `0` and
    /// [`eye`] are shaped from their block row and column.
    pub fn full(rows: Vec<Vec<Entry>>) -> Result<Expr> {
        let nr = rows.len();
        if nr == 0 {
            return Err(Error::BlockLayout {
                detail: "no block rows".into(),
            });
        }
        let nc = rows[0].len();
        let mut h = vec![None; nr];
        let mut w = vec![None; nc];
        for (i, row) in rows.iter().enumerate() {
            if row.len() != nc {
                return Err(Error::BlockLayout {
                    detail: format!(
                        "block row {i} has {} blocks but block row 0 has {nc}",
                        row.len()
                    ),
                });
            }
            for (j, e) in row.iter().enumerate() {
                if let Entry::Star = e {
                    return Err(Error::BlockLayout {
                        detail: format!(
                            "block ({i},{j}) is (*), which only symmetric block matrices allow"
                        ),
                    });
                }
                if let Some(a) = entry_affine(e, i, j)? {
                    set_size(&mut h, i, a.rows, i, j, "row")?;
                    set_size(&mut w, j, a.cols, i, j, "column")?;
                }
            }
        }
        let mut hs = Vec::with_capacity(nr);
        for (k, s) in h.iter().enumerate() {
            hs.push(s.ok_or_else(|| unknown_size(k, "row"))?);
        }
        let mut ws = Vec::with_capacity(nc);
        for (k, s) in w.iter().enumerate() {
            ws.push(s.ok_or_else(|| unknown_size(k, "column"))?);
        }
        let (tr, tc) = (hs.iter().sum(), ws.iter().sum());
        let mut asm = Assembler::new(tr, tc);
        let mut r0 = 0;
        for (i, row) in rows.iter().enumerate() {
            let mut c0 = 0;
            for (j, e) in row.iter().enumerate() {
                let owned;
                let a = match entry_affine(e, i, j)? {
                    Some(a) => Some(a),
                    None => match materialize(e, hs[i], ws[j], i, j)? {
                        Some(a) => {
                            owned = a;
                            Some(&owned)
                        }
                        None => None,
                    },
                };
                if let Some(a) = a {
                    asm.place(r0, c0, a, false)?;
                }
                c0 += ws[j];
            }
            r0 += hs[i];
        }
        Ok(Expr::ok(asm.finish()))
    }
}

fn extract(a: &Affine, r0: usize, c0: usize, r: usize, c: usize) -> Affine {
    let terms = a
        .terms
        .iter()
        .map(|(k, m)| (*k, m.view((r0, c0), (r, c)).clone_owned()))
        .filter(|(_, m)| m.iter().any(|&v| v != 0.0))
        .collect();
    Affine {
        rows: r,
        cols: c,
        owner: a.owner,
        constant: a.constant.view((r0, c0), (r, c)).clone_owned(),
        terms,
        var: None,
    }
}

fn max_abs(a: &Affine) -> f64 {
    let mut m = a.constant.amax();
    for (_, t) in &a.terms {
        m = m.max(t.amax());
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn star_completion_and_explicit_lower() {
        let a = dmatrix![1.0, 2.0; 2.0, 5.0];
        let b = dmatrix![1.0, 0.0, 3.0; 4.0, 5.0, 6.0];
        let m1 = crate::sym_block![[&a, &b], [STAR, eye(-2.0)]].unwrap();
        let m2 = crate::sym_block![[&a, &b], [b.transpose(), eye(-2.0)]].unwrap();
        let m3 = crate::sym_block![[&a, &b], [eye(-2.0)]].unwrap();
        let v = m1.eval(&[]).unwrap();
        assert_eq!(v, m2.eval(&[]).unwrap());
        assert_eq!(v, m3.eval(&[]).unwrap());
        assert_eq!(v.view((2, 0), (3, 2)).clone_owned(), b.transpose());
        assert_eq!(
            v.view((2, 2), (3, 3)).clone_owned(),
            DMatrix::identity(3, 3) * -2.0
        );
        // a wrong explicit lower block is an error
        assert!(crate::sym_block![[&a, &b], [0, eye(-2.0)]].is_err());
        // a nonsymmetric diagonal block is an error
        assert!(crate::sym_block![[&b.transpose()]].is_err());
        // inconsistent sizes
        let e = crate::sym_block![[&a, &b], [STAR, &a]].unwrap_err();
        assert!(matches!(e, Error::BlockLayout { .. }), "{e}");
        // unknown size
        let e = crate::sym_block![[&a, 0], [STAR, 0]].unwrap_err();
        assert!(e.to_string().contains("cannot be inferred"), "{e}");
        // invalid integer
        assert!(crate::sym_block![[&a, 1], [STAR, &a]].is_err());
    }

    #[test]
    fn full_blocks() {
        let a = dmatrix![1.0, 2.0];
        let m = crate::full_block![[&a, 0], [0, dmatrix![3.0]]].unwrap();
        assert_eq!(m.shape().unwrap(), (2, 3));
        assert_eq!(m.eval(&[]).unwrap(), dmatrix![1.0, 2.0, 0.0; 0.0, 0.0, 3.0]);
    }
}
