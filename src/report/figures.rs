//! The paper's figures, built from plain data (time vectors and samples), so
//! they do not depend on how the simulator stores its traces.
//!
//! Units: angles in degrees, torques in N·m, forces in N, time in s — as the
//! paper's figures print them.

use super::plot::{
    Circle, Color, Dash, Figure, LegendPos, Line, Markers, Panel, Rect, RefLine, VSpans,
};
use lpv_runtime::gains::Disc;

/// A named sampled signal on a figure's common time base.
#[derive(Debug, Clone, Copy)]
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Samples (same length as the time vector).
    pub y: &'a [f64],
}

/// Joint limits in degrees, `(lower, upper)` per joint.
pub type Limits = [(f64, f64); 2];

/// Fig. 4: poles of the closed loop (shifting controller, red) and of the
/// observer error dynamics (RUIO, blue) with their LMI discs inside the unit
/// circle (a), and a zoom on the shifting regions (b).
///
/// `controller_poles[k]` are the poles certified in region `k`, whose
/// legend label is `region_labels[k]` (default `region k+1`).
pub fn fig4(
    controller_poles: &[Vec<(f64, f64)>],
    controller_regions: &[Disc],
    region_labels: &[String],
    observer_poles: &[(f64, f64)],
    observer_region: Disc,
) -> Figure {
    let mut a = Panel::new("Re", "Im")
        .title("(a) closed loop (red) and RUIO (blue)")
        .equal_aspect()
        .x_range(-1.1, 1.1)
        .y_range(-1.1, 1.1)
        .legend(LegendPos::BottomLeft)
        .ref_line(RefLine::Horizontal(0.0))
        .ref_line(RefLine::Vertical(0.0))
        .circle(Circle::new("unit circle", 0.0, 0.0, 1.0, Color::BLACK))
        .circle(
            Circle::new(
                "RUIO region",
                observer_region.sigma,
                0.0,
                observer_region.rho,
                Color::BLUE,
            )
            .fill(Color::BLUE, 0.12),
        );
    for (k, r) in controller_regions.iter().enumerate() {
        let lab = if k == 0 { "controller regions" } else { "" };
        a = a.circle(Circle::new(lab, r.sigma, 0.0, r.rho, Color::RED).fill(Color::RED, 0.12));
    }
    a = a.markers(Markers::new(
        "RUIO poles",
        observer_poles.to_vec(),
        Color::BLUE,
    ));
    let all: Vec<(f64, f64)> = controller_poles.iter().flatten().copied().collect();
    a = a.markers(Markers::new("closed-loop poles", all.clone(), Color::RED));

    // Zoom window: the union of the controller discs and their poles.
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for r in controller_regions {
        x0 = x0.min(r.sigma - r.rho);
        x1 = x1.max(r.sigma + r.rho);
        y1 = y1.max(r.rho);
    }
    for &(re, im) in &all {
        if re.is_finite() && im.is_finite() && (re - (x0 + x1) / 2.0).abs() < 0.2 {
            x0 = x0.min(re);
            x1 = x1.max(re);
            y1 = y1.max(im.abs());
        }
    }
    if !(x0.is_finite() && x1.is_finite()) {
        (x0, x1, y1) = (0.9, 1.0, 0.05);
    }
    let pad = 0.08 * (x1 - x0).max(2.0 * y1).max(1e-3);
    let (zx0, zx1, zy) = (x0 - pad, x1 + pad, y1 + pad);
    a = a.rect(Rect {
        label: Some("zoom (b)".into()),
        x0: zx0,
        x1: zx1,
        y0: -zy,
        y1: zy,
        color: Color::BLACK,
        dash: Dash::Dashed,
    });

    let mut b = Panel::new("Re", "Im")
        .title("(b) shifting regions (zoom)")
        .equal_aspect()
        .x_range(zx0, zx1)
        .y_range(-zy, zy)
        .legend(LegendPos::TopLeft)
        .ref_line(RefLine::Horizontal(0.0))
        .circle(Circle::new("unit circle", 0.0, 0.0, 1.0, Color::BLACK));
    let dashes = [Dash::Solid, Dash::Dashed, Dash::Dotted, Dash::DashDot];
    for (k, r) in controller_regions.iter().enumerate() {
        let c = Color::palette(k + 3);
        b = b.circle(
            Circle::new(
                region_labels
                    .get(k)
                    .cloned()
                    .unwrap_or_else(|| format!("region {}", k + 1)),
                r.sigma,
                0.0,
                r.rho,
                c,
            )
            .fill(c, 0.06)
            .dash(dashes[k % 4]),
        );
    }
    for (k, p) in controller_poles.iter().enumerate() {
        let c = Color::palette(k + 3);
        b = b.markers(Markers::new("", p.clone(), c));
    }
    Figure::new(1100.0, 540.0, 1, 2)
        .title("Fig. 4 — poles and LMI regions")
        .panel(a)
        .panel(b)
}

/// One estimator's run for Fig. 6: the true and estimated q̇₁ (deg/s) and
/// τ_F,1 (N·m), each from that estimator's own closed-loop run.
#[derive(Debug, Clone, Copy)]
pub struct EstimateRun<'a> {
    /// True q̇₁, deg/s.
    pub qd1: &'a [f64],
    /// Estimated q̇₁, deg/s.
    pub qd1_hat: &'a [f64],
    /// True τ_F,1, N·m.
    pub tau1: &'a [f64],
    /// Estimated τ_F,1, N·m.
    pub tau1_hat: &'a [f64],
}

/// Fig. 6: q̇₁ and τ_F,1 with their estimates, standard RUIO (a, c) vs
/// optimal RUIO (b, d), under T.2 × F.2.
pub fn fig6(
    t: &[f64],
    standard: EstimateRun<'_>,
    optimal: EstimateRun<'_>,
    standard_label: &str,
) -> Figure {
    // Both panels of a row share one scale, set by the truth and the optimal
    // estimate (with room): a standard RUIO whose noise dwarfs the signal is
    // clipped at the frame, and its RMSE in the title says by how much.
    let widen = |(lo, hi): (f64, f64)| {
        let d = 0.25 * (hi - lo);
        (lo - d, hi + d)
    };
    let rq = widen(joint_range(&[standard.qd1, optimal.qd1, optimal.qd1_hat]));
    let rt = widen(joint_range(&[
        standard.tau1,
        optimal.tau1,
        optimal.tau1_hat,
    ]));
    let p = |title: String, ylab: &str, truth: &[f64], est: &[f64], c: Color, unit: &str| {
        let r = if ylab.starts_with('q') { rq } else { rt };
        let e = rms_diff(truth, est);
        Panel::new("t [s]", ylab)
            .title(format!("{title} — RMSE {} {unit}", short(e)))
            .y_range(r.0, r.1)
            .legend(LegendPos::TopLeft)
            .line(Line::new("estimate", t.to_vec(), est.to_vec(), c).width(1.0))
            .line(Line::new("true", t.to_vec(), truth.to_vec(), Color::BLACK).width(1.2))
    };
    let qd = "q̇_{1} [deg/s]";
    let tf = "τ_{F,1} [N·m]";
    let (sa, sc) = (
        format!("(a) {standard_label}"),
        format!("(c) {standard_label}"),
    );
    Figure::new(1100.0, 640.0, 2, 2)
        .title("Fig. 6 — q̇_{1} and τ_{F,1} and their RUIO estimates under T.2 × F.2")
        .panel(p(
            sa,
            qd,
            standard.qd1,
            standard.qd1_hat,
            Color::ORANGE,
            "deg/s",
        ))
        .panel(p(
            "(b) optimal RUIO".into(),
            qd,
            optimal.qd1,
            optimal.qd1_hat,
            Color::BLUE,
            "deg/s",
        ))
        .panel(p(
            sc,
            tf,
            standard.tau1,
            standard.tau1_hat,
            Color::ORANGE,
            "N·m",
        ))
        .panel(p(
            "(d) optimal RUIO".into(),
            tf,
            optimal.tau1,
            optimal.tau1_hat,
            Color::BLUE,
            "N·m",
        ))
}

/// RMS of `a − b` over the samples where both are finite (NaN if none).
fn rms_diff(a: &[f64], b: &[f64]) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for (x, y) in a.iter().zip(b) {
        if x.is_finite() && y.is_finite() {
            s += (x - y) * (x - y);
            n += 1;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        (s / n as f64).sqrt()
    }
}

/// Three significant digits, exponent form outside [0.01, 1e4).
fn short(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() {
        "—".into()
    } else if a != 0.0 && !(0.01..1e4).contains(&a) {
        format!("{v:.2e}")
    } else {
        format!("{v:.3}")
    }
}

/// The range of all finite samples of `ys`, padded by 5 % (both panels of a
/// row then share one scale, so the two estimators compare at a glance).
fn joint_range(ys: &[&[f64]]) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in ys.iter().flat_map(|y| y.iter()).filter(|v| v.is_finite()) {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let d = if hi > lo { 0.05 * (hi - lo) } else { 1.0 };
    (lo - d, hi + d)
}

/// Figs. 7 and 8: joint trajectories (a, b) for the compared controllers with
/// the reference (dashed) and the joint limits shaded; the force magnitude (c)
/// and orientation (d) below. `runs[i] = (label, q1, q2)` in degrees.
#[allow(clippy::too_many_arguments)]
pub fn fig_tracking(
    title: &str,
    t: &[f64],
    q_ref: [&[f64]; 2],
    runs: &[(&str, &[f64], &[f64])],
    limits: Limits,
    force_magnitude: &[f64],
    force_angle_deg: &[f64],
) -> Figure {
    let mut panels = Vec::new();
    for j in 0..2 {
        let letter = ["(a)", "(b)"][j];
        let mut p = Panel::new("t [s]", format!("q_{{{}}} [deg]", j + 1))
            .title(format!("{letter} q_{{{}}}", j + 1))
            .legend(if j == 0 {
                LegendPos::BottomLeft
            } else {
                LegendPos::None
            })
            .limits(
                if j == 0 { "joint limits" } else { "" },
                limits[j].0,
                limits[j].1,
            );
        for (i, (lab, q1, q2)) in runs.iter().enumerate() {
            let y = if j == 0 { q1 } else { q2 };
            p = p.line(Line::new(*lab, t.to_vec(), y.to_vec(), Color::palette(i)).width(1.3));
        }
        p = p.line(
            Line::new("reference", t.to_vec(), q_ref[j].to_vec(), Color::BLACK)
                .dash(Dash::Dashed)
                .width(1.2),
        );
        panels.push(p);
    }
    // One unlabelled curve over t per panel, no legend.
    let curve = |y_label: &str, y: &[f64], color: Color| {
        Panel::new("t [s]", y_label)
            .legend(LegendPos::None)
            .line(Line::new("", t.to_vec(), y.to_vec(), color))
    };
    panels.push(
        curve("|F| [N]", force_magnitude, Color::BLACK)
            .title("(c) force magnitude and orientation"),
    );
    panels.push(curve("F^{φ} [deg]", force_angle_deg, Color::PURPLE));
    Figure::stacked(1000.0, 900.0, panels)
        .title(title)
        .row_heights(vec![1.0, 1.0, 0.6, 0.6])
}

/// Fig. 9: q₁ under the half-sinus force with the pan actuator's saturation
/// flag shaded in blue, for the shifting (a), slow (b) and fast (c)
/// controllers. `runs[i] = (label, q1 [deg], saturated flag per sample)`;
/// `world`, when given, is appended to the title (e.g. "paper-like plant").
pub fn fig9(
    t: &[f64],
    q1_ref: &[f64],
    runs: &[(&str, &[f64], &[bool])],
    limits: (f64, f64),
    world: Option<&str>,
) -> Figure {
    let mut panels = Vec::new();
    for (i, (lab, q1, sat)) in runs.iter().enumerate() {
        let letter = ["(a)", "(b)", "(c)", "(d)", "(e)"][i.min(4)];
        let total: f64 = VSpans::from_flags("", t, sat, Color::BLUE, 0.3)
            .spans
            .iter()
            .map(|(a, b)| b - a)
            .fold(0.0, |acc, d| acc + d);
        panels.push(
            Panel::new("t [s]", "q_{1} [deg]")
                .title(format!("{letter} {lab} — saturated {total:.2} s"))
                .legend(LegendPos::BottomLeft)
                .limits("joint limits", limits.0, limits.1)
                .vspans(VSpans::from_flags(
                    "saturation flag",
                    t,
                    sat,
                    Color::BLUE,
                    0.35,
                ))
                .line(Line::new(*lab, t.to_vec(), q1.to_vec(), Color::palette(i)).width(1.3))
                .line(
                    Line::new("reference", t.to_vec(), q1_ref.to_vec(), Color::BLACK)
                        .dash(Dash::Dashed)
                        .width(1.2),
                ),
        );
    }
    let title = "Fig. 9 — q₁ under the half-sinus force, saturation flags";
    Figure::stacked(1000.0, 260.0 * runs.len().max(1) as f64 + 40.0, panels).title(match world {
        Some(w) => format!("{title} ({w})"),
        None => title.to_string(),
    })
}

/// Fig. 10: estimated force torques τ̂_F,i and gravity ĝ_i (a), shifting
/// variables ψ_i (b) and weights ν_m (c), complete scheme under T.1 × F.3.
pub fn fig10(t: &[f64], torques: &[Curve<'_>], psi: &[Curve<'_>], nu: &[Curve<'_>]) -> Figure {
    let mk = |title: &str, ylab: &str, cs: &[Curve<'_>]| {
        let mut p = Panel::new("t [s]", ylab)
            .title(title)
            .legend(LegendPos::TopRight);
        for (i, c) in cs.iter().enumerate() {
            p = p.line(Line::new(c.label, t.to_vec(), c.y.to_vec(), Color::palette(i)).width(1.3));
        }
        p
    };
    Figure::stacked(
        1000.0,
        820.0,
        vec![
            mk("(a) estimated torques", "[N·m]", torques),
            mk("(b) shifting variables", "ψ_{i}", psi).y_range(-0.05, 1.05),
            mk("(c) shifting weights", "ν_{m}", nu).y_range(-0.05, 1.05),
        ],
    )
    .title("Fig. 10 — shifting strategy under the half-sinus force")
}

/// One series of the EKF sweep figure: label, values over the grid, whether
/// it belongs to the paper-like world (dashed) or the ideal one (solid), and
/// the paper's value (a dotted horizontal line; `None`: none).
#[derive(Debug, Clone, Copy)]
pub struct SweepSeries<'a> {
    /// Legend label.
    pub label: &'a str,
    /// One value per grid point.
    pub y: &'a [f64],
    /// Paper-like world (dashed) rather than ideal (solid).
    pub paper_world: bool,
    /// Palette index (same index in both worlds).
    pub color: usize,
}

/// The EKF's random-walk sweep: (a) Table 8's tracking RMSE (deg) and
/// (b) Table 9's estimate RMSEs (log₁₀ of deg/s and N·m) against log₁₀ of
/// the factor on the default random walk; ideal plant solid, paper-like
/// dashed, markers at the grid points.
pub fn fig_ekf_sweep(
    log_factor: &[f64],
    table8: &[SweepSeries<'_>],
    table9: &[SweepSeries<'_>],
) -> Figure {
    let mk = |title: &str, ylab: &str, ser: &[SweepSeries<'_>], log_y: bool| {
        let mut p = Panel::new("log₁₀ (random walk / default)", ylab)
            .title(title)
            .legend(LegendPos::TopRight);
        for sr in ser {
            let y: Vec<f64> =
                sr.y.iter()
                    .map(|v| if log_y { v.log10() } else { *v })
                    .collect();
            let c = Color::palette(sr.color);
            let pts: Vec<(f64, f64)> = log_factor.iter().copied().zip(y.iter().copied()).collect();
            p = p
                .line(
                    Line::new(sr.label, log_factor.to_vec(), y, c)
                        .width(1.4)
                        .dash(if sr.paper_world {
                            Dash::Dashed
                        } else {
                            Dash::Solid
                        }),
                )
                .markers(Markers::new("", pts, c));
        }
        p
    };
    Figure::new(1100.0, 480.0, 1, 2)
        .title("EKF variation: sensitivity of Tables 8 and 9 to the τ_F random walk (T.2 × F.2)")
        .panel(mk("(a) tracking RMSE [deg]", "RMSE [deg]", table8, false))
        .panel(mk(
            "(b) estimate RMSE, log₁₀ [deg/s], [N·m]",
            "log₁₀ RMSE",
            table9,
            true,
        ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::raster;

    fn ink(png_svg: &str) -> usize {
        let p = raster::rasterize_with(png_svg, 1.0, raster::Fonts::Embedded).unwrap();
        p.pixels()
            .iter()
            .filter(|c| c.red() < 100 && c.green() < 100 && c.blue() < 100)
            .count()
    }

    #[test]
    fn every_figure_renders_to_svg_and_png() {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 0.01).collect();
        let s: Vec<f64> = t.iter().map(|x| 40.0 * (0.2 * x).sin()).collect();
        let c: Vec<f64> = t.iter().map(|x| 30.0 * (0.3 * x).cos()).collect();
        let sat: Vec<bool> = t.iter().map(|x| (10.0..10.5).contains(x)).collect();
        let regions = [
            Disc {
                sigma: 0.949,
                rho: 0.0243,
            },
            Disc {
                sigma: 0.961,
                rho: 0.0246,
            },
            Disc {
                sigma: 0.961,
                rho: 0.0246,
            },
            Disc {
                sigma: 0.9732,
                rho: 0.0249,
            },
        ];
        let figs = [
            fig4(
                &[
                    vec![(0.95, 0.01)],
                    vec![(0.96, 0.0)],
                    vec![(0.965, -0.01)],
                    vec![(0.97, 0.0)],
                ],
                &regions,
                &[],
                &[(0.3, 0.1), (0.3, -0.1)],
                Disc {
                    sigma: 0.299,
                    rho: 0.289,
                },
            ),
            fig6(
                &t,
                EstimateRun {
                    qd1: &s,
                    qd1_hat: &c,
                    tau1: &s,
                    tau1_hat: &c,
                },
                EstimateRun {
                    qd1: &s,
                    qd1_hat: &s,
                    tau1: &c,
                    tau1_hat: &c,
                },
                "standard RUIO",
            ),
            fig_tracking(
                "Fig. 7",
                &t,
                [&s, &c],
                &[("complete", &s, &c), ("ekf", &c, &s)],
                [(-75.0, 75.0), (-60.0, 45.0)],
                &s,
                &c,
            ),
            fig9(
                &t,
                &s,
                &[("shifting", &s, &sat), ("slow", &c, &sat)],
                (-75.0, 75.0),
                Some("paper-like plant"),
            ),
            fig10(
                &t,
                &[Curve {
                    label: "τ̂_{F,1}",
                    y: &s,
                }],
                &[Curve {
                    label: "ψ_{1}",
                    y: &c,
                }],
                &[Curve {
                    label: "ν_{1}",
                    y: &s,
                }],
            ),
        ];
        for f in &figs {
            let svg = f.to_svg();
            assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
            assert!(ink(&svg) > 1000);
            let png = raster::svg_to_png(&svg, 1.0).unwrap();
            assert_eq!(&png[1..4], b"PNG");
        }
        // The saturation span is in the SVG of Fig. 9, as a blue filled path.
        assert!(figs[3]
            .to_svg()
            .contains("fill=\"#1f77b4\" fill-opacity=\"0.35\""));
    }
}
