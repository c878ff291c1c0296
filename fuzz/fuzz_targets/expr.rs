//! Fuzz target: the two expression compilers and evaluators —
//! `lpv_model::expr::Expr` (scheduling parameters and matrix entries, over
//! named slots) and `lpv_sim::scenario::TimeExpr` (scenario signals of
//! `t`). Nothing may panic; a rejected expression reports a column inside it
//! (or one past its end).
#![no_main]

use libfuzzer_sys::fuzz_target;
use lpv_sim::scenario::TimeExpr;
use lpv_model::expr::Expr;

const NAMES: [&str; 6] = ["q1", "q2", "qd1", "qd2", "M11", "phi1"];

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut resolve = |name: &str| -> Result<usize, String> {
        NAMES
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| format!("unknown name `{name}`"))
    };
    match Expr::compile(text, &mut resolve) {
        Ok(e) => {
            for slots in [
                [0.1, -0.2, 0.3, 0.0, 0.007, 1.0],
                [f64::NAN; 6],
                [f64::INFINITY; 6],
                [0.0; 6],
            ] {
                let _ = e.eval(&slots);
            }
            let _ = e.eval(&[]);
        }
        Err(err) => {
            let len = text.chars().count();
            assert!(
                err.column >= 1 && err.column <= len + 1,
                "column {} outside 1..={} for {text:?}",
                err.column,
                len + 1
            );
        }
    }
    let constant = |name: &str| -> Option<f64> {
        match name {
            "pi" => Some(std::f64::consts::PI),
            "q1_max" => Some(1.3),
            "t_on" => Some(25.0),
            _ => None,
        }
    };
    if let Ok(e) = TimeExpr::compile(text, &constant) {
        for t in [0.0, 1.5, -3.0, f64::NAN, f64::INFINITY, 1e308] {
            let _ = e.eval(t);
        }
    }
});
