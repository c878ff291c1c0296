//! Run-time evaluation of the scheduling parameters Φ(q, q̇) and of the model
//! quantities they read, without allocation.

use crate::error::{Error, Result};
use crate::expr::Expr;
use crate::vars::{Block, VarLayout};
use lpv_linalg::cholesky;
use nalgebra::DMatrix;
use robot_urdf::{Data, Model};

/// Which model blocks the compiled expressions read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Needs {
    /// `M` or `Minv` is read (CRBA).
    pub mass: bool,
    /// `Minv` is read (Cholesky inverse).
    pub inverse: bool,
    /// `B` or `C` (the paper's Coriolis/centrifugal terms) is read.
    pub paper_bc: bool,
    /// The unit-velocity passes `l < 64` of `B` and `C` that no read entry
    /// comes from (bit `l`: no `C_il` and no `B_i,(k,l)` is read;
    /// [`robot_urdf::coriolis_centrifugal_columns`]), which
    /// [`ModelEval::fill`] skips. 0 (the default) skips none.
    pub paper_skip: u64,
    /// `G` is read.
    pub gravity: bool,
    /// `Cor` (Christoffel Coriolis matrix) is read.
    pub coriolis: bool,
}

impl Needs {
    /// The blocks read by the slots of `exprs` (slot indices of `layout`,
    /// shifted by `offset`).
    pub fn of<'a>(
        layout: &VarLayout,
        exprs: impl IntoIterator<Item = &'a Expr>,
        offset: usize,
    ) -> Needs {
        let mut n = Needs::default();
        let mut read = 0u64;
        let (nj, pairs) = (layout.n(), layout.n_pairs());
        for e in exprs {
            for s in e.slots() {
                let Some(s) = s.checked_sub(offset) else {
                    continue;
                };
                match layout.block_of(s) {
                    Some(Block::M) => n.mass = true,
                    Some(Block::Minv) => {
                        n.mass = true;
                        n.inverse = true;
                    }
                    Some(b @ (Block::B | Block::C)) => {
                        n.paper_bc = true;
                        // The pass l an entry comes from: C_il, B_i,(k,l).
                        let e = s - layout.offset(b);
                        let l = if b == Block::C {
                            e % nj
                        } else {
                            pair_column(nj, e % pairs)
                        };
                        if l < 64 {
                            read |= 1 << l;
                        }
                    }
                    Some(Block::G) => n.gravity = true,
                    Some(Block::Cor) => n.coriolis = true,
                    _ => {}
                }
            }
        }
        if n.paper_bc {
            n.paper_skip = !read & lanes_below(nj);
        }
        n
    }

    /// What either `self` or `other` reads.
    pub fn union(self, other: Needs) -> Needs {
        let paper_skip = match (self.paper_bc, other.paper_bc) {
            (true, true) => self.paper_skip & other.paper_skip,
            (true, false) => self.paper_skip,
            (false, true) => other.paper_skip,
            (false, false) => 0,
        };
        Needs {
            mass: self.mass || other.mass,
            inverse: self.inverse || other.inverse,
            paper_bc: self.paper_bc || other.paper_bc,
            paper_skip,
            gravity: self.gravity || other.gravity,
            coriolis: self.coriolis || other.coriolis,
        }
    }

    /// Whether [`ModelEval::fill`] computes the unit-velocity pass `l` of `B`
    /// and `C` (`paper_bc` and `l` not in `paper_skip`).
    pub fn paper_pass(&self, l: usize) -> bool {
        self.paper_bc && (l >= 64 || self.paper_skip >> l & 1 == 0)
    }

    /// Everything.
    pub fn all() -> Needs {
        Needs {
            mass: true,
            inverse: true,
            paper_bc: true,
            paper_skip: 0,
            gravity: true,
            coriolis: true,
        }
    }
}

/// The column `l` of the pair `(k, l)` at index `p` of [`robot_urdf::pair_index`]'s
/// order for `n` joints.
fn pair_column(n: usize, p: usize) -> usize {
    let mut first = 0;
    for k in 0..n {
        let count = n - k - 1;
        if p < first + count {
            return k + 1 + (p - first);
        }
        first += count;
    }
    n
}

/// The bits `0..min(n, 64)`.
fn lanes_below(n: usize) -> u64 {
    if n >= 64 {
        u64::MAX
    } else {
        (1u64 << n) - 1
    }
}

/// Evaluates model quantities into the slot table of a [`VarLayout`].
///
/// Owns a copy of the robot model and its `robot_urdf::Data` workspace; after
/// construction nothing allocates.
#[derive(Debug, Clone)]
pub struct ModelEval {
    model: Model,
    data: Data,
    layout: VarLayout,
    /// The slot table (`layout.len()` entries).
    slots: Vec<f64>,
    chol: DMatrix<f64>,
    inv_col: Vec<f64>,
}

impl ModelEval {
    /// A workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        let layout = VarLayout::new(n);
        ModelEval {
            model: model.clone(),
            data: Data::new(model),
            layout,
            slots: vec![0.0; layout.len()],
            chol: DMatrix::zeros(n, n),
            inv_col: vec![0.0; n],
        }
    }

    /// The robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The slot layout.
    pub fn layout(&self) -> &VarLayout {
        &self.layout
    }

    /// The slot table of the last [`ModelEval::fill`].
    pub fn slots(&self) -> &[f64] {
        &self.slots
    }

    /// Fills the slots of `needs` at `(q, q̇)` (q, q̇ slots always). No allocation.
    pub fn fill(&mut self, q: &[f64], qd: &[f64], needs: Needs) -> Result<()> {
        let n = self.layout.n();
        Error::check_len("joint positions q", n, q.len())?;
        Error::check_len("joint velocities qd", n, qd.len())?;
        let l = self.layout;
        let off = |b| l.offset(b);
        self.slots[off(Block::Q)..off(Block::Q) + n].copy_from_slice(q);
        self.slots[off(Block::Qd)..off(Block::Qd) + n].copy_from_slice(qd);
        if needs.mass {
            let m = if needs.paper_bc {
                // M and the paper's B, C at one kinematics pass (same numbers).
                robot_urdf::crba_coriolis_centrifugal(&self.model, &mut self.data, q, |l| {
                    needs.paper_pass(l)
                })?;
                self.data.mass_matrix()
            } else {
                robot_urdf::crba(&self.model, &mut self.data, q)?
            };
            let o = off(Block::M);
            for i in 0..n {
                for j in 0..n {
                    self.slots[o + i * n + j] = m[(i, j)];
                }
            }
            if needs.inverse {
                self.chol.copy_from(m);
                cholesky::factor_in_place(&mut self.chol)
                    .map_err(|e| Error::Invalid(format!("mass {e}")))?;
                let o = off(Block::Minv);
                for j in 0..n {
                    self.inv_col.fill(0.0);
                    self.inv_col[j] = 1.0;
                    cholesky::solve_in_place(&self.chol, &mut self.inv_col);
                    for i in 0..n {
                        self.slots[o + i * n + j] = self.inv_col[i];
                    }
                }
            }
        }
        if needs.paper_bc {
            let (b, c) = if needs.mass {
                (self.data.coriolis_b(), self.data.centrifugal_c())
            } else {
                robot_urdf::coriolis_centrifugal_columns(&self.model, &mut self.data, q, |l| {
                    needs.paper_pass(l)
                })?
            };
            let p = l.n_pairs();
            let ob = off(Block::B);
            for i in 0..n {
                for k in 0..p {
                    self.slots[ob + i * p + k] = b[(i, k)];
                }
            }
            let oc = off(Block::C);
            for i in 0..n {
                for j in 0..n {
                    self.slots[oc + i * n + j] = c[(i, j)];
                }
            }
        }
        if needs.gravity {
            let g = robot_urdf::gravity(&self.model, &mut self.data, q)?;
            let o = off(Block::G);
            for i in 0..n {
                self.slots[o + i] = g[i];
            }
        }
        if needs.coriolis {
            let c = robot_urdf::coriolis_matrix(&self.model, &mut self.data, q, qd)?;
            let o = off(Block::Cor);
            for i in 0..n {
                for j in 0..n {
                    self.slots[o + i * n + j] = c[(i, j)];
                }
            }
        }
        Ok(())
    }

    /// The true joint accelerations `q̈ = M⁻¹(τ − n(q, q̇))` into `qdd`. No allocation.
    pub fn forward_dynamics(
        &mut self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        qdd: &mut [f64],
    ) -> Result<()> {
        let n = self.layout.n();
        Error::check_len("joint accelerations qdd", n, qdd.len())?;
        let a = robot_urdf::forward_dynamics(&self.model, &mut self.data, q, qd, tau, None)?;
        qdd.copy_from_slice(a.as_slice());
        Ok(())
    }

    /// The gravity torque `G(q)` into `g`, N·m. No allocation.
    pub fn gravity_torque(&mut self, q: &[f64], g: &mut [f64]) -> Result<()> {
        let n = self.layout.n();
        Error::check_len("gravity torque G", n, g.len())?;
        let v = robot_urdf::gravity(&self.model, &mut self.data, q)?;
        g.copy_from_slice(v.as_slice());
        Ok(())
    }
}

/// The run-time scheduling function Φ(q, q̇): compiled parameter expressions
/// plus the model workspace they read. Build it with
/// [`crate::LpvModel::scheduler`]; [`Scheduler::scheduling`] does not allocate.
#[derive(Debug, Clone)]
pub struct Scheduler {
    eval: ModelEval,
    params: Vec<Expr>,
    needs: Needs,
}

impl Scheduler {
    /// A scheduler for parameter expressions compiled over `VarLayout::new(model.nv())`.
    pub fn new(model: &Model, params: Vec<Expr>) -> Self {
        let eval = ModelEval::new(model);
        let needs = Needs::of(eval.layout(), &params, 0);
        Scheduler {
            eval,
            params,
            needs,
        }
    }

    /// The compiled parameter expressions Φ_m, over the slots of
    /// `VarLayout::new(n_joints)` ([`crate::vars`]).
    pub fn params(&self) -> &[Expr] {
        &self.params
    }

    /// The robot model the parameters read.
    pub fn robot(&self) -> &Model {
        self.eval.model()
    }

    /// Number of parameters nΦ.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Number of joints N.
    pub fn n_joints(&self) -> usize {
        self.eval.layout().n()
    }

    /// The model blocks the parameters read.
    pub fn needs(&self) -> Needs {
        self.needs
    }

    /// Φ(q, q̇) into `phi` (length nΦ). No allocation. Errors on length
    /// mismatches or a dynamics failure (non-positive-definite M).
    pub fn scheduling(&mut self, q: &[f64], qd: &[f64], phi: &mut [f64]) -> Result<()> {
        Error::check_len("scheduling vector Φ", self.params.len(), phi.len())?;
        self.eval.fill(q, qd, self.needs)?;
        let slots = self.eval.slots();
        for (p, e) in phi.iter_mut().zip(&self.params) {
            *p = e.eval(slots);
        }
        Ok(())
    }

    /// Φ at a state `x = [q̇; q]` (Eq. 3 order). No allocation.
    pub fn scheduling_state(&mut self, x: &[f64], phi: &mut [f64]) -> Result<()> {
        let n = self.n_joints();
        Error::check_len("state x", 2 * n, x.len())?;
        let (qd, q) = x.split_at(n);
        self.scheduling(q, qd, phi)
    }

    /// The gravity term of Eq. (3), `g(x) = [−M(q)⁻¹ G(q); 0]` (rad/s², then
    /// zeros), at the state `x = [q̇; q]`, into `out` (length 2N). No allocation.
    pub fn gravity_term(&mut self, x: &[f64], out: &mut [f64]) -> Result<()> {
        let n = self.n_joints();
        Error::check_len("state x", 2 * n, x.len())?;
        Error::check_len("gravity term g(x)", 2 * n, out.len())?;
        let (qd, q) = x.split_at(n);
        let needs = Needs {
            mass: true,
            inverse: true,
            gravity: true,
            ..Needs::default()
        };
        self.eval.fill(q, qd, needs)?;
        let l = *self.eval.layout();
        let s = self.eval.slots();
        let (om, og) = (l.offset(Block::Minv), l.offset(Block::G));
        for i in 0..n {
            out[i] = -(0..n).map(|k| s[om + i * n + k] * s[og + k]).sum::<f64>();
            out[n + i] = 0.0;
        }
        Ok(())
    }

    /// The model workspace (true dynamics, gravity torque).
    pub fn model_eval(&mut self) -> &mut ModelEval {
        &mut self.eval
    }
}
