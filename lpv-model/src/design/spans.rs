//! Error locations: TOML spans to key paths and lines, and the context the
//! section builders report through (file, text, key paths; quantities with
//! units, per-joint lists, positivity).

use super::raw::{PerJoint, RawQty};
use crate::error::{Error, Result};
use crate::expr::ExprError;
use crate::units::{parse_quantity, Dimension};
use std::ops::Range;
use std::path::Path;

pub(super) struct SpanIndex {
    /// (key path, key span, value span)
    entries: Vec<(String, Range<usize>, Range<usize>)>,
}

impl SpanIndex {
    /// The index of design text, parsed here (None: it does not parse).
    pub(super) fn build(text: &str) -> Option<SpanIndex> {
        toml::de::DeTable::parse(text)
            .ok()
            .map(|t| SpanIndex::from_table(&t))
    }

    /// The index of a parsed table.
    pub(super) fn from_table(table: &toml::Spanned<toml::de::DeTable<'_>>) -> SpanIndex {
        let mut entries = Vec::new();
        fn walk_value(
            path: &str,
            v: &toml::Spanned<toml::de::DeValue<'_>>,
            entries: &mut Vec<(String, Range<usize>, Range<usize>)>,
        ) {
            match v.get_ref() {
                toml::de::DeValue::Table(t) => walk_table(path, t, entries),
                toml::de::DeValue::Array(a) => {
                    for (i, e) in a.iter().enumerate() {
                        let p = format!("{path}[{i}]");
                        entries.push((p.clone(), e.span(), e.span()));
                        walk_value(&p, e, entries);
                    }
                }
                _ => {}
            }
        }
        fn walk_table(
            path: &str,
            t: &toml::de::DeTable<'_>,
            entries: &mut Vec<(String, Range<usize>, Range<usize>)>,
        ) {
            for (k, v) in t.iter() {
                let p = if path.is_empty() {
                    k.get_ref().to_string()
                } else {
                    format!("{path}.{}", k.get_ref())
                };
                entries.push((p.clone(), k.span(), v.span()));
                walk_value(&p, v, entries);
            }
        }
        walk_table("", table.get_ref(), &mut entries);
        SpanIndex { entries }
    }

    /// The deepest key path whose key or value span contains `span`.
    fn path_at(&self, span: &Range<usize>) -> Option<&str> {
        let within =
            |r: &Range<usize>| r.start <= span.start && span.end <= r.end && r.start < r.end;
        self.entries
            .iter()
            .filter(|(_, k, v)| within(k) || within(v))
            .max_by_key(|(p, _, _)| p.matches(['.', '[']).count())
            .map(|(p, _, _)| p.as_str())
    }

    /// Byte offset of a key path's key (or value for array elements).
    fn offset_of(&self, path: &str) -> Option<usize> {
        self.entries
            .iter()
            .find(|(p, _, _)| p == path)
            .map(|(_, k, _)| k.start)
    }
}

pub(super) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

pub(super) struct Ctx<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
    pub(super) index: Option<SpanIndex>,
}

impl Ctx<'_> {
    pub(super) fn err(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        let key = key.into();
        let line = self.index.as_ref().and_then(|ix| {
            // The key itself, or its nearest listed ancestor.
            let mut k = key.as_str();
            loop {
                if let Some(off) = ix.offset_of(k) {
                    return Some(line_col(self.text, off).0);
                }
                match k.rfind(['.', '[']) {
                    Some(pos) => k = &k[..pos],
                    None => return None,
                }
            }
        });
        Error::Key {
            file: self.file.to_path_buf(),
            key,
            line,
            message: message.into(),
        }
    }

    pub(super) fn expr_err(&self, key: &str, expr: &str, e: ExprError) -> Error {
        Error::Expr {
            file: self.file.to_path_buf(),
            key: key.to_string(),
            expr: expr.to_string(),
            column: e.column,
            message: e.message,
        }
    }

    pub(super) fn qty(&self, raw: &RawQty, key: &str, dim: Dimension) -> Result<f64> {
        match raw {
            RawQty::Num(v) if v.is_finite() => Ok(*v),
            RawQty::Num(v) => Err(self.err(key, format!("{v} is not a finite number"))),
            RawQty::Str(s) => parse_quantity(s, dim).map_err(|e| self.err(key, e.to_string())),
        }
    }

    pub(super) fn qty_list(
        &self,
        raw: &[RawQty],
        key: &str,
        dims: &[Dimension],
    ) -> Result<Vec<f64>> {
        if raw.len() != dims.len() {
            return Err(self.err(
                key,
                format!("has {} entries, expected {}", raw.len(), dims.len()),
            ));
        }
        raw.iter()
            .zip(dims)
            .enumerate()
            .map(|(i, (r, d))| self.qty(r, &format!("{key}[{i}]"), *d))
            .collect()
    }

    pub(super) fn per_joint(
        &self,
        raw: &PerJoint,
        key: &str,
        dim: Dimension,
        joints: &[String],
    ) -> Result<Vec<f64>> {
        let n = joints.len();
        match raw {
            PerJoint::One(q) => Ok(vec![self.qty(q, key, dim)?; n]),
            PerJoint::Many(v) => {
                if v.len() != n {
                    return Err(self.err(
                        key,
                        format!(
                            "has {} entries, but the chain has {n} joints ({}); give one value per joint or a single value for all",
                            v.len(),
                            joints.join(", ")
                        ),
                    ));
                }
                v.iter()
                    .enumerate()
                    .map(|(i, q)| self.qty(q, &format!("{key}[{i}]"), dim))
                    .collect()
            }
        }
    }

    pub(super) fn numbers(&self, v: &[f64], key: &str, len: usize, what: &str) -> Result<Vec<f64>> {
        if v.len() != len {
            return Err(self.err(
                key,
                format!("has {} entries, expected {len} ({what})", v.len()),
            ));
        }
        for (i, x) in v.iter().enumerate() {
            if !x.is_finite() {
                return Err(self.err(format!("{key}[{i}]"), format!("{x} is not a finite number")));
            }
        }
        Ok(v.to_vec())
    }

    pub(super) fn positive(&self, v: &[f64], key: &str) -> Result<()> {
        for (i, x) in v.iter().enumerate() {
            if x.is_nan() || *x <= 0.0 {
                return Err(self.err(format!("{key}[{i}]"), format!("must be positive, got {x}")));
            }
        }
        Ok(())
    }

    pub(super) fn nonneg(&self, v: &[f64], key: &str) -> Result<()> {
        for (i, x) in v.iter().enumerate() {
            if x.is_nan() || *x < 0.0 {
                return Err(self.err(
                    format!("{key}[{i}]"),
                    format!("must be non-negative, got {x}"),
                ));
            }
        }
        Ok(())
    }

    pub(super) fn settling(&self, raw: &[RawQty], key: &str) -> Result<[f64; 2]> {
        let v = self.qty_list(raw, key, &[Dimension::Time, Dimension::Time])?;
        if !(v[0] > 0.0 && v[0] <= v[1]) {
            return Err(self.err(
                key,
                format!(
                    "must be [fastest, slowest] with 0 < fastest <= slowest, got [{}, {}] s",
                    v[0], v[1]
                ),
            ));
        }
        Ok([v[0], v[1]])
    }
}

pub(super) fn serde_error(ctx: &Ctx<'_>, e: toml::de::Error) -> Error {
    let msg = e.message().to_string();
    let span = e.span().unwrap_or(0..0);
    let Some(index) = ctx.index.as_ref() else {
        let (line, column) = line_col(ctx.text, span.start);
        return Error::Syntax {
            file: ctx.file.to_path_buf(),
            line,
            column,
            message: msg,
        };
    };
    let mut path = index.path_at(&span).unwrap_or("").to_string();
    let mut message = msg.clone();
    if let Some(rest) = msg.strip_prefix("missing field `") {
        if let Some(field) = rest.split('`').next() {
            path = if path.is_empty() {
                field.to_string()
            } else {
                format!("{path}.{field}")
            };
            message = "missing key (required)".to_string();
        }
    }
    if path.is_empty() {
        path = "(top level)".to_string();
    }
    let line = Some(line_col(ctx.text, span.start).0).filter(|_| span.end > 0);
    Error::Key {
        file: ctx.file.to_path_buf(),
        key: path,
        line,
        message,
    }
}
