//! Property tests over the loaders with mutated versions of the shipped files
//! (the stable-Rust counterpart of the cargo-fuzz targets in `fuzz/`):
//! the design-file loader (`lpv_model::Design`, then `LpvModel` with capped
//! sampling budgets), the scenario loader (`lpv_sim::scenario::Scenario`)
//! and the two expression compilers (`lpv_model::expr::Expr`,
//! `lpv_sim::scenario::TimeExpr`).
//!
//! Properties: nothing panics or overflows the stack; every rejection is a
//! typed error whose message names the file and the key, the line and column
//! (TOML syntax) or the expression and the column inside it (design
//! expressions). URDF mutations are covered by `robot-urdf/tests/fuzz_mutations.rs`.
//!
//! Case counts are bounded so the whole file runs in a few seconds in release.

use lpv_model::expr::Expr;
use lpv_model::{Design, LpvModel};
use lpv_sim::scenario::{JointBox, Scenario, TimeExpr};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const MUTANT: &str = "prop-mutant.toml";

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The mutant's path: in `designs/`, so `../models/tiago_head.urdf` resolves.
fn design_mutant_path() -> PathBuf {
    root().join("designs").join(MUTANT)
}

fn design_text() -> &'static str {
    static T: OnceLock<String> = OnceLock::new();
    T.get_or_init(|| {
        std::fs::read_to_string(root().join("designs/tiago_head.toml")).expect("shipped design")
    })
}

fn scenario_texts() -> &'static [String] {
    static T: OnceLock<Vec<String>> = OnceLock::new();
    T.get_or_init(|| {
        let mut names: Vec<PathBuf> = std::fs::read_dir(root().join("scenarios"))
            .expect("scenarios/")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            // The TIAGo scenarios (`arm*.toml` belong to other arms' designs).
            .filter(|p| {
                !p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("arm"))
            })
            .collect();
        names.sort();
        assert!(names.len() >= 5, "expected the shipped scenarios");
        names
            .iter()
            .map(|p| std::fs::read_to_string(p).expect("scenario"))
            .collect()
    })
}

/// The TIAGo head's joint box (from the shipped design).
fn tiago_box() -> &'static JointBox {
    static B: OnceLock<JointBox> = OnceLock::new();
    B.get_or_init(|| {
        let d = Design::from_file(root().join("designs/tiago_head.toml"))
            .expect("shipped design loads");
        lpv_sim::joint_box(&d)
    })
}

// ---------------------------------------------------------------------------
// Mutations of TOML text
// ---------------------------------------------------------------------------

/// Values put on the right-hand side of a `key = value` line.
const VALUES: &[&str] = &[
    "0",
    "-1",
    "1.5",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "true",
    "\"\"",
    "\"abc\"",
    "\"-5 deg\"",
    "\"3 furlong\"",
    "\"1e999 ms\"",
    "\"nan rad\"",
    "\"inf N*m\"",
    "\"0 ms\"",
    "\"10\"",
    "[]",
    "[1]",
    "[1, 2, 3]",
    "[\"a\", 1]",
    "[\"0 deg\", \"0 deg\"]",
    "[\"q9\"]",
    "[\"qd0\", \"q1\"]",
    "[nan, nan]",
    "{}",
    "{ name = \"x\" }",
    "\"../models/arm3.urdf\"",
    "\"../models/missing.urdf\"",
    "\"head_1_link\"",
    "\"nolink\"",
    "\"auto\"",
    "\"single_e\"",
    "1979-05-27T07:32:00Z",
];

/// Text inserted at a random place (TOML structure and expression pieces).
const SNIPPETS: &[&str] = &[
    "[",
    "]",
    "\"",
    "=",
    "#",
    "{",
    "}",
    ",",
    "'''",
    "\n",
    "\n[model]\n",
    "\n[robot]\nurdf = \"x\"\n",
    "x = 1\n",
    "\u{0}",
    "é",
    "+",
    "*",
    "(",
    ")",
    "zz",
    "q9",
    "qd0",
    "^",
    "/0",
    "sin(",
    "math::",
    "1e999",
    "==",
    "&&",
    ";",
    "a b",
    "deg",
    "M99",
    "phi9",
    "t_on",
    "-",
    "..",
    "\\",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value of the i-th single-line `key = value` line.
    Value(usize, &'static str),
    /// Delete the i-th line.
    DeleteLine(usize),
    /// Duplicate the i-th line.
    DuplicateLine(usize),
    /// Swap two lines.
    SwapLines(usize, usize),
    /// Insert a snippet before the i-th character.
    Insert(usize, &'static str),
    /// Delete characters [i, i + k).
    DeleteChars(usize, usize),
    /// Append `x` to the key of the i-th `key = value` line (an unknown key).
    RenameKey(usize),
    /// Insert a snippet inside the i-th double-quoted string, at relative position j.
    InString(usize, usize, &'static str),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let idx = any::<prop::sample::Index>();
    prop_oneof![
        4 => (any::<usize>(), prop::sample::select(VALUES)).prop_map(|(i, v)| Mutation::Value(i, v)),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (any::<usize>(), any::<usize>()).prop_map(|(i, j)| Mutation::SwapLines(i, j)),
        2 => (any::<usize>(), prop::sample::select(SNIPPETS)).prop_map(|(i, s)| Mutation::Insert(i, s)),
        1 => (any::<usize>(), 1usize..6).prop_map(|(i, k)| Mutation::DeleteChars(i, k)),
        1 => any::<usize>().prop_map(Mutation::RenameKey),
        4 => (idx.clone(), any::<usize>(), prop::sample::select(SNIPPETS))
            .prop_map(|(i, j, s)| Mutation::InString(i.index(usize::MAX), j, s)),
    ]
}

/// Lines of the form `key = value` whose value ends on the same line.
fn assignment_lines(lines: &[&str]) -> Vec<usize> {
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| {
            let t = l.trim_start();
            let Some(eq) = t.find('=') else { return false };
            let key = t[..eq].trim();
            let value = t[eq + 1..].trim();
            !key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.')
                && !value.is_empty()
                && value.matches('[').count() == value.matches(']').count()
                && value.matches('{').count() == value.matches('}').count()
        })
        .map(|(i, _)| i)
        .collect()
}

/// Char ranges (start, end) of the contents of double-quoted strings.
fn string_spans(chars: &[char]) -> Vec<(usize, usize)> {
    let mut spans = vec![];
    let mut i = 0;
    let mut in_comment = false;
    while i < chars.len() {
        match chars[i] {
            '\n' => in_comment = false,
            '#' => in_comment = true,
            '"' if !in_comment => {
                let start = i + 1;
                let mut j = start;
                while j < chars.len() && chars[j] != '"' && chars[j] != '\n' {
                    j += 1;
                }
                spans.push((start, j));
                i = j;
            }
            _ => {}
        }
        i += 1;
    }
    spans
}

fn apply(text: &str, muts: &[Mutation]) -> String {
    let mut text = text.to_string();
    for m in muts {
        let lines: Vec<&str> = text.split('\n').collect();
        let nl = lines.len();
        let joined = |v: Vec<String>| v.join("\n");
        text = match *m {
            Mutation::Value(i, v) => {
                let cand = assignment_lines(&lines);
                if cand.is_empty() {
                    continue;
                }
                let li = cand[i % cand.len()];
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                let eq = out[li].find('=').expect("assignment");
                out[li] = format!("{}= {v}", &out[li][..eq]);
                joined(out)
            }
            Mutation::DeleteLine(i) => {
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                out.remove(i % nl);
                joined(out)
            }
            Mutation::DuplicateLine(i) => {
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                let l = out[i % nl].clone();
                out.insert(i % nl, l);
                joined(out)
            }
            Mutation::SwapLines(i, j) => {
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                out.swap(i % nl, j % nl);
                joined(out)
            }
            Mutation::Insert(i, s) => {
                let mut chars: Vec<char> = text.chars().collect();
                let at = i % (chars.len() + 1);
                chars.splice(at..at, s.chars());
                chars.into_iter().collect()
            }
            Mutation::DeleteChars(i, k) => {
                let mut chars: Vec<char> = text.chars().collect();
                if chars.is_empty() {
                    continue;
                }
                let at = i % chars.len();
                let end = (at + k).min(chars.len());
                chars.drain(at..end);
                chars.into_iter().collect()
            }
            Mutation::RenameKey(i) => {
                let cand = assignment_lines(&lines);
                if cand.is_empty() {
                    continue;
                }
                let li = cand[i % cand.len()];
                let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                let eq = out[li].find('=').expect("assignment");
                let key = out[li][..eq].trim_end().to_string();
                out[li] = format!("{key}x {}", &out[li][eq..]);
                joined(out)
            }
            Mutation::InString(i, j, s) => {
                let mut chars: Vec<char> = text.chars().collect();
                let spans = string_spans(&chars);
                if spans.is_empty() {
                    continue;
                }
                let (a, b) = spans[i % spans.len()];
                let at = a + j % (b - a + 1);
                chars.splice(at..at, s.chars());
                chars.into_iter().collect()
            }
        };
    }
    text
}

// ---------------------------------------------------------------------------
// What a rejection must say
// ---------------------------------------------------------------------------

fn check_design_error(e: &lpv_model::Error, text: &str) {
    let msg = e.to_string();
    assert!(
        msg.contains(MUTANT),
        "the error does not name the file: {msg}"
    );
    let n_lines = text.split('\n').count();
    match e {
        lpv_model::Error::Syntax { line, column, .. } => {
            assert!(
                *line >= 1 && *line <= n_lines + 1,
                "syntax error line {line} outside the file ({n_lines} lines): {msg}"
            );
            assert!(*column >= 1, "{msg}");
            assert!(msg.contains(&format!(":{line}:{column}")), "{msg}");
        }
        lpv_model::Error::Key { key, line, .. } => {
            assert!(!key.is_empty(), "empty key path: {msg}");
            assert!(msg.contains(&format!("key `{key}`")), "{msg}");
            if let Some(l) = line {
                assert!(
                    *l >= 1 && *l <= n_lines + 1,
                    "key line {l} outside the file: {msg}"
                );
            }
        }
        lpv_model::Error::Expr {
            key, expr, column, ..
        } => {
            assert!(!key.is_empty(), "{msg}");
            let len = expr.chars().count();
            assert!(
                *column >= 1 && *column <= len + 1,
                "column {column} outside `{expr}` (length {len}): {msg}"
            );
        }
        lpv_model::Error::Robot { .. } => assert!(msg.contains("robot.urdf"), "{msg}"),
        other => panic!(
            "the design loader returned an error that names no key or position: {other:?} ({msg})"
        ),
    }
}

fn check_design(text: &str) -> Result<(), TestCaseError> {
    match Design::from_toml_str(text, &design_mutant_path()) {
        Err(e) => check_design_error(&e, text),
        Ok(mut d) => {
            // Capped budgets keep a case short; the unbounded ones are tested below.
            let s = &mut d.scheduling;
            s.bound_samples = s.bound_samples.min(64);
            s.bound_starts = s.bound_starts.min(1);
            s.exactness_samples = s.exactness_samples.min(4);
            if let Err(e) = LpvModel::from_design(&d) {
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
    Ok(())
}

fn check_scenario(text: &str) -> Result<(), TestCaseError> {
    let name = format!("scenarios/{MUTANT}");
    match Scenario::from_toml_str(text, &name, tiago_box()) {
        Err(e) => {
            let msg = e.to_string();
            match &e {
                lpv_sim::Error::Scenario { file, key, .. } => {
                    prop_assert_eq!(file, &name);
                    prop_assert!(!key.is_empty(), "{}", msg);
                    prop_assert!(
                        msg.contains(&name) && msg.contains(&format!("key `{key}`")),
                        "{}",
                        msg
                    );
                }
                other => prop_assert!(
                    false,
                    "the scenario loader returned an error that names no key: {:?}",
                    other
                ),
            }
        }
        Ok(s) => {
            let mut r = vec![0.0; s.n_joints()];
            for t in [0.0, 0.5 * s.duration, s.duration] {
                s.reference_into(t, &mut r);
                let _ = s.force_vector(t, [0.0, 0.0, -1.0]);
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Mutated design files: no panic; rejections name the file and key/position.
    #[test]
    fn mutated_designs_never_panic(muts in prop::collection::vec(mutation(), 1..4)) {
        check_design(&apply(design_text(), &muts))?;
    }

    /// Mutated scenario files: no panic; rejections name the file and key.
    #[test]
    fn mutated_scenarios_never_panic(which in 0usize..5, muts in prop::collection::vec(mutation(), 1..4)) {
        let texts = scenario_texts();
        check_scenario(&apply(&texts[which % texts.len()], &muts))?;
    }
}

/// Every expression of the shipped files: the design's parameters and
/// matrix entries, the scenarios' references and forces.
fn shipped_design_exprs() -> Vec<String> {
    [
        "M11",
        "C21 * qd1",
        "2*phi2/phi1",
        "-phi2/M22",
        "1/phi1",
        "1/M22",
        "math::sin(q2)^2 + qd1*q1",
        "min(q1, q2, 0.5)",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn shipped_time_exprs() -> Vec<String> {
    let mut out = vec![];
    for t in scenario_texts() {
        let chars: Vec<char> = t.chars().collect();
        for (a, b) in string_spans(&chars) {
            let s: String = chars[a..b].iter().collect();
            if s.contains('t') && !s.contains(' ') || s.contains('(') || s.contains('*') {
                out.push(s);
            }
        }
    }
    assert!(
        out.len() >= 8,
        "expected the scenarios' expressions, got {out:?}"
    );
    out
}

const DESIGN_NAMES: [&str; 9] = [
    "q1", "q2", "qd1", "qd2", "M11", "M22", "C21", "phi1", "phi2",
];

fn compile_design_expr(src: &str) -> Result<Expr, lpv_model::expr::ExprError> {
    let mut resolve = |name: &str| -> Result<usize, String> {
        DESIGN_NAMES
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| format!("unknown name `{name}`"))
    };
    Expr::compile(src, &mut resolve)
}

fn time_constant(name: &str) -> Option<f64> {
    match name {
        "pi" => Some(std::f64::consts::PI),
        "deg" => Some(std::f64::consts::PI / 180.0),
        "q1_max" => Some(1.309),
        "q2_max" => Some(0.785),
        "q1_min" => Some(-1.309),
        "q2_min" => Some(-1.047),
        "t_on" | "t_off" | "rise" | "mass" | "g" | "a" | "w" | "period" | "amp" | "t0" | "t1" => {
            Some(1.0)
        }
        _ => None,
    }
}

#[derive(Debug, Clone)]
enum ExprMut {
    Insert(usize, &'static str),
    Delete(usize, usize),
    Replace(usize, &'static str),
}

fn expr_mutation() -> impl Strategy<Value = ExprMut> {
    prop_oneof![
        (any::<usize>(), prop::sample::select(SNIPPETS)).prop_map(|(i, s)| ExprMut::Insert(i, s)),
        (any::<usize>(), 1usize..4).prop_map(|(i, k)| ExprMut::Delete(i, k)),
        (any::<usize>(), prop::sample::select(SNIPPETS)).prop_map(|(i, s)| ExprMut::Replace(i, s)),
    ]
}

fn mutate_expr(src: &str, muts: &[ExprMut]) -> String {
    let mut chars: Vec<char> = src.chars().collect();
    for m in muts {
        match *m {
            ExprMut::Insert(i, s) => {
                let at = i % (chars.len() + 1);
                chars.splice(at..at, s.chars());
            }
            ExprMut::Delete(i, k) if !chars.is_empty() => {
                let at = i % chars.len();
                let end = (at + k).min(chars.len());
                chars.drain(at..end);
            }
            ExprMut::Replace(i, s) if !chars.is_empty() => {
                let at = i % chars.len();
                chars.splice(at..at + 1, s.chars());
            }
            _ => {}
        }
    }
    chars.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Mutated design expressions: compiled or rejected with a column inside
    /// the expression (or one past its end); evaluation never panics.
    #[test]
    fn mutated_design_expressions(which in any::<prop::sample::Index>(), muts in prop::collection::vec(expr_mutation(), 1..4)) {
        let exprs = shipped_design_exprs();
        let src = mutate_expr(which.get(&exprs[..]).as_str(), &muts);
        match compile_design_expr(&src) {
            Ok(e) => {
                for slots in [[0.1, -0.2, 0.3, 0.0, 0.007, 0.002, 0.001, 1.0, 0.5], [f64::NAN; 9], [f64::INFINITY; 9]] {
                    let _ = e.eval(&slots);
                }
                let _ = e.eval(&[]);
            }
            Err(err) => {
                let len = src.chars().count();
                prop_assert!(err.column >= 1 && err.column <= len + 1, "column {} outside `{}`", err.column, src);
                prop_assert!(!err.message.is_empty());
            }
        }
    }

    /// An unknown name appended to a valid design expression is reported at
    /// its own column.
    #[test]
    fn unknown_names_are_located(which in any::<prop::sample::Index>()) {
        let exprs = shipped_design_exprs();
        let base = which.get(&exprs[..]).as_str();
        let src = format!("{base} + zz9");
        let err = compile_design_expr(&src).expect_err("zz9 is unknown");
        prop_assert_eq!(err.column, base.chars().count() + 4, "{}", err);
    }

    /// Mutated scenario expressions: compiled or rejected with a message;
    /// evaluation never panics (any time, including NaN and ±∞).
    #[test]
    fn mutated_time_expressions(which in any::<prop::sample::Index>(), muts in prop::collection::vec(expr_mutation(), 1..4)) {
        let exprs = shipped_time_exprs();
        let src = mutate_expr(which.get(&exprs[..]).as_str(), &muts);
        match TimeExpr::compile(&src, &time_constant) {
            Ok(e) => {
                for t in [0.0, 12.5, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300] {
                    let _ = e.eval(t);
                }
            }
            Err(m) => prop_assert!(!m.is_empty()),
        }
    }
}

/// Runs `f` on a thread with a 2 MiB stack (the size of a test thread and
/// smaller than a main thread's 8 MiB), so that a recursion that grows with
/// the input shows as a test failure here rather than in the field.
fn on_small_stack<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(f)
        .expect("spawn")
        .join()
        .expect("no panic")
}

/// Deeply nested and very long inputs: rejected or accepted, without a panic
/// or a stack overflow.
#[test]
fn deep_and_long_inputs() {
    // Each shape just under the 4096-character limit of both compilers (the
    // deepest trees they accept), and far over it (rejected before parsing).
    let shapes = |n: usize| {
        vec![
            format!("{}q1{}", "(".repeat(n / 2), ")".repeat(n / 2)),
            format!("{}1", "-".repeat(n)),
            vec!["q1"; n / 3].join("+"),
            vec!["q1"; n / 3].join("^"),
            format!("{}q1{}", "sin(".repeat(n / 5), ")".repeat(n / 5)),
        ]
    };
    for src in shapes(4090).into_iter().chain(shapes(100_000)) {
        let s = src.clone();
        on_small_stack(move || {
            if let Err(e) = compile_design_expr(&s) {
                assert!(e.column >= 1 && e.column <= s.chars().count() + 1);
            }
        });
        let t = src.replace("q1", "t");
        on_small_stack(move || {
            let _ = TimeExpr::compile(&t, &time_constant).map(|e| e.eval(1.0));
        });
    }
    // A design whose value is a deeply nested array, and one with a huge expression.
    let deep_array = design_text().replacen(
        "delta_r = [0.9, 0.9]",
        &format!("delta_r = {}0.9{}", "[".repeat(3000), "]".repeat(3000)),
        1,
    );
    let huge_expr = design_text().replacen(
        "expr = \"M11\"",
        &format!("expr = \"{}\"", vec!["M11"; 5000].join("+")),
        1,
    );
    for text in [deep_array, huge_expr] {
        on_small_stack(move || check_design(&text).expect("property holds"));
    }
    let deep_scenario = format!(
        "duration = 1\n[reference]\nq = [\"{}t{}\", \"t\"]\n",
        "(".repeat(5000),
        ")".repeat(5000)
    );
    on_small_stack(move || check_scenario(&deep_scenario).expect("property holds"));
}

/// The unmutated shipped files load (the mutations start from valid text).
#[test]
fn shipped_files_load() {
    Design::from_toml_str(design_text(), &design_mutant_path()).expect("shipped design");
    for t in scenario_texts() {
        Scenario::from_toml_str(t, "s", tiago_box()).expect("shipped scenario");
    }
}

/// Sampling budgets far beyond what fits in memory are rejected at load time,
/// naming the key (they would otherwise abort on allocation or run for ever).
#[test]
fn absurd_budgets_are_rejected() {
    for (from, to, key) in [
        (
            "samples = 20000",
            "samples = 100000000000000",
            "scheduling.bounds.samples",
        ),
        (
            "starts = 4",
            "starts = 9223372036854775807",
            "scheduling.bounds.starts",
        ),
        (
            "samples = 200 ",
            "samples = 9223372036854775807 ",
            "scheduling.exactness.samples",
        ),
    ] {
        let text = design_text().replacen(from, to, 1);
        assert_ne!(text, design_text(), "the shipped design has no `{from}`");
        match Design::from_toml_str(&text, &design_mutant_path()) {
            Ok(_) => panic!("`{to}` accepted"),
            Err(e) => {
                let msg = e.to_string();
                assert!(msg.contains(MUTANT) && msg.contains(key), "{msg}");
            }
        }
    }
}
