//! Affine matrix expressions over decision variables.
//!
//! An [`Expr`] of shape r×c stands for `C + Σₖ xₖ Fₖ`, with constant `C`
//! and one coefficient matrix `Fₖ` per scalar unknown `xₖ` it depends on.
//! Expressions are written with the usual operators:
//!
//! * `a + b`, `a - b`, `-a` between expressions, or with a constant
//!   `DMatrix<f64>` on either side;
//! * `a * b` when at least one side is constant (a `DMatrix<f64>` or a
//!   constant `Expr`): constant left and right products;
//! * `s * a`, `a * s`, `a / s` with `s: f64`;
//! * [`Expr::t`] (transpose), [`Expr::trace`], [`Expr::lkron`] (`L ⊗ a`),
//!   [`Expr::rkron`] (`a ⊗ M`), [`Expr::times_identity`], [`Expr::he`] (`a + aᵀ`).
//!
//! Operators cannot return `Result`, so a shape mismatch (or a non-affine
//! product) does not panic: it yields an expression that carries the
//! [`Error`] — naming the operation and both shapes — through every later
//! operation, and the first fallible call that consumes it
//! ([`Problem::add`](crate::Problem::add), [`Block::sym`](crate::Block::sym),
//! [`Expr::shape`], [`Expr::check`], [`Expr::eval`] …) returns that error.

use crate::error::{Error, Result};
use nalgebra::DMatrix;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// An affine matrix expression `C + Σₖ xₖ Fₖ` (or the error that arose while
/// building it). Cheap to clone for small problems (dense coefficients).
#[derive(Clone, Debug)]
pub struct Expr {
    pub(crate) inner: Result<Affine>,
}

/// The checked content of an [`Expr`].
#[derive(Clone, Debug)]
pub(crate) struct Affine {
    pub(crate) rows: usize,
    pub(crate) cols: usize,
    /// Id of the problem whose variables appear (None for constants).
    pub(crate) owner: Option<u64>,
    pub(crate) constant: DMatrix<f64>,
    /// (scalar index, coefficient), sorted by index, unique, no exact-zero matrices.
    pub(crate) terms: Vec<(usize, DMatrix<f64>)>,
    /// Set when the expression is exactly one decision variable (its index in the problem).
    pub(crate) var: Option<usize>,
}

fn shape_of(m: &DMatrix<f64>) -> (usize, usize) {
    (m.nrows(), m.ncols())
}

fn is_zero(m: &DMatrix<f64>) -> bool {
    m.iter().all(|&v| v == 0.0)
}

/// `dst += s · src` (same shapes), in place.
fn add_scaled(dst: &mut DMatrix<f64>, s: f64, src: &DMatrix<f64>) {
    for (d, v) in dst.as_mut_slice().iter_mut().zip(src.as_slice()) {
        *d += s * v;
    }
}

fn merge_owner(a: Option<u64>, b: Option<u64>, op: &str) -> Result<Option<u64>> {
    match (a, b) {
        (Some(x), Some(y)) if x != y => Err(Error::ForeignExpression {
            what: op.to_string(),
        }),
        (Some(x), _) | (_, Some(x)) => Ok(Some(x)),
        _ => Ok(None),
    }
}

impl Affine {
    pub(crate) fn zeros(rows: usize, cols: usize) -> Self {
        Affine {
            rows,
            cols,
            owner: None,
            constant: DMatrix::zeros(rows, cols),
            terms: Vec::new(),
            var: None,
        }
    }

    pub(crate) fn constant(m: DMatrix<f64>) -> Self {
        Affine {
            rows: m.nrows(),
            cols: m.ncols(),
            owner: None,
            constant: m,
            terms: Vec::new(),
            var: None,
        }
    }

    pub(crate) fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }

    pub(crate) fn is_constant(&self) -> bool {
        self.terms.is_empty()
    }

    /// Applies `f` to the constant and every coefficient (a linear map), dropping zero terms.
    fn map(&self, rows: usize, cols: usize, f: impl Fn(&DMatrix<f64>) -> DMatrix<f64>) -> Affine {
        let terms = self
            .terms
            .iter()
            .map(|(k, m)| (*k, f(m)))
            .filter(|(_, m)| !is_zero(m))
            .collect();
        Affine {
            rows,
            cols,
            owner: self.owner,
            constant: f(&self.constant),
            terms,
            var: None,
        }
    }

    fn scale_in_place(&mut self, s: f64) {
        self.constant *= s;
        for (_, m) in &mut self.terms {
            *m *= s;
        }
        if s == 0.0 {
            self.terms.clear();
        }
        self.var = None;
    }

    /// `self += s * other`; shapes must already agree.
    pub(crate) fn axpy(&mut self, s: f64, other: &Affine, op: &'static str) -> Result<()> {
        if self.shape() != other.shape() {
            return Err(Error::ShapeMismatch {
                op,
                left: self.shape(),
                right: other.shape(),
            });
        }
        self.owner = merge_owner(self.owner, other.owner, op)?;
        self.var = None;
        add_scaled(&mut self.constant, s, &other.constant);
        if other.terms.is_empty() {
            return Ok(());
        }
        let scaled = |m: &DMatrix<f64>| {
            let mut r = m.clone();
            r *= s;
            r
        };
        let mine = std::mem::take(&mut self.terms);
        let mut out = Vec::with_capacity(mine.len() + other.terms.len());
        let mut theirs = other.terms.iter().peekable();
        for (ka, mut ma) in mine {
            while let Some((kb, mb)) = theirs.next_if(|(kb, _)| *kb < ka) {
                let m = scaled(mb);
                if !is_zero(&m) {
                    out.push((*kb, m));
                }
            }
            if let Some((_, mb)) = theirs.next_if(|(kb, _)| *kb == ka) {
                add_scaled(&mut ma, s, mb);
                if !is_zero(&ma) {
                    out.push((ka, ma));
                }
            } else {
                out.push((ka, ma));
            }
        }
        for (kb, mb) in theirs {
            let m = scaled(mb);
            if !is_zero(&m) {
                out.push((*kb, m));
            }
        }
        self.terms = out;
        Ok(())
    }

    pub(crate) fn transpose(&self) -> Affine {
        self.map(self.cols, self.rows, |m| m.transpose())
    }

    fn lmul(&self, c: &DMatrix<f64>) -> Result<Affine> {
        if c.ncols() != self.rows {
            return Err(Error::ShapeMismatch {
                op: "product",
                left: shape_of(c),
                right: self.shape(),
            });
        }
        Ok(self.map(c.nrows(), self.cols, |m| c * m))
    }

    fn rmul(&self, c: &DMatrix<f64>) -> Result<Affine> {
        if self.cols != c.nrows() {
            return Err(Error::ShapeMismatch {
                op: "product",
                left: self.shape(),
                right: shape_of(c),
            });
        }
        Ok(self.map(self.rows, c.ncols(), |m| m * c))
    }

    /// Evaluates at the point `x` (all scalar unknowns of the problem).
    pub(crate) fn eval(&self, x: &[f64]) -> DMatrix<f64> {
        let mut v = self.constant.clone();
        for (k, m) in &self.terms {
            v += m * x[*k];
        }
        v
    }

    /// Entry-wise `|C| + Σ |xₖ| |Fₖ|`: the magnitude of the terms summed when evaluating at `x`.
    pub(crate) fn eval_magnitude(&self, x: &[f64]) -> DMatrix<f64> {
        let mut v = self.constant.abs();
        for (k, m) in &self.terms {
            v += m.abs() * x[*k].abs();
        }
        v
    }

    /// Largest `|F − Fᵀ|` over constant and coefficients, with its position, and the largest `|F|`.
    pub(crate) fn asymmetry(&self) -> (f64, usize, usize, f64) {
        let mut worst = (0.0, 0, 0);
        let mut scale: f64 = 0.0;
        let mut visit = |m: &DMatrix<f64>| {
            for j in 0..m.ncols() {
                for i in 0..m.nrows() {
                    scale = scale.max(m[(i, j)].abs());
                    if i < j {
                        let d = (m[(i, j)] - m[(j, i)]).abs();
                        if d > worst.0 {
                            worst = (d, i, j);
                        }
                    }
                }
            }
        };
        visit(&self.constant);
        for (_, m) in &self.terms {
            visit(m);
        }
        (worst.0, worst.1, worst.2, scale)
    }

    /// Errors unless square and symmetric to `rel_tol` relative to its largest coefficient.
    pub(crate) fn check_symmetric(&self, what: &str, rel_tol: f64) -> Result<()> {
        if self.rows != self.cols {
            return Err(Error::NotSquare {
                what: what.to_string(),
                shape: self.shape(),
            });
        }
        let (d, i, j, scale) = self.asymmetry();
        if d > rel_tol * scale.max(f64::MIN_POSITIVE) {
            return Err(Error::NotSymmetric {
                what: what.to_string(),
                row: i,
                col: j,
                diff: d,
            });
        }
        Ok(())
    }

    /// Replaces every matrix by its symmetric part (square expressions only).
    pub(crate) fn symmetrize(&mut self) {
        let f = |m: &mut DMatrix<f64>| {
            let t = m.transpose();
            *m += t;
            *m *= 0.5;
        };
        f(&mut self.constant);
        for (_, m) in &mut self.terms {
            f(m);
        }
    }

    fn kron_left(&self, l: &DMatrix<f64>) -> Affine {
        self.map(l.nrows() * self.rows, l.ncols() * self.cols, |m| {
            l.kronecker(m)
        })
    }

    fn kron_right(&self, r: &DMatrix<f64>) -> Affine {
        self.map(self.rows * r.nrows(), self.cols * r.ncols(), |m| {
            m.kronecker(r)
        })
    }
}

impl Expr {
    pub(crate) fn ok(a: Affine) -> Expr {
        Expr { inner: Ok(a) }
    }

    pub(crate) fn err(e: Error) -> Expr {
        Expr { inner: Err(e) }
    }

    pub(crate) fn affine(&self) -> Result<&Affine> {
        self.inner.as_ref().map_err(Clone::clone)
    }

    /// A constant expression. Non-finite entries give an erroneous expression.
    pub fn constant(m: DMatrix<f64>) -> Expr {
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                if !m[(i, j)].is_finite() {
                    return Expr::err(Error::NonFinite {
                        what: "constant matrix".into(),
                        row: i,
                        col: j,
                    });
                }
            }
        }
        Expr::ok(Affine::constant(m))
    }

    /// The constant 1×1 expression `s`.
    pub fn scalar_constant(s: f64) -> Expr {
        Expr::constant(DMatrix::from_element(1, 1, s))
    }

    /// The constant n×n identity.
    pub fn identity(n: usize) -> Expr {
        Expr::ok(Affine::constant(DMatrix::identity(n, n)))
    }

    /// The constant r×c zero matrix.
    pub fn zeros(rows: usize, cols: usize) -> Expr {
        Expr::ok(Affine::zeros(rows, cols))
    }

    /// Shape (rows, cols), or the error carried by the expression.
    pub fn shape(&self) -> Result<(usize, usize)> {
        self.affine().map(Affine::shape)
    }

    /// Returns the expression itself, or the error it carries (for `?` after
    /// a chain of operators).
    pub fn check(self) -> Result<Expr> {
        match self.inner {
            Ok(_) => Ok(self),
            Err(e) => Err(e),
        }
    }

    /// The error carried by the expression, if any.
    pub fn error(&self) -> Option<&Error> {
        self.inner.as_ref().err()
    }

    /// True if the expression depends on no decision variable (errors: false).
    pub fn is_constant(&self) -> bool {
        self.inner
            .as_ref()
            .map(Affine::is_constant)
            .unwrap_or(false)
    }

    /// Number of scalar unknowns the expression depends on.
    pub fn n_terms(&self) -> usize {
        self.inner.as_ref().map(|a| a.terms.len()).unwrap_or(0)
    }

    /// The transpose.
    pub fn t(&self) -> Expr {
        match &self.inner {
            Ok(a) => Expr::ok(a.transpose()),
            Err(e) => Expr::err(e.clone()),
        }
    }

    /// Alias of [`Expr::t`].
    pub fn transpose(&self) -> Expr {
        self.t()
    }

    /// `self + selfᵀ` (the "He" operator of LMI texts); square expressions only.
    pub fn he(&self) -> Expr {
        match &self.inner {
            Ok(a) if a.rows != a.cols => Expr::err(Error::NotSquare {
                what: "argument of he()".into(),
                shape: a.shape(),
            }),
            _ => self + self.t(),
        }
    }

    /// The trace, a 1×1 expression; square expressions only.
    pub fn trace(&self) -> Expr {
        let a = match self.affine() {
            Ok(a) => a,
            Err(e) => return Expr::err(e),
        };
        if a.rows != a.cols {
            return Expr::err(Error::NotSquare {
                what: "argument of trace()".into(),
                shape: a.shape(),
            });
        }
        Expr::ok(a.map(1, 1, |m| DMatrix::from_element(1, 1, m.trace())))
    }

    /// The Kronecker product `L ⊗ self` with a constant `L` (block (i,j) is `L[i,j]·self`).
    pub fn lkron(&self, l: &DMatrix<f64>) -> Expr {
        match &self.inner {
            Ok(a) => Expr::ok(a.kron_left(l)),
            Err(e) => Expr::err(e.clone()),
        }
    }

    /// The Kronecker product `self ⊗ M` with a constant `M`.
    pub fn rkron(&self, m: &DMatrix<f64>) -> Expr {
        match &self.inner {
            Ok(a) => Expr::ok(a.kron_right(m)),
            Err(e) => Expr::err(e.clone()),
        }
    }

    /// For a 1×1 expression `g`, the n×n matrix `g·I` (e.g. `γI` of Eq. (19c)).
    pub fn times_identity(&self, n: usize) -> Expr {
        match &self.inner {
            Ok(a) if a.shape() != (1, 1) => Expr::err(Error::ShapeMismatch {
                op: "times_identity (needs a 1×1 expression)",
                left: a.shape(),
                right: (n, n),
            }),
            Ok(a) => Expr::ok(a.kron_right(&DMatrix::identity(n, n))),
            Err(e) => Expr::err(e.clone()),
        }
    }

    /// Evaluates the expression at a point `x` (the values of all scalar
    /// unknowns of its problem, e.g. [`Solution::x`](crate::Solution::x)).
    pub fn eval(&self, x: &[f64]) -> Result<DMatrix<f64>> {
        let a = self.affine()?;
        if let Some((k, _)) = a.terms.last() {
            if *k >= x.len() {
                return Err(Error::PointLength {
                    expected: *k + 1,
                    got: x.len(),
                });
            }
        }
        Ok(a.eval(x))
    }

    /// The constant part `C` of `C + Σ xₖ Fₖ`.
    pub fn constant_part(&self) -> Result<DMatrix<f64>> {
        Ok(self.affine()?.constant.clone())
    }

    /// The coefficient matrices `(k, Fₖ)` of the scalar unknowns it depends on, sorted by `k`.
    pub fn coefficients(&self) -> Result<Vec<(usize, DMatrix<f64>)>> {
        Ok(self.affine()?.terms.clone())
    }
}

impl From<DMatrix<f64>> for Expr {
    fn from(m: DMatrix<f64>) -> Expr {
        Expr::constant(m)
    }
}

impl From<&DMatrix<f64>> for Expr {
    fn from(m: &DMatrix<f64>) -> Expr {
        Expr::constant(m.clone())
    }
}

impl From<f64> for Expr {
    fn from(s: f64) -> Expr {
        Expr::scalar_constant(s)
    }
}

impl From<&Expr> for Expr {
    fn from(e: &Expr) -> Expr {
        e.clone()
    }
}

// ---------------------------------------------------------------- operators

fn add_owned(a: Expr, b: &Expr, s: f64, op: &'static str) -> Expr {
    match (a.inner, &b.inner) {
        (Err(e), _) => Expr::err(e),
        (_, Err(e)) => Expr::err(e.clone()),
        (Ok(mut x), Ok(y)) => match x.axpy(s, y, op) {
            Ok(()) => Expr::ok(x),
            Err(e) => Expr::err(e),
        },
    }
}

fn mul_ref(a: &Expr, b: &Expr) -> Expr {
    match (&a.inner, &b.inner) {
        (Err(e), _) | (_, Err(e)) => Expr::err(e.clone()),
        (Ok(x), Ok(y)) => {
            let r = if y.is_constant() {
                x.rmul(&y.constant)
            } else if x.is_constant() {
                y.lmul(&x.constant)
            } else {
                Err(Error::NotAffine {
                    left: x.shape(),
                    right: y.shape(),
                })
            };
            match r {
                Ok(r) => Expr::ok(r),
                Err(e) => Expr::err(e),
            }
        }
    }
}

fn lmul_const(c: &DMatrix<f64>, b: &Expr) -> Expr {
    match &b.inner {
        Err(e) => Expr::err(e.clone()),
        Ok(y) => match y.lmul(c) {
            Ok(r) => Expr::ok(r),
            Err(e) => Expr::err(e),
        },
    }
}

fn rmul_const(a: &Expr, c: &DMatrix<f64>) -> Expr {
    match &a.inner {
        Err(e) => Expr::err(e.clone()),
        Ok(x) => match x.rmul(c) {
            Ok(r) => Expr::ok(r),
            Err(e) => Expr::err(e),
        },
    }
}

fn scaled(mut a: Expr, s: f64) -> Expr {
    if !s.is_finite() {
        return Expr::err(Error::InvalidArgument {
            name: "scalar factor".into(),
            value: s.to_string(),
            reason: "must be finite".into(),
        });
    }
    if let Ok(x) = &mut a.inner {
        x.scale_in_place(s);
    }
    a
}

impl Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        scaled(self, -1.0)
    }
}

impl Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        scaled(self.clone(), -1.0)
    }
}

macro_rules! expr_expr_ops {
    ($($l:ty, $r:ty, $lo:expr, $ro:expr);* $(;)?) => {$(
        impl Add<$r> for $l {
            type Output = Expr;
            fn add(self, rhs: $r) -> Expr { add_owned($lo(self), $ro(&rhs), 1.0, "addition") }
        }
        impl Sub<$r> for $l {
            type Output = Expr;
            fn sub(self, rhs: $r) -> Expr { add_owned($lo(self), $ro(&rhs), -1.0, "subtraction") }
        }
        impl Mul<$r> for $l {
            type Output = Expr;
            fn mul(self, rhs: $r) -> Expr { mul_ref(&$lo(self), $ro(&rhs)) }
        }
    )*};
}

fn own(e: Expr) -> Expr {
    e
}
fn own_ref(e: &Expr) -> Expr {
    e.clone()
}
fn borrow(e: &Expr) -> &Expr {
    e
}
fn borrow_ref<'a>(e: &'a &Expr) -> &'a Expr {
    e
}

expr_expr_ops! {
    Expr, Expr, own, borrow;
    Expr, &Expr, own, borrow_ref;
    &Expr, Expr, own_ref, borrow;
    &Expr, &Expr, own_ref, borrow_ref;
}

macro_rules! expr_const_ops {
    ($($e:ty, $eo:expr, $m:ty, $mr:expr);* $(;)?) => {$(
        impl Add<$m> for $e {
            type Output = Expr;
            fn add(self, rhs: $m) -> Expr { add_owned($eo(self), &Expr::constant($mr(&rhs).clone()), 1.0, "addition") }
        }
        impl Sub<$m> for $e {
            type Output = Expr;
            fn sub(self, rhs: $m) -> Expr { add_owned($eo(self), &Expr::constant($mr(&rhs).clone()), -1.0, "subtraction") }
        }
        impl Add<$e> for $m {
            type Output = Expr;
            fn add(self, rhs: $e) -> Expr { add_owned($eo(rhs), &Expr::constant($mr(&self).clone()), 1.0, "addition") }
        }
        impl Sub<$e> for $m {
            type Output = Expr;
            fn sub(self, rhs: $e) -> Expr { add_owned(Expr::constant($mr(&self).clone()), &$eo(rhs), -1.0, "subtraction") }
        }
        impl Mul<$m> for $e {
            type Output = Expr;
            fn mul(self, rhs: $m) -> Expr { rmul_const(&$eo(self), $mr(&rhs)) }
        }
        impl Mul<$e> for $m {
            type Output = Expr;
            fn mul(self, rhs: $e) -> Expr { lmul_const($mr(&self), &$eo(rhs)) }
        }
    )*};
}

fn mat(m: &DMatrix<f64>) -> &DMatrix<f64> {
    m
}
fn mat_ref<'a>(m: &'a &DMatrix<f64>) -> &'a DMatrix<f64> {
    m
}

expr_const_ops! {
    Expr, own, DMatrix<f64>, mat;
    Expr, own, &DMatrix<f64>, mat_ref;
    &Expr, own_ref, DMatrix<f64>, mat;
    &Expr, own_ref, &DMatrix<f64>, mat_ref;
}

macro_rules! expr_scalar_ops {
    ($($e:ty, $eo:expr);* $(;)?) => {$(
        impl Mul<f64> for $e {
            type Output = Expr;
            fn mul(self, s: f64) -> Expr { scaled($eo(self), s) }
        }
        impl Mul<$e> for f64 {
            type Output = Expr;
            fn mul(self, e: $e) -> Expr { scaled($eo(e), self) }
        }
        impl Div<f64> for $e {
            type Output = Expr;
            fn div(self, s: f64) -> Expr {
                if s == 0.0 {
                    return Expr::err(Error::InvalidArgument { name: "divisor".into(), value: "0".into(), reason: "division of an expression by zero".into() });
                }
                scaled($eo(self), 1.0 / s)
            }
        }
    )*};
}

expr_scalar_ops! {
    Expr, own;
    &Expr, own_ref;
}

impl std::iter::Sum for Expr {
    /// Sums expressions; the empty sum is an error (its shape is unknown).
    fn sum<I: Iterator<Item = Expr>>(mut iter: I) -> Expr {
        let Some(first) = iter.next() else {
            return Expr::err(Error::InvalidArgument {
                name: "sum".into(),
                value: "no terms".into(),
                reason: "the shape of an empty sum is unknown".into(),
            });
        };
        iter.fold(first, |acc, e| add_owned(acc, &e, 1.0, "sum"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::dmatrix;

    #[test]
    fn shape_errors_are_carried() {
        let a = Expr::constant(dmatrix![1.0, 2.0; 3.0, 4.0]);
        let b = Expr::constant(dmatrix![1.0, 2.0, 3.0]);
        let e = (&a + &b) * 2.0 - &a;
        match e.shape() {
            Err(Error::ShapeMismatch {
                op: "addition",
                left: (2, 2),
                right: (1, 3),
            }) => {}
            other => panic!("unexpected {other:?}"),
        }
        let msg = e.check().unwrap_err().to_string();
        assert!(msg.contains("2×2") && msg.contains("1×3"), "{msg}");
    }

    #[test]
    fn constant_products() {
        let a = dmatrix![1.0, 2.0; 3.0, 4.0];
        let b = dmatrix![0.5, -1.0; 2.0, 0.0];
        let e = &a * Expr::constant(b.clone()) * &a;
        assert_eq!(e.eval(&[]).unwrap(), &a * &b * &a);
        assert!(matches!(
            (Expr::constant(a.clone()) * dmatrix![1.0, 2.0, 3.0]).shape(),
            Err(Error::ShapeMismatch {
                op: "product",
                left: (2, 2),
                right: (1, 3)
            })
        ));
    }

    #[test]
    fn non_finite_constant_is_error() {
        let e = Expr::constant(dmatrix![1.0, f64::NAN]);
        assert!(matches!(
            e.shape(),
            Err(Error::NonFinite { row: 0, col: 1, .. })
        ));
    }
}
