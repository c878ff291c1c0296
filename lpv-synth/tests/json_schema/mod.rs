//! A small JSON Schema validator of the subset `docs/controller.schema.json`
//! uses: `type`, `required`, `properties`, `additionalProperties: false`,
//! `items`, `$ref` (local `#/$defs/...`), `const`, `enum`, `oneOf`,
//! `minimum`, `exclusiveMinimum`, `minItems`, `maxItems`. A keyword outside
//! that subset panics, so the schema cannot silently outgrow the checker.
//! No JSON Schema crate is light enough to add for the tests that use it
//! (`lpv-synth/tests/controller_schema.rs`, `tests/replay.rs`).
#![allow(dead_code)]

use serde_json::Value;

const KNOWN: &[&str] = &[
    "$schema",
    "$id",
    "title",
    "description",
    "type",
    "required",
    "properties",
    "additionalProperties",
    "items",
    "$ref",
    "$defs",
    "const",
    "enum",
    "oneOf",
    "minimum",
    "exclusiveMinimum",
    "minItems",
    "maxItems",
];

fn type_ok(t: &str, v: &Value) -> bool {
    match t {
        "object" => v.is_object(),
        "array" => v.is_array(),
        "string" => v.is_string(),
        "number" => v.is_number(),
        "integer" => v.is_u64() || v.is_i64(),
        "boolean" => v.is_boolean(),
        "null" => v.is_null(),
        other => panic!("schema type `{other}` unknown to the checker"),
    }
}

/// Errors of `v` against `s` (empty: valid), each with its JSON path.
fn validate(root: &Value, s: &Value, v: &Value, path: &str, errs: &mut Vec<String>) {
    let s = s.as_object().expect("a schema is an object");
    for k in s.keys() {
        assert!(
            KNOWN.contains(&k.as_str()),
            "schema keyword `{k}` unknown to the checker"
        );
    }
    if let Some(r) = s.get("$ref") {
        let name = r
            .as_str()
            .unwrap()
            .strip_prefix("#/$defs/")
            .expect("local $ref");
        validate(root, &root["$defs"][name], v, path, errs);
    }
    if let Some(t) = s.get("type") {
        let ok = match t {
            Value::String(t) => type_ok(t, v),
            Value::Array(ts) => ts.iter().any(|t| type_ok(t.as_str().unwrap(), v)),
            _ => panic!("bad type"),
        };
        if !ok {
            errs.push(format!("{path}: not of type {t}"));
            return;
        }
    }
    if let Some(c) = s.get("const") {
        if v != c {
            errs.push(format!("{path}: not {c}"));
        }
    }
    if let Some(Value::Array(e)) = s.get("enum") {
        if !e.contains(v) {
            errs.push(format!("{path}: {v} not one of {e:?}"));
        }
    }
    if let Some(Value::Array(alts)) = s.get("oneOf") {
        let n_ok = alts
            .iter()
            .filter(|a| {
                let mut e = vec![];
                validate(root, a, v, path, &mut e);
                e.is_empty()
            })
            .count();
        if n_ok != 1 {
            errs.push(format!("{path}: matches {n_ok} of the oneOf alternatives"));
        }
    }
    if let (Some(m), Some(x)) = (s.get("minimum").and_then(Value::as_f64), v.as_f64()) {
        if x < m {
            errs.push(format!("{path}: {x} < {m}"));
        }
    }
    if let (Some(m), Some(x)) = (
        s.get("exclusiveMinimum").and_then(Value::as_f64),
        v.as_f64(),
    ) {
        if x <= m {
            errs.push(format!("{path}: {x} ≤ {m}"));
        }
    }
    if let Value::Array(a) = v {
        if let Some(m) = s.get("minItems").and_then(Value::as_u64) {
            if (a.len() as u64) < m {
                errs.push(format!("{path}: fewer than {m} items"));
            }
        }
        if let Some(m) = s.get("maxItems").and_then(Value::as_u64) {
            if (a.len() as u64) > m {
                errs.push(format!("{path}: more than {m} items"));
            }
        }
        if let Some(items) = s.get("items") {
            for (i, x) in a.iter().enumerate() {
                validate(root, items, x, &format!("{path}[{i}]"), errs);
            }
        }
    }
    if let Value::Object(o) = v {
        if let Some(Value::Array(req)) = s.get("required") {
            for r in req {
                if !o.contains_key(r.as_str().unwrap()) {
                    errs.push(format!("{path}: missing `{r}`"));
                }
            }
        }
        let props = s.get("properties").and_then(Value::as_object);
        for (k, x) in o {
            match props.and_then(|p| p.get(k)) {
                Some(ps) => validate(root, ps, x, &format!("{path}.{k}"), errs),
                None => {
                    if s.get("additionalProperties") == Some(&Value::Bool(false)) {
                        errs.push(format!("{path}: unknown key `{k}`"));
                    }
                }
            }
        }
    }
}

/// The errors of `v` against the schema `schema` (empty: valid), each
/// naming its JSON path (`$.plant.a[0]`).
pub fn errors(schema: &Value, v: &Value) -> Vec<String> {
    let mut e = vec![];
    validate(schema, schema, v, "$", &mut e);
    e
}
