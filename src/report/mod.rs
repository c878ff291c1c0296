//! The report of `lpvkit reproduce`: figures (SVG, and PNG rendered with an
//! embedded font), tables of our values beside the paper's, and the paper's
//! printed values.
//!
//! - [`plot`]: a small SVG plotter (line plots with shaded bands and flag
//!   spans, stacked panels sharing a time axis, complex-plane pole plots).
//! - [`raster`]: SVG → PNG in pure Rust with DejaVu Sans embedded.
//! - [`table`]: long-form tables → markdown and JSON.
//! - [`figures`]: the paper's Figs. 4, 6–10 built from plain data.
//! - [`paper`]: the numbers the paper prints.
//! - [`case`]: the case study of Sec. 6 (every synthesis, every run).
//! - [`output`]: the case study's tables, claims, figures and `report.md`.

pub mod case;
pub mod figures;
pub mod output;
pub mod paper;
pub mod plot;
pub mod raster;
pub mod table;

use std::path::{Path, PathBuf};

/// Errors of the report layer.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Rendering an SVG or encoding a PNG failed.
    #[error("rendering failed: {0}")]
    Render(String),
    /// A file could not be written or read.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file at fault.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A bad input to the case study (design file, scenario file, option),
    /// naming the file or value at fault.
    #[error("{0}")]
    Input(String),
    /// A synthesis of the design failed (infeasible, not certified, bad spec).
    #[error("synthesis of {design}: {source}")]
    Synthesis {
        /// The design file.
        design: String,
        /// The synthesis error.
        source: Box<lpv_synth::SynthError>,
    },
    /// A simulation failed, naming the scenario and controller.
    #[error("{0}")]
    Simulation(String),
    /// JSON serialisation failed.
    #[error("cannot serialise {what} to JSON: {source}")]
    Json {
        /// What was being serialised.
        what: String,
        /// The serde error.
        source: serde_json::Error,
    },
}

/// Write `contents` to `path`, creating parent directories.
pub fn write_file(path: &Path, contents: &[u8]) -> Result<(), ReportError> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|source| ReportError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    std::fs::write(path, contents).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// PNG resolution: pixels per SVG user unit.
pub const PNG_SCALE: f32 = 1.0;

/// Write `fig` as `dir/name.svg` and `dir/name.png`; returns both paths.
pub fn write_figure(
    fig: &plot::Figure,
    dir: &Path,
    name: &str,
) -> Result<(PathBuf, PathBuf), ReportError> {
    let svg = fig.to_svg();
    let png = raster::svg_to_png(&svg, PNG_SCALE)?;
    let (ps, pp) = (
        dir.join(format!("{name}.svg")),
        dir.join(format!("{name}.png")),
    );
    write_file(&ps, svg.as_bytes())?;
    write_file(&pp, &png)?;
    Ok((ps, pp))
}
