//! `lpvkit lmi-demo`: a small textbook LMI problem, solved and verified.
//!
//! LQR by LMI in the paper's form (Eqs. (32a), (32b)) with one vertex, plus
//! the disc pole-placement constraint (33), for the ZOH-discretised double
//! integrator `ẍ = u`. Prints the problem inspection, the solution (γ and
//! the gain `K = W Y⁻¹`, `u = −K x`), the verification of every constraint
//! with lmi-core's own eigen-decomposition, and the closed-loop poles
//! against the disc. Exit code 3 if the LMIs are infeasible, 4 if no
//! certified solution results (verification fails, a pole leaves the disc,
//! or the solver stops without a solution or certificate).

use crate::error::CliError;
use lmi_core::{
    eye, linalg, sym_block, Category, DMatrix, Problem, Region, SolveResult, SolverSettings,
    VerifyTolerances, STAR,
};
use std::path::PathBuf;

/// Options of `lpvkit lmi-demo`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Example:\n  lpvkit lmi-demo --ts 0.1 --center 0.8 --radius 0.1 --sdpa demo.dat-s"
)]
pub struct Args {
    /// Sampling time of the ZOH discretisation, in seconds.
    #[arg(long, default_value_t = 0.1)]
    pub ts: f64,
    /// Centre σ of the pole-placement disc (on the real axis).
    #[arg(long, default_value_t = 0.8)]
    pub center: f64,
    /// Radius ρ of the pole-placement disc.
    #[arg(long, default_value_t = 0.1)]
    pub radius: f64,
    /// Strictness margin ε of the LMIs (F ≺ 0 imposed as F ≼ −εI).
    #[arg(long, default_value_t = 1e-6)]
    pub margin: f64,
    /// Also write the SDP in SDPA sparse format (.dat-s) to this file.
    #[arg(long, value_name = "FILE")]
    pub sdpa: Option<PathBuf>,
}

fn fmt_mat(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            let r: Vec<String> = (0..m.ncols())
                .map(|j| format!("{:.6}", m[(i, j)]))
                .collect();
            r.join(", ")
        })
        .collect();
    format!("[{}]", rows.join("; "))
}

/// Writes to stdout (a closed pipe is not an error of the demo; any other
/// write error, e.g. a full disk, is exit code 1).
fn emit(text: &str) -> Result<(), CliError> {
    let mut o = std::io::stdout().lock();
    match std::io::Write::write_all(&mut o, text.as_bytes())
        .and_then(|()| std::io::Write::flush(&mut o))
    {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => {
            Err(CliError::other(format!("cannot write to stdout: {e}")))
        }
        _ => Ok(()),
    }
}

fn lmi_err(e: lmi_core::Error) -> CliError {
    CliError::other(format!("lmi-demo: building the LMI problem failed: {e}"))
}

/// Runs the demo; prints to stdout.
pub fn run(args: &Args) -> Result<(), CliError> {
    if !(args.ts.is_finite() && args.ts > 0.0) {
        return Err(CliError::input(format!(
            "--ts {} must be a positive number of seconds",
            args.ts
        )));
    }
    let disc = Region::Disc {
        center: args.center,
        radius: args.radius,
    };
    disc.lm()
        .map_err(|e| CliError::input(format!("--center/--radius: {e}")))?;

    let ts = args.ts;
    let a = DMatrix::from_row_slice(2, 2, &[1.0, ts, 0.0, 1.0]);
    let b = DMatrix::from_row_slice(2, 1, &[0.5 * ts * ts, ts]);
    let h = DMatrix::<f64>::identity(2, 2); // Q = HᵀH = I
    let r_inv = DMatrix::from_element(1, 1, 1.0); // R = 1

    let mut p = Problem::new();
    p.set_margin(args.margin)
        .map_err(|e| CliError::input(format!("--margin: {e}")))?;
    let y = p.sym("Y", 2);
    let w = p.full("W", 1, 2);
    let g = p.scalar("gamma");
    let f = &y * a.transpose() - w.t() * b.transpose(); // Y Aᵀ − Wᵀ Bᵀ
    let lmi = sym_block![
        [-&y, &f, &y * h.transpose(), w.t()],
        [STAR, -&y, 0, 0],
        [STAR, 0, eye(-1.0), 0],
        [STAR, 0, 0, -&r_inv],
    ]
    .map_err(lmi_err)?;
    p.add(lmi.negdef(), "(32a) LQR", Category::MainLmi)
        .map_err(lmi_err)?;
    let bound = sym_block![[g.times_identity(2), eye(1.0)], [STAR, &y]].map_err(lmi_err)?;
    p.add(bound.posdef(), "(32b) gamma bound", Category::Definition)
        .map_err(lmi_err)?;
    p.add(y.clone().posdef(), "Y > 0", Category::Definition)
        .map_err(lmi_err)?;
    p.add_region(&disc, &y, &f.t(), "(33) disc", Category::PolePlacement)
        .map_err(lmi_err)?;
    p.minimize(&g).map_err(lmi_err)?;

    let mut out = String::new();
    wln!(
        out,
        "lmi-demo: LQR by LMI (Eqs. 32a, 32b, 33) for the double integrator, ZOH at Ts = {ts} s\n  \
         A = {}, B = {}, Q = I, R = 1, margin {:e}\n  disc: centre {}, radius {}\n",
        fmt_mat(&a),
        fmt_mat(&b),
        args.margin,
        args.center,
        args.radius
    );
    wln!(out, "problem:\n{}", p.inspect());

    if let Some(path) = &args.sdpa {
        let file = std::fs::File::create(path).map_err(|e| CliError::cannot_create(path, e))?;
        let mut wr = std::io::BufWriter::new(file);
        p.write_sdpa(&mut wr)
            .map_err(|e| CliError::other(format!("{}: {e}", path.display())))?;
        std::io::Write::flush(&mut wr)
            .map_err(|e| CliError::other(format!("{}: {e}", path.display())))?;
        wln!(out, "SDPA export written to {}\n", path.display());
    }

    let res = p.solve(&SolverSettings::default()).map_err(lmi_err)?;
    let s = res.stats();
    wln!(
        out,
        "solver: {res}; primal residual {:.2e}, dual residual {:.2e}; lowering {:.3} ms, Clarabel {:.2} ms\n",
        s.primal_residual,
        s.dual_residual,
        s.model_time * 1e3,
        (s.setup_time + s.solve_time) * 1e3
    );
    let sol = match res {
        SolveResult::Solved(sol) => sol,
        SolveResult::PrimalInfeasible(_) => {
            emit(&out).ok(); // the error below is the one to report
            return Err(CliError::infeasible(format!(
                "lmi-demo: the LMIs are infeasible (no gain puts the poles in the disc of centre {} and radius {})",
                args.center, args.radius
            )));
        }
        other => {
            emit(&out).ok(); // the error below is the one to report
            return Err(CliError::not_certified(format!(
                "lmi-demo: no certified solution: {other}"
            )));
        }
    };
    let value = |e| sol.value(e).map_err(lmi_err);
    let yv = value(&y)?;
    let wv = value(&w)?;
    let gamma = sol.scalar(&g).map_err(lmi_err)?;
    let y_inv = yv
        .clone()
        .try_inverse()
        .ok_or_else(|| CliError::not_certified("lmi-demo: the solution's Y is singular"))?;
    let k = &wv * &y_inv;
    wln!(
        out,
        "solution: gamma = {gamma:.6}, K = W Y^-1 = {} (u = -K x)\n",
        fmt_mat(&k)
    );

    let rep = p
        .verify(&sol, &VerifyTolerances::default())
        .map_err(lmi_err)?;
    wln!(out, "verification (own eigen-decomposition):\n{rep}\n");

    let acl = &a - &b * &k;
    let poles = linalg::eigenvalues(&acl).map_err(lmi_err)?;
    wln!(
        out,
        "closed-loop poles of A - B K against the disc |z - {}| < {}:",
        args.center,
        args.radius
    );
    let mut all_in = true;
    for (re, im) in &poles {
        let d = (re - args.center).hypot(*im);
        let inside = d < args.radius;
        all_in &= inside;
        wln!(
            out,
            "  {re:+.6} {:+.6}i   |z - c| = {d:.6}   {}",
            im,
            if inside { "inside" } else { "OUTSIDE" }
        );
    }
    emit(&out)?;
    if !rep.passed() {
        let worst: Vec<String> = rep.failures().map(|c| c.label.clone()).collect();
        return Err(CliError::not_certified(format!(
            "lmi-demo: verification failed for {}",
            worst.join(", ")
        )));
    }
    if !all_in {
        return Err(CliError::not_certified(
            "lmi-demo: a closed-loop pole lies outside the disc",
        ));
    }
    emit("certified: every constraint verified, every closed-loop pole inside the disc\n")
}
