//! Text: the `_{…}` / `^{…}` markup, escaping, widths, number formats, ticks.

#[derive(Clone, Copy)]
pub(super) enum Anchor {
    Start,
    Middle,
    End,
}

/// Approximate advance width of `t` in px (DejaVu Sans averages ≈ 0.6 em;
/// markup and combining marks excluded; sub/superscripts at 70 %).
pub(super) fn text_width(t: &str, size: f64) -> f64 {
    let mut w = 0.0;
    for (seg, small) in markup(t) {
        let n = seg.chars().filter(|c| !is_combining(*c)).count() as f64;
        w += n * 0.6 * size * if small.is_some() { 0.7 } else { 1.0 };
    }
    w
}

pub(super) fn is_combining(c: char) -> bool {
    ('\u{0300}'..='\u{036F}').contains(&c)
}

/// Split `t` into segments: `(text, None)` normal, `(text, Some(true))`
/// subscript, `(text, Some(false))` superscript.
pub(super) fn markup(t: &str) -> Vec<(String, Option<bool>)> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut chars = t.chars().peekable();
    while let Some(c) = chars.next() {
        if (c == '_' || c == '^') && chars.peek() == Some(&'{') {
            chars.next();
            let mut inner = String::new();
            let mut depth = 1;
            for d in chars.by_ref() {
                match d {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    _ => {}
                }
                inner.push(d);
            }
            if !cur.is_empty() {
                out.push((std::mem::take(&mut cur), None));
            }
            out.push((inner, Some(c == '_')));
        } else {
            cur.push(c);
        }
    }
    if !cur.is_empty() {
        out.push((cur, None));
    }
    out
}

pub(super) fn escape(t: &str) -> String {
    let mut o = String::with_capacity(t.len());
    for c in t.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

pub(super) fn text(
    s: &mut String,
    x: f64,
    y: f64,
    size: f64,
    anchor: Anchor,
    rotate: Option<f64>,
    t: &str,
) {
    let a = match anchor {
        Anchor::Start => "start",
        Anchor::Middle => "middle",
        Anchor::End => "end",
    };
    let tr = rotate.map_or(String::new(), |r| {
        format!(" transform=\"rotate({} {} {})\"", fmt(r), fmt(x), fmt(y))
    });
    w!(
        s,
        "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"{a}\"{tr}>",
        fmt(x),
        fmt(y),
        fmt(size)
    );
    for (seg, small) in markup(t) {
        match small {
            None => s.push_str(&escape(&seg)),
            Some(sub) => {
                w!(
                    s,
                    "<tspan font-size=\"{}\" baseline-shift=\"{}\">{}</tspan>",
                    fmt(size * 0.7),
                    if sub { "sub" } else { "super" },
                    escape(&seg)
                );
            }
        }
    }
    s.push_str("</text>\n");
}

/// Format a pixel coordinate compactly (two decimals, no trailing zeros).
pub(super) fn fmt(v: f64) -> String {
    if !v.is_finite() {
        return "0".into();
    }
    let r = (v * 100.0).round() / 100.0;
    let mut t = format!("{r:.2}");
    while t.ends_with('0') {
        t.pop();
    }
    if t.ends_with('.') {
        t.pop();
    }
    if t == "-0" {
        t = "0".into();
    }
    t
}

/// Ticks on `[lo, hi]` at a "nice" step (1, 2, 2.5 or 5 × 10^k) giving about
/// `target` intervals; returns `(value, label)` pairs.
pub(super) fn ticks(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, f64) {
    // Short axes: ask for more intervals until at least three ticks show.
    let mut t = target.max(1);
    loop {
        let r = ticks_once(lo, hi, t);
        if r.0.len() >= 3 || t >= 4 * target.max(1) + 4 {
            return r;
        }
        t += 1;
    }
}

pub(super) fn ticks_once(lo: f64, hi: f64, target: usize) -> (Vec<(f64, String)>, f64) {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return (vec![], 0.0);
    }
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let (mant, extra) = if norm <= 1.0 {
        (1.0, 0)
    } else if norm <= 2.0 {
        (2.0, 0)
    } else if norm <= 2.5 {
        (2.5, 1)
    } else if norm <= 5.0 {
        (5.0, 0)
    } else {
        (10.0, 0)
    };
    let step = mant * mag;
    let decimals = (-(step.log10().floor()) as i64 + extra).max(0) as usize;
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    let mut out = Vec::new();
    for k in first..=last {
        let v = k as f64 * step;
        let mut lab = format!("{v:.decimals$}");
        if lab.starts_with('-') && lab[1..].chars().all(|c| c == '0' || c == '.') {
            lab.remove(0);
        }
        out.push((v, lab.replace('-', "−")));
    }
    (out, step)
}
