//! The paper's tables with our values beside its own, and the tables of
//! what the paper never states.

use super::metrics::*;
use crate::report::case::{CaseStudy, ScenarioId, Variant, World, EKF_NOISE_GRID};
use crate::report::paper;
use crate::report::table::Table;
use lpv_sim::ControllerKind as K;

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
        for (q, ours, theirs) in [
            ("ρ", d.map(|d| d.rho), paper::T3_CTRL_RHO[k]),
            ("σ", d.map(|d| d.sigma), paper::T3_CTRL_SIGMA[k]),
        ] {
            t3.push(&["Shifting control", &reg, q], ours, Some(theirs), "");
        }
    }
    let o = cs.synth.gains.observer.region;
    for (q, ours, theirs) in [
        ("ρ", o.rho, paper::T3_OBS_RHO),
        ("σ", o.sigma, paper::T3_OBS_SIGMA),
    ] {
        t3.push(&["RUIO", "—", q], Some(ours), Some(theirs), "");
    }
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
                        joint_metric(cs, w, sid, Variant::Kind(k), j, JointMetric::Rmse),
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
                for (what, secs) in [
                    ("q1 saturated, Eq. (29) [s]", m.map(|m| &m.saturation_s)),
                    (
                        "q1 clipped by the plant [s]",
                        m.map(|m| &m.plant_saturation_s),
                    ),
                ] {
                    let v = secs.and_then(|s| s.first().copied());
                    t.push(&[sid.label(), name, what, dl], v, None, "");
                }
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
                        joint_metric(cs, w, *sid, Variant::Kind(k), j, JointMetric::Rmse),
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
                    joint_metric(cs, w, *s, Variant::Kind(*k), j, JointMetric::Rmse),
                    Some(paper::T8[si][j][ci]),
                    "deg",
                );
            }
            t8.push(
                &[paper::T8_SCENARIOS[si], &jn, "PD alone"],
                joint_metric(cs, w, *s, Variant::Kind(K::Pd), j, JointMetric::Rmse),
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
        // The paper's column 0 is the RUIO's, 1 the EKF's.
        let estimators = [("RUIO", ruio, 0), ("EKF", ekf, 1)];
        for (who, run, col) in estimators {
            let theirs = Some(paper::T9[i][col]);
            t9.push(&[&var, who], est(run, key), theirs, paper::T9_UNITS[i]);
        }
        if i > 0 && w != World::Ideal {
            for (who, run, col) in estimators {
                let theirs = Some(paper::T9[i][col]);
                let label = format!("{who} vs τ_F + τ_mis");
                t9.push(
                    &[&var, &label],
                    est_mis(run, key),
                    theirs,
                    paper::T9_UNITS[i],
                );
            }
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
                    joint_metric(cs, w, *s, Variant::Kind(*k), j, JointMetric::Rmse),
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
                    joint_metric(cs, w, *s, Variant::Kind(*k), j, JointMetric::Saturation),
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
                        joint_metric(
                            cs,
                            w,
                            *s,
                            Variant::Kind(*k),
                            j,
                            JointMetric::PlantSaturation,
                        ),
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
