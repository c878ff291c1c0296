//! Bounds of functions over a box, with the point where each extreme is attained.
//!
//! Method: **probing + dense sampling + local refinement** (see
//! [`bound_functions`]). Probing finds the coordinates in which a function is
//! constant or affine (Coriolis-type parameters are linear in q̇); those are
//! enumerated at their bounds, which is exact for multi-affine dependence. The
//! remaining coordinates are sampled on a full regular grid (endpoints
//! included) when `k ≥ 3` points per coordinate fit in the budget, otherwise on
//! the box corners plus a Halton sequence. From the best samples a **compass
//! search** (coordinate pattern search: ±h along each coordinate, clamped to
//! the box, h halved when no move improves, stop below 1e-10 of the width)
//! refines each extreme. A smooth interior extremum is found to rounding level
//! once a sample lands in its basin; extremes on faces and corners are hit
//! exactly since moves are clamped to the box. This is not a certificate
//! (interval arithmetic would be): a narrow spike between grid points can be
//! missed, which the exactness report's `clamped_samples` would reveal.

use crate::error::Result;

/// A vector function evaluated at a point of the box: `f(point, out)`.
pub type EvalFn<'a> = dyn FnMut(&[f64], &mut [f64]) -> Result<()> + 'a;

/// One extreme: its value and the point of the box where it is attained.
#[derive(Debug, Clone, PartialEq)]
pub struct Extreme {
    /// The function value.
    pub value: f64,
    /// The point (e.g. the state `[q̇; q]`).
    pub point: Vec<f64>,
}

/// The range of one function over the box.
#[derive(Debug, Clone, PartialEq)]
pub struct FunctionRange {
    /// The minimum and where.
    pub min: Extreme,
    /// The maximum and where.
    pub max: Extreme,
}

/// What the bounding did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoundStats {
    /// Dense samples evaluated.
    pub samples: usize,
    /// Points per general coordinate of the finest full grid used (None: no
    /// group used a full grid).
    pub grid_points: Option<usize>,
    /// Evaluations spent in the local refinement.
    pub refine_evals: usize,
}

/// The dense sample set of the box `[lo, hi]` with about `budget` points.
pub fn dense_samples(lo: &[f64], hi: &[f64], budget: usize) -> (Vec<Vec<f64>>, Option<usize>) {
    let d = lo.len();
    let vary: Vec<usize> = (0..d).filter(|&i| hi[i] > lo[i]).collect();
    let dv = vary.len();
    let base: Vec<f64> = lo.to_vec();
    if dv == 0 {
        return (vec![base], None);
    }
    let k = (budget as f64).powf(1.0 / dv as f64).floor() as usize;
    // Guard against floating error in the root (e.g. 8000^(1/3) = 19.99…).
    let k = if (k + 1).checked_pow(dv as u32).is_some_and(|p| p <= budget) {
        k + 1
    } else {
        k
    };
    if k >= 3 {
        let total = k.pow(dv as u32);
        let mut out = Vec::with_capacity(total);
        for idx in 0..total {
            let mut x = base.clone();
            let mut r = idx;
            for &i in &vary {
                let t = (r % k) as f64 / (k - 1) as f64;
                r /= k;
                x[i] = lo[i] + t * (hi[i] - lo[i]);
            }
            out.push(x);
        }
        return (out, Some(k));
    }
    let mut out = Vec::with_capacity(budget);
    if dv < 30 && (1usize << dv) <= budget / 2 {
        for c in 0..(1usize << dv) {
            let mut x = base.clone();
            for (b, &i) in vary.iter().enumerate() {
                x[i] = if (c >> b) & 1 == 1 { hi[i] } else { lo[i] };
            }
            out.push(x);
        }
    }
    let primes = first_primes(dv);
    let mut s = 1usize;
    while out.len() < budget {
        let mut x = base.clone();
        for (b, &i) in vary.iter().enumerate() {
            x[i] = lo[i] + radical_inverse(s, primes[b]) * (hi[i] - lo[i]);
        }
        out.push(x);
        s += 1;
    }
    (out, None)
}

/// The first `n` primes (the bases of an `n`-dimensional Halton sequence).
pub fn first_primes(n: usize) -> Vec<usize> {
    let mut p = Vec::with_capacity(n);
    let mut c = 2usize;
    while p.len() < n {
        if p.iter().all(|q| c % q != 0) {
            p.push(c);
        }
        c += 1;
    }
    p
}

/// The radical inverse of `i` in base `base`, in [0, 1): coordinate `i` of
/// the one-dimensional Halton (van der Corput) sequence.
pub fn radical_inverse(mut i: usize, base: usize) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r
}

/// How a function depends on one coordinate, from probing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Dependence {
    /// Not at all (within tolerance).
    Constant,
    /// Affinely: extremes at the coordinate's bounds.
    Affine,
    /// Otherwise.
    General,
}

/// Probes each function's dependence on each coordinate at Halton points.
fn probe(
    lo: &[f64],
    hi: &[f64],
    n_out: usize,
    f: &mut EvalFn<'_>,
) -> Result<(Vec<Vec<Dependence>>, usize)> {
    let d = lo.len();
    let n_probe = 24;
    let primes = first_primes(d.max(1));
    let mut dep = vec![vec![Dependence::Constant; d]; n_out];
    let mut evals = 0;
    let fracs = [0.0, 1.0, 0.5, 0.25, 0.8];
    let mut vals = vec![vec![0.0; n_out]; fracs.len()];
    for p in 0..n_probe {
        let base: Vec<f64> = (0..d)
            .map(|i| lo[i] + radical_inverse(p + 7, primes[i]) * (hi[i] - lo[i]))
            .collect();
        for k in 0..d {
            if hi[k] <= lo[k] {
                continue;
            }
            let mut x = base.clone();
            for (t, v) in fracs.iter().zip(vals.iter_mut()) {
                x[k] = lo[k] + t * (hi[k] - lo[k]);
                f(&x, v)?;
                evals += 1;
            }
            for m in 0..n_out {
                let y: Vec<f64> = vals.iter().map(|v| v[m]).collect();
                let scale = y.iter().fold(f64::MIN_POSITIVE, |a, b| a.max(b.abs()));
                let tol = 1e-9 * scale;
                let constant = y.iter().all(|v| (v - y[0]).abs() <= tol);
                let affine = fracs
                    .iter()
                    .zip(&y)
                    .all(|(t, v)| (v - ((1.0 - t) * y[0] + t * y[1])).abs() <= tol);
                let now = if !y.iter().all(|v| v.is_finite()) {
                    Dependence::General
                } else if constant {
                    Dependence::Constant
                } else if affine {
                    Dependence::Affine
                } else {
                    Dependence::General
                };
                let cur = &mut dep[m][k];
                *cur = match (*cur, now) {
                    (Dependence::General, _) | (_, Dependence::General) => Dependence::General,
                    (Dependence::Affine, _) | (_, Dependence::Affine) => Dependence::Affine,
                    _ => Dependence::Constant,
                };
            }
        }
    }
    Ok((dep, evals))
}

/// Bounds of the `n_out` functions computed by `f(point, out)` over `[lo, hi]`.
///
/// 1. **Probing**: at 24 Halton points each coordinate is varied alone; a
///    function is classed, per coordinate, as constant, affine, or general
///    (tolerance 1e-9 of its magnitude). A function affine in each of a set
///    of coordinates (e.g. `C21·q̇₁` in `q̇₁`, any Coriolis entry in `q̇`) is
///    multi-affine in them, so for any value of the other coordinates its
///    extremes over those coordinates lie at their bounds.
/// 2. **Dense sampling**, per group of functions with the same classes: the
///    affine coordinates take all combinations of their two bounds (when
///    `2^|S|` ≤ budget/4; else they are sampled like general ones), the
///    general ones a full grid (or corners + Halton, see [`dense_samples`])
///    with the rest of the budget, constant ones their midpoint.
/// 3. **Refinement**: from the best `starts` samples per function and
///    direction (kept a grid spacing apart), a compass search over the
///    general coordinates, which also tries flipping each affine coordinate
///    to its other bound.
///
/// A NaN value counts as no improvement; a function NaN everywhere gets NaN
/// bounds.
pub fn bound_functions(
    lo: &[f64],
    hi: &[f64],
    n_out: usize,
    budget: usize,
    starts: usize,
    f: &mut EvalFn<'_>,
) -> Result<(Vec<FunctionRange>, BoundStats)> {
    let d = lo.len();
    let (dep, probe_evals) = probe(lo, hi, n_out, f)?;
    // Group functions by their dependence signature.
    let mut groups: Vec<(Vec<Dependence>, Vec<usize>)> = Vec::new();
    for (m, sig) in dep.iter().enumerate() {
        match groups.iter_mut().find(|(s, _)| s == sig) {
            Some((_, members)) => members.push(m),
            None => groups.push((sig.clone(), vec![m])),
        }
    }
    let nan = || Extreme {
        value: f64::NAN,
        point: vec![f64::NAN; d],
    };
    let mut out: Vec<FunctionRange> = (0..n_out)
        .map(|_| FunctionRange {
            min: nan(),
            max: nan(),
        })
        .collect();
    let mut total_samples = 0usize;
    let mut grid_points = None;
    let mut refine_evals = probe_evals;
    let mut buf = vec![0.0; n_out];
    for (sig, members) in &groups {
        let affine: Vec<usize> = (0..d).filter(|&k| sig[k] == Dependence::Affine).collect();
        let enumerate_affine = affine.len() < 30 && (1usize << affine.len()) <= (budget / 4).max(1);
        let general: Vec<usize> = (0..d)
            .filter(|&k| {
                sig[k] == Dependence::General || (sig[k] == Dependence::Affine && !enumerate_affine)
            })
            .collect();
        let discrete: Vec<usize> = if enumerate_affine {
            affine.clone()
        } else {
            vec![]
        };
        let n_corner = 1usize << discrete.len();
        // Dense samples over the general coordinates (others at their midpoint).
        let mid: Vec<f64> = (0..d).map(|i| 0.5 * (lo[i] + hi[i])).collect();
        let glo: Vec<f64> = (0..d)
            .map(|i| if general.contains(&i) { lo[i] } else { mid[i] })
            .collect();
        let ghi: Vec<f64> = (0..d)
            .map(|i| if general.contains(&i) { hi[i] } else { mid[i] })
            .collect();
        let (base, grid) = dense_samples(&glo, &ghi, (budget / n_corner).max(1));
        grid_points = grid_points.max(grid);
        let mut samples = Vec::with_capacity(base.len() * n_corner);
        for b in &base {
            for c in 0..n_corner {
                let mut x = b.clone();
                for (bit, &k) in discrete.iter().enumerate() {
                    x[k] = if (c >> bit) & 1 == 1 { hi[k] } else { lo[k] };
                }
                samples.push(x);
            }
        }
        let mut values = vec![vec![0.0; n_out]; samples.len()];
        for (x, v) in samples.iter().zip(values.iter_mut()) {
            f(x, v)?;
        }
        total_samples += samples.len();
        let width: Vec<f64> = (0..d).map(|i| hi[i] - lo[i]).collect();
        let spacing = grid.map_or_else(
            || 1.0 / (base.len() as f64).powf(1.0 / general.len().max(1) as f64),
            |k| 1.0 / (k - 1) as f64,
        );
        for &m in members {
            let mut ext = [None::<Extreme>, None::<Extreme>];
            for (dir, sign) in [(0usize, 1.0f64), (1, -1.0)] {
                let obj_of = |v: &[f64]| {
                    if v[m].is_nan() {
                        f64::INFINITY
                    } else {
                        sign * v[m]
                    }
                };
                let mut order: Vec<usize> = (0..samples.len()).collect();
                order.sort_by(|&a, &b| obj_of(&values[a]).total_cmp(&obj_of(&values[b])));
                let mut chosen: Vec<usize> = Vec::new();
                for &i in &order {
                    if chosen.len() >= starts.max(1) {
                        break;
                    }
                    let far = chosen.iter().all(|&c| {
                        discrete.iter().any(|&k| samples[i][k] != samples[c][k])
                            || general.iter().any(|&k| {
                                (samples[i][k] - samples[c][k]).abs() / width[k] > 0.5 * spacing
                            })
                    });
                    if far {
                        chosen.push(i);
                    }
                }
                let mut best: Option<(f64, Vec<f64>)> = None;
                for &c in &chosen {
                    let f0 = obj_of(&values[c]);
                    if !f0.is_finite() {
                        continue;
                    }
                    let mut x = samples[c].clone();
                    let mut fx = f0;
                    let mut h: Vec<f64> = width.iter().map(|w| w * spacing * 0.5).collect();
                    let mut evals = 0usize;
                    // Moves coordinate k of x to xt and keeps the move if it
                    // improves the objective fx (else puts x[k] back).
                    let mut probe = |x: &mut Vec<f64>,
                                     k: usize,
                                     xt: f64,
                                     fx: &mut f64,
                                     evals: &mut usize|
                     -> Result<bool> {
                        let old = x[k];
                        x[k] = xt;
                        f(x, &mut buf)?;
                        *evals += 1;
                        let ft = obj_of(&buf);
                        if ft < *fx {
                            *fx = ft;
                            Ok(true)
                        } else {
                            x[k] = old;
                            Ok(false)
                        }
                    };
                    while evals < 20_000 {
                        let mut improved = false;
                        for &k in &discrete {
                            let xt = if x[k] == lo[k] { hi[k] } else { lo[k] };
                            improved |= probe(&mut x, k, xt, &mut fx, &mut evals)?;
                        }
                        for &k in &general {
                            for s in [1.0, -1.0] {
                                let xt = (x[k] + s * h[k]).clamp(lo[k], hi[k]);
                                if xt == x[k] {
                                    continue;
                                }
                                if probe(&mut x, k, xt, &mut fx, &mut evals)? {
                                    improved = true;
                                    break;
                                }
                            }
                        }
                        if !improved {
                            let mut all_small = true;
                            for &k in &general {
                                h[k] *= 0.5;
                                if h[k] > 1e-10 * width[k] {
                                    all_small = false;
                                }
                            }
                            if all_small {
                                break;
                            }
                        }
                    }
                    refine_evals += evals;
                    if best.as_ref().is_none_or(|(bf, _)| fx < *bf) {
                        best = Some((fx, x));
                    }
                }
                ext[dir] = best.map(|(v, p)| Extreme {
                    value: sign * v,
                    point: p,
                });
            }
            let [mn, mx] = ext;
            out[m] = FunctionRange {
                min: mn.unwrap_or_else(nan),
                max: mx.unwrap_or_else(nan),
            };
        }
    }
    Ok((
        out,
        BoundStats {
            samples: total_samples,
            grid_points,
            refine_evals,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_interior_and_boundary_extremes() {
        // f0 has an interior max at (0.3, -0.2) between grid points; f1 = x*y, corner extremes.
        let mut f = |x: &[f64], o: &mut [f64]| {
            o[0] = -((x[0] - 0.3).powi(2) + 2.0 * (x[1] + 0.2).powi(2)) + 1.0;
            o[1] = x[0] * x[1];
            Ok(())
        };
        let (r, st) = bound_functions(&[-1.0, -1.0], &[1.0, 1.0], 2, 100, 3, &mut f).unwrap();
        assert_eq!(st.grid_points, Some(10));
        assert!((r[0].max.value - 1.0).abs() < 1e-15, "{:?}", r[0].max);
        assert!((r[0].max.point[0] - 0.3).abs() < 1e-7);
        assert!((r[0].min.value - (1.0 - 1.69 - 2.0 * 1.44)).abs() < 1e-12);
        assert_eq!(r[1].max.value, 1.0);
        assert_eq!(r[1].min.value, -1.0);
    }

    #[test]
    fn halton_for_high_dimension() {
        let lo = vec![0.0; 8];
        let hi = vec![1.0; 8];
        let (s, g) = dense_samples(&lo, &hi, 1000);
        assert_eq!(g, None);
        assert_eq!(s.len(), 1000);
        assert!(s.iter().take(256).any(|x| x.iter().all(|v| *v == 1.0)));
    }
}
