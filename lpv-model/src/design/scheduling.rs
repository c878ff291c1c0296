//! `[scheduling]`: the user embedding (parameters and A(Φ), B(Φ) as
//! expressions) or the automatic one, bound and exactness budgets, reduction.

use super::raw::{RawMode, RawQty, RawReduceMethod, RawScheduling};
use super::spans::Ctx;
use super::InputScheme;
use crate::error::Result;
use crate::expr::Expr;
use crate::vars::{Block, VarLayout};

/// A scheduling parameter of the user mode.
#[derive(Debug, Clone)]
pub struct ParamDef {
    /// `name` (an identifier; A/B entries refer to it).
    pub name: String,
    /// `expr` as written.
    pub expr: String,
    /// The compiled expression over the slots of [`VarLayout`].
    pub compiled: Expr,
    /// `bounds = [min, max]`: optional polytope bounds that replace the computed
    /// ones (e.g. the paper's Table 2); they must contain the computed range.
    pub bounds: Option<[f64; 2]>,
}

/// User-mode scheduling: Φ(q, q̇) and the continuous A(Φ), B(Φ).
#[derive(Debug, Clone)]
pub struct UserScheduling {
    /// `[[scheduling.param]]`, in order (φ₁, φ₂, …).
    pub params: Vec<ParamDef>,
    /// `a`: 2N × 2N entries of A^c(Φ) (Eq. 3), compiled over the slots
    /// `[φ₁ … φ_nΦ, then the slots of VarLayout]` (see [`UserScheduling::entry_slot`]).
    pub a: Vec<Vec<Expr>>,
    /// `b`: 2N × N entries of B^c(Φ), same slots as `a`.
    pub b: Vec<Vec<Expr>>,
}

impl UserScheduling {
    /// Slot of a model variable in the matrix-entry slot table:
    /// parameters come first, then the [`VarLayout`] slots.
    pub fn entry_slot(&self, layout_slot: usize) -> usize {
        self.params.len() + layout_slot
    }
}

/// `[scheduling] mode`.
#[derive(Debug, Clone)]
pub enum SchedulingMode {
    /// `mode = "user"`: parameters and matrices from expressions.
    User(UserScheduling),
    /// `mode = "auto"`: every non-constant entry of `−M⁻¹C(q,q̇)` and `M⁻¹`
    /// becomes a parameter.
    Auto,
}

/// `[scheduling]`.
#[derive(Debug, Clone)]
pub struct SchedulingSection {
    /// The mode and its definitions.
    pub mode: SchedulingMode,
    /// `constant_tol`: an entry whose range over the box is at most
    /// `constant_tol · max(|value|, scale)` counts as constant (default 1e-9).
    pub constant_tol: f64,
    /// `max_vertices`: above this vertex count the model report warns that
    /// synthesis is impractical (default 64).
    pub max_vertices: usize,
    /// `bounds.samples`: dense samples of the state box (default 20000).
    pub bound_samples: usize,
    /// `bounds.starts`: local refinements per parameter and direction (default 4).
    pub bound_starts: usize,
    /// `exactness.samples`: random states of the exactness report (default 200).
    pub exactness_samples: usize,
    /// `exactness.seed`: seed of those states (default 1).
    pub exactness_seed: u64,
    /// `reduce`: optional reduction of the automatic parameters (auto mode only).
    pub reduce: Option<ReduceSpec>,
}

/// `[scheduling] reduce = { method = "rank" | "pca" }`: how the automatic
/// parameters are reduced (see [`crate::reduce`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReduceMethod {
    /// `"rank"` (default): keep the `keep` parameters of largest influence on
    /// q̈ over the state box, freeze the others at their mid-range value.
    Rank,
    /// `"pca"`: principal components of the influence-weighted parameter
    /// samples (Kwiatkowski & Werner's PCA reduction); the new parameters are
    /// the projections on the `keep` leading directions.
    Pca,
}

/// `[scheduling] reduce = { keep = 3, method = "rank", samples = 4000, seed = 2 }`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReduceSpec {
    /// `keep`: number of parameters of the reduced model (1 ≤ keep ≤ 16).
    pub keep: usize,
    /// `method` (default `"rank"`).
    pub method: ReduceMethod,
    /// `samples`: random states (and torques) of the state box used to rank
    /// or to compute the principal directions, and again (fresh ones) to
    /// measure the reduction error (default 4000).
    pub samples: usize,
    /// `seed`: seed of those samples (default 2).
    pub seed: u64,
}

/// Builds `[scheduling]` for `n` joints; `input` is `model.input` (an
/// inertia-normalised model has nothing to schedule).
pub(super) fn build(
    ctx: &Ctx<'_>,
    rs: &RawScheduling,
    n: usize,
    input: InputScheme,
) -> Result<SchedulingSection> {
    let scheduling = section(ctx, rs, n)?;
    if input == InputScheme::InertiaNormalised {
        if matches!(scheduling.mode, SchedulingMode::User(_)) {
            return Err(ctx.err(
                "scheduling.mode",
                "must be \"auto\" with `model.input = \"inertia_normalised\"`: the model in the normalised input is constant (double integrators), there is nothing to write A(Φ), B(Φ) for",
            ));
        }
        if scheduling.reduce.is_some() {
            return Err(ctx.err(
                "scheduling.reduce",
                "does not apply with `model.input = \"inertia_normalised\"` (the model has no scheduling parameter to reduce)",
            ));
        }
    }
    Ok(scheduling)
}

fn section(ctx: &Ctx<'_>, rs: &RawScheduling, n: usize) -> Result<SchedulingSection> {
    let layout = VarLayout::new(n);
    let constant_tol = rs.constant_tol.unwrap_or(1e-9);
    if !(constant_tol > 0.0 && constant_tol < 1.0) {
        return Err(ctx.err(
            "scheduling.constant_tol",
            format!("must be in (0, 1), got {constant_tol}"),
        ));
    }
    let (bound_samples, bound_starts) = rs
        .bounds
        .as_ref()
        .map_or((None, None), |b| (b.samples, b.starts));
    let bound_samples = bound_samples.unwrap_or(20_000);
    if bound_samples < 2 {
        return Err(ctx.err(
            "scheduling.bounds.samples",
            format!("must be at least 2, got {bound_samples}"),
        ));
    }
    // Budgets are stored and looped over: bounded so that a typo
    // (`samples = 2000000000000`) is an error, not an out-of-memory abort.
    const MAX_BUDGET: usize = 10_000_000;
    let (ex_samples, ex_seed) = rs
        .exactness
        .as_ref()
        .map_or((None, None), |e| (e.samples, e.seed));
    for (key, v) in [
        ("scheduling.bounds.samples", Some(bound_samples)),
        ("scheduling.bounds.starts", bound_starts),
        ("scheduling.exactness.samples", ex_samples),
        (
            "scheduling.reduce.samples",
            rs.reduce.as_ref().and_then(|r| r.samples),
        ),
    ] {
        if let Some(v) = v.filter(|v| *v > MAX_BUDGET) {
            return Err(ctx.err(key, format!("at most {MAX_BUDGET} is supported, got {v}")));
        }
    }
    let mode = match rs.mode {
        RawMode::Auto => {
            for (k, present) in [
                ("param", !rs.param.is_empty()),
                ("a", rs.a.is_some()),
                ("b", rs.b.is_some()),
            ] {
                if present {
                    return Err(ctx.err(
                        format!("scheduling.{k}"),
                        "only allowed with mode = \"user\" (mode = \"auto\" derives the parameters and matrices)",
                    ));
                }
            }
            SchedulingMode::Auto
        }
        RawMode::User => {
            if rs.param.is_empty() {
                return Err(ctx.err(
                    "scheduling.param",
                    "mode = \"user\" needs at least one [[scheduling.param]]",
                ));
            }
            let mut params: Vec<ParamDef> = Vec::new();
            for (i, p) in rs.param.iter().enumerate() {
                let key = format!("scheduling.param[{i}].name");
                if !is_identifier(&p.name) {
                    return Err(ctx.err(
                        key,
                        format!("`{}` is not an identifier (letters, digits, `_`)", p.name),
                    ));
                }
                if layout.resolve(&p.name).is_ok() || p.name == "pi" {
                    return Err(ctx.err(
                        key,
                        format!("`{}` is already the name of a model quantity", p.name),
                    ));
                }
                if params.iter().any(|q| q.name == p.name) {
                    return Err(ctx.err(key, format!("parameter `{}` is defined twice", p.name)));
                }
                let ekey = format!("scheduling.param[{i}].expr");
                let compiled = Expr::compile(&p.expr, &mut |name| layout.resolve(name))
                    .map_err(|e| ctx.expr_err(&format!("{ekey} ({})", p.name), &p.expr, e))?;
                let bounds = match &p.bounds {
                    None => None,
                    Some(v) => {
                        let bkey = format!("scheduling.param[{i}].bounds");
                        let v = ctx.numbers(v, &bkey, 2, "[min, max]")?;
                        if v[0] > v[1] {
                            return Err(
                                ctx.err(bkey, format!("min {} is above max {}", v[0], v[1]))
                            );
                        }
                        Some([v[0], v[1]])
                    }
                };
                params.push(ParamDef {
                    name: p.name.clone(),
                    expr: p.expr.clone(),
                    compiled,
                    bounds,
                });
            }
            let np = params.len();
            let names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
            let mut resolve_entry = |name: &str| -> std::result::Result<usize, String> {
                if let Some(k) = names.iter().position(|p| p == name) {
                    return Ok(k);
                }
                match layout.resolve(name) {
                    Ok(s) if matches!(layout.block_of(s), Some(Block::Q | Block::Qd)) => Err(format!(
                        "`{name}` is a state variable; A and B entries are functions of the scheduling parameters ({}) and constants — define a parameter for it",
                        names.join(", ")
                    )),
                    Ok(s) => Ok(np + s),
                    Err(e) => Err(format!("{e}, or a parameter ({})", names.join(", "))),
                }
            };
            let mut matrix = |raw: &Option<Vec<Vec<RawQty>>>,
                              key: &str,
                              cols: usize|
             -> Result<Vec<Vec<Expr>>> {
                let Some(rows) = raw else {
                    return Err(ctx.err(
                        format!("scheduling.{key}"),
                        "missing key (required with mode = \"user\")",
                    ));
                };
                if rows.len() != 2 * n {
                    return Err(ctx.err(
                        format!("scheduling.{key}"),
                        format!(
                            "has {} rows, expected 2N = {} (state x = [qd; q], Eq. 3)",
                            rows.len(),
                            2 * n
                        ),
                    ));
                }
                let mut out = Vec::with_capacity(rows.len());
                for (i, row) in rows.iter().enumerate() {
                    if row.len() != cols {
                        return Err(ctx.err(
                            format!("scheduling.{key}[{i}]"),
                            format!("has {} columns, expected {cols}", row.len()),
                        ));
                    }
                    let mut r = Vec::with_capacity(cols);
                    for (j, e) in row.iter().enumerate() {
                        let ekey = format!("scheduling.{key}[{i}][{j}]");
                        r.push(match e {
                            RawQty::Num(v) if v.is_finite() => Expr::constant(*v),
                            RawQty::Num(v) => {
                                return Err(ctx.err(ekey, format!("{v} is not a finite number")))
                            }
                            RawQty::Str(s) => Expr::compile(s, &mut resolve_entry)
                                .map_err(|er| ctx.expr_err(&ekey, s, er))?,
                        });
                    }
                    out.push(r);
                }
                Ok(out)
            };
            let a = matrix(&rs.a, "a", 2 * n)?;
            let b = matrix(&rs.b, "b", n)?;
            SchedulingMode::User(UserScheduling { params, a, b })
        }
    };
    let reduce = match &rs.reduce {
        None => None,
        Some(r) => {
            if !matches!(mode, SchedulingMode::Auto) {
                return Err(ctx.err(
                    "scheduling.reduce",
                    "only allowed with mode = \"auto\" (a user embedding chooses its own parameters)",
                ));
            }
            if !(1..=crate::polytope::MAX_PARAMS.min(16)).contains(&r.keep) {
                return Err(ctx.err(
                    "scheduling.reduce.keep",
                    format!(
                        "must be in 1..={} (2^keep polytope vertices), got {}",
                        crate::polytope::MAX_PARAMS.min(16),
                        r.keep
                    ),
                ));
            }
            let samples = r.samples.unwrap_or(4000);
            if samples < 16 {
                return Err(ctx.err(
                    "scheduling.reduce.samples",
                    format!("must be at least 16, got {samples}"),
                ));
            }
            Some(ReduceSpec {
                keep: r.keep,
                method: match r.method {
                    Some(RawReduceMethod::Pca) => ReduceMethod::Pca,
                    Some(RawReduceMethod::Rank) | None => ReduceMethod::Rank,
                },
                samples,
                seed: r.seed.unwrap_or(2),
            })
        }
    };
    Ok(SchedulingSection {
        mode,
        constant_tol,
        max_vertices: rs.max_vertices.unwrap_or(64),
        bound_samples,
        bound_starts: bound_starts.unwrap_or(4),
        exactness_samples: ex_samples.unwrap_or(200),
        exactness_seed: ex_seed.unwrap_or(1),
        reduce,
    })
}

fn is_identifier(s: &str) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|x| x.is_ascii_alphanumeric() || x == '_')
}
