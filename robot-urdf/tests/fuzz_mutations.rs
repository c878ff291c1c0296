//! Property test: many mutations of the shipped URDFs (byte flips, deletions,
//! duplicated elements and lines, random numbers in attributes, renamed
//! references, inserted xacro) never panic; every failure is a typed
//! `Error::Urdf`, and every accepted model runs all algorithms without panic.

mod common;

use common::*;
use nalgebra::Vector3;
use proptest::prelude::*;
use robot_urdf::{
    coriolis_centrifugal, coriolis_matrix, crba, external_force_torques, forward_dynamics,
    forward_kinematics, gravity, nonlinear_effects, point_jacobian, rnea, Data, Error, Model,
};

#[derive(Debug, Clone)]
enum Mutation {
    FlipByte(usize, u8),
    Delete(usize, usize),
    DuplicateLine(usize),
    DuplicateTag(usize),
    Number(usize, String),
    Rename(usize, usize),
    Insert(usize, &'static str),
}

fn number_text() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
        (-1.0f64..1.0).prop_map(|v| v.to_string()),
        Just("0".to_string()),
        Just("-0".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e308".to_string()),
        Just("-1e-320".to_string()),
        Just("abc".to_string()),
        Just(String::new()),
        Just("1 2".to_string()),
    ]
}

const SNIPPETS: &[&str] = &[
    "<xacro:macro name=\"m\"/>",
    "${pi}",
    "<joint name=\"extra\" type=\"fixed\"><parent link=\"a\"/><child link=\"b\"/></joint>",
    "<link name=\"orphan\"/>",
    "<inertial><mass value=\"1\"/></inertial>",
    "</link>",
    "<link>",
    "<!--",
    "&amp;",
    "&bogus;",
    "\u{0}",
    "<robot name=\"again\">",
];

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::FlipByte(i, b)),
        (any::<usize>(), 1usize..200).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<usize>().prop_map(Mutation::DuplicateLine),
        any::<usize>().prop_map(Mutation::DuplicateTag),
        (any::<usize>(), number_text()).prop_map(|(i, t)| Mutation::Number(i, t)),
        (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Mutation::Rename(i, j)),
        (any::<usize>(), 0usize..SNIPPETS.len())
            .prop_map(|(i, k)| Mutation::Insert(i, SNIPPETS[k])),
    ]
}

/// Byte ranges of the attribute values (between quotes).
fn attribute_values(s: &str) -> Vec<(usize, usize)> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < b.len() {
        if b[i] == b'=' && b[i + 1] == b'"' {
            let start = i + 2;
            if let Some(len) = s[start..].find('"') {
                out.push((start, start + len));
                i = start + len;
            }
        }
        i += 1;
    }
    out
}

fn floor_char(s: &str, mut i: usize) -> usize {
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(s: &str, m: &Mutation) -> String {
    if s.is_empty() {
        return s.to_string();
    }
    match m {
        Mutation::FlipByte(i, b) => {
            let mut bytes = s.as_bytes().to_vec();
            let k = i % bytes.len();
            bytes[k] = *b;
            String::from_utf8_lossy(&bytes).into_owned()
        }
        Mutation::Delete(i, n) => {
            let a = floor_char(s, i % s.len());
            let e = floor_char(s, a + n);
            format!("{}{}", &s[..a], &s[e..])
        }
        Mutation::DuplicateLine(i) => {
            let lines: Vec<&str> = s.lines().collect();
            let k = i % lines.len();
            let mut out = Vec::with_capacity(lines.len() + 1);
            for (j, l) in lines.iter().enumerate() {
                out.push(*l);
                if j == k {
                    out.push(*l);
                }
            }
            out.join("\n")
        }
        Mutation::DuplicateTag(i) => {
            let starts: Vec<usize> = s.match_indices('<').map(|(p, _)| p).collect();
            if starts.is_empty() {
                return s.to_string();
            }
            let a = starts[i % starts.len()];
            match s[a..].find('>') {
                Some(len) => {
                    let tag = &s[a..a + len + 1];
                    format!("{}{}{}", &s[..a], tag, &s[a..])
                }
                None => s.to_string(),
            }
        }
        Mutation::Number(i, t) => {
            let vals = attribute_values(s);
            if vals.is_empty() {
                return s.to_string();
            }
            let (a, e) = vals[i % vals.len()];
            // Replace one whitespace-separated token of the value.
            let tokens: Vec<&str> = s[a..e].split(' ').collect();
            let k = (i / vals.len().max(1)) % tokens.len();
            let mut new_tokens: Vec<String> = tokens.iter().map(|x| x.to_string()).collect();
            new_tokens[k] = t.clone();
            format!("{}{}{}", &s[..a], new_tokens.join(" "), &s[e..])
        }
        Mutation::Rename(i, j) => {
            let vals: Vec<(usize, usize)> = attribute_values(s)
                .into_iter()
                .filter(|(a, _)| s[..*a].ends_with("link=\"") || s[..*a].ends_with("name=\""))
                .collect();
            if vals.is_empty() {
                return s.to_string();
            }
            let (a, e) = vals[i % vals.len()];
            let (c, d) = vals[j % vals.len()];
            let name = s[c..d].to_string();
            format!("{}{}{}", &s[..a], name, &s[e..])
        }
        Mutation::Insert(i, snip) => {
            let a = floor_char(s, i % s.len());
            format!("{}{}{}", &s[..a], snip, &s[a..])
        }
    }
}

fn exercise(model: &Model) {
    let n = model.nv();
    let mut data = Data::new(model);
    let q: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.5).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.7 - 0.2 * i as f64).collect();
    let _ = rnea(model, &mut data, &q, &qd, &qd);
    let _ = crba(model, &mut data, &q);
    let _ = gravity(model, &mut data, &q);
    let _ = nonlinear_effects(model, &mut data, &q, &qd);
    let _ = coriolis_matrix(model, &mut data, &q, &qd);
    let _ = coriolis_centrifugal(model, &mut data, &q);
    let _ = forward_dynamics(model, &mut data, &q, &qd, &qd, None);
    let _ = forward_kinematics(model, &mut data, &q);
    let f = Vector3::new(1.0, 2.0, 3.0);
    let _ = external_force_torques(model, &mut data, &q, n, &f, &f);
    let _ = point_jacobian(model, &mut data, &q, n, &f);
    for b in 0..=n {
        let _ = model.body_com(b);
        let _ = model.body_inertia(b);
    }
}

fn sources() -> Vec<String> {
    shipped_files().iter().map(|p| read(p)).collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_urdfs_never_panic(file in 0usize..4, muts in prop::collection::vec(mutation(), 1..5)) {
        let srcs = sources();
        let mut s = srcs[file].clone();
        for m in &muts {
            s = apply(&s, m);
        }
        match Model::from_urdf_str(&s, None, None) {
            Ok(model) => exercise(&model),
            Err(Error::Urdf { kind, .. }) => {
                let msg = kind.to_string();
                prop_assert!(!msg.is_empty());
                // urdf-rs must not have panicked (the guard would say so).
                prop_assert!(!msg.contains("panicked"), "urdf-rs panicked on {:?}", muts);
            }
            Err(e) => prop_assert!(false, "unexpected error type {e}"),
        }
    }
}

#[test]
fn every_mutation_kind_changes_something() {
    // Guard against a mutator that silently does nothing.
    let s = read(&manifest_path("../models/tiago_head.urdf"));
    for m in [
        Mutation::FlipByte(100, b'#'),
        Mutation::Delete(300, 10),
        Mutation::DuplicateLine(30),
        Mutation::DuplicateTag(5),
        Mutation::Number(7, "nan".to_string()),
        Mutation::Rename(0, 3),
        Mutation::Insert(500, "${x}"),
    ] {
        assert_ne!(apply(&s, &m), s, "{m:?}");
    }
}
