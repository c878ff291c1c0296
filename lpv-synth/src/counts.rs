//! Constraint counts per category for each problem and formulation, beside
//! the paper's Tables 5 (controller) and 6 (RUIO) — `lpvkit inspect`.
//!
//! Our counts follow one rule each: a pairwise (standard) form has one LMI per
//! ordered vertex pair `(j₁, j₂)`, `h²` of them; a Polya form one per
//! multi-index of `I⁺(r, h)`, `C(h + r − 1, r)`; multiplied by the number of
//! regions for the shifting controller. The bound (19c) is one LMI per
//! Lyapunov matrix (four `X_n` for the RUIO, one `Y` for the controller) and
//! implies `X_n ≻ 0`, `Y ≻ 0`, so those are not added again. The paper's
//! Def. column (3 for the controller, 5 for the Polya RUIO) and some of its
//! LMI counts (68 = not a multiple of the 20 multi-indices; 57 vs the 56
//! multi-indices of r = 5) follow no rule we could reconstruct; the README
//! explains the differences.

use super::common::{Performance, Relaxation};
use super::controller::{build_controller, ControllerSpec, CostBound};
use super::error::SynthError;
use super::ruio::{build_ruio, Decoupling, RuioSpec};
use super::DesignProblems;
use serde::Serialize;

/// Counts per category (the columns of Tables 5 and 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Counts {
    /// "Def.": definitions and bounds on γ.
    pub definition: usize,
    /// "Pole plac.": LMI regions.
    pub pole_placement: usize,
    /// "Main LMI".
    pub main_lmi: usize,
    /// "Equal.": equality constraints.
    pub equality: usize,
    /// Total.
    pub total: usize,
}

impl Counts {
    /// From four columns.
    pub fn new(
        definition: usize,
        pole_placement: usize,
        main_lmi: usize,
        equality: usize,
    ) -> Counts {
        Counts {
            definition,
            pole_placement,
            main_lmi,
            equality,
            total: definition + pole_placement + main_lmi + equality,
        }
    }
    fn of(c: &lmi_core::CategoryCounts) -> Counts {
        Counts::new(c.definition, c.pole_placement, c.main_lmi, c.equality)
    }
}

/// One row: a problem in one formulation, our counts and the paper's.
#[derive(Debug, Clone, Serialize)]
pub struct CountRow {
    /// `controller` (Table 5) or `ruio` (Table 6).
    pub problem: String,
    /// The paper's row label, e.g. `Polya's (r=3), LQR & Shifting`.
    pub row: String,
    /// Our formulation label.
    pub formulation: String,
    /// Our counts.
    pub ours: Counts,
    /// The paper's counts for this row (for its own r), if it prints one.
    pub paper: Option<Counts>,
    /// The Polya degree of the paper's row (if any), to flag a `--polya-r` override.
    pub paper_r: Option<usize>,
    /// Scalar unknowns of the SDP.
    pub n_scalars: usize,
    /// PSD cones as (dimension, count).
    pub psd_cones: Vec<(usize, usize)>,
    /// Equality rows.
    pub zero_rows: usize,
    /// Rows of the conic constraint matrix.
    pub rows: usize,
}

/// The row `row` of `problem` (`controller` or `ruio`): the counts of `lmi`,
/// built in `formulation`, beside the paper's counts `paper` for its Polya
/// degree `paper_r`.
fn row_of(
    problem: &str,
    row: &str,
    formulation: &str,
    lmi: &lmi_core::Problem,
    paper: Option<Counts>,
    paper_r: Option<usize>,
) -> CountRow {
    let inspection = lmi.inspect();
    CountRow {
        problem: problem.into(),
        row: row.into(),
        formulation: formulation.into(),
        ours: Counts::of(&inspection.counts),
        paper,
        paper_r,
        n_scalars: inspection.n_scalars,
        psd_cones: inspection.psd_histogram(),
        zero_rows: inspection.zero_rows(),
        rows: inspection.n_rows,
    }
}

/// The rows of Tables 5 and 6 for a design, built (not solved) with our
/// formulation. `polya_r` overrides the Polya degree of the Polya rows
/// (default: the paper's, 3 for the controller and 5 for the RUIO).
pub fn table_rows(
    dp: &DesignProblems,
    polya_r: Option<usize>,
) -> Result<Vec<CountRow>, SynthError> {
    let mut out = vec![];
    let rc = polya_r.unwrap_or(3);
    let ro = polya_r.unwrap_or(5);
    let single_region = vec![dp.controller_regions_full()];
    let ctl =
        |relaxation, performance, regions: Vec<Option<lpv_runtime::gains::Disc>>| ControllerSpec {
            name: "controller".into(),
            relaxation,
            performance,
            regions,
            bound: CostBound::LambdaMax,
            ..dp.controller.clone()
        };
    let cases = [
        (
            "Standard, Stability",
            ctl(
                Relaxation::Pairwise,
                Performance::Stability,
                single_region.clone(),
            ),
            Some(Counts::new(3, 16, 16, 0)),
            None,
        ),
        (
            "Polya's (r=3), LQR & No Shifting",
            ctl(
                Relaxation::Polya(rc),
                Performance::Optimal,
                single_region.clone(),
            ),
            Some(Counts::new(3, 20, 20, 0)),
            Some(3),
        ),
        (
            "Polya's (r=3), LQR & Shifting",
            ctl(
                Relaxation::Polya(rc),
                Performance::Optimal,
                dp.controller.regions.clone(),
            ),
            Some(Counts::new(3, 68, 68, 0)),
            Some(3),
        ),
    ];
    for (row, spec, paper, pr) in cases {
        let cp = build_controller(&dp.plant, &spec)?;
        out.push(row_of(
            "controller",
            row,
            &cp.formulation,
            &cp.problem,
            paper,
            pr,
        ));
    }
    // The paper's form, with the decoupling (19b) as equality constraints
    // (the solver's default eliminates them exactly; see `design_rows`).
    let obs = |relaxation, performance| RuioSpec {
        relaxation,
        performance,
        decoupling: Decoupling::Equality,
        ..dp.ruio.clone()
    };
    let cases = [
        (
            "Standard, Stability",
            obs(Relaxation::Pairwise, Performance::Stability),
            Some(Counts::new(4, 4, 16, 4)),
            None,
        ),
        (
            "Polya's (r=5), LQR",
            obs(Relaxation::Polya(ro), Performance::Optimal),
            Some(Counts::new(5, 4, 57, 4)),
            Some(5),
        ),
    ];
    for (row, spec, paper, pr) in cases {
        let rp = build_ruio(&dp.plant, &spec)?;
        out.push(row_of("ruio", row, &rp.formulation, &rp.problem, paper, pr));
    }
    Ok(out)
}

/// The problems the design itself asks for (its own r and regions), counted.
pub fn design_rows(dp: &DesignProblems) -> Result<Vec<CountRow>, SynthError> {
    let mut out = vec![];
    let cp = build_controller(&dp.plant, &dp.controller)?;
    out.push(row_of(
        "controller",
        "this design: shifting",
        &cp.formulation,
        &cp.problem,
        None,
        None,
    ));
    for s in &dp.statics {
        let cp = build_controller(&dp.plant, s)?;
        out.push(row_of(
            "controller",
            &format!("this design: {}", s.name),
            &cp.formulation,
            &cp.problem,
            None,
            None,
        ));
    }
    let rp = build_ruio(&dp.plant, &dp.ruio)?;
    out.push(row_of(
        "ruio",
        "this design: observer",
        &rp.formulation,
        &rp.problem,
        None,
        None,
    ));
    Ok(out)
}

/// The rows as a plain-text table (ours beside the paper's).
pub fn format_table(rows: &[CountRow]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    writeln!(
        s,
        "{:<10} {:<34} {:>16} {:>16}  {:>7} {:>6}  formulation",
        "problem", "row", "ours D/P/L/E=T", "paper D/P/L/E=T", "scalars", "rows"
    )
    .expect("fmt::Write for String never fails");
    let fmt = |c: &Counts| {
        format!(
            "{}/{}/{}/{}={}",
            c.definition, c.pole_placement, c.main_lmi, c.equality, c.total
        )
    };
    for r in rows {
        let paper = r.paper.as_ref().map_or("-".to_string(), fmt);
        let differs = r.paper.is_some_and(|p| p != r.ours);
        writeln!(
            s,
            "{:<10} {:<34} {:>16} {:>16}{} {:>7} {:>6}  {}",
            r.problem,
            r.row,
            fmt(&r.ours),
            paper,
            if differs { "*" } else { " " },
            r.n_scalars,
            r.rows,
            r.formulation
        )
        .expect("fmt::Write for String never fails");
    }
    write!(
        s,
        "D/P/L/E = definitions (bounds on γ) / pole placement / main LMIs / equalities (Tables 5, 6).\n\
         * our count differs from the paper's; see docs/paper-readings.md, Tables 5 and 6."
    ).expect("fmt::Write for String never fails");
    s
}
