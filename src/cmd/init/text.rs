//! Writing TOML text: strings, quantities, lists and commented `key = value`
//! lines.

use std::path::{Component, Path, PathBuf};

/// A TOML basic string with the quotes.
pub(super) fn toml_str(s: &str) -> String {
    let mut o = String::with_capacity(s.len() + 2);
    o.push('"');
    for c in s.chars() {
        match c {
            '"' => o.push_str("\\\""),
            '\\' => o.push_str("\\\\"),
            '\n' => o.push_str("\\n"),
            '\t' => o.push_str("\\t"),
            '\r' => o.push_str("\\r"),
            c if c.is_control() => o.push_str(&format!("\\u{:04X}", c as u32)),
            c => o.push(c),
        }
    }
    o.push('"');
    o
}

/// An angle in rad as a design quantity: `"-75 deg"` when the value is a
/// round number of degrees (two decimals), else the SI number, lossless.
pub(super) fn angle(v: f64) -> String {
    let d = v.to_degrees();
    let r = (d * 100.0).round() / 100.0;
    if (d - r).abs() < 1e-9 {
        format!("\"{r} deg\"")
    } else {
        format!("{v}")
    }
}

/// A quantity with a unit, e.g. `"3 rad/s"` (shortest round-trip number).
pub(super) fn qty(v: f64, unit: &str) -> String {
    format!("\"{v} {unit}\"")
}

/// `[a, b, …]`.
pub(super) fn list(items: &[String]) -> String {
    format!("[{}]", items.join(", "))
}

/// A line `key = value` with its comment aligned at column 38.
pub(super) fn line(out: &mut String, key: &str, value: &str, comment: &str) {
    let kv = format!("{key} = {value}");
    if comment.is_empty() {
        wln!(out, "{kv}");
    } else {
        wln!(out, "{kv:<37} # {comment}");
    }
}

/// [`line`] for each `(key, value, comment)` row, in order: a section's
/// lines as one table.
pub(super) fn lines(out: &mut String, rows: &[(&str, &str, &str)]) {
    for (key, value, comment) in rows {
        line(out, key, value, comment);
    }
}

/// The lexical path from directory `from` to `to` (both absolute, canonical).
pub(super) fn relative_to(to: &Path, from: &Path) -> Option<PathBuf> {
    let t: Vec<Component> = to.components().collect();
    let f: Vec<Component> = from.components().collect();
    // Different roots (e.g. Windows drives): no relative path.
    if t.first() != f.first() {
        return None;
    }
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    let mut p = PathBuf::new();
    for _ in common..f.len() {
        p.push("..");
    }
    for c in &t[common..] {
        p.push(c.as_os_str());
    }
    Some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let r = relative_to(Path::new("/a/b/models/x.urdf"), Path::new("/a/b/designs"));
        assert_eq!(r, Some(PathBuf::from("../models/x.urdf")));
        let r = relative_to(Path::new("/a/x.urdf"), Path::new("/a"));
        assert_eq!(r, Some(PathBuf::from("x.urdf")));
        let r = relative_to(Path::new("/x.urdf"), Path::new("/a/b"));
        assert_eq!(r, Some(PathBuf::from("../../x.urdf")));
    }

    #[test]
    fn angles_round_trip() {
        assert_eq!(angle(-1.3089969389957472), "\"-75 deg\"");
        assert_eq!(angle(std::f64::consts::FRAC_PI_4), "\"45 deg\"");
        assert_eq!(angle(0.123456789), "0.123456789");
        assert_eq!(toml_str("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
