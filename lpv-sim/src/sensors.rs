//! The sensors: at every control instant each state gets its own Gaussian
//! noise (σ_v on velocities, σ_p on positions; the design's `[observer]`
//! values, or the scenario's `[noise]`), drawn from a ChaCha8 generator
//! seeded with the run's seed (Box–Muller, so the stream does not depend on
//! a distribution crate's algorithm): same seed, bit-identical run. The
//! observers see only `y = C x_meas` (with the run's faults applied); the
//! servo PD sees its own joint's noisy position and velocity.

use crate::options::MeasurementFault;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Standard-normal samples from a seeded ChaCha8 stream (Box–Muller).
#[derive(Debug, Clone)]
struct Noise {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Noise {
    fn new(seed: u64) -> Noise {
        Noise {
            rng: ChaCha8Rng::seed_from_u64(seed),
            spare: None,
        }
    }
    fn uniform(&mut self) -> f64 {
        (self.rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// The run's sensors: the noise stream, its standard deviations, the output
/// matrix `C` and the last reading.
#[derive(Debug, Clone)]
pub(crate) struct Sensors {
    noise: Noise,
    /// Position noise σ_p, rad.
    sigma_p: f64,
    /// Velocity noise σ_v, rad/s.
    sigma_v: f64,
    /// `C`, row-major `ny × 2n`.
    pub(crate) c: Vec<f64>,
    /// The noisy state `[q̇; q]` of the last reading.
    pub(crate) x_meas: Vec<f64>,
    /// The outputs `y = C x_meas` of the last reading, faults applied.
    pub(crate) y: Vec<f64>,
}

impl Sensors {
    /// Sensors of a robot with `n` joints and `ny` outputs, seeded with
    /// `seed` (`c`: `ny × 2n`, row-major).
    pub(crate) fn new(seed: u64, sigma: (f64, f64), c: Vec<f64>, n: usize, ny: usize) -> Sensors {
        let (sigma_p, sigma_v) = sigma;
        let nx = 2 * n;
        Sensors {
            noise: Noise::new(seed),
            sigma_p,
            sigma_v,
            c,
            x_meas: vec![0.0; nx],
            y: vec![0.0; ny],
        }
    }

    /// One reading at `t` of the true state `q`, `q̇`: `x_meas = [q̇ + σ_v e;
    /// q + σ_p e]` (velocities first, one normal draw per entry in that
    /// order), then `y = C x_meas`, then the faults active at `t` replace
    /// their outputs.
    pub(crate) fn read(&mut self, q: &[f64], qd: &[f64], faults: &[MeasurementFault], t: f64) {
        let n = q.len();
        let (nx, ny) = (2 * n, self.y.len());
        for i in 0..n {
            self.x_meas[i] = qd[i] + self.sigma_v * self.noise.normal();
        }
        for i in 0..n {
            self.x_meas[n + i] = q[i] + self.sigma_p * self.noise.normal();
        }
        for r in 0..ny {
            let mut s = 0.0;
            for j in 0..nx {
                s += self.c[r * nx + j] * self.x_meas[j];
            }
            self.y[r] = s;
        }
        for f in faults {
            if t >= f.start && t < f.end && f.output < ny {
                self.y[f.output] = f.value;
            }
        }
    }
}
