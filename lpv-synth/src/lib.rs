//! `lpv-synth`: the LMI syntheses (on lmi-core and Clarabel), the
//! a-posteriori nonlinear check of a gain set ([`check`]) and the
//! controller.json of a certified gain set ([`export`]). The gain-set schema
//! and the runtime the check runs are `lpv-runtime`'s.
//!
//! LMI synthesis of the optimal RUIO and the shifting state-feedback
//! controller (Secs. 4, 5, 6.1; Appendices B, C), verified a posteriori.
//!
//! | module | what |
//! | --- | --- |
//! | [`regions`] | Eq. (31): discs from settling-time ranges (Table 3), the observer disc, which shifting vertex gets which region |
//! | [`ruio`] | Proposition 1 with Eqs. (19)–(21), (35): the optimal RUIO, per-vertex `E_n` or a single `E`, solved in scaled coordinates |
//! | [`controller`] | Eqs. (32)–(34), Remark 6: the shifting LQR controller, static controllers, feedforward (23) |
//! | [`delay_augmented`] | the controllers on the delay-augmented model `x̃ = [x; u(k−1); …; u(k−d)]` (`model.delay_compensation = "augmented"`) |
//! | [`counts`] | constraint counts per category beside the paper's Tables 5 and 6 (`lpvkit inspect`) |
//! | [`ros2`] | the gain set as a ROS 2 parameter file |
//! | [`blocks`] | uncoupled blocks (per joint, for the inertia-normalised input): detected, solved concurrently, assembled, certified at full size |
//!
//! [`synthesize`] runs everything a design file asks for and returns a
//! [`GainSet`] (the schema of [`lpv_runtime::gains`]) with one [`Certificate`] per
//! problem: every LMI's largest eigenvalue and every equality's residual
//! from `lmi-core`'s own eigen-decompositions, then the pole checks (closed
//! loops in their discs, `N_n` in the observer disc, decoupling). Entries of
//! `Certificate::pole_checks` whose label begins with `measured:` are
//! reported quantities (interior decoupling residuals, noise gains, the
//! solver's status and time), always `ok`, never part of the verdict.
//!
//! Index conventions: vertices 0-based in Eq. (10) order; the controller's
//! second index is the shifting vertex `m` of the Ψ polytope (Eq. 28), and
//! `controller.regions[m]` is the region of shifting vertex `m` (see
//! [`regions`] for why vertex 0, every ψ at 0, gets the slowest region).

pub mod blocks;
pub mod check;
pub mod common;
pub mod controller;
pub mod counts;
pub mod delay_augmented;
mod error;
pub mod export;
pub mod linalg;
pub mod regions;
pub mod ros2;
pub mod ruio;
pub mod shifting;
pub mod vertex;

pub use common::{Measurement, Performance, PlantData, Relaxation, SolveInfo};
pub use controller::{
    build_controller, synthesize_controller, ControllerDesign, ControllerScaling, ControllerSpec,
    CostBound,
};
pub use error::SynthError;
pub use regions::{DecayRegion, SettlingRange, ShiftingRegionSpec};
pub use ruio::{build_ruio, synthesize_ruio, Decoupling, RuioDesign, RuioScaling, RuioSpec};

use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_model::design::{
    ControllerCoordinates, ControllerLyapunov, DelayCompensation, ObserverFormulation, UnknownInput,
};
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::{
    from_dmatrix, Certificate, ControllerGains, Disc, GainSet, Margin, ObserverGains, PlantSpec,
    PolytopeSpec, Provenance, StaticControllerGains,
};
use nalgebra::DMatrix;
use rayon::prelude::*;
use vertex::ShiftingLyapunov;

/// Largest plant delay (periods) the synthesis' delay sweep tries
/// ([`lpv_runtime::delay::delay_sweep`]).
pub const DELAY_SWEEP_MAX: usize = 8;

/// Choices of the synthesis that are not in the design file.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    /// Clarabel settings.
    pub settings: SolverSettings,
    /// Verification tolerances.
    pub tol: VerifyTolerances,
    /// Left (fast) edge of the observer disc on the real axis when the
    /// design gives no explicit `observer.region` (Table 3 implies 0.01:
    /// σ_o − ρ_o = 0.2990 − 0.2890). It keeps the observer poles in the
    /// right half plane.
    pub observer_left_edge: f64,
    /// Coordinates the RUIO is solved in.
    pub ruio_scaling: RuioScaling,
    /// Override of the design's observer formulation.
    pub observer_formulation: Option<ObserverFormulation>,
    /// Override of the RUIO relaxation (default: Polya with `observer.polya_r`).
    pub ruio_relaxation: Option<Relaxation>,
    /// Override of the controller relaxation (default: Polya with `controller.polya_r`).
    pub controller_relaxation: Option<Relaxation>,
    /// Strictness margin ε of the controllers' LMIs.
    pub controller_margin: f64,
    /// Strictness margin ε of the RUIO's LMIs (in its scaled coordinates).
    pub ruio_margin: f64,
    /// How the RUIO's decoupling (19b) enters the problem.
    pub ruio_decoupling: Decoupling,
    /// Override of the design's `observer.unknown_input`.
    pub unknown_input: Option<UnknownInput>,
    /// Run the a-posteriori nonlinear check ([`crate::check`]) of the
    /// shifting controller with the RUIO on the design's URDF model and put
    /// it in `gains.nonlinear_check` (default true).
    pub nonlinear_check: bool,
    /// Split the syntheses into uncoupled blocks when the data have them
    /// ([`blocks`]; default true). `false` always solves the coupled problems.
    pub decompose: bool,
    /// Relative tolerance of the block detection ([`blocks::detect_blocks`]).
    pub block_tolerance: f64,
}

impl Default for SynthOptions {
    fn default() -> Self {
        SynthOptions {
            settings: SolverSettings::default(),
            tol: VerifyTolerances::default(),
            observer_left_edge: 0.01,
            ruio_scaling: RuioScaling::Auto {
                state_range: vec![],
            },
            observer_formulation: None,
            ruio_relaxation: None,
            controller_relaxation: None,
            controller_margin: 1e-6,
            ruio_margin: 1e-6,
            ruio_decoupling: Decoupling::Eliminated,
            unknown_input: None,
            nonlinear_check: true,
            decompose: true,
            block_tolerance: blocks::DEFAULT_BLOCK_TOL,
        }
    }
}

/// The problems of a design, ready to build or solve.
#[derive(Debug, Clone)]
pub struct DesignProblems {
    /// The plant.
    pub plant: PlantData,
    /// Sampling time, s.
    pub ts: f64,
    /// The shifting controller (or the single-region controller if `shifting = false`).
    pub controller: ControllerSpec,
    /// The regions of the shifting vertices with their decay rates (shifting-vertex order).
    pub controller_regions: Vec<DecayRegion>,
    /// The static controllers, by name.
    pub statics: Vec<ControllerSpec>,
    /// The RUIO.
    pub ruio: RuioSpec,
    /// The Eq. (31) inputs.
    pub region_spec: ShiftingRegionSpec,
}

impl DesignProblems {
    /// The one region over the whole settling range (a non-shifting
    /// controller; Table 5's rows without shifting).
    pub fn controller_regions_full(&self) -> Option<Disc> {
        regions::static_region(self.region_spec.settling, self.region_spec.kappa, self.ts)
            .ok()
            .map(|r| r.disc)
    }
}

/// Everything [`synthesize`] produced: the gain set and the detailed designs.
#[derive(Debug, Clone)]
pub struct SynthOutput {
    /// The gain set (`gains.json`).
    pub gains: GainSet,
    /// The RUIO.
    pub ruio: RuioDesign,
    /// The shifting controller.
    pub controller: ControllerDesign,
    /// The static controllers.
    pub statics: Vec<ControllerDesign>,
    /// Observer-vs-controller speed: slowest observer pole decay rate over
    /// the fastest controller pole decay rate (Sec. 6.1 asks for ≥ 10).
    pub speed_ratio: f64,
}

/// The plant data of an LPV model.
pub fn plant_of(model: &LpvModel) -> PlantData {
    PlantData {
        a: model.a.clone(),
        b: model.b.clone(),
        c: model.c.clone(),
        c_r: model.c_r.clone(),
    }
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    linalg::diag(v)
}

/// Translates a design into problem specifications (no solving).
pub fn design_problems(
    design: &Design,
    model: &LpvModel,
    opts: &SynthOptions,
) -> Result<DesignProblems, SynthError> {
    let plant = plant_of(model);
    plant.check()?;
    let ctl = &design.controller;
    let n_psi = if ctl.shifting {
        model.shifting_polytope().n_params()
    } else {
        0
    };
    let region_spec = ShiftingRegionSpec {
        settling: SettlingRange {
            t_min: ctl.settling_time[0],
            t_max: ctl.settling_time[1],
        },
        kappa: ctl.kappa,
        p: ctl.overlap_p,
        ts: model.ts,
        n_psi,
    };
    let controller_regions = if ctl.shifting {
        regions::shifting_regions_by_vertex(&region_spec)?
    } else {
        vec![regions::static_region(
            region_spec.settling,
            ctl.kappa,
            model.ts,
        )?]
    };
    let scaling = match ctl.coordinates {
        ControllerCoordinates::Plant => ControllerScaling::Auto,
        ControllerCoordinates::Balanced => ControllerScaling::Balanced,
    };
    let q_c = diag(&ctl.q_c());
    let r_c = diag(&ctl.r_c());
    let relax_c = opts
        .controller_relaxation
        .unwrap_or(Relaxation::Polya(ctl.polya_r));
    let controller = ControllerSpec {
        name: "shifting".into(),
        q_c: q_c.clone(),
        r_c: r_c.clone(),
        regions: controller_regions.iter().map(|r| Some(r.disc)).collect(),
        relaxation: relax_c,
        performance: Performance::Optimal,
        bound: CostBound::LambdaMax,
        margin: opts.controller_margin,
        scaling,
    };
    let mut statics = vec![];
    for (name, sc) in &ctl.statics {
        let reg = regions::static_region(
            SettlingRange {
                t_min: sc.settling_time[0],
                t_max: sc.settling_time[1],
            },
            ctl.kappa,
            model.ts,
        )?;
        statics.push(ControllerSpec {
            name: format!("static_{name}"),
            q_c: q_c.clone(),
            r_c: r_c.clone(),
            regions: vec![Some(reg.disc)],
            relaxation: opts
                .controller_relaxation
                .unwrap_or(Relaxation::Polya(sc.polya_r)),
            performance: Performance::Optimal,
            bound: CostBound::LambdaMax,
            margin: opts.controller_margin,
            scaling,
        });
    }
    let obs = &design.observer;
    let region = match obs.region {
        Some(r) => Disc {
            sigma: r.center,
            rho: r.radius,
        },
        None => {
            // The slowest controller region's fast edge, sped up by speed_factor.
            let slow_fast_edge = controller_regions
                .iter()
                .map(|r| r.beta)
                .fold(f64::INFINITY, f64::min);
            let right = (-obs.speed_factor * slow_fast_edge * model.ts).exp();
            if !(opts.observer_left_edge >= 0.0 && opts.observer_left_edge < right) {
                return Err(SynthError::Input(format!(
                    "observer disc: the left edge {} must lie in [0, {right}) (right edge from observer.speed_factor = {})",
                    opts.observer_left_edge, obs.speed_factor
                )));
            }
            regions::disc_from_span(opts.observer_left_edge, right)
        }
    };
    let ruio = RuioSpec {
        q_o: diag(&obs.q_o),
        r_o: diag(&obs.r_o),
        region: Some(region),
        relaxation: opts
            .ruio_relaxation
            .unwrap_or(Relaxation::Polya(obs.polya_r)),
        performance: Performance::Optimal,
        formulation: opts.observer_formulation.unwrap_or(obs.formulation),
        scaling: match &opts.ruio_scaling {
            RuioScaling::Auto { state_range } if state_range.is_empty() => RuioScaling::Auto {
                state_range: model
                    .state_min
                    .iter()
                    .zip(&model.state_max)
                    .map(|(a, b)| a.abs().max(b.abs()))
                    .collect(),
            },
            other => other.clone(),
        },
        decoupling: opts.ruio_decoupling,
        unknown_input: unknown_input_columns(
            &plant,
            opts.unknown_input.unwrap_or(obs.unknown_input),
        ),
        margin: opts.ruio_margin,
    };
    Ok(DesignProblems {
        plant,
        ts: model.ts,
        controller,
        controller_regions,
        statics,
        ruio,
        region_spec,
    })
}

/// The block structure shared by every problem of a design (plant,
/// `Q_c`, `R_c` of every controller, `Q_o`, `R_o`), or `None` when the
/// problems are coupled or `opts.decompose` is off ([`blocks`]).
pub fn design_blocks(
    dp: &DesignProblems,
    opts: &SynthOptions,
) -> Result<Option<blocks::BlockStructure>, SynthError> {
    if !opts.decompose {
        return Ok(None);
    }
    let ctls = std::iter::once(&dp.controller).chain(&dp.statics);
    let states: Vec<&DMatrix<f64>> = ctls
        .clone()
        .map(|c| &c.q_c)
        .chain(std::iter::once(&dp.ruio.q_o))
        .collect();
    let inputs: Vec<&DMatrix<f64>> = ctls.map(|c| &c.r_c).collect();
    blocks::detect_blocks(
        &dp.plant,
        &states,
        &inputs,
        &[&dp.ruio.r_o],
        opts.block_tolerance,
    )
}

/// The columns of `B_n` the RUIO decouples (its `R_n`, Eq. 15) for a
/// choice of [`UnknownInput`]: every joint, or the joints whose velocity
/// (state `j` of `x = [q̇; q]`) some row of `C` sees.
pub fn unknown_input_columns(plant: &PlantData, choice: UnknownInput) -> Vec<usize> {
    let nu = plant.nu();
    match choice {
        UnknownInput::All => (0..nu).collect(),
        UnknownInput::MeasuredVelocity => (0..nu)
            .filter(|&j| j < plant.c.ncols() && plant.c.column(j).iter().any(|&v| v != 0.0))
            .collect(),
    }
}

fn rows(ms: &[DMatrix<f64>]) -> Vec<lpv_runtime::gains::Rows> {
    ms.iter().map(from_dmatrix).collect()
}

/// Runs every synthesis of a design (shifting controller, static
/// controllers, RUIO) concurrently on rayon's current pool, certifies each,
/// and assembles the [`GainSet`]; the result does not depend on the pool's
/// size (the gains are the same bits with one thread or many). An
/// infeasible problem is an error; check [`SynthOutput::require_certified`]
/// before using the gains.
/// `provenance` is copied into the gain set (the CLI fills in the version
/// and the design file's SHA-256).
pub fn synthesize(
    design: &Design,
    model: &LpvModel,
    provenance: Provenance,
    opts: &SynthOptions,
) -> Result<SynthOutput, SynthError> {
    let dp = design_problems(design, model, opts)?;
    let structure = design_blocks(&dp, opts)?;
    // Controllers on the delay-augmented model when the design asks for it
    // (`aug_d = 0`: the delay-free problems, unchanged); the RUIO never is
    // (its in-flight inputs are known: `delay_augmented` module docs). The
    // block-structured controllers are delay-free only.
    let aug_d = match design.model.delay_compensation {
        DelayCompensation::Augmented => design.model.delay_periods,
        DelayCompensation::Predictor => 0,
    };
    // With shifting on and per-joint blocks, each joint's ψ_i shifts only
    // its own block (blocks::synthesize_shifting_blocks).
    let per_block_shifting = design.controller.shifting && dp.region_spec.n_psi == dp.plant.nu();
    let lyapunov = match design.controller.lyapunov {
        ControllerLyapunov::Common => ShiftingLyapunov::Common,
        ControllerLyapunov::Vertex if design.controller.shifting => ShiftingLyapunov::Vertex,
        // one region: one vertex, the common form is the same problem
        ControllerLyapunov::Vertex => ShiftingLyapunov::Common,
    };
    let ctl = |spec: &ControllerSpec| match (&structure, aug_d) {
        (Some(st), 0) if per_block_shifting && spec.name == dp.controller.name => {
            blocks::synthesize_shifting_blocks(
                &dp.plant,
                spec,
                &dp.region_spec,
                st,
                dp.ts,
                &opts.settings,
                &opts.tol,
                lyapunov,
            )
        }
        _ if lyapunov == ShiftingLyapunov::Vertex && spec.name == dp.controller.name => {
            Err(SynthError::Input(format!(
                "{}: `controller.lyapunov = \"vertex\"` needs the per-joint shifting of the \
                 inertia-normalised input (one block per joint, no delay augmentation, not \
                 `--coupled`)",
                spec.name
            )))
        }
        (Some(st), 0) => blocks::synthesize_controller_blocks(
            &dp.plant,
            spec,
            st,
            dp.ts,
            &opts.settings,
            &opts.tol,
        ),
        _ => delay_augmented::synthesize_augmented_controller(
            &dp.plant,
            spec,
            aug_d,
            dp.ts,
            &opts.settings,
            &opts.tol,
        ),
    };
    // The syntheses are independent: run them concurrently on rayon's pool
    // (the RUIO, the longest, first). Each is deterministic on its own
    // thread, so the gains do not depend on the pool's size; errors are
    // reported in the serial order (shifting, statics, RUIO).
    let (ruio, (controller, statics)) = rayon::join(
        || match &structure {
            Some(st) => {
                blocks::synthesize_ruio_blocks(&dp.plant, &dp.ruio, st, &opts.settings, &opts.tol)
            }
            None => synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol),
        },
        || {
            rayon::join(
                || ctl(&dp.controller),
                || dp.statics.par_iter().map(ctl).collect::<Vec<_>>(),
            )
        },
    );
    let controller = controller?;
    let statics = statics.into_iter().collect::<Result<Vec<_>, _>>()?;
    let mut ruio = ruio?;

    // Observer against controller speed (Sec. 6.1): slowest observer pole
    // (largest |z| over the N_n) against the fastest controller pole.
    let obs_slowest = ruio
        .n
        .iter()
        .map(linalg::spectral_radius)
        .fold(0.0, f64::max);
    let rate = |z: f64| {
        if z > 0.0 {
            -z.ln() / dp.ts
        } else {
            f64::INFINITY
        }
    };
    let speed_ratio = rate(obs_slowest) / rate(controller.fastest_pole_modulus);
    let m = Measurement::new(
        "observer speed: slowest N_n pole decay rate / fastest shifting-controller pole decay rate",
        speed_ratio,
        &format!(
            "Sec. 6.1 asks for ≥ {}; observer {:.2} 1/s (|z| = {obs_slowest:.4}), controller {:.2} 1/s (|z| = {:.4})",
            design.observer.speed_factor,
            rate(obs_slowest),
            rate(controller.fastest_pole_modulus),
            controller.fastest_pole_modulus
        ),
    );
    ruio.certificate.pole_checks.extend(m.to_margins());
    ruio.diagnostics.push(m);

    let shifting_poly = if design.controller.shifting {
        let sp = model.shifting_polytope();
        PolytopeSpec {
            names: (1..=sp.n_params()).map(|i| format!("psi{i}")).collect(),
            min: sp.lower().to_vec(),
            max: sp.upper().to_vec(),
        }
    } else {
        PolytopeSpec {
            names: vec![],
            min: vec![],
            max: vec![],
        }
    };
    let gains = GainSet {
        provenance,
        plant: PlantSpec::of_model(
            model,
            design.model.delay_periods,
            design.model.delay_compensation,
        ),
        observer: ObserverGains {
            formulation: match dp.ruio.formulation {
                ObserverFormulation::PerVertex => "per_vertex".into(),
                ObserverFormulation::SingleE => "single_e".into(),
            },
            e: rows(&ruio.e),
            n: rows(&ruio.n),
            g: rows(&ruio.g),
            l: rows(&ruio.l),
            gamma: ruio.gamma,
            region: ruio.region.unwrap_or(Disc {
                sigma: 0.0,
                rho: 1.0,
            }),
        },
        controller: ControllerGains {
            shifting: shifting_poly,
            k: controller.k.iter().map(|r| rows(r)).collect(),
            s: controller.s.iter().map(|r| rows(r)).collect(),
            // The regions the controller was certified in, per shifting
            // vertex (Eq. 31's for a coupled solve; with per-block
            // shifting the disc spanning the blocks' regions).
            regions: controller
                .regions
                .iter()
                .zip(&dp.controller_regions)
                .map(|(r, d)| r.unwrap_or(d.disc))
                .collect(),
            gamma: controller.gamma,
            feedforward: design.controller.feedforward,
        },
        static_controllers: statics
            .iter()
            .map(|s| StaticControllerGains {
                name: s.name.trim_start_matches("static_").to_string(),
                k: s.k.iter().map(|r| from_dmatrix(&r[0])).collect(),
                s: s.s.iter().map(|r| from_dmatrix(&r[0])).collect(),
                region: s.regions[0].unwrap_or(Disc {
                    sigma: 0.0,
                    rho: 1.0,
                }),
                gamma: s.gamma,
            })
            .collect(),
        certificates: std::iter::once(&ruio.certificate)
            .chain(std::iter::once(&controller.certificate))
            .chain(statics.iter().map(|s| &s.certificate))
            .cloned()
            .collect(),
        nonlinear_check: None,
        delay_margin: None,
    };
    let mut gains = gains;
    if opts.nonlinear_check {
        gains.nonlinear_check = Some(
            crate::check::nonlinear_check(
                design,
                model,
                &gains,
                lpv_runtime::ControlLaw::Shifting,
                &crate::check::CheckOptions::default(),
            )
            .map_err(|e| SynthError::Input(format!("a-posteriori nonlinear check: {e}")))?,
        );
    }
    // The sweep's loop (Eq. 13's residual, the compensation of Eq. 27) in the
    // model's input: torque, or the inertia-normalised acceleration.
    gains.delay_margin = Some(
        lpv_runtime::delay::delay_sweep(&gains, DELAY_SWEEP_MAX)
            .map_err(|e| SynthError::Input(format!("delay sweep: {e}")))?,
    );
    Ok(SynthOutput {
        gains,
        ruio,
        controller,
        statics,
        speed_ratio,
    })
}

impl SynthOutput {
    /// `Ok` if every problem is certified, else the first failure as
    /// [`SynthError::NotCertified`].
    pub fn require_certified(&self) -> Result<(), SynthError> {
        self.controller.require_certified()?;
        for s in &self.statics {
            s.require_certified()?;
        }
        self.ruio.require_certified()
    }
}

/// True if every certificate of a gain set passed.
pub fn all_certified(certs: &[Certificate]) -> bool {
    certs.iter().all(|c| c.certified)
}

/// The non-`measured:` failing checks of a certificate.
pub fn failures(c: &Certificate) -> Vec<&Margin> {
    c.margins
        .iter()
        .chain(&c.pole_checks)
        .filter(|m| !m.ok)
        .collect()
}
