//! The inertia-normalised model (`model.input = "inertia_normalised"`):
//! N double integrators, and their exactness against the URDF dynamics.

use super::*;

impl LpvModel {
    /// The model of an inertia-normalised design (`[model] input =
    /// "inertia_normalised"`): with `τ = M(q̂) v + G(q̂) [+ n(q̂, q̂̇)] − τ̂_F`
    /// the dynamics in `v` are, up to the estimation errors, N decoupled
    /// double integrators `q̈ = v`: `A^c = [[0, 0], [I, 0]]`, `B^c = [I; 0]`
    /// in `x = [q̇; q]` (Eq. 3's ordering), ZOH-exact at Ts
    /// (`A = [[I, 0], [Ts I, I]]`, `B = [Ts I; Ts²/2 I]`). No scheduling
    /// parameter: one vertex whatever N. The exactness report measures
    /// what the model leaves out at random states and inputs `v` within
    /// `controller.d_r` (see [`LpvModel::exactness_report`]).
    pub(super) fn inertia_normalised(design: &Design) -> Result<LpvModel> {
        let robot = &design.robot.model;
        let n = robot.nv();
        let nx = 2 * n;
        let mut ac = DMatrix::zeros(nx, nx);
        let mut bc = DMatrix::zeros(nx, n);
        for i in 0..n {
            ac[(n + i, i)] = 1.0;
            bc[(i, i)] = 1.0;
        }
        let (a, b) = zoh(&ac, &bc, design.model.ts)?;
        let polytope = Polytope::new(vec![], vec![])?;
        let constants = vec![0.0; 0];
        let entries = MatrixExprs {
            a: (0..nx)
                .map(|i| (0..nx).map(|j| Expr::constant(ac[(i, j)])).collect())
                .collect(),
            b: (0..nx)
                .map(|i| (0..n).map(|j| Expr::constant(bc[(i, j)])).collect())
                .collect(),
            constants,
        };
        let report = ModelReport {
            kind: EmbeddingKind::Auto,
            n_params: 0,
            n_vertices: 1,
            bound_samples: 0,
            bound_grid_points: None,
            bound_refine_evals: 0,
            non_affine_entries: vec![],
            warnings: vec![],
            reduction: None,
            vertex_input_min_eig: 1.0,
        };
        Self::assemble(
            design,
            Embedding {
                params: vec![],
                polytope,
                vertices: vec![vec![]],
                ac: vec![ac],
                bc: vec![bc],
                a: vec![a],
                b: vec![b],
                report,
                entries,
                scheduler: Scheduler::new(robot, vec![]),
            },
        )
    }

    /// The exactness report of an inertia-normalised model: at random states
    /// of the box and random inputs `|v_i| ≤ a_i` (`a` = the admissible
    /// accelerations `controller.d_r`), the torque
    /// `τ = M(q) v + G(q) [+ n(q, q̇)]` (the runtime's map at an exact
    /// estimate) is applied to the URDF dynamics and the result compared
    /// with the double integrators. With `nle_compensation` the continuous
    /// error is zero up to rounding; without, it is `−M⁻¹ n(q, q̇)`, the
    /// Coriolis/centrifugal acceleration left to the disturbance observer.
    /// The discrete rows compare one RK4 step of the true dynamics with the
    /// torque held (the ZOH the runtime applies) against `A x + B v`; that
    /// error is the frozen-`M`, frozen-`G` error of the held torque, O(Ts²).
    /// `discrete_equivalent_torque` is `M B⁺ e` at its largest, N·m.
    pub(super) fn exactness_normalised(
        &self,
        samples: usize,
        seed: u64,
    ) -> Result<ExactnessReport> {
        let a_max = &self.v_max;
        let n = self.n_joints;
        let nx = 2 * n;
        let mut rng = SplitMix(seed);
        let mut eval = ModelEval::new(self.scheduler.clone().model_eval().model());
        let mut rep = ExactnessReport::empty(samples, seed, nx);
        let mut qdd = vec![0.0; n];
        let pinv = self.b[0]
            .clone()
            .pseudo_inverse(1e-12)
            .map_err(|e| Error::Invalid(e.to_string()))?;
        let needs = Needs {
            mass: true,
            inverse: false,
            paper_bc: false,
            paper_skip: 0,
            gravity: true,
            coriolis: true,
        };
        for _ in 0..samples {
            let x: Vec<f64> = (0..nx)
                .map(|i| rng.uniform(self.state_min[i], self.state_max[i]))
                .collect();
            let v: Vec<f64> = a_max.iter().map(|a| rng.uniform(-a, *a)).collect();
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            let s = eval.slots();
            let l = *eval.layout();
            let m = DMatrix::from_fn(n, n, |i, j| s[l.offset(Block::M) + i * n + j]);
            let cor = DMatrix::from_fn(n, n, |i, j| s[l.offset(Block::Cor) + i * n + j]);
            let g = DVector::from_fn(n, |i, _| s[l.offset(Block::G) + i]);
            let qdv = DVector::from_column_slice(qd);
            let vv = DVector::from_column_slice(&v);
            let mut tau = &m * &vv + &g;
            if self.nle_compensation {
                tau += &cor * &qdv;
            }
            eval.forward_dynamics(q, qd, tau.as_slice(), &mut qdd)?;
            let mut e = DVector::zeros(nx);
            for i in 0..n {
                e[i] = v[i] - qdd[i];
            }
            rep.embedding_max_abs = rep.embedding_max_abs.max(e.amax());
            let acc_norm = qdd
                .iter()
                .fold(0.0f64, |a, b| a.max(b.abs()))
                .max(f64::MIN_POSITIVE);
            rep.record_continuous(&e, acc_norm, &x);
            let x_next = self.rk4_step(&mut eval, &x, tau.as_slice(), 20)?;
            let xv = DVector::from_column_slice(&x);
            let xd = &self.a[0] * &xv + &self.b[0] * &vv;
            let ed = &xd - &x_next;
            rep.record_discrete(&ed, &x_next, &xv);
            let w = &pinv * &ed;
            rep.discrete_equivalent_torque = rep.discrete_equivalent_torque.max((&m * w).amax());
        }
        rep.finish();
        Ok(rep)
    }
}
