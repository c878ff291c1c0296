//! A gain set as a ROS 2 parameter file (`gains.yaml`).
//!
//! ROS 2 parameters hold scalars, strings and homogeneous arrays, not
//! matrices. Every matrix `X` is therefore written as a flat row-major
//! `double` array `X` with the integers `X_rows` and `X_cols` beside it.
//! Nested maps become dotted parameter names (`observer.E_0`,
//! `controller.K_2_3`, …). The layout, under `<node>: ros__parameters:`:
//!
//! * `lpvkit_version`, `design_hash` (SHA-256), `design_file`, `seed` (−1: none,
//!   as for `lpvkit synth`), `certified`;
//! * `plant`: `ts` (s), `n_states`, `n_inputs`, `n_outputs`, `n_vertices`,
//!   `n_scheduling`, `scheduling_names`, `scheduling_min`, `scheduling_max`, `torque_limits`
//!   (N·m), for the inertia-normalised input only `input`
//!   (`"inertia_normalised"`: the law's `u` is the joint acceleration `v`,
//!   rad/s², and the torque is `τ = M(q̂) v + G(q̂) [+ n(q̂, q̂̇)] − τ̂_F`) and
//!   `nle_compensation` (a bool, `true`: add `n(q̂, q̂̇)`), with a loop delay only
//!   `delay_periods` and `delay_compensation`, then `A_<n>`, `B_<n>`
//!   (discrete, vertex `n` 0-based in Eq. (10) order), `C`, `C_r`;
//! * `observer`: `formulation`, `gamma`, `region_sigma`, `region_rho`,
//!   `E_<n>`, `N_<n>`, `G_<n>`, `L_<n>`;
//! * `controller`: `feedforward` (only when `"trajectory"`), `gamma`, `n_shifting_vertices`, `n_shifting`, `shifting_names`,
//!   `shifting_min`, `shifting_max`, `region_sigma`, `region_rho` (arrays
//!   indexed by shifting vertex `m`), `K_<n>_<m>`, `S_<n>_<m>` (`u = −K x̂ + S q_r`);
//! * `static_<name>`: `gamma`, `region_sigma`, `region_rho`, `K_<n>`, `S_<n>`.
//!
//! Doubles are written with the shortest representation that reads back to
//! the same bits, always with a decimal point (so ROS 2 never takes them for
//! integers) and with a signed exponent where there is one (`1.0e+300`: a
//! YAML 1.1 reader such as PyYAML takes `1.0e300` for a string).
//!
//! ROS 2 refuses an empty array parameter ("No parameter value set"), so an
//! array with no element is left out; the count beside it says so
//! (`plant.n_scheduling`, `controller.n_shifting`, a matrix's `_rows`/`_cols`).
//! The node name must follow ROS 2's rules ([`validate_node_name`]).

use lpv_runtime::gains::{GainSet, Rows};
use std::fmt::Write;

/// Format an `f64` as a YAML/ROS 2 double that round-trips exactly.
pub fn yaml_double(x: f64) -> String {
    if x.is_nan() {
        return ".nan".into();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            ".inf".into()
        } else {
            "-.inf".into()
        };
    }
    let s = format!("{x:?}");
    // `{:?}` gives e.g. "0.01", "1.0", "1e-8", "1.5e-8", "1e300": add ".0" to a
    // bare mantissa and a sign to an unsigned exponent.
    match s.find(['e', 'E']) {
        Some(pos) => {
            let (mantissa, exponent) = (&s[..pos], &s[pos + 1..]);
            let point = if mantissa.contains('.') { "" } else { ".0" };
            let sign = if exponent.starts_with(['-', '+']) {
                ""
            } else {
                "+"
            };
            format!("{mantissa}{point}e{sign}{exponent}")
        }
        None if s.contains('.') => s,
        None => format!("{s}.0"),
    }
}

/// Checks `name` against ROS 2's node-name rules (those of `rmw_validate_node_name`):
/// not empty, at most 255 characters, only ASCII letters, digits and `_`, and not
/// starting with a digit. The error says which rule is broken.
pub fn validate_node_name(name: &str) -> Result<(), String> {
    if name.is_empty() {
        return Err("a ROS 2 node name must not be empty".into());
    }
    if name.len() > 255 {
        return Err(format!(
            "a ROS 2 node name has at most 255 characters; `{name}` has {}",
            name.len()
        ));
    }
    if let Some(c) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!(
            "`{name}` is not a ROS 2 node name: `{c}` is not a letter, digit or `_`"
        ));
    }
    if name.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(format!(
            "`{name}` is not a ROS 2 node name: it must not start with a digit"
        ));
    }
    Ok(())
}

fn yaml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if (c as u32) < 0x20 => {
                write!(out, "\\x{:02x}", c as u32).expect("fmt::Write for String never fails");
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

struct Writer {
    out: String,
    indent: usize,
}

impl Writer {
    fn line(&mut self, key: &str, value: &str) {
        writeln!(self.out, "{:w$}{key}: {value}", "", w = self.indent)
            .expect("fmt::Write for String never fails");
    }
    fn open(&mut self, key: &str) {
        writeln!(self.out, "{:w$}{key}:", "", w = self.indent)
            .expect("fmt::Write for String never fails");
        self.indent += 2;
    }
    fn close(&mut self) {
        self.indent -= 2;
    }
    fn double(&mut self, key: &str, x: f64) {
        self.line(key, &yaml_double(x));
    }
    fn int(&mut self, key: &str, x: usize) {
        self.line(key, &x.to_string());
    }
    fn string(&mut self, key: &str, s: &str) {
        self.line(key, &yaml_string(s));
    }
    /// A double array; left out when empty (ROS 2 has no empty array parameter).
    fn doubles(&mut self, key: &str, xs: &[f64]) {
        if xs.is_empty() {
            return;
        }
        let items: Vec<String> = xs.iter().map(|&x| yaml_double(x)).collect();
        self.line(key, &format!("[{}]", items.join(", ")));
    }
    /// A string array; left out when empty.
    fn strings(&mut self, key: &str, xs: &[String]) {
        if xs.is_empty() {
            return;
        }
        let items: Vec<String> = xs.iter().map(|x| yaml_string(x)).collect();
        self.line(key, &format!("[{}]", items.join(", ")));
    }
    fn matrix(&mut self, key: &str, m: &Rows) {
        let rows = m.len();
        let cols = m.first().map_or(0, Vec::len);
        let flat: Vec<f64> = m.iter().flatten().copied().collect();
        self.doubles(key, &flat);
        self.int(&format!("{key}_rows"), rows);
        self.int(&format!("{key}_cols"), cols);
    }
}

/// The ROS 2 parameter file of a gain set, for node `node` (see the module docs;
/// check the name first with [`validate_node_name`]).
pub fn to_ros2_yaml(gains: &GainSet, node: &str) -> String {
    let mut w = Writer {
        out: String::new(),
        indent: 0,
    };
    writeln!(
        w.out,
        "# lpvkit {} gain set for design {} (sha256 {}).\n\
         # Matrices are flat row-major double arrays with <name>_rows and <name>_cols beside them.\n\
         # Vertex indices are 0-based in Eq. (10) order; u = -K x_hat + S q_r.",
        gains.provenance.lpvkit_version, gains.provenance.design_file, gains.provenance.design_hash
    ).expect("fmt::Write for String never fails");
    w.open(node);
    w.open("ros__parameters");
    w.string("lpvkit_version", &gains.provenance.lpvkit_version);
    w.string("design_hash", &gains.provenance.design_hash);
    w.string("design_file", &gains.provenance.design_file);
    // ROS 2 parameters have no null: -1 stands for "no seed" (a synthesis is deterministic).
    w.line(
        "seed",
        &gains
            .provenance
            .seed
            .map_or_else(|| "-1".to_string(), |s| s.to_string()),
    );
    w.line(
        "certified",
        if gains.certificates.iter().all(|c| c.certified) {
            "true"
        } else {
            "false"
        },
    );

    let p = &gains.plant;
    w.open("plant");
    w.double("ts", p.ts);
    w.int("n_states", p.a.first().map_or(0, Vec::len));
    w.int(
        "n_inputs",
        p.b.first().and_then(|b| b.first()).map_or(0, Vec::len),
    );
    w.int("n_outputs", p.c.len());
    w.int("n_vertices", p.a.len());
    w.strings("joints", &p.joints);
    w.int("n_scheduling", p.scheduling.names.len());
    w.strings("scheduling_names", &p.scheduling.names);
    w.doubles("scheduling_min", &p.scheduling.min);
    w.doubles("scheduling_max", &p.scheduling.max);
    w.doubles("torque_limits", &p.torque_limits);
    // Written only for the inertia-normalised input, so a torque-input file
    // keeps its bytes: a node must then apply τ = M(q̂) v + G(q̂) [+ n(q̂, q̂̇)]
    // − τ̂_F, not τ = u.
    if !p.input.is_torque() {
        w.string("input", p.input.name());
        w.line(
            "nle_compensation",
            if p.nle_compensation { "true" } else { "false" },
        );
    }
    // Written only with a loop delay, so a delay-free file keeps its bytes.
    if p.delay_periods > 0 {
        w.int("delay_periods", p.delay_periods);
        w.string(
            "delay_compensation",
            p.delay_compensation
                .unwrap_or(lpv_runtime::gains::DelayCompensation::Predictor)
                .name(),
        );
    }
    for (n, a) in p.a.iter().enumerate() {
        w.matrix(&format!("A_{n}"), a);
    }
    for (n, b) in p.b.iter().enumerate() {
        w.matrix(&format!("B_{n}"), b);
    }
    w.matrix("C", &p.c);
    w.matrix("C_r", &p.c_r);
    w.close();

    let o = &gains.observer;
    w.open("observer");
    w.string("formulation", &o.formulation);
    w.double("gamma", o.gamma);
    w.double("region_sigma", o.region.sigma);
    w.double("region_rho", o.region.rho);
    for (name, set) in [("E", &o.e), ("N", &o.n), ("G", &o.g), ("L", &o.l)] {
        for (n, m) in set.iter().enumerate() {
            w.matrix(&format!("{name}_{n}"), m);
        }
    }
    w.close();

    let c = &gains.controller;
    w.open("controller");
    w.double("gamma", c.gamma);
    if !c.feedforward.is_none() {
        // u = −K (x̂ − x_r) + q̈_r (`[controller] feedforward = "trajectory"`).
        w.string("feedforward", "trajectory");
    }
    w.int("n_shifting_vertices", c.regions.len());
    w.int("n_shifting", c.shifting.names.len());
    w.strings("shifting_names", &c.shifting.names);
    w.doubles("shifting_min", &c.shifting.min);
    w.doubles("shifting_max", &c.shifting.max);
    w.doubles(
        "region_sigma",
        &c.regions.iter().map(|d| d.sigma).collect::<Vec<_>>(),
    );
    w.doubles(
        "region_rho",
        &c.regions.iter().map(|d| d.rho).collect::<Vec<_>>(),
    );
    for (n, row) in c.k.iter().enumerate() {
        for (m, k) in row.iter().enumerate() {
            w.matrix(&format!("K_{n}_{m}"), k);
        }
    }
    for (n, row) in c.s.iter().enumerate() {
        for (m, s) in row.iter().enumerate() {
            w.matrix(&format!("S_{n}_{m}"), s);
        }
    }
    w.close();

    for sc in &gains.static_controllers {
        w.open(&format!("static_{}", sanitize(&sc.name)));
        w.double("gamma", sc.gamma);
        w.double("region_sigma", sc.region.sigma);
        w.double("region_rho", sc.region.rho);
        for (n, k) in sc.k.iter().enumerate() {
            w.matrix(&format!("K_{n}"), k);
        }
        for (n, s) in sc.s.iter().enumerate() {
            w.matrix(&format!("S_{n}"), s);
        }
        w.close();
    }
    w.close();
    w.close();
    w.out
}

/// A ROS 2 parameter-name-safe version of `s` (letters, digits, `_`).
fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_always_have_a_point_and_round_trip() {
        for x in [
            1.0,
            -2.0,
            1e-8,
            1.5e-8,
            0.01,
            123456789.0,
            1e300,
            -0.0,
            std::f64::consts::PI,
        ] {
            let s = yaml_double(x);
            assert!(s.contains('.'), "{s}");
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
            if let Some(pos) = s.find('e') {
                assert!(
                    s[pos + 1..].starts_with(['+', '-']),
                    "{s}: unsigned exponent"
                );
            }
        }
        assert_eq!(yaml_double(1e300), "1.0e+300");
        assert_eq!(yaml_double(-1.5e-8), "-1.5e-8");
    }

    #[test]
    fn node_names_follow_ros2_rules() {
        for ok in ["lpvkit_controller", "head", "_x", "a1_b2"] {
            assert_eq!(validate_node_name(ok), Ok(()), "{ok}");
        }
        for (bad, why) in [
            ("", "empty"),
            ("1head", "digit"),
            ("head-controller", "`-`"),
            ("ns/head", "`/`"),
            ("head controller", "` `"),
        ] {
            let e = validate_node_name(bad).unwrap_err();
            assert!(e.contains(why), "{bad}: {e}");
        }
        assert!(validate_node_name(&"a".repeat(256)).is_err());
    }
}
