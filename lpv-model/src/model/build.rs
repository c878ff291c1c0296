//! Building the model of a torque design: the user or automatic embedding,
//! its bounds, vertices, ZOH matrices and report.

use super::exactness::non_affine_entries;
use super::*;

impl LpvModel {
    /// Builds the model of a design: parameters and bounds, vertices, continuous
    /// and ZOH vertex matrices, outputs, and the exactness report.
    pub fn from_design(design: &Design) -> Result<LpvModel> {
        if design.model.input == InputScheme::InertiaNormalised {
            return Self::inertia_normalised(design);
        }
        let robot = &design.robot.model;
        let n = robot.nv();
        let layout = VarLayout::new(n);
        let sched = &design.scheduling;
        let lo = design.model.state_min();
        let hi = design.model.state_max();
        let center: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * (a + b)).collect();
        let mut eval = ModelEval::new(robot);
        // Slot values at the box centre: the constants of A/B entries.
        {
            let (qd, q) = center.split_at(n);
            eval.fill(q, qd, Needs::all())?;
        }
        let center_slots = eval.slots().to_vec();

        let (kind, user) = match &sched.mode {
            SchedulingMode::User(u) => (EmbeddingKind::User, u.clone()),
            SchedulingMode::Auto => (
                EmbeddingKind::Auto,
                Self::auto_scheduling(design, &mut eval, &lo, &hi)?,
            ),
        };
        // Optional reduction of the automatic parameters (crate::reduce).
        let (user, reduction) = match (&sched.reduce, kind) {
            (Some(spec), EmbeddingKind::Auto) => {
                let (red, mut rep) =
                    crate::reduce::reduce(&user, spec, &mut eval, &lo, &hi, &design.model.tau_max)?;
                crate::reduce::measure(
                    &user,
                    &red,
                    spec,
                    &mut eval,
                    &lo,
                    &hi,
                    &design.model.tau_max,
                    sched.bound_starts,
                    &mut rep,
                )?;
                (red, Some(rep))
            }
            _ => (user, None),
        };
        let np = user.params.len();

        // Bounds of the parameters, plus (user mode) whole blocks of the model
        // entries that A/B read, to check that those are constant.
        let mut check_blocks: Vec<Block> = Vec::new();
        if kind == EmbeddingKind::User {
            for e in user.a.iter().chain(&user.b).flatten() {
                for s in e.slots().filter(|s| *s >= np) {
                    if let Some(b) = layout.block_of(s - np) {
                        if !check_blocks.contains(&b) {
                            check_blocks.push(b);
                        }
                    }
                }
            }
        }
        let check_slots: Vec<usize> = check_blocks
            .iter()
            .flat_map(|&b| {
                let (r, c) = layout.shape(b);
                let o = layout.offset(b);
                o..o + r * c
            })
            .collect();
        let param_exprs: Vec<Expr> = user.params.iter().map(|p| p.compiled.clone()).collect();
        let needs_params = Needs::of(&layout, &param_exprs, 0);
        let needs_check = Needs::of(
            &layout,
            &check_slots
                .iter()
                .map(|&s| Expr::slot(s, ""))
                .collect::<Vec<_>>(),
            0,
        );
        let needs = needs_params.union(needs_check);
        let n_out = np + check_slots.len();
        let mut f = |x: &[f64], out: &mut [f64]| -> Result<()> {
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            let s = eval.slots();
            for (o, e) in out.iter_mut().zip(&param_exprs) {
                *o = e.eval(s);
            }
            for (o, &k) in out[np..].iter_mut().zip(&check_slots) {
                *o = s[k];
            }
            Ok(())
        };
        let (ranges, stats): (Vec<FunctionRange>, BoundStats) = bound_functions(
            &lo,
            &hi,
            n_out,
            sched.bound_samples,
            sched.bound_starts,
            &mut f,
        )?;

        // Constant-entry check (user mode).
        if kind == EmbeddingKind::User {
            for (k, &slot) in check_slots.iter().enumerate() {
                let r = &ranges[np + k];
                let block = layout.block_of(slot).unwrap_or(Block::M);
                let scale = block_scale(&layout, block, &center_slots).max(f64::MIN_POSITIVE);
                let spread = r.max.value - r.min.value;
                if spread > sched.constant_tol * scale.max(r.max.value.abs()).max(r.min.value.abs())
                {
                    // Find the first entry that reads it, for the message.
                    let name = layout.name_of(slot);
                    for (mch, mat) in [('a', &user.a), ('b', &user.b)] {
                        for (i, row) in mat.iter().enumerate() {
                            for (j, e) in row.iter().enumerate() {
                                if e.slots().any(|s| s == np + slot) {
                                    return Err(design.key_error(
                                        Design::entry_key(mch, i, j),
                                        format!(
                                            "`{}` reads `{name}`, which is not constant over the state box (it ranges over [{:.6e}, {:.6e}]); an A/B entry may only use scheduling parameters and constant model entries — define a parameter for it",
                                            e.source(),
                                            r.min.value,
                                            r.max.value
                                        ),
                                    ));
                                }
                            }
                        }
                    }
                }
            }
        }

        let mut params: Vec<SchedulingParam> = Vec::with_capacity(np);
        for (i, (p, r)) in user.params.iter().zip(&ranges).enumerate() {
            if !(r.min.value.is_finite() && r.max.value.is_finite()) {
                return Err(design.key_error(
                    format!("scheduling.param[{i}].expr"),
                    format!(
                        "parameter `{}` = `{}` is not finite everywhere on the state box",
                        p.name, p.expr
                    ),
                ));
            }
            let (min, max) = match p.bounds {
                None => (r.min.value, r.max.value),
                Some([lo_b, hi_b]) => {
                    let slack = 1e-9 * r.min.value.abs().max(r.max.value.abs());
                    if lo_b > r.min.value + slack || hi_b < r.max.value - slack {
                        return Err(design.key_error(
                            format!("scheduling.param[{i}].bounds"),
                            format!(
                                "[{lo_b}, {hi_b}] does not contain the range of `{}` over the state box, [{:.6e}, {:.6e}]: the polytope must contain every reachable Φ",
                                p.expr, r.min.value, r.max.value
                            ),
                        ));
                    }
                    (lo_b, hi_b)
                }
            };
            params.push(SchedulingParam {
                name: p.name.clone(),
                expr: p.expr.clone(),
                min,
                max,
                computed_min: r.min.value,
                computed_max: r.max.value,
                argmin: r.min.point.clone(),
                argmax: r.max.point.clone(),
            });
        }
        let polytope = Polytope::new(
            params.iter().map(|p| p.min).collect(),
            params.iter().map(|p| p.max).collect(),
        )?;
        let vertices = polytope.vertices();

        let entries = MatrixExprs {
            a: user.a.clone(),
            b: user.b.clone(),
            constants: center_slots.clone(),
        };
        let mut slots = Vec::with_capacity(np + center_slots.len());
        let mut ac = Vec::with_capacity(vertices.len());
        let mut bc = Vec::with_capacity(vertices.len());
        let mut a = Vec::with_capacity(vertices.len());
        let mut b = Vec::with_capacity(vertices.len());
        for (j, w) in vertices.iter().enumerate() {
            let (ac_n, bc_n) = entries.eval(w, &mut slots);
            if ac_n.iter().chain(bc_n.iter()).any(|v| !v.is_finite()) {
                return Err(design.key_error(
                    "scheduling.a",
                    format!("A or B is not finite at vertex {} (Φ = {w:?}); does an entry divide by a parameter whose range contains 0?", j + 1),
                ));
            }
            let (a_n, b_n) = zoh(&ac_n, &bc_n, design.model.ts)?;
            ac.push(ac_n);
            bc.push(bc_n);
            a.push(a_n);
            b.push(b_n);
        }

        // Report.
        let mut warnings = Vec::new();
        let n_vertices = polytope.n_vertices();
        if n_vertices > sched.max_vertices {
            warnings.push(format!(
                "{np} scheduling parameters give 2^{np} = {n_vertices} vertices (more than scheduling.max_vertices = {}): LMI synthesis over so many vertices (and Polya multi-indices over them) is likely impractical",
                sched.max_vertices
            ));
        }
        for p in &params {
            if p.max - p.min <= 1e-12 * p.max.abs().max(p.min.abs()).max(f64::MIN_POSITIVE) {
                warnings.push(format!("parameter `{}` is constant over the state box ({:e}); it only doubles the vertices", p.name, p.min));
            }
        }
        if let Some(r) = &reduction {
            if r.do_loop_max >= 1.0 || r.do_loop_max.is_nan() {
                warnings.push(format!(
                    "the reduced model's M⁻¹ is off by so much that the disturbance observer's compensation loop diverges somewhere in the state box (ρ(I − M_red M⁻¹) up to {:.2}, needs < 1): narrow the state box or raise scheduling.reduce.keep",
                    r.do_loop_max
                ));
            }
            if r.qdd_rel_rms > 0.1 {
                warnings.push(format!(
                    "the reduction to {} of {} parameters changes q̈ by {:.1} % RMS (max {:.1} %) over the state box: raise scheduling.reduce.keep or try method = \"pca\"",
                    r.kept,
                    r.full_params,
                    100.0 * r.qdd_rel_rms,
                    100.0 * r.qdd_rel_max
                ));
            }
        }
        let mut vertex_input_min_eig = f64::INFINITY;
        let mut worst_vertex = 0;
        for (j, bc_n) in bc.iter().enumerate() {
            let v = bc_n.rows(0, n).into_owned();
            let sym = (&v + v.transpose()) * 0.5;
            let l = sym.symmetric_eigenvalues().min();
            if l < vertex_input_min_eig {
                vertex_input_min_eig = l;
                worst_vertex = j;
            }
        }
        if vertex_input_min_eig <= 0.0 {
            warnings.push(format!(
                "at vertex {} the velocity block of B (M⁻¹ there) is not positive definite (smallest eigenvalue of its symmetric part {vertex_input_min_eig:.3e}): the polytope contains models a torque accelerates backwards, and a controller robust over it may not exist; narrow the state box (with a reduction: or raise scheduling.reduce.keep)",
                worst_vertex + 1
            ));
        }
        let non_affine = non_affine_entries(&entries, &polytope, &user);
        let report = ModelReport {
            kind,
            n_params: np,
            n_vertices,
            bound_samples: stats.samples,
            bound_grid_points: stats.grid_points,
            bound_refine_evals: stats.refine_evals,
            non_affine_entries: non_affine,
            warnings,
            reduction,
            vertex_input_min_eig,
        };
        Self::assemble(
            design,
            Embedding {
                params,
                polytope,
                vertices,
                ac,
                bc,
                a,
                b,
                report,
                entries,
                scheduler: Scheduler::new(robot, param_exprs),
            },
        )
    }

    /// Auto mode: candidates are the entries of `−M⁻¹C(q,q̇)` (velocity block
    /// of A^c) and of `M⁻¹` (velocity rows of B^c, one per symmetric pair).
    /// A candidate constant over the box (spread ≤ constant_tol × the block's
    /// scale) stays a constant; the others become parameters, one per distinct
    /// function (entries equal or opposite over the samples share one).
    fn auto_scheduling(
        design: &Design,
        eval: &mut ModelEval,
        lo: &[f64],
        hi: &[f64],
    ) -> Result<UserScheduling> {
        let n = design.n_joints();
        let layout = VarLayout::new(n);
        let tol = design.scheduling.constant_tol;
        let name = |s: usize| layout.name_of(s);
        let minv = |i: usize, j: usize| layout.offset(Block::Minv) + i * n + j;
        let cor = |i: usize, j: usize| layout.offset(Block::Cor) + i * n + j;
        // Candidate (matrix, row, col, expression source).
        let mut cands: Vec<(char, usize, usize, String)> = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let terms: Vec<String> = (0..n)
                    .map(|k| format!("{}*{}", name(minv(i, k)), name(cor(k, j))))
                    .collect();
                cands.push(('a', i, j, format!("-({})", terms.join(" + "))));
            }
        }
        for i in 0..n {
            for j in i..n {
                cands.push(('b', i, j, name(minv(i, j))));
            }
        }
        let compiled: Vec<Expr> = cands
            .iter()
            .map(|(_, _, _, s)| Expr::compile(s, &mut |v| layout.resolve(v)))
            .collect::<std::result::Result<_, _>>()
            .map_err(|e| {
                Error::Invalid(format!(
                    "internal: auto-mode expression failed to compile: {e}"
                ))
            })?;
        let needs = Needs {
            mass: true,
            inverse: true,
            paper_bc: false,
            paper_skip: 0,
            gravity: false,
            coriolis: true,
        };
        // Samples for constancy and de-duplication.
        let (samples, _) = dense_samples(lo, hi, design.scheduling.bound_samples.min(4096));
        let mut vals = vec![vec![0.0; samples.len()]; cands.len()];
        for (s, x) in samples.iter().enumerate() {
            let (qd, q) = x.split_at(n);
            eval.fill(q, qd, needs)?;
            for (c, e) in compiled.iter().enumerate() {
                vals[c][s] = e.eval(eval.slots());
            }
        }
        // The largest |value| of the candidates of one block ('a' or 'b').
        let scale_of = |block: char| {
            cands
                .iter()
                .zip(&vals)
                .filter(|(c, _)| c.0 == block)
                .flat_map(|(_, v)| v.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(f64::MIN_POSITIVE)
        };
        let (scale_a, scale_b) = (scale_of('a'), scale_of('b'));
        let center: Vec<f64> = lo.iter().zip(hi).map(|(a, b)| 0.5 * (a + b)).collect();
        {
            let (qd, q) = center.split_at(n);
            eval.fill(q, qd, needs)?;
        }
        let center_vals: Vec<f64> = compiled.iter().map(|e| e.eval(eval.slots())).collect();

        let mut params: Vec<crate::design::ParamDef> = Vec::new();
        let mut param_vals: Vec<usize> = Vec::new(); // candidate index of each parameter
        let mut a = vec![vec![Expr::constant(0.0); 2 * n]; 2 * n];
        let mut b = vec![vec![Expr::constant(0.0); n]; 2 * n];
        for i in 0..n {
            a[n + i][i] = Expr::constant(1.0);
        }
        for (c, (mch, i, j, src)) in cands.iter().enumerate() {
            let scale = if *mch == 'a' { scale_a } else { scale_b };
            let (mn, mx) = vals[c]
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(*v), b.max(*v))
                });
            let entry: Expr = if mx - mn <= tol * scale {
                let v = center_vals[c];
                Expr::constant(if v.abs() <= tol * scale { 0.0 } else { v })
            } else {
                // Same function as an existing parameter (or its negative)?
                let same = param_vals.iter().position(|&p| {
                    vals[p]
                        .iter()
                        .zip(&vals[c])
                        .all(|(x, y)| (x - y).abs() <= tol * scale)
                });
                let opposite = param_vals.iter().position(|&p| {
                    vals[p]
                        .iter()
                        .zip(&vals[c])
                        .all(|(x, y)| (x + y).abs() <= tol * scale)
                });
                match (same, opposite) {
                    (Some(k), _) => Expr::slot(k, &params[k].name),
                    (None, Some(k)) => {
                        Expr::compile(&format!("-{}", params[k].name), &mut |_| Ok(k))
                            .map_err(|e| Error::Invalid(format!("internal: {e}")))?
                    }
                    (None, None) => {
                        let k = params.len();
                        let pname = format!("phi{}", k + 1);
                        params.push(crate::design::ParamDef {
                            name: pname.clone(),
                            expr: src.clone(),
                            compiled: compiled[c].clone(),
                            bounds: None,
                        });
                        param_vals.push(c);
                        Expr::slot(k, &pname)
                    }
                }
            };
            if *mch == 'a' {
                a[*i][*j] = entry;
            } else {
                b[*i][*j] = entry.clone();
                b[*j][*i] = entry;
            }
        }
        // Shift constant/param slots: entries read only Φ slots (0..np) here, so
        // no model-slot offset is needed.
        Ok(UserScheduling { params, a, b })
    }
}
