//! The report's files: report.md, the README section, tables.json and the
//! figures (SVG, PNG).

use super::claims::*;
use super::plots::*;
use super::tables::*;
use crate::report::case::CaseStudy;
use crate::report::table::Table;
use crate::report::{write_figure, write_file, ReportError};
use lpv_runtime::gains::Certificate;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The stems of Fig. 9 on the ideal plant and on the paper-like plant
/// ([`World::MAIN`] order).
pub(super) const FIG9_STEMS: [&str; 2] = ["fig9", "fig9_paper"];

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

impl Written {
    /// Writes `bytes` to `path` and records it.
    fn write(&mut self, path: PathBuf, bytes: &[u8]) -> Result<(), ReportError> {
        write_file(&path, bytes)?;
        self.files.push(path);
        Ok(())
    }

    /// Writes `value` as pretty-printed JSON to `dir/name` and records it.
    fn write_json(
        &mut self,
        dir: &Path,
        name: &str,
        value: &impl serde::Serialize,
    ) -> Result<(), ReportError> {
        let text = serde_json::to_string_pretty(value).map_err(|source| ReportError::Json {
            what: name.into(),
            source,
        })?;
        self.write(dir.join(name), text.as_bytes())
    }
}

pub(super) fn cert_line(c: &Certificate) -> String {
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
    wln!(
        s,
        "# The paper's case study, reproduced by `lpvkit reproduce`\n"
    );
    wln!(
        s,
        "Design `{}` (SHA-256 `{}`), lpvkit {}, sensor-noise seed {}, horizon {}. Every number below was produced by \
         this run; the paper's values are transcribed from its text (Sec. 6, Appendix D).\n",
        cs.options.design.display(),
        &cs.design_hash[..16.min(cs.design_hash.len())],
        env!("CARGO_PKG_VERSION"),
        cs.options.seed,
        cs.options.horizon.map_or("each scenario's own (60 s)".to_string(), |h| format!("{h} s"))
    );
    wln!(s, "## Synthesis\n");
    wln!(s, "| quantity | value |\n| --- | --- |");
    wln!(
        s,
        "| γ_o (optimal RUIO, {}) | {:.6e} |",
        cs.synth.ruio.formulation,
        g.observer.gamma
    );
    match &cs.standard_ruio {
        Ok(r) => {
            wln!(
                s,
                "| γ_o (standard RUIO, {}) | {:.6e} |",
                r.formulation,
                r.gamma
            );
        }
        Err(e) => {
            wln!(s, "| standard RUIO | failed: {e} |");
        }
    }
    wln!(
        s,
        "| γ_c (shifting controller, {}) | {:.6e} |",
        cs.synth.controller.formulation,
        g.controller.gamma
    );
    for st in &g.static_controllers {
        wln!(
            s,
            "| γ ({} static controller) | {:.6e} |",
            st.name,
            st.gamma
        );
    }
    wln!(
        s,
        "| observer / controller speed ratio (Sec. 6.1 asks ≥ {}) | {:.2} |",
        cs.design.observer.speed_factor,
        cs.synth.speed_ratio
    );
    wln!(
        s,
        "\nCertification (a posteriori, every LMI's largest eigenvalue and every equality's residual):\n"
    );
    wln!(
        s,
        "| problem | certified | worst LMI margin (≺ 0) | worst equality residual | constraints |"
    );
    wln!(s, "| --- | --- | --- | --- | --- |");
    for c in &g.certificates {
        wln!(s, "{}", cert_line(c));
    }
    if let Ok(r) = &cs.standard_ruio {
        wln!(
            s,
            "{}",
            cert_line(&r.certificate).replacen("| ruio", "| ruio (standard)", 1)
        );
    }
    wln!(s, "\n## Tables\n");
    for t in tables {
        wln!(s, "{}", t.to_markdown());
    }
    wln!(s, "## The paper's claims\n");
    claims_table(&mut s, claims, ("claim", "holds"), ("yes", "**no**"));
    wln!(s, "\n## Figures\n");
    for f in figs {
        wln!(s, "![{f}]({f}.png)\n");
    }
    let t = &cs.timings;
    wln!(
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

/// The claims as a markdown table into `s`: columns `#`, `world`,
/// `headers.0` (the statement), `headers.1` (`verdict.0` if it holds, else
/// `verdict.1`), `evidence`.
fn claims_table(s: &mut String, claims: &[Claim], headers: (&str, &str), verdict: (&str, &str)) {
    wln!(
        s,
        "| # | world | {} | {} | evidence |\n| --- | --- | --- | --- | --- |",
        headers.0,
        headers.1
    );
    for c in claims {
        wln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.id,
            c.world,
            c.statement,
            if c.holds { verdict.0 } else { verdict.1 },
            c.evidence
        );
    }
}

/// The "Reproducing the paper" section of `docs/paper-readings.md`: the
/// claims, the tables (compact: **ours** (paper, Δ)), and the key figures
/// from `fig_dir` (a path relative to that page, e.g. `figures`).
pub fn readme_section(cs: &CaseStudy, tables: &[Table], claims: &[Claim], fig_dir: &str) -> String {
    let mut s = String::new();
    let t = &cs.timings;
    wln!(
        s,
        "Produced by `lpvkit reproduce --docs` (design `{}`, seed {}, {} runs, every number below from that run; \
         the paper's values in parentheses with Δ = ours − paper). Syntheses and runs took {:.1} s wall.\n",
        cs.options.design.display(),
        cs.options.seed,
        cs.runs.len(),
        t.total_s
    );
    claims_table(
        &mut s,
        claims,
        ("the paper's claim", "ours"),
        ("holds", "**does not hold**"),
    );
    wln!(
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
        wln!(s, "{}", c.to_markdown());
    }
    for f in DOCS_FIGURES {
        wln!(s, "![{f}]({fig_dir}/{f}.png)\n");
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
    w.write(out.join("report.md"), md.as_bytes())?;
    w.write_json(out, "tables.json", &json(cs, &tables, &claims))?;
    w.write_json(out, "gains.json", &cs.synth.gains)?;
    w.write(
        out.join("README-section.md"),
        readme_section(cs, &tables, &claims, "figures").as_bytes(),
    )?;
    if let Some(d) = docs {
        for stem in DOCS_FIGURES {
            let src = out.join(format!("{stem}.png"));
            if src.exists() {
                let bytes = std::fs::read(&src).map_err(|source| ReportError::Io {
                    path: src.clone(),
                    source,
                })?;
                w.write(d.join(format!("{stem}.png")), &bytes)?;
            }
        }
    }
    w.render_s = t0.elapsed().as_secs_f64();
    Ok(w)
}
