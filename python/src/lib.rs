//! The `lpvkit` Python module (`lpvkit._lpvkit`, re-exported by
//! `python/lpvkit/__init__.py`): the runtime controller loaded from a
//! `controller.json` (`controller::Controller`), the URDF dynamics of
//! `robot-urdf` (`dynamics`), and the CLI's synthesis and simulation
//! (`synthesize`, `simulate`).
//!
//! Errors raise `lpvkit.Error` (or a subclass: `InputError` for a bad file
//! or value, `InfeasibleError`, `NotCertifiedError`, as the CLI's exit codes
//! 2, 3, 4) carrying the Rust message; a wrong array length or a
//! non-finite value in an argument raises `ValueError` naming the argument.

use std::ffi::OsString;
use std::path::PathBuf;

use clap::Parser;
use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

mod controller;

pyo3::create_exception!(
    lpvkit,
    Error,
    PyException,
    "An error reported by lpvkit's Rust code; the message is the Rust one."
);
pyo3::create_exception!(
    lpvkit,
    InputError,
    Error,
    "A bad input file, key or value (the CLI's exit code 2)."
);
pyo3::create_exception!(
    lpvkit,
    InfeasibleError,
    Error,
    "An LMI problem of the design is infeasible (the CLI's exit code 3)."
);
pyo3::create_exception!(
    lpvkit,
    NotCertifiedError,
    Error,
    "Solved, but the a-posteriori verification failed (the CLI's exit code 4)."
);

/// The Python exception of a CLI error, with its message.
fn cli_error(e: lpvkit::error::CliError) -> PyErr {
    use lpvkit::error::ErrorKind;
    match e.kind {
        ErrorKind::Input => InputError::new_err(e.message),
        ErrorKind::Infeasible => InfeasibleError::new_err(e.message),
        ErrorKind::NotCertified => NotCertifiedError::new_err(e.message),
        ErrorKind::Other => Error::new_err(e.message),
    }
}

/// Copies a 1-D array argument into `out`, checking its length only; the
/// `ValueError` names the argument and, if given, what the length counts
/// (`what`).
pub(crate) fn copy_vector(
    name: &str,
    v: &PyArrayLike1<'_, f64, AllowTypeChange>,
    out: &mut [f64],
    what: Option<&str>,
) -> PyResult<()> {
    let a = v.as_array();
    if a.len() != out.len() {
        let what = what.map_or(String::new(), |w| format!(" ({w})"));
        return Err(PyValueError::new_err(format!(
            "{name} has {} entries, expected {}{what}",
            a.len(),
            out.len()
        )));
    }
    for (d, s) in out.iter_mut().zip(a.iter()) {
        *d = *s;
    }
    Ok(())
}

/// [`copy_vector`], and every entry must be finite; the `ValueError` names
/// the argument and the first entry that is not.
pub(crate) fn read_vector(
    name: &str,
    v: &PyArrayLike1<'_, f64, AllowTypeChange>,
    out: &mut [f64],
    what: &str,
) -> PyResult<()> {
    copy_vector(name, v, out, Some(what))?;
    match out.iter().enumerate().find(|(_, s)| !s.is_finite()) {
        Some((i, s)) => Err(PyValueError::new_err(format!(
            "{name}[{i}] = {s} is not a finite number"
        ))),
        None => Ok(()),
    }
}

/// A row-major `(rows, cols)` numpy array of a nalgebra matrix.
fn matrix<'py>(
    py: Python<'py>,
    m: &robot_urdf::nalgebra::DMatrix<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    Ok(PyArray1::from_vec(py, v).reshape([r, c])?.into_any())
}

/// The terms of Eq. (1) of the URDF chain `base → tip` at one state.
///
/// `urdf` is the path of a plain URDF file; `q` (rad), `qd` (rad/s) and
/// `qdd` (rad/s², zeros if None) have one entry per joint of the chain
/// (`base`: the URDF's root link if None; `tip`: the end of the chain if it
/// is unique). Returns a dict of numpy arrays, SI units (N·m, kg·m²):
/// `tau = M(q) qdd + n(q, qd)` by RNEA (the inverse dynamics), `M` the joint
/// space inertia matrix by CRBA, `G` the gravity torques, `nle = n(q, qd)`
/// (Coriolis, centrifugal and gravity torques), and `coriolis_matrix` the
/// Christoffel-symbol matrix `C(q, qd)` with `C(q, qd) qd = nle − G`.
/// Gravity is `(0, 0, −9.81)` m/s² in the base frame.
#[pyfunction]
#[pyo3(signature = (urdf, q, qd, qdd=None, base=None, tip=None))]
fn dynamics<'py>(
    py: Python<'py>,
    urdf: PathBuf,
    q: PyArrayLike1<'py, f64, AllowTypeChange>,
    qd: PyArrayLike1<'py, f64, AllowTypeChange>,
    qdd: Option<PyArrayLike1<'py, f64, AllowTypeChange>>,
    base: Option<&str>,
    tip: Option<&str>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = robot_urdf::Model::from_urdf_file(&urdf, base, tip)
        .map_err(|e| InputError::new_err(e.to_string()))?;
    let n = model.nv();
    let what = format!(
        "one per joint of the chain: {}",
        model.joint_names().join(", ")
    );
    let (mut qv, mut qdv, mut qddv) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    read_vector("q", &q, &mut qv, &what)?;
    read_vector("qd", &qd, &mut qdv, &what)?;
    if let Some(qdd) = &qdd {
        read_vector("qdd", qdd, &mut qddv, &what)?;
    }
    let mut data = robot_urdf::Data::new(&model);
    let err = |e: robot_urdf::Error| Error::new_err(e.to_string());
    let out = PyDict::new(py);
    let tau = robot_urdf::rnea(&model, &mut data, &qv, &qdv, &qddv).map_err(err)?;
    out.set_item("tau", PyArray1::from_slice(py, tau.as_slice()))?;
    let m = robot_urdf::crba(&model, &mut data, &qv).map_err(err)?;
    out.set_item("M", matrix(py, m)?)?;
    let g = robot_urdf::gravity(&model, &mut data, &qv).map_err(err)?;
    out.set_item("G", PyArray1::from_slice(py, g.as_slice()))?;
    let nle = robot_urdf::nonlinear_effects(&model, &mut data, &qv, &qdv).map_err(err)?;
    out.set_item("nle", PyArray1::from_slice(py, nle.as_slice()))?;
    let cm = robot_urdf::coriolis_matrix(&model, &mut data, &qv, &qdv).map_err(err)?;
    out.set_item("coriolis_matrix", matrix(py, cm)?)?;
    Ok(out)
}

/// `lpvkit synth` as parsed by the CLI (its defaults and checks).
#[derive(Parser)]
#[command(name = "synthesize")]
struct SynthCommand {
    #[command(flatten)]
    args: lpvkit::cmd::synth::Args,
}

/// `lpvkit simulate` as parsed by the CLI.
#[derive(Parser)]
#[command(name = "simulate")]
struct SimulateCommand {
    #[command(flatten)]
    args: lpvkit::cmd::simulate::Args,
}

/// Parses a subcommand's flags as the CLI does; a refused flag value (e.g.
/// an unknown controller name) is an `InputError` with clap's message.
fn parse<C: Parser>(argv: Vec<OsString>) -> PyResult<C> {
    C::try_parse_from(argv).map_err(|e| InputError::new_err(e.render().to_string()))
}

/// Runs the subcommand `C` parsed from `argv` with `run`, without the GIL;
/// returns the files of `names` that then exist in `dir`, keyed by `key`.
fn run_command<'py, C: Parser + Send>(
    py: Python<'py>,
    argv: Vec<OsString>,
    run: impl FnOnce(C) -> Result<(), lpvkit::error::CliError> + Send,
    dir: &std::path::Path,
    names: &[(&str, &str)],
) -> PyResult<Bound<'py, PyDict>> {
    let cmd: C = parse(argv)?;
    py.detach(|| run(cmd)).map_err(cli_error)?;
    let out = PyDict::new(py);
    for (key, name) in names {
        let p = dir.join(name);
        if p.is_file() {
            out.set_item(*key, p)?;
        }
    }
    Ok(out)
}

/// Synthesises and certifies the gains of a design file, as
/// `lpvkit synth --design DESIGN --out OUT_DIR --quiet`: the optimal RUIO,
/// the shifting controller and the static controllers, each LMI verified at
/// the solution. Writes `gains.json`, `gains.yaml` (ROS 2) and the
/// self-contained `controller.json` into `out_dir` (created if missing) and
/// returns their paths: a dict with keys `gains`, `gains_yaml`,
/// `controller`. Raises `InputError`, `InfeasibleError` or
/// `NotCertifiedError` as the CLI exits 2, 3 or 4. Releases the GIL.
#[pyfunction]
fn synthesize<'py>(
    py: Python<'py>,
    design: PathBuf,
    out_dir: PathBuf,
) -> PyResult<Bound<'py, PyDict>> {
    let argv: Vec<OsString> = vec![
        "synthesize".into(),
        "--design".into(),
        design.into(),
        "--out".into(),
        out_dir.clone().into(),
        "--quiet".into(),
    ];
    run_command(
        py,
        argv,
        |c: SynthCommand| lpvkit::cmd::synth::run(c.args),
        &out_dir,
        &[
            ("gains", "gains.json"),
            ("gains_yaml", "gains.yaml"),
            ("controller", "controller.json"),
        ],
    )
}

/// One closed-loop run of a scenario on the nonlinear URDF plant, as
/// `lpvkit simulate --design DESIGN --scenario SCENARIO --controller
/// CONTROLLER --seed SEED --out OUT_DIR [--gains GAINS] [--duration
/// DURATION]`. `controller` is one of `complete`, `ekf`, `pd`, `pd-ac`,
/// `fast`, `slow`, `pd-g`, `computed-torque`; `gains` a `gains.json` from
/// `synthesize` (if None the design is synthesised first); `duration` (s)
/// overrides the scenario's. Writes `trace.csv` and `metrics.json` into
/// `out_dir` and returns their paths (keys `trace`, `metrics`). Releases the
/// GIL.
#[pyfunction]
#[pyo3(signature = (design, scenario, controller, seed, out_dir, *, gains=None, duration=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    design: PathBuf,
    scenario: PathBuf,
    controller: &str,
    seed: u64,
    out_dir: PathBuf,
    gains: Option<PathBuf>,
    duration: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut argv: Vec<OsString> = vec![
        "simulate".into(),
        "--design".into(),
        design.into(),
        "--scenario".into(),
        scenario.into(),
        "--controller".into(),
        controller.into(),
        "--seed".into(),
        seed.to_string().into(),
        "--out".into(),
        out_dir.clone().into(),
    ];
    if let Some(g) = gains {
        argv.extend(["--gains".into(), g.into()]);
    }
    if let Some(d) = duration {
        argv.extend(["--duration".into(), d.to_string().into()]);
    }
    run_command(
        py,
        argv,
        |c: SimulateCommand| lpvkit::cmd::simulate::run(c.args),
        &out_dir,
        &[("trace", "trace.csv"), ("metrics", "metrics.json")],
    )
}

/// The extension module `lpvkit._lpvkit`.
#[pymodule]
fn _lpvkit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // The CLI's summaries go to the process's stdout; a library call keeps quiet.
    lpvkit::cmd::set_quiet_stdout(true);
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("Error", py.get_type::<Error>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("InfeasibleError", py.get_type::<InfeasibleError>())?;
    m.add("NotCertifiedError", py.get_type::<NotCertifiedError>())?;
    m.add_function(wrap_pyfunction!(dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    controller::register(m)?;
    Ok(())
}
