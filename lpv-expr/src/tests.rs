use super::*;

fn names(n: &str) -> Result<usize, String> {
    match n {
        "x" => Ok(0),
        "y" => Ok(1),
        "qd1" => Ok(2),
        _ => Err(format!("unknown name `{n}`")),
    }
}

fn c(src: &str) -> Result<Expr, ExprError> {
    Expr::compile(src, &mut names)
}

/// The scenario dialect: `t` in slot 0, `a` a constant.
fn logic(src: &str) -> Result<Expr, ExprError> {
    Expr::compile_in(src, Dialect::Logic, &mut |n| match n {
        "t" => Ok(Operand::Slot(0)),
        "a" => Ok(Operand::Const(2.0)),
        _ => Err(format!("unknown name `{n}`")),
    })
}

#[test]
fn evaluates() {
    let s = [2.0, 3.0, -1.5];
    let cases: &[(&str, f64)] = &[
        ("x + y * 2", 8.0),
        ("(x + y) * 2", 10.0),
        ("-x^2", -4.0),
        ("x ^ y", 8.0),
        ("1/2", 0.5),
        ("7 % 4", 3.0),
        ("2*y/x", 3.0),
        ("math::sin(pi/2) + cos(0)", 2.0),
        ("min(x, y, qd1)", -1.5),
        ("max(x)", 2.0),
        ("atan2(1, 1) * 4", std::f64::consts::PI),
        ("1e-3 * x", 2e-3),
        ("abs(qd1) * x", 3.0),
        ("- -x", 2.0),
        ("log(8, x)", 3.0),
    ];
    for (src, want) in cases {
        let e = c(src).unwrap_or_else(|e| panic!("{src}: {e}"));
        let got = e.eval(&s);
        assert!((got - want).abs() < 1e-12, "{src}: got {got}, want {want}");
    }
}

#[test]
fn logic_evaluates_against_rust() {
    type Case = (&'static str, fn(f64) -> f64);
    let cases: &[Case] = &[
        ("a*t + 1", |t| 2.0 * t + 1.0),
        ("if(t < 5, 1, -1)", |t| if t < 5.0 { 1.0 } else { -1.0 }),
        ("clamp(t - 25, 0, 1)", |t| (t - 25.0).clamp(0.0, 1.0)),
        ("t/20 - floor(t/20) < 0.5 && t >= 0", |t| {
            if t / 20.0 - (t / 20.0).floor() < 0.5 && t >= 0.0 {
                1.0
            } else {
                0.0
            }
        }),
        ("!(t > 1) || t == 33", |t| {
            if t <= 1.0 || t == 33.0 {
                1.0
            } else {
                0.0
            }
        }),
        ("if(true, t, 0) != 0", |t| if t != 0.0 { 1.0 } else { 0.0 }),
    ];
    for (src, f) in cases {
        let e = logic(src).unwrap_or_else(|e| panic!("{src}: {e}"));
        for &t in &[0.0, 0.3, 4.99, 5.0, 12.7, 20.0, 25.5, 33.0, 61.0] {
            let (got, want) = (e.eval(&[t]), f(t));
            assert!(
                (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                "{src} at {t}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn folds_constants() {
    assert_eq!(c("2 * (3 + 1) / 4").unwrap().as_constant(), Some(2.0));
    assert_eq!(c("cos(0)").unwrap().as_constant(), Some(1.0));
    assert_eq!(c("x * 2").unwrap().as_constant(), None);
    assert_eq!(
        c("x * y + x").unwrap().slots().collect::<Vec<_>>(),
        vec![0, 1, 0]
    );
    assert_eq!(logic("if(a > 1, 2*a + pi, 0)").unwrap().len(), 1);
    assert_eq!(logic("clamp(a, 0, 1)").unwrap().as_constant(), Some(1.0));
}

#[test]
fn errors_have_positions() {
    let col = |src: &str| c(src).unwrap_err().column;
    assert_eq!(col("x +"), 4);
    assert_eq!(col("x y"), 3);
    assert_eq!(col("(x + y"), 1);
    assert_eq!(col("x + y)"), 6);
    assert_eq!(col("x + zz * 2"), 5);
    assert_eq!(col("x == y"), 3);
    assert_eq!(col("x = 3"), 3);
    assert_eq!(col("x + foo(y)"), 5);
    assert_eq!(col("x + sin(x, y)"), 5);
    assert_eq!(col("x # y"), 3);
    assert_eq!(col("x, y"), 2);
    assert_eq!(col(""), 1);
    assert_eq!(col("x * * y"), 5);
    assert!(c("x + zz").unwrap_err().message.contains("zz"));
    assert!(c("\"s\"").is_err());
    assert!(c("true").is_err());
    // Logic-only functions are unknown in the arithmetic dialect.
    assert!(c("if(x, 1, 2)")
        .unwrap_err()
        .message
        .contains("unknown function"));
}

#[test]
fn logic_rejects() {
    let col = |src: &str| logic(src).unwrap_err().column;
    assert_eq!(col("t = 3"), 3);
    assert_eq!(col("t < "), 5);
    assert_eq!(col("1 + x"), 5);
    assert!(logic("foo(t)").unwrap_err().message.contains("foo"));
    assert!(logic("sin(t, t)").is_err());
    assert!(logic("clamp(t, 1)").is_err());
    assert!(logic("").is_err());
    assert!(logic("\"s\"").is_err());
}

#[test]
fn serde_round_trip_and_checks() {
    let e = logic("if(t < 5, sin(t), -t) + clamp(t, 0, 1)").unwrap();
    let json = serde_json::to_string(&e).unwrap();
    let back: Expr = serde_json::from_str(&json).unwrap();
    assert_eq!(back, e);
    let d = c("x * 2 + sin(y) - -qd1").unwrap();
    let json = serde_json::to_string(&d).unwrap();
    assert!(json.contains(r#"{"call2":"mul"}"#), "{json}");
    assert!(json.contains(r#""neg""#), "{json}");
    assert_eq!(serde_json::from_str::<Expr>(&json).unwrap(), d);
    for bad in [
        r#"{"source":"x","code":[{"call2":"add"}]}"#,
        r#"{"source":"x","code":[{"slot":0},{"slot":1}]}"#,
        r#"{"source":"x","code":[{"slot":0},{"slot":1},"select"]}"#,
    ] {
        assert!(serde_json::from_str::<Expr>(bad).is_err(), "{bad}");
    }
}

#[test]
fn number_end_keeps_an_exponent_only_with_digits() {
    let end = |s: &str, i: usize| {
        let c: Vec<char> = s.chars().collect();
        number_end(|k| c.get(k).copied(), i)
    };
    assert_eq!(end("1.5e-3 rad", 0), 6);
    assert_eq!(end("2E+4", 0), 4);
    assert_eq!(end("10 ms", 0), 2);
    // `e` without digits is the start of a unit, not an exponent.
    assert_eq!(end("3em", 0), 1);
    assert_eq!(end("2e", 0), 1);
    assert_eq!(end("2e+", 0), 1);
    assert_eq!(end("x*0.25", 2), 6);
    assert_eq!(end("abc", 0), 0);
}
