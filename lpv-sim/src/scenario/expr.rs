//! A tiny compiled expression of time for scenario files.
//!
//! Expressions are written in evalexpr syntax and parsed once with
//! [`evalexpr::build_operator_tree`]; the operator tree is lowered to a short
//! postfix program that reads one variable, `t` (s). Every other name is a
//! constant resolved at compile time (the scenario's `[params]`, the joint
//! limits `q1_min`, `q1_max`, …, `pi`, `deg`). Evaluation runs on a fixed-size
//! stack and allocates nothing, so the simulator can evaluate references and
//! forces at every plant step.
//!
//! Supported: `+ - * / % ^`, unary `-`; comparisons `< <= > >= == !=`, `&&`,
//! `||`, `!` (true = 1, false = 0; any non-zero number is true); the function
//! `if(cond, a, b)` (both branches are evaluated, the result is selected);
//! `sin cos tan asin acos atan sinh cosh tanh exp ln log10 log2 sqrt abs floor
//! ceil round signum` (one argument), `atan2 pow hypot` (two), `min max` (one
//! or more), `clamp(x, lo, hi)`; each with or without evalexpr's `math::`
//! prefix. All arithmetic is `f64` (`1/2` is `0.5`).

use evalexpr::{DefaultNumericTypes, Node, Operator, Value};

/// Deepest evaluation stack an expression may use.
const MAX_STACK: usize = 64;

/// Longest expression accepted, in characters: parsing and lowering recurse
/// over the operator tree, whose depth grows with the length (`t+t+…`).
const MAX_LEN: usize = 4096;

#[derive(Debug, Clone, Copy, PartialEq)]
enum F1 {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Log2,
    Sqrt,
    Abs,
    Floor,
    Ceil,
    Round,
    Signum,
    Neg,
    Not,
}

impl F1 {
    fn apply(self, x: f64) -> f64 {
        match self {
            F1::Sin => x.sin(),
            F1::Cos => x.cos(),
            F1::Tan => x.tan(),
            F1::Asin => x.asin(),
            F1::Acos => x.acos(),
            F1::Atan => x.atan(),
            F1::Sinh => x.sinh(),
            F1::Cosh => x.cosh(),
            F1::Tanh => x.tanh(),
            F1::Exp => x.exp(),
            F1::Ln => x.ln(),
            F1::Log10 => x.log10(),
            F1::Log2 => x.log2(),
            F1::Sqrt => x.sqrt(),
            F1::Abs => x.abs(),
            F1::Floor => x.floor(),
            F1::Ceil => x.ceil(),
            F1::Round => x.round(),
            F1::Signum => {
                if x == 0.0 {
                    0.0
                } else {
                    x.signum()
                }
            }
            F1::Neg => -x,
            F1::Not => b(x == 0.0),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum F2 {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    Atan2,
    Hypot,
    Min,
    Max,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

fn b(v: bool) -> f64 {
    if v {
        1.0
    } else {
        0.0
    }
}

impl F2 {
    fn apply(self, x: f64, y: f64) -> f64 {
        match self {
            F2::Add => x + y,
            F2::Sub => x - y,
            F2::Mul => x * y,
            F2::Div => x / y,
            F2::Rem => x % y,
            F2::Pow => x.powf(y),
            F2::Atan2 => x.atan2(y),
            F2::Hypot => x.hypot(y),
            F2::Min => x.min(y),
            F2::Max => x.max(y),
            F2::Lt => b(x < y),
            F2::Le => b(x <= y),
            F2::Gt => b(x > y),
            F2::Ge => b(x >= y),
            F2::Eq => b(x == y),
            F2::Ne => b(x != y),
            F2::And => b(x != 0.0 && y != 0.0),
            F2::Or => b(x != 0.0 || y != 0.0),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Instr {
    Const(f64),
    Time,
    Call1(F1),
    Call2(F2),
    /// Pops `else`, `then`, `cond`; pushes `then` if `cond ≠ 0`, else `else`.
    Select,
    /// Pops `hi`, `lo`, `x`; pushes `x` clamped to `[lo, hi]`.
    Clamp,
}

/// A compiled expression of time `t` (s). Evaluating it allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeExpr {
    source: String,
    code: Vec<Instr>,
}

impl TimeExpr {
    /// Parses and compiles `source`; `constant` resolves every name other than
    /// `t` to a number, or says why it is unknown. Errors are one sentence.
    pub fn compile(
        source: &str,
        constant: &dyn Fn(&str) -> Option<f64>,
    ) -> Result<TimeExpr, String> {
        if source.trim().is_empty() {
            return Err("the expression is empty".into());
        }
        if source.chars().count() > MAX_LEN {
            return Err(format!(
                "the expression is longer than {MAX_LEN} characters"
            ));
        }
        let tree = evalexpr::build_operator_tree::<DefaultNumericTypes>(source)
            .map_err(|e| format!("cannot parse `{source}`: {e}"))?;
        let mut code = Vec::new();
        lower(&tree, constant, &mut code)?;
        let code = fold(code);
        let e = TimeExpr {
            source: source.to_string(),
            code,
        };
        if e.depth() > MAX_STACK {
            return Err(format!(
                "`{source}` is nested too deeply (more than {MAX_STACK} stack slots)"
            ));
        }
        Ok(e)
    }

    /// A constant expression.
    pub fn constant(value: f64) -> TimeExpr {
        TimeExpr {
            source: format!("{value:e}"),
            code: vec![Instr::Const(value)],
        }
    }

    /// The expression as written.
    pub fn source(&self) -> &str {
        &self.source
    }

    fn depth(&self) -> usize {
        let (mut d, mut m) = (0usize, 0usize);
        for i in &self.code {
            match i {
                Instr::Const(_) | Instr::Time => d += 1,
                Instr::Call1(_) => {}
                Instr::Call2(_) => d = d.saturating_sub(1),
                Instr::Select | Instr::Clamp => d = d.saturating_sub(2),
            }
            m = m.max(d);
        }
        m
    }

    /// Evaluates at time `t` (s). No allocation; a malformed program (it
    /// cannot be produced by [`TimeExpr::compile`]) yields NaN.
    pub fn eval(&self, t: f64) -> f64 {
        let mut st = [0.0f64; MAX_STACK];
        let mut sp = 0usize;
        for ins in &self.code {
            match *ins {
                Instr::Const(c) => {
                    if sp >= MAX_STACK {
                        return f64::NAN;
                    }
                    st[sp] = c;
                    sp += 1;
                }
                Instr::Time => {
                    if sp >= MAX_STACK {
                        return f64::NAN;
                    }
                    st[sp] = t;
                    sp += 1;
                }
                Instr::Call1(f) => {
                    if sp < 1 {
                        return f64::NAN;
                    }
                    st[sp - 1] = f.apply(st[sp - 1]);
                }
                Instr::Call2(f) => {
                    if sp < 2 {
                        return f64::NAN;
                    }
                    sp -= 1;
                    st[sp - 1] = f.apply(st[sp - 1], st[sp]);
                }
                Instr::Select => {
                    if sp < 3 {
                        return f64::NAN;
                    }
                    sp -= 2;
                    st[sp - 1] = if st[sp - 1] != 0.0 {
                        st[sp]
                    } else {
                        st[sp + 1]
                    };
                }
                Instr::Clamp => {
                    if sp < 3 {
                        return f64::NAN;
                    }
                    sp -= 2;
                    st[sp - 1] = st[sp - 1].max(st[sp]).min(st[sp + 1]);
                }
            }
        }
        if sp == 1 {
            st[0]
        } else {
            f64::NAN
        }
    }
}

fn fold(code: Vec<Instr>) -> Vec<Instr> {
    let mut out: Vec<Instr> = Vec::with_capacity(code.len());
    for ins in code {
        let n = out.len();
        match ins {
            Instr::Call1(f) => {
                if let Some(Instr::Const(c)) = out.last_mut() {
                    *c = f.apply(*c);
                    continue;
                }
            }
            Instr::Call2(f) if n >= 2 => {
                if let (Instr::Const(a), Instr::Const(b)) = (out[n - 2], out[n - 1]) {
                    out.truncate(n - 2);
                    out.push(Instr::Const(f.apply(a, b)));
                    continue;
                }
            }
            Instr::Select | Instr::Clamp if n >= 3 => {
                if let (Instr::Const(a), Instr::Const(b), Instr::Const(c)) =
                    (out[n - 3], out[n - 2], out[n - 1])
                {
                    out.truncate(n - 3);
                    let v = if ins == Instr::Select {
                        if a != 0.0 {
                            b
                        } else {
                            c
                        }
                    } else {
                        a.max(b).min(c)
                    };
                    out.push(Instr::Const(v));
                    continue;
                }
            }
            _ => {}
        }
        out.push(ins);
    }
    out
}

fn lower(
    node: &Node<DefaultNumericTypes>,
    constant: &dyn Fn(&str) -> Option<f64>,
    code: &mut Vec<Instr>,
) -> Result<(), String> {
    let ch = node.children();
    let bin = match node.operator() {
        Operator::Add => Some(F2::Add),
        Operator::Sub => Some(F2::Sub),
        Operator::Mul => Some(F2::Mul),
        Operator::Div => Some(F2::Div),
        Operator::Mod => Some(F2::Rem),
        Operator::Exp => Some(F2::Pow),
        Operator::Lt => Some(F2::Lt),
        Operator::Leq => Some(F2::Le),
        Operator::Gt => Some(F2::Gt),
        Operator::Geq => Some(F2::Ge),
        Operator::Eq => Some(F2::Eq),
        Operator::Neq => Some(F2::Ne),
        Operator::And => Some(F2::And),
        Operator::Or => Some(F2::Or),
        _ => None,
    };
    if let Some(f) = bin {
        if ch.len() != 2 {
            return Err(format!("operator `{}` needs two operands", node.operator()));
        }
        lower(&ch[0], constant, code)?;
        lower(&ch[1], constant, code)?;
        code.push(Instr::Call2(f));
        return Ok(());
    }
    match node.operator() {
        Operator::RootNode => match ch {
            [one] => lower(one, constant, code),
            [] => Err("empty parentheses or empty expression".into()),
            _ => Err("several values where one is expected".into()),
        },
        Operator::Neg | Operator::Not => {
            if ch.len() != 1 {
                return Err(format!("operator `{}` needs one operand", node.operator()));
            }
            lower(&ch[0], constant, code)?;
            code.push(Instr::Call1(if matches!(node.operator(), Operator::Neg) {
                F1::Neg
            } else {
                F1::Not
            }));
            Ok(())
        }
        Operator::Const { value } => {
            let v = match value {
                Value::Float(f) => *f,
                Value::Int(i) => *i as f64,
                Value::Boolean(x) => b(*x),
                other => return Err(format!("constant `{other}` is not a number")),
            };
            code.push(Instr::Const(v));
            Ok(())
        }
        Operator::VariableIdentifierRead { identifier } => {
            if identifier == "t" {
                code.push(Instr::Time);
                return Ok(());
            }
            match constant(identifier) {
                Some(v) => {
                    code.push(Instr::Const(v));
                    Ok(())
                }
                None => Err(format!(
                    "unknown name `{identifier}` (known: t, pi, deg, the joint limits q1_min, q1_max, ..., and the keys of [params])"
                )),
            }
        }
        Operator::FunctionIdentifier { identifier } => call(identifier, ch, constant, code),
        other => Err(format!(
            "operator `{other}` is not supported in a scenario expression"
        )),
    }
}

fn call(
    name: &str,
    ch: &[Node<DefaultNumericTypes>],
    constant: &dyn Fn(&str) -> Option<f64>,
    code: &mut Vec<Instr>,
) -> Result<(), String> {
    let mut args: Vec<&Node<DefaultNumericTypes>> = Vec::new();
    for c in ch {
        let inner = if matches!(c.operator(), Operator::RootNode) && c.children().len() == 1 {
            &c.children()[0]
        } else {
            c
        };
        if matches!(inner.operator(), Operator::Tuple) {
            args.extend(inner.children().iter());
        } else {
            args.push(inner);
        }
    }
    let short = name.strip_prefix("math::").unwrap_or(name);
    let f1 = match short {
        "sin" => Some(F1::Sin),
        "cos" => Some(F1::Cos),
        "tan" => Some(F1::Tan),
        "asin" => Some(F1::Asin),
        "acos" => Some(F1::Acos),
        "atan" => Some(F1::Atan),
        "sinh" => Some(F1::Sinh),
        "cosh" => Some(F1::Cosh),
        "tanh" => Some(F1::Tanh),
        "exp" => Some(F1::Exp),
        "ln" => Some(F1::Ln),
        "log10" => Some(F1::Log10),
        "log2" => Some(F1::Log2),
        "sqrt" => Some(F1::Sqrt),
        "abs" => Some(F1::Abs),
        "floor" => Some(F1::Floor),
        "ceil" => Some(F1::Ceil),
        "round" => Some(F1::Round),
        "signum" => Some(F1::Signum),
        _ => None,
    };
    let want = |n: usize| -> Result<(), String> {
        if args.len() == n {
            Ok(())
        } else {
            Err(format!(
                "function `{name}` takes {n} argument(s), got {}",
                args.len()
            ))
        }
    };
    if let Some(f) = f1 {
        want(1)?;
        lower(args[0], constant, code)?;
        code.push(Instr::Call1(f));
        return Ok(());
    }
    match short {
        "atan2" | "pow" | "hypot" => {
            want(2)?;
            lower(args[0], constant, code)?;
            lower(args[1], constant, code)?;
            code.push(Instr::Call2(match short {
                "atan2" => F2::Atan2,
                "pow" => F2::Pow,
                _ => F2::Hypot,
            }));
            Ok(())
        }
        "min" | "max" => {
            if args.is_empty() {
                return Err(format!("function `{name}` needs at least one argument"));
            }
            let f = if short == "min" { F2::Min } else { F2::Max };
            lower(args[0], constant, code)?;
            for a in &args[1..] {
                lower(a, constant, code)?;
                code.push(Instr::Call2(f));
            }
            Ok(())
        }
        "if" | "clamp" => {
            want(3)?;
            for a in &args {
                lower(a, constant, code)?;
            }
            code.push(if short == "if" { Instr::Select } else { Instr::Clamp });
            Ok(())
        }
        _ => Err(format!(
            "unknown function `{name}` (known: sin cos tan asin acos atan sinh cosh tanh exp ln log10 log2 sqrt abs floor ceil round signum atan2 pow hypot min max clamp if)"
        )),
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
        assert_eq!(e.code.len(), 1);
        assert!(TimeExpr::compile("x + 1", &names)
            .unwrap_err()
            .contains("`x`"));
        assert!(TimeExpr::compile("foo(t)", &names)
            .unwrap_err()
            .contains("foo"));
        assert!(TimeExpr::compile("sin(t, t)", &names).is_err());
        assert!(TimeExpr::compile("t = 3", &names).is_err());
        assert!(TimeExpr::compile("", &names).is_err());
        assert!(TimeExpr::compile("\"s\"", &names).is_err());
    }
}
