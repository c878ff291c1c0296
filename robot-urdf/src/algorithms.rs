//! The dynamics and kinematics algorithms (free functions over [`Model`] and [`Data`]).
//!
//! Conventions: spatial vectors are written (angular, linear). The RNEA runs in
//! body frames (Featherstone's recursive Newton–Euler); the CRBA, the gravity
//! torques, the Coriolis matrix and the Jacobians run in base-frame coordinates
//! with spatial quantities taken at the base origin, so composite inertias are
//! plain sums. None of these functions allocates.

use crate::data::{Data, SinCos, WorldScratch};
use crate::error::{Error, Result};
use crate::model::{JointModel, Model, SignedPerm};
use lpv_linalg::cholesky;
use nalgebra::{DMatrix, DVector, IsometryMatrix3, Matrix3, Rotation3, Translation3, Vector3};

#[inline(always)]
fn check_len(what: &'static str, x: &[f64], n: usize) -> Result<()> {
    if x.len() != n {
        return Err(Error::Dimension {
            what,
            expected: n,
            got: x.len(),
        });
    }
    Ok(())
}

#[inline(always)]
fn check_data(model: &Model, data: &Data) -> Result<()> {
    if data.nv != model.nv {
        return Err(Error::Dimension {
            what: "data (built for another model)",
            expected: model.nv,
            got: data.nv,
        });
    }
    Ok(())
}

/// Brings `cache` to `(sin q_i, cos q_i)` of `q`, recomputing only the
/// joints whose angle changed (bit for bit), and returns it.
#[inline(always)]
fn sin_cos<'c>(cache: &'c mut [SinCos], q: &[f64]) -> &'c [SinCos] {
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
fn rot_z(rot: &Matrix3<f64>, s: f64, c: f64) -> Matrix3<f64> {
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
fn tmul(r: &Matrix3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
    r.tr_mul(x)
}

/// `rᵀ x` for the joint rotation `r = R_pl · Rz(q)` (parent ← body) of `jm`
/// at `(s, c) = (sin q, cos q)`; `r` is the full matrix [`rot_z`] gives.
///
/// When `R_pl` is a signed permutation `P` this is `Rz(q)ᵀ (Pᵀ x)`: every
/// entry of `r` is `±c`, `±s`, `±1` or `±0`, each dot product of the full
/// product has at most two non-zero terms, and those terms are the ones
/// computed here (a sign flip is exact, a sum of two terms commutes), so the
/// result equals the full product's (only the sign of an exact zero can
/// differ) for a fraction of the multiplications.
#[inline(always)]
fn joint_tmul(jm: &JointModel, r: &Matrix3<f64>, s: f64, c: f64, x: &Vector3<f64>) -> Vector3<f64> {
    match &jm.perm {
        Some(p) => {
            let y0 = p.sign[0] * x[p.idx[0]];
            let y1 = p.sign[1] * x[p.idx[1]];
            let y2 = p.sign[2] * x[p.idx[2]];
            Vector3::new(c * y0 + s * y1, c * y1 - s * y0, y2)
        }
        None => tmul(r, x),
    }
}

/// `r x` for the joint rotation of [`joint_tmul`] (same argument: with a
/// signed permutation `P`, `P (Rz(q) x)`, equal to the full product).
#[inline(always)]
fn joint_mul(jm: &JointModel, r: &Matrix3<f64>, s: f64, c: f64, x: &Vector3<f64>) -> Vector3<f64> {
    match &jm.perm {
        Some(p) => {
            let u = [c * x.x - s * x.y, s * x.x + c * x.y, x.z];
            let mut out = Vector3::zeros();
            for j in 0..3 {
                out[p.idx[j]] = p.sign[j] * u[j];
            }
            out
        }
        None => r * x,
    }
}

/// `P · Rz(q)` for a signed permutation `P` at `(s, c) = (sin q, cos q)`:
/// the entries [`rot_z`] gives for `rot = P` (`±c`, `±s`, `±1`, `0`), set
/// directly.
#[inline(always)]
fn perm_rot_z(p: &SignedPerm, s: f64, c: f64) -> Matrix3<f64> {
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
fn rotate_sym_perm(p: &SignedPerm, s: f64, c: f64, sm: &Matrix3<f64>) -> Matrix3<f64> {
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
fn compose_rot(rp: &Matrix3<f64>, jm: &JointModel, s: f64, c: f64) -> Matrix3<f64> {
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
fn rotate_sym(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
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

/// Recursive Newton–Euler algorithm in body frames.
///
/// Writes `out[i] = τ_i` for the motion `(q, q̇, q̈)`; with `gravity_on`, the
/// base is given the acceleration `−g` (gravity included).
fn rnea_impl(
    model: &Model,
    local: &mut [crate::data::LocalScratch],
    sincos: &mut [SinCos],
    q: &[f64],
    qd: &[f64],
    qdd: Option<&[f64]>,
    out: &mut [f64],
) {
    let n = model.nv;
    let g = model.gravity;
    let mut wp = Vector3::zeros();
    let mut vp = Vector3::zeros();
    let mut dwp = Vector3::zeros();
    let mut dvp = -g;
    let joints = &model.joints[..n];
    let bodies = &model.bodies[1..=n];
    let local = &mut local[..n];
    let sc = &sin_cos(sincos, q)[..n];
    for i in 0..n {
        let jm: &JointModel = &joints[i];
        let b = &bodies[i];
        let (s, c) = (sc[i].s, sc[i].c);
        // The full rotation only without a signed permutation (see joint_tmul).
        let r = if jm.perm.is_some() {
            Matrix3::identity()
        } else {
            rot_z(&jm.rot, s, c)
        };
        let p = &jm.trans;
        let qdi = qd[i];
        let qddi = match qdd {
            Some(a) => a[i],
            None => 0.0,
        };
        let (w, v, dw, dv, fa, fl) = if i == 0 && jm.perm.is_some() {
            // The first body, its parent the base at rest (wp = vp = dwp = 0):
            // the general lines below with their products by those zeros
            // dropped (the same numbers; see the test against the full path).
            let w = Vector3::new(0.0, 0.0, qdi);
            let dw = Vector3::new(0.0, 0.0, qddi);
            let dv = joint_tmul(jm, &r, s, c, &dvp);
            let m = b.mass;
            let hl = Vector3::new(-(b.com.y * qdi) * m, (b.com.x * qdi) * m, 0.0);
            let ha = b.inertia.column(2) * qdi + b.com.cross(&hl);
            let al = Vector3::new(
                (dv.x - b.com.y * qddi) * m,
                (dv.y + b.com.x * qddi) * m,
                dv.z * m,
            );
            let aa = b.inertia.column(2) * qddi + b.com.cross(&al);
            let fa = aa + Vector3::new(-(qdi * ha.y), qdi * ha.x, 0.0);
            let fl = al + Vector3::new(-(qdi * hl.y), qdi * hl.x, 0.0);
            (w, Vector3::zeros(), dw, dv, fa, fl)
        } else {
            let mut w = joint_tmul(jm, &r, s, c, &wp);
            let v = joint_tmul(jm, &r, s, c, &(vp - p.cross(&wp)));
            w.z += qdi;
            let mut dw = joint_tmul(jm, &r, s, c, &dwp);
            let mut dv = joint_tmul(jm, &r, s, c, &(dvp - p.cross(&dwp)));
            dw.x += w.y * qdi;
            dw.y -= w.x * qdi;
            dw.z += qddi;
            dv.x += v.y * qdi;
            dv.y -= v.x * qdi;
            // Momentum and rate: I v, I a.
            let hl = (v - b.com.cross(&w)) * b.mass;
            let ha = b.inertia * w + b.com.cross(&hl);
            let al = (dv - b.com.cross(&dw)) * b.mass;
            let aa = b.inertia * dw + b.com.cross(&al);
            let fa = aa + w.cross(&ha) + v.cross(&hl);
            let fl = al + w.cross(&hl);
            (w, v, dw, dv, fa, fl)
        };
        let ls = &mut local[i];
        ls.rot = r;
        ls.s = s;
        ls.c = c;
        ls.fa = fa;
        ls.fl = fl;
        wp = w;
        vp = v;
        dwp = dw;
        dvp = dv;
    }
    let out = &mut out[..n];
    for i in (0..n).rev() {
        let (fa, fl) = (local[i].fa, local[i].fl);
        out[i] = fa.z;
        if i > 0 {
            let ls = &local[i];
            let jm = &joints[i];
            let p = &jm.trans;
            let flp = joint_mul(jm, &ls.rot, ls.s, ls.c, &fl);
            let fap = joint_mul(jm, &ls.rot, ls.s, ls.c, &fa) + p.cross(&flp);
            let prev = &mut local[i - 1];
            prev.fa += fap;
            prev.fl += flp;
        }
    }
}

/// `n(q, q̇)` into `data.nle`: the RNEA with `q̈ = 0`.
#[inline(always)]
fn nle_into(model: &Model, data: &mut Data, q: &[f64], qd: &[f64]) {
    let out = data.nle.as_mut_slice();
    rnea_impl(model, &mut data.local, &mut data.sincos, q, qd, None, out);
}

/// Inverse dynamics by the recursive Newton–Euler algorithm:
/// `τ = M(q) q̈ + C(q, q̇) q̇ + G(q)` (Eq. 1), gravity from [`Model::gravity`].
///
/// `q` in rad, `qd` in rad/s, `qdd` in rad/s², each of length `N`; the result
/// (N·m) is written to `data.tau()`.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_len("qd", qd, model.nv)?;
    check_len("qdd", qdd, model.nv)?;
    rnea_impl(
        model,
        &mut data.local,
        &mut data.sincos,
        q,
        qd,
        Some(qdd),
        data.tau.as_mut_slice(),
    );
    Ok(&data.tau)
}

/// Nonlinear effects `n(q, q̇) = C(q, q̇) q̇ + G(q)` (Coriolis, centrifugal and
/// gravity torques, N·m): the RNEA with `q̈ = 0`. Written to `data.nle()`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_len("qd", qd, model.nv)?;
    nle_into(model, data, q, qd);
    Ok(&data.nle)
}

/// Forward kinematics of the internal frames into `world` (rotation, position,
/// motion subspace `S = (z, pos × z)`).
#[inline(always)]
fn world_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    let n = model.nv;
    let joints = &model.joints[..n];
    let world = &mut data.world[..n];
    let sc = &sin_cos(&mut data.sincos, q)[..n];
    let mut rp = Matrix3::identity();
    let mut pp = Vector3::zeros();
    for i in 0..n {
        let jm = &joints[i];
        // The first joint hangs from the base (rp = 1, pp = 0): its rotation
        // and position are those of compose_rot and `rp · t + pp`, set
        // directly (the products by 1 and 0 are exact).
        let (r, p) = match (i, &jm.perm) {
            (0, Some(perm)) => (perm_rot_z(perm, sc[i].s, sc[i].c), jm.trans),
            (0, None) => (compose_rot(&rp, jm, sc[i].s, sc[i].c), jm.trans),
            _ => (compose_rot(&rp, jm, sc[i].s, sc[i].c), rp * jm.trans + pp),
        };
        let ws = &mut world[i];
        ws.z = r.column(2).into();
        ws.l = p.cross(&ws.z);
        ws.rot = r;
        ws.pos = p;
        rp = r;
        pp = p;
    }
}

/// Body inertias about the base origin (mass, first moment, rotational inertia).
#[inline(always)]
fn world_inertias(model: &Model, sincos: &[SinCos], world: &mut [WorldScratch]) {
    let n = model.nv;
    for (i, (ws, b)) in world[..n].iter_mut().zip(&model.bodies[1..=n]).enumerate() {
        // The first body's rotation is `P · Rz(q₀)` when its joint's is a
        // signed permutation (world_kinematics): applied by its structure.
        let (c, ic) = match (i, &model.joints[0].perm) {
            (0, Some(p)) => {
                let (s, co) = (sincos[0].s, sincos[0].c);
                (
                    joint_mul(&model.joints[0], &ws.rot, s, co, &b.com) + ws.pos,
                    rotate_sym_perm(p, s, co, &b.inertia),
                )
            }
            _ => (ws.rot * b.com + ws.pos, rotate_sym(&ws.rot, &b.inertia)),
        };
        let m = b.mass;
        let cc = c.norm_squared();
        let mut io = ic;
        io[(0, 0)] += m * (cc - c.x * c.x);
        io[(1, 1)] += m * (cc - c.y * c.y);
        io[(2, 2)] += m * (cc - c.z * c.z);
        let xy = m * c.x * c.y;
        let xz = m * c.x * c.z;
        let yz = m * c.y * c.z;
        io[(0, 1)] -= xy;
        io[(1, 0)] -= xy;
        io[(0, 2)] -= xz;
        io[(2, 0)] -= xz;
        io[(1, 2)] -= yz;
        io[(2, 1)] -= yz;
        ws.m = m;
        ws.h = c * m;
        ws.io = io;
    }
}

/// Composite inertias (sums from the tip down).
#[inline(always)]
fn composite_inertias(world: &mut [WorldScratch]) {
    let n = world.len();
    if n == 0 {
        return;
    }
    world[n - 1].cm = world[n - 1].m;
    world[n - 1].ch = world[n - 1].h;
    world[n - 1].cio = world[n - 1].io;
    for i in (0..n - 1).rev() {
        let (a, b) = world.split_at_mut(i + 1);
        let next = &b[0];
        let ws = &mut a[i];
        ws.cm = ws.m + next.cm;
        ws.ch = ws.h + next.ch;
        ws.cio = ws.io + next.cio;
    }
}

/// `I x` for the inertia `(m, h, I_O)` and the motion `x = (xa, xl)`:
/// `(I_O xa + h × xl, m xl − h × xa)`.
#[inline(always)]
fn inertia_apply(
    m: f64,
    h: &Vector3<f64>,
    io: &Matrix3<f64>,
    xa: &Vector3<f64>,
    xl: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    (io * xa + h.cross(xl), xl * m - h.cross(xa))
}

/// Joint-space mass matrix `M(q)` (Eq. 1) by the composite-rigid-body
/// algorithm, in kg·m², written to `data.mass_matrix()` (full, symmetric).
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> Result<&'d DMatrix<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    world_inertias(model, &data.sincos, &mut data.world);
    composite_inertias(&mut data.world[..n]);
    let world = &data.world[..n];
    let mm = &mut data.mass_matrix;
    for i in 0..n {
        let wi = &world[i];
        let (fa, fl) = inertia_apply(wi.cm, &wi.ch, &wi.cio, &wi.z, &wi.l);
        for (j, wj) in world[..=i].iter().enumerate() {
            let v = wj.z.dot(&fa) + wj.l.dot(&fl);
            mm[(i, j)] = v;
            mm[(j, i)] = v;
        }
    }
    Ok(&data.mass_matrix)
}

/// Gravity torques `G(q)` (Eq. 1), N·m, for the model's gravity: written to
/// `data.gravity_torque()`. Equal to the RNEA at `q̇ = q̈ = 0`.
///
/// Body-frame recursion: gravity is carried down the chain (`g_i = R_iᵀ g_{i−1}`),
/// composite masses and first moments back up; `G_i = e_z · (h_i × (−g_i))` with
/// `h_i` the first moment of bodies `i…N` about joint `i`.
pub fn gravity<'d>(model: &Model, data: &'d mut Data, q: &[f64]) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    let n = model.nv;
    let joints = &model.joints[..n];
    let bodies = &model.bodies[1..=n];
    let local = &mut data.local[..n];
    let sc = &sin_cos(&mut data.sincos, q)[..n];
    let mut g = model.gravity;
    for i in 0..n {
        let (s, c) = (sc[i].s, sc[i].c);
        let jm = &joints[i];
        let r = rot_z(&jm.rot, s, c);
        g = tmul(&r, &g);
        let ls = &mut local[i];
        ls.rot = r;
        ls.fa = g;
    }
    let out = &mut data.gravity_torque.as_mut_slice()[..n];
    let mut cm = 0.0;
    let mut h = Vector3::zeros();
    for i in (0..n).rev() {
        let b = &bodies[i];
        if i + 1 < n {
            // Move the composite of bodies i+1… into frame i.
            h = local[i + 1].rot * h + joints[i + 1].trans * cm;
        }
        cm += b.mass;
        h += b.com * b.mass;
        let gi = &local[i].fa;
        out[i] = h.y * gi.x - h.x * gi.y;
    }
    Ok(&data.gravity_torque)
}

/// Velocities, `Ṡ`, and the per-body Coriolis blocks for velocity `qd`, then the
/// composites. Needs `world_kinematics` and `world_inertias` done.
#[inline(always)]
fn coriolis_prepare(world: &mut [WorldScratch], qd: &[f64]) {
    let n = world.len();
    let mut va = Vector3::zeros();
    let mut vl = Vector3::zeros();
    for i in 0..n {
        let ws = &mut world[i];
        let qdi = qd[i];
        va += ws.z * qdi;
        vl += ws.l * qdi;
        ws.wa = va;
        ws.wl = vl;
        ws.sda = va.cross(&ws.z);
        ws.sdl = va.cross(&ws.l) + vl.cross(&ws.z);
        // Per-body B(v) = ½(v×* I − I v× + [· ×* (I v)]) acts on the angular part
        // only: top-left ½([ω]× I_O − I_O [ω]× − [I_O ω]×) + (h·ν) 1 − ν hᵀ,
        // bottom-left −[f]× with f = m ν − h × ω.
        let io = &ws.io;
        let h = &ws.h;
        let a = Matrix3::from_columns(&[
            va.cross(&io.column(0)),
            va.cross(&io.column(1)),
            va.cross(&io.column(2)),
        ]);
        let k = io * va;
        let hv = h.dot(&vl);
        let mut tl = Matrix3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                tl[(r, c)] = 0.5 * (a[(r, c)] + a[(c, r)]) - vl[r] * h[c];
            }
            tl[(r, r)] += hv;
        }
        // −½[k]×
        tl[(0, 1)] += 0.5 * k.z;
        tl[(0, 2)] -= 0.5 * k.y;
        tl[(1, 0)] -= 0.5 * k.z;
        tl[(1, 2)] += 0.5 * k.x;
        tl[(2, 0)] += 0.5 * k.y;
        tl[(2, 1)] -= 0.5 * k.x;
        ws.tl = tl;
        ws.fm = vl * ws.m - h.cross(&va);
    }
    // Composites (tip to base): inertias and B blocks.
    for i in (0..n).rev() {
        if i + 1 < n {
            let (a, b) = world.split_at_mut(i + 1);
            let next = &b[0];
            let ws = &mut a[i];
            ws.cm = ws.m + next.cm;
            ws.ch = ws.h + next.ch;
            ws.cio = ws.io + next.cio;
            ws.tl += next.tl;
            ws.fm += next.fm;
        } else {
            let ws = &mut world[i];
            ws.cm = ws.m;
            ws.ch = ws.h;
            ws.cio = ws.io;
        }
    }
    for ws in world.iter_mut() {
        let (pa, pl) = inertia_apply(ws.cm, &ws.ch, &ws.cio, &ws.z, &ws.l);
        ws.pa = pa;
        ws.pl = pl;
        ws.u = ws.tl.tr_mul(&ws.z) + ws.fm.cross(&ws.l);
        let (qa, ql) = inertia_apply(ws.cm, &ws.ch, &ws.cio, &ws.sda, &ws.sdl);
        ws.wwa = qa + ws.tl * ws.z;
        ws.wwl = ql - ws.fm.cross(&ws.z);
    }
}

/// Assembles `C(q, q̇)` from the prepared scratch into `out` (N×N).
#[inline(always)]
fn coriolis_assemble(world: &[WorldScratch], out: &mut DMatrix<f64>) {
    let n = world.len();
    for i in 0..n {
        let wi = &world[i];
        for (j, wj) in world.iter().enumerate() {
            let v = if j <= i {
                wi.pa.dot(&wj.sda) + wi.pl.dot(&wj.sdl) + wi.u.dot(&wj.z)
            } else {
                wi.z.dot(&wj.wwa) + wi.l.dot(&wj.wwl)
            };
            out[(i, j)] = v;
        }
    }
}

/// The Christoffel-consistent Coriolis matrix `C(q, q̇)` (N·m·s), written to
/// `data.coriolis_matrix()`: `C q̇ = n(q, q̇) − G(q)`, `C_ij = Σ_k Γ_ijk q̇_k` with
/// `Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i)`, so `Ṁ − 2C` is skew.
///
/// Computed as `C = Σ_k J_kᵀ (I_k J̇_k + B_k J_k)` with the body terms
/// `B_k = ½(v_k×* I_k − I_k v_k× + [· ×* (I_k v_k)])`, using composite sums in
/// base coordinates (O(N²) assembly, no per-column RNEA).
pub fn coriolis_matrix<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
) -> Result<&'d DMatrix<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_len("qd", qd, model.nv)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    world_inertias(model, &data.sincos, &mut data.world);
    coriolis_prepare(&mut data.world[..n], qd);
    coriolis_assemble(&data.world[..n], &mut data.coriolis_matrix);
    Ok(&data.coriolis_matrix)
}

/// Index of the pair `(j, k)`, `j < k < n`, in the lexicographic order of the
/// columns of the paper's `B(q)`: `(0,1), (0,2), …, (0,N−1), (1,2), …`;
/// `None` unless `j < k < n`.
pub fn pair_index(n: usize, j: usize, k: usize) -> Option<usize> {
    (j < k && k < n).then(|| pair_index_unchecked(n, j, k))
}

#[inline(always)]
fn pair_index_unchecked(n: usize, j: usize, k: usize) -> usize {
    j * n - j * (j + 1) / 2 + (k - j - 1)
}

/// The paper's Eq. (1) factors: Coriolis terms `B(q)` ∈ R^{N×N(N−1)/2} and
/// centrifugal terms `C(q)` ∈ R^{N×N} (kg·m²), written to `data.coriolis_b()`
/// and `data.centrifugal_c()`, with
/// `B(q)[q̇q̇] + C(q)[q̇²] = C(q, q̇) q̇ = n(q, q̇) − G(q)`, where
/// `[q̇q̇] = (q̇_j q̇_k)_{j<k}` in [`pair_index`] order and `[q̇²] = (q̇_j²)_j`.
///
/// In Christoffel symbols: `C_ij = Γ_ijj`, `B_i,(j,k) = 2 Γ_ijk`, each obtained
/// from the Coriolis matrix at a unit velocity (`Γ_ijk = C(q, e_k)_ij`).
pub fn coriolis_centrifugal<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<(&'d DMatrix<f64>, &'d DMatrix<f64>)> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    world_inertias(model, &data.sincos, &mut data.world);
    for l in 0..n {
        data.tmp_n.fill(0.0);
        data.tmp_n[l] = 1.0;
        coriolis_prepare(&mut data.world[..n], data.tmp_n.as_slice());
        coriolis_assemble(&data.world[..n], &mut data.tmp_nn);
        // tmp_nn[(i, k)] = Γ_ikl
        for i in 0..n {
            data.centrifugal_c[(i, l)] = data.tmp_nn[(i, l)];
            for k in 0..l {
                data.coriolis_b[(i, pair_index_unchecked(n, k, l))] = 2.0 * data.tmp_nn[(i, k)];
            }
        }
    }
    Ok((&data.coriolis_b, &data.centrifugal_c))
}

/// Forward dynamics `q̈ = M(q)⁻¹ (τ + τ_ext − n(q, q̇))` (rad/s²), written to
/// `data.qdd()`; also leaves `M` in `data.mass_matrix()` and `n` in `data.nle()`.
///
/// `tau` and the optional `tau_ext` (e.g. from [`external_force_torques`]) in N·m.
/// Solved by a Cholesky factorisation of `M` in preallocated storage.
pub fn forward_dynamics<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    tau_ext: Option<&[f64]>,
) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    let n = model.nv;
    check_len("q", q, n)?;
    check_len("qd", qd, n)?;
    check_len("tau", tau, n)?;
    if let Some(te) = tau_ext {
        check_len("tau_ext", te, n)?;
    }
    crba(model, data, q)?;
    nle_into(model, data, q, qd);
    for i in 0..n {
        let e = tau_ext.map_or(0.0, |t| t[i]);
        data.qdd[i] = tau[i] + e - data.nle[i];
    }
    if n == 2 {
        solve_2x2(data.mass_matrix.as_slice(), data.qdd.as_mut_slice())?;
        return Ok(&data.qdd);
    }
    data.chol.copy_from(&data.mass_matrix);
    cholesky::factor_in_place(&mut data.chol).map_err(|e| Error::SingularMassMatrix {
        pivot: e.pivot,
        value: e.value,
    })?;
    cholesky::solve_in_place(&data.chol, data.qdd.as_mut_slice());
    Ok(&data.qdd)
}

/// `b ← M⁻¹ b` for a 2 × 2 `M` (column-major `m`) by the Cholesky
/// factorisation and the two triangular solves of `lpv_linalg::cholesky`,
/// written out: the same operations in the same order, so the same numbers,
/// without the loops, the bounds checks and the copy of `M` (two joints, as
/// the TIAGo head, at every RK4 stage of a simulation).
#[inline(always)]
fn solve_2x2(m: &[f64], b: &mut [f64]) -> Result<()> {
    let pivot = |pivot: usize, value: f64| -> Result<f64> {
        if value > 0.0 && value.is_finite() {
            Ok(value.sqrt())
        } else {
            Err(Error::SingularMassMatrix { pivot, value })
        }
    };
    let l00 = pivot(0, m[0])?;
    let l10 = m[1] / l00;
    let l11 = pivot(1, m[3] - l10 * l10)?;
    let y0 = b[0] / l00;
    let y1 = (b[1] - l10 * y0) / l11;
    let x1 = y1 / l11;
    b[0] = (y0 - l10 * x1) / l00;
    b[1] = x1;
    Ok(())
}

/// Position of a point fixed in `body` (given in the body's frame) in the base
/// frame; needs `world_kinematics` done.
fn point_world(
    model: &Model,
    world: &[WorldScratch],
    body: usize,
    point: &Vector3<f64>,
) -> Vector3<f64> {
    if body == 0 {
        return *point;
    }
    let ws = &world[body - 1];
    let ra = &model.bodies[body].frame_rot;
    ws.rot * ra.tr_mul(point) + ws.pos
}

fn check_body(model: &Model, body: usize) -> Result<()> {
    if body > model.nv {
        return Err(Error::BodyIndex {
            body,
            last: model.nv,
        });
    }
    Ok(())
}

/// Joint torques `τ_F = Jᵀ F` (N·m) exerted by the force `force_world` (N, base
/// frame) applied at a point fixed in `body`, given in the body's frame
/// (`point_in_body`, m) — the paper's exogenous force on a link (Eq. 11).
/// Written to `data.tau_ext()`; joints after `body` get 0.
pub fn external_force_torques<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    body: usize,
    point_in_body: &Vector3<f64>,
    force_world: &Vector3<f64>,
) -> Result<&'d DVector<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_body(model, body)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    let p = point_world(model, &data.world[..n], body, point_in_body);
    for j in 0..n {
        data.tau_ext[j] = if j < body {
            let ws = &data.world[j];
            ws.z.dot(&(p - ws.pos).cross(force_world))
        } else {
            0.0
        };
    }
    Ok(&data.tau_ext)
}

/// Linear-velocity Jacobian (3 × N, base frame, m/rad) of a point fixed in
/// `body` (given in the body's frame, m): `ṗ = J q̇`. Written to
/// `data.point_jacobian()`; columns of joints after `body` are 0.
pub fn point_jacobian<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    body: usize,
    point_in_body: &Vector3<f64>,
) -> Result<&'d DMatrix<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_body(model, body)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    let p = point_world(model, &data.world[..n], body, point_in_body);
    for j in 0..n {
        let col = if j < body {
            let ws = &data.world[j];
            ws.z.cross(&(p - ws.pos))
        } else {
            Vector3::zeros()
        };
        for r in 0..3 {
            data.point_jacobian[(r, j)] = col[r];
        }
    }
    Ok(&data.point_jacobian)
}

/// Poses of the body frames `0..=N` (URDF frames of the bodies' primary links)
/// in the base frame at `q`, written to `data.body_poses()`.
pub fn forward_kinematics<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
) -> Result<&'d [IsometryMatrix3<f64>]> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    data.body_poses[0] = IsometryMatrix3::identity();
    for i in 0..n {
        let ws = &data.world[i];
        let rot = ws.rot * model.bodies[i + 1].frame_rot.transpose();
        data.body_poses[i + 1] = IsometryMatrix3::from_parts(
            Translation3::from(ws.pos),
            Rotation3::from_matrix_unchecked(rot),
        );
    }
    Ok(&data.body_poses)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same model with every joint's signed permutation forgotten: the
    /// algorithms then take the full 3 × 3 products.
    fn without_perms(model: &Model) -> Model {
        let mut m = model.clone();
        for j in &mut m.joints {
            j.perm = None;
        }
        m
    }

    /// A deterministic spread of states (no RNG dependency in the lib tests).
    fn states(n: usize) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let mut out = Vec::new();
        let mut x = 0.377_f64;
        let mut next = || {
            x = (x * 3.987 + 0.123).fract();
            4.0 * x - 2.0
        };
        out.push((vec![0.0; n], vec![0.0; n], vec![0.0; n]));
        for _ in 0..200 {
            let q = (0..n).map(|_| 2.0 * next()).collect();
            let qd = (0..n).map(|_| 3.0 * next()).collect();
            let qdd = (0..n).map(|_| 5.0 * next()).collect();
            out.push((q, qd, qdd));
        }
        out
    }

    /// The RNEA (so the nonlinear effects and the forward dynamics) and the
    /// world-frame algorithms (CRBA, Coriolis matrix, B and C), with the
    /// structured rotations of a signed-permutation joint, give the numbers
    /// of the full products (compared with `==`: only an exact zero's sign
    /// may differ).
    #[test]
    fn structured_joint_rotations_equal_the_full_products() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../models");
        let mut checked = 0;
        // The shipped files' first joints are unrotated; these are not (a
        // signed permutation that is not the identity, and a full inertia).
        let turned = |rpy1: &str, rpy2: &str| {
            format!(
                r#"<robot name="turned"><link name="base"/>
                <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
                  <origin xyz="0.1 -0.2 0.3" rpy="{rpy1}"/><axis xyz="0 0 1"/>
                  <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
                <link name="l1"><inertial><origin xyz="0.02 0.03 -0.05" rpy="0 0 0"/><mass value="0.7"/>
                  <inertia ixx="0.011" ixy="0.002" ixz="-0.003" iyy="0.013" iyz="0.001" izz="0.009"/></inertial></link>
                <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
                  <origin xyz="0 0.05 0.1" rpy="{rpy2}"/><axis xyz="0 0 1"/>
                  <limit lower="-3" upper="3" effort="5" velocity="2"/></joint>
                <link name="l2"><inertial><origin xyz="0.04 0.01 0.02" rpy="0 0 0"/><mass value="0.5"/>
                  <inertia ixx="0.005" ixy="-0.001" ixz="0.0007" iyy="0.004" iyz="0.0004" izz="0.006"/></inertial></link>
                </robot>"#
            )
        };
        let h = std::f64::consts::FRAC_PI_2;
        let turned = [
            turned(&format!("{h} 0 {}", -h), &format!("{h} 0 0")),
            turned(&format!("0 {h} {h}"), "0 0 0"),
            turned(&format!("{} 0 {}", 2.0 * h, h), "0.3 0.2 0.1"),
        ];
        let mut models: Vec<(String, Model)> = turned
            .iter()
            .enumerate()
            .map(|(i, xml)| {
                let m = Model::from_urdf_str(xml, None, None).expect("turned chain");
                (format!("turned chain {i}"), m)
            })
            .collect();
        for file in [
            "tiago_head.urdf",
            "tiago_head_pal.urdf",
            "arm3.urdf",
            "arm6.urdf",
            "arm7.urdf",
        ] {
            let m = Model::from_urdf_file(format!("{dir}/{file}"), None, None).expect(file);
            models.push((file.to_string(), m));
        }
        for (file, model) in &models {
            let model = model.clone();
            assert!(
                model.joints.iter().any(|j| j.perm.is_some()),
                "{file}: no signed-permutation joint, nothing compared"
            );
            let full = without_perms(&model);
            let (mut d1, mut d2) = (Data::new(&model), Data::new(&full));
            let n = model.nv();
            for (q, qd, qdd) in states(n) {
                let a = rnea(&model, &mut d1, &q, &qd, &qdd).unwrap().clone();
                let b = rnea(&full, &mut d2, &q, &qd, &qdd).unwrap().clone();
                assert_eq!(a, b, "{file}: rnea at q = {q:?}");
                let a = crba(&model, &mut d1, &q).unwrap().clone();
                let b = crba(&full, &mut d2, &q).unwrap().clone();
                assert_eq!(a, b, "{file}: crba at q = {q:?}");
                // The bodies' world-frame inertias themselves (M sees only
                // their part about the joint axes).
                for (w1, w2) in d1.world.iter().zip(&d2.world) {
                    assert_eq!(
                        (w1.rot, w1.pos, w1.m, w1.h, w1.io),
                        (w2.rot, w2.pos, w2.m, w2.h, w2.io),
                        "{file}: world-frame body at q = {q:?}"
                    );
                }
                let a = coriolis_matrix(&model, &mut d1, &q, &qd).unwrap().clone();
                let b = coriolis_matrix(&full, &mut d2, &q, &qd).unwrap().clone();
                assert_eq!(a, b, "{file}: coriolis matrix at q = {q:?}");
                let (a1, a2) = coriolis_centrifugal(&model, &mut d1, &q).unwrap();
                let (a1, a2) = (a1.clone(), a2.clone());
                let (b1, b2) = coriolis_centrifugal(&full, &mut d2, &q).unwrap();
                assert_eq!((&a1, &a2), (b1, b2), "{file}: B(q), C(q) at q = {q:?}");
                let a = forward_dynamics(&model, &mut d1, &q, &qd, &qdd, None)
                    .unwrap()
                    .clone();
                let b = forward_dynamics(&full, &mut d2, &q, &qd, &qdd, None)
                    .unwrap()
                    .clone();
                assert_eq!(a, b, "{file}: forward dynamics at q = {q:?}");
                checked += 1;
            }
        }
        assert_eq!(checked, 8 * 201);
    }

    /// The written-out 2 × 2 solve gives the bits of `lpv_linalg::cholesky`,
    /// and its error names the same pivot.
    #[test]
    fn the_2x2_solve_is_lpv_linalgs_cholesky_bit_for_bit() {
        let mut x = 0.61_f64;
        let mut next = || {
            x = (x * 3.731 + 0.277).fract();
            x
        };
        for k in 0..2000 {
            let (a, b, c) = (next() * 3.0, next() * 2.0 - 1.0, next() * 3.0);
            // Mostly positive definite; some not (a·c ≤ b²), some with a ≤ 0.
            let a = if k % 97 == 0 { -a } else { a };
            let m = DMatrix::from_column_slice(2, 2, &[a, b, b, c]);
            let rhs = [next() * 10.0 - 5.0, next() * 10.0 - 5.0];
            let mut want = rhs;
            let mut l = m.clone();
            let w = cholesky::factor_in_place(&mut l).map(|()| {
                cholesky::solve_in_place(&l, &mut want);
            });
            let mut got = rhs;
            let g = solve_2x2(m.as_slice(), &mut got);
            match (w, g) {
                (Ok(()), Ok(())) => {
                    assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "M = {m}")
                }
                (Err(e), Err(Error::SingularMassMatrix { pivot, value })) => {
                    assert_eq!((e.pivot, e.value.to_bits()), (pivot, value.to_bits()))
                }
                (w, g) => panic!("M = {m}: lpv_linalg {w:?}, 2 × 2 {g:?}"),
            }
        }
    }
}
