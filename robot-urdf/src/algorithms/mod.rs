//! The dynamics and kinematics algorithms (free functions over [`Model`] and [`Data`]).
//!
//! Conventions: spatial vectors are written (angular, linear). The RNEA runs in
//! body frames (Featherstone's recursive Newton–Euler); the CRBA, the gravity
//! torques, the Coriolis matrix and the Jacobians run in base-frame coordinates
//! with spatial quantities taken at the base origin, so composite inertias are
//! plain sums. None of these functions allocates.

use crate::data::{Data, SinCos, WorldScratch};
use crate::error::{Error, Result};
use crate::model::{JointModel, Model};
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

mod inner_loop;
mod rotation;
#[cfg(test)]
mod tests;
mod two_joint;

pub use inner_loop::InnerLoopDynamics;
pub use two_joint::TwoJointDynamics;

use rotation::{
    compose_rot, perm_rot_z, rot_z, rotate_sym, rotate_sym_perm, sin_cos, tmul, JointRot,
};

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
        // The full rotation only without a signed permutation (see JointRot).
        let r = if jm.perm.is_some() {
            Matrix3::identity()
        } else {
            rot_z(&jm.rot, s, c)
        };
        let jr = JointRot { jm, r: &r, s, c };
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
            let dv = jr.tmul(&dvp);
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
            let mut w = jr.tmul(&wp);
            let v = jr.tmul(&(vp - p.cross(&wp)));
            w.z += qdi;
            let mut dw = jr.tmul(&dwp);
            let mut dv = jr.tmul(&(dvp - p.cross(&dwp)));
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
            let jr = JointRot {
                jm,
                r: &ls.rot,
                s: ls.s,
                c: ls.c,
            };
            let flp = jr.mul(&fl);
            let fap = jr.mul(&fa) + p.cross(&flp);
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
                    JointRot {
                        jm: &model.joints[0],
                        r: &ws.rot,
                        s,
                        c: co,
                    }
                    .mul(&b.com)
                        + ws.pos,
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
    mass_assemble(&mut data.world[..n], &mut data.mass_matrix);
    Ok(&data.mass_matrix)
}

/// The CRBA's composites and `M(q)` into `mm`. Needs `world_kinematics` and
/// `world_inertias` done.
#[inline(always)]
fn mass_assemble(world: &mut [WorldScratch], mm: &mut DMatrix<f64>) {
    composite_inertias(world);
    for i in 0..world.len() {
        let wi = &world[i];
        let (fa, fl) = inertia_apply(wi.cm, &wi.ch, &wi.cio, &wi.z, &wi.l);
        for (j, wj) in world[..=i].iter().enumerate() {
            let v = wj.z.dot(&fa) + wj.l.dot(&fl);
            mm[(i, j)] = v;
            mm[(j, i)] = v;
        }
    }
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
            out[(i, j)] = coriolis_entry(wi, wj, j <= i);
        }
    }
}

/// The entry `C(q, q̇)_ij` from the prepared scratch of the bodies `i` (`wi`)
/// and `j` (`wj`); `lower` is `j ≤ i`.
#[inline(always)]
fn coriolis_entry(wi: &WorldScratch, wj: &WorldScratch, lower: bool) -> f64 {
    if lower {
        wi.pa.dot(&wj.sda) + wi.pl.dot(&wj.sdl) + wi.u.dot(&wj.z)
    } else {
        wi.z.dot(&wj.wwa) + wi.l.dot(&wj.wwl)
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
    coriolis_centrifugal_columns(model, data, q, |_| true)
}

/// [`coriolis_centrifugal`] restricted to the unit velocities `e_l` with
/// `column(l)`: of those it writes column `l` of `C(q)` (`C_il = Γ_ill`) and
/// the columns `(k, l)`, `k < l`, of `B(q)` (`2 Γ_ikl`); the other entries
/// keep their last values. Each entry written is the number
/// [`coriolis_centrifugal`] gives, bit for bit, at the cost of the passes
/// asked for (one Coriolis pass per `l`). For a scheduling function that
/// reads a few entries, e.g. the TIAGo head's `C21` (`l = 0` only).
pub fn coriolis_centrifugal_columns<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &[f64],
    column: impl Fn(usize) -> bool,
) -> Result<(&'d DMatrix<f64>, &'d DMatrix<f64>)> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    world_kinematics(model, data, q);
    world_inertias(model, &data.sincos, &mut data.world);
    centrifugal_passes(model.nv, data, column);
    Ok((&data.coriolis_b, &data.centrifugal_c))
}

/// [`crba`] and [`coriolis_centrifugal_columns`] at the same `q`, the
/// kinematics and body inertias computed once: `M(q)` in
/// `data.mass_matrix()`, `B(q)` and `C(q)` in `data.coriolis_b()` and
/// `data.centrifugal_c()`, the same numbers as the two calls.
pub fn crba_coriolis_centrifugal(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    column: impl Fn(usize) -> bool,
) -> Result<()> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    let n = model.nv;
    world_kinematics(model, data, q);
    world_inertias(model, &data.sincos, &mut data.world);
    mass_assemble(&mut data.world[..n], &mut data.mass_matrix);
    centrifugal_passes(n, data, column);
    Ok(())
}

/// The unit-velocity Coriolis passes of [`coriolis_centrifugal_columns`].
/// Needs `world_kinematics` and `world_inertias` done.
#[inline(always)]
fn centrifugal_passes(n: usize, data: &mut Data, column: impl Fn(usize) -> bool) {
    let world = &mut data.world[..n];
    for l in (0..n).filter(|&l| column(l)) {
        data.tmp_n.fill(0.0);
        data.tmp_n[l] = 1.0;
        coriolis_prepare(world, data.tmp_n.as_slice());
        // C(q, e_l)_ik = Γ_ikl, for k ≤ l only.
        for i in 0..n {
            let wi = &world[i];
            data.centrifugal_c[(i, l)] = coriolis_entry(wi, &world[l], l <= i);
            for (k, wk) in world[..l].iter().enumerate() {
                data.coriolis_b[(i, pair_index_unchecked(n, k, l))] =
                    2.0 * coriolis_entry(wi, wk, k <= i);
            }
        }
    }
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

/// The checks and the forward kinematics of the point functions below: the
/// position (base frame) at `q` of the point fixed in `body`.
fn point_at(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    body: usize,
    point_in_body: &Vector3<f64>,
) -> Result<Vector3<f64>> {
    check_data(model, data)?;
    check_len("q", q, model.nv)?;
    check_body(model, body)?;
    world_kinematics(model, data, q);
    Ok(point_world(
        model,
        &data.world[..model.nv],
        body,
        point_in_body,
    ))
}

/// The lever of joint `j` on the point `p` (base frame) fixed in `body`:
/// `Some((z_j, p − o_j))`, its axis and the vector from its origin to the
/// point, for a joint that moves the point (`j < body`), else `None`. Needs
/// `world_kinematics` done.
#[inline(always)]
fn lever(
    world: &[WorldScratch],
    body: usize,
    p: &Vector3<f64>,
    j: usize,
) -> Option<(Vector3<f64>, Vector3<f64>)> {
    (j < body).then(|| (world[j].z, p - world[j].pos))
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
    let p = point_at(model, data, q, body, point_in_body)?;
    for j in 0..model.nv {
        data.tau_ext[j] =
            lever(&data.world, body, &p, j).map_or(0.0, |(z, r)| z.dot(&r.cross(force_world)));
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
    let p = point_at(model, data, q, body, point_in_body)?;
    for j in 0..model.nv {
        let col = lever(&data.world, body, &p, j).map_or(Vector3::zeros(), |(z, r)| z.cross(&r));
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
