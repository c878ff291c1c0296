//! The solver backends: settings, typed result, solution values and
//! solver statistics. [`Backend`] chooses Clarabel (the default) or the
//! Schur-complement interior-point method of `crate::schur`.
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
use crate::schur::{self, IpmStatus};
use crate::verify::VerifyTolerances;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultInfo, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;
use std::fmt;
use std::sync::Arc;
use std::time::Instant;

/// The sparse LDLᵀ factorisation Clarabel uses for its KKT systems
/// (Clarabel's `direct_solve_method`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum DirectSolveMethod {
    /// QDLDL, the measured choice (docs/performance.md, "Synthesis speed"): on the TIAGo
    /// head (PSD cones up to 15 × 15) faer took 11.2 s CPU against QDLDL's
    /// 10.7 s, on the 6-DoF arm (cones about 45 × 45) 131.8 s against
    /// 111.8 s, for every synthesis of the design.
    #[default]
    Auto,
    /// QDLDL: simplicial LDLᵀ, always available.
    Qdldl,
    /// faer's supernodal sparse LDLᵀ (lmi-core feature `faer-sparse`;
    /// without it, [`Problem::solve`] returns [`Error::Solver`]).
    Faer,
}

impl DirectSolveMethod {
    /// The method [`DirectSolveMethod::Auto`] resolves to for a problem whose
    /// largest PSD cone is `max_psd_dim` wide (today QDLDL at every size;
    /// the argument keeps the choice by size open); the others are
    /// themselves.
    pub fn resolve(self, max_psd_dim: usize) -> DirectSolveMethod {
        let _ = max_psd_dim;
        match self {
            DirectSolveMethod::Auto => DirectSolveMethod::Qdldl,
            other => other,
        }
    }

    /// Clarabel's name of the method.
    pub fn clarabel_name(self) -> &'static str {
        match self {
            DirectSolveMethod::Auto => "auto",
            DirectSolveMethod::Qdldl => "qdldl",
            DirectSolveMethod::Faer => "faer",
        }
    }

    /// True if this build of lmi-core can use the method.
    pub fn available(self) -> bool {
        match self {
            DirectSolveMethod::Faer => cfg!(feature = "faer-sparse"),
            DirectSolveMethod::Auto | DirectSolveMethod::Qdldl => true,
        }
    }
}

/// Which interior-point method solves the lowered problem.
///
/// Measured on the TIAGo head (docs/performance.md, "The Schur-complement
/// backend"): `lpvkit synth` of its four problems 0.58–0.69 s CPU with
/// [`Backend::Schur`] against 3.52–3.62 s with Clarabel, all certified, the
/// γ's within 2e-6 relative. The default is [`Backend::Auto`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// Clarabel (homogeneous embedding, sparse KKT factorisation).
    Clarabel,
    /// The Schur-complement primal–dual method (HKM direction, Mehrotra
    /// predictor–corrector) for problems of LMIs only. A problem with
    /// equality rows is handed to Clarabel; a Schur solve that does not
    /// converge ends as [`SolveResult::NumericalTrouble`] (or
    /// [`SolveResult::PrimalInfeasible`] with a Farkas certificate).
    Schur,
    /// Schur where it applies, and Clarabel when the Schur solve does not
    /// end solved to the requested tolerances (not at the reduced ones of
    /// `AlmostSolved`) with a point that passes [`Problem::verify`] at the
    /// default [`crate::VerifyTolerances`]. The default. After a fallback the
    /// [`SolverSettings::observer`] has seen the Schur iterations (from 0)
    /// and then Clarabel's (from 0 again).
    #[default]
    Auto,
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Clarabel => "Clarabel",
            Backend::Schur => "Schur",
            Backend::Auto => "Auto",
        })
    }
}

impl fmt::Display for DirectSolveMethod {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.clarabel_name())
    }
}

/// Solver settings (a subset of Clarabel's, with `verbose = false`).
///
/// The defaults are Clarabel's, except where a measurement on this crate's
/// problems chose otherwise (each such field says so); the README's
/// "Performance" section records the measurements.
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
    /// Most Ruiz equilibration passes (Clarabel: 10).
    pub equilibrate_max_iter: u32,
    /// Smallest and largest scaling factor equilibration may apply
    /// (Clarabel: 1e-4, 1e4).
    pub equilibrate_bounds: (f64, f64),
    /// Clarabel's presolve.
    pub presolve: bool,
    /// Clarabel's chordal decomposition of sparse PSD cones.
    pub chordal_decomposition: bool,
    /// Iterative refinement of the KKT solves.
    pub iterative_refinement: bool,
    /// A hint for callers that verify the point (lpv-synth's synthesis):
    /// with `iterative_refinement` on, solve first without it and keep that
    /// point if it verifies, else solve again with it. Off by default: the
    /// point differs in the last digits from the refined solve's (on the
    /// TIAGo head γ by ≤ 5e-7 relative), for 15–28 % less solver CPU
    /// (docs/performance.md, "Synthesis speed"). [`Problem::solve`] itself
    /// ignores it.
    pub refinement_fallback: bool,
    /// Static regularisation of the KKT matrix: `Some(δ)` adds `δ` (plus a
    /// tiny multiple of the largest diagonal entry) to its diagonal with the
    /// signs of the quasidefinite form; `None` disables it (Clarabel: 1e-8).
    pub static_regularization: Option<f64>,
    /// After a solve that ends in Clarabel's `NumericalError` (its KKT
    /// factorisation broke down, which says nothing about the problem), solve
    /// once more with the static regularisation raised to `Some(δ)`, when
    /// `static_regularization` is off or below δ; `None`: no retry. Default
    /// `Some(1e-7)`: measured on the TIAGo head's delay-augmented shifting
    /// LQR problem (docs/delay.md), which ends in `NumericalError` at
    /// Clarabel's 1e-8 and solves at 1e-7 to a point that passes the
    /// a-posteriori verification. A problem that does not end in
    /// `NumericalError` is solved once, with the same bits as without the
    /// retry; [`SolveStats::numerical_error_retry`] says when it ran.
    pub numerical_error_retry: Option<f64>,
    /// The sparse LDLᵀ of the KKT systems.
    pub direct_solve_method: DirectSolveMethod,
    /// Threads of the faer factorisation (1: sequential, 0: the rayon pool's
    /// size). Default 1: lmi-core's callers parallelise across problems,
    /// and a sequential factorisation gives the same bits on any machine.
    pub max_threads: u32,
    /// The interior-point method ([`Backend::Auto`] by default: Schur, and
    /// Clarabel where Schur does not give a verified point).
    pub backend: Backend,
    /// Print Clarabel's iteration log (to stdout; off by default — library
    /// users normally want silence).
    pub verbose: bool,
    /// Called at every interior-point iteration and at the end of the solve
    /// (see [`SolveObserver`]); `None` for none.
    pub observer: Option<Observer>,
}

impl Default for SolverSettings {
    /// Clarabel's defaults (tolerances 1e-8, 200 iterations), silent,
    /// sequential.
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
            equilibrate_max_iter: 10,
            equilibrate_bounds: (1e-4, 1e4),
            presolve: true,
            chordal_decomposition: true,
            iterative_refinement: true,
            refinement_fallback: false,
            static_regularization: Some(1e-8),
            numerical_error_retry: Some(1e-7),
            direct_solve_method: DirectSolveMethod::Auto,
            max_threads: 1,
            backend: Backend::Auto,
            verbose: false,
            observer: None,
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

    /// These settings with an observer of the iterations.
    pub fn with_observer(mut self, observer: Observer) -> Self {
        self.observer = Some(observer);
        self
    }
}

/// One interior-point iteration as Clarabel reports it (its scaled
/// problem's quantities; costs without the objective's constant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// Iteration number (0 is the initial point).
    pub iteration: u32,
    /// Primal cost.
    pub cost_primal: f64,
    /// Dual cost.
    pub cost_dual: f64,
    /// Relative duality gap.
    pub gap_rel: f64,
    /// Primal residual.
    pub res_primal: f64,
    /// Dual residual.
    pub res_dual: f64,
    /// Step length of the last step.
    pub step_length: f64,
    /// Seconds since the start of [`Problem::solve`] (lowering included).
    pub elapsed: f64,
}

/// Receives the progress of [`Problem::solve`]: one call per interior-point
/// iteration, then one when the solve ends. Both run on the solving thread
/// (several problems may be solved at once: implementations must be
/// `Send + Sync`); they must not block for long. lmi-core itself never
/// prints.
pub trait SolveObserver: Send + Sync {
    /// After each iteration of the problem named `problem` ([`Problem::name`]).
    fn iteration(&self, problem: &str, it: &Iteration);
    /// When the solve of `problem` has ended, whatever its outcome.
    fn finished(&self, problem: &str, outcome: &SolveResult) {
        let _ = (problem, outcome);
    }
}

/// A shared [`SolveObserver`], as carried by [`SolverSettings::observer`].
/// Two observers compare equal when they are the same object.
#[derive(Clone)]
pub struct Observer(pub Arc<dyn SolveObserver>);

impl Observer {
    /// Wraps an observer.
    pub fn new(o: impl SolveObserver + 'static) -> Self {
        Observer(Arc::new(o))
    }
}

impl fmt::Debug for Observer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("Observer(..)")
    }
}

impl PartialEq for Observer {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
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
    /// The KKT factorisation used ([`DirectSolveMethod::Auto`] resolved).
    pub direct_solve_method: DirectSolveMethod,
    /// `Some(δ)`: the first solve ended in Clarabel's `NumericalError` and
    /// this is the outcome of the retry with static regularisation δ
    /// ([`SolverSettings::numerical_error_retry`]); the iterations and
    /// times are those of both solves. `None`: solved once.
    pub numerical_error_retry: Option<f64>,
    /// The backend that produced this outcome ([`Backend::Clarabel`] or
    /// [`Backend::Schur`], never `Auto`).
    pub backend: Backend,
    /// Iterations of a Schur solve, including one that [`Backend::Auto`]
    /// rejected before Clarabel's solve (0 if none ran).
    pub schur_iterations: u32,
    /// Why a Schur solve was not used, if [`Backend::Schur`] or
    /// [`Backend::Auto`] was asked for and Clarabel produced the outcome
    /// (e.g. `"3 equality rows"`, `"not verified"`).
    pub schur_fallback: Option<String>,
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

    fn stats_mut(&mut self) -> &mut SolveStats {
        match self {
            SolveResult::Solved(s) => &mut s.stats,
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
        write!(
            f,
            " [{}: {}, {} iterations]",
            s.backend, s.status, s.iterations
        )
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

    /// Solves the problem with the backend of `settings.backend` (Clarabel
    /// by default). `Err` only if Clarabel rejects the data or the
    /// settings; infeasibility and solver failures are [`SolveResult`]
    /// variants.
    pub fn solve(&self, settings: &SolverSettings) -> Result<SolveResult> {
        let t0 = Instant::now();
        let conic = lower(self);
        let result = match settings.backend {
            Backend::Clarabel => self.solve_clarabel(&conic, settings, t0)?,
            Backend::Schur | Backend::Auto => self.solve_schur_first(&conic, settings, t0)?,
        };
        if let Some(obs) = &settings.observer {
            obs.0.finished(&self.name, &result);
        }
        Ok(result)
    }

    /// [`Backend::Schur`] and [`Backend::Auto`]: the Schur solve, and
    /// Clarabel where it does not apply (or, for `Auto`, where its outcome
    /// is not a verified point).
    fn solve_schur_first(
        &self,
        conic: &Conic,
        settings: &SolverSettings,
        t0: Instant,
    ) -> Result<SolveResult> {
        let model_time = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let name = &self.name;
        let mut progress = |it: u32, p: f64, d: f64, g: f64, rp: f64, rd: f64, s: f64| {
            if let Some(obs) = &settings.observer {
                obs.0.iteration(
                    name,
                    &Iteration {
                        iteration: it,
                        cost_primal: p,
                        cost_dual: d,
                        gap_rel: g,
                        res_primal: rp,
                        res_dual: rd,
                        step_length: s,
                        elapsed: t0.elapsed().as_secs_f64(),
                    },
                );
            }
        };
        let sol = match schur::solve(conic, settings, &mut progress) {
            Ok(sol) => sol,
            Err(why) => {
                let mut r = self.solve_clarabel(conic, settings, t0)?;
                r.stats_mut().schur_fallback = Some(why.to_string());
                return Ok(r);
            }
        };
        let solve_time = t1.elapsed().as_secs_f64();
        let stats = SolveStats {
            status: match &sol.status {
                IpmStatus::Solved => "Solved".to_string(),
                IpmStatus::AlmostSolved => "AlmostSolved".to_string(),
                IpmStatus::Infeasible => "PrimalInfeasible".to_string(),
                IpmStatus::MaxIterations => "MaxIterations".to_string(),
                IpmStatus::Numerical(why) => format!("NumericalError ({why})"),
            },
            iterations: sol.iterations,
            primal_residual: sol.res_primal,
            dual_residual: sol.res_dual,
            primal_objective: sol.pobj,
            dual_objective: sol.dobj,
            model_time,
            setup_time: 0.0,
            solve_time,
            clarabel_time: 0.0,
            rows: conic.m,
            nnz: conic.cols.iter().map(Vec::len).sum(),
            direct_solve_method: settings.direct_solve_method,
            numerical_error_retry: None,
            backend: Backend::Schur,
            schur_iterations: sol.iterations,
            schur_fallback: None,
        };
        let result = match sol.status {
            IpmStatus::Solved | IpmStatus::AlmostSolved => SolveResult::Solved(Solution {
                problem_id: self.id,
                objective: conic.c.iter().zip(&sol.x).map(|(c, x)| c * x).sum::<f64>() + conic.c0,
                reduced_accuracy: sol.status == IpmStatus::AlmostSolved,
                x: sol.x,
                stats,
            }),
            IpmStatus::Infeasible => SolveResult::PrimalInfeasible(stats),
            _ => SolveResult::NumericalTrouble(stats),
        };
        if settings.backend == Backend::Schur {
            return Ok(result);
        }
        let why = match &result {
            // A point at the reduced tolerances only is not what was asked for.
            SolveResult::Solved(s) if s.reduced_accuracy => "reduced accuracy".to_string(),
            SolveResult::Solved(s) => match self.verify(s, &VerifyTolerances::default()) {
                Ok(rep) if rep.passed() => return Ok(result),
                _ => "not verified".to_string(),
            },
            other => format!("Schur {}", other.stats().status),
        };
        let spent = result.stats().clone();
        let mut r = self.solve_clarabel(conic, settings, t0)?;
        let st = r.stats_mut();
        st.schur_iterations = spent.schur_iterations;
        st.schur_fallback = Some(why);
        st.model_time += spent.model_time;
        st.solve_time += spent.solve_time;
        Ok(r)
    }

    /// The Clarabel solve, with its retry on `NumericalError`.
    fn solve_clarabel(
        &self,
        conic: &Conic,
        settings: &SolverSettings,
        t0: Instant,
    ) -> Result<SolveResult> {
        let data = clarabel_data(conic);
        let p = CscMatrix::zeros((conic.n, conic.n));
        let model_time = t0.elapsed().as_secs_f64();
        let max_psd = conic
            .cones
            .iter()
            .map(|c| match c.kind {
                ConeKind::Psd(d) => d,
                ConeKind::Zero(_) => 0,
            })
            .max()
            .unwrap_or(0);
        let method = settings.direct_solve_method.resolve(max_psd);
        let mut result = self.run_clarabel(conic, &data, &p, settings, method, t0, model_time)?;
        if let (SolveResult::NumericalTrouble(first), Some(delta)) =
            (&result, settings.numerical_error_retry)
        {
            let below = settings.static_regularization.is_none_or(|r| r < delta);
            if first.status == "NumericalError" && below {
                let first = first.clone();
                let retry = SolverSettings {
                    static_regularization: Some(delta),
                    ..settings.clone()
                };
                result = self.run_clarabel(conic, &data, &p, &retry, method, t0, model_time)?;
                let stats = result.stats_mut();
                stats.numerical_error_retry = Some(delta);
                stats.iterations += first.iterations;
                stats.setup_time += first.setup_time;
                stats.solve_time += first.solve_time;
                stats.clarabel_time += first.clarabel_time;
            }
        }
        Ok(result)
    }

    /// One Clarabel solve of the lowered problem with `settings`.
    #[allow(clippy::too_many_arguments)]
    fn run_clarabel(
        &self,
        conic: &Conic,
        data: &ClarabelData,
        p: &CscMatrix<f64>,
        settings: &SolverSettings,
        method: DirectSolveMethod,
        t0: Instant,
        model_time: f64,
    ) -> Result<SolveResult> {
        // Before Clarabel's settings builder, which rejects an unknown method
        // with a message that does not name the feature.
        if !method.available() {
            return Err(Error::Solver {
                message: format!(
                    "direct_solve_method = {method}: this build of lmi-core lacks the `faer-sparse` feature"
                ),
            });
        }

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
            .equilibrate_max_iter(settings.equilibrate_max_iter)
            .equilibrate_min_scaling(settings.equilibrate_bounds.0)
            .equilibrate_max_scaling(settings.equilibrate_bounds.1)
            .presolve_enable(settings.presolve)
            .chordal_decomposition_enable(settings.chordal_decomposition)
            .iterative_refinement_enable(settings.iterative_refinement)
            .static_regularization_enable(settings.static_regularization.is_some())
            .static_regularization_constant(settings.static_regularization.unwrap_or(1e-8))
            .direct_solve_method(method.clarabel_name().to_string())
            .max_threads(settings.max_threads)
            .verbose(settings.verbose)
            .build()
            .map_err(|e| Error::Solver {
                message: e.to_string(),
            })?;

        let t1 = Instant::now();
        let mut solver = DefaultSolver::new(p, &conic.c, &data.a, &data.b, &data.cones, cs)
            .map_err(|e| Error::Solver {
                message: e.to_string(),
            })?;
        let setup_time = t1.elapsed().as_secs_f64();
        if let Some(obs) = &settings.observer {
            let obs = Arc::clone(&obs.0);
            let name = self.name.clone();
            solver.set_termination_callback(move |info: &DefaultInfo<f64>| {
                obs.iteration(
                    &name,
                    &Iteration {
                        iteration: info.iterations,
                        cost_primal: info.cost_primal,
                        cost_dual: info.cost_dual,
                        gap_rel: info.gap_rel,
                        res_primal: info.res_primal,
                        res_dual: info.res_dual,
                        step_length: info.step_length,
                        elapsed: t0.elapsed().as_secs_f64(),
                    },
                );
                false
            });
        }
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
            direct_solve_method: method,
            numerical_error_retry: None,
            backend: Backend::Clarabel,
            schur_iterations: 0,
            schur_fallback: None,
        };
        let result = match sol.status {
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
        };
        Ok(result)
    }
}
