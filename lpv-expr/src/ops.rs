//! The instructions of the postfix program, their evaluation and constant folding.

use serde::{Deserialize, Serialize};

/// The value of a boolean in a number: true = 1, false = 0.
pub(crate) fn truth(v: bool) -> f64 {
    if v {
        1.0
    } else {
        0.0
    }
}

/// Unary functions (and the logical `!`, [`crate::Dialect::Logic`] only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum F1 {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Asinh,
    Acosh,
    Atanh,
    Exp,
    Exp2,
    Ln,
    Log2,
    Log10,
    Sqrt,
    Cbrt,
    Abs,
    Floor,
    Ceil,
    Round,
    Signum,
    Not,
}

impl F1 {
    pub(crate) fn apply(self, x: f64) -> f64 {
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
            F1::Asinh => x.asinh(),
            F1::Acosh => x.acosh(),
            F1::Atanh => x.atanh(),
            F1::Exp => x.exp(),
            F1::Exp2 => x.exp2(),
            F1::Ln => x.ln(),
            F1::Log2 => x.log2(),
            F1::Log10 => x.log10(),
            F1::Sqrt => x.sqrt(),
            F1::Cbrt => x.cbrt(),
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
            F1::Not => truth(x == 0.0),
        }
    }

    /// The function of one argument named `short` (without `math::`).
    pub(crate) fn named(short: &str) -> Option<F1> {
        Some(match short {
            "sin" => F1::Sin,
            "cos" => F1::Cos,
            "tan" => F1::Tan,
            "asin" => F1::Asin,
            "acos" => F1::Acos,
            "atan" => F1::Atan,
            "sinh" => F1::Sinh,
            "cosh" => F1::Cosh,
            "tanh" => F1::Tanh,
            "asinh" => F1::Asinh,
            "acosh" => F1::Acosh,
            "atanh" => F1::Atanh,
            "exp" => F1::Exp,
            "exp2" => F1::Exp2,
            "ln" => F1::Ln,
            "log2" => F1::Log2,
            "log10" => F1::Log10,
            "sqrt" => F1::Sqrt,
            "cbrt" => F1::Cbrt,
            "abs" => F1::Abs,
            "floor" => F1::Floor,
            "ceil" => F1::Ceil,
            "round" => F1::Round,
            "signum" => F1::Signum,
            _ => return None,
        })
    }
}

/// Binary operators and functions (comparisons and `&&`, `||`:
/// [`crate::Dialect::Logic`] only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum F2 {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    Atan2,
    Hypot,
    Log,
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

impl F2 {
    pub(crate) fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            F2::Add => a + b,
            F2::Sub => a - b,
            F2::Mul => a * b,
            F2::Div => a / b,
            F2::Rem => a % b,
            F2::Pow => a.powf(b),
            F2::Atan2 => a.atan2(b),
            F2::Hypot => a.hypot(b),
            F2::Log => a.log(b),
            F2::Min => a.min(b),
            F2::Max => a.max(b),
            F2::Lt => truth(a < b),
            F2::Le => truth(a <= b),
            F2::Gt => truth(a > b),
            F2::Ge => truth(a >= b),
            F2::Eq => truth(a == b),
            F2::Ne => truth(a != b),
            F2::And => truth(a != 0.0 && b != 0.0),
            F2::Or => truth(a != 0.0 || b != 0.0),
        }
    }
}

/// One instruction of the postfix program. Serialised (controller.json) as
/// `{"const": 1.5}`, `{"slot": 3}`, `"neg"`, `{"call1": "sin"}`,
/// `{"call2": "mul"}`, `"select"`, `"clamp"`; a non-finite constant as the
/// string `"inf"`, `"-inf"` or `"nan"` (JSON has no such numbers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum Instr {
    Const(#[serde(with = "number")] f64),
    Slot(usize),
    Neg,
    Call1(F1),
    Call2(F2),
    /// Pops `else`, `then`, `cond`; pushes `then` if `cond ≠ 0`, else `else`.
    Select,
    /// Pops `hi`, `lo`, `x`; pushes `x` clamped to `[lo, hi]` (`x.max(lo).min(hi)`).
    Clamp,
}

impl Instr {
    /// How many operands the instruction pops, and how many values it pushes.
    pub(crate) fn arity(self) -> (usize, usize) {
        match self {
            Instr::Const(_) | Instr::Slot(_) => (0, 1),
            Instr::Neg | Instr::Call1(_) => (1, 1),
            Instr::Call2(_) => (2, 1),
            Instr::Select | Instr::Clamp => (3, 1),
        }
    }
}

/// `Select` or `Clamp` on three values.
pub(crate) fn ternary(instr: Instr, a: f64, b: f64, c: f64) -> f64 {
    if instr == Instr::Select {
        if a != 0.0 {
            b
        } else {
            c
        }
    } else {
        a.max(b).min(c)
    }
}

/// Folds sub-programs that read no slot into constants.
pub(crate) fn fold_constants(code: Vec<Instr>) -> Vec<Instr> {
    let mut out: Vec<Instr> = Vec::with_capacity(code.len());
    for instr in code {
        let n = out.len();
        match instr {
            Instr::Neg | Instr::Call1(_) => {
                if let Some(Instr::Const(c)) = out.last_mut() {
                    *c = match instr {
                        Instr::Call1(f) => f.apply(*c),
                        _ => -*c,
                    };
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
                    out.push(Instr::Const(ternary(instr, a, b, c)));
                    continue;
                }
            }
            _ => {}
        }
        out.push(instr);
    }
    out
}

/// Serde for an `f64` that may be non-finite: a JSON number, or the strings
/// `"inf"`, `"-inf"`, `"nan"`.
mod number {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Num(f64),
        Text(String),
    }

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f64(*v)
        } else if v.is_nan() {
            s.serialize_str("nan")
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else {
            s.serialize_str("-inf")
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Repr::deserialize(d)? {
            Repr::Num(v) => Ok(v),
            Repr::Text(t) => match t.as_str() {
                "inf" => Ok(f64::INFINITY),
                "-inf" => Ok(f64::NEG_INFINITY),
                "nan" => Ok(f64::NAN),
                other => Err(serde::de::Error::custom(format!(
                    "`{other}` is not a number (a constant is a JSON number, \"inf\", \"-inf\" or \"nan\")"
                ))),
            },
        }
    }
}
