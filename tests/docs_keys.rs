//! `docs/design-file.md` and `docs/scenario-file.md` list every key of the
//! two file formats; this test holds them to the loaders in both directions.
//!
//! The oracle is the loaders themselves: both refuse unknown keys
//! (`deny_unknown_fields`), and the refusal lists the keys the table accepts
//! ("unknown field `__probe`, expected one of `ts`, `delay`, …"). For every
//! section heading of a document (`## [model]`, `### [controller.static.NAME]`,
//! `### [[scheduling.param]]`) the test feeds the loader a file holding only
//! that table with an unknown key, and compares the accepted keys with the
//! keys of the section's table. Every documented key of type `table` must
//! have a section of its own, so that nested tables are checked too.

use lpv_model::Design;
use lpv_sim::scenario::{JointBox, Scenario};
use std::collections::BTreeSet;
use std::path::Path;

/// One documented table: its TOML header as written in the heading ("" for
/// the top level) and its keys with their documented types.
struct Section {
    header: String,
    keys: Vec<(String, String)>,
}

fn backticked(s: &str) -> Vec<String> {
    s.split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, t)| t.to_string())
        .collect()
}

fn sections(doc: &str) -> Vec<Section> {
    let mut out: Vec<Section> = Vec::new();
    for line in doc.lines() {
        if let Some(h) = line.strip_prefix('#') {
            let h = h.trim_start_matches('#').trim();
            let header = if h == "Top level" {
                Some(String::new())
            } else {
                backticked(h)
                    .into_iter()
                    .next()
                    .filter(|t| t.starts_with('['))
            };
            if let Some(header) = header {
                out.push(Section {
                    header,
                    keys: Vec::new(),
                });
            }
            continue;
        }
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // `| key | type | default | meaning |` splits into 6 cells.
        if cells.len() >= 6 && cells[1].starts_with('`') && cells[1].ends_with('`') {
            if let Some(s) = out.last_mut() {
                let key = cells[1].trim_matches('`').to_string();
                s.keys.push((key, cells[2].to_string()));
            }
        }
    }
    out
}

/// The TOML text that holds only `header`'s table with an unknown key.
fn probe(header: &str) -> String {
    let header = header.replace("NAME", "probe_name");
    format!("{header}\n__probe = 1\n")
}

/// The keys an "unknown field" message says the table accepts.
fn accepted(message: &str) -> BTreeSet<String> {
    let at = message
        .find("unknown field `__probe`")
        .unwrap_or_else(|| panic!("the loader did not refuse the unknown key: {message}"));
    let rest = &message[at + "unknown field `__probe`".len()..];
    backticked(rest).into_iter().collect()
}

fn check(doc_path: &str, load: impl Fn(&str) -> String) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(doc_path);
    let doc = std::fs::read_to_string(&path).expect("read the document");
    let sections = sections(&doc);
    assert!(sections.len() > 3, "{doc_path}: found no key tables");
    let headers: BTreeSet<String> = sections.iter().map(|s| s.header.clone()).collect();
    let mut problems = Vec::new();
    for s in &sections {
        let documented: BTreeSet<String> = s.keys.iter().map(|(k, _)| k.clone()).collect();
        let loader = accepted(&load(&probe(&s.header)));
        for k in documented.difference(&loader) {
            problems.push(format!(
                "`{}` {k}: documented, refused by the loader",
                s.header
            ));
        }
        for k in loader.difference(&documented) {
            problems.push(format!(
                "`{}` {k}: accepted by the loader, not documented",
                s.header
            ));
        }
        for (k, ty) in &s.keys {
            let is_table =
                ty == "table" || ty.starts_with("table by") || ty.starts_with("tables by");
            let is_array_of_tables = ty.starts_with("array of tables");
            if !(is_table || is_array_of_tables) {
                continue;
            }
            let inner = s.header.trim_matches(|c| c == '[' || c == ']');
            let dotted = if inner.is_empty() {
                k.clone()
            } else {
                format!("{inner}.{k}")
            };
            let want = if is_array_of_tables {
                vec![format!("[[{dotted}]]")]
            } else {
                vec![format!("[{dotted}]"), format!("[{dotted}.NAME]")]
            };
            if !want.iter().any(|h| headers.contains(h)) {
                problems.push(format!(
                    "`{}` {k}: a table without a section of its own ({})",
                    s.header,
                    want.join(" or ")
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{doc_path}:\n{}", problems.join("\n"));
}

#[test]
fn design_file_doc_lists_every_key_the_loader_accepts() {
    check("docs/design-file.md", |text| {
        match Design::from_toml_str(text, Path::new("probe.toml")) {
            Ok(_) => panic!("a design holding only a probe loaded: {text}"),
            Err(e) => e.to_string(),
        }
    });
}

#[test]
fn scenario_file_doc_lists_every_key_the_loader_accepts() {
    let limits = JointBox {
        lower: vec![-1.0, -1.0],
        upper: vec![1.0, 1.0],
    };
    check(
        "docs/scenario-file.md",
        |text| match Scenario::from_toml_str(text, "probe.toml", &limits) {
            Ok(_) => panic!("a scenario holding only a probe loaded: {text}"),
            Err(e) => e.to_string(),
        },
    );
}

#[test]
fn the_probe_detects_an_undocumented_key() {
    // The check must be able to fail: a section missing one of the loader's
    // keys is reported.
    let doc = "## `[model]`\n\n| key | type | default | meaning |\n| --- | --- | --- | --- |\n| `ts` | time | — | Ts |\n";
    let s = sections(doc);
    assert_eq!(s.len(), 1);
    assert_eq!(s[0].keys.len(), 1);
    let message = Design::from_toml_str(&probe(&s[0].header), Path::new("probe.toml"))
        .expect_err("refused")
        .to_string();
    let loader = accepted(&message);
    assert!(loader.contains("ts") && loader.contains("delay") && loader.len() > 5);
}
