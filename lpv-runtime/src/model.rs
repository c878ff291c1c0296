//! [`RuntimeModel`]: the constant data of the complete scheme (gains, plant
//! vertices, polytopes, limits), checked once at construction, and the law
//! it applies ([`ControlLaw`]).

use crate::delay::RingingSpec;
use crate::gains::{
    ControllerGains, GainSet, InputScheme, ObserverGains, PlantSpec, Rows, StaticControllerGains,
};
use crate::plausibility::Plausibility;
use crate::{Error, Result, StepFlags};
use lpv_model::expr::Expr;
use lpv_model::scheduling::Needs;
#[cfg(feature = "design")]
use lpv_model::LpvModel;
use lpv_model::{Polytope, Scheduler};

/// Which state-feedback law the runtime applies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ControlLaw {
    /// The shifting controller `K[n][m]`, `S[n][m]` with weights ν(Ψ) (Eq. 28).
    Shifting,
    /// A static controller of the gain set (`fast`, `slow`; Sec. 6.2.3), by name.
    Static(String),
}

/// Constant data of the complete scheme: gains, plant vertices, polytopes,
/// limits. Build once with [`RuntimeModel::new`].
#[derive(Debug, Clone)]
pub struct RuntimeModel {
    /// Number of joints N.
    pub n_joints: usize,
    /// State dimension `n_x = 2N`.
    pub nx: usize,
    /// Measured outputs `n_y`.
    pub ny: usize,
    /// Inputs `n_u = N`.
    pub nu: usize,
    /// Regulated outputs `n_r` (length of `q_r`).
    pub nr: usize,
    /// Scheduling vertices `2^nΦ`.
    pub n_vert: usize,
    /// Shifting vertices of the active law (`2^nΨ`, or 1 for a static law).
    pub n_shift: usize,
    /// Sampling time, s.
    pub ts: f64,
    /// Symmetric torque limits ū, N·m.
    pub u_max: Vec<f64>,
    /// The active law.
    pub law: ControlLaw,
    /// The model's input (gain set's `plant.input`): torque, or the
    /// inertia-normalised acceleration (module docs).
    pub input: InputScheme,
    /// Inertia-normalised input: add `n(q̂, q̂̇)` to the torque.
    pub nle_compensation: bool,
    /// With `controller.feedforward = "trajectory"` (shifting law only): the
    /// joint of each regulated output; the law adds `K_q̇ q̇_r + q̈_r`
    /// ([`set_reference_derivatives`]). Empty: the paper's Eq. (24).
    pub(crate) ff_joint: Vec<usize>,
    /// The robot's chain (constant data of the torque map, of gravity and of
    /// the model quantities Φ reads).
    pub(crate) robot: robot_urdf::Model,
    /// The scheduling functions Φ_m, compiled over the slots of
    /// `VarLayout::new(n_joints)` (`lpv_model::vars`), and the model blocks
    /// they read; evaluated in [`RuntimeData`](crate::RuntimeData)'s model workspace.
    pub(crate) phi_exprs: Vec<Expr>,
    pub(crate) phi_needs: Needs,
    /// Loop delay `d` in periods (the gain set's `plant.delay_periods`): the
    /// torque computed at `t_k` acts over `[t_{k+d}, t_{k+d+1})`
    /// ([`crate::delay`]).
    pub delay: usize,
    /// Columns of the law's gains: `n_x` (delay-free gains; with `d > 0`
    /// they act on the predicted `x̂(k+d|k)`), or `n_x + d n_u` for gains on
    /// the delay-augmented model (`plant.delay_compensation = "augmented"`),
    /// acting on `[x̂; v₁; …; v_d]` (`lpv_synth::delay_augmented`).
    pub k_cols: usize,
    /// Tolerance of the timing check of [`step_at`](crate::step_at), as a fraction of Ts
    /// (default 0.2: a step 2 ms early or late at Ts = 10 ms is flagged
    /// [`StepFlags::TIMING`]).
    pub timing_tolerance: f64,
    /// The ringing detector's parameters ([`StepFlags::RINGING`]).
    pub ringing: RingingSpec,
    pub(crate) a: Vec<f64>,
    pub(crate) b: Vec<f64>,
    pub(crate) c: Vec<f64>,
    pub(crate) c_pinv: Vec<f64>,
    pub(crate) e: Vec<f64>,
    pub(crate) n_obs: Vec<f64>,
    pub(crate) g_obs: Vec<f64>,
    pub(crate) l_obs: Vec<f64>,
    pub(crate) k: Vec<f64>,
    pub(crate) s: Vec<f64>,
    pub(crate) phi_poly: Polytope,
    pub(crate) psi_poly: Polytope,
    pub(crate) x_lo: Vec<f64>,
    pub(crate) x_hi: Vec<f64>,
    pub(crate) y_lo: Vec<f64>,
    pub(crate) y_hi: Vec<f64>,
}

fn flatten(what: &str, m: &Rows, rows: usize, cols: usize, out: &mut Vec<f64>) -> Result<()> {
    if m.len() != rows || m.iter().any(|r| r.len() != cols) {
        return Err(Error::GainSet {
            what: format!(
                "{what} is {}×{}, expected {rows}×{cols}",
                m.len(),
                m.first().map_or(0, Vec::len)
            ),
        });
    }
    for (i, r) in m.iter().enumerate() {
        for (j, v) in r.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::GainSet {
                    what: format!("{what}[{i}][{j}] = {v} is not finite"),
                });
            }
            out.push(*v);
        }
    }
    Ok(())
}

impl RuntimeModel {
    /// Builds the runtime model from a gain set and the scheduling function Φ(q, q̇)
    /// of the LPV model the gains were designed for. `law` selects the shifting
    /// controller or a static one by name. Every matrix is checked for shape
    /// and finiteness; the scheduler must have as many parameters as the gain
    /// set's scheduling polytope.
    pub fn new(gains: &GainSet, scheduler: Scheduler, law: ControlLaw) -> Result<RuntimeModel> {
        Self::from_specs(
            &gains.plant,
            &gains.observer,
            &gains.controller,
            &gains.static_controllers,
            scheduler,
            law,
        )
    }

    /// [`RuntimeModel::new`] from the parts of a gain set: the plant, the
    /// RUIO gains, the shifting controller and the static controllers (read
    /// only by a [`ControlLaw::Static`] law). The same checks.
    pub fn from_specs(
        p: &PlantSpec,
        o: &ObserverGains,
        cg: &ControllerGains,
        static_controllers: &[StaticControllerGains],
        scheduler: Scheduler,
        law: ControlLaw,
    ) -> Result<RuntimeModel> {
        let robot = scheduler.robot().clone();
        let phi_exprs = scheduler.params().to_vec();
        let phi_needs = scheduler.needs();
        let n = scheduler.n_joints();
        let nx = 2 * n;
        let nu = p.b.first().and_then(|b| b.first()).map_or(0, Vec::len);
        let ny = p.c.len();
        let nr = p.c_r.len();
        // The law's state: x̂, or [x̂; v₁; …; v_d] for gains on the
        // delay-augmented model (lpv_synth::delay_augmented).
        let k_cols = if p.augmented() {
            nx + p.delay_periods * nu
        } else {
            nx
        };
        if n == 0 || n > StepFlags::MAX_JOINTS {
            return Err(Error::Invalid {
                what: "number of joints".into(),
                message: format!("{n} (supported: 1..={})", StepFlags::MAX_JOINTS),
            });
        }
        if nu != n {
            return Err(Error::Dimension {
                what: "inputs of the gain set's B (one torque per joint)".into(),
                expected: n,
                got: nu,
            });
        }
        let n_phi = p.scheduling.names.len();
        if p.scheduling.min.len() != n_phi || p.scheduling.max.len() != n_phi {
            return Err(Error::GainSet {
                what: "scheduling polytope bounds do not match its names".into(),
            });
        }
        if scheduler.n_params() != n_phi {
            return Err(Error::Dimension {
                what: "scheduling parameters (LPV model vs gain set)".into(),
                expected: n_phi,
                got: scheduler.n_params(),
            });
        }
        let phi_poly = Polytope::new(p.scheduling.min.clone(), p.scheduling.max.clone())?;
        let n_vert = phi_poly.n_vertices();
        let count = |what: &str, got: usize| -> Result<()> {
            if got != n_vert {
                Err(Error::GainSet {
                    what: format!(
                        "{what} has {got} vertex matrices, the polytope has {n_vert} vertices"
                    ),
                })
            } else {
                Ok(())
            }
        };
        count("plant.a", p.a.len())?;
        count("plant.b", p.b.len())?;
        count("observer.e", o.e.len())?;
        count("observer.n", o.n.len())?;
        count("observer.g", o.g.len())?;
        count("observer.l", o.l.len())?;
        if p.torque_limits.len() != n
            || p.torque_limits.iter().any(|u| !(u.is_finite() && *u > 0.0))
        {
            return Err(Error::GainSet {
                what: format!(
                    "plant.torque_limits must be {n} positive numbers, got {:?}",
                    p.torque_limits
                ),
            });
        }
        if !(p.ts.is_finite() && p.ts > 0.0) {
            return Err(Error::GainSet {
                what: format!("plant.ts = {} is not a positive sampling time", p.ts),
            });
        }
        let (mut a, mut b, mut c, mut e, mut n_obs, mut g_obs, mut l_obs) = (
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
            Vec::new(),
        );
        for v in 0..n_vert {
            flatten(&format!("plant.a[{v}]"), &p.a[v], nx, nx, &mut a)?;
            flatten(&format!("plant.b[{v}]"), &p.b[v], nx, nu, &mut b)?;
            flatten(&format!("observer.e[{v}]"), &o.e[v], nx, ny, &mut e)?;
            flatten(&format!("observer.n[{v}]"), &o.n[v], nx, nx, &mut n_obs)?;
            flatten(&format!("observer.g[{v}]"), &o.g[v], nx, nu, &mut g_obs)?;
            flatten(&format!("observer.l[{v}]"), &o.l[v], nx, ny, &mut l_obs)?;
        }
        flatten("plant.c", &p.c, ny, nx, &mut c)?;
        let mut c_r = Vec::new();
        flatten("plant.c_r", &p.c_r, nr, nx, &mut c_r)?;
        // C⁺ = Cᵀ (C Cᵀ)⁻¹ (C has full row rank for a sensible output map).
        let cm = nalgebra::DMatrix::from_row_slice(ny, nx, &c);
        let cct = &cm * cm.transpose();
        let inv = cct.clone().try_inverse().ok_or_else(|| Error::GainSet {
            what: "plant.c does not have full row rank (C Cᵀ is singular)".into(),
        })?;
        let pinv = cm.transpose() * inv;
        let c_pinv: Vec<f64> = (0..nx)
            .flat_map(|i| (0..ny).map(move |j| (i, j)))
            .map(|(i, j)| pinv[(i, j)])
            .collect();

        let (k, s, n_shift, psi_poly) = match &law {
            ControlLaw::Shifting => {
                let n_psi = cg.shifting.names.len();
                if n_psi != n && n_psi != 0 {
                    return Err(Error::GainSet {
                        what: format!("controller.shifting has {n_psi} parameters, expected one per joint ({n}, Eq. 30), or none (shifting = false)"),
                    });
                }
                // Without shifting (`controller.shifting = false`) there is one
                // region: ψ is still computed and logged on the unit box, ν = [1].
                let (psi_poly, n_shift) = if n_psi == 0 {
                    (Polytope::unit(n)?, 1)
                } else {
                    let poly = Polytope::new(cg.shifting.min.clone(), cg.shifting.max.clone())?;
                    let count = poly.n_vertices();
                    (poly, count)
                };
                count("controller.k", cg.k.len())?;
                count("controller.s", cg.s.len())?;
                let (mut k, mut s) = (Vec::new(), Vec::new());
                for v in 0..n_vert {
                    if cg.k[v].len() != n_shift || cg.s[v].len() != n_shift {
                        return Err(Error::GainSet {
                            what: format!(
                                "controller.k[{v}] / s[{v}] need {n_shift} shifting vertices"
                            ),
                        });
                    }
                    for m in 0..n_shift {
                        flatten(
                            &format!("controller.k[{v}][{m}]"),
                            &cg.k[v][m],
                            nu,
                            k_cols,
                            &mut k,
                        )?;
                        flatten(
                            &format!("controller.s[{v}][{m}]"),
                            &cg.s[v][m],
                            nu,
                            nr,
                            &mut s,
                        )?;
                    }
                }
                (k, s, n_shift, psi_poly)
            }
            ControlLaw::Static(name) => {
                let sc = static_controllers
                    .iter()
                    .find(|c| &c.name == name)
                    .ok_or_else(|| Error::GainSet {
                        what: format!(
                            "no static controller named `{name}` (available: {})",
                            static_controllers
                                .iter()
                                .map(|c| c.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    })?;
                count(&format!("static controller `{name}` k"), sc.k.len())?;
                count(&format!("static controller `{name}` s"), sc.s.len())?;
                let (mut k, mut s) = (Vec::new(), Vec::new());
                for v in 0..n_vert {
                    flatten(
                        &format!("static `{name}` k[{v}]"),
                        &sc.k[v],
                        nu,
                        k_cols,
                        &mut k,
                    )?;
                    flatten(&format!("static `{name}` s[{v}]"), &sc.s[v], nu, nr, &mut s)?;
                }
                // ψ is still computed (and logged) on the unit box; ν = [1].
                (k, s, 1, Polytope::unit(n)?)
            }
        };
        let ff_joint = if cg.feedforward.is_none() || !matches!(law, ControlLaw::Shifting) {
            vec![]
        } else {
            if p.input != InputScheme::InertiaNormalised {
                return Err(Error::GainSet {
                    what: "controller.feedforward = \"trajectory\" needs plant.input = \"inertia_normalised\"".into(),
                });
            }
            // Each regulated output must be one joint position.
            let mut joints = Vec::with_capacity(nr);
            for r in 0..nr {
                let row = &c_r[r * nx..(r + 1) * nx];
                let nz: Vec<usize> = (0..nx).filter(|&j| row[j] != 0.0).collect();
                match nz.as_slice() {
                    [j] if *j >= n && row[*j] == 1.0 => joints.push(*j - n),
                    _ => {
                        return Err(Error::GainSet {
                            what: format!("controller.feedforward = \"trajectory\": regulated output {r} is not a joint position"),
                        })
                    }
                }
            }
            joints
        };
        Ok(RuntimeModel {
            n_joints: n,
            nx,
            ny,
            nu,
            nr,
            n_vert,
            n_shift,
            ts: p.ts,
            u_max: p.torque_limits.clone(),
            law,
            input: p.input,
            nle_compensation: p.nle_compensation && p.input == InputScheme::InertiaNormalised,
            ff_joint,
            robot,
            phi_exprs,
            phi_needs,
            delay: p.delay_periods,
            k_cols,
            timing_tolerance: 0.2,
            ringing: RingingSpec::default(),
            a,
            b,
            c,
            c_pinv,
            e,
            n_obs,
            g_obs,
            l_obs,
            k,
            s,
            phi_poly,
            psi_poly,
            x_lo: vec![f64::NEG_INFINITY; nx],
            x_hi: vec![f64::INFINITY; nx],
            y_lo: vec![f64::NEG_INFINITY; ny],
            y_hi: vec![f64::INFINITY; ny],
        })
    }

    /// Sets the plausibility box from the design's state box `[min, max]`
    /// (`n_x` entries, Eq. 3 order): the box is widened by half its width on
    /// each side; a measurement whose value is outside the image of the
    /// widened box under `C` is treated as a bad measurement
    /// ([`StepFlags::FAULT`]), and an estimate outside the widened box is
    /// projected back onto it ([`StepFlags::ESTIMATE_CLAMPED`]). Without a box
    /// (after [`RuntimeModel::new`]) only non-finite measurements are faults.
    pub fn set_state_box(&mut self, min: &[f64], max: &[f64]) -> Result<()> {
        if min.len() != self.nx || max.len() != self.nx {
            return Err(Error::Dimension {
                what: "state box".into(),
                expected: self.nx,
                got: min.len().min(max.len()),
            });
        }
        let p = Plausibility::from_state_box(&self.c, self.ny, min, max)?;
        self.set_plausibility(&p)
    }

    /// Sets the plausibility thresholds directly (what
    /// [`RuntimeModel::set_state_box`] derives from a state box): a
    /// measurement outside `[y_min, y_max]` is a fault, an estimate outside
    /// `[x_min, x_max]` is projected onto it. Lengths `n_x`, `n_y`; every
    /// bound finite and `min ≤ max`.
    pub fn set_plausibility(&mut self, p: &Plausibility) -> Result<()> {
        p.check(self.nx, self.ny)?;
        self.x_lo.copy_from_slice(&p.x_min);
        self.x_hi.copy_from_slice(&p.x_max);
        self.y_lo.copy_from_slice(&p.y_min);
        self.y_hi.copy_from_slice(&p.y_max);
        Ok(())
    }

    /// The plausibility thresholds in force (±∞ where none was set).
    pub fn plausibility(&self) -> Plausibility {
        Plausibility {
            x_min: self.x_lo.clone(),
            x_max: self.x_hi.clone(),
            y_min: self.y_lo.clone(),
            y_max: self.y_hi.clone(),
        }
    }

    /// [`RuntimeModel::new`] with the scheduler of `lpv`, and the
    /// plausibility box of [`RuntimeModel::set_state_box`] from its state box.
    #[cfg(feature = "design")]
    pub fn from_lpv(gains: &GainSet, lpv: &LpvModel, law: ControlLaw) -> Result<RuntimeModel> {
        let mut m = Self::new(gains, lpv.scheduler(), law)?;
        m.set_state_box(&lpv.state_min, &lpv.state_max)?;
        Ok(m)
    }

    /// Whether the law adds the trajectory feedforward
    /// (`controller.feedforward = "trajectory"`, shifting law only): the
    /// caller then supplies `q̇_r`, `q̈_r` by [`set_reference_derivatives`](crate::set_reference_derivatives).
    pub fn has_trajectory_feedforward(&self) -> bool {
        !self.ff_joint.is_empty()
    }

    /// The measured-output matrix `C` (row-major, `n_y × n_x`).
    pub fn c(&self) -> &[f64] {
        &self.c
    }

    /// Number of shifting parameters (= joints).
    pub fn n_psi(&self) -> usize {
        self.psi_poly.n_params()
    }

    /// Number of ν weights logged (`2^N` for both laws: for a static law all
    /// weight is reported on the law's single region, entry 0).
    pub fn n_nu(&self) -> usize {
        self.n_shift
    }
}
