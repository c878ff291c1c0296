//! `lpvkit.Controller`: the runtime step of `lpv_runtime` behind a Python
//! class, with the C ABI's flag layout (`lpvkit.FLAG_*`, the same values as
//! `include/lpvkit.h`'s `LPVKIT_FLAG_*`).

use std::path::PathBuf;

use numpy::{AllowTypeChange, PyArray1, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use lpv_runtime::StepFlags;

use crate::{copy_vector, read_vector, Error, InputError};

/// The flag constants: name, bit (the C ABI's layout, docs/deploy.md:
/// [`StepFlags::c_word`]).
const FLAGS: [(&str, u32); 10] = [
    ("FLAG_FAULT", StepFlags::FAULT.bits() as u32),
    ("FLAG_PHI_CLAMPED", StepFlags::PHI_CLAMPED.bits() as u32),
    ("FLAG_PSI_CLAMPED", StepFlags::PSI_CLAMPED.bits() as u32),
    ("FLAG_RECOVERED", StepFlags::RECOVERED.bits() as u32),
    ("FLAG_HARD_STOP", StepFlags::HARD_STOP.bits() as u32),
    ("FLAG_ESTIMATE_CLAMPED", StepFlags::ESTIMATE_CLAMPED.bits() as u32),
    ("FLAG_TIMING", StepFlags::TIMING.bits() as u32),
    ("FLAG_RINGING", StepFlags::RINGING.bits() as u32),
    ("FLAG_SATURATED", StepFlags::C_SATURATED),
    ("FLAG_SATURATED_SHIFT", StepFlags::C_SATURATED_SHIFT),
];

/// A controller loaded from a self-contained `controller.json` (written by
/// `lpvkit synth` / `lpvkit.synthesize`): the paper's complete scheme —
/// RUIO (Eq. 16), disturbance observer (Eq. 13), shifting state feedback
/// with active compensation (Eq. 27) and saturation (Eq. 29) — stepped once
/// per sampling period.
///
/// `Controller(path)` loads the file (no other file is read; a bad file
/// raises `InputError` naming the key). Call `reset(q0)` before the first
/// `step`.
#[pyclass(name = "Controller", module = "lpvkit")]
pub struct Controller {
    inner: lpv_runtime::Controller,
    /// Scratch copies of the inputs (any dtype and stride is accepted).
    y: Vec<f64>,
    q_ref: Vec<f64>,
    tau: Vec<f64>,
    flags: u32,
    ready: bool,
}

impl Controller {
    fn wrap(inner: lpv_runtime::Controller) -> Controller {
        let (n_y, n_ref, n_u) = (inner.n_y(), inner.n_ref(), inner.n_u());
        Controller {
            inner,
            y: vec![0.0; n_y],
            q_ref: vec![0.0; n_ref],
            tau: vec![0.0; n_u],
            flags: 0,
            ready: false,
        }
    }
}

#[pymethods]
impl Controller {
    /// Loads the controller file at `path`.
    #[new]
    fn new(path: PathBuf) -> PyResult<Controller> {
        lpv_runtime::Controller::from_file(&path)
            .map(Controller::wrap)
            .map_err(|e| InputError::new_err(e.to_string()))
    }

    /// A controller from the text of a `controller.json`.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Controller> {
        lpv_runtime::Controller::from_json_str(text)
            .map(Controller::wrap)
            .map_err(|e| InputError::new_err(e.to_string()))
    }

    /// `(n_y, n_ref, n_u)`: measured outputs (entries of `y`), regulated
    /// outputs (entries of `q_ref`), joint torques (entries of `q0` and of
    /// the returned `tau`).
    #[getter]
    fn dims(&self) -> (usize, usize, usize) {
        (self.y.len(), self.q_ref.len(), self.tau.len())
    }

    /// The `FLAG_*` bits of the last step (0 before the first).
    #[getter]
    fn flags(&self) -> u32 {
        self.flags
    }

    /// Re-initialises the estimator at the joint angles `q0` (`n_u` entries,
    /// rad): estimates at `q0`, zero velocity and disturbance.
    fn reset(&mut self, q0: PyArrayLike1<'_, f64, AllowTypeChange>) -> PyResult<()> {
        let mut q = vec![0.0; self.tau.len()];
        read_vector("q0", &q0, &mut q, "one per joint")?;
        self.inner
            .reset(&q)
            .map_err(|e| PyValueError::new_err(format!("reset: {e}")))?;
        self.ready = true;
        self.flags = 0;
        Ok(())
    }

    /// One control step for the measurement `y` (`n_y`, the design's
    /// outputs `C x` with `x = [q̇, q]`, rad/s and rad) and the reference
    /// `q_ref` (`n_ref`, rad). Returns the torque to apply over the coming
    /// period (`n_u`, N·m) as a new float64 array, or writes it into `out`
    /// (a float64 array of `n_u`) and returns `out`. A NaN or implausible
    /// measurement is not an error: the step holds its estimate and sets
    /// `FLAG_FAULT` in `flags`. Raises `Error` before the first `reset`.
    /// With `t` (keyword only: the measurement's timestamp, s, on a
    /// monotonic clock) the step is the same and sets `FLAG_TIMING` when the
    /// period since the last timed step is off Ts by more than the file's
    /// `timing_tolerance`, or `t` is not finite or not after the last one
    /// (the first timed step after `reset` is not checked).
    #[pyo3(signature = (y, q_ref, out=None, *, t=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        y: PyArrayLike1<'py, f64, AllowTypeChange>,
        q_ref: PyArrayLike1<'py, f64, AllowTypeChange>,
        out: Option<Bound<'py, PyArray1<f64>>>,
        t: Option<f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if !self.ready {
            return Err(Error::new_err(
                "Controller.step: call reset(q0) before the first step",
            ));
        }
        // Length only: non-finite values go to the runtime, which flags them.
        copy_vector("y", &y, &mut self.y, None)?;
        copy_vector("q_ref", &q_ref, &mut self.q_ref, None)?;
        let f = match t {
            None => self.inner.step(&self.y, &self.q_ref, &mut self.tau),
            Some(t) => self.inner.step_at(t, &self.y, &self.q_ref, &mut self.tau),
        }
        .map_err(|e| Error::new_err(e.to_string()))?;
        self.flags = f.c_word(self.tau.len());
        match out {
            None => Ok(PyArray1::from_slice(py, &self.tau)),
            Some(out) => {
                {
                    let mut w = out.try_readwrite()?;
                    let mut v = w.as_array_mut();
                    if v.len() != self.tau.len() {
                        return Err(PyValueError::new_err(format!(
                            "out has {} entries, expected {} (n_u)",
                            v.len(),
                            self.tau.len()
                        )));
                    }
                    for (d, s) in v.iter_mut().zip(&self.tau) {
                        *d = *s;
                    }
                }
                Ok(out)
            }
        }
    }

    fn __repr__(&self) -> String {
        let (n_y, n_ref, n_u) = self.dims();
        format!("lpvkit.Controller(n_y={n_y}, n_ref={n_ref}, n_u={n_u})")
    }
}

/// Adds the class and the flag constants to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    for (name, bit) in FLAGS {
        m.add(name, bit)?;
    }
    Ok(())
}
