//! Shared helpers of the integration tests: shipped and generated URDFs, random
//! states, and an independent kinematics/energy implementation (plain 4×4
//! homogeneous transforms straight from urdf-rs, no link merging, no internal
//! frames) used as an oracle.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Matrix3, Matrix4, Rotation3, Unit, Vector3, Vector4};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use robot_urdf::Model;
use std::fmt::Write;

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn manifest_path(rel: &str) -> String {
    format!("{}/{}", env!("CARGO_MANIFEST_DIR"), rel)
}

/// The shipped URDFs (user-facing models) and the test-only Panda-like arm.
pub fn shipped_files() -> Vec<String> {
    vec![
        manifest_path("../models/tiago_head.urdf"),
        manifest_path("../models/arm3.urdf"),
        manifest_path("../models/arm6.urdf"),
        manifest_path("tests/data/panda_like.urdf"),
    ]
}

pub fn read(path: &str) -> String {
    std::fs::read_to_string(path).unwrap()
}

pub fn load(path: &str) -> Model {
    Model::from_urdf_file(path, None, None).unwrap()
}

fn rand_vec(r: &mut ChaCha8Rng, a: f64) -> [f64; 3] {
    [
        r.random_range(-a..a),
        r.random_range(-a..a),
        r.random_range(-a..a),
    ]
}

fn inertial_xml(r: &mut ChaCha8Rng) -> String {
    let m: f64 = r.random_range(0.3..3.0);
    // Box inertia (satisfies the triangle inequality), in a rotated inertial frame.
    let (x, y, z): (f64, f64, f64) = (
        r.random_range(0.02..0.4),
        r.random_range(0.02..0.4),
        r.random_range(0.02..0.4),
    );
    let ixx = m * (y * y + z * z) / 12.0;
    let iyy = m * (x * x + z * z) / 12.0;
    let izz = m * (x * x + y * y) / 12.0;
    let c = rand_vec(r, 0.2);
    let rpy = rand_vec(r, 3.0);
    format!(
        "<inertial><origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/><mass value=\"{m}\"/>\
         <inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy}\" iyz=\"0\" izz=\"{izz}\"/></inertial>",
        c[0], c[1], c[2], rpy[0], rpy[1], rpy[2]
    )
}

fn origin_xml(r: &mut ChaCha8Rng) -> String {
    let p = rand_vec(r, 0.3);
    let rpy = rand_vec(r, 3.1);
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        p[0], p[1], p[2], rpy[0], rpy[1], rpy[2]
    )
}

/// A random serial chain with `n` revolute/continuous joints, random origins
/// (offsets and rotations), random (sometimes non-unit or basis) axes, and,
/// with `fixed`, fixed joints between the moving ones carrying massive links
/// and a massive tool at the end.
pub fn random_chain_urdf(r: &mut ChaCha8Rng, n: usize, fixed: bool) -> String {
    let mut s =
        String::from("<?xml version=\"1.0\"?>\n<robot name=\"random\">\n<link name=\"base\"/>\n");
    let mut parent = "base".to_string();
    for k in 0..n {
        if fixed && r.random_range(0.0..1.0) < 0.5 {
            let name = format!("f{k}");
            let inertial = if r.random_range(0.0..1.0) < 0.7 {
                inertial_xml(r)
            } else {
                String::new()
            };
            writeln!(
                s,
                "<joint name=\"fj{k}\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"{name}\"/>{}</joint>\n<link name=\"{name}\">{inertial}</link>",
                origin_xml(r)
            )
            .unwrap();
            parent = name;
        }
        let axis = match r.random_range(0..4) {
            0 => "0 0 1".to_string(),
            1 => "0 -1 0".to_string(),
            2 => "2 0 0".to_string(), // non-unit: must be normalised
            _ => {
                let a = rand_vec(r, 1.0);
                format!("{} {} {}", a[0], a[1], a[2] + 0.1)
            }
        };
        let (ty, limit) = if r.random_range(0.0..1.0) < 0.3 {
            ("continuous", String::new())
        } else {
            (
                "revolute",
                "<limit lower=\"-2\" upper=\"2\" velocity=\"3\" effort=\"50\"/>".to_string(),
            )
        };
        let child = format!("l{k}");
        writeln!(
            s,
            "<joint name=\"j{k}\" type=\"{ty}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>{}<axis xyz=\"{axis}\"/>{limit}</joint>\n<link name=\"{child}\">{}</link>",
            origin_xml(r),
            inertial_xml(r)
        )
        .unwrap();
        parent = child;
    }
    if fixed {
        writeln!(
            s,
            "<joint name=\"tool_joint\" type=\"fixed\"><parent link=\"{parent}\"/><child link=\"tool\"/>{}</joint>\n<link name=\"tool\">{}</link>",
            origin_xml(r),
            inertial_xml(r)
        )
        .unwrap();
    }
    s.push_str("</robot>\n");
    s
}

pub fn random_state(r: &mut ChaCha8Rng, n: usize, a: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| r.random_range(-a..a))
}

/// Independent oracle built straight from urdf-rs (serial chain only).
pub struct Oracle {
    /// Per moving joint: (fixed transform from the previous moving frame, unit axis).
    joints: Vec<(Matrix4<f64>, Vector3<f64>)>,
    /// Per link with mass: (index of the moving frame it hangs on (0 = base),
    /// transform moving frame ← inertial frame, mass, inertia in the inertial frame).
    masses: Vec<(usize, Matrix4<f64>, f64, Matrix3<f64>)>,
    pub gravity: Vector3<f64>,
    /// Link name → (moving frame, transform moving frame ← link frame).
    links: Vec<(String, usize, Matrix4<f64>)>,
}

fn hom(rot: Matrix3<f64>, p: Vector3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&rot);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&p);
    m
}

fn pose_hom(p: &urdf_rs::Pose) -> Matrix4<f64> {
    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), p.rpy[2])
        * Rotation3::from_axis_angle(&Vector3::y_axis(), p.rpy[1])
        * Rotation3::from_axis_angle(&Vector3::x_axis(), p.rpy[0]);
    hom(*rot.matrix(), Vector3::new(p.xyz[0], p.xyz[1], p.xyz[2]))
}

impl Oracle {
    /// From a URDF whose links form a single serial chain from the root.
    pub fn new(xml: &str) -> Self {
        let robot = urdf_rs::read_from_string(xml).unwrap();
        let child_is: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let root = robot
            .links
            .iter()
            .find(|l| !child_is.contains(l.name.as_str()))
            .unwrap()
            .name
            .clone();
        let mut joints = Vec::new();
        let mut masses = Vec::new();
        let mut links = Vec::new();
        let mut frame = 0usize;
        let mut acc = Matrix4::identity();
        let mut current = root;
        loop {
            let link = robot.links.iter().find(|l| l.name == current).unwrap();
            links.push((current.clone(), frame, acc));
            if link.inertial.mass.value > 0.0 {
                let i = &link.inertial.inertia;
                let t = Matrix3::new(
                    i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
                );
                masses.push((
                    frame,
                    acc * pose_hom(&link.inertial.origin),
                    link.inertial.mass.value,
                    t,
                ));
            }
            let Some(j) = robot.joints.iter().find(|j| j.parent.link == current) else {
                break;
            };
            let o = pose_hom(&j.origin);
            match j.joint_type {
                urdf_rs::JointType::Fixed => acc *= o,
                _ => {
                    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize();
                    joints.push((acc * o, a));
                    acc = Matrix4::identity();
                    frame += 1;
                }
            }
            current = j.child.link.clone();
        }
        Oracle {
            joints,
            masses,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            links,
        }
    }

    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    /// World transforms of the moving frames 0..=N (frame 0 = base).
    pub fn frames(&self, q: &[f64]) -> Vec<Matrix4<f64>> {
        let mut out = vec![Matrix4::identity()];
        for (k, (fixed, axis)) in self.joints.iter().enumerate() {
            let r = Rotation3::from_axis_angle(&Unit::new_normalize(*axis), q[k]);
            let t = out[k] * fixed * hom(*r.matrix(), Vector3::zeros());
            out.push(t);
        }
        out
    }

    /// World axes and origins of the joints.
    fn axes(&self, frames: &[Matrix4<f64>]) -> Vec<(Vector3<f64>, Vector3<f64>)> {
        (0..self.nv())
            .map(|k| {
                let t = frames[k + 1];
                let r: Matrix3<f64> = t.fixed_view::<3, 3>(0, 0).into();
                (r * self.joints[k].1, t.fixed_view::<3, 1>(0, 3).into())
            })
            .collect()
    }

    /// Kinetic energy ½ Σ (m |ṗ_c|² + ωᵀ I ω) with geometric Jacobians, J.
    pub fn kinetic(&self, q: &[f64], qd: &[f64]) -> f64 {
        let frames = self.frames(q);
        let axes = self.axes(&frames);
        let mut t = 0.0;
        for (f, tm, m, inertia) in &self.masses {
            let w = frames[*f] * tm;
            let r: Matrix3<f64> = w.fixed_view::<3, 3>(0, 0).into();
            let p: Vector3<f64> = w.fixed_view::<3, 1>(0, 3).into();
            let mut omega = Vector3::zeros();
            let mut v = Vector3::zeros();
            for (k, (a, o)) in axes.iter().enumerate().take(*f) {
                omega += a * qd[k];
                v += a.cross(&(p - o)) * qd[k];
            }
            let iw = r * inertia * r.transpose();
            t += 0.5 * (m * v.norm_squared() + omega.dot(&(iw * omega)));
        }
        t
    }

    /// Potential energy −Σ m g·p_c, J.
    pub fn potential(&self, q: &[f64]) -> f64 {
        let frames = self.frames(q);
        self.masses
            .iter()
            .map(|(f, tm, m, _)| {
                let w = frames[*f] * tm;
                let p: Vector3<f64> = w.fixed_view::<3, 1>(0, 3).into();
                -m * self.gravity.dot(&p)
            })
            .sum()
    }

    /// Mass matrix by polarisation of the kinetic energy (exact: T is quadratic in q̇).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.nv();
        let e = |i: usize| {
            let mut v = vec![0.0; n];
            v[i] = 1.0;
            v
        };
        DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                2.0 * self.kinetic(q, &e(i))
            } else {
                let mut v = e(i);
                v[j] = 1.0;
                self.kinetic(q, &v) - self.kinetic(q, &e(i)) - self.kinetic(q, &e(j))
            }
        })
    }

    /// Euler–Lagrange torques `d/dt ∂L/∂q̇ − ∂L/∂q` by central finite differences.
    pub fn lagrange_torque(&self, q: &[f64], qd: &[f64], qdd: &[f64], h: f64) -> DVector<f64> {
        let n = self.nv();
        let qv = DVector::from_column_slice(q);
        let qdv = DVector::from_column_slice(qd);
        let m = self.mass_matrix(q);
        let mp = self.mass_matrix((&qv + &qdv * h).as_slice());
        let mm = self.mass_matrix((&qv - &qdv * h).as_slice());
        let mdot = (mp - mm) / (2.0 * h);
        let mut tau = &m * DVector::from_column_slice(qdd) + mdot * &qdv;
        for i in 0..n {
            let mut qp = qv.clone();
            let mut qm = qv.clone();
            qp[i] += h;
            qm[i] -= h;
            let dt =
                (self.kinetic(qp.as_slice(), qd) - self.kinetic(qm.as_slice(), qd)) / (2.0 * h);
            let dv = (self.potential(qp.as_slice()) - self.potential(qm.as_slice())) / (2.0 * h);
            tau[i] += -dt + dv;
        }
        tau
    }

    /// World position of a point given in a link's frame.
    pub fn point(&self, q: &[f64], link: &str, p: &Vector3<f64>) -> Vector3<f64> {
        let (_, f, t) = self.links.iter().find(|(n, _, _)| n == link).unwrap();
        let frames = self.frames(q);
        let w = frames[*f] * t * Vector4::new(p.x, p.y, p.z, 1.0);
        Vector3::new(w.x, w.y, w.z)
    }

    /// World pose (rotation, position) of a link frame.
    pub fn link_pose(&self, q: &[f64], link: &str) -> (Matrix3<f64>, Vector3<f64>) {
        let (_, f, t) = self.links.iter().find(|(n, _, _)| n == link).unwrap();
        let w = self.frames(q)[*f] * t;
        (
            w.fixed_view::<3, 3>(0, 0).into(),
            w.fixed_view::<3, 1>(0, 3).into(),
        )
    }
}

/// Max-abs entry of a matrix difference, relative to `scale`.
pub fn rel_err(a: &DMatrix<f64>, b: &DMatrix<f64>, scale: f64) -> f64 {
    (a - b).amax() / scale
}
