//! The trace of a run: one row per control instant `t_k = k·Ts`, written
//! before the plant moves on.
//!
//! Columns: `t`, `q_ref*`, the true `q*`, `qd*`, the estimates `q_hat*`, `qd_hat*`,
//! the true `tau_f*` (`Jᵀ(q(t_k)) F(t_k)`) and the estimate `tau_f_hat*`, the
//! gravity effect `g_hat*` (= −G(q̂)), the applied torque `tau*`, the
//! state-feedback part `u_c*`, `psi*`, `nu*`, `mu*`, the per-joint saturation
//! flags `sat*`, and `fault`, `recovered`, `phi_clamped`, `psi_clamped`,
//! `hard_stop` (a stop was hit during the period *ending* at `t_k`) and the
//! raw [`lpv_runtime::StepFlags`] bits. Quantities a controller does not have (the PD's
//! estimates) are NaN (empty fields in the CSV). `pd-g` logs `−G(q)` as
//! `g_hat` and its PD part as `u_c`; `computed-torque` logs the positions
//! and velocities it used (measured, or filtered where the velocity is not
//! measured) as `q_hat`, `qd_hat`.

use lpv_runtime::StepFlags;
use serde::Serialize;
use std::io::Write;

/// Column layout of a [`Trace`].
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// Column names.
    pub names: Vec<String>,
}

impl Columns {
    pub(crate) fn new(n: usize, n_nu: usize, n_mu: usize, ny: usize, plant: bool) -> Columns {
        let mut names = vec!["t".to_string()];
        let mut per = |prefix: &str, count: usize| {
            for i in 1..=count {
                names.push(format!("{prefix}{i}"));
            }
        };
        per("q_ref", n);
        per("q", n);
        per("qd", n);
        per("q_hat", n);
        per("qd_hat", n);
        per("tau_f", n);
        per("tau_f_hat", n);
        per("g_hat", n);
        per("tau", n);
        per("u_c", n);
        per("psi", n);
        per("nu", n_nu);
        per("mu", n_mu);
        per("sat", n);
        names.extend(
            [
                "fault",
                "recovered",
                "phi_clamped",
                "psi_clamped",
                "hard_stop",
                "flags",
            ]
            .map(String::from),
        );
        // The measured outputs y(k) = C x(k) + noise (faults applied) the
        // controller received: replaying them and `q_ref` through
        // `runtime::Controller` reproduces `tau`.
        for r in 1..=ny {
            names.push(format!("y{r}"));
        }
        if plant {
            for prefix in ["tau_applied", "tau_mis", "plant_sat"] {
                for i in 1..=n {
                    names.push(format!("{prefix}{i}"));
                }
            }
        }
        Columns { names }
    }
    /// Index of a named column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|c| c == name)
    }
}

/// The per-control-step log of a run (row-major, one row per control instant).
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Column layout.
    pub columns: Columns,
    /// Row-major values; missing values (estimates of the PD) are NaN.
    pub values: Vec<f64>,
    /// Number of rows.
    pub rows: usize,
}

impl Trace {
    /// Number of columns.
    pub fn n_cols(&self) -> usize {
        self.columns.names.len()
    }
    /// The values of column `name`, or `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns.index(name)?;
        let nc = self.n_cols();
        Some((0..self.rows).map(|r| self.values[r * nc + j]).collect())
    }
    /// Value of column `name` at row `r`.
    pub fn at(&self, r: usize, name: &str) -> Option<f64> {
        let j = self.columns.index(name)?;
        self.values.get(r * self.n_cols() + j).copied()
    }
    /// Writes the trace as CSV: `# key: value` comment lines with the run's
    /// provenance, a header row, then one row per control instant. Missing
    /// values are empty fields; numbers use Rust's shortest round-trip form.
    pub fn write_csv(&self, w: &mut dyn Write, meta: &RunMeta) -> std::io::Result<()> {
        writeln!(w, "# lpvkit_version: {}", meta.lpvkit_version)?;
        writeln!(w, "# design_hash: {}", meta.design_hash)?;
        writeln!(w, "# seed: {}", meta.seed)?;
        writeln!(w, "# scenario: {}", meta.scenario)?;
        writeln!(w, "# controller: {}", meta.controller)?;
        writeln!(w, "# gains: {}", meta.gains)?;
        writeln!(w, "{}", self.columns.names.join(","))?;
        let nc = self.n_cols();
        let mut line = String::with_capacity(nc * 24);
        for r in 0..self.rows {
            line.clear();
            for j in 0..nc {
                if j > 0 {
                    line.push(',');
                }
                let v = self.values[r * nc + j];
                if v.is_finite() {
                    use std::fmt::Write as _;
                    // `+ 0.0` turns −0 into 0 (same value, no sign noise in the file).
                    write!(line, "{}", v + 0.0).expect("fmt::Write for String never fails");
                }
            }
            writeln!(w, "{line}")?;
        }
        Ok(())
    }
}

/// Provenance written into every output of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMeta {
    /// lpvkit version.
    pub lpvkit_version: String,
    /// SHA-256 of the design file, hex.
    pub design_hash: String,
    /// Noise seed.
    pub seed: u64,
    /// Scenario file or name.
    pub scenario: String,
    /// Controller name.
    pub controller: String,
    /// Where the gains came from (`synthesised`, a file, `reference`...).
    pub gains: String,
}

/// Fills one trace row left to right.
pub(crate) struct RowWriter<'a> {
    row: &'a mut [f64],
    j: usize,
}

impl<'a> RowWriter<'a> {
    /// A writer at column `start` of `row`.
    pub(crate) fn new(row: &'a mut [f64], start: usize) -> RowWriter<'a> {
        RowWriter { row, j: start }
    }
    /// Writes `vals` into the next columns.
    pub(crate) fn put(&mut self, vals: &[f64]) {
        self.row[self.j..self.j + vals.len()].copy_from_slice(vals);
        self.j += vals.len();
    }
    /// Writes `f(v)` for each `v` of `vals` into the next columns.
    pub(crate) fn put_map(&mut self, vals: &[f64], f: impl Fn(f64) -> f64) {
        for (i, v) in vals.iter().enumerate() {
            self.row[self.j + i] = f(*v);
        }
        self.j += vals.len();
    }
    /// Leaves the next `k` columns as they are (NaN: not available).
    pub(crate) fn skip(&mut self, k: usize) {
        self.j += k;
    }
    /// The `sat*` columns of `n` joints, then `fault`, `recovered`,
    /// `phi_clamped`, `psi_clamped`, `hard_stop` and the raw `flags` bits.
    pub(crate) fn put_flags(&mut self, fl: StepFlags, n: usize) {
        let j = self.j;
        for i in 0..n {
            self.row[j + i] = f64::from(u8::from(fl.saturated(i)));
        }
        let j = j + n;
        for (o, f) in [
            StepFlags::FAULT,
            StepFlags::RECOVERED,
            StepFlags::PHI_CLAMPED,
            StepFlags::PSI_CLAMPED,
            StepFlags::HARD_STOP,
        ]
        .iter()
        .enumerate()
        {
            self.row[j + o] = f64::from(u8::from(fl.contains(*f)));
        }
        self.row[j + 5] = fl.bits() as f64;
        self.j = j + 6;
    }
}
