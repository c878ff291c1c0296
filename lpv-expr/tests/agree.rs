//! The compiled form agrees with evalexpr's own evaluation: random arithmetic
//! over float literals and three variables, evaluated by [`Expr::eval`] and by
//! `evalexpr::eval_with_context`, give the same `f64` to the bit (or both NaN).
//! Float literals only: evalexpr divides two integers as integers, the
//! compiled form in `f64` (the one documented difference).

use evalexpr::{ContextWithMutableVariables, DefaultNumericTypes, HashMapContext, Value};
use lpv_expr::{Dialect, Expr, Operand};
use proptest::prelude::*;

const VARS: [&str; 3] = ["x", "y", "z"];

fn literal() -> impl Strategy<Value = String> {
    (-40i32..40).prop_map(|k| format!("{:.2}", f64::from(k) / 8.0))
}

fn leaf() -> impl Strategy<Value = String> {
    prop_oneof![literal(), (0usize..3).prop_map(|i| VARS[i].to_string()),]
}

fn tree() -> impl Strategy<Value = String> {
    leaf().prop_recursive(5, 48, 3, |inner| {
        let op = prop::sample::select(vec!["+", "-", "*", "/", "%", "^"]);
        let f1 = prop::sample::select(vec![
            "math::sin",
            "math::cos",
            "math::atan",
            "math::tanh",
            "math::exp",
            "math::sqrt",
            "math::abs",
            "math::cbrt",
            "floor",
            "ceil",
            "round",
        ]);
        let f2 = prop::sample::select(vec![
            "math::atan2",
            "math::hypot",
            "math::pow",
            "min",
            "max",
        ]);
        prop_oneof![
            (inner.clone(), op.clone(), inner.clone()).prop_map(|(a, o, b)| format!("{a} {o} {b}")),
            (inner.clone(), op, inner.clone()).prop_map(|(a, o, b)| format!("({a}) {o} ({b})")),
            inner.clone().prop_map(|a| format!("-({a})")),
            (f1, inner.clone()).prop_map(|(f, a)| format!("{f}({a})")),
            (f2, inner.clone(), inner).prop_map(|(f, a, b)| format!("{f}({a}, {b})")),
        ]
    })
}

fn compile(src: &str, dialect: Dialect) -> Expr {
    Expr::compile_in(src, dialect, &mut |n| {
        VARS.iter()
            .position(|v| *v == n)
            .map(Operand::Slot)
            .ok_or_else(|| format!("unknown `{n}`"))
    })
    .unwrap_or_else(|e| panic!("`{src}`: {e}"))
}

/// evalexpr's value of `src`, or `None` where its `min`/`max` return its
/// integer sentinel (`i64::MAX` or `MIN`: every float argument was NaN or
/// beyond 2⁶³, a quirk of evalexpr's, not a disagreement).
fn evalexpr_value(
    src: &str,
    ctx: &HashMapContext<DefaultNumericTypes>,
) -> Result<Option<f64>, TestCaseError> {
    match evalexpr::eval_with_context(src, ctx) {
        Ok(Value::Float(v)) => Ok(Some(v)),
        Ok(Value::Int(i)) if i == i64::MAX || i == i64::MIN => Ok(None),
        other => Err(TestCaseError::fail(format!(
            "evalexpr on `{src}`: {other:?}"
        ))),
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn compiled_agrees_with_evalexpr(
        src in tree(),
        vals in prop::array::uniform3(-3.0f64..3.0),
    ) {
        let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
        for (name, v) in VARS.iter().zip(vals) {
            ctx.set_value((*name).to_string(), Value::Float(v)).unwrap();
        }
        let Some(want) = evalexpr_value(&src, &ctx)? else {
            return Ok(());
        };
        for dialect in [Dialect::Arithmetic, Dialect::Logic] {
            let got = compile(&src, dialect).eval(&vals);
            // evalexpr's min/max start from ±f64::MAX, so all-NaN arguments
            // give ±MAX there and NaN here.
            let max_vs_nan = got.is_nan() && want.abs() == f64::MAX;
            prop_assert!(
                got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()) || max_vs_nan,
                "`{}` at {:?}: compiled {} vs evalexpr {}", src, vals, got, want
            );
        }
    }

    #[test]
    fn logic_agrees_with_evalexpr(
        a in tree(),
        b in tree(),
        cmp in prop::sample::select(vec!["<", "<=", ">", ">=", "==", "!="]),
        x in -3.0f64..3.0,
    ) {
        let src = format!("if(({a}) {cmp} ({b}) && !(x > 2.5), {a}, {b})");
        let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
        for name in VARS {
            ctx.set_value(name.to_string(), Value::Float(x)).unwrap();
        }
        let Some(want) = evalexpr_value(&src, &ctx)? else {
            return Ok(());
        };
        let got = compile(&src, Dialect::Logic).eval(&[x, x, x]);
        prop_assert!(
            got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()) || (got.is_nan() && want.abs() == f64::MAX),
            "`{}` at {}: compiled {} vs evalexpr {}", src, x, got, want
        );
    }
}
