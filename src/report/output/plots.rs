//! The report's figures (Figs. 4–10 and the pole maps) from the case study.

use super::files::FIG9_STEMS;
use super::metrics::*;
use crate::report::case::{CaseStudy, Run, ScenarioId, Variant, World, EKF_NOISE_GRID};
use crate::report::figures::{self, Curve, EstimateRun};
use crate::report::plot::Figure;
use lpv_runtime::gains::to_dmatrix;
use lpv_sim::ControllerKind as K;
use nalgebra::DMatrix;

pub(super) fn eig(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    if !m.iter().all(|v| v.is_finite()) || !m.is_square() {
        return vec![];
    }
    lpv_linalg::eig::eigenvalues(m)
        .iter()
        .filter(|c| c.re.is_finite() && c.im.is_finite())
        .map(|c| (c.re, c.im))
        .collect()
}

/// Legend labels of the controller regions in shifting-vertex order: the
/// weight ν_m of the vertex and the Table 3 region(s) k with the same disc.
pub(super) fn region_labels(cs: &CaseStudy) -> Vec<String> {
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

pub(super) fn col(run: &Run, name: &str) -> Vec<f64> {
    run.result.trace.column(name).unwrap_or_default()
}

pub(super) fn deg(v: Vec<f64>) -> Vec<f64> {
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
        fn sweep(d: &[(String, Vec<f64>, bool, usize)]) -> Vec<figures::SweepSeries<'_>> {
            d.iter()
                .map(|(l, y, p, c)| figures::SweepSeries {
                    label: l,
                    y,
                    paper_world: *p,
                    color: *c,
                })
                .collect()
        }
        let (sa, sb) = (sweep(&d8), sweep(&d9));
        out.push(("fig_ekf_sweep", figures::fig_ekf_sweep(&lf, &sa, &sb)));
    }
    out
}

/// One run of Fig. 9: label, q₁ in degrees, saturation flag per sample.
pub(super) type Fig9Row = (String, Vec<f64>, Vec<bool>);

pub(super) fn pretty(v: Variant) -> String {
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
