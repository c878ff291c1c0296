//! Tables of reproduced values beside the paper's: markdown for `report.md`
//! and JSON for `tables.json`.
//!
//! A [`Table`] is long-form: every [`Row`] is one quantity, identified by its
//! key columns (e.g. scenario, joint, controller), with our value, the
//! paper's, and the difference `ours − paper`. The markdown rendering can
//! pivot one key column into column groups (e.g. one group per controller,
//! each with *ours*, *paper*, *Δ*), which is how the paper prints them.

use serde::{Deserialize, Serialize};

/// One reproduced quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Key values, aligned with [`Table::keys`].
    pub key: Vec<String>,
    /// Our value (`None`: not computed, e.g. the run failed).
    pub ours: Option<f64>,
    /// The paper's value (`None`: the paper prints none).
    pub paper: Option<f64>,
    /// `ours − paper` when both exist.
    pub diff: Option<f64>,
    /// Unit of all three values.
    pub unit: String,
}

impl Row {
    /// A row; `diff` is computed.
    pub fn new(key: Vec<String>, ours: Option<f64>, paper: Option<f64>, unit: &str) -> Self {
        let diff = match (ours, paper) {
            (Some(a), Some(b)) => Some(a - b),
            _ => None,
        };
        Self {
            key,
            ours,
            paper,
            diff,
            unit: unit.to_string(),
        }
    }
}

/// A reproduced table of the paper.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// Identifier (`table3`, `table5`, …).
    pub id: String,
    /// Title, as in the paper's caption.
    pub title: String,
    /// Names of the key columns.
    pub keys: Vec<String>,
    /// The rows.
    pub rows: Vec<Row>,
    /// Decimal places used in the markdown.
    pub decimals: usize,
    /// Key column to spread into column groups in the markdown (`None`: long form).
    pub pivot: Option<usize>,
    /// Pivoted markdown with one cell per group, `**ours** (paper, Δ)`,
    /// instead of three columns per group (for wide tables).
    #[serde(default)]
    pub compact: bool,
    /// Notes printed under the table (deviations, how a value was computed).
    pub notes: Vec<String>,
}

impl Table {
    /// An empty table.
    pub fn new(id: &str, title: &str, keys: &[&str], decimals: usize) -> Self {
        Self {
            id: id.to_string(),
            title: title.to_string(),
            keys: keys.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
            decimals,
            pivot: None,
            compact: false,
            notes: Vec::new(),
        }
    }
    /// Use the compact pivoted layout (one cell per group).
    pub fn compact(mut self) -> Self {
        self.compact = true;
        self
    }
    /// Pivot key column `k` into column groups in the markdown.
    pub fn pivot(mut self, k: usize) -> Self {
        self.pivot = Some(k);
        self
    }
    /// Add a row.
    pub fn push(&mut self, key: &[&str], ours: Option<f64>, paper: Option<f64>, unit: &str) {
        self.rows.push(Row::new(
            key.iter().map(|s| s.to_string()).collect(),
            ours,
            paper,
            unit,
        ));
    }
    /// Add a note.
    pub fn note(&mut self, n: impl Into<String>) {
        self.notes.push(n.into());
    }
    /// Find a row by its full key.
    pub fn get(&self, key: &[&str]) -> Option<&Row> {
        self.rows
            .iter()
            .find(|r| r.key.iter().map(String::as_str).eq(key.iter().copied()))
    }

    fn num(&self, v: Option<f64>) -> String {
        match v {
            Some(x) if x.is_finite() => {
                let a = x.abs();
                let s = if a != 0.0 && (a < 10f64.powi(-(self.decimals as i32)) || a >= 1e5) {
                    format!("{x:.2e}")
                } else {
                    format!("{x:.*}", self.decimals)
                };
                s.replace('-', "−")
            }
            Some(x) => format!("{x}"),
            None => "—".to_string(),
        }
    }

    fn signed(&self, v: Option<f64>) -> String {
        match v {
            Some(x) if x.is_finite() && x >= 0.0 => format!("+{}", self.num(Some(x))),
            other => self.num(other),
        }
    }

    /// Render as a GitHub-flavoured markdown table with its title and notes.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        wln!(s, "**{}**\n", self.title);
        match self.pivot {
            Some(p) if p < self.keys.len() => self.pivoted(&mut s, p),
            _ => self.long(&mut s),
        }
        for n in &self.notes {
            wln!(s, "\n{n}");
        }
        s
    }

    fn long(&self, s: &mut String) {
        let mut head: Vec<String> = self.keys.clone();
        head.extend(["ours", "paper", "Δ", "unit"].map(String::from));
        wln!(s, "| {} |", head.join(" | "));
        wln!(s, "|{}", head.iter().map(|_| " --- |").collect::<String>());
        for r in &self.rows {
            let mut cells = r.key.clone();
            cells.push(self.num(r.ours));
            cells.push(self.num(r.paper));
            cells.push(self.signed(r.diff));
            cells.push(r.unit.clone());
            wln!(s, "| {} |", cells.join(" | "));
        }
    }

    fn pivoted(&self, s: &mut String, p: usize) {
        let mut groups: Vec<String> = Vec::new();
        let mut lines: Vec<Vec<String>> = Vec::new();
        for r in &self.rows {
            let g = &r.key[p];
            if !groups.contains(g) {
                groups.push(g.clone());
            }
            let rest: Vec<String> = but_column(&r.key, p).cloned().collect();
            if !lines.contains(&rest) {
                lines.push(rest);
            }
        }
        let unit = self.rows.first().map(|r| r.unit.as_str()).unwrap_or("");
        let mixed_units = self.rows.iter().any(|r| r.unit != unit);
        let mut head: Vec<String> = but_column(&self.keys, p).cloned().collect();
        if mixed_units {
            head.push("unit".to_string());
        }
        for g in &groups {
            if self.compact {
                head.push(g.clone());
            } else {
                head.push(format!("{g} (ours)"));
                head.push(format!("{g} (paper)"));
                head.push("Δ".to_string());
            }
        }
        wln!(s, "| {} |", head.join(" | "));
        wln!(s, "|{}", head.iter().map(|_| " --- |").collect::<String>());
        let matches = |r: &Row, rest: &[String]| but_column(&r.key, p).eq(rest.iter());
        for rest in &lines {
            let mut cells = rest.clone();
            if mixed_units {
                cells.push(
                    self.rows
                        .iter()
                        .find(|r| matches(r, rest))
                        .map_or(String::new(), |r| r.unit.clone()),
                );
            }
            for g in &groups {
                let row = self
                    .rows
                    .iter()
                    .find(|r| &r.key[p] == g && matches(r, rest));
                match (row, self.compact) {
                    (Some(r), false) => {
                        cells.push(format!("**{}**", self.num(r.ours)));
                        cells.push(self.num(r.paper));
                        cells.push(self.signed(r.diff));
                    }
                    (Some(r), true) => {
                        let mut c = format!("**{}**", self.num(r.ours));
                        if r.paper.is_some() {
                            w!(c, " ({}, {})", self.num(r.paper), self.signed(r.diff));
                        }
                        cells.push(c);
                    }
                    (None, false) => cells.extend(["—", "—", "—"].map(String::from)),
                    (None, true) => cells.push("—".to_string()),
                }
            }
            wln!(s, "| {} |", cells.join(" | "));
        }
        let how = if self.compact {
            "cells read **ours** (paper, Δ = ours − paper)"
        } else {
            "Δ = ours − paper"
        };
        if !unit.is_empty() && !mixed_units {
            wln!(s, "\nValues in {unit}; {how}.");
        } else {
            wln!(s, "\n{how}.");
        }
    }
}

/// The entries of `keys` but column `p` (a pivoted table's row key without
/// its pivot column).
fn but_column(keys: &[String], p: usize) -> impl Iterator<Item = &String> {
    keys.iter()
        .enumerate()
        .filter(move |(i, _)| *i != p)
        .map(|(_, k)| k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diff_is_ours_minus_paper_and_markdown_pivots() {
        let mut t = Table::new("table8", "RMSE", &["scenario", "joint", "controller"], 3).pivot(2);
        t.push(&["F.2", "q1", "complete"], Some(1.0), Some(1.9658), "deg");
        t.push(&["F.2", "q1", "ekf"], Some(4.0), Some(3.8871), "deg");
        t.push(&["F.2", "q2", "complete"], None, Some(2.8069), "deg");
        let r = t.get(&["F.2", "q1", "complete"]).unwrap();
        assert!((r.diff.unwrap() - (1.0 - 1.9658)).abs() < 1e-15);
        assert_eq!(t.get(&["F.2", "q2", "complete"]).unwrap().diff, None);
        let md = t.to_markdown();
        assert!(
            md.contains("| scenario | joint | complete (ours) | complete (paper) | Δ | ekf (ours)")
        );
        assert!(
            md.contains("| F.2 | q1 | **1.000** | 1.966 | −0.966 | **4.000** | 3.887 | +0.113 |"),
            "{md}"
        );
        assert!(
            md.contains("| F.2 | q2 | **—** | 2.807 | — | — | — | — |"),
            "{md}"
        );
        let mut c = t.clone().compact();
        c.rows.truncate(2);
        let mdc = c.to_markdown();
        assert!(
            mdc.contains("| F.2 | q1 | **1.000** (1.966, −0.966) | **4.000** (3.887, +0.113) |"),
            "{mdc}"
        );
        let js = serde_json::to_string(&t).unwrap();
        let back: Table = serde_json::from_str(&js).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn tiny_values_use_exponents() {
        let mut t = Table::new("t", "t", &["k"], 4);
        t.push(&["a"], Some(3.2e-7), Some(0.0043), "N·m");
        let md = t.to_markdown();
        assert!(md.contains("3.20e−7"), "{md}");
    }
}
