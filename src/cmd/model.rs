//! `lpvkit model`: the polytopic LPV model of a design file.

use crate::error::CliError;
use clap::Args as ClapArgs;
use lpv_model::{DMatrix, Design, LpvModel};
use serde_json::{json, Value};
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `lpvkit model`.
#[derive(ClapArgs, Debug)]
#[command(
    after_help = "Example:\n  lpvkit model --design designs/tiago_head.toml --json > model.json"
)]
pub struct Args {
    /// The design file (TOML), e.g. designs/tiago_head.toml.
    #[arg(long)]
    pub design: PathBuf,
    /// Print one JSON document instead of the human summary.
    #[arg(long)]
    pub json: bool,
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::from((0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<f64>>()))
            .collect(),
    )
}

/// The JSON document of a model.
pub fn to_json(model: &LpvModel) -> Value {
    let sched: Vec<Value> = model
        .params
        .iter()
        .map(|p| {
            json!({
                "name": p.name, "expr": p.expr, "min": p.min, "max": p.max,
                "computed_min": p.computed_min, "computed_max": p.computed_max,
                "argmin": p.argmin, "argmax": p.argmax,
            })
        })
        .collect();
    json!({
        "joints": model.joint_names,
        "scheduling": sched,
        "vertices": model.vertices,
        "ts": model.ts,
        "A": model.a.iter().map(rows).collect::<Vec<_>>(),
        "B": model.b.iter().map(rows).collect::<Vec<_>>(),
        "Ac": model.ac.iter().map(rows).collect::<Vec<_>>(),
        "Bc": model.bc.iter().map(rows).collect::<Vec<_>>(),
        "C": rows(&model.c),
        "C_r": rows(&model.c_r),
        "state_min": model.state_min,
        "state_max": model.state_max,
        "tau_max": model.tau_max,
        "report": model.report,
        "exactness": model.exactness,
    })
}

fn fmt_matrix(out: &mut String, indent: &str, m: &DMatrix<f64>) {
    for i in 0..m.nrows() {
        let row: Vec<String> = (0..m.ncols())
            .map(|j| format!("{:>13.6e}", m[(i, j)]))
            .collect();
        wln!(out, "{indent}[{}]", row.join(" "));
    }
}

fn state_names(n: usize) -> Vec<String> {
    (1..=n)
        .map(|i| format!("qd{i}"))
        .chain((1..=n).map(|i| format!("q{i}")))
        .collect()
}

fn fmt_state(x: &[f64], n: usize) -> String {
    let names = state_names(n);
    x.iter()
        .zip(&names)
        .enumerate()
        .map(|(i, (v, s))| {
            if i < n {
                format!("{s}={v:.4}")
            } else {
                format!("{s}={:.2}°", v.to_degrees())
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The human summary of a model.
pub fn summary(design: &Design, model: &LpvModel) -> String {
    let n = model.n_joints;
    let mut s = String::new();
    wln!(s, "design   {}", design.path.display());
    wln!(
        s,
        "robot    {} ({} joints: {})",
        design.robot.urdf.display(),
        n,
        model.joint_names.join(", ")
    );
    wln!(s, "ts       {} ms", model.ts * 1e3);
    wln!(s, "state box");
    for i in 0..n {
        wln!(
            s,
            "  qd{} ∈ [{}, {}] rad/s   q{} ∈ [{:.2}°, {:.2}°]   |tau{}| ≤ {} N·m",
            i + 1,
            model.state_min[i],
            model.state_max[i],
            i + 1,
            model.state_min[n + i].to_degrees(),
            model.state_max[n + i].to_degrees(),
            i + 1,
            model.tau_max[i]
        );
    }
    let r = &model.report;
    wln!(
        s,
        "scheduling ({}): {} parameters, {} vertices; bounds from {} samples{} + compass refinement ({} evaluations)",
        match r.kind {
            lpv_model::EmbeddingKind::User => "user",
            lpv_model::EmbeddingKind::Auto => "auto",
        },
        r.n_params,
        r.n_vertices,
        r.bound_samples,
        r.bound_grid_points.map(|k| format!(" ({k} per coordinate)")).unwrap_or_default(),
        r.bound_refine_evals
    );
    for p in &model.params {
        wln!(s, "  {} = {}", p.name, p.expr);
        wln!(s, "      ∈ [{:.6e}, {:.6e}]", p.min, p.max);
        if p.min != p.computed_min || p.max != p.computed_max {
            wln!(
                s,
                "      (computed [{:.6e}, {:.6e}], overridden by the design)",
                p.computed_min,
                p.computed_max
            );
        }
        wln!(s, "      min at {}", fmt_state(&p.argmin, n));
        wln!(s, "      max at {}", fmt_state(&p.argmax, n));
    }
    if !r.non_affine_entries.is_empty() {
        wln!(
            s,
            "  not affine in Φ (interpolated between vertices): {}",
            r.non_affine_entries.join("; ")
        );
    }
    if let Some(red) = &r.reduction {
        wln!(
            s,
            "reduction ({}): {} of {} automatic parameters kept ({:.1} % of the influence energy)",
            red.method,
            red.kept,
            red.full_params,
            100.0 * red.energy_kept
        );
        for p in &red.scores {
            wln!(
                s,
                "  {:<6} influence {:.3e} rad/s²  ∈ [{:.4e}, {:.4e}]  {}",
                p.name,
                p.influence,
                p.min,
                p.max,
                if p.kept {
                    "kept".to_string()
                } else if red.method == "rank" {
                    format!("frozen at {:.4e}", p.nominal)
                } else {
                    format!("centred at {:.4e}", p.nominal)
                }
            );
        }
        wln!(
            s,
            "  error over the state box ({} fresh states and torques, seed {}):",
            red.samples,
            red.seed
        );
        wln!(
            s,
            "    ‖A_red − A‖/‖A‖: max {:.3e}, RMS {:.3e};  ‖B_red − B‖/‖B‖: max {:.3e}, RMS {:.3e}",
            red.a_rel_max,
            red.a_rel_rms,
            red.b_rel_max,
            red.b_rel_rms
        );
        wln!(
            s,
            "    ‖q̈_red − q̈‖/‖q̈‖: max {:.3e}, RMS {:.3e}; max |q̈_red − q̈| {:.3e} rad/s² (worst at {})",
            red.qdd_rel_max,
            red.qdd_rel_rms,
            red.qdd_abs_max,
            fmt_state(&red.worst_state, n)
        );
        wln!(
            s,
            "    disturbance-observer loop factor ρ(I − M_red M⁻¹): max {:.3} (< 1 needed for the compensation loop to converge)",
            red.do_loop_max
        );
    }
    wln!(
        s,
        "input matrix: smallest eigenvalue of sym(M⁻¹) over the vertices {:.3e} 1/(kg·m²) (must be > 0)",
        r.vertex_input_min_eig
    );
    for w in &r.warnings {
        wln!(s, "warning: {w}");
    }
    let names: Vec<String> = model.params.iter().map(|p| p.name.clone()).collect();
    wln!(
        s,
        "vertices (Eq. 10 order) and vertex systems (state [{}])",
        state_names(n).join(", ")
    );
    let shown = model.vertices.len().min(16);
    for (j, w) in model.vertices.iter().enumerate().take(shown) {
        let coords: Vec<String> = names
            .iter()
            .zip(w)
            .map(|(nm, v)| format!("{nm}={v:.6e}"))
            .collect();
        wln!(s, "  vertex {}: {}", j + 1, coords.join(" "));
        wln!(s, "    Ac =");
        fmt_matrix(&mut s, "      ", &model.ac[j]);
        wln!(s, "    Bc =");
        fmt_matrix(&mut s, "      ", &model.bc[j]);
        wln!(s, "    A (ZOH) =");
        fmt_matrix(&mut s, "      ", &model.a[j]);
        wln!(s, "    B (ZOH) =");
        fmt_matrix(&mut s, "      ", &model.b[j]);
    }
    if shown < model.vertices.len() {
        wln!(
            s,
            "  … {} more vertices (use --json for all)",
            model.vertices.len() - shown
        );
    }
    wln!(s, "C (y = C x) =");
    fmt_matrix(&mut s, "  ", &model.c);
    wln!(s, "C_r =");
    fmt_matrix(&mut s, "  ", &model.c_r);
    let e = &model.exactness;
    wln!(
        s,
        "exactness ({} random states and torques, seed {})",
        e.samples,
        e.seed
    );
    wln!(
        s,
        "  quasi-LPV embedding A(Φ(x))x + B(Φ(x))u + g(x): max |error| {:.3e} rad/s²",
        e.embedding_max_abs
    );
    wln!(
        s,
        "  polytopic, continuous: max |error| {:.3e} rad/s², max relative {:.3e}, mean relative {:.3e}",
        e.continuous_max_abs, e.continuous_max_rel, e.continuous_mean_rel
    );
    wln!(
        s,
        "    per state row: [{}]",
        e.continuous_row_max_abs
            .iter()
            .map(|v| format!("{v:.2e}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    wln!(
        s,
        "  polytopic, discrete (one ZOH step vs RK4 of the true dynamics): max |error| {:.3e}, relative to the step {:.3e}, as input torque {:.3e} N·m",
        e.discrete_max_abs, e.discrete_max_rel, e.discrete_equivalent_torque
    );
    wln!(
        s,
        "    (per step: Ts × the continuous interpolation error, O(Ts), plus the frozen-parameter ZOH error, O(Ts²); rows [{}])",
        e.discrete_row_max_abs.iter().map(|v| format!("{v:.2e}")).collect::<Vec<_>>().join(", ")
    );
    if e.clamped_samples > 0 {
        wln!(
            s,
            "warning: Φ(x) left its bounds at {} of {} states (by up to {:.2e} of a range): raise scheduling.bounds.samples/starts",
            e.clamped_samples, e.samples, e.max_clamp_excursion
        );
    }
    s
}

/// Runs `lpvkit model`.
pub fn run(args: Args) -> Result<(), CliError> {
    let design = Design::from_file(&args.design).map_err(|e| CliError::input(e.to_string()))?;
    let model = LpvModel::from_design(&design).map_err(|e| match e {
        lpv_model::Error::Key { .. } | lpv_model::Error::Expr { .. } => {
            CliError::input(e.to_string())
        }
        other => CliError::other(format!("{}: {other}", args.design.display())),
    })?;
    let text = if args.json {
        serde_json::to_string_pretty(&to_json(&model))
            .map_err(|e| CliError::other(e.to_string()))?
    } else {
        summary(&design, &model)
    };
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Ok(()) => Ok(()),
        // A closed pipe (`lpvkit model … | head`) is not an error of ours.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(CliError::other(format!("cannot write to stdout: {e}"))),
    }
}
