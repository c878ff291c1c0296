//! Fixed-step integration of an autonomous ODE `ẋ = f(x)` by the classical
//! fourth-order Runge–Kutta method, allocation-free: the caller owns the
//! workspace ([`Rk4`]) and the state, and passes the right-hand side as a
//! closure, so the same stepper serves the simulator's plant, the model's
//! exactness report, the nonlinear check and the EKF's prediction.
//!
//! One step of length `h`:
//! `k₁ = f(x)`, `k₂ = f(x + ½h k₁)`, `k₃ = f(x + ½h k₂)`, `k₄ = f(x + h k₃)`,
//! `x ← x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`, each entry evaluated in exactly this
//! order (`x_i + (0.5·h)·k_i`; `x_i + (h/6)·(((k₁ + 2k₂) + 2k₃) + k₄)`), so
//! results are bit-for-bit those of the hand-written loops it replaces. An
//! input held over the step (a zero-order hold) is captured by the closure.

/// The workspace of [`Rk4::step`] for states of one dimension: the four
/// stage derivatives and the stage state.
#[derive(Debug, Clone, PartialEq)]
pub struct Rk4 {
    k: [Vec<f64>; 4],
    xs: Vec<f64>,
}

impl Rk4 {
    /// A workspace for states of dimension `n`.
    pub fn new(n: usize) -> Rk4 {
        let z = || vec![0.0; n];
        Rk4 {
            k: [z(), z(), z(), z()],
            xs: z(),
        }
    }

    /// The state dimension this workspace is for.
    pub fn dim(&self) -> usize {
        self.xs.len()
    }

    /// One RK4 step of length `h` of `ẋ = f(x)`, in place: `f(x, dx)`
    /// writes the derivative at `x` into `dx` (both of length
    /// [`Rk4::dim`]). The first error `f` returns is returned at once, with
    /// `x` unchanged. Does not allocate.
    ///
    /// # Panics
    /// If `x.len()` differs from [`Rk4::dim`] (a programming error; the
    /// message names both lengths and the caller's line).
    #[track_caller]
    pub fn step<E>(
        &mut self,
        x: &mut [f64],
        h: f64,
        mut f: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
    ) -> Result<(), E> {
        assert_eq!(
            x.len(),
            self.xs.len(),
            "Rk4::step: state of length {} for a workspace of dimension {}",
            x.len(),
            self.xs.len()
        );
        let [k1, k2, k3, k4] = &mut self.k;
        let xs = &mut self.xs;
        f(x, k1)?;
        for ((s, xi), ki) in xs.iter_mut().zip(x.iter()).zip(k1.iter()) {
            *s = xi + 0.5 * h * ki;
        }
        f(xs, k2)?;
        for ((s, xi), ki) in xs.iter_mut().zip(x.iter()).zip(k2.iter()) {
            *s = xi + 0.5 * h * ki;
        }
        f(xs, k3)?;
        for ((s, xi), ki) in xs.iter_mut().zip(x.iter()).zip(k3.iter()) {
            *s = xi + h * ki;
        }
        f(xs, k4)?;
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pendulum `q̈ = −sin q` as `x = [q, q̇]`.
    fn pendulum(x: &[f64], dx: &mut [f64]) -> Result<(), ()> {
        dx[0] = x[1];
        dx[1] = -x[0].sin();
        Ok(())
    }

    #[test]
    fn fourth_order_on_a_linear_ode() {
        // ẋ = −x from 1 over t = 1: the global error falls ~16× per halving of h.
        let err = |steps: usize| {
            let mut rk = Rk4::new(1);
            let mut x = [1.0];
            for _ in 0..steps {
                rk.step(&mut x, 1.0 / steps as f64, |x, dx| {
                    dx[0] = -x[0];
                    Ok::<(), ()>(())
                })
                .unwrap();
            }
            (x[0] - (-1.0f64).exp()).abs()
        };
        let (e1, e2) = (err(10), err(20));
        assert!(e1 < 1e-6, "{e1}");
        let order = (e1 / e2).log2();
        assert!((3.8..4.2).contains(&order), "observed order {order}");
    }

    #[test]
    fn same_bits_as_the_written_out_stages() {
        let h = 0.01;
        let mut x = [0.7, -0.2];
        let mut rk = Rk4::new(2);
        let mut y = x;
        for _ in 0..100 {
            rk.step(&mut x, h, pendulum).unwrap();
            // The hand-written loop of the simulator and the EKF.
            let (mut k1, mut k2, mut k3, mut k4, mut s) =
                ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
            pendulum(&y, &mut k1).unwrap();
            for j in 0..2 {
                s[j] = y[j] + 0.5 * h * k1[j];
            }
            pendulum(&s, &mut k2).unwrap();
            for j in 0..2 {
                s[j] = y[j] + 0.5 * h * k2[j];
            }
            pendulum(&s, &mut k3).unwrap();
            for j in 0..2 {
                s[j] = y[j] + h * k3[j];
            }
            pendulum(&s, &mut k4).unwrap();
            for j in 0..2 {
                y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            assert_eq!(x.map(f64::to_bits), y.map(f64::to_bits));
        }
    }

    #[test]
    fn an_error_of_f_stops_the_step_and_keeps_x() {
        let mut rk = Rk4::new(2);
        let mut x = [1.0, 2.0];
        let mut calls = 0;
        let r = rk.step(&mut x, 0.1, |_, dx| {
            calls += 1;
            dx.fill(1.0);
            if calls == 3 {
                Err("stage 3")
            } else {
                Ok(())
            }
        });
        assert_eq!(r, Err("stage 3"));
        assert_eq!(calls, 3);
        assert_eq!(x, [1.0, 2.0]);
    }

    #[test]
    #[should_panic(expected = "state of length 3 for a workspace of dimension 2")]
    fn a_wrong_length_panics_with_both() {
        let mut rk = Rk4::new(2);
        rk.step(&mut [0.0; 3], 0.1, pendulum).unwrap();
    }
}
