//! The paper's case study (Sec. 6) in one call: every synthesis and every
//! scenario × controller run that Tables 3–10 and Figs. 4, 6–10 need.
//!
//! [`run_case_study`] loads the design, builds its LPV model, runs the
//! syntheses (the shifting controller, the static fast and slow controllers
//! and the optimal RUIO through [`lpv_synth::synthesize`]; the
//! *standard* RUIO of Fig. 6 — the same problem without the optimality
//! criterion, [`Performance::Stability`] — beside it; the constraint counts of
//! Tables 5 and 6), then simulates every run of [`jobs`] in parallel (rayon):
//! the runs that need no gains (PD alone) beside the syntheses, the others
//! after them, longest first; an EKF-sweep run whose tuning is the design's
//! own is a copy of the table's EKF run (the same run, not run twice).
//!
//! Determinism: every run is self-contained (its own controller state and a
//! noise generator seeded with [`Options::seed`], the same seed for every
//! controller of a scenario, so they face the same noise), and results are
//! collected in job order, so the numbers do not depend on the thread count.

use super::ReportError;
use crate::digest::sha256_hex;
use lpv_model::{Design, LpvModel};
use lpv_runtime::baselines::EkfTuning;
use lpv_runtime::gains::GainSet;
use lpv_sim::scenario::{EffortLimits, PlantSpec, Scenario, ServoSpec};
use lpv_sim::{self as sim, ControllerKind, Setup, SimOptions, SimResult};
use lpv_synth::counts::{self, CountRow};
use lpv_synth::{
    self as synth, DesignProblems, Performance, RuioDesign, RuioSpec, SynthOptions, SynthOutput,
};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scenarios of Sec. 6.2 (Appendix D).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ScenarioId {
    /// T.2 curve references, no force (Table 8, "No Force").
    T2None,
    /// T.2 × F.1 mass force (Fig. 7, Table 8 "Mass Applied").
    T2Mass,
    /// T.2 × F.2 variant force (Figs. 6, 8; Tables 8, 9).
    T2Variant,
    /// T.1 step references, no force (Table 10, "No Force").
    T1None,
    /// T.1 × F.3 half-sinus force (Figs. 9, 10; Table 10).
    T1HalfSinus,
    /// T.2 × F.2 with the other reading of F.2 before t = 20 s (the absolute
    /// value of the formula instead of clipping it at 0).
    T2VariantAbs,
}

impl ScenarioId {
    /// Every scenario, in report order.
    pub const ALL: [ScenarioId; 6] = [
        ScenarioId::T2None,
        ScenarioId::T2Mass,
        ScenarioId::T2Variant,
        ScenarioId::T1None,
        ScenarioId::T1HalfSinus,
        ScenarioId::T2VariantAbs,
    ];

    /// The file name under `scenarios/`.
    pub fn file(self) -> &'static str {
        match self {
            ScenarioId::T2None => "t2_curves.toml",
            ScenarioId::T2Mass => "t2_mass.toml",
            ScenarioId::T2Variant => "t2_variant.toml",
            ScenarioId::T1None => "t1_steps.toml",
            ScenarioId::T1HalfSinus => "t1_half_sinus.toml",
            ScenarioId::T2VariantAbs => "t2_variant_abs.toml",
        }
    }

    /// The shipped scenario file's text (compiled in, so the command runs
    /// from any directory; `--scenarios DIR` reads edited copies instead).
    pub fn embedded(self) -> &'static str {
        match self {
            ScenarioId::T2None => include_str!("../../scenarios/t2_curves.toml"),
            ScenarioId::T2Mass => include_str!("../../scenarios/t2_mass.toml"),
            ScenarioId::T2Variant => include_str!("../../scenarios/t2_variant.toml"),
            ScenarioId::T1None => include_str!("../../scenarios/t1_steps.toml"),
            ScenarioId::T1HalfSinus => include_str!("../../scenarios/t1_half_sinus.toml"),
            ScenarioId::T2VariantAbs => include_str!("../../scenarios/t2_variant_abs.toml"),
        }
    }

    /// A short label (`T.2 × F.2`).
    pub fn label(self) -> &'static str {
        match self {
            ScenarioId::T2None => "T.2, no force",
            ScenarioId::T2Mass => "T.2 × F.1 (mass)",
            ScenarioId::T2Variant => "T.2 × F.2 (variant)",
            ScenarioId::T1None => "T.1, no force",
            ScenarioId::T1HalfSinus => "T.1 × F.3 (half-sinus)",
            ScenarioId::T2VariantAbs => "T.2 × F.2, |·| before 20 s",
        }
    }
}

/// A controller variant of the case study.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Variant {
    /// One of the simulator's controllers with the design's gains.
    Kind(ControllerKind),
    /// The complete scheme with the *standard* RUIO (no optimality
    /// criterion) in place of the optimal one (Fig. 6 (a, c)).
    StandardRuio,
    /// The EKF variation with its τ_F random walk scaled by
    /// [`EKF_NOISE_GRID`]`[i]` (the sensitivity the paper never states).
    EkfNoise(usize),
}

/// The decade grid of the EKF sweep: factors on the default τ_F random-walk
/// standard deviation per step (`ū·Ts / 1 s`, [`lpv_runtime::baselines`]).
pub const EKF_NOISE_GRID: [f64; 5] = [0.01, 0.1, 1.0, 10.0, 100.0];

/// The simulated world a run lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum World {
    /// The ideal plant: the design's own model, ideal torque source, no
    /// delay (the scenario files as shipped, no `[plant]` section).
    Ideal,
    /// The paper-like plant ([`paper_plant`]): PAL's head URDF, its joint
    /// damping and Coulomb friction and effort limits, `delay` control periods
    /// between measurement and torque, the servo's PD inside the servo.
    PaperLike {
        /// Loop delay, control periods.
        delay: usize,
    },
}

impl World {
    /// The two worlds of the report: ideal, and paper-like with one period
    /// of delay.
    pub const MAIN: [World; 2] = [World::Ideal, World::PaperLike { delay: 1 }];

    /// A short label.
    pub fn label(self) -> String {
        match self {
            World::Ideal => "ideal plant".into(),
            World::PaperLike { delay: 1 } => "paper-like plant".into(),
            World::PaperLike { delay } => format!("paper-like plant, {delay} periods of delay"),
        }
    }

    /// A file-name suffix (`""`, `"_paper"`, `"_paper_d2"`).
    pub fn suffix(self) -> String {
        match self {
            World::Ideal => String::new(),
            World::PaperLike { delay: 1 } => "_paper".into(),
            World::PaperLike { delay } => format!("_paper_d{delay}"),
        }
    }
}

/// The `[plant]` of the paper-like world: the plant URDF `urdf` (PAL's head),
/// its `<dynamics>` (damping 0.5 N·m·s/rad, Coulomb 1.0 N·m), its effort
/// limits (5.197 / 2.77 N·m), `delay` control periods of `ts` s, and the
/// servo PD inside the servo at the plant's 1 kHz on the true angle
/// (Gazebo reports exact joint states).
pub fn paper_plant(urdf: &Path, delay: usize, ts: f64) -> PlantSpec {
    PlantSpec {
        urdf: Some(urdf.to_path_buf()),
        base: None,
        tip: None,
        joint_dynamics: true,
        delay: delay as f64 * ts,
        effort_limits: EffortLimits::Urdf,
        joints: Default::default(),
        servo: Some(ServoSpec::default()),
    }
}

impl Variant {
    /// A short label (`complete`, `ekf`, `pd-ac`, …, `complete, standard RUIO`).
    pub fn label(self) -> &'static str {
        match self {
            Variant::Kind(k) => k.name(),
            Variant::StandardRuio => "complete, standard RUIO",
            Variant::EkfNoise(_) => "ekf (random-walk sweep)",
        }
    }
}

/// The runs of one world's tables: Table 8 (T.2 × {none, F.1, F.2} ×
/// {complete, EKF, PD + AC, PD alone}; PD alone for the mass-force claim),
/// Table 9 and Fig. 6 (T.2 × F.2 with the standard RUIO), Table 10 (T.1 ×
/// {none, F.3} × {complete, fast, slow}).
pub fn table_jobs() -> Vec<(ScenarioId, Variant)> {
    use ControllerKind as K;
    let mut v = Vec::new();
    for s in [
        ScenarioId::T2None,
        ScenarioId::T2Mass,
        ScenarioId::T2Variant,
    ] {
        for k in [K::Complete, K::Ekf, K::PdAc, K::Pd] {
            v.push((s, Variant::Kind(k)));
        }
    }
    v.push((ScenarioId::T2Variant, Variant::StandardRuio));
    for s in [ScenarioId::T1None, ScenarioId::T1HalfSinus] {
        for k in [K::Complete, K::Fast, K::Slow] {
            v.push((s, Variant::Kind(k)));
        }
    }
    v
}

/// Every run of the case study, with its world: [`table_jobs`] in both
/// worlds of [`World::MAIN`]; in each, T.2 × F.2 read with the absolute
/// value before 20 s (complete, EKF, PD + AC) and the EKF's random-walk
/// sweep ([`EKF_NOISE_GRID`], T.2 × F.2); and in the paper-like world with
/// two periods of delay, T.1 × F.3 (complete, fast, slow) and T.2 × F.2
/// (complete, EKF, PD + AC).
pub fn jobs() -> Vec<(World, ScenarioId, Variant)> {
    use ControllerKind as K;
    let mut v = Vec::new();
    for w in World::MAIN {
        for (s, k) in table_jobs() {
            v.push((w, s, k));
        }
        for k in [K::Complete, K::Ekf, K::PdAc] {
            v.push((w, ScenarioId::T2VariantAbs, Variant::Kind(k)));
        }
        for i in 0..EKF_NOISE_GRID.len() {
            v.push((w, ScenarioId::T2Variant, Variant::EkfNoise(i)));
        }
    }
    let w2 = World::PaperLike { delay: 2 };
    for k in [K::Complete, K::Fast, K::Slow] {
        v.push((w2, ScenarioId::T1HalfSinus, Variant::Kind(k)));
    }
    for k in [K::Complete, K::Ekf, K::PdAc] {
        v.push((w2, ScenarioId::T2Variant, Variant::Kind(k)));
    }
    v
}

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The design file.
    pub design: PathBuf,
    /// A directory with the scenario files ([`ScenarioId::file`]); `None`:
    /// the shipped ones, compiled in.
    pub scenarios_dir: Option<PathBuf>,
    /// Simulated horizon, s (`None`: each scenario's duration, 60 s).
    pub horizon: Option<f64>,
    /// Sensor-noise seed, the same for every run.
    pub seed: u64,
    /// Override of the design's `observer.unknown_input` (`None`: the design's).
    pub unknown_input: Option<lpv_model::design::UnknownInput>,
    /// The paper-like world's plant URDF (`None`: `tiago_head_pal.urdf`
    /// beside the design's URDF).
    pub paper_urdf: Option<PathBuf>,
    /// The LMI solver of every synthesis (default [`lmi_core::Backend::Auto`],
    /// as `lpvkit synth`).
    pub backend: lmi_core::Backend,
}

impl Options {
    /// The shipped design at `design`, shipped scenarios, full horizon, seed 1.
    pub fn new(design: impl Into<PathBuf>) -> Self {
        Self {
            design: design.into(),
            scenarios_dir: None,
            horizon: None,
            seed: 1,
            unknown_input: None,
            paper_urdf: None,
            backend: lmi_core::Backend::default(),
        }
    }
}

/// Progress reporting (the CLI draws a bar; tests stay silent).
pub trait Progress: Sync {
    /// The number of steps that will be reported.
    fn begin(&self, total: u64);
    /// One step finished.
    fn step(&self, what: &str);
}

/// A [`Progress`] that reports nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _total: u64) {}
    fn step(&self, _what: &str) {}
}

/// One simulated run.
#[derive(Debug, Clone)]
pub struct Run {
    /// The world (plant) it ran in.
    pub world: World,
    /// The scenario.
    pub scenario: ScenarioId,
    /// The controller.
    pub variant: Variant,
    /// Trace and metrics.
    pub result: SimResult,
    /// Wall time of the run, s.
    pub wall_s: f64,
}

/// Wall-clock times of the phases, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Timings {
    /// Loading the design and building the LPV model.
    pub model_s: f64,
    /// All syntheses (in parallel with each other).
    pub synthesis_s: f64,
    /// The simulations after the syntheses (in parallel; the runs that need
    /// no gains ran beside the syntheses).
    pub simulation_s: f64,
    /// Sum of the individual runs' wall times (the serial cost).
    pub simulation_serial_s: f64,
    /// The whole case study.
    pub total_s: f64,
}

/// Everything the case study produced.
#[derive(Debug)]
pub struct CaseStudy {
    /// The options it ran with.
    pub options: Options,
    /// The design.
    pub design: Design,
    /// Its LPV model.
    pub lpv: LpvModel,
    /// SHA-256 of the design file, hex.
    pub design_hash: String,
    /// The synthesis problems (regions, specs).
    pub problems: DesignProblems,
    /// The design's gains and detailed designs.
    pub synth: SynthOutput,
    /// The standard RUIO (Fig. 6), or why it failed.
    pub standard_ruio: Result<RuioDesign, String>,
    /// Constraint counts beside Tables 5 and 6, or why counting failed.
    pub counts: Result<Vec<CountRow>, String>,
    /// The compiled scenarios (as shipped: the ideal world's).
    pub scenarios: Vec<(ScenarioId, Scenario)>,
    /// The paper-like world's plant URDF.
    pub paper_urdf: PathBuf,
    /// The runs, in [`jobs`] order.
    pub runs: Vec<Run>,
    /// Phase timings.
    pub timings: Timings,
}

impl CaseStudy {
    /// The ideal-plant run of `variant` on `scenario`, if it was part of the study.
    pub fn run(&self, scenario: ScenarioId, variant: Variant) -> Option<&Run> {
        self.run_in(World::Ideal, scenario, variant)
    }
    /// The run of `variant` on `scenario` in `world`, if it was part of the study.
    pub fn run_in(&self, world: World, scenario: ScenarioId, variant: Variant) -> Option<&Run> {
        self.runs
            .iter()
            .find(|r| r.world == world && r.scenario == scenario && r.variant == variant)
    }
    /// Shorthand for [`CaseStudy::run`] with a simulator controller.
    pub fn run_kind(&self, scenario: ScenarioId, kind: ControllerKind) -> Option<&Run> {
        self.run(scenario, Variant::Kind(kind))
    }
    /// Shorthand for [`CaseStudy::run_in`] with a simulator controller.
    pub fn run_kind_in(
        &self,
        world: World,
        scenario: ScenarioId,
        kind: ControllerKind,
    ) -> Option<&Run> {
        self.run_in(world, scenario, Variant::Kind(kind))
    }
    /// The compiled scenario.
    pub fn scenario(&self, id: ScenarioId) -> Option<&Scenario> {
        self.scenarios
            .iter()
            .find(|(i, _)| *i == id)
            .map(|(_, s)| s)
    }
}

/// The gain set of the design with the observer replaced by `ruio`.
pub fn with_observer(gains: &GainSet, ruio: &RuioDesign) -> GainSet {
    let rows = |ms: &[nalgebra::DMatrix<f64>]| {
        ms.iter()
            .map(lpv_runtime::gains::from_dmatrix)
            .collect::<Vec<_>>()
    };
    let mut g = gains.clone();
    g.observer.e = rows(&ruio.e);
    g.observer.n = rows(&ruio.n);
    g.observer.g = rows(&ruio.g);
    g.observer.l = rows(&ruio.l);
    g.observer.gamma = ruio.gamma;
    g
}

fn load_scenario(
    id: ScenarioId,
    dir: Option<&Path>,
    design: &Design,
) -> Result<Scenario, ReportError> {
    let limits = sim::joint_box(design);
    let res = match dir {
        Some(d) => Scenario::from_file(d.join(id.file()), &limits),
        None => {
            Scenario::from_toml_str(id.embedded(), &format!("scenarios/{}", id.file()), &limits)
        }
    };
    res.map_err(|e| ReportError::Input(format!("scenario {}: {e}", id.file())))
}

/// Runs the whole case study. `progress` is told the number of steps (the
/// syntheses and the runs) and each step as it finishes.
pub fn run_case_study(opts: &Options, progress: &dyn Progress) -> Result<CaseStudy, ReportError> {
    let t0 = Instant::now();
    let jobs = jobs();
    progress.begin(2 + jobs.len() as u64);
    if let Some(h) = opts.horizon {
        if !(h.is_finite() && h > 0.0) {
            return Err(ReportError::Input(format!(
                "--horizon {h}: the horizon must be a positive number of seconds"
            )));
        }
    }

    let design = Design::from_file(&opts.design)
        .map_err(|e| ReportError::Input(format!("design {}: {e}", opts.design.display())))?;
    let lpv = LpvModel::from_design(&design)
        .map_err(|e| ReportError::Input(format!("LPV model of {}: {e}", opts.design.display())))?;
    let design_hash = sha256_hex(design.source_text.as_bytes());
    let model_s = t0.elapsed().as_secs_f64();
    progress.step("LPV model");

    // What the runs need besides the gains: the scenarios, the paper-like
    // plant's URDF, the EKF sweep's designs.
    let mut scenarios = Vec::new();
    for id in ScenarioId::ALL {
        scenarios.push((
            id,
            load_scenario(id, opts.scenarios_dir.as_deref(), &design)?,
        ));
    }
    let paper_urdf = match &opts.paper_urdf {
        Some(p) => p.clone(),
        None => design.robot.urdf.parent().map_or_else(
            || PathBuf::from("tiago_head_pal.urdf"),
            |d| d.join("tiago_head_pal.urdf"),
        ),
    };
    if !paper_urdf.is_file() {
        return Err(ReportError::Input(format!(
            "the paper-like plant's URDF {} does not exist (give it with --paper-urdf)",
            paper_urdf.display()
        )));
    }
    // The EKF sweep's designs: the default random walk times each factor.
    let ekf_designs: Vec<Design> = EKF_NOISE_GRID
        .iter()
        .map(|f| {
            let mut d = design.clone();
            let mut ekf = d.baselines.ekf.clone().unwrap_or_default();
            let base = ekf.disturbance_noise.clone().unwrap_or_else(|| {
                d.model
                    .tau_max
                    .iter()
                    .map(|u| u * d.model.ts / 1.0)
                    .collect()
            });
            ekf.disturbance_noise = Some(base.iter().map(|s| s * f).collect());
            d.baselines.ekf = Some(ekf);
            d
        })
        .collect();
    let sim_opts = SimOptions {
        seed: opts.seed,
        duration: opts.horizon,
        ..SimOptions::default()
    };
    // The schedule: a run whose EKF tuning is the design's own (the sweep's
    // factor 1) is the table's EKF run of the same world and scenario,
    // copied instead of run again; the runs that need no gains (PD alone)
    // run beside the syntheses; the rest, longest first.
    let default_tuning = EkfTuning::from_design(&design).ok();
    let alias: Vec<Option<usize>> = jobs
        .iter()
        .map(|&(world, sid, variant)| match variant {
            Variant::EkfNoise(i)
                if default_tuning.is_some()
                    && EkfTuning::from_design(&ekf_designs[i]).ok() == default_tuning =>
            {
                jobs.iter()
                    .position(|j| *j == (world, sid, Variant::Kind(ControllerKind::Ekf)))
            }
            _ => None,
        })
        .collect();
    let gain_free = |j: usize| matches!(jobs[j].2, Variant::Kind(k) if !k.needs_gains());
    let simulate_job = |j: usize, gains: Option<(&GainSet, Option<&GainSet>)>| -> RunOutcome {
        let (world, sid, variant) = jobs[j];
        let start = Instant::now();
        let base = &scenarios
            .iter()
            .find(|(i, _)| *i == sid)
            .map(|(_, s)| s)
            .ok_or_else(|| {
                ReportError::Simulation(format!("scenario {} was not loaded", sid.file()))
            })?;
        let paper;
        let scenario = match world {
            World::Ideal => *base,
            World::PaperLike { delay } => {
                let mut s = (*base).clone();
                s.plant = Some(paper_plant(&paper_urdf, delay, lpv.ts));
                paper = s;
                &paper
            }
        };
        let result = match gains {
            None => {
                let Variant::Kind(kind) = variant else {
                    return Err(ReportError::Simulation(format!(
                        "{} needs gains",
                        variant.label()
                    )));
                };
                sim::simulate_baseline(&design, scenario, kind, &sim_opts)
            }
            Some((gains, std_gains)) => {
                let (gains, kind, d) = match variant {
                    Variant::Kind(k) => (gains, k, &design),
                    Variant::EkfNoise(i) => (gains, ControllerKind::Ekf, &ekf_designs[i]),
                    Variant::StandardRuio => match std_gains {
                        Some(g) => (g, ControllerKind::Complete, &design),
                        None => {
                            progress.step(variant.label());
                            return Ok(None);
                        }
                    },
                };
                let setup = Setup {
                    design: d,
                    lpv: &lpv,
                    gains,
                };
                sim::simulate(setup, scenario, kind, &sim_opts)
            }
        }
        .map_err(|e| {
            ReportError::Simulation(format!(
                "simulation of {} with {} ({}): {e}",
                sid.file(),
                variant.label(),
                world.label()
            ))
        })?;
        progress.step(&format!(
            "{} · {} · {}",
            world.label(),
            sid.label(),
            variant.label()
        ));
        Ok(Some(Run {
            world,
            scenario: sid,
            variant,
            result,
            wall_s: start.elapsed().as_secs_f64(),
        }))
    };
    let mut results: Vec<Option<RunOutcome>> = (0..jobs.len()).map(|_| None).collect();

    let t1 = Instant::now();
    let mut sopts = SynthOptions {
        unknown_input: opts.unknown_input,
        ..SynthOptions::default()
    };
    sopts.settings.backend = opts.backend;
    let problems =
        synth::design_problems(&design, &lpv, &sopts).map_err(|source| ReportError::Synthesis {
            design: opts.design.display().to_string(),
            source: Box::new(source),
        })?;
    let provenance = lpv_runtime::gains::Provenance {
        lpvkit_version: env!("CARGO_PKG_VERSION").to_string(),
        design_hash: design_hash.clone(),
        design_file: opts.design.display().to_string(),
        seed: Some(opts.seed),
    };
    let std_spec = RuioSpec {
        performance: Performance::Stability,
        ..problems.ruio.clone()
    };
    let early: Vec<usize> = (0..jobs.len()).filter(|&j| gain_free(j)).collect();
    let ((synth_out, (standard_ruio, counts), synthesis_s), early_runs) = rayon::join(
        || {
            let out = rayon::join(
                || synth::synthesize(&design, &lpv, provenance, &sopts),
                || {
                    rayon::join(
                        || {
                            synth::synthesize_ruio(
                                &problems.plant,
                                &std_spec,
                                &sopts.settings,
                                &sopts.tol,
                            )
                            .map_err(|e| e.to_string())
                        },
                        || counts::table_rows(&problems, None).map_err(|e| e.to_string()),
                    )
                },
            );
            (out.0, out.1, t1.elapsed().as_secs_f64())
        },
        // One worker: the syntheses keep the other thread.
        || list_schedule(&early, 1, |j| simulate_job(j, None)),
    );
    let synth_out = synth_out.map_err(|source| ReportError::Synthesis {
        design: opts.design.display().to_string(),
        source: Box::new(source),
    })?;
    progress.step("syntheses");
    for (j, r) in early.iter().zip(early_runs) {
        results[*j] = r;
    }

    let std_gains = standard_ruio
        .as_ref()
        .ok()
        .map(|r| with_observer(&synth_out.gains, r));
    let t2 = Instant::now();
    let mut rest: Vec<usize> = (0..jobs.len())
        .filter(|&j| !gain_free(j) && alias[j].is_none())
        .collect();
    // Longest first (stable, so ties keep the job order).
    rest.sort_by_key(|&j| std::cmp::Reverse(job_cost(jobs[j])));
    let rest_runs = list_schedule(&rest, rayon::current_num_threads(), |j| {
        simulate_job(j, Some((&synth_out.gains, std_gains.as_ref())))
    });
    for (j, r) in rest.iter().zip(rest_runs) {
        results[*j] = r;
    }
    // The copies (their originals ran above).
    for j in 0..jobs.len() {
        let Some(a) = alias[j] else { continue };
        let copy = match &results[a] {
            Some(Ok(Some(run))) => Run {
                variant: jobs[j].2,
                wall_s: 0.0,
                ..run.clone()
            },
            _ => continue,
        };
        progress.step(&format!(
            "{} · {} · {}",
            jobs[j].0.label(),
            jobs[j].1.label(),
            jobs[j].2.label()
        ));
        results[j] = Some(Ok(Some(copy)));
    }
    let mut runs = Vec::with_capacity(results.len());
    for (j, r) in results.into_iter().enumerate() {
        let r = r.ok_or_else(|| {
            ReportError::Simulation(format!(
                "the run of {} on {} ({}) did not run",
                jobs[j].2.label(),
                jobs[j].1.file(),
                jobs[j].0.label()
            ))
        })??;
        if let Some(run) = r {
            runs.push(run);
        }
    }
    let simulation_s = t2.elapsed().as_secs_f64();
    let simulation_serial_s = runs.iter().map(|r| r.wall_s).fold(0.0, |a, b| a + b);

    Ok(CaseStudy {
        options: opts.clone(),
        design,
        lpv,
        design_hash,
        problems,
        synth: synth_out,
        standard_ruio,
        counts,
        scenarios,
        paper_urdf,
        runs,
        timings: Timings {
            model_s,
            synthesis_s,
            simulation_s,
            simulation_serial_s,
            total_s: t0.elapsed().as_secs_f64(),
        },
    })
}

/// A run's outcome: the run, `None` if it was skipped (the standard RUIO
/// failed), or the error.
type RunOutcome = Result<Option<Run>, ReportError>;

/// A relative cost of a run for the schedule (longest first): the EKF's
/// Jacobian by differences costs about twice a plant step; the paper-like
/// plant adds friction and the mismatch torque. Only the order depends on
/// it, never a result.
fn job_cost((world, _, variant): (World, ScenarioId, Variant)) -> u32 {
    let c = match variant {
        Variant::EkfNoise(_) | Variant::Kind(ControllerKind::Ekf) => 5,
        Variant::Kind(k) if !k.needs_gains() => 2,
        _ => 3,
    };
    c + u32::from(world != World::Ideal)
}

/// Runs `f` on every index of `order` on rayon's pool with up to `workers`
/// workers, each taking the next index of `order` when it is free (a list
/// schedule: with `order` longest first, no worker is left with a long run
/// at the end); the results in `order`'s order.
fn list_schedule<T: Send>(
    order: &[usize],
    workers: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<Option<T>> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let slots: Vec<Mutex<Option<T>>> = order.iter().map(|_| Mutex::new(None)).collect();
    let workers = workers.min(rayon::current_num_threads()).max(1);
    rayon::scope(|s| {
        for _ in 0..workers {
            s.spawn(|_| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&j) = order.get(k) else { break };
                let r = f(j);
                if let Ok(mut slot) = slots[k].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|m| m.into_inner().ok().flatten())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design() -> Design {
        Design::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/tiago_head.toml"))
            .unwrap()
    }

    #[test]
    fn every_shipped_scenario_compiles_against_the_shipped_design() {
        let d = design();
        for id in ScenarioId::ALL {
            let s = load_scenario(id, None, &d).unwrap();
            assert_eq!(s.n_joints(), 2, "{}", id.file());
            // The embedded text is the file on disk (same bytes).
            let on_disk = std::fs::read_to_string(
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .join("scenarios")
                    .join(id.file()),
            )
            .unwrap();
            assert_eq!(on_disk, id.embedded(), "{}", id.file());
            let from_dir = load_scenario(
                id,
                Some(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios")),
                &d,
            )
            .unwrap();
            assert_eq!(from_dir.reference.len(), s.reference.len());
        }
    }

    #[test]
    fn the_jobs_cover_tables_8_9_10_and_fig_6() {
        use ControllerKind as K;
        let j = table_jobs();
        let all = jobs();
        for w in World::MAIN {
            for job in &j {
                assert!(all.contains(&(w, job.0, job.1)), "{w:?} {job:?}");
            }
        }
        let mut u = all.clone();
        u.sort_by_key(|x| format!("{x:?}"));
        u.dedup();
        assert_eq!(u.len(), all.len(), "no job twice");
        for s in [
            ScenarioId::T2None,
            ScenarioId::T2Mass,
            ScenarioId::T2Variant,
        ] {
            for k in [K::Complete, K::Ekf, K::PdAc, K::Pd] {
                assert!(j.contains(&(s, Variant::Kind(k))), "{s:?} {k:?}");
            }
        }
        assert!(j.contains(&(ScenarioId::T2Variant, Variant::StandardRuio)));
        for s in [ScenarioId::T1None, ScenarioId::T1HalfSinus] {
            for k in [K::Complete, K::Fast, K::Slow] {
                assert!(j.contains(&(s, Variant::Kind(k))), "{s:?} {k:?}");
            }
        }
        let mut u = j.clone();
        u.dedup();
        assert_eq!(u.len(), j.len(), "no job twice");
    }

    #[test]
    fn a_bad_horizon_is_an_input_error_naming_the_flag() {
        let mut o =
            Options::new(Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/tiago_head.toml"));
        o.horizon = Some(-1.0);
        match run_case_study(&o, &Silent) {
            Err(ReportError::Input(m)) => assert!(m.contains("--horizon"), "{m}"),
            other => panic!("expected an input error, got {other:?}"),
        }
        let o = Options::new("no/such/design.toml");
        match run_case_study(&o, &Silent) {
            Err(ReportError::Input(m)) => assert!(m.contains("no/such/design.toml"), "{m}"),
            other => panic!("expected an input error, got {other:?}"),
        }
    }
}
