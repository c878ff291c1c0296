//! Mutated controller files never panic the loader or the step: each
//! mutation of a valid file (a number changed, a value replaced by another
//! type, an array shortened or emptied, a key removed, the text cut or a
//! byte flipped) either loads and steps with finite torques within their
//! limits, or is a typed error. The cargo-fuzz target `controller` (in
//! `fuzz/`, nightly) explores the same property without a generator.

use lpv_model::{Design, LpvModel};
use lpv_runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_runtime::Controller;
use lpv_synth::export::controller_file;
use proptest::prelude::*;
use serde_json::Value;
use std::sync::OnceLock;

fn base() -> &'static (String, Value) {
    static BASE: OnceLock<(String, Value)> = OnceLock::new();
    BASE.get_or_init(|| {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
        let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
        let lpv = LpvModel::from_design(&design).unwrap();
        let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
        let urdf = std::fs::read_to_string(&design.robot.urdf).unwrap();
        let text = controller_file(&gains, &lpv, &urdf, "head.urdf")
            .unwrap()
            .to_json_string()
            .unwrap();
        let v = serde_json::from_str(&text).unwrap();
        (text, v)
    })
}

/// Every path to a leaf or container of `v`, as (key or index) lists.
fn paths(v: &Value, prefix: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    out.push(prefix.clone());
    match v {
        Value::Object(o) => {
            for (k, x) in o {
                prefix.push(Value::String(k.clone()));
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(Value::from(i));
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    let mut cur = v;
    for p in path {
        cur = match p {
            Value::String(k) => &mut cur[k.as_str()],
            Value::Number(i) => &mut cur[i.as_u64().unwrap() as usize],
            _ => unreachable!(),
        };
    }
    cur
}

fn replacement(kind: u8, x: f64) -> Value {
    match kind % 8 {
        0 => Value::from(x),
        1 => Value::from(-x * 1e300),
        2 => Value::from(0),
        3 => Value::String("nan".into()),
        4 => Value::Null,
        5 => Value::Array(vec![]),
        6 => Value::Bool(true),
        _ => serde_json::json!({"slot": (x.abs() * 1000.0) as u64}),
    }
}

/// Loads `text`; if it loads, steps it with ordinary and bad measurements.
fn exercise(text: &str) {
    let Ok(mut c) = Controller::from_json_str(text) else {
        return;
    };
    let (ny, nr, nu) = (c.n_y(), c.n_ref(), c.n_u());
    let mut tau = vec![0.0; nu];
    let q0 = vec![0.1; nu];
    let _ = c.reset(&q0);
    let u_max = c.model().u_max.clone();
    for k in 0..20 {
        let y: Vec<f64> = (0..ny)
            .map(|r| {
                if k == 7 {
                    f64::NAN
                } else {
                    0.05 * (k + r) as f64
                }
            })
            .collect();
        let q_ref = vec![0.2; nr];
        c.step(&y, &q_ref, &mut tau).unwrap();
        for (t, u) in tau.iter().zip(&u_max) {
            assert!(t.is_finite() && t.abs() <= *u, "tau {t} limit {u}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, .. ProptestConfig::default() })]

    #[test]
    fn a_mutated_value_is_an_error_or_a_working_controller(
        pick in any::<prop::sample::Index>(),
        kind in any::<u8>(),
        x in -10.0f64..10.0,
    ) {
        let (_, v) = base();
        let mut all = vec![];
        paths(v, &mut vec![], &mut all);
        let path = pick.get(&all[1..]);
        let mut w = v.clone();
        *at(&mut w, path) = replacement(kind, x);
        exercise(&serde_json::to_string(&w).unwrap());
    }

    #[test]
    fn a_removed_key_or_element_is_an_error_or_a_working_controller(
        pick in any::<prop::sample::Index>(),
    ) {
        let (_, v) = base();
        let mut all = vec![];
        paths(v, &mut vec![], &mut all);
        let path = pick.get(&all[1..]);
        let mut w = v.clone();
        let (last, parent) = path.split_last().unwrap();
        match (at(&mut w, parent), last) {
            (Value::Object(o), Value::String(k)) => { o.remove(k); }
            (Value::Array(a), Value::Number(i)) => { a.remove(i.as_u64().unwrap() as usize); }
            _ => {}
        }
        exercise(&serde_json::to_string(&w).unwrap());
    }

    #[test]
    fn cut_or_flipped_text_is_an_error_or_a_working_controller(
        cut in any::<prop::sample::Index>(),
        flip in any::<u8>(),
    ) {
        let (text, _) = base();
        let bytes = text.as_bytes();
        let i = cut.index(bytes.len());
        let _ = Controller::from_json_str(std::str::from_utf8(&bytes[..i]).unwrap_or(""));
        let mut b = bytes.to_vec();
        b[i] ^= flip | 1;
        if let Ok(s) = std::str::from_utf8(&b) {
            exercise(s);
        }
    }
}
