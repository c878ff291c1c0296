//! Bounds of functions over a box, with the point where each extreme is attained.
//!
//! Method: **dense sampling plus local refinement**. The box is sampled on a
//! full regular grid (endpoints included) when `k ≥ 3` points per varying
//! coordinate fit in the sample budget; otherwise on all box corners (when they
//! fit in half the budget) plus a Halton sequence filling the rest. From the
//! best `starts` samples of each function and direction (kept at least one
//! grid spacing apart) a **compass search** (coordinate pattern search: try
//! ±h along each coordinate, clamped to the box, halve h when no move
//! improves, stop below 1e-10 of the box width) refines the extreme. A smooth
//! interior extremum is thus found to rounding level once a sample lands in
//! its basin, which the dense grid makes likely; extremes on faces and corners
//! are hit exactly because moves are clamped to the box. This is not a
//! certificate (interval arithmetic would be): a narrow spike between grid
//! points can be missed.

use crate::error::Result;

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
    /// Points per varying coordinate, if a full grid was used.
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
    let k = if (k + 1).checked_pow(dv as u32).is_some_and(|p| p <= budget) { k + 1 } else { k };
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

fn first_primes(n: usize) -> Vec<usize> {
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

fn radical_inverse(mut i: usize, base: usize) -> f64 {
    let mut f = 1.0;
    let mut r = 0.0;
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r
}

/// Bounds of the `n_out` functions computed by `f(point, out)` over `[lo, hi]`.
///
/// `budget` dense samples, then `starts` compass searches per function and
/// direction. A NaN value counts as no improvement during refinement, and a
/// function that is NaN at every sample gets NaN bounds.
pub fn bound_functions(
    lo: &[f64],
    hi: &[f64],
    n_out: usize,
    budget: usize,
    starts: usize,
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> Result<()>,
) -> Result<(Vec<FunctionRange>, BoundStats)> {
    let d = lo.len();
    let (samples, grid) = dense_samples(lo, hi, budget);
    let mut values = vec![vec![0.0; n_out]; samples.len()];
    for (x, v) in samples.iter().zip(values.iter_mut()) {
        f(x, v)?;
    }
    let width: Vec<f64> = (0..d).map(|i| hi[i] - lo[i]).collect();
    let spacing = grid.map_or_else(|| 1.0 / (samples.len() as f64).powf(1.0 / d.max(1) as f64), |k| 1.0 / (k - 1) as f64);
    let mut out = Vec::with_capacity(n_out);
    let mut refine_evals = 0usize;
    let mut buf = vec![0.0; n_out];
    for m in 0..n_out {
        let mut ext = [None::<Extreme>, None::<Extreme>];
        for (dir, sign) in [(0usize, 1.0f64), (1, -1.0)] {
            // Objective to minimise: sign * f_m.
            let obj_of = |v: &[f64]| if v[m].is_nan() { f64::INFINITY } else { sign * v[m] };
            let mut order: Vec<usize> = (0..samples.len()).collect();
            order.sort_by(|&a, &b| obj_of(&values[a]).total_cmp(&obj_of(&values[b])));
            let mut chosen: Vec<usize> = Vec::new();
            for &i in &order {
                if chosen.len() >= starts.max(1) {
                    break;
                }
                let far = chosen.iter().all(|&c| {
                    (0..d).any(|k| width[k] > 0.0 && (samples[i][k] - samples[c][k]).abs() / width[k] > 0.5 * spacing)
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
                'outer: while evals < 20_000 {
                    let mut improved = false;
                    for k in 0..d {
                        if width[k] <= 0.0 {
                            continue;
                        }
                        for s in [1.0, -1.0] {
                            let old = x[k];
                            let xt = (old + s * h[k]).clamp(lo[k], hi[k]);
                            if xt == old {
                                continue;
                            }
                            x[k] = xt;
                            f(&x, &mut buf)?;
                            evals += 1;
                            let ft = obj_of(&buf);
                            if ft < fx {
                                fx = ft;
                                improved = true;
                                break;
                            }
                            x[k] = old;
                        }
                    }
                    if !improved {
                        let mut all_small = true;
                        for k in 0..d {
                            h[k] *= 0.5;
                            if width[k] > 0.0 && h[k] > 1e-10 * width[k] {
                                all_small = false;
                            }
                        }
                        if all_small {
                            break 'outer;
                        }
                    }
                }
                refine_evals += evals;
                if best.as_ref().is_none_or(|(bf, _)| fx < *bf) {
                    best = Some((fx, x));
                }
            }
            ext[dir] = best.map(|(v, p)| Extreme { value: sign * v, point: p });
        }
        let nan = || Extreme { value: f64::NAN, point: vec![f64::NAN; d] };
        let [mn, mx] = ext;
        out.push(FunctionRange { min: mn.unwrap_or_else(nan), max: mx.unwrap_or_else(nan) });
    }
    Ok((out, BoundStats { samples: samples.len(), grid_points: grid, refine_evals }))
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
