//! The joint-rotation kernels of the algorithms: `sin q`/`cos q` reuse, the
//! rotation `R·Rz(q)` of a revolute joint about its axis, and the products by
//! it, taken by their structure when the joint's fixed rotation is a signed
//! permutation (the same numbers as the full 3 × 3 products).

use crate::data::SinCos;
use crate::model::{JointModel, SignedPerm};
use nalgebra::{Matrix3, Vector3};

/// Brings `cache` to `(sin q_i, cos q_i)` of `q`, recomputing only the
/// joints whose angle changed (bit for bit), and returns it.
#[inline(always)]
pub(super) fn sin_cos<'c>(cache: &'c mut [SinCos], q: &[f64]) -> &'c [SinCos] {
    for (e, &qi) in cache.iter_mut().zip(q) {
        if e.q.to_bits() != qi.to_bits() {
            let (s, c) = qi.sin_cos();
            *e = SinCos { q: qi, s, c };
        }
    }
    cache
}

/// `rot · Rz(q)` with `(s, c) = (sin q, cos q)`.
#[inline(always)]
pub(super) fn rot_z(rot: &Matrix3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let c0 = rot.column(0);
    let c1 = rot.column(1);
    let c2 = rot.column(2);
    Matrix3::new(
        c0[0] * c + c1[0] * s,
        c1[0] * c - c0[0] * s,
        c2[0],
        c0[1] * c + c1[1] * s,
        c1[1] * c - c0[1] * s,
        c2[1],
        c0[2] * c + c1[2] * s,
        c1[2] * c - c0[2] * s,
        c2[2],
    )
}

/// `Rᵀ x`.
#[inline(always)]
pub(super) fn tmul(r: &Matrix3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    r.tr_mul(x)
}

/// The joint rotation `r = R_pl · Rz(q)` (parent ← body) of `jm` at
/// `(s, c) = (sin q, cos q)`, for its products with vectors; `r` is the full
/// matrix [`rot_z`] gives (read only when `R_pl` is not a signed
/// permutation).
///
/// When `R_pl` is a signed permutation `P` the products are taken by the
/// structure, `rᵀ x = Rz(q)ᵀ (Pᵀ x)` and `r x = P (Rz(q) x)`: every entry
/// of `r` is `±c`, `±s`, `±1` or `±0`, each dot product of the full product
/// has at most two non-zero terms, and those terms are the ones computed
/// here (a sign flip is exact, a sum of two terms commutes), so the result
/// equals the full product's (only the sign of an exact zero can differ)
/// for a fraction of the multiplications.
#[derive(Clone, Copy)]
pub(super) struct JointRot<'a> {
    pub jm: &'a JointModel,
    pub r: &'a Matrix3<f64>,
    pub s: f64,
    pub c: f64,
}

impl JointRot<'_> {
    /// `rᵀ x` (parent coordinates to body coordinates).
    #[inline(always)]
    pub(super) fn tmul(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = (self.s, self.c);
        match &self.jm.perm {
            Some(p) => {
                let y0 = p.sign[0] * x[p.idx[0]];
                let y1 = p.sign[1] * x[p.idx[1]];
                let y2 = p.sign[2] * x[p.idx[2]];
                Vector3::new(c * y0 + s * y1, c * y1 - s * y0, y2)
            }
            None => tmul(self.r, x),
        }
    }

    /// `r x` (body coordinates to parent coordinates).
    #[inline(always)]
    pub(super) fn mul(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let (s, c) = (self.s, self.c);
        match &self.jm.perm {
            Some(p) => {
                let u = [c * x.x - s * x.y, s * x.x + c * x.y, x.z];
                let mut out = Vector3::zeros();
                for j in 0..3 {
                    out[p.idx[j]] = p.sign[j] * u[j];
                }
                out
            }
            None => self.r * x,
        }
    }
}

/// `P · Rz(q)` for a signed permutation `P` at `(s, c) = (sin q, cos q)`:
/// the entries [`rot_z`] gives for `rot = P` (`±c`, `±s`, `±1`, `0`), set
/// directly.
#[inline(always)]
pub(super) fn perm_rot_z(p: &SignedPerm, s: f64, c: f64) -> Matrix3<f64> {
    let mut r = Matrix3::zeros();
    r[(p.idx[0], 0)] = p.sign[0] * c;
    r[(p.idx[1], 0)] = p.sign[1] * s;
    r[(p.idx[1], 1)] = p.sign[1] * c;
    r[(p.idx[0], 1)] = -(p.sign[0] * s);
    r[(p.idx[2], 2)] = p.sign[2];
    r
}

/// [`rotate_sym`] for `R = P · Rz(q)` (a signed permutation `P`, `(s, c) =
/// (sin q, cos q)`), by the structure: `R S Rᵀ = P (Rz S Rzᵀ) Pᵀ`. Every dot
/// product of the full computation has at most two non-zero terms, and
/// those are the products formed here, so the result equals
/// `rotate_sym(&perm_rot_z(p, s, c), s)` (only an exact zero's sign can
/// differ).
#[inline(always)]
pub(super) fn rotate_sym_perm(p: &SignedPerm, s: f64, c: f64, sm: &Matrix3<f64>) -> Matrix3<f64> {
    // The upper triangle, as rotate_sym reads it.
    let sym = |i: usize, j: usize| sm[(i.min(j), i.max(j))];
    // U = Rz S, row by row.
    let u: [[f64; 3]; 3] = [
        std::array::from_fn(|k| c * sym(0, k) - s * sym(1, k)),
        std::array::from_fn(|k| s * sym(0, k) + c * sym(1, k)),
        std::array::from_fn(|k| sym(2, k)),
    ];
    // K_ab = U_a · Rz_b (Rz's rows (c, −s, 0), (s, c, 0), (0, 0, 1)).
    let k = |a: usize, b: usize| match b {
        0 => u[a][0] * c - u[a][1] * s,
        1 => u[a][0] * s + u[a][1] * c,
        _ => u[a][2],
    };
    // Row i of P is sign[m] e_m for the m with idx[m] = i.
    let mut inv = [0usize; 3];
    for (m, &i) in p.idx.iter().enumerate() {
        inv[i] = m;
    }
    let mut out = Matrix3::zeros();
    for i in 0..3 {
        for j in i..3 {
            let (a, b) = (inv[i], inv[j]);
            let v = p.sign[a] * p.sign[b] * k(a, b);
            out[(i, j)] = v;
            out[(j, i)] = v;
        }
    }
    out
}

/// `rp · R_pl · Rz(q)` (forward kinematics step).
#[inline(always)]
pub(super) fn compose_rot(rp: &Matrix3<f64>, jm: &JointModel, s: f64, c: f64) -> Matrix3<f64> {
    let a = match &jm.perm {
        Some(p) => Matrix3::from_columns(&[
            rp.column(p.idx[0]) * p.sign[0],
            rp.column(p.idx[1]) * p.sign[1],
            rp.column(p.idx[2]) * p.sign[2],
        ]),
        None => rp * jm.rot,
    };
    rot_z(&a, s, c)
}

/// `R S Rᵀ` for a symmetric `S` (result exactly symmetric).
#[inline(always)]
pub(super) fn rotate_sym(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    // t = R S (rows of R times S), then (t Rᵀ)_ij = t_i · R_j for j ≥ i.
    let (r00, r01, r02) = (r[(0, 0)], r[(0, 1)], r[(0, 2)]);
    let (r10, r11, r12) = (r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let (r20, r21, r22) = (r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let (s00, s01, s02, s11, s12, s22) = (
        s[(0, 0)],
        s[(0, 1)],
        s[(0, 2)],
        s[(1, 1)],
        s[(1, 2)],
        s[(2, 2)],
    );
    let t00 = r00 * s00 + r01 * s01 + r02 * s02;
    let t01 = r00 * s01 + r01 * s11 + r02 * s12;
    let t02 = r00 * s02 + r01 * s12 + r02 * s22;
    let t10 = r10 * s00 + r11 * s01 + r12 * s02;
    let t11 = r10 * s01 + r11 * s11 + r12 * s12;
    let t12 = r10 * s02 + r11 * s12 + r12 * s22;
    let t20 = r20 * s00 + r21 * s01 + r22 * s02;
    let t21 = r20 * s01 + r21 * s11 + r22 * s12;
    let t22 = r20 * s02 + r21 * s12 + r22 * s22;
    let m00 = t00 * r00 + t01 * r01 + t02 * r02;
    let m01 = t00 * r10 + t01 * r11 + t02 * r12;
    let m02 = t00 * r20 + t01 * r21 + t02 * r22;
    let m11 = t10 * r10 + t11 * r11 + t12 * r12;
    let m12 = t10 * r20 + t11 * r21 + t12 * r22;
    let m22 = t20 * r20 + t21 * r21 + t22 * r22;
    Matrix3::new(m00, m01, m02, m01, m11, m12, m02, m12, m22)
}
