//! The exactness report: the polytopic model against the nonlinear dynamics
//! (continuous, and one RK4 step over Ts), and the entries that are not
//! multi-affine in Φ.

use super::*;

impl LpvModel {
    /// The exactness report at `samples` random states (seeded); for an
    /// inertia-normalised model, the report of its double integrators
    /// against the URDF dynamics under the runtime's torque map.
    pub fn exactness_report(&self, samples: usize, seed: u64) -> Result<ExactnessReport> {
        if self.input == InputScheme::InertiaNormalised {
            return self.exactness_normalised(samples, seed);
        }
        let n = self.n_joints;
        let nx = 2 * n;
        let mut rng = SplitMix(seed);
        let mut sched = self.scheduler.clone();
        let mut eval = ModelEval::new(sched.model_eval().model());
        let np = self.params.len();
        let mut phi = vec![0.0; np];
        let mut mu = vec![0.0; self.polytope.n_vertices()];
        let mut slots = Vec::new();
        let mut rep = ExactnessReport::empty(samples, seed, nx);
        let mut qdd = vec![0.0; n];
        let mut g = vec![0.0; n];
        for _ in 0..samples {
            let x: Vec<f64> = (0..nx)
                .map(|i| rng.uniform(self.state_min[i], self.state_max[i]))
                .collect();
            let u: Vec<f64> = self.tau_max.iter().map(|t| rng.uniform(-t, *t)).collect();
            let (qd, q) = x.split_at(n);
            // True continuous dynamics.
            eval.forward_dynamics(q, qd, &u, &mut qdd)?;
            let mut f_true = DVector::zeros(nx);
            for i in 0..n {
                f_true[i] = qdd[i];
                f_true[n + i] = qd[i];
            }
            // Gravity term g(x) = [−M⁻¹G; 0] and G.
            eval.fill(
                q,
                qd,
                Needs {
                    mass: true,
                    inverse: true,
                    paper_bc: false,
                    paper_skip: 0,
                    gravity: true,
                    coriolis: false,
                },
            )?;
            let s = eval.slots();
            let layout = *eval.layout();
            for i in 0..n {
                g[i] = s[layout.offset(Block::G) + i];
            }
            let mut gx = DVector::zeros(nx);
            for i in 0..n {
                gx[i] = -(0..n)
                    .map(|k| s[layout.offset(Block::Minv) + i * n + k] * g[k])
                    .sum::<f64>();
            }
            sched.scheduling(q, qd, &mut phi)?;
            let flags = self.polytope.weights(&phi, &mut mu)?;
            if !flags.is_clean() {
                rep.clamped_samples += 1;
                for (m, p) in phi.iter().enumerate() {
                    let (l, h) = (self.polytope.lower()[m], self.polytope.upper()[m]);
                    let exc = (l - p).max(p - h).max(0.0) / (h - l).max(f64::MIN_POSITIVE);
                    rep.max_clamp_excursion = rep.max_clamp_excursion.max(exc);
                }
            }
            let xv = DVector::from_column_slice(&x);
            let uv = DVector::from_column_slice(&u);
            // Quasi-LPV (direct) embedding.
            let (a_phi, b_phi) = self.entries.eval(&phi, &mut slots);
            let f_emb = &a_phi * &xv + &b_phi * &uv + &gx;
            rep.embedding_max_abs = rep.embedding_max_abs.max((&f_emb - &f_true).amax());
            // Polytopic continuous.
            let a_mu = Self::interpolate(&self.ac, &mu);
            let b_mu = Self::interpolate(&self.bc, &mu);
            let f_poly = &a_mu * &xv + &b_mu * &uv + &gx;
            let e = &f_poly - &f_true;
            let acc_norm = f_true.rows(0, n).amax().max(f64::MIN_POSITIVE);
            rep.record_continuous(&e, acc_norm, &x);
            // Discrete: RK4 of the true dynamics over Ts with u held.
            let x_next = self.rk4_step(&mut eval, &x, &u, 20)?;
            let ad = Self::interpolate(&self.a, &mu);
            let bd = Self::interpolate(&self.b, &mu);
            let ug = DVector::from_iterator(n, (0..n).map(|i| u[i] - g[i]));
            let xd = &ad * &xv + &bd * &ug;
            let ed = &xd - &x_next;
            rep.record_discrete(&ed, &x_next, &xv);
            if let Ok(pinv) = bd.clone().pseudo_inverse(1e-12) {
                rep.discrete_equivalent_torque =
                    rep.discrete_equivalent_torque.max((pinv * &ed).amax());
            }
        }
        rep.finish();
        Ok(rep)
    }

    /// One RK4 step of the true dynamics over Ts with `substeps` substeps.
    pub(super) fn rk4_step(
        &self,
        eval: &mut ModelEval,
        x: &[f64],
        u: &[f64],
        substeps: usize,
    ) -> Result<DVector<f64>> {
        let n = self.n_joints;
        let h = self.ts / substeps as f64;
        let mut qdd = vec![0.0; n];
        let mut rk4 = lpv_linalg::ode::Rk4::new(2 * n);
        let mut xs = x.to_vec();
        for _ in 0..substeps {
            rk4.step(&mut xs, h, |x, dx| -> Result<()> {
                let (qd, q) = x.split_at(n);
                eval.forward_dynamics(q, qd, u, &mut qdd)?;
                dx[..n].copy_from_slice(&qdd);
                dx[n..].copy_from_slice(qd);
                Ok(())
            })?;
        }
        Ok(DVector::from_vec(xs))
    }
}

impl ExactnessReport {
    /// Records one sample's continuous error `e` (`2n` rows) at the state
    /// `x`, relative to the true acceleration's size `acc_norm`.
    pub(super) fn record_continuous(&mut self, e: &DVector<f64>, acc_norm: f64, x: &[f64]) {
        for i in 0..e.len() {
            self.continuous_row_max_abs[i] = self.continuous_row_max_abs[i].max(e[i].abs());
        }
        let rel = e.amax() / acc_norm;
        self.continuous_mean_rel += rel / self.samples.max(1) as f64;
        if rel > self.continuous_max_rel {
            self.continuous_max_rel = rel;
            self.worst_state.clear();
            self.worst_state.extend_from_slice(x);
        }
    }

    /// Records one sample's discrete error `ed` of the step `x → x_next`.
    pub(super) fn record_discrete(
        &mut self,
        ed: &DVector<f64>,
        x_next: &DVector<f64>,
        x: &DVector<f64>,
    ) {
        for i in 0..ed.len() {
            self.discrete_row_max_abs[i] = self.discrete_row_max_abs[i].max(ed[i].abs());
        }
        let step = (x_next - x).amax().max(f64::MIN_POSITIVE);
        self.discrete_max_rel = self.discrete_max_rel.max(ed.amax() / step);
    }

    /// The maxima over the rows, once every sample is recorded.
    pub(super) fn finish(&mut self) {
        self.continuous_max_abs = self
            .continuous_row_max_abs
            .iter()
            .fold(0.0, |m, v| m.max(*v));
        self.discrete_max_abs = self.discrete_row_max_abs.iter().fold(0.0, |m, v| m.max(*v));
    }
}

/// Entries of A(Φ), B(Φ) that are not multi-affine in Φ: compared with their
/// multilinear interpolation Σ μ_n e(ω_n) at interior points of the box.
pub(super) fn non_affine_entries(
    entries: &MatrixExprs,
    poly: &Polytope,
    user: &UserScheduling,
) -> Vec<String> {
    let np = poly.n_params();
    let nv = poly.n_vertices();
    let mut slots = Vec::new();
    let verts: Vec<(DMatrix<f64>, DMatrix<f64>)> = (0..nv)
        .map(|j| entries.eval(&poly.vertex(j), &mut slots))
        .collect();
    let mut rng = SplitMix(12345);
    let mut mu = vec![0.0; nv];
    let mut bad: Vec<String> = Vec::new();
    for _ in 0..16 {
        let phi: Vec<f64> = (0..np)
            .map(|m| rng.uniform(poly.lower()[m], poly.upper()[m]))
            .collect();
        if poly.weights(&phi, &mut mu).is_err() {
            continue;
        }
        let (a, b) = entries.eval(&phi, &mut slots);
        for (mch, m, idx) in [('A', &a, 0usize), ('B', &b, 1usize)] {
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    let interp: f64 = verts
                        .iter()
                        .zip(&mu)
                        .map(|(v, w)| w * if idx == 0 { v.0[(i, j)] } else { v.1[(i, j)] })
                        .sum();
                    let scale = verts
                        .iter()
                        .map(|v| if idx == 0 { v.0[(i, j)] } else { v.1[(i, j)] })
                        .fold(m[(i, j)].abs(), |s, x| s.max(x.abs()))
                        .max(f64::MIN_POSITIVE);
                    if (interp - m[(i, j)]).abs() > 1e-9 * scale {
                        let src = if idx == 0 {
                            user.a[i][j].source()
                        } else {
                            user.b[i][j].source()
                        };
                        let label = format!("{mch}[{i}][{j}] = {src}");
                        if !bad.contains(&label) {
                            bad.push(label);
                        }
                    }
                }
            }
        }
    }
    bad
}
