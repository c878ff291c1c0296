//! The Clarabel backend: settings, typed result, solution values and
//! solver statistics.
//!
//! Clarabel solves `min cᵀx` s.t. `A x + s = b`, `s ∈ K`. With the conic form
//! `S(x) = g₀ + G x ∈ K` of the lowering, `b = T g₀` and `A = −T G`, where
//! `T` scales the off-diagonal rows of each PSD cone by √2 (Clarabel's
//! `PSDTriangleConeT` takes the upper triangle column-wise with off-diagonal
//! entries scaled by √2, so that the svec inner product equals the trace
//! inner product). Equality entries go into `ZeroConeT` cones. No other
//! scaling is added: Clarabel's own equilibration (on by default) is the
//! only one.

use crate::conic::{lower, Conic};
use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::problem::{ConeKind, Problem};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;
use std::fmt;
use std::time::Instant;

/// Solver settings (a subset of Clarabel's, with `verbose = false`).
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    /// Maximum number of interior-point iterations.
    pub max_iter: u32,
    /// Time limit in seconds (`f64::INFINITY` for none).
    pub time_limit: f64,
    /// Absolute duality-gap tolerance.
    pub tol_gap_abs: f64,
    /// Relative duality-gap tolerance.
    pub tol_gap_rel: f64,
    /// Primal/dual feasibility tolerance (relative).
    pub tol_feas: f64,
    /// Absolute infeasibility-certificate tolerance.
    pub tol_infeas_abs: f64,
    /// Relative infeasibility-certificate tolerance.
    pub tol_infeas_rel: f64,
    /// κ/τ ratio tolerance.
    pub tol_ktratio: f64,
    /// Clarabel's Ruiz equilibration of the problem data.
    pub equilibrate: bool,
    /// Clarabel's presolve.
    pub presolve: bool,
    /// Clarabel's chordal decomposition of sparse PSD cones.
    pub chordal_decomposition: bool,
    /// Iterative refinement of the KKT solves.
    pub iterative_refinement: bool,
    /// Print Clarabel's iteration log (to stdout; off by default — library
    /// users normally want silence).
    pub verbose: bool,
}

impl Default for SolverSettings {
    /// Clarabel's defaults (tolerances 1e-8, 200 iterations), silent.
    fn default() -> Self {
        SolverSettings {
            max_iter: 200,
            time_limit: f64::INFINITY,
            tol_gap_abs: 1e-8,
            tol_gap_rel: 1e-8,
            tol_feas: 1e-8,
            tol_infeas_abs: 1e-8,
            tol_infeas_rel: 1e-8,
            tol_ktratio: 1e-6,
            equilibrate: true,
            presolve: true,
            chordal_decomposition: true,
            iterative_refinement: true,
            verbose: false,
        }
    }
}

impl SolverSettings {
    /// Tight tolerances (gap and feasibility 1e-10, κ/τ 1e-8, 400 iterations)
    /// for problems whose solution must be accurate, e.g. gains compared
    /// with a Riccati solution.
    pub fn tight() -> Self {
        SolverSettings {
            max_iter: 400,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            tol_ktratio: 1e-8,
            ..Self::default()
        }
    }
}

/// Solver statistics of one solve. Times in seconds.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveStats {
    /// Clarabel's status, printed (e.g. `"Solved"`, `"AlmostSolved"`, `"MaxIterations"`).
    pub status: String,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's final primal residual.
    pub primal_residual: f64,
    /// Clarabel's final dual residual.
    pub dual_residual: f64,
    /// Clarabel's primal objective (without the objective's constant).
    pub primal_objective: f64,
    /// Clarabel's dual objective (without the objective's constant).
    pub dual_objective: f64,
    /// Time in this crate: lowering (svec, sparse assembly, √2 scaling) and
    /// the Clarabel matrices.
    pub model_time: f64,
    /// Wall time of Clarabel's setup (`DefaultSolver::new`: checks,
    /// presolve, chordal decomposition, equilibration, KKT symbolic work).
    pub setup_time: f64,
    /// Wall time of Clarabel's iterations (`solve()`).
    pub solve_time: f64,
    /// Clarabel's own reported solve time (setup and iterations).
    pub clarabel_time: f64,
    /// Rows of the constraint matrix.
    pub rows: usize,
    /// Non-zeros of the constraint matrix.
    pub nnz: usize,
}

/// A solved problem's values. Only [`SolveResult::Solved`] carries one.
#[derive(Clone, Debug)]
pub struct Solution {
    pub(crate) problem_id: u64,
    x: Vec<f64>,
    objective: f64,
    reduced_accuracy: bool,
    stats: SolveStats,
}

impl Solution {
    /// Value of any expression of the problem at the solution (e.g. a
    /// variable returned by [`Problem::sym`]).
    pub fn value(&self, e: &Expr) -> Result<DMatrix<f64>> {
        let a = e.affine()?;
        if let Some(o) = a.owner {
            if o != self.problem_id {
                return Err(Error::ForeignExpression {
                    what: "Solution::value".into(),
                });
            }
        }
        e.eval(&self.x)
    }

    /// Value of a 1×1 expression (e.g. γ).
    pub fn scalar(&self, e: &Expr) -> Result<f64> {
        let v = self.value(e)?;
        if v.shape() != (1, 1) {
            return Err(Error::ShapeMismatch {
                op: "Solution::scalar (needs 1×1)",
                left: v.shape(),
                right: (1, 1),
            });
        }
        Ok(v[(0, 0)])
    }

    /// All scalar unknowns (the point), in the problem's order.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// Objective value including its constant (0 for feasibility problems).
    pub fn objective(&self) -> f64 {
        self.objective
    }

    /// True if Clarabel stopped at its reduced tolerances (`AlmostSolved`).
    pub fn reduced_accuracy(&self) -> bool {
        self.reduced_accuracy
    }

    /// Solver statistics.
    pub fn stats(&self) -> &SolveStats {
        &self.stats
    }
}

impl AsRef<[f64]> for Solution {
    fn as_ref(&self) -> &[f64] {
        &self.x
    }
}

/// The outcome of [`Problem::solve`]. An infeasible or failed solve carries
/// statistics only, never values.
#[derive(Clone, Debug)]
pub enum SolveResult {
    /// Solved to the requested (or, flagged, reduced) accuracy.
    Solved(Solution),
    /// Clarabel found a certificate of primal infeasibility: the LMIs have no solution.
    PrimalInfeasible(SolveStats),
    /// Clarabel found a certificate of dual infeasibility: the objective is unbounded below.
    DualInfeasible(SolveStats),
    /// Clarabel stopped without a solution or certificate (iteration or time
    /// limit, numerical error, insufficient progress); `stats.status` says which.
    NumericalTrouble(SolveStats),
}

impl SolveResult {
    /// Statistics of the solve, whatever the outcome.
    pub fn stats(&self) -> &SolveStats {
        match self {
            SolveResult::Solved(s) => &s.stats,
            SolveResult::PrimalInfeasible(s)
            | SolveResult::DualInfeasible(s)
            | SolveResult::NumericalTrouble(s) => s,
        }
    }

    /// True for [`SolveResult::Solved`].
    pub fn is_solved(&self) -> bool {
        matches!(self, SolveResult::Solved(_))
    }

    /// The solution, if solved.
    pub fn solution(&self) -> Option<&Solution> {
        match self {
            SolveResult::Solved(s) => Some(s),
            _ => None,
        }
    }

    /// The solution, or [`Error::NoSolution`] naming the outcome.
    pub fn into_solution(self) -> Result<Solution> {
        match self {
            SolveResult::Solved(s) => Ok(s),
            other => Err(Error::NoSolution {
                status: other.to_string(),
            }),
        }
    }
}

impl fmt::Display for SolveResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = self.stats();
        match self {
            SolveResult::Solved(sol) if sol.reduced_accuracy => {
                write!(f, "solved (reduced accuracy)")?
            }
            SolveResult::Solved(_) => write!(f, "solved")?,
            SolveResult::PrimalInfeasible(_) => write!(f, "primal infeasible")?,
            SolveResult::DualInfeasible(_) => write!(f, "dual infeasible (unbounded objective)")?,
            SolveResult::NumericalTrouble(_) => write!(f, "numerical trouble")?,
        }
        write!(f, " [Clarabel: {}, {} iterations]", s.status, s.iterations)
    }
}

/// Clarabel's matrices for a conic form.
pub(crate) struct ClarabelData {
    pub(crate) a: CscMatrix<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) cones: Vec<SupportedConeT<f64>>,
}

pub(crate) fn clarabel_data(conic: &Conic) -> ClarabelData {
    let scale: Vec<f64> = conic
        .offdiag
        .iter()
        .map(|&o| if o { std::f64::consts::SQRT_2 } else { 1.0 })
        .collect();
    let b: Vec<f64> = conic.g0.iter().zip(&scale).map(|(g, s)| g * s).collect();
    let nnz: usize = conic.cols.iter().map(Vec::len).sum();
    let mut colptr = Vec::with_capacity(conic.n + 1);
    let mut rowval = Vec::with_capacity(nnz);
    let mut nzval = Vec::with_capacity(nnz);
    colptr.push(0);
    for col in &conic.cols {
        for &(r, v) in col {
            rowval.push(r);
            nzval.push(-v * scale[r]);
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(conic.m, conic.n, colptr, rowval, nzval);
    let cones = conic
        .cones
        .iter()
        .map(|c| match c.kind {
            ConeKind::Psd(d) => SupportedConeT::PSDTriangleConeT(d),
            ConeKind::Zero(k) => SupportedConeT::ZeroConeT(k),
        })
        .collect();
    ClarabelData { a, b, cones }
}

impl Problem {
    /// Lowers the problem and builds Clarabel's matrices without solving;
    /// returns (rows, non-zeros). For timing the modelling layer (benches).
    #[doc(hidden)]
    pub fn assemble(&self) -> (usize, usize) {
        let conic = lower(self);
        let data = clarabel_data(&conic);
        (conic.m, data.a.nnz())
    }

    /// Solves the problem with Clarabel. `Err` only if Clarabel rejects the
    /// data or the settings; infeasibility and solver failures are
    /// [`SolveResult`] variants.
    pub fn solve(&self, settings: &SolverSettings) -> Result<SolveResult> {
        let t0 = Instant::now();
        let conic = lower(self);
        let data = clarabel_data(&conic);
        let p = CscMatrix::zeros((conic.n, conic.n));
        let model_time = t0.elapsed().as_secs_f64();

        let cs = DefaultSettingsBuilder::default()
            .max_iter(settings.max_iter)
            .time_limit(settings.time_limit)
            .tol_gap_abs(settings.tol_gap_abs)
            .tol_gap_rel(settings.tol_gap_rel)
            .tol_feas(settings.tol_feas)
            .tol_infeas_abs(settings.tol_infeas_abs)
            .tol_infeas_rel(settings.tol_infeas_rel)
            .tol_ktratio(settings.tol_ktratio)
            .equilibrate_enable(settings.equilibrate)
            .presolve_enable(settings.presolve)
            .chordal_decomposition_enable(settings.chordal_decomposition)
            .iterative_refinement_enable(settings.iterative_refinement)
            .verbose(settings.verbose)
            .build()
            .map_err(|e| Error::Solver {
                message: e.to_string(),
            })?;

        let t1 = Instant::now();
        let mut solver = DefaultSolver::new(&p, &conic.c, &data.a, &data.b, &data.cones, cs)
            .map_err(|e| Error::Solver {
                message: e.to_string(),
            })?;
        let setup_time = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        solver.solve();
        let solve_time = t2.elapsed().as_secs_f64();

        let sol = &solver.solution;
        let stats = SolveStats {
            status: format!("{:?}", sol.status),
            iterations: sol.iterations,
            primal_residual: sol.r_prim,
            dual_residual: sol.r_dual,
            primal_objective: sol.obj_val,
            dual_objective: sol.obj_val_dual,
            model_time,
            setup_time,
            solve_time,
            clarabel_time: sol.solve_time,
            rows: conic.m,
            nnz: data.a.nnz(),
        };
        Ok(match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => SolveResult::Solved(Solution {
                problem_id: self.id,
                objective: conic.c.iter().zip(&sol.x).map(|(c, x)| c * x).sum::<f64>() + conic.c0,
                x: sol.x.clone(),
                reduced_accuracy: sol.status == SolverStatus::AlmostSolved,
                stats,
            }),
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                SolveResult::PrimalInfeasible(stats)
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                SolveResult::DualInfeasible(stats)
            }
            _ => SolveResult::NumericalTrouble(stats),
        })
    }
}
