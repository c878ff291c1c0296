//! The compiled form agrees with evalexpr's own evaluation: random arithmetic
//! over float literals and three variables, evaluated by [`Expr::eval`] and by
//! `evalexpr::eval_with_context`, give the same `f64` to the bit (or both NaN).
//! Float literals only: evalexpr divides two integers as integers, the
//! compiled form in `f64` (the one documented difference).

use evalexpr::{
    ContextWithMutableFunctions, ContextWithMutableVariables, DefaultNumericTypes, EvalexprError,
    Function, HashMapContext, Value,
};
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

/// The message of the oracle's `min`/`max` where evalexpr's own would return
/// its integer sentinel.
const SENTINEL: &str = "evalexpr's min/max integer sentinel";

/// A context whose `min` and `max` are evalexpr's builtins to the bit on
/// floats (a fold of `f64::min`/`max` from `±f64::MAX`), except that where
/// the builtin would return its integer sentinel (`i64::MAX` or `MIN`: every
/// argument NaN or beyond 2⁶³, e.g. `min(0^-0.12, 0^-0.12)` of two +∞) they
/// fail with [`SENTINEL`]. The builtin's sentinel is a quirk of evalexpr's,
/// not a disagreement, and nested inside another call (`sin(min(∞, ∞))`) it
/// would be taken for a number.
fn oracle_context(vars: &[(&str, f64)]) -> HashMapContext<DefaultNumericTypes> {
    let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
    for (name, v) in vars {
        ctx.set_value((*name).to_string(), Value::Float(*v))
            .unwrap();
    }
    for (name, is_min) in [("min", true), ("max", false)] {
        let f = Function::new(move |arg: &Value<DefaultNumericTypes>| {
            let args = arg.as_tuple()?;
            let mut acc = if is_min { f64::MAX } else { f64::MIN };
            for a in &args {
                let Value::Float(v) = a else {
                    return Err(EvalexprError::expected_float(a.clone()));
                };
                acc = if is_min { acc.min(*v) } else { acc.max(*v) };
            }
            // The builtin compares with its integer fold, which started at
            // i64::MAX (MIN) and saw no integer.
            let sentinel = if is_min {
                (i64::MAX as f64) < acc
            } else {
                (i64::MIN as f64) > acc
            };
            if sentinel {
                return Err(EvalexprError::CustomMessage(SENTINEL.to_string()));
            }
            Ok(Value::Float(acc))
        });
        ctx.set_function(name.to_string(), f).unwrap();
    }
    ctx
}

/// evalexpr's value of `src`, or `None` where its `min`/`max`, anywhere in
/// the tree, would return their integer sentinel ([`oracle_context`]).
fn evalexpr_value(
    src: &str,
    ctx: &HashMapContext<DefaultNumericTypes>,
) -> Result<Option<f64>, TestCaseError> {
    match evalexpr::eval_with_context(src, ctx) {
        Ok(Value::Float(v)) => Ok(Some(v)),
        Err(EvalexprError::CustomMessage(m)) if m == SENTINEL => Ok(None),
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
        let ctx = oracle_context(&[("x", vals[0]), ("y", vals[1]), ("z", vals[2])]);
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
        let ctx = oracle_context(&[("x", x), ("y", x), ("z", x)]);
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
