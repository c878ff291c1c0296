//! Parsing: chain selection, fixed-joint merging, limits, and one test per
//! class of bad input (each error names the element at fault).

mod common;

use common::*;
use nalgebra::Vector3;
use robot_urdf::{crba, rnea, Data, Error, Model, ParseErrorKind};

fn tiago_xml() -> String {
    read(&manifest_path("../models/tiago_head.urdf"))
}

fn kind(r: Result<Model, Error>) -> ParseErrorKind {
    match r {
        Err(Error::Urdf { kind, .. }) => kind,
        Err(e) => panic!("unexpected error {e}"),
        Ok(_) => panic!("parsed a bad URDF"),
    }
}

fn parse(xml: &str) -> Result<Model, Error> {
    Model::from_urdf_str(xml, None, None)
}

#[test]
fn malformed_xml() {
    let xml = tiago_xml();
    let cut = &xml[..xml.len() / 2];
    assert!(matches!(kind(parse(cut)), ParseErrorKind::Xml(_)));
    let k = kind(parse(&xml.replace("</robot>", "</robt>")));
    assert!(matches!(k, ParseErrorKind::Xml(_)), "{k}");
    // A missing required attribute of <mass>.
    let k = kind(parse(&xml.replace("<mass value=\"0.622\"/>", "<mass/>")));
    assert!(matches!(k, ParseErrorKind::Xml(_)), "{k}");
}

#[test]
fn file_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("robot-urdf-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken_head.urdf");
    std::fs::write(&path, "<robot name=\"x\"><link name=\"a\"></robot>").unwrap();
    let e = Model::from_urdf_file(&path, None, None).unwrap_err();
    assert!(e.to_string().contains("broken_head.urdf"), "{e}");
    let e = Model::from_urdf_file(dir.join("missing.urdf"), None, None).unwrap_err();
    assert!(
        matches!(e, Error::Io { .. }) && e.to_string().contains("missing.urdf"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unexpanded_xacro() {
    let xml = tiago_xml().replace(
        "<link name=\"torso_lift_link\"/>",
        "<xacro:property name=\"L\" value=\"0.098\"/>\n  <link name=\"torso_lift_link\"/>",
    );
    let k = kind(parse(&xml));
    assert!(matches!(k, ParseErrorKind::Xacro { .. }), "{k}");
    let xml = tiago_xml().replace("xyz=\"0 0 0.098\"", "xyz=\"0 0 ${L}\"");
    match kind(parse(&xml)) {
        ParseErrorKind::Xacro { line, snippet } => {
            assert!(snippet.starts_with("${L}"));
            assert!(line > 1);
        }
        k => panic!("{k}"),
    }
}

#[test]
fn missing_or_bad_mass() {
    let xml = tiago_xml();
    // A moving link with no <inertial>.
    let start = xml.find("<link name=\"head_2_link\">").unwrap();
    let end = xml[start..].find("</link>").unwrap() + start + "</link>".len();
    let no_inertial = format!(
        "{}<link name=\"head_2_link\"/>{}",
        &xml[..start],
        &xml[end..]
    );
    match kind(parse(&no_inertial)) {
        ParseErrorKind::Mass { link, reason } => {
            assert_eq!(link, "head_2_link");
            assert!(reason.contains("missing"), "{reason}");
        }
        k => panic!("{k}"),
    }
    for bad in ["-0.661", "0", "nan", "inf"] {
        let x = xml.replace(
            "<mass value=\"0.661\"/>",
            &format!("<mass value=\"{bad}\"/>"),
        );
        match kind(parse(&x)) {
            ParseErrorKind::Mass { link, .. } => assert_eq!(link, "head_2_link"),
            k => panic!("mass {bad}: {k}"),
        }
    }
}

#[test]
fn bad_inertia() {
    let xml = tiago_xml();
    let not_pd = xml.replace("ixx=\"4.620e-3\"", "ixx=\"-4.620e-3\"");
    match kind(parse(&not_pd)) {
        ParseErrorKind::Inertia { link, reason } => {
            assert_eq!(link, "head_2_link");
            assert!(reason.contains("positive definite"), "{reason}");
        }
        k => panic!("{k}"),
    }
    let triangle = xml.replace("izz=\"3.132e-3\"", "izz=\"12e-3\"");
    match kind(parse(&triangle)) {
        ParseErrorKind::Inertia { link, reason } => {
            assert_eq!(link, "head_2_link");
            assert!(reason.contains("triangle"), "{reason}");
        }
        k => panic!("{k}"),
    }
    // Off-diagonal terms making it indefinite.
    let indefinite = xml.replace(
        "ixx=\"1.192e-3\" ixy=\"0\"",
        "ixx=\"1.192e-3\" ixy=\"5e-3\"",
    );
    assert!(matches!(
        kind(parse(&indefinite)),
        ParseErrorKind::Inertia { .. }
    ));
}

#[test]
fn unknown_links() {
    let xml = tiago_xml().replace(
        "<parent link=\"head_1_link\"/>",
        "<parent link=\"head_one\"/>",
    );
    match kind(parse(&xml)) {
        ParseErrorKind::UnknownLink {
            referenced_by,
            name,
        } => {
            assert_eq!(name, "head_one");
            assert!(referenced_by.contains("head_2_joint"), "{referenced_by}");
        }
        k => panic!("{k}"),
    }
    let k = kind(Model::from_urdf_str(&tiago_xml(), Some("nope"), None));
    assert!(
        matches!(k, ParseErrorKind::UnknownLink { ref name, .. } if name == "nope"),
        "{k}"
    );
    let k = kind(Model::from_urdf_str(&tiago_xml(), None, Some("nope")));
    assert!(
        matches!(k, ParseErrorKind::UnknownLink { ref name, .. } if name == "nope"),
        "{k}"
    );
}

#[test]
fn cycles_and_multiple_parents() {
    let link = |n: &str| {
        format!("<link name=\"{n}\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>")
    };
    let joint = |n: &str, p: &str, c: &str| {
        format!("<joint name=\"{n}\" type=\"continuous\"><parent link=\"{p}\"/><child link=\"{c}\"/><axis xyz=\"0 0 1\"/></joint>")
    };
    let cycle = format!(
        "<robot name=\"c\">{}{}{}{}{}</robot>",
        link("a"),
        link("b"),
        link("c"),
        joint("ab", "a", "b"),
        joint("ba", "b", "a")
    );
    match kind(parse(&cycle)) {
        ParseErrorKind::Cycle { joints } => assert_eq!(joints.len(), 2),
        k => panic!("{k}"),
    }
    let two_parents = format!(
        "<robot name=\"c\">{}{}{}{}{}</robot>",
        link("a"),
        link("b"),
        link("c"),
        joint("ab", "a", "b"),
        joint("cb", "c", "b")
    );
    assert!(
        matches!(kind(parse(&two_parents)), ParseErrorKind::MultipleParents { ref link, .. } if link == "b")
    );
    let dup = format!("<robot name=\"c\">{}{}</robot>", link("a"), link("a"));
    assert!(matches!(
        kind(parse(&dup)),
        ParseErrorKind::Duplicate {
            element: "link",
            ..
        }
    ));
}

#[test]
fn axes_zero_length_and_normalised() {
    let xml = tiago_xml();
    let zero = xml.replacen("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 0\"/>", 1);
    match kind(parse(&zero)) {
        ParseErrorKind::Axis { joint, .. } => assert_eq!(joint, "head_1_joint"),
        k => panic!("{k}"),
    }
    // A non-unit axis is normalised: same dynamics.
    let scaled = xml.replace("<axis xyz=\"0 0 1\"/>", "<axis xyz=\"0 0 7.5\"/>");
    let (a, b) = (parse(&xml).unwrap(), parse(&scaled).unwrap());
    let (mut da, mut db) = (Data::new(&a), Data::new(&b));
    let q = [0.3, -0.4];
    let t1 = rnea(&a, &mut da, &q, &[1.0, 2.0], &[3.0, 4.0])
        .unwrap()
        .clone();
    let t2 = rnea(&b, &mut db, &q, &[1.0, 2.0], &[3.0, 4.0])
        .unwrap()
        .clone();
    assert!((t1 - t2).amax() < 1e-15);
    assert!((b.joint_axis(0).unwrap() - Vector3::z()).norm() < 1e-15);
}

#[test]
fn unsupported_joint_types_in_the_chain() {
    for ty in ["prismatic", "planar", "floating"] {
        let xml = tiago_xml().replace(
            "<joint name=\"head_2_joint\" type=\"revolute\">",
            &format!("<joint name=\"head_2_joint\" type=\"{ty}\">"),
        );
        match kind(parse(&xml)) {
            ParseErrorKind::UnsupportedJoint { joint, joint_type } => {
                assert_eq!(joint, "head_2_joint");
                assert_eq!(joint_type, ty);
            }
            k => panic!("{ty}: {k}"),
        }
    }
}

#[test]
fn limits_and_continuous_joints() {
    let xml = tiago_xml();
    // Revolute without <limit>.
    let start = xml.find("<limit lower=\"-1.0471975511965976\"").unwrap();
    let end = xml[start..].find("/>").unwrap() + start + 2;
    let no_limit = format!("{}{}", &xml[..start], &xml[end..]);
    match kind(parse(&no_limit)) {
        ParseErrorKind::Value { element, .. } => assert!(element.contains("head_2_joint")),
        k => panic!("{k}"),
    }
    // Continuous: infinite position limits, velocity/effort kept.
    let cont = xml.replace(
        "<joint name=\"head_1_joint\" type=\"revolute\">",
        "<joint name=\"head_1_joint\" type=\"continuous\">",
    );
    let m = parse(&cont).unwrap();
    let l = m.joint_limits()[0];
    assert!(l.lower == f64::NEG_INFINITY && l.upper == f64::INFINITY);
    assert_eq!((l.velocity, l.effort), (3.0, 6.0));
    // Continuous without <limit>: everything unlimited.
    let cont_nolimit = format!("{}{}", &cont[..start], &cont[end..])
        .replace("type=\"revolute\"", "type=\"continuous\"");
    let m = parse(&cont_nolimit).unwrap();
    assert_eq!(m.joint_limits()[1].velocity, f64::INFINITY);
    // NaN in an origin.
    let nan = xml.replace("xyz=\"0 0 0.098\"", "xyz=\"0 0 nan\"");
    match kind(parse(&nan)) {
        ParseErrorKind::Value { element, .. } => {
            assert!(element.contains("head_2_joint"), "{element}")
        }
        k => panic!("{k}"),
    }
}

/// A branched tree: base → j1 → l1 → {j2a → a (→ fixed tool), j2b → b}, plus a
/// fixed camera on l1 and a prismatic branch on the base.
fn branched() -> String {
    let inertial = "<inertial><origin xyz=\"0.1 0 0\"/><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>";
    let link = |n: &str| format!("<link name=\"{n}\">{inertial}</link>");
    let joint = |n: &str, t: &str, p: &str, c: &str, xyz: &str| {
        format!("<joint name=\"{n}\" type=\"{t}\"><parent link=\"{p}\"/><child link=\"{c}\"/><origin xyz=\"{xyz}\" rpy=\"0.1 0.2 0.3\"/><axis xyz=\"0 1 0\"/><limit lower=\"-1\" upper=\"1\" velocity=\"1\" effort=\"1\"/></joint>")
    };
    [
        "<robot name=\"tree\"><link name=\"base\"/>".to_string(),
        link("l1"),
        link("a"),
        link("b"),
        link("tool"),
        link("camera"),
        link("slider"),
        joint("j1", "revolute", "base", "l1", "0 0 0.2"),
        joint("j2a", "revolute", "l1", "a", "0.3 0 0"),
        joint("j2b", "continuous", "l1", "b", "0 0.3 0"),
        joint("tool_fixed", "fixed", "a", "tool", "0.2 0 0"),
        joint("cam_fixed", "fixed", "l1", "camera", "0 0 0.1"),
        joint("slide", "prismatic", "base", "slider", "1 0 0"),
        "</robot>".to_string(),
    ]
    .concat()
}

#[test]
fn chain_selection_in_a_tree() {
    let xml = branched();
    match kind(parse(&xml)) {
        ParseErrorKind::Chain(m) => {
            assert!(m.contains("a, b, slider"), "{m}");
        }
        k => panic!("{k}"),
    }
    let m = Model::from_urdf_str(&xml, None, Some("tool")).unwrap();
    assert_eq!(m.joint_names(), ["j1", "j2a"]);
    assert_eq!(m.link_names(), ["base", "l1", "a"]);
    assert_eq!(m.tip_link(), "tool");
    // The camera is merged into l1, the tool into a; b (moving branch) is not in the model.
    assert_eq!(m.body_index("camera"), Some(1));
    assert_eq!(m.body_index("tool"), Some(2));
    assert_eq!(m.body_index("b"), None);
    assert_eq!(m.body_mass(1).unwrap(), 2.0);
    assert_eq!(m.body_mass(2).unwrap(), 2.0);
    // Tip in the middle: only j1.
    let m1 = Model::from_urdf_str(&xml, Some("base"), Some("l1")).unwrap();
    assert_eq!(m1.nv(), 1);
    // Base not above tip.
    let k = kind(Model::from_urdf_str(&xml, Some("a"), Some("b")));
    assert!(matches!(k, ParseErrorKind::Chain(_)), "{k}");
    // A prismatic joint in the chosen chain.
    let k = kind(Model::from_urdf_str(&xml, None, Some("slider")));
    assert!(matches!(k, ParseErrorKind::UnsupportedJoint { ref joint, .. } if joint == "slide"));
    // Sub-chain from a non-root base.
    let m2 = Model::from_urdf_str(&xml, Some("l1"), Some("b")).unwrap();
    assert_eq!(m2.joint_names(), ["j2b"]);
}

#[test]
fn fixed_joint_merging_equals_a_premerged_body() {
    // link2 + a fixed, rotated, offset "tool" vs one link with the combined
    // inertia computed by hand (parallel axes, rotations).
    let (m1, c1) = (1.5, Vector3::new(0.15, 0.0, 0.0));
    let i1 = nalgebra::Matrix3::from_diagonal(&Vector3::new(1.2e-3, 1.185e-2, 1.185e-2));
    let (m2, c2_local) = (0.7, Vector3::new(0.02, 0.01, -0.03));
    let i2_local = nalgebra::Matrix3::from_diagonal(&Vector3::new(4e-4, 6e-4, 5e-4));
    // Tool frame: at (0.3, 0.05, 0) rotated by rpy (0.4, -0.2, 1.0).
    let rot = nalgebra::Rotation3::from_euler_angles(0.4, -0.2, 1.0);
    let p = Vector3::new(0.3, 0.05, 0.0);
    let c2 = rot * c2_local + p;
    let m = m1 + m2;
    let c = (c1 * m1 + c2 * m2) / m;
    let pa = |d: Vector3<f64>, mm: f64| {
        (nalgebra::Matrix3::identity() * d.norm_squared() - d * d.transpose()) * mm
    };
    let i =
        i1 + pa(c1 - c, m1) + rot.matrix() * i2_local * rot.matrix().transpose() + pa(c2 - c, m2);
    let inertia = |c: &Vector3<f64>, i: &nalgebra::Matrix3<f64>, m: f64| {
        format!(
            "<inertial><origin xyz=\"{} {} {}\"/><mass value=\"{m}\"/><inertia ixx=\"{:e}\" ixy=\"{:e}\" ixz=\"{:e}\" iyy=\"{:e}\" iyz=\"{:e}\" izz=\"{:e}\"/></inertial>",
            c.x, c.y, c.z, i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]
        )
    };
    let head = "<robot name=\"m\"><link name=\"base\"/>\
        <joint name=\"j1\" type=\"revolute\"><parent link=\"base\"/><child link=\"l1\"/><axis xyz=\"0 0 1\"/><limit lower=\"-3\" upper=\"3\" velocity=\"1\" effort=\"1\"/></joint>\
        <link name=\"l1\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial></link>\
        <joint name=\"j2\" type=\"revolute\"><parent link=\"l1\"/><child link=\"l2\"/><origin xyz=\"0 0 0.1\" rpy=\"1.0 0 0\"/><axis xyz=\"0 1 0\"/><limit lower=\"-3\" upper=\"3\" velocity=\"1\" effort=\"1\"/></joint>";
    let separate = format!(
        "{head}<link name=\"l2\">{}</link><joint name=\"t\" type=\"fixed\"><parent link=\"l2\"/><child link=\"tool\"/><origin xyz=\"0.3 0.05 0\" rpy=\"0.4 -0.2 1.0\"/></joint><link name=\"tool\">{}</link></robot>",
        inertia(&c1, &i1, m1),
        inertia(&c2_local, &i2_local, m2)
    );
    let merged = format!(
        "{head}<link name=\"l2\">{}</link></robot>",
        inertia(&c, &i, m)
    );
    let (a, b) = (parse(&separate).unwrap(), parse(&merged).unwrap());
    assert!((a.body_com(2).unwrap() - c).norm() < 1e-15);
    assert!((a.body_inertia(2).unwrap() - i).amax() < 1e-15);
    let (mut da, mut db) = (Data::new(&a), Data::new(&b));
    let mut r = rng(41);
    for _ in 0..20 {
        let q = random_state(&mut r, 2, 3.0);
        let qd = random_state(&mut r, 2, 3.0);
        let qdd = random_state(&mut r, 2, 3.0);
        let ta = rnea(&a, &mut da, q.as_slice(), qd.as_slice(), qdd.as_slice())
            .unwrap()
            .clone();
        let tb = rnea(&b, &mut db, q.as_slice(), qd.as_slice(), qdd.as_slice())
            .unwrap()
            .clone();
        assert!((ta - tb).amax() < 1e-12);
        let ma = crba(&a, &mut da, q.as_slice()).unwrap().clone();
        let mb = crba(&b, &mut db, q.as_slice()).unwrap();
        assert!((ma - mb).amax() < 1e-14);
    }
}
