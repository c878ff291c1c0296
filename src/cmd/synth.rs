//! `lpvkit synth`: the LMI synthesis of a design — the shifting controller,
//! the static comparison controllers and the optimal RUIO — verified a
//! posteriori, written as `gains.json` and a ROS 2 parameter file `gains.yaml`.
//!
//! Exit codes: 2 for a bad design file or flag, 3 if an LMI problem is
//! infeasible (the message names the problem, its formulation, the solver's
//! status and what to relax), 4 if solved but not certified (the gains are
//! then written to `gains.uncertified.json` only, for inspection).

use crate::digest::sha256_hex;
use crate::error::CliError;
use clap::{Args as ClapArgs, ValueEnum};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use lmi_core::{Iteration, Observer, SolveObserver, SolveResult};
use lpv_model::design::ObserverFormulation;
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::Provenance;
use lpv_synth::{self as synth, SynthError, SynthOptions};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The observer formulation on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Formulation {
    /// One E_n per vertex, interpolated with μ (the default reading).
    PerVertex,
    /// One E for all vertices (Eq. 16b as printed); reports infeasibility when no E exists.
    SingleE,
}

/// The KKT factorisation Clarabel uses, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum KktArg {
    /// lmi-core's measured default (QDLDL).
    Auto,
    /// QDLDL (simplicial).
    Qdldl,
    /// faer's supernodal LDLᵀ.
    Faer,
}

/// The LMI solver backend, on the command line (lmi-core's `Backend`).
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum SolverArg {
    /// Clarabel.
    Clarabel,
    /// The Schur-complement interior-point method (LMI-only problems; others go to Clarabel).
    Schur,
    /// Schur, and Clarabel where the Schur solve fails or its point does not verify (the default).
    Auto,
}

impl SolverArg {
    /// lmi-core's backend.
    pub fn lower(self) -> lmi_core::Backend {
        match self {
            SolverArg::Clarabel => lmi_core::Backend::Clarabel,
            SolverArg::Schur => lmi_core::Backend::Schur,
            SolverArg::Auto => lmi_core::Backend::Auto,
        }
    }
}

/// Which joint torques the RUIO decouples, on the command line.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum UnknownInputArg {
    /// Every joint torque, R_n = B_n (the paper).
    All,
    /// The torques of the joints whose velocity is measured (the default).
    MeasuredVelocity,
}

impl UnknownInputArg {
    /// The design-file value this flag stands for.
    pub fn lower(self) -> lpv_model::design::UnknownInput {
        match self {
            UnknownInputArg::All => lpv_model::design::UnknownInput::All,
            UnknownInputArg::MeasuredVelocity => lpv_model::design::UnknownInput::MeasuredVelocity,
        }
    }
}

/// Arguments of `lpvkit synth`.
#[derive(ClapArgs, Debug)]
#[command(after_help = "Example:\n  lpvkit synth --design designs/tiago_head.toml --out out/gains")]
pub struct Args {
    /// The design file (TOML), e.g. designs/tiago_head.toml.
    #[arg(long)]
    pub design: PathBuf,
    /// Output directory for gains.json and gains.yaml (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Also write each LMI problem in SDPA sparse format (`<problem>.dat-s`) into this directory.
    #[arg(long)]
    pub sdpa: Option<PathBuf>,
    /// Node name under which gains.yaml puts its `ros__parameters` (ROS 2 rules: letters, digits
    /// and `_`, not starting with a digit).
    #[arg(long, default_value = "lpvkit_controller")]
    pub ros_node: String,
    /// Override the design's observer formulation.
    #[arg(long, value_enum)]
    pub formulation: Option<Formulation>,
    /// Override the design's `observer.unknown_input` (which torques the RUIO decouples).
    #[arg(long, value_enum)]
    pub unknown_input: Option<UnknownInputArg>,
    /// Margin every LMI must keep beyond the verifier's noise floor for the gains to count as certified
    /// (largest eigenvalue of each `F ≺ 0` at the solution ≤ −M; default 0). A solved design whose margin
    /// is smaller exits with code 4.
    #[arg(long, value_name = "M", default_value_t = 0.0)]
    pub min_margin: f64,
    /// Nothing on stdout and no progress on stderr: only errors (on stderr) and the exit code.
    #[arg(long)]
    pub quiet: bool,
    /// The sparse LDLᵀ of Clarabel's KKT systems (default: lmi-core's `SolverSettings` default).
    #[arg(long, value_enum)]
    pub kkt: Option<KktArg>,
    /// The LMI solver: Schur with Clarabel as fallback (default), the Schur-complement interior-point
    /// method alone, or Clarabel alone (docs/performance.md, "The Schur-complement backend").
    #[arg(long, value_enum, default_value = "auto")]
    pub solver: SolverArg,
    /// Solve each problem first without Clarabel's iterative refinement and keep that point if it
    /// verifies (else solve again with it): 15–28 % less solver CPU on the head, gains that differ
    /// from the default's in the last digits (docs/performance.md).
    #[arg(long)]
    pub refinement_fallback: bool,
    /// Solve every problem at full size even where the design splits into uncoupled blocks (one per
    /// joint for `input = "inertia_normalised"`); by default such problems are solved per block,
    /// concurrently, and the assembled gains certified on the full-size LMIs. For comparison.
    #[arg(long)]
    pub coupled: bool,
}

/// Progress of the solves on stderr: on a terminal one indicatif spinner per
/// problem (its name, the interior-point iteration, the elapsed time);
/// otherwise one line per solve when it ends,
/// `synth: <problem>: <outcome>, <k> iterations, <t> s`.
pub struct Progress {
    bars: Option<(MultiProgress, Mutex<BTreeMap<String, ProgressBar>>)>,
}

impl Progress {
    /// Spinners if stderr is a terminal, else summary lines.
    pub fn new() -> Progress {
        let bars = std::io::stderr().is_terminal().then(|| {
            (
                MultiProgress::with_draw_target(ProgressDrawTarget::stderr()),
                Mutex::new(BTreeMap::new()),
            )
        });
        Progress { bars }
    }

    fn bar(&self, problem: &str) -> Option<ProgressBar> {
        let (multi, bars) = self.bars.as_ref()?;
        let mut bars = bars.lock().unwrap_or_else(|p| p.into_inner());
        let pb = bars.entry(problem.to_string()).or_insert_with(|| {
            let pb = multi.add(ProgressBar::new_spinner());
            pb.set_style(
                ProgressStyle::with_template("{spinner} {wide_msg}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            pb
        });
        Some(pb.clone())
    }
}

impl Default for Progress {
    fn default() -> Self {
        Progress::new()
    }
}

/// The summary line of one finished solve (without the `synth: ` prefix).
pub fn summary_line(problem: &str, outcome: &SolveResult) -> String {
    let s = outcome.stats();
    format!(
        "{problem}: {}, {} iterations, {:.3} s ({} rows)",
        match outcome {
            SolveResult::Solved(sol) if sol.reduced_accuracy() => "solved (reduced accuracy)",
            SolveResult::Solved(_) => "solved",
            SolveResult::PrimalInfeasible(_) => "primal infeasible",
            SolveResult::DualInfeasible(_) => "dual infeasible",
            SolveResult::NumericalTrouble(_) => "numerical trouble",
        },
        s.iterations,
        s.model_time + s.setup_time + s.solve_time,
        s.rows
    )
}

impl SolveObserver for Progress {
    fn iteration(&self, problem: &str, it: &Iteration) {
        if let Some(pb) = self.bar(problem) {
            pb.set_message(format!(
                "{problem}: iteration {}, gap {:.1e}, {:.2} s",
                it.iteration, it.gap_rel, it.elapsed
            ));
            pb.tick();
        }
    }

    fn finished(&self, problem: &str, outcome: &SolveResult) {
        let line = summary_line(problem, outcome);
        match self.bar(problem) {
            Some(pb) => pb.finish_with_message(line),
            None => {
                use std::io::Write as _;
                // a closed or full stderr must not stop the synthesis
                writeln!(std::io::stderr().lock(), "synth: {line}").ok();
            }
        }
    }
}

/// Maps a synthesis error to the CLI's exit codes.
pub fn synth_error(design: &Path, e: SynthError) -> CliError {
    let msg = format!("{}: {e}", design.display());
    match e {
        SynthError::Input(_) => CliError::input(msg),
        SynthError::Infeasible { .. } => CliError::infeasible(msg),
        SynthError::NotCertified { .. } => CliError::not_certified(msg),
        SynthError::Lmi { .. } => CliError::other(msg),
    }
}

/// Loads a design and its LPV model, mapping errors to exit codes.
pub fn load(path: &Path) -> Result<(Design, LpvModel), CliError> {
    let design = Design::from_file(path).map_err(|e| CliError::input(e.to_string()))?;
    let model = LpvModel::from_design(&design).map_err(|e| match e {
        lpv_model::Error::Key { .. } | lpv_model::Error::Expr { .. } => {
            CliError::input(e.to_string())
        }
        other => CliError::other(format!("{}: {other}", path.display())),
    })?;
    Ok((design, model))
}

fn write(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text).map_err(|e| CliError::cannot_write(path, e))
}

fn write_sdpa(
    dir: &Path,
    dp: &synth::DesignProblems,
    design: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::cannot_create(dir, e))?;
    let mut written = vec![];
    let mut put = |name: &str, p: &lmi_core::Problem| -> Result<(), CliError> {
        let path = dir.join(format!("{name}.dat-s"));
        let mut buf = Vec::new();
        p.write_sdpa(&mut buf)
            .map_err(|e| CliError::other(format!("SDPA export of {name}: {e}")))?;
        std::fs::write(&path, buf).map_err(|e| CliError::cannot_write(&path, e))?;
        written.push(path);
        Ok(())
    };
    let cp =
        synth::build_controller(&dp.plant, &dp.controller).map_err(|e| synth_error(design, e))?;
    put(&dp.controller.name, &cp.problem)?;
    for s in &dp.statics {
        let cp = synth::build_controller(&dp.plant, s).map_err(|e| synth_error(design, e))?;
        put(&s.name, &cp.problem)?;
    }
    if dp.ruio.formulation == ObserverFormulation::PerVertex || {
        let (a, b) = synth::ruio::single_e_ranks(&dp.plant, &dp.ruio.unknown_input);
        a == b
    } {
        let rp = synth::build_ruio(&dp.plant, &dp.ruio).map_err(|e| synth_error(design, e))?;
        put("ruio", &rp.problem)?;
    }
    Ok(written)
}

fn summary(out: &synth::SynthOutput, files: &[PathBuf]) -> String {
    let mut s = String::new();
    let g = &out.gains;
    wln!(
        s,
        "RUIO ({}): γ_o = {:.6e}, disc σ_o = {:.4}, ρ_o = {:.4}",
        out.ruio.formulation,
        g.observer.gamma,
        g.observer.region.sigma,
        g.observer.region.rho
    );
    wln!(
        s,
        "shifting controller ({}): γ_c = {:.6e}",
        out.controller.formulation,
        g.controller.gamma
    );
    for (m, d) in g.controller.regions.iter().enumerate() {
        wln!(
            s,
            "  shifting vertex {m}: region σ = {:.4}, ρ = {:.4}",
            d.sigma,
            d.rho
        );
    }
    for sc in &g.static_controllers {
        wln!(
            s,
            "static controller {}: γ = {:.6e}, region σ = {:.4}, ρ = {:.4}",
            sc.name,
            sc.gamma,
            sc.region.sigma,
            sc.region.rho
        );
    }
    wln!(
        s,
        "observer/controller speed ratio: {:.2} (Sec. 6.1 asks for ≥ 10)",
        out.speed_ratio
    );
    for c in &g.certificates {
        wln!(
            s,
            "certificate {:<12} {}: worst LMI λ = {:+.3e}, worst equality residual {:.3e}, {} constraints",
            c.problem,
            if c.certified { "CERTIFIED" } else { "NOT CERTIFIED" },
            c.worst_lmi,
            c.worst_equality,
            c.margins.len()
        );
    }
    for m in out
        .ruio
        .diagnostics
        .iter()
        .filter(|m| m.label.starts_with("decoupling"))
    {
        wln!(s, "  {}: {:.3e}", m.label, m.values[0]);
    }
    if let Some(nc) = &g.nonlinear_check {
        wln!(
            s,
            "nonlinear check (URDF plant, sampled loop linearised at {} states of the box): largest spectral radius {:.4} at equilibria, {:.4} at moving states{}",
            nc.samples,
            nc.max_spectral_radius_equilibria,
            nc.max_spectral_radius_moving,
            if nc.n_failures == 0 { String::new() } else { format!(", {} samples ≥ 1", nc.n_failures) }
        );
        for f in &nc.failures {
            wln!(
                s,
                "warning: the nonlinear sampled loop is not contracting at {} x = [{}] (spectral radius {:.4}): the LMI certificate covers the LPV model, not this state of the robot",
                if f.equilibrium { "the equilibrium" } else { "the moving state" },
                f.state.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", "),
                f.spectral_radius
            );
        }
    }
    if let Some(dm) = &g.delay_margin {
        w!(s, "{}", delay_summary(dm, g.plant.ts));
    }
    for f in files {
        wln!(s, "wrote {}", f.display());
    }
    s.trim_end().to_string()
}

/// The delay sweep's lines of the summary (and its warning): the largest
/// plant delay the complete loop tolerates, measured on the LPV model.
pub fn delay_summary(dm: &lpv_runtime::gains::DelayMargin, ts: f64) -> String {
    let mut s = String::new();
    let radii: Vec<String> = dm
        .spectral_radius
        .iter()
        .enumerate()
        .map(|(p, r)| format!("{p}: {r:.4}"))
        .collect();
    wln!(
        s,
        "loop delay: the runtime assumes {} period(s); the complete loop (plant + RUIO + DO + compensation + law, frozen at every vertex) tolerates {} (spectral radius by plant delay in periods: {})",
        dm.design_delay_periods,
        match dm.max_tolerated_periods {
            Some(p) => format!("{p} period(s) = {:.1} ms", p as f64 * ts * 1e3),
            None => "no delay: even the delay-free loop is not stable".to_string(),
        },
        radii.join(", ")
    );
    if dm
        .max_tolerated_periods
        .is_none_or(|p| p <= dm.design_delay_periods)
    {
        wln!(
            s,
            "warning: one period of delay more than the design assumes ({} → {}) breaks the loop; if the torque reaches the motor later than the design's `model.delay`, state the real delay there",
            dm.design_delay_periods,
            dm.design_delay_periods + 1
        );
    }
    s
}

/// The text of `controller.json` for a certified gain set: everything the
/// run-time step needs, the URDF included ([`lpv_runtime::ControllerFile`]).
pub(crate) fn controller_json(
    design: &lpv_model::Design,
    model: &lpv_model::LpvModel,
    gains: &lpv_runtime::gains::GainSet,
) -> Result<String, CliError> {
    let urdf = std::fs::read_to_string(&design.robot.urdf).map_err(|e| {
        CliError::input(format!(
            "cannot read the URDF {} named by {}: {e}",
            design.robot.urdf.display(),
            design.path.display()
        ))
    })?;
    let spec =
        lpv_synth::export::controller_file(gains, model, &urdf, &design.robot.urdf_as_written)
            .map_err(|e| CliError::other(format!("controller.json: {e}")))?;
    spec.to_json_string()
        .map_err(|e| CliError::other(format!("controller.json: {e}")))
}

/// Runs `lpvkit synth`.
pub fn run(args: Args) -> Result<(), CliError> {
    synth::ros2::validate_node_name(&args.ros_node)
        .map_err(|e| CliError::input(format!("--ros-node: {e}")))?;
    let bytes = std::fs::read(&args.design).map_err(|e| {
        CliError::input(format!(
            "cannot read design file {}: {e}",
            args.design.display()
        ))
    })?;
    let (design, model) = load(&args.design)?;
    let mut opts = SynthOptions::default();
    if !(args.min_margin.is_finite() && args.min_margin >= 0.0) {
        return Err(CliError::input(format!(
            "--min-margin {}: must be a finite number ≥ 0",
            args.min_margin
        )));
    }
    opts.tol.min_margin = args.min_margin;
    opts.unknown_input = args.unknown_input.map(UnknownInputArg::lower);
    opts.observer_formulation = args.formulation.map(|f| match f {
        Formulation::PerVertex => ObserverFormulation::PerVertex,
        Formulation::SingleE => ObserverFormulation::SingleE,
    });
    if let Some(k) = args.kkt {
        opts.settings.direct_solve_method = match k {
            KktArg::Auto => lmi_core::DirectSolveMethod::Auto,
            KktArg::Qdldl => lmi_core::DirectSolveMethod::Qdldl,
            KktArg::Faer => lmi_core::DirectSolveMethod::Faer,
        };
    }
    opts.settings.refinement_fallback = args.refinement_fallback;
    opts.settings.backend = args.solver.lower();
    opts.decompose = !args.coupled;
    let progress = (!args.quiet).then(|| std::sync::Arc::new(Progress::new()));
    if let Some(p) = &progress {
        opts.settings.observer = Some(Observer(p.clone()));
    }
    let mut files = vec![];
    if let Some(dir) = &args.sdpa {
        let dp = synth::design_problems(&design, &model, &opts)
            .map_err(|e| synth_error(&args.design, e))?;
        files.extend(write_sdpa(dir, &dp, &args.design)?);
    }
    let provenance = Provenance {
        lpvkit_version: env!("CARGO_PKG_VERSION").to_string(),
        design_hash: sha256_hex(&bytes),
        design_file: args.design.display().to_string(),
        seed: None,
    };
    let out = synth::synthesize(&design, &model, provenance, &opts)
        .map_err(|e| synth_error(&args.design, e))?;
    std::fs::create_dir_all(&args.out).map_err(|e| CliError::cannot_create(&args.out, e))?;
    let json =
        serde_json::to_string_pretty(&out.gains).map_err(|e| CliError::other(e.to_string()))?;
    if let Err(e) = out.require_certified() {
        let path = args.out.join("gains.uncertified.json");
        write(&path, &json)?;
        let err = synth_error(&args.design, e);
        return Err(CliError::not_certified(format!(
            "{} (gains written to {} for inspection only)",
            err.message,
            path.display()
        )));
    }
    let jpath = args.out.join("gains.json");
    write(&jpath, &json)?;
    let ypath = args.out.join("gains.yaml");
    write(
        &ypath,
        &synth::ros2::to_ros2_yaml(&out.gains, &args.ros_node),
    )?;
    let cpath = args.out.join("controller.json");
    write(&cpath, &controller_json(&design, &model, &out.gains)?)?;
    files.push(jpath);
    files.push(ypath);
    files.push(cpath);
    if args.quiet {
        return Ok(());
    }
    crate::cmd::print_stdout(&summary(&out, &files))
}
