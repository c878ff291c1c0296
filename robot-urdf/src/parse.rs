//! URDF text → [`Model`]: chain selection, fixed-joint merging, validation.

use crate::error::{Error, ParseErrorKind, Result};
use crate::model::{
    BodyModel, JointDynamics, JointLimits, JointModel, Model, SignedPerm, STANDARD_GRAVITY,
};
use nalgebra::{IsometryMatrix3, Matrix3, Rotation3, SymmetricEigen, Translation3, Vector3};
use std::collections::HashMap;
use urdf_rs::JointType;

/// A rigid transform as a rotation matrix and a translation (exact, no quaternion).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Pose {
    pub rot: Matrix3<f64>,
    pub trans: Vector3<f64>,
}

impl Pose {
    pub(crate) fn identity() -> Self {
        Self {
            rot: Matrix3::identity(),
            trans: Vector3::zeros(),
        }
    }
    /// `self ∘ other` (apply `other` first).
    pub(crate) fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rot: self.rot * other.rot,
            trans: self.rot * other.trans + self.trans,
        }
    }
    pub(crate) fn to_isometry(self) -> IsometryMatrix3<f64> {
        IsometryMatrix3::from_parts(
            Translation3::from(self.trans),
            Rotation3::from_matrix_unchecked(self.rot),
        )
    }
}

/// URDF roll-pitch-yaw: `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
pub(crate) fn rpy_matrix(r: f64, p: f64, y: f64) -> Matrix3<f64> {
    let (sr, cr) = r.sin_cos();
    let (sp, cp) = p.sin_cos();
    let (sy, cy) = y.sin_cos();
    Matrix3::new(
        cy * cp,
        cy * sp * sr - sy * cr,
        cy * sp * cr + sy * sr,
        sy * cp,
        sy * sp * sr + cy * cr,
        sy * sp * cr - cy * sr,
        -sp,
        cp * sr,
        cp * cr,
    )
}

fn err(source_name: &str, kind: ParseErrorKind) -> Error {
    Error::Urdf {
        source_name: source_name.to_string(),
        kind,
    }
}

fn pose_of(
    origin: &urdf_rs::Pose,
    element: impl FnOnce() -> String,
) -> std::result::Result<Pose, ParseErrorKind> {
    let xyz = origin.xyz.0;
    let rpy = origin.rpy.0;
    if xyz.iter().chain(rpy.iter()).any(|v| !v.is_finite()) {
        return Err(ParseErrorKind::Value {
            element: element(),
            reason: format!(
                "non-finite number in xyz=\"{} {} {}\" rpy=\"{} {} {}\"",
                xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
            ),
        });
    }
    Ok(Pose {
        rot: rpy_matrix(rpy[0], rpy[1], rpy[2]),
        trans: Vector3::new(xyz[0], xyz[1], xyz[2]),
    })
}

/// Finds unexpanded xacro (an element `<xacro:…>`, or `${…}` / `$(…)`).
fn check_xacro(xml: &str) -> std::result::Result<(), ParseErrorKind> {
    for (i, line) in xml.lines().enumerate() {
        for pat in ["<xacro:", "${", "$("] {
            if let Some(pos) = line.find(pat) {
                let snippet: String = line[pos..].chars().take(60).collect();
                return Err(ParseErrorKind::Xacro {
                    line: i + 1,
                    snippet,
                });
            }
        }
    }
    Ok(())
}

/// 1-based line of a byte offset.
fn line_of(xml: &str, offset: u64) -> usize {
    let end = usize::try_from(offset).unwrap_or(usize::MAX).min(xml.len());
    xml.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Well-formedness pre-check with positions and element names (urdf-rs's own
/// XML errors name neither): mismatched or unclosed tags, bad attributes, a
/// root element other than `<robot>`.
fn check_xml(xml: &str) -> std::result::Result<(), ParseErrorKind> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().check_end_names = true;
    let mut stack: Vec<(String, u64)> = Vec::new();
    let mut seen_root = false;
    loop {
        let pos = reader.buffer_position();
        let ev = reader.read_event();
        let fail = |reader: &quick_xml::Reader<&[u8]>, e: &dyn std::fmt::Display| {
            ParseErrorKind::Xml(format!(
                "line {}: {e}",
                line_of(xml, reader.error_position())
            ))
        };
        match ev {
            Ok(ref ev @ (Event::Start(ref e) | Event::Empty(ref e))) => {
                let opens = matches!(ev, Event::Start(_));
                let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
                if !seen_root && name != "robot" {
                    return Err(ParseErrorKind::Xml(format!(
                        "line {}: the root element is <{name}>, not <robot>",
                        line_of(xml, pos)
                    )));
                }
                if stack.is_empty() && seen_root {
                    return Err(ParseErrorKind::Xml(format!(
                        "line {}: element <{name}> after the end of <robot>",
                        line_of(xml, pos)
                    )));
                }
                seen_root = true;
                for a in e.attributes() {
                    if let Err(err) = a {
                        return Err(ParseErrorKind::Xml(format!(
                            "line {}: in <{name}>: {err}",
                            line_of(xml, pos)
                        )));
                    }
                }
                if opens {
                    stack.push((name, pos));
                }
            }
            Ok(Event::End(_)) => {
                stack.pop();
            }
            Ok(Event::Eof) => {
                if let Some((name, at)) = stack.last() {
                    return Err(ParseErrorKind::Xml(format!(
                        "line {}: <{name}> is never closed",
                        line_of(xml, *at)
                    )));
                }
                if !seen_root {
                    return Err(ParseErrorKind::Xml("no <robot> element".to_string()));
                }
                return Ok(());
            }
            Ok(_) => {}
            Err(e) => return Err(fail(&reader, &e)),
        }
    }
}

/// Runs urdf-rs, turning its errors (and, as a last resort, any panic inside it)
/// into [`ParseErrorKind::Xml`].
fn parse_robot(xml: &str) -> std::result::Result<urdf_rs::Robot, ParseErrorKind> {
    // urdf-rs (RustyXML + serde-xml-rs) has not been seen to panic under our
    // mutation tests, but it is a third-party parser: guard it anyway.
    let r = std::panic::catch_unwind(|| urdf_rs::read_from_string(xml));
    match r {
        Ok(Ok(robot)) => Ok(robot),
        Ok(Err(e)) => Err(ParseErrorKind::Xml(e.to_string())),
        Err(_) => Err(ParseErrorKind::Xml(
            "the URDF parser (urdf-rs) panicked on this input".to_string(),
        )),
    }
}

fn is_moving(t: &JointType) -> bool {
    !matches!(t, JointType::Fixed)
}

fn type_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

/// A rotation `R_a` with `R_a · e_z = axis` (unit axis). For an axis along ±x, ±y
/// or ±z the entries are exactly 0/±1.
fn frame_for_axis(a: &Vector3<f64>) -> Matrix3<f64> {
    // Least-aligned basis vector as a helper.
    let abs = a.abs();
    let t = if abs.x <= abs.y && abs.x <= abs.z {
        Vector3::x()
    } else if abs.y <= abs.z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    let x = (t - a * a.dot(&t)).normalize();
    let y = a.cross(&x);
    Matrix3::from_columns(&[x, y, *a])
}

/// If `r` is a signed permutation up to 1e-14 per entry (as `rpy` in multiples
/// of π/2 give, with cos(π/2) ≈ 6e-17), the exact matrix and its description.
fn signed_perm(r: &Matrix3<f64>) -> Option<(Matrix3<f64>, SignedPerm)> {
    let tol = 1e-14;
    let mut idx = [0usize; 3];
    let mut sign = [0.0f64; 3];
    let mut used = [false; 3];
    for j in 0..3 {
        let mut found = None;
        for i in 0..3 {
            let v = r[(i, j)];
            if (v.abs() - 1.0).abs() <= tol {
                if found.is_some() {
                    return None;
                }
                found = Some((i, v.signum()));
            } else if v.abs() > tol {
                return None;
            }
        }
        let (i, sg) = found?;
        if used[i] {
            return None;
        }
        used[i] = true;
        idx[j] = i;
        sign[j] = sg;
    }
    let mut exact = Matrix3::zeros();
    for j in 0..3 {
        exact[(idx[j], j)] = sign[j];
    }
    if (exact.determinant() - 1.0).abs() > 0.5 {
        return None;
    }
    Some((exact, SignedPerm { idx, sign }))
}

/// Principal moments of a symmetric 3×3 matrix, or `None` if they cannot be
/// computed (non-finite entries).
fn principal_moments(m: &Matrix3<f64>) -> Option<[f64; 3]> {
    let scale = m.amax();
    if !scale.is_finite() {
        return None;
    }
    if scale == 0.0 {
        return Some([0.0; 3]);
    }
    let scaled = m / scale;
    let eig = SymmetricEigen::try_new(scaled, 1e-15, 10_000)?;
    let mut l = [
        eig.eigenvalues[0] * scale,
        eig.eigenvalues[1] * scale,
        eig.eigenvalues[2] * scale,
    ];
    l.sort_by(|a, b| a.total_cmp(b));
    Some(l)
}

/// Validates a link's `<inertial>`; returns `(mass, com, inertia about com)` in
/// the link frame, or `None` for a massless link (mass 0, inertia 0).
#[allow(clippy::type_complexity)]
fn link_inertial(
    link: &urdf_rs::Link,
) -> std::result::Result<Option<(f64, Vector3<f64>, Matrix3<f64>)>, ParseErrorKind> {
    let inl = &link.inertial;
    let m = inl.mass.value;
    let i = &inl.inertia;
    let entries = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    let mass_err = |reason: String| ParseErrorKind::Mass {
        link: link.name.clone(),
        reason,
    };
    if !m.is_finite() {
        return Err(mass_err(format!("mass {m} is not finite")));
    }
    if m < 0.0 {
        return Err(mass_err(format!("mass {m} is negative")));
    }
    if m == 0.0 {
        if entries.iter().all(|v| *v == 0.0) {
            return Ok(None);
        }
        return Err(mass_err(
            "mass is 0 (or missing) but the inertia is not zero".to_string(),
        ));
    }
    let inertia_err = |reason: String| ParseErrorKind::Inertia {
        link: link.name.clone(),
        reason,
    };
    if entries.iter().any(|v| !v.is_finite()) {
        return Err(inertia_err("an entry is not finite".to_string()));
    }
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let l = principal_moments(&tensor)
        .ok_or_else(|| inertia_err("principal moments could not be computed".to_string()))?;
    let shown = format!("principal moments {:e}, {:e}, {:e} kg·m²", l[0], l[1], l[2]);
    if l[0] <= 0.0 {
        return Err(inertia_err(format!("not positive definite ({shown})")));
    }
    // Triangle inequality: the largest moment is at most the sum of the others.
    if l[2] > (l[0] + l[1]) * (1.0 + 1e-9) {
        return Err(inertia_err(format!(
            "violates the triangle inequality ({shown}: {:e} > {:e} + {:e})",
            l[2], l[0], l[1]
        )));
    }
    let origin = pose_of(&inl.origin, || {
        format!("link '{}' <inertial><origin>", link.name)
    })?;
    let com = origin.trans;
    let rotated = origin.rot * tensor * origin.rot.transpose();
    Ok(Some((m, com, rotated)))
}

struct Graph<'a> {
    robot: &'a urdf_rs::Robot,
    link_idx: HashMap<&'a str, usize>,
    parent_joint: Vec<Option<usize>>,
    child_joints: Vec<Vec<usize>>,
    joint_parent: Vec<usize>,
    joint_child: Vec<usize>,
}

/// The index of each name in `names`; a name given twice is a
/// [`ParseErrorKind::Duplicate`] `element`.
fn index_of_names<'a>(
    element: &'static str,
    names: impl Iterator<Item = &'a str>,
) -> std::result::Result<HashMap<&'a str, usize>, ParseErrorKind> {
    let mut index = HashMap::new();
    for (i, name) in names.enumerate() {
        if index.insert(name, i).is_some() {
            return Err(ParseErrorKind::Duplicate {
                element,
                name: name.to_string(),
            });
        }
    }
    Ok(index)
}

fn build_graph(robot: &urdf_rs::Robot) -> std::result::Result<Graph<'_>, ParseErrorKind> {
    let link_idx = index_of_names("link", robot.links.iter().map(|l| l.name.as_str()))?;
    // Joint names must be unique too (the index itself is not needed).
    index_of_names("joint", robot.joints.iter().map(|j| j.name.as_str()))?;
    let n = robot.links.len();
    let mut parent_joint: Vec<Option<usize>> = vec![None; n];
    let mut child_joints = vec![Vec::new(); n];
    let mut joint_parent = Vec::with_capacity(robot.joints.len());
    let mut joint_child = Vec::with_capacity(robot.joints.len());
    for (ji, j) in robot.joints.iter().enumerate() {
        let find = |name: &str, tag: &str| {
            link_idx
                .get(name)
                .copied()
                .ok_or_else(|| ParseErrorKind::UnknownLink {
                    referenced_by: format!("joint '{}' <{tag}>", j.name),
                    name: name.to_string(),
                })
        };
        let p = find(&j.parent.link, "parent")?;
        let c = find(&j.child.link, "child")?;
        if let Some(prev) = parent_joint[c] {
            return Err(ParseErrorKind::MultipleParents {
                link: j.child.link.clone(),
                joints: vec![robot.joints[prev].name.clone(), j.name.clone()],
            });
        }
        parent_joint[c] = Some(ji);
        child_joints[p].push(ji);
        joint_parent.push(p);
        joint_child.push(c);
    }
    let g = Graph {
        robot,
        link_idx,
        parent_joint,
        child_joints,
        joint_parent,
        joint_child,
    };
    g.check_cycles()?;
    Ok(g)
}

impl Graph<'_> {
    fn link_name(&self, l: usize) -> &str {
        &self.robot.links[l].name
    }

    fn check_cycles(&self) -> std::result::Result<(), ParseErrorKind> {
        // Every link has at most one parent; a cycle is found by walking up.
        let n = self.robot.links.len();
        let mut state = vec![0u8; n]; // 0 new, 1 on the current walk, 2 done
        for start in 0..n {
            if state[start] != 0 {
                continue;
            }
            let mut walk = Vec::new();
            let mut l = start;
            loop {
                if state[l] == 2 {
                    break;
                }
                if state[l] == 1 {
                    // Cycle: the joints from l around back to l.
                    let pos = walk.iter().position(|&x| x == l).unwrap_or(0);
                    let mut joints: Vec<String> = walk[pos..]
                        .iter()
                        .filter_map(|&x: &usize| self.parent_joint[x])
                        .map(|j| self.robot.joints[j].name.clone())
                        .collect();
                    joints.reverse();
                    return Err(ParseErrorKind::Cycle { joints });
                }
                state[l] = 1;
                walk.push(l);
                match self.parent_joint[l] {
                    Some(j) => l = self.joint_parent[j],
                    None => break,
                }
            }
            for x in walk {
                state[x] = 2;
            }
        }
        Ok(())
    }

    fn find_link(&self, name: &str, what: &str) -> std::result::Result<usize, ParseErrorKind> {
        self.link_idx
            .get(name)
            .copied()
            .ok_or_else(|| ParseErrorKind::UnknownLink {
                referenced_by: what.to_string(),
                name: name.to_string(),
            })
    }

    /// Does the subtree below link `l` contain a non-fixed joint?
    fn has_moving_below(&self, l: usize) -> bool {
        let mut stack = vec![l];
        while let Some(x) = stack.pop() {
            for &j in &self.child_joints[x] {
                if is_moving(&self.robot.joints[j].joint_type) {
                    return true;
                }
                stack.push(self.joint_child[j]);
            }
        }
        false
    }

    /// Candidate tips below `base`: child links of non-fixed joints with no
    /// non-fixed joint below them.
    fn candidate_tips(&self, base: usize) -> Vec<usize> {
        let mut out = Vec::new();
        let mut stack = vec![base];
        while let Some(x) = stack.pop() {
            for &j in &self.child_joints[x] {
                let c = self.joint_child[j];
                if is_moving(&self.robot.joints[j].joint_type) && !self.has_moving_below(c) {
                    out.push(c);
                }
                stack.push(c);
            }
        }
        out.sort_by(|a, b| self.link_name(*a).cmp(self.link_name(*b)));
        out
    }
}

pub(crate) fn build(
    xml: &str,
    source_name: &str,
    base: Option<&str>,
    tip: Option<&str>,
) -> Result<Model> {
    build_inner(xml, source_name, base, tip).map_err(|k| err(source_name, k))
}

fn build_inner(
    xml: &str,
    source_name: &str,
    base: Option<&str>,
    tip: Option<&str>,
) -> std::result::Result<Model, ParseErrorKind> {
    check_xacro(xml)?;
    check_xml(xml)?;
    let robot = parse_robot(xml)?;
    let g = build_graph(&robot)?;

    // Base: given, or the unique root.
    let base_idx = match base {
        Some(b) => g.find_link(b, "base")?,
        None => {
            let roots: Vec<usize> = (0..robot.links.len())
                .filter(|&l| g.parent_joint[l].is_none())
                .collect();
            match roots.as_slice() {
                [r] => *r,
                [] => return Err(ParseErrorKind::Chain("the URDF has no links".to_string())),
                many => {
                    let names: Vec<&str> = many.iter().map(|&l| g.link_name(l)).collect();
                    return Err(ParseErrorKind::Chain(format!(
                        "several root links ({}); choose one with --base",
                        names.join(", ")
                    )));
                }
            }
        }
    };
    // Tip: given, or the unique end of the moving chain below the base.
    let tip_idx = match tip {
        Some(t) => g.find_link(t, "tip")?,
        None => {
            let c = g.candidate_tips(base_idx);
            match c.as_slice() {
                [t] => *t,
                [] => {
                    return Err(ParseErrorKind::Chain(format!(
                        "no movable joint below base link '{}'",
                        g.link_name(base_idx)
                    )))
                }
                many => {
                    let names: Vec<&str> = many.iter().map(|&l| g.link_name(l)).collect();
                    return Err(ParseErrorKind::Chain(format!(
                        "the tree below '{}' branches; choose a tip with --tip, candidates: {}",
                        g.link_name(base_idx),
                        names.join(", ")
                    )));
                }
            }
        }
    };

    // Path of joints base → tip.
    let mut path = Vec::new();
    let mut l = tip_idx;
    while l != base_idx {
        match g.parent_joint[l] {
            Some(j) => {
                path.push(j);
                l = g.joint_parent[j];
            }
            None => {
                return Err(ParseErrorKind::Chain(format!(
                    "tip link '{}' is not below base link '{}'",
                    g.link_name(tip_idx),
                    g.link_name(base_idx)
                )))
            }
        }
    }
    path.reverse();
    let mut moving = Vec::new();
    for &j in &path {
        let joint = &robot.joints[j];
        match joint.joint_type {
            JointType::Revolute | JointType::Continuous => moving.push(j),
            JointType::Fixed => {}
            ref other => {
                return Err(ParseErrorKind::UnsupportedJoint {
                    joint: joint.name.clone(),
                    joint_type: type_name(other).to_string(),
                })
            }
        }
    }
    if moving.is_empty() {
        return Err(ParseErrorKind::Chain(format!(
            "no revolute or continuous joint between base '{}' and tip '{}'",
            g.link_name(base_idx),
            g.link_name(tip_idx)
        )));
    }
    let nv = moving.len();

    // Bodies: primary links, then members through fixed joints with placements.
    let mut primaries = vec![base_idx];
    primaries.extend(moving.iter().map(|&j| g.joint_child[j]));
    let mut link_map: HashMap<String, (usize, Pose)> = HashMap::new();
    let mut members: Vec<Vec<(usize, Pose)>> = vec![Vec::new(); nv + 1];
    for (b, &p) in primaries.iter().enumerate() {
        let mut stack = vec![(p, Pose::identity())];
        while let Some((x, pose)) = stack.pop() {
            members[b].push((x, pose));
            link_map.insert(g.link_name(x).to_string(), (b, pose));
            for &j in &g.child_joints[x] {
                let joint = &robot.joints[j];
                if is_moving(&joint.joint_type) {
                    continue;
                }
                let o = pose_of(&joint.origin, || format!("joint '{}' <origin>", joint.name))?;
                stack.push((g.joint_child[j], pose.compose(&o)));
            }
        }
    }

    // Joints: axis, limits, placement (URDF frames).
    let mut axes = Vec::with_capacity(nv);
    let mut limits = Vec::with_capacity(nv);
    let mut dynamics = Vec::with_capacity(nv);
    let mut chain_poses = Vec::with_capacity(nv);
    let mut joint_names = Vec::with_capacity(nv);
    for (k, &j) in moving.iter().enumerate() {
        let joint = &robot.joints[j];
        let a = joint.axis.xyz.0;
        let av = Vector3::new(a[0], a[1], a[2]);
        let norm = av.norm();
        if !norm.is_finite() || norm < 1e-12 {
            return Err(ParseErrorKind::Axis {
                joint: joint.name.clone(),
                xyz: a,
            });
        }
        axes.push(av / norm);
        limits.push(joint_limits(joint)?);
        dynamics.push(joint_dynamics(joint)?);
        let parent = g.joint_parent[j];
        let (b, member_pose) = link_map.get(g.link_name(parent)).copied().ok_or_else(|| {
            ParseErrorKind::Chain(format!(
                "internal: joint '{}' parent not in model",
                joint.name
            ))
        })?;
        if b != k {
            return Err(ParseErrorKind::Chain(format!(
                "internal: joint '{}' attached to body {b}, expected {k}",
                joint.name
            )));
        }
        let o = pose_of(&joint.origin, || format!("joint '{}' <origin>", joint.name))?;
        chain_poses.push(member_pose.compose(&o));
        joint_names.push(joint.name.clone());
    }

    // Body inertias, merged in the URDF body frame.
    let mut frame_rots = vec![Matrix3::identity()];
    frame_rots.extend(axes.iter().map(frame_for_axis));
    let mut bodies = Vec::with_capacity(nv + 1);
    bodies.push(BodyModel {
        mass: 0.0,
        com: Vector3::zeros(),
        inertia: Matrix3::zeros(),
        frame_rot: Matrix3::identity(),
    });
    for b in 1..=nv {
        let mut parts = Vec::new();
        for (x, pose) in &members[b] {
            if let Some((m, c, i)) = link_inertial(&robot.links[*x])? {
                parts.push((
                    m,
                    pose.rot * c + pose.trans,
                    pose.rot * i * pose.rot.transpose(),
                ));
            }
        }
        let mass: f64 = parts.iter().map(|p| p.0).sum();
        let primary = g.link_name(primaries[b]).to_string();
        if mass.is_nan() || mass <= 0.0 || mass.is_infinite() {
            let names: Vec<&str> = members[b].iter().map(|(x, _)| g.link_name(*x)).collect();
            return Err(ParseErrorKind::Mass {
                link: primary,
                reason: format!(
                    "missing: the body moved by joint '{}' (links {}) has no <inertial> with positive mass",
                    joint_names[b - 1],
                    names.join(", ")
                ),
            });
        }
        let com: Vector3<f64> = parts.iter().map(|p| p.1 * p.0).sum::<Vector3<f64>>() / mass;
        let mut inertia = Matrix3::zeros();
        for (m, c, i) in &parts {
            let d = c - com;
            inertia += i + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * *m;
        }
        inertia = (inertia + inertia.transpose()) * 0.5;
        if !com.iter().chain(inertia.iter()).all(|v| v.is_finite()) {
            return Err(ParseErrorKind::Inertia {
                link: primary,
                reason: "the merged body inertia is not finite".to_string(),
            });
        }
        let ra = frame_rots[b];
        bodies.push(BodyModel {
            mass,
            com: ra.transpose() * com,
            inertia: ra.transpose() * inertia * ra,
            frame_rot: ra,
        });
    }

    // Internal joint placements: rot = R_a(parent)ᵀ R_chain R_a(child).
    let joints: Vec<JointModel> = (0..nv)
        .map(|k| {
            let rap = frame_rots[k];
            let rac = frame_rots[k + 1];
            let cp = &chain_poses[k];
            let rot = rap.transpose() * cp.rot * rac;
            let (rot, perm) = match signed_perm(&rot) {
                Some((exact, p)) => (exact, Some(p)),
                None => (rot, None),
            };
            JointModel {
                rot,
                perm,
                trans: rap.transpose() * cp.trans,
            }
        })
        .collect();

    let links = link_map
        .into_iter()
        .map(|(k, (b, p))| (k, (b, p.to_isometry())))
        .collect();
    let body_links = primaries
        .iter()
        .map(|&l| g.link_name(l).to_string())
        .collect();
    Ok(Model {
        nv,
        joint_names,
        limits,
        dynamics,
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        joints,
        bodies,
        body_links,
        links,
        axes,
        tip_link: g.link_name(tip_idx).to_string(),
        source_name: source_name.to_string(),
    })
}

fn joint_dynamics(joint: &urdf_rs::Joint) -> std::result::Result<JointDynamics, ParseErrorKind> {
    let Some(d) = &joint.dynamics else {
        return Ok(JointDynamics::default());
    };
    for (name, v) in [("damping", d.damping), ("friction", d.friction)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ParseErrorKind::Value {
                element: format!("joint '{}' <dynamics>", joint.name),
                reason: format!("{name} = {v} must be a finite number >= 0"),
            });
        }
    }
    Ok(JointDynamics {
        damping: d.damping,
        friction: d.friction,
    })
}

fn joint_limits(joint: &urdf_rs::Joint) -> std::result::Result<JointLimits, ParseErrorKind> {
    let l = &joint.limit;
    let element = || format!("joint '{}' <limit>", joint.name);
    for (name, v) in [
        ("lower", l.lower),
        ("upper", l.upper),
        ("velocity", l.velocity),
        ("effort", l.effort),
    ] {
        if v.is_nan() {
            return Err(ParseErrorKind::Value {
                element: element(),
                reason: format!("{name} is not a number"),
            });
        }
    }
    for (name, v) in [("velocity", l.velocity), ("effort", l.effort)] {
        if v < 0.0 {
            return Err(ParseErrorKind::Value {
                element: element(),
                reason: format!("{name} = {v} is negative"),
            });
        }
    }
    let unlimited = |v: f64| if v == 0.0 { f64::INFINITY } else { v };
    let (lower, upper) = match joint.joint_type {
        JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
        _ => {
            if l.lower >= l.upper {
                return Err(ParseErrorKind::Value {
                    element: element(),
                    reason: format!(
                        "a revolute joint needs lower < upper (got lower = {}, upper = {}; is <limit> missing?)",
                        l.lower, l.upper
                    ),
                });
            }
            (l.lower, l.upper)
        }
    };
    Ok(JointLimits {
        lower,
        upper,
        velocity: unlimited(l.velocity),
        effort: unlimited(l.effort),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_nalgebra_euler() {
        let (r, p, y) = (0.3, -1.1, 2.2);
        let ours = rpy_matrix(r, p, y);
        let theirs = Rotation3::from_euler_angles(r, p, y);
        assert!((ours - theirs.matrix()).amax() < 1e-15);
        let composed = Rotation3::from_axis_angle(&Vector3::z_axis(), y)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), p)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), r);
        assert!((ours - composed.matrix()).amax() < 1e-15);
    }

    #[test]
    fn signed_permutations_are_detected_and_snapped() {
        let h = std::f64::consts::FRAC_PI_2;
        let r = rpy_matrix(h, 0.0, -h);
        assert!(r.iter().any(|v| v.abs() > 0.0 && v.abs() < 1e-15));
        let (exact, p) = signed_perm(&r).unwrap();
        assert!(exact.iter().all(|v| *v == 0.0 || v.abs() == 1.0));
        assert!((exact - r).amax() < 1e-15);
        for j in 0..3 {
            assert_eq!(exact[(p.idx[j], j)], p.sign[j]);
        }
        assert!(signed_perm(&rpy_matrix(h + 3.7e-6, 0.0, 0.0)).is_none());
        assert!(signed_perm(&rpy_matrix(0.3, 0.0, 0.0)).is_none());
        assert!(signed_perm(&Matrix3::identity()).is_some());
    }

    #[test]
    fn frame_for_axis_is_a_rotation_onto_the_axis() {
        for a in [
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, -1.0, 0.0),
            Vector3::new(0.3, -0.5, 0.8).normalize(),
        ] {
            let r = frame_for_axis(&a);
            assert!((r * Vector3::z() - a).norm() < 1e-15);
            assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-15);
            assert!((r.determinant() - 1.0).abs() < 1e-15);
        }
        let r = frame_for_axis(&Vector3::new(0.0, -1.0, 0.0));
        assert!(r.iter().all(|v| *v == 0.0 || v.abs() == 1.0));
    }
}
