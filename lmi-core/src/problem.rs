//! The LMI problem: decision variables, labelled constraints with
//! categories, a linear objective, and an inspection of the SDP's size.

use crate::error::{Error, Result};
use crate::expr::{Affine, Expr};
use crate::region::Region;
use nalgebra::DMatrix;
use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

static NEXT_PROBLEM_ID: AtomicU64 = AtomicU64::new(1);

/// Default strictness margin ε of `≺ 0` / `≻ 0` constraints (`F ≼ −εI`).
///
/// The solver returns points that satisfy the cone constraints up to its
/// feasibility tolerance times the size of the data and of the solution
/// (Clarabel's default 1e-8 relative), so a margin that is to survive
/// verification must exceed that: 1e-6 suits problems scaled to O(1)
/// with the default [`SolverSettings`](crate::SolverSettings). Badly scaled
/// problems should be rescaled rather than given a smaller margin.
pub const DEFAULT_MARGIN: f64 = 1e-6;

/// The structure of a decision variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarKind {
    /// Symmetric n×n: n(n+1)/2 scalar unknowns (upper triangle, column-major).
    Symmetric,
    /// Full m×n: m·n scalar unknowns (column-major).
    Full,
    /// One scalar.
    Scalar,
}

/// A decision variable of a [`Problem`].
#[derive(Clone, Debug, PartialEq)]
pub struct VarInfo {
    /// Name given at creation (e.g. `"Y"`, `"W_1,1"`).
    pub name: String,
    /// Structure.
    pub kind: VarKind,
    /// Rows of the matrix.
    pub rows: usize,
    /// Columns of the matrix.
    pub cols: usize,
    /// Index of its first scalar unknown in the problem's point.
    pub offset: usize,
    /// Number of scalar unknowns.
    pub len: usize,
}

/// The category of a constraint, as counted in the paper's Tables 5 and 6.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Category {
    /// Definition of the problem and bounds on γ ("Def."), e.g. `Y ≻ 0`, Eq. (32b).
    Definition,
    /// Pole placement, LMI regions ("Pole plac."), e.g. Eqs. (33), (35).
    PolePlacement,
    /// The main LMIs ("LMI"), e.g. Eqs. (19a), (21), (32a), (34a).
    MainLmi,
    /// Equality constraints ("Equal."), e.g. Eq. (19b).
    Equality,
}

impl Category {
    /// All categories in table order.
    pub const ALL: [Category; 4] = [
        Category::Definition,
        Category::PolePlacement,
        Category::MainLmi,
        Category::Equality,
    ];

    /// The column heading of the paper's tables.
    pub fn heading(self) -> &'static str {
        match self {
            Category::Definition => "Def.",
            Category::PolePlacement => "Pole plac.",
            Category::MainLmi => "LMI",
            Category::Equality => "Equal.",
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Category::Definition => "definition",
            Category::PolePlacement => "pole placement",
            Category::MainLmi => "main LMI",
            Category::Equality => "equality",
        })
    }
}

/// The relation a constraint imposes on its matrix `F`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    /// `F ≺ 0`, imposed as `F ≼ −εI`.
    NegDef,
    /// `F ≻ 0`, imposed as `F ≽ εI`.
    PosDef,
    /// `F = 0`, every entry (the upper triangle if `F` is symmetric).
    Zero,
}

impl fmt::Display for Sense {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Sense::NegDef => "≺ 0",
            Sense::PosDef => "≻ 0",
            Sense::Zero => "= 0",
        })
    }
}

/// A constraint not yet added to a problem: made with [`Expr::negdef`],
/// [`Expr::posdef`] or [`Expr::eq0`].
#[derive(Clone, Debug)]
pub struct Constraint {
    expr: Expr,
    sense: Sense,
    margin: Option<f64>,
}

impl Constraint {
    /// Overrides the problem's strictness margin ε for this constraint.
    pub fn with_margin(mut self, eps: f64) -> Constraint {
        self.margin = Some(eps);
        self
    }

    /// The relation.
    pub fn sense(&self) -> Sense {
        self.sense
    }
}

impl Expr {
    /// The constraint `self ≺ 0` (symmetric square expressions), imposed as `self ≼ −εI`.
    pub fn negdef(self) -> Constraint {
        Constraint {
            expr: self,
            sense: Sense::NegDef,
            margin: None,
        }
    }

    /// The constraint `self ≻ 0` (symmetric square expressions), imposed as `self ≽ εI`.
    pub fn posdef(self) -> Constraint {
        Constraint {
            expr: self,
            sense: Sense::PosDef,
            margin: None,
        }
    }

    /// The matrix equality `self = 0` (any shape).
    pub fn eq0(self) -> Constraint {
        Constraint {
            expr: self,
            sense: Sense::Zero,
            margin: None,
        }
    }
}

/// Handle of a constraint in its problem (its position, in insertion order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ConstraintId(pub usize);

/// A stored constraint.
#[derive(Clone, Debug)]
pub(crate) struct ConstraintData {
    pub(crate) label: String,
    pub(crate) category: Category,
    pub(crate) sense: Sense,
    /// ε for LMIs (resolved when added), 0 for equalities.
    pub(crate) margin: f64,
    pub(crate) expr: Affine,
    /// For equalities: the matrix is symmetric, only the upper triangle is imposed.
    pub(crate) eq_upper_only: bool,
}

/// Public description of a constraint.
#[derive(Clone, Debug, PartialEq)]
pub struct ConstraintInfo {
    /// Its handle.
    pub id: ConstraintId,
    /// Label given when added.
    pub label: String,
    /// Category.
    pub category: Category,
    /// Relation.
    pub sense: Sense,
    /// Rows of its matrix.
    pub rows: usize,
    /// Columns of its matrix.
    pub cols: usize,
    /// Strictness margin ε imposed (0 for equalities).
    pub margin: f64,
}

/// Number of constraints per category (the columns of Tables 5 and 6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CategoryCounts {
    /// [`Category::Definition`].
    pub definition: usize,
    /// [`Category::PolePlacement`].
    pub pole_placement: usize,
    /// [`Category::MainLmi`].
    pub main_lmi: usize,
    /// [`Category::Equality`].
    pub equality: usize,
}

impl CategoryCounts {
    /// Count of one category.
    pub fn get(&self, c: Category) -> usize {
        match c {
            Category::Definition => self.definition,
            Category::PolePlacement => self.pole_placement,
            Category::MainLmi => self.main_lmi,
            Category::Equality => self.equality,
        }
    }

    /// All constraints.
    pub fn total(&self) -> usize {
        self.definition + self.pole_placement + self.main_lmi + self.equality
    }
}

/// The kind and size of a cone of the lowered SDP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConeKind {
    /// Positive semidefinite cone of d×d matrices (d(d+1)/2 rows, svec).
    Psd(usize),
    /// Zero cone with this many rows (equality entries).
    Zero(usize),
}

impl ConeKind {
    /// Number of rows of the cone in the stacked constraint vector.
    pub fn rows(self) -> usize {
        match self {
            ConeKind::Psd(d) => d * (d + 1) / 2,
            ConeKind::Zero(k) => k,
        }
    }
}

/// One cone of the lowered SDP and the constraint it comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeSummary {
    /// The constraint's label.
    pub label: String,
    /// The constraint's category.
    pub category: Category,
    /// Cone kind and dimension.
    pub kind: ConeKind,
}

/// The size of the SDP a problem lowers to, computed without solving.
#[derive(Clone, Debug, PartialEq)]
pub struct Inspection {
    /// Number of scalar unknowns (columns of the constraint matrix).
    pub n_scalars: usize,
    /// The decision variables.
    pub variables: Vec<VarInfo>,
    /// Constraints per category.
    pub counts: CategoryCounts,
    /// The cones in row order (one per constraint; an equality with no
    /// non-trivial entry has no cone).
    pub cones: Vec<ConeSummary>,
    /// Rows of the stacked constraint vector (Σ cone rows).
    pub n_rows: usize,
    /// Non-zeros of the constraint matrix.
    pub nnz: usize,
}

impl Inspection {
    /// `(d, k)`: k PSD cones of dimension d, by increasing d.
    pub fn psd_histogram(&self) -> Vec<(usize, usize)> {
        let mut h = std::collections::BTreeMap::new();
        for c in &self.cones {
            if let ConeKind::Psd(d) = c.kind {
                *h.entry(d).or_insert(0) += 1;
            }
        }
        h.into_iter().collect()
    }

    /// Total rows of the zero cones.
    pub fn zero_rows(&self) -> usize {
        self.cones
            .iter()
            .map(|c| match c.kind {
                ConeKind::Zero(k) => k,
                ConeKind::Psd(_) => 0,
            })
            .sum()
    }
}

impl fmt::Display for Inspection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "variables: {} matrices, {} scalar unknowns",
            self.variables.len(),
            self.n_scalars
        )?;
        for v in &self.variables {
            let kind = match v.kind {
                VarKind::Symmetric => "symmetric",
                VarKind::Full => "full",
                VarKind::Scalar => "scalar",
            };
            writeln!(
                f,
                "  {:<12} {:>3}×{:<3} {:<9} {:>5} unknowns",
                v.name, v.rows, v.cols, kind, v.len
            )?;
        }
        write!(f, "constraints:")?;
        for c in Category::ALL {
            write!(f, " {} {}", c.heading(), self.counts.get(c))?;
        }
        writeln!(f, ", total {}", self.counts.total())?;
        let hist: Vec<String> = self
            .psd_histogram()
            .iter()
            .map(|(d, k)| format!("{k}×PSD({d})"))
            .collect();
        writeln!(
            f,
            "cones: {}{}; {} rows, {} non-zeros",
            if hist.is_empty() {
                "none".to_string()
            } else {
                hist.join(" + ")
            },
            if self.zero_rows() > 0 {
                format!(" + zero({})", self.zero_rows())
            } else {
                String::new()
            },
            self.n_rows,
            self.nnz
        )
    }
}

/// An LMI problem: create variables with [`Problem::sym`], [`Problem::full`],
/// [`Problem::scalar`]; write expressions; [`Problem::add`] constraints;
/// [`Problem::minimize`]; then [`Problem::solve`] and [`Problem::verify`].
#[derive(Clone, Debug)]
pub struct Problem {
    pub(crate) id: u64,
    pub(crate) name: String,
    pub(crate) vars: Vec<VarInfo>,
    pub(crate) n: usize,
    pub(crate) constraints: Vec<ConstraintData>,
    pub(crate) objective: Option<Affine>,
    pub(crate) margin: f64,
}

impl Default for Problem {
    fn default() -> Self {
        Self::new()
    }
}

fn check_margin(eps: f64) -> Result<()> {
    if eps.is_finite() && eps >= 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidArgument {
            name: "margin".into(),
            value: eps.to_string(),
            reason: "must be finite and non-negative".into(),
        })
    }
}

impl Problem {
    /// An empty problem (margin [`DEFAULT_MARGIN`]).
    pub fn new() -> Problem {
        Problem {
            id: NEXT_PROBLEM_ID.fetch_add(1, Ordering::Relaxed),
            name: "lmi".to_string(),
            vars: Vec::new(),
            n: 0,
            constraints: Vec::new(),
            objective: None,
            margin: DEFAULT_MARGIN,
        }
    }

    /// An empty problem with a name (see [`Problem::name`]).
    pub fn named(name: impl Into<String>) -> Problem {
        let mut p = Problem::new();
        p.name = name.into();
        p
    }

    /// The problem's name, as passed to a
    /// [`SolveObserver`](crate::SolveObserver) (default `"lmi"`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Renames the problem.
    pub fn set_name(&mut self, name: impl Into<String>) {
        self.name = name.into();
    }

    /// Sets the strictness margin ε of the `≺ 0` / `≻ 0` constraints added
    /// from now on that do not set their own ([`Constraint::with_margin`]).
    pub fn set_margin(&mut self, eps: f64) -> Result<()> {
        check_margin(eps)?;
        self.margin = eps;
        Ok(())
    }

    /// The current default margin ε.
    pub fn margin(&self) -> f64 {
        self.margin
    }

    fn new_var(&mut self, name: &str, kind: VarKind, rows: usize, cols: usize) -> Expr {
        let len = match kind {
            VarKind::Symmetric => rows * (rows + 1) / 2,
            VarKind::Full => rows * cols,
            VarKind::Scalar => 1,
        };
        let offset = self.n;
        let index = self.vars.len();
        self.vars.push(VarInfo {
            name: name.to_string(),
            kind,
            rows,
            cols,
            offset,
            len,
        });
        self.n += len;
        let mut terms = Vec::with_capacity(len);
        match kind {
            VarKind::Symmetric => {
                let mut k = offset;
                for j in 0..cols {
                    for i in 0..=j {
                        let mut m = DMatrix::zeros(rows, cols);
                        m[(i, j)] = 1.0;
                        m[(j, i)] = 1.0;
                        terms.push((k, m));
                        k += 1;
                    }
                }
            }
            VarKind::Full | VarKind::Scalar => {
                for j in 0..cols {
                    for i in 0..rows {
                        let mut m = DMatrix::zeros(rows, cols);
                        m[(i, j)] = 1.0;
                        terms.push((offset + i + j * rows, m));
                    }
                }
            }
        }
        Expr::ok(Affine {
            rows,
            cols,
            owner: Some(self.id),
            constant: DMatrix::zeros(rows, cols),
            terms,
            var: Some(index),
        })
    }

    /// A symmetric n×n decision variable (n(n+1)/2 scalar unknowns).
    pub fn sym(&mut self, name: &str, n: usize) -> Expr {
        self.new_var(name, VarKind::Symmetric, n, n)
    }

    /// A full rows×cols decision variable.
    pub fn full(&mut self, name: &str, rows: usize, cols: usize) -> Expr {
        self.new_var(name, VarKind::Full, rows, cols)
    }

    /// A scalar decision variable (a 1×1 expression), e.g. γ.
    pub fn scalar(&mut self, name: &str) -> Expr {
        self.new_var(name, VarKind::Scalar, 1, 1)
    }

    /// Number of scalar unknowns.
    pub fn n_scalars(&self) -> usize {
        self.n
    }

    /// The decision variables, in creation order.
    pub fn variables(&self) -> &[VarInfo] {
        &self.vars
    }

    fn own(&self, a: &Affine, what: &str) -> Result<()> {
        match a.owner {
            Some(o) if o != self.id => Err(Error::ForeignExpression {
                what: what.to_string(),
            }),
            _ => Ok(()),
        }
    }

    /// Adds a constraint with a label (used in reports and exports) and a
    /// category (for counting). `≺ 0` / `≻ 0` need a square matrix that is
    /// symmetric to 1e-10 relative to its largest coefficient (it is then
    /// symmetrised). Errors name the label.
    pub fn add(
        &mut self,
        c: Constraint,
        label: impl Into<String>,
        category: Category,
    ) -> Result<ConstraintId> {
        let label = label.into();
        let wrap = |e: Error| Error::Constraint {
            label: label.clone(),
            source: Box::new(e),
        };
        let mut a = c.expr.affine().map_err(wrap)?.clone();
        self.own(&a, "adding a constraint").map_err(wrap)?;
        let margin = match c.sense {
            Sense::Zero => 0.0,
            _ => {
                let m = c.margin.unwrap_or(self.margin);
                check_margin(m).map_err(wrap)?;
                m
            }
        };
        if a.rows == 0 || a.cols == 0 {
            return Err(wrap(Error::InvalidArgument {
                name: "constraint matrix".into(),
                value: format!("{}×{}", a.rows, a.cols),
                reason: "must not be empty".into(),
            }));
        }
        let mut eq_upper_only = false;
        match c.sense {
            Sense::NegDef | Sense::PosDef => {
                a.check_symmetric("the matrix of an inequality", 1e-10)
                    .map_err(wrap)?;
                a.symmetrize();
            }
            Sense::Zero => {
                if a.rows == a.cols {
                    let (d, _, _, _) = a.asymmetry();
                    eq_upper_only = d == 0.0;
                }
            }
        }
        a.var = None;
        self.constraints.push(ConstraintData {
            label,
            category,
            sense: c.sense,
            margin,
            expr: a,
            eq_upper_only,
        });
        Ok(ConstraintId(self.constraints.len() - 1))
    }

    /// Adds the region constraint `L ⊗ Y + M ⊗ Z + Mᵀ ⊗ Zᵀ ≺ 0` (see
    /// [`Region::lmi`]): with `Y = P ≻ 0`, `Z = P A` (or `Y`, `A Y`) it puts
    /// every eigenvalue of `A` in the region.
    pub fn add_region(
        &mut self,
        region: &Region,
        y: &Expr,
        z: &Expr,
        label: impl Into<String>,
        category: Category,
    ) -> Result<ConstraintId> {
        let label = label.into();
        let m = region.lmi(y, z).map_err(|e| Error::Constraint {
            label: label.clone(),
            source: Box::new(e),
        })?;
        self.add(m.negdef(), label, category)
    }

    /// Sets the objective to minimise: a 1×1 expression (e.g. γ, or
    /// `X.trace()`). Without one, the problem is a feasibility problem.
    pub fn minimize(&mut self, objective: &Expr) -> Result<()> {
        let a = objective.affine()?;
        if a.shape() != (1, 1) {
            return Err(Error::ShapeMismatch {
                op: "objective (must be 1×1)",
                left: a.shape(),
                right: (1, 1),
            });
        }
        self.own(a, "objective")?;
        self.objective = Some(a.clone());
        Ok(())
    }

    /// Sets the objective to maximise (minimises its negation).
    pub fn maximize(&mut self, objective: &Expr) -> Result<()> {
        self.minimize(&(-objective))
    }

    /// The constraints, in insertion order.
    pub fn constraints(&self) -> Vec<ConstraintInfo> {
        self.constraints
            .iter()
            .enumerate()
            .map(|(k, c)| ConstraintInfo {
                id: ConstraintId(k),
                label: c.label.clone(),
                category: c.category,
                sense: c.sense,
                rows: c.expr.rows,
                cols: c.expr.cols,
                margin: c.margin,
            })
            .collect()
    }

    /// Number of constraints per category.
    pub fn counts(&self) -> CategoryCounts {
        let mut k = CategoryCounts::default();
        for c in &self.constraints {
            match c.category {
                Category::Definition => k.definition += 1,
                Category::PolePlacement => k.pole_placement += 1,
                Category::MainLmi => k.main_lmi += 1,
                Category::Equality => k.equality += 1,
            }
        }
        k
    }

    /// The size of the SDP (variables, cones with dimensions, rows,
    /// non-zeros) and the constraint counts, without solving.
    pub fn inspect(&self) -> Inspection {
        let conic = crate::conic::lower(self);
        let cones = conic
            .cones
            .iter()
            .map(|c| ConeSummary {
                label: self.constraints[c.constraint].label.clone(),
                category: self.constraints[c.constraint].category,
                kind: c.kind,
            })
            .collect();
        Inspection {
            n_scalars: self.n,
            variables: self.vars.clone(),
            counts: self.counts(),
            cones,
            n_rows: conic.m,
            nnz: conic.cols.iter().map(Vec::len).sum(),
        }
    }

    /// Writes `value` into the point `x` at the unknowns of the variable `var`
    /// (an expression returned by [`Problem::sym`], [`Problem::full`] or
    /// [`Problem::scalar`]). A symmetric variable takes the upper triangle.
    pub fn set_value(&self, x: &mut [f64], var: &Expr, value: &DMatrix<f64>) -> Result<()> {
        let a = var.affine()?;
        self.own(a, "set_value")?;
        let Some(index) = a.var else {
            return Err(Error::NotAVariable {
                what: "set_value".into(),
            });
        };
        if x.len() != self.n {
            return Err(Error::PointLength {
                expected: self.n,
                got: x.len(),
            });
        }
        let v = &self.vars[index];
        if value.shape() != (v.rows, v.cols) {
            return Err(Error::ShapeMismatch {
                op: "set_value",
                left: (v.rows, v.cols),
                right: value.shape(),
            });
        }
        match v.kind {
            VarKind::Symmetric => {
                let mut k = v.offset;
                for j in 0..v.cols {
                    for i in 0..=j {
                        x[k] = value[(i, j)];
                        k += 1;
                    }
                }
            }
            VarKind::Full | VarKind::Scalar => {
                for j in 0..v.cols {
                    for i in 0..v.rows {
                        x[v.offset + i + j * v.rows] = value[(i, j)];
                    }
                }
            }
        }
        Ok(())
    }
}
