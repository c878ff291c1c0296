//! Expressions of time for scenario files: [`lpv_expr::Expr`] in its logic
//! dialect ([`lpv_expr::Dialect::Logic`]: arithmetic, comparisons, `&& || !`,
//! `if(cond, a, b)`, `clamp(x, lo, hi)`; true = 1, false = 0), reading one
//! variable, `t` (s). Every other name is a constant resolved at compile time
//! (the scenario's `[params]`, the joint limits `q1_min`, `q1_max`, …, `pi`,
//! `deg`). Evaluation allocates nothing, so the simulator can evaluate
//! references and forces at every plant step.

use lpv_expr::{Dialect, Expr, Operand};

/// A compiled expression of time `t` (s). Evaluating it allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeExpr(Expr);

impl TimeExpr {
    /// Parses and compiles `source`; `constant` resolves every name other than
    /// `t` to a number, or says it is unknown. Errors are one sentence, with
    /// the 1-based column of the fault in the expression.
    pub fn compile(
        source: &str,
        constant: &dyn Fn(&str) -> Option<f64>,
    ) -> Result<TimeExpr, String> {
        Expr::compile_in(source, Dialect::Logic, &mut |name| {
            if name == "t" {
                return Ok(Operand::Slot(0));
            }
            constant(name).map(Operand::Const).ok_or_else(|| {
                format!(
                    "unknown name `{name}` (known: t, pi, deg, the joint limits q1_min, q1_max, ..., and the keys of [params])"
                )
            })
        })
        .map(TimeExpr)
        .map_err(|e| format!("`{source}`: {e}"))
    }

    /// A constant expression.
    pub fn constant(value: f64) -> TimeExpr {
        TimeExpr(Expr::constant(value))
    }

    /// The expression as written.
    pub fn source(&self) -> &str {
        self.0.source()
    }

    /// Evaluates at time `t` (s). No allocation.
    pub fn eval(&self, t: f64) -> f64 {
        self.0.eval(std::slice::from_ref(&t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &str) -> Option<f64> {
        match n {
            "a" => Some(2.0),
            "pi" => Some(std::f64::consts::PI),
            _ => None,
        }
    }

    #[test]
    fn evaluates_against_rust() {
        type Case = (&'static str, fn(f64) -> f64);
        let cases: &[Case] = &[
            ("a*t + 1", |t| 2.0 * t + 1.0),
            ("sin(0.04*t)", |t| (0.04 * t).sin()),
            ("math::sin(0.08*t - 26e-4*t^2)", |t| {
                (0.08 * t - 26e-4 * t * t).sin()
            }),
            ("if(t < 5, 1, -1)", |t| if t < 5.0 { 1.0 } else { -1.0 }),
            ("clamp(t - 25, 0, 1)", |t| (t - 25.0).clamp(0.0, 1.0)),
            ("max(0.15*(t-20), 0)", |t| (0.15 * (t - 20.0)).max(0.0)),
            ("t/20 - floor(t/20) < 0.5 && t >= 0", |t| {
                if t / 20.0 - (t / 20.0).floor() < 0.5 && t >= 0.0 {
                    1.0
                } else {
                    0.0
                }
            }),
            ("1/2 + t % 3", |t| 0.5 + t % 3.0),
            ("-t^2", |t| -(t * t)),
            ("min(t, 3, a)", |t| t.min(3.0).min(2.0)),
            ("!(t > 1)", |t| if t > 1.0 { 0.0 } else { 1.0 }),
        ];
        for (src, f) in cases {
            let e = TimeExpr::compile(src, &names).unwrap_or_else(|e| panic!("{src}: {e}"));
            for &t in &[0.0, 0.3, 4.99, 5.0, 12.7, 20.0, 25.5, 33.0, 61.0] {
                let (got, want) = (e.eval(t), f(t));
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{src} at {t}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn folds_and_rejects() {
        let e = TimeExpr::compile("2*a + pi", &names).unwrap();
        assert_eq!(e.0.as_constant(), Some(2.0 * 2.0 + std::f64::consts::PI));
        let err = TimeExpr::compile("t + x + 1", &names).unwrap_err();
        assert!(err.contains("`x`") && err.contains("column 5"), "{err}");
        assert!(TimeExpr::compile("foo(t)", &names)
            .unwrap_err()
            .contains("foo"));
        assert!(TimeExpr::compile("sin(t, t)", &names).is_err());
        assert!(TimeExpr::compile("t = 3", &names).is_err());
        assert!(TimeExpr::compile("", &names).is_err());
        assert!(TimeExpr::compile("\"s\"", &names).is_err());
    }
}
