//! From a [`CaseStudy`] to the report: the paper's tables with our values
//! beside its own ([`tables`]), the four claims of the issue checked on our
//! runs ([`claims`]), the figures ([`figures`]), and the files
//! `report.md`, `tables.json`, `figN.svg`, `figN.png` ([`write_report`]).
//!
//! Units as the paper prints them: RMSE in degrees (Tables 8, 10), q̇₁ in
//! deg/s and τ_F in N·m (Table 9), saturation time in s.

use super::case::{CaseStudy, Run, ScenarioId, Variant, World, EKF_NOISE_GRID};
use super::figures::{self, Curve, EstimateRun};
use super::plot::Figure;
use super::table::Table;
use super::{paper, write_figure, write_file, ReportError};
use lpv_runtime::gains::{to_dmatrix, Certificate};
use lpv_sim::ControllerKind as K;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn rmse_in(cs: &CaseStudy, w: World, s: ScenarioId, v: Variant, joint: usize) -> Option<f64> {
    cs.run_in(w, s, v)
        .and_then(|r| r.result.metrics.rmse_deg.get(joint).copied())
}

fn est(run: Option<&Run>, key: &str) -> Option<f64> {
    let e = run?.result.metrics.estimate_rmse.as_ref()?;
    e.velocities
        .iter()
        .chain(&e.tau_f)
        .find(|(k, _)| k == key)
        .map(|(_, v)| *v)
}

/// The τ_F estimate RMSE against `τ_F + τ_mis` (the second truth of Table 9;
/// `None` on the ideal plant, which has no mismatch).
fn est_mis(run: Option<&Run>, key: &str) -> Option<f64> {
    let e = run?.result.metrics.estimate_rmse.as_ref()?;
    e.tau_f_with_mismatch
        .iter()
        .find(|(k, _)| k == key)
        .map(|(_, v)| *v)
}

fn sat_in(cs: &CaseStudy, w: World, s: ScenarioId, v: Variant, joint: usize) -> Option<f64> {
    cs.run_in(w, s, v)
        .and_then(|r| r.result.metrics.saturation_s.get(joint).copied())
}

fn plant_sat_in(cs: &CaseStudy, w: World, s: ScenarioId, v: Variant, joint: usize) -> Option<f64> {
    cs.run_in(w, s, v)
        .and_then(|r| r.result.metrics.plant_saturation_s.get(joint).copied())
}

/// Mean of `q_j − q_ref,j` (degrees) over `t ∈ [t0, t1]` of a run's trace
/// (`None` if the run is missing or the window is empty).
pub fn mean_error_deg(run: Option<&Run>, joint: usize, t0: f64, t1: f64) -> Option<f64> {
    let tr = &run?.result.trace;
    let (t, q, r) = (
        tr.column("t")?,
        tr.column(&format!("q{}", joint + 1))?,
        tr.column(&format!("q_ref{}", joint + 1))?,
    );
    let (mut s, mut n) = (0.0, 0usize);
    for i in 0..t.len() {
        if t[i] >= t0 && t[i] <= t1 {
            s += (q[i] - r[i]).to_degrees();
            n += 1;
        }
    }
    (n > 0).then(|| s / n as f64)
}

/// The window over which F.1's mass is fully applied and settled, s: from
/// 2 s after its 25 s onset (1 s rise + 1 s) to its 34 s release.
pub const MASS_WINDOW: (f64, f64) = (27.0, 34.0);

/// The offset the mass force adds to joint `joint` for a controller: the
/// mean tracking error over [`MASS_WINDOW`] under F.1 minus the same under no
/// force (so the controller's own tracking lag on the T.2 curve cancels), deg.
pub fn mass_offset_deg(cs: &CaseStudy, kind: K, joint: usize) -> Option<f64> {
    mass_offset_deg_in(cs, World::Ideal, kind, joint)
}

/// [`mass_offset_deg`] in `world`.
pub fn mass_offset_deg_in(cs: &CaseStudy, world: World, kind: K, joint: usize) -> Option<f64> {
    let (a, b) = MASS_WINDOW;
    let with = mean_error_deg(cs.run_kind_in(world, ScenarioId::T2Mass, kind), joint, a, b)?;
    let without = mean_error_deg(cs.run_kind_in(world, ScenarioId::T2None, kind), joint, a, b)?;
    Some(with - without)
}

/// The torque's ringing on joint `joint` of a run: the RMS of the second
/// difference of the applied torque, `τ(k) − 2τ(k−1) + τ(k−2)`, N·m (a
/// smooth torque gives ~0, a period-2 oscillation of amplitude a gives 4a).
pub fn torque_ringing(run: Option<&Run>, joint: usize) -> Option<f64> {
    let tr = &run?.result.trace;
    let tau = tr
        .column(&format!("tau_applied{}", joint + 1))
        .or_else(|| tr.column(&format!("tau{}", joint + 1)))?;
    if tau.len() < 3 {
        return None;
    }
    let mut s = 0.0;
    for k in 2..tau.len() {
        let d = tau[k] - 2.0 * tau[k - 1] + tau[k - 2];
        s += d * d;
    }
    Some((s / (tau.len() - 2) as f64).sqrt())
}

/// The paper's tables with our values beside them, in paper order (3, 5, 6,
/// 8, 9, 10, then the saturation times quoted with Fig. 9).
pub fn tables(cs: &CaseStudy) -> Vec<Table> {
    let mut out = Vec::new();

    // Table 3.
    let mut t3 = Table::new(
        "table3",
        "Table 3 — LMI circular regions (radii ρ, centres σ)",
        &["problem", "region", "quantity"],
        4,
    )
    .pivot(2);
    let t3_regions = lpv_synth::regions::shifting_regions_table3(&cs.problems.region_spec).ok();
    for k in 0..4 {
        let d = t3_regions.as_ref().and_then(|r| r.get(k)).map(|r| r.disc);
        let reg = format!("k = {}", k + 1);
        t3.push(
            &["Shifting control", &reg, "ρ"],
            d.map(|d| d.rho),
            Some(paper::T3_CTRL_RHO[k]),
            "",
        );
        t3.push(
            &["Shifting control", &reg, "σ"],
            d.map(|d| d.sigma),
            Some(paper::T3_CTRL_SIGMA[k]),
            "",
        );
    }
    let o = cs.synth.gains.observer.region;
    t3.push(
        &["RUIO", "—", "ρ"],
        Some(o.rho),
        Some(paper::T3_OBS_RHO),
        "",
    );
    t3.push(
        &["RUIO", "—", "σ"],
        Some(o.sigma),
        Some(paper::T3_OBS_SIGMA),
        "",
    );
    t3.note(
        "Regions k in Table 3's order (k−1 read as the set bits of the shifting vertex, Eq. (31)); \
         the RUIO disc from the observer criterion of Sec. 6.1 (right edge ten times faster than the slowest \
         controller region's fast edge, left edge 0.01).",
    );
    out.push(t3);

    // Tables 5 and 6.
    let cols = ["Def.", "Pole plac.", "Main LMI", "Equal.", "Total"];
    for (id, title, problem, prows) in [
        (
            "table5",
            "Table 5 — LMI constraints of the controller synthesis",
            "controller",
            &paper::T5[..],
        ),
        (
            "table6",
            "Table 6 — LMI constraints of the RUIO synthesis",
            "ruio",
            &paper::T6[..],
        ),
    ] {
        let mut t = Table::new(id, title, &["formulation", "column"], 0)
            .pivot(1)
            .compact();
        let ours: Vec<_> = match &cs.counts {
            Ok(rows) => rows.iter().filter(|r| r.problem == problem).collect(),
            Err(_) => vec![],
        };
        for (i, p) in prows.iter().enumerate() {
            let label = format!("{}, {}", p.0, p.1);
            // Our row with the same performance label (synth's rows are named
            // after the paper's), else the one at the same position.
            let o = ours
                .iter()
                .find(|r| r.row.ends_with(p.1))
                .or_else(|| ours.get(i))
                .map(|r| r.ours);
            let vals = [
                (o.map(|c| c.definition as f64), Some(p.2 as f64)),
                (o.map(|c| c.pole_placement as f64), Some(p.3 as f64)),
                (o.map(|c| c.main_lmi as f64), Some(p.4 as f64)),
                (o.map(|c| c.equality as f64), Some(p.5.unwrap_or(0) as f64)),
                (o.map(|c| c.total as f64), Some(p.6 as f64)),
            ];
            for (c, (ov, pv)) in cols.iter().zip(vals) {
                t.push(&[&label, c], ov, pv, "");
            }
        }
        if let Err(e) = &cs.counts {
            t.note(format!("Counting failed: {e}"));
        }
        if problem == "controller" {
            t.note("The paper prints \"-\" for the equalities of the controller problem; it is compared as 0.");
        }
        t.note(
            "Our counts follow one rule each (see `lpvkit inspect` and the synthesis docs): a standard form has one LMI per \
             ordered vertex pair, a Polya form one per multi-index of I⁺(r, h), times the number of regions; the bound is one \
             LMI per Lyapunov matrix. The paper's Def. column and some of its LMI counts (68, 57) follow no rule we could \
             reconstruct.",
        );
        out.push(t);
    }

    for w in World::MAIN {
        out.extend(world_tables(cs, w));
    }
    out.extend(extra_tables(cs));
    out
}

/// What the paper never states, measured: the two readings of F.2 before
/// 20 s, the EKF's random-walk sweep, a second period of delay, and how
/// the paper-like plant moves the errors.
pub fn extra_tables(cs: &CaseStudy) -> Vec<Table> {
    let mut out = Vec::new();

    // F.2 before t = 20 s: clipped at 0 (shipped) vs absolute value.
    let mut t = Table::new(
        "f2_reading",
        "F.2 before t = 20 s: clipped at 0 (shipped) vs absolute value — T.2 × F.2",
        &["world", "quantity", "reading"],
        4,
    )
    .pivot(2);
    for w in World::MAIN {
        for (sid, reading) in [
            (ScenarioId::T2Variant, "clipped at 0"),
            (ScenarioId::T2VariantAbs, "absolute value"),
        ] {
            let wl = w.label();
            for (k, name) in [
                (K::Complete, "complete"),
                (K::Ekf, "EKF"),
                (K::PdAc, "PD+AC"),
            ] {
                for j in 0..2 {
                    t.push(
                        &[&wl, &format!("{name}: q{} RMSE [deg]", j + 1), reading],
                        rmse_in(cs, w, sid, Variant::Kind(k), j),
                        None,
                        "",
                    );
                }
            }
            for (k, name) in [(K::Complete, "RUIO"), (K::Ekf, "EKF")] {
                for key in ["qd1", "tau_f1", "tau_f2"] {
                    let unit = if key == "qd1" { "deg/s" } else { "N·m" };
                    t.push(
                        &[
                            &wl,
                            &format!("{name}: {key} estimate RMSE [{unit}]"),
                            reading,
                        ],
                        est(cs.run_kind_in(w, sid, k), key),
                        None,
                        "",
                    );
                }
            }
        }
    }
    t.note(
        "`scenarios/t2_variant.toml` (clipped, no force before t ≈ 17.3 s) against `scenarios/t2_variant_abs.toml` \
         (|·|: about 3 N from t = 0, dipping to 0 at 17.3 s). Same seed, same gains.",
    );
    out.push(t);

    // The EKF's random walk.
    let mut t = Table::new(
        "ekf_sweep",
        "The EKF's τ_F random walk (never stated by the paper): Tables 8 and 9 under T.2 × F.2",
        &["world", "factor", "quantity"],
        4,
    )
    .pivot(2);
    for w in World::MAIN {
        let wl = w.label();
        for (i, f) in EKF_NOISE_GRID.iter().enumerate() {
            let run = cs.run_in(w, ScenarioId::T2Variant, Variant::EkfNoise(i));
            let fl = format!("{f} × default");
            for j in 0..2 {
                t.push(
                    &[&wl, &fl, &format!("q{} RMSE [deg]", j + 1)],
                    run.and_then(|r| r.result.metrics.rmse_deg.get(j).copied()),
                    Some(paper::T8[2][j][1]),
                    "",
                );
            }
            for (ki, key) in ["qd1", "tau_f1", "tau_f2"].iter().enumerate() {
                t.push(
                    &[
                        &wl,
                        &fl,
                        &format!("{key} est. RMSE [{}]", paper::T9_UNITS[ki]),
                    ],
                    est(run, key),
                    Some(paper::T9[ki][1]),
                    "",
                );
            }
        }
    }
    t.note(
        "The default random walk is ū·Ts / 1 s = 0.06 N·m per step (a torque that may sweep its range in one \
         second). The paper's values (EKF columns of Tables 8 and 9) in parentheses; the grid is not a fit to them.",
    );
    out.push(t);

    // A second period of delay.
    let (w1, w2) = (World::PaperLike { delay: 1 }, World::PaperLike { delay: 2 });
    let mut t = Table::new(
        "delay2",
        "One vs two periods of delay on the paper-like plant (claim 4 and the compensated loops)",
        &["scenario", "controller", "quantity", "delay"],
        3,
    )
    .pivot(3);
    let rows: [(ScenarioId, &[(K, &str)]); 2] = [
        (
            ScenarioId::T1HalfSinus,
            &[
                (K::Complete, "complete (shifting)"),
                (K::Fast, "fast"),
                (K::Slow, "slow"),
            ],
        ),
        (
            ScenarioId::T2Variant,
            &[
                (K::Complete, "complete"),
                (K::Ekf, "EKF variation"),
                (K::PdAc, "PD+AC"),
            ],
        ),
    ];
    for (sid, ks) in rows {
        for (k, name) in ks {
            for (w, dl) in [(w1, "1 period"), (w2, "2 periods")] {
                let run = cs.run_kind_in(w, sid, *k);
                let m = run.map(|r| &r.result.metrics);
                for j in 0..2 {
                    t.push(
                        &[sid.label(), name, &format!("q{} RMSE [deg]", j + 1), dl],
                        m.and_then(|m| m.rmse_deg.get(j).copied()),
                        None,
                        "",
                    );
                }
                t.push(
                    &[sid.label(), name, "q1 saturated, Eq. (29) [s]", dl],
                    m.and_then(|m| m.saturation_s.first().copied()),
                    None,
                    "",
                );
                t.push(
                    &[sid.label(), name, "q1 clipped by the plant [s]", dl],
                    m.and_then(|m| m.plant_saturation_s.first().copied()),
                    None,
                    "",
                );
                for j in 0..2 {
                    t.push(
                        &[sid.label(), name, &format!("τ{} ringing [N·m]", j + 1), dl],
                        torque_ringing(run, j),
                        None,
                        "",
                    );
                }
            }
        }
    }
    t.note(
        "Ringing: RMS of the applied torque's second difference τ(k) − 2τ(k−1) + τ(k−2) (~0 for a smooth torque, 4a for \
         a period-2 oscillation of amplitude a). The runtime is the current one, which takes u(k−1) as the torque the \
         plant received (issue 14 makes it delay-aware).",
    );
    out.push(t);

    // How the paper-like plant moves the errors.
    let mut t = Table::new(
        "plant_effect",
        "How the paper-like plant moves the tracking errors (T.2, RMSE)",
        &["scenario", "joint", "controller", "world"],
        4,
    )
    .pivot(3);
    for (si, sid) in [
        ScenarioId::T2None,
        ScenarioId::T2Mass,
        ScenarioId::T2Variant,
    ]
    .iter()
    .enumerate()
    {
        for j in 0..2 {
            let jn = format!("q{}", j + 1);
            for (k, name) in [
                (K::Complete, "complete"),
                (K::Ekf, "EKF"),
                (K::PdAc, "PD+AC"),
                (K::Pd, "PD alone"),
            ] {
                for w in World::MAIN {
                    let paper_v = match k {
                        K::Complete => Some(paper::T8[si][j][0]),
                        K::Ekf => Some(paper::T8[si][j][1]),
                        K::PdAc => Some(paper::T8[si][j][2]),
                        _ => None,
                    };
                    t.push(
                        &[paper::T8_SCENARIOS[si], &jn, name, &w.label()],
                        rmse_in(cs, w, *sid, Variant::Kind(k), j),
                        paper_v,
                        "deg",
                    );
                }
            }
        }
    }
    out.push(t);
    out
}

/// Tables 8, 9, 10 and the saturation table of one world (ids suffixed
/// with [`World::suffix`]).
pub fn world_tables(cs: &CaseStudy, w: World) -> Vec<Table> {
    let mut out = Vec::new();
    let sfx = w.suffix();
    let title = match w {
        World::Ideal => String::new(),
        _ => format!(" — {}", w.label()),
    };
    // Table 8.
    let mut t8 = Table::new(
        &format!("table8{sfx}"),
        &format!("Table 8 — tracking RMSE under T.2 curve references{title}"),
        &["scenario", "joint", "controller"],
        4,
    )
    .pivot(2)
    .compact();
    let sc8 = [
        ScenarioId::T2None,
        ScenarioId::T2Mass,
        ScenarioId::T2Variant,
    ];
    let k8 = [K::Complete, K::Ekf, K::PdAc];
    for (si, s) in sc8.iter().enumerate() {
        for j in 0..2 {
            let jn = format!("q{}", j + 1);
            for (ci, k) in k8.iter().enumerate() {
                t8.push(
                    &[paper::T8_SCENARIOS[si], &jn, paper::T8_CONTROLLERS[ci]],
                    rmse_in(cs, w, *s, Variant::Kind(*k), j),
                    Some(paper::T8[si][j][ci]),
                    "deg",
                );
            }
            t8.push(
                &[paper::T8_SCENARIOS[si], &jn, "PD alone"],
                rmse_in(cs, w, *s, Variant::Kind(K::Pd), j),
                None,
                "deg",
            );
        }
    }
    t8.note(if w == World::Ideal {
        "Ideal plant: the design's own model (Table 1's head), an ideal torque source, no delay. The paper's was \
         Gazebo: absolute numbers differ; the claims compare controllers. \"PD alone\" is the servo PD without \
         compensation (not in the paper's table; it carries the mass-force claim)."
    } else {
        "Paper-like plant: PAL's head URDF (0.22 kg camera), joint damping 0.5 N·m·s/rad and Coulomb friction \
         1.0 N·m, effort limits 5.197 / 2.77 N·m, the torque applied one period after its measurement, the servo PD \
         inside the servo at 1 kHz (its torque unknown to the observers). The controllers keep the design's model."
    });
    out.push(t8);

    // Table 9.
    let mut t9 = Table::new(
        &format!("table9{sfx}"),
        &format!("Table 9 — estimate RMSE under T.2 × F.2 (RUIO vs EKF, same control law){title}"),
        &["variable", "estimator"],
        4,
    )
    .pivot(1);
    let ruio = cs.run_kind_in(w, ScenarioId::T2Variant, K::Complete);
    let ekf = cs.run_kind_in(w, ScenarioId::T2Variant, K::Ekf);
    for (i, key) in ["qd1", "tau_f1", "tau_f2"].iter().enumerate() {
        let var = paper::T9_VARIABLES[i].to_string();
        t9.push(
            &[&var, "RUIO"],
            est(ruio, key),
            Some(paper::T9[i][0]),
            paper::T9_UNITS[i],
        );
        t9.push(
            &[&var, "EKF"],
            est(ekf, key),
            Some(paper::T9[i][1]),
            paper::T9_UNITS[i],
        );
        if i > 0 && w != World::Ideal {
            t9.push(
                &[&var, "RUIO vs τ_F + τ_mis"],
                est_mis(ruio, key),
                Some(paper::T9[i][0]),
                paper::T9_UNITS[i],
            );
            t9.push(
                &[&var, "EKF vs τ_F + τ_mis"],
                est_mis(ekf, key),
                Some(paper::T9[i][1]),
                paper::T9_UNITS[i],
            );
        }
    }
    if w != World::Ideal {
        t9.note(
            "Two truths on the paper-like plant: τ_F (the exogenous force's torque) and τ_F + τ_mis, where τ_mis = \
             M_d q̈ + n_d − τ_applied − τ_F is what the design's model does not explain along the true trajectory (the \
             camera's mass, PAL's inertials, the joint friction). The estimators use the design's model, so they \
             estimate the second; the first is the paper's wording.",
        );
    }
    t9.note(
        "Against the simulator's noise-free ground truth at the same instants (the paper: \"excluding measurement noise \
         effects\"); the estimators themselves see noisy measurements.",
    );
    out.push(t9);

    // Table 10.
    let mut t10 = Table::new(
        &format!("table10{sfx}"),
        &format!("Table 10 — tracking RMSE under T.1 step references{title}"),
        &["scenario", "joint", "controller"],
        4,
    )
    .pivot(2);
    let sc10 = [ScenarioId::T1None, ScenarioId::T1HalfSinus];
    let k10 = [K::Complete, K::Fast, K::Slow];
    for (si, s) in sc10.iter().enumerate() {
        for j in 0..2 {
            let jn = format!("q{}", j + 1);
            for (ci, k) in k10.iter().enumerate() {
                t10.push(
                    &[paper::T10_SCENARIOS[si], &jn, paper::T10_CONTROLLERS[ci]],
                    rmse_in(cs, w, *s, Variant::Kind(*k), j),
                    Some(paper::T10[si][j][ci]),
                    "deg",
                );
            }
        }
    }
    out.push(t10);

    // Saturation times (Sec. 6.2.3, Fig. 9).
    let mut ts = Table::new(
        &format!("saturation{sfx}"),
        &format!("Time in actuator saturation under T.1 (Sec. 6.2.3, Fig. 9){title}"),
        &["scenario", "joint", "controller"],
        2,
    )
    .pivot(2);
    for (si, s) in sc10.iter().enumerate() {
        for j in 0..2 {
            let jn = format!("q{}", j + 1);
            for (ci, k) in k10.iter().enumerate() {
                let p = (si == 1 && j == 0).then(|| paper::SATURATION_PAN_S[ci]);
                ts.push(
                    &[paper::T10_SCENARIOS[si], &jn, paper::T10_CONTROLLERS[ci]],
                    sat_in(cs, w, *s, Variant::Kind(*k), j),
                    p,
                    "s",
                );
                if w != World::Ideal {
                    ts.push(
                        &[
                            paper::T10_SCENARIOS[si],
                            &format!("{jn}, plant's effort limit"),
                            paper::T10_CONTROLLERS[ci],
                        ],
                        plant_sat_in(cs, w, *s, Variant::Kind(*k), j),
                        None,
                        "s",
                    );
                }
            }
        }
    }
    ts.note("The paper quotes the pan joint under the half-sinus force only (0.01 s shifting, 0.07 s fast, 0.27 s slow).");
    out.push(ts);
    out
}

/// One of the paper's claims, checked on our runs.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// 1–4, as in the issue.
    pub id: u8,
    /// The world it was evaluated in ([`World::label`]).
    pub world: String,
    /// The claim.
    pub statement: String,
    /// Whether our runs satisfy it (`false` also when a number is missing).
    pub holds: bool,
    /// The numbers it rests on.
    pub evidence: String,
}

fn lt(a: Option<f64>, b: Option<f64>) -> bool {
    matches!((a, b), (Some(a), Some(b)) if a < b)
}

/// `d` decimals, or three significant digits in exponent form when the
/// value is too large or too small for fixed point to read well.
fn f(v: Option<f64>, d: usize) -> String {
    match v {
        None => "—".into(),
        Some(x)
            if x.is_finite()
                && x != 0.0
                && (x.abs() >= 1e4 || x.abs() < 10f64.powi(-(d as i32))) =>
        {
            format!("{x:.2e}")
        }
        Some(x) => format!("{x:.d$}"),
    }
}

/// The four claims of the issue (Sec. 6.2), evaluated on the case study.
/// `tests/paper_claims.rs` asserts the same comparisons on its own.
pub fn claims(cs: &CaseStudy) -> Vec<Claim> {
    World::MAIN.iter().flat_map(|w| claims_in(cs, *w)).collect()
}

/// The four claims evaluated on the runs of `world`.
pub fn claims_in(cs: &CaseStudy, w: World) -> Vec<Claim> {
    let v = ScenarioId::T2Variant;
    let rmse = |cs: &CaseStudy, s: ScenarioId, v: Variant, j: usize| rmse_in(cs, w, s, v, j);
    let sat = |cs: &CaseStudy, s: ScenarioId, v: Variant, j: usize| sat_in(cs, w, s, v, j);
    let r = |k: K, j: usize| rmse(cs, v, Variant::Kind(k), j);
    let c1 =
        (0..2).all(|j| lt(r(K::Complete, j), r(K::Ekf, j)) && lt(r(K::Complete, j), r(K::PdAc, j)));
    let ev1 = (0..2)
        .map(|j| {
            format!(
                "q{}: complete {} °, EKF {} °, PD+AC {} °",
                j + 1,
                f(r(K::Complete, j), 3),
                f(r(K::Ekf, j), 3),
                f(r(K::PdAc, j), 3)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");

    let (ru, ek) = (
        cs.run_kind_in(w, v, K::Complete),
        cs.run_kind_in(w, v, K::Ekf),
    );
    let keys = ["tau_f1", "tau_f2"];
    let c2 = keys
        .iter()
        .all(|k| matches!((est(ru, k), est(ek, k)), (Some(a), Some(b)) if 5.0 * a <= b));
    let ev2 = keys
        .iter()
        .map(|k| {
            let (a, b) = (est(ru, k), est(ek, k));
            let ratio = match (a, b) {
                (Some(a), Some(b)) if a > 0.0 => Some(b / a),
                _ => None,
            };
            format!(
                "{k}: RUIO {} N·m, EKF {} N·m (EKF/RUIO = {})",
                f(a, 4),
                f(b, 4),
                f(ratio, 1)
            )
        })
        .collect::<Vec<_>>()
        .join("; ");

    let (opd, oc) = (
        mass_offset_deg_in(cs, w, K::Pd, 1),
        mass_offset_deg_in(cs, w, K::Complete, 1),
    );
    let c3 = matches!((opd, oc), (Some(p), Some(c)) if p.abs() >= 0.5 && c.abs() <= 0.1 * p.abs());
    let ev3 = format!(
        "offset of q2 added by the mass (mean error over {}–{} s under F.1 minus the same without force): PD {} °, \
         complete {} ° (criterion: PD ≥ 0.5 °, complete ≤ 10 % of PD)",
        MASS_WINDOW.0,
        MASS_WINDOW.1,
        f(opd, 3),
        f(oc, 3)
    );

    let h = ScenarioId::T1HalfSinus;
    let s = |k: K, j: usize| sat(cs, h, Variant::Kind(k), j);
    let rr = |k: K, j: usize| rmse(cs, h, Variant::Kind(k), j);
    let c4a = lt(s(K::Complete, 0), s(K::Fast, 0));
    let c4b = (0..2)
        .all(|j| lt(rr(K::Complete, j), rr(K::Slow, j)) && lt(rr(K::Fast, j), rr(K::Slow, j)));
    let ev4 = format!(
        "pan saturation: shifting {} s, fast {} s, slow {} s; RMSE q1 (shifting/fast/slow) {}/{}/{} °, q2 {}/{}/{} °",
        f(s(K::Complete, 0), 2),
        f(s(K::Fast, 0), 2),
        f(s(K::Slow, 0), 2),
        f(rr(K::Complete, 0), 2),
        f(rr(K::Fast, 0), 2),
        f(rr(K::Slow, 0), 2),
        f(rr(K::Complete, 1), 2),
        f(rr(K::Fast, 1), 2),
        f(rr(K::Slow, 1), 2)
    );
    vec![
        Claim {
            id: 1,
            world: w.label(),
            statement: "Variant force: the complete scheme's RMSE is below the EKF variation's and below PD + AC's, on both joints"
                .into(),
            holds: c1,
            evidence: ev1,
        },
        Claim {
            id: 2,
            world: w.label(),
            statement: "Variant force: the RUIO's τ_F estimation RMSE is at least 5× below the EKF's, on both joints".into(),
            holds: c2,
            evidence: ev2,
        },
        Claim {
            id: 3,
            world: w.label(),
            statement: "Mass force: PD alone keeps an offset on q₂ that the complete scheme removes".into(),
            holds: c3,
            evidence: ev3,
        },
        Claim {
            id: 4,
            world: w.label(),
            statement: "Half-sinus force: the shifting controller spends less time saturated than the fast static one, \
                        and the slow controller has the largest RMSE"
                .into(),
            holds: c4a && c4b,
            evidence: ev4,
        },
    ]
}

fn eig(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    if !m.iter().all(|v| v.is_finite()) || !m.is_square() {
        return vec![];
    }
    match m.clone().try_schur(1e-14, 100_000) {
        Some(s) => s
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect(),
        None => vec![],
    }
}

/// Legend labels of the controller regions in shifting-vertex order: the
/// weight ν_m of the vertex and the Table 3 region(s) k with the same disc.
fn region_labels(cs: &CaseStudy) -> Vec<String> {
    let t3 =
        lpv_synth::regions::shifting_regions_table3(&cs.problems.region_spec).unwrap_or_default();
    cs.synth
        .gains
        .controller
        .regions
        .iter()
        .enumerate()
        .map(|(m, d)| {
            let ks: Vec<String> = t3
                .iter()
                .enumerate()
                .filter(|(_, r)| {
                    (r.disc.sigma - d.sigma).abs() < 1e-12 && (r.disc.rho - d.rho).abs() < 1e-12
                })
                .map(|(k, _)| (k + 1).to_string())
                .collect();
            if ks.is_empty() {
                format!("ν_{{{}}} region", m + 1)
            } else {
                format!("ν_{{{}}} region (Table 3 k = {})", m + 1, ks.join(", "))
            }
        })
        .collect()
}

/// Points of the complex plane, `(re, im)`.
pub type Points = Vec<(f64, f64)>;

/// Closed-loop poles per shifting vertex `m`: eigenvalues of
/// `A_n − B_n K_{n,m}` over the scheduling vertices `n`; and the observer's
/// error-dynamics poles, eigenvalues of every `N_n`.
pub fn poles(cs: &CaseStudy) -> (Vec<Points>, Points) {
    let g = &cs.synth.gains;
    let nm = g.controller.regions.len();
    let mut ctrl = vec![Vec::new(); nm];
    for (n, (a, b)) in g.plant.a.iter().zip(&g.plant.b).enumerate() {
        let (Some(a), Some(b)) = (to_dmatrix(a), to_dmatrix(b)) else {
            continue;
        };
        for (m, poles) in ctrl.iter_mut().enumerate() {
            if let Some(k) = g
                .controller
                .k
                .get(n)
                .and_then(|r| r.get(m))
                .and_then(to_dmatrix)
            {
                if b.ncols() == k.nrows() && k.ncols() == a.ncols() {
                    poles.extend(eig(&(&a - &b * &k)));
                }
            }
        }
    }
    let obs = g
        .observer
        .n
        .iter()
        .filter_map(to_dmatrix)
        .flat_map(|n| eig(&n))
        .collect();
    (ctrl, obs)
}

fn col(run: &Run, name: &str) -> Vec<f64> {
    run.result.trace.column(name).unwrap_or_default()
}

fn deg(v: Vec<f64>) -> Vec<f64> {
    v.into_iter().map(f64::to_degrees).collect()
}

/// The paper's figures from the case study, as `(file stem, figure)`.
/// Figures whose runs are missing are left out.
pub fn figures(cs: &CaseStudy) -> Vec<(&'static str, Figure)> {
    let mut out = Vec::new();
    let (cp, op) = poles(cs);
    out.push((
        "fig4",
        figures::fig4(
            &cp,
            &cs.synth.gains.controller.regions,
            &region_labels(cs),
            &op,
            cs.synth.gains.observer.region,
        ),
    ));

    let lim = |j: usize| {
        (
            cs.design.model.q_min[j].to_degrees(),
            cs.design.model.q_max[j].to_degrees(),
        )
    };

    if let (Some(opt), Some(std)) = (
        cs.run_kind(ScenarioId::T2Variant, K::Complete),
        cs.run(ScenarioId::T2Variant, Variant::StandardRuio),
    ) {
        let t = col(opt, "t");
        let cols = |r: &Run| {
            (
                deg(col(r, "qd1")),
                deg(col(r, "qd_hat1")),
                col(r, "tau_f1"),
                col(r, "tau_f_hat1"),
            )
        };
        let (so, eo) = (cols(std), cols(opt));
        fn run(c: &(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)) -> EstimateRun<'_> {
            EstimateRun {
                qd1: &c.0,
                qd1_hat: &c.1,
                tau1: &c.2,
                tau1_hat: &c.3,
            }
        }
        let fig = figures::fig6(&t, run(&so), run(&eo), "standard RUIO");
        out.push(("fig6", fig));
    }

    for (stem, sid, kinds, title) in [
        (
            "fig7",
            ScenarioId::T2Mass,
            &[K::Complete, K::Ekf, K::PdAc, K::Pd][..],
            "Fig. 7 — T.2 curve references under the mass force (F.1)",
        ),
        (
            "fig8",
            ScenarioId::T2Variant,
            &[K::Complete, K::Ekf, K::PdAc][..],
            "Fig. 8 — T.2 curve references under the variant force (F.2)",
        ),
    ] {
        let runs: Vec<&Run> = kinds.iter().filter_map(|k| cs.run_kind(sid, *k)).collect();
        let Some(first) = runs.first() else { continue };
        let t = col(first, "t");
        let data: Vec<(String, Vec<f64>, Vec<f64>)> = runs
            .iter()
            .map(|r| (pretty(r.variant), deg(col(r, "q1")), deg(col(r, "q2"))))
            .collect();
        let series: Vec<(&str, &[f64], &[f64])> = data
            .iter()
            .map(|(l, a, b)| (l.as_str(), a.as_slice(), b.as_slice()))
            .collect();
        let (r1, r2) = (deg(col(first, "q_ref1")), deg(col(first, "q_ref2")));
        let (mag, ang): (Vec<f64>, Vec<f64>) = match cs.scenario(sid).and_then(|s| s.force.as_ref())
        {
            Some(fs) => t
                .iter()
                .map(|&x| (fs.magnitude.eval(x), fs.angle_deg.eval(x)))
                .unzip(),
            None => (vec![0.0; t.len()], vec![0.0; t.len()]),
        };
        out.push((
            stem,
            figures::fig_tracking(title, &t, [&r1, &r2], &series, [lim(0), lim(1)], &mag, &ang),
        ));
    }

    // Fig. 9 in each world: on the paper-like plant (its effort limits, its
    // friction, one period of delay) the saturation flags are the ones the
    // paper's Gazebo run could raise; on the ideal plant 8.5 N hardly can.
    let h = ScenarioId::T1HalfSinus;
    for w in World::MAIN {
        let runs: Vec<&Run> = [K::Complete, K::Slow, K::Fast]
            .iter()
            .filter_map(|k| cs.run_kind_in(w, h, *k))
            .collect();
        let Some(first) = runs.first() else { continue };
        let t = col(first, "t");
        let data: Vec<Fig9Row> = runs
            .iter()
            .map(|r| {
                (
                    pretty(r.variant),
                    deg(col(r, "q1")),
                    col(r, "sat1").iter().map(|v| *v > 0.5).collect(),
                )
            })
            .collect();
        let series: Vec<(&str, &[f64], &[bool])> = data
            .iter()
            .map(|(l, a, b)| (l.as_str(), a.as_slice(), b.as_slice()))
            .collect();
        let world = (w != World::Ideal).then(|| w.label());
        let fig = figures::fig9(
            &t,
            &deg(col(first, "q_ref1")),
            &series,
            lim(0),
            world.as_deref(),
        );
        out.push((FIG9_STEMS[usize::from(w != World::Ideal)], fig));
    }
    if let Some(run) = cs.run_kind(h, K::Complete) {
        let t = col(run, "t");
        let n = cs.design.model.q_min.len();
        let mut tq: Vec<(String, Vec<f64>)> = Vec::new();
        for i in 1..=n {
            tq.push((format!("τ̂_{{F,{i}}}"), col(run, &format!("tau_f_hat{i}"))));
        }
        for i in 1..=n {
            tq.push((format!("ĝ_{{{i}}}"), col(run, &format!("g_hat{i}"))));
        }
        let psi: Vec<(String, Vec<f64>)> = (1..=n)
            .map(|i| (format!("ψ_{{{i}}}"), col(run, &format!("psi{i}"))))
            .collect();
        let n_nu = run
            .result
            .trace
            .columns
            .names
            .iter()
            .filter(|c| c.starts_with("nu"))
            .count();
        let nu: Vec<(String, Vec<f64>)> = (1..=n_nu)
            .map(|m| (format!("ν_{{{m}}}"), col(run, &format!("nu{m}"))))
            .collect();
        fn c(v: &[(String, Vec<f64>)]) -> Vec<Curve<'_>> {
            v.iter().map(|(l, y)| Curve { label: l, y }).collect()
        }
        out.push(("fig10", figures::fig10(&t, &c(&tq), &c(&psi), &c(&nu))));
    }
    // The EKF's random-walk sweep.
    {
        let lf: Vec<f64> = EKF_NOISE_GRID.iter().map(|f| f.log10()).collect();
        let series = |w: World, what: &dyn Fn(&Run) -> Option<f64>| -> Vec<f64> {
            (0..EKF_NOISE_GRID.len())
                .map(|i| {
                    cs.run_in(w, ScenarioId::T2Variant, Variant::EkfNoise(i))
                        .and_then(what)
                        .unwrap_or(f64::NAN)
                })
                .collect()
        };
        let mut d8: Vec<(String, Vec<f64>, bool, usize)> = Vec::new();
        let mut d9: Vec<(String, Vec<f64>, bool, usize)> = Vec::new();
        for w in World::MAIN {
            let pw = w != World::Ideal;
            let tag = if pw { "paper-like" } else { "ideal" };
            for j in 0..2 {
                d8.push((
                    format!("q_{{{}}}, {tag}", j + 1),
                    series(w, &|r| r.result.metrics.rmse_deg.get(j).copied()),
                    pw,
                    j,
                ));
            }
            for (c, key, lab) in [
                (2, "qd1", "q̇_{1}"),
                (3, "tau_f1", "τ_{F,1}"),
                (4, "tau_f2", "τ_{F,2}"),
            ] {
                d9.push((
                    format!("{lab}, {tag}"),
                    series(w, &|r| est(Some(r), key)),
                    pw,
                    c,
                ));
            }
        }
        let conv = |d: &[(String, Vec<f64>, bool, usize)]| -> Vec<(String, Vec<f64>, bool, usize)> {
            d.to_vec()
        };
        let (a, b) = (conv(&d8), conv(&d9));
        let sa: Vec<figures::SweepSeries<'_>> = a
            .iter()
            .map(|(l, y, p, c)| figures::SweepSeries {
                label: l,
                y,
                paper_world: *p,
                color: *c,
            })
            .collect();
        let sb: Vec<figures::SweepSeries<'_>> = b
            .iter()
            .map(|(l, y, p, c)| figures::SweepSeries {
                label: l,
                y,
                paper_world: *p,
                color: *c,
            })
            .collect();
        out.push(("fig_ekf_sweep", figures::fig_ekf_sweep(&lf, &sa, &sb)));
    }
    out
}

/// One run of Fig. 9: label, q₁ in degrees, saturation flag per sample.
type Fig9Row = (String, Vec<f64>, Vec<bool>);

fn pretty(v: Variant) -> String {
    match v {
        Variant::Kind(K::Complete) => "complete scheme".into(),
        Variant::Kind(K::Ekf) => "EKF variation".into(),
        Variant::Kind(K::PdAc) => "PD + act. comp.".into(),
        Variant::Kind(K::Pd) => "PD alone".into(),
        Variant::Kind(K::Fast) => "fast".into(),
        Variant::Kind(K::Slow) => "slow".into(),
        Variant::Kind(K::PdG) => "PD + gravity".into(),
        Variant::Kind(K::ComputedTorque) => "computed torque".into(),
        Variant::StandardRuio => "complete, standard RUIO".into(),
        Variant::EkfNoise(i) => format!("EKF, random walk × {}", EKF_NOISE_GRID[i]),
    }
}

/// The stems of Fig. 9 on the ideal plant and on the paper-like plant
/// ([`World::MAIN`] order).
const FIG9_STEMS: [&str; 2] = ["fig9", "fig9_paper"];

/// The figures whose PNGs `--docs` copies for the README.
pub const DOCS_FIGURES: [&str; 8] = [
    "fig4",
    "fig6",
    "fig7",
    "fig8",
    "fig9",
    "fig9_paper",
    "fig10",
    "fig_ekf_sweep",
];

/// What [`write_report`] wrote.
#[derive(Debug, Clone, Default)]
pub struct Written {
    /// Every file written.
    pub files: Vec<PathBuf>,
    /// Wall time of rendering and writing, s.
    pub render_s: f64,
}

fn cert_line(c: &Certificate) -> String {
    format!(
        "| {} | {} | {:.3e} | {:.3e} | {} |",
        c.problem,
        if c.certified { "yes" } else { "**no**" },
        c.worst_lmi,
        c.worst_equality,
        c.margins.len()
    )
}

/// `report.md`: header, synthesis summary (γ_o, γ_c, margins), the tables,
/// the claims, the figures, timings.
pub fn markdown(cs: &CaseStudy, tables: &[Table], claims: &[Claim], figs: &[&str]) -> String {
    let mut s = String::new();
    let g = &cs.synth.gains;
    let _ = writeln!(
        s,
        "# The paper's case study, reproduced by `lpvkit reproduce`\n"
    );
    let _ = writeln!(
        s,
        "Design `{}` (SHA-256 `{}`), lpvkit {}, sensor-noise seed {}, horizon {}. Every number below was produced by \
         this run; the paper's values are transcribed from its text (Sec. 6, Appendix D).\n",
        cs.options.design.display(),
        &cs.design_hash[..16.min(cs.design_hash.len())],
        env!("CARGO_PKG_VERSION"),
        cs.options.seed,
        cs.options.horizon.map_or("each scenario's own (60 s)".to_string(), |h| format!("{h} s"))
    );
    let _ = writeln!(s, "## Synthesis\n");
    let _ = writeln!(s, "| quantity | value |\n| --- | --- |");
    let _ = writeln!(
        s,
        "| γ_o (optimal RUIO, {}) | {:.6e} |",
        cs.synth.ruio.formulation, g.observer.gamma
    );
    match &cs.standard_ruio {
        Ok(r) => {
            let _ = writeln!(
                s,
                "| γ_o (standard RUIO, {}) | {:.6e} |",
                r.formulation, r.gamma
            );
        }
        Err(e) => {
            let _ = writeln!(s, "| standard RUIO | failed: {e} |");
        }
    }
    let _ = writeln!(
        s,
        "| γ_c (shifting controller, {}) | {:.6e} |",
        cs.synth.controller.formulation, g.controller.gamma
    );
    for st in &g.static_controllers {
        let _ = writeln!(
            s,
            "| γ ({} static controller) | {:.6e} |",
            st.name, st.gamma
        );
    }
    let _ = writeln!(
        s,
        "| observer / controller speed ratio (Sec. 6.1 asks ≥ {}) | {:.2} |",
        cs.design.observer.speed_factor, cs.synth.speed_ratio
    );
    let _ = writeln!(s, "\nCertification (a posteriori, every LMI's largest eigenvalue and every equality's residual):\n");
    let _ = writeln!(
        s,
        "| problem | certified | worst LMI margin (≺ 0) | worst equality residual | constraints |"
    );
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |");
    for c in &g.certificates {
        let _ = writeln!(s, "{}", cert_line(c));
    }
    if let Ok(r) = &cs.standard_ruio {
        let _ = writeln!(
            s,
            "{}",
            cert_line(&r.certificate).replacen("| ruio", "| ruio (standard)", 1)
        );
    }
    let _ = writeln!(s, "\n## Tables\n");
    for t in tables {
        let _ = writeln!(s, "{}", t.to_markdown());
    }
    let _ = writeln!(s, "## The paper's claims\n");
    let _ = writeln!(
        s,
        "| # | world | claim | holds | evidence |\n| --- | --- | --- | --- | --- |"
    );
    for c in claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.id,
            c.world,
            c.statement,
            if c.holds { "yes" } else { "**no**" },
            c.evidence
        );
    }
    let _ = writeln!(s, "\n## Figures\n");
    for f in figs {
        let _ = writeln!(s, "![{f}]({f}.png)\n");
    }
    let t = &cs.timings;
    let _ = writeln!(
        s,
        "## Timings\n\nModel {:.2} s, syntheses {:.2} s (in parallel), {} runs {:.2} s wall ({:.2} s serial), case study {:.2} s.",
        t.model_s,
        t.synthesis_s,
        cs.runs.len(),
        t.simulation_s,
        t.simulation_serial_s,
        t.total_s
    );
    s
}

/// The "Reproducing the paper" section of `docs/paper-readings.md`: the
/// claims, the tables (compact: **ours** (paper, Δ)), and the key figures
/// from `fig_dir` (a path relative to that page, e.g. `figures`).
pub fn readme_section(cs: &CaseStudy, tables: &[Table], claims: &[Claim], fig_dir: &str) -> String {
    let mut s = String::new();
    let t = &cs.timings;
    let _ = writeln!(
        s,
        "Produced by `lpvkit reproduce --docs` (design `{}`, seed {}, {} runs, every number below from that run; \
         the paper's values in parentheses with Δ = ours − paper). Syntheses and runs took {:.1} s wall.\n",
        cs.options.design.display(),
        cs.options.seed,
        cs.runs.len(),
        t.total_s
    );
    let _ = writeln!(
        s,
        "| # | world | the paper's claim | ours | evidence |\n| --- | --- | --- | --- | --- |"
    );
    for c in claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.id,
            c.world,
            c.statement,
            if c.holds {
                "holds"
            } else {
                "**does not hold**"
            },
            c.evidence
        );
    }
    let _ = writeln!(
        s,
        "\nγ_o = {:.4e} (optimal RUIO), γ_c = {:.4e} (shifting controller); every gain set certified: {}.\n",
        cs.synth.gains.observer.gamma,
        cs.synth.gains.controller.gamma,
        if lpv_synth::all_certified(&cs.synth.gains.certificates) { "yes" } else { "**no**" }
    );
    for t in tables {
        let mut c = t.clone();
        if c.pivot.is_some() {
            c.compact = true;
        }
        c.notes.clear();
        let _ = writeln!(s, "{}", c.to_markdown());
    }
    for f in DOCS_FIGURES {
        let _ = writeln!(s, "![{f}]({fig_dir}/{f}.png)\n");
    }
    s
}

/// `tables.json`: provenance, synthesis summary, tables, claims, timings.
pub fn json(cs: &CaseStudy, tables: &[Table], claims: &[Claim]) -> serde_json::Value {
    let g = &cs.synth.gains;
    let certs: Vec<_> = g
        .certificates
        .iter()
        .map(|c| {
            serde_json::json!({"problem": c.problem, "certified": c.certified, "worst_lmi": c.worst_lmi, "worst_equality": c.worst_equality})
        })
        .collect();
    let t = &cs.timings;
    serde_json::json!({
        "lpvkit_version": env!("CARGO_PKG_VERSION"),
        "design": cs.options.design.display().to_string(),
        "design_hash": cs.design_hash,
        "seed": cs.options.seed,
        "horizon_s": cs.options.horizon,
        "synthesis": {
            "gamma_o": g.observer.gamma,
            "gamma_o_standard": cs.standard_ruio.as_ref().ok().map(|r| r.gamma),
            "gamma_c": g.controller.gamma,
            "gamma_static": g.static_controllers.iter().map(|s| (s.name.clone(), s.gamma)).collect::<std::collections::BTreeMap<_, _>>(),
            "speed_ratio": cs.synth.speed_ratio,
            "certificates": certs,
        },
        "tables": tables,
        "claims": claims,
        "timings_s": {"model": t.model_s, "synthesis": t.synthesis_s, "simulation": t.simulation_s, "simulation_serial": t.simulation_serial_s, "case_study": t.total_s},
    })
}

/// Writes `report.md`, `tables.json` and every figure (SVG + PNG) into
/// `out`; with `docs`, also copies the PNGs of [`DOCS_FIGURES`] there.
pub fn write_report(
    cs: &CaseStudy,
    out: &Path,
    docs: Option<&Path>,
) -> Result<Written, ReportError> {
    let t0 = std::time::Instant::now();
    let tables = tables(cs);
    let claims = claims(cs);
    let figs = figures(cs);
    let rendered: Vec<Result<(PathBuf, PathBuf), ReportError>> = figs
        .par_iter()
        .map(|(stem, fig)| write_figure(fig, out, stem))
        .collect();
    let mut w = Written::default();
    for r in rendered {
        let (a, b) = r?;
        w.files.push(a);
        w.files.push(b);
    }
    let stems: Vec<&str> = figs.iter().map(|(s, _)| *s).collect();
    let md = markdown(cs, &tables, &claims, &stems);
    let p = out.join("report.md");
    write_file(&p, md.as_bytes())?;
    w.files.push(p);
    let js = serde_json::to_string_pretty(&json(cs, &tables, &claims)).map_err(|source| {
        ReportError::Json {
            what: "tables.json".into(),
            source,
        }
    })?;
    let p = out.join("tables.json");
    write_file(&p, js.as_bytes())?;
    w.files.push(p);
    let gj = serde_json::to_string_pretty(&cs.synth.gains).map_err(|source| ReportError::Json {
        what: "gains.json".into(),
        source,
    })?;
    let p = out.join("gains.json");
    write_file(&p, gj.as_bytes())?;
    w.files.push(p);
    let p = out.join("README-section.md");
    write_file(
        &p,
        readme_section(cs, &tables, &claims, "figures").as_bytes(),
    )?;
    w.files.push(p);
    if let Some(d) = docs {
        for stem in DOCS_FIGURES {
            let src = out.join(format!("{stem}.png"));
            if src.exists() {
                let dst = d.join(format!("{stem}.png"));
                let bytes = std::fs::read(&src).map_err(|source| ReportError::Io {
                    path: src.clone(),
                    source,
                })?;
                write_file(&dst, &bytes)?;
                w.files.push(dst);
            }
        }
    }
    w.render_s = t0.elapsed().as_secs_f64();
    Ok(w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lpv_sim::{Columns, Metrics, SimResult, Trace};

    fn run_with(t: &[f64], q2: &[f64], r2: &[f64]) -> Run {
        let names: Vec<String> = ["t", "q1", "q2", "q_ref1", "q_ref2"]
            .map(String::from)
            .to_vec();
        let mut values = Vec::new();
        for i in 0..t.len() {
            values.extend([t[i], 0.0, q2[i], 0.0, r2[i]]);
        }
        let trace = Trace {
            columns: Columns { names },
            values,
            rows: t.len(),
        };
        let metrics = Metrics {
            rmse_deg: vec![0.0, 0.0],
            estimate_rmse: None,
            saturation_s: vec![0.0, 0.0],
            plant_saturation_s: vec![0.0, 0.0],
            hard_stop_s: 0.0,
            fault_steps: 0,
            phi_clamped_steps: 0,
            psi_clamped_steps: 0,
            max_abs_tau: 0.0,
            duration_s: 0.0,
        };
        Run {
            world: World::Ideal,
            scenario: ScenarioId::T2Mass,
            variant: Variant::Kind(K::Pd),
            result: SimResult { trace, metrics },
            wall_s: 0.0,
        }
    }

    #[test]
    fn mean_error_is_taken_over_the_window_only_and_in_degrees() {
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        // Error 0.1 rad inside [20, 29], 5 rad outside.
        let q2: Vec<f64> = t
            .iter()
            .map(|&x| if (20.0..=29.0).contains(&x) { 0.1 } else { 5.0 })
            .collect();
        let r = run_with(&t, &q2, &vec![0.0; t.len()]);
        let m = mean_error_deg(Some(&r), 1, 20.0, 29.0).unwrap();
        assert!((m - 0.1f64.to_degrees()).abs() < 1e-12, "{m}");
        assert_eq!(mean_error_deg(Some(&r), 1, 200.0, 300.0), None);
        assert_eq!(mean_error_deg(None, 1, 0.0, 1.0), None);
    }

    #[test]
    fn eigenvalues_match_a_known_rotation() {
        // [[a, -b], [b, a]] has eigenvalues a ± i b.
        let m = DMatrix::from_row_slice(2, 2, &[0.9, -0.2, 0.2, 0.9]);
        let mut e = eig(&m);
        e.sort_by(|x, y| x.1.total_cmp(&y.1));
        assert!(
            (e[0].0 - 0.9).abs() < 1e-12 && (e[0].1 + 0.2).abs() < 1e-12,
            "{e:?}"
        );
        assert!(
            (e[1].0 - 0.9).abs() < 1e-12 && (e[1].1 - 0.2).abs() < 1e-12,
            "{e:?}"
        );
        assert!(eig(&DMatrix::from_row_slice(1, 1, &[f64::NAN])).is_empty());
    }
}
