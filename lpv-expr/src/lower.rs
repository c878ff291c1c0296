//! Lowering of evalexpr's operator tree to the postfix program.

use crate::ops::{truth, Instr, F1, F2};
use crate::syntax::{Tok, Token};
use crate::{Dialect, ExprError, Operand};
use evalexpr::{DefaultNumericTypes, Node, Operator, Value};

type Tree = Node<DefaultNumericTypes>;

pub(crate) struct Lowering<'a> {
    pub(crate) tokens: &'a [Token],
    pub(crate) dialect: Dialect,
    pub(crate) resolve: &'a mut dyn FnMut(&str) -> Result<Operand, String>,
    pub(crate) code: Vec<Instr>,
}

impl Lowering<'_> {
    fn column_of(&self, ident: &str) -> usize {
        self.tokens
            .iter()
            .find(|t| matches!(&t.tok, Tok::Ident(s) if s == ident))
            .map_or(1, |t| t.column)
    }

    fn err(&self, ident: Option<&str>, message: String) -> ExprError {
        ExprError {
            column: ident.map_or(1, |i| self.column_of(i)),
            message,
        }
    }

    fn binary(&self, op: &Operator<DefaultNumericTypes>) -> Option<F2> {
        let arithmetic = match op {
            Operator::Add => Some(F2::Add),
            Operator::Sub => Some(F2::Sub),
            Operator::Mul => Some(F2::Mul),
            Operator::Div => Some(F2::Div),
            Operator::Mod => Some(F2::Rem),
            Operator::Exp => Some(F2::Pow),
            _ => None,
        };
        if arithmetic.is_some() || self.dialect == Dialect::Arithmetic {
            return arithmetic;
        }
        match op {
            Operator::Lt => Some(F2::Lt),
            Operator::Leq => Some(F2::Le),
            Operator::Gt => Some(F2::Gt),
            Operator::Geq => Some(F2::Ge),
            Operator::Eq => Some(F2::Eq),
            Operator::Neq => Some(F2::Ne),
            Operator::And => Some(F2::And),
            Operator::Or => Some(F2::Or),
            _ => None,
        }
    }

    pub(crate) fn node(&mut self, node: &Tree) -> Result<(), ExprError> {
        let ch = node.children();
        if let Some(op) = self.binary(node.operator()) {
            if ch.len() != 2 {
                return Err(self.err(
                    None,
                    format!("operator `{}` needs two operands", node.operator()),
                ));
            }
            self.node(&ch[0])?;
            self.node(&ch[1])?;
            self.code.push(Instr::Call2(op));
            return Ok(());
        }
        let logic = self.dialect == Dialect::Logic;
        match node.operator() {
            Operator::RootNode => match ch {
                [one] => self.node(one),
                [] => Err(self.err(None, "empty parentheses".into())),
                _ => Err(self.err(None, "several values where one is expected".into())),
            },
            Operator::Neg => {
                if ch.len() != 1 {
                    return Err(self.err(None, "unary `-` needs one operand".into()));
                }
                self.node(&ch[0])?;
                self.code.push(Instr::Neg);
                Ok(())
            }
            Operator::Not if logic => {
                if ch.len() != 1 {
                    return Err(self.err(None, "unary `!` needs one operand".into()));
                }
                self.node(&ch[0])?;
                self.code.push(Instr::Call1(F1::Not));
                Ok(())
            }
            Operator::Const { value } => {
                let v = match value {
                    Value::Float(f) => *f,
                    Value::Int(i) => *i as f64,
                    Value::Boolean(x) if logic => truth(*x),
                    other => {
                        return Err(self.err(None, format!("constant `{other}` is not a number")))
                    }
                };
                self.code.push(Instr::Const(v));
                Ok(())
            }
            Operator::VariableIdentifierRead { identifier } => {
                if identifier == "pi" {
                    self.code.push(Instr::Const(std::f64::consts::PI));
                    return Ok(());
                }
                match (self.resolve)(identifier) {
                    Ok(Operand::Slot(slot)) => {
                        self.code.push(Instr::Slot(slot));
                        Ok(())
                    }
                    Ok(Operand::Const(v)) => {
                        self.code.push(Instr::Const(v));
                        Ok(())
                    }
                    Err(why) => Err(self.err(Some(identifier), why)),
                }
            }
            Operator::FunctionIdentifier { identifier } => self.call(identifier, ch),
            Operator::Tuple => Err(self.err(None, "a tuple `(a, b)` is not a number".into())),
            other => Err(self.err(
                None,
                format!(
                    "operator `{other}` is not supported: {}",
                    self.dialect.what()
                ),
            )),
        }
    }

    fn call(&mut self, name: &str, ch: &[Tree]) -> Result<(), ExprError> {
        // The argument is a RootNode holding either one expression or a Tuple.
        let mut args: Vec<&Tree> = Vec::new();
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
        let want = |n: usize| -> Result<(), ExprError> {
            if args.len() == n {
                Ok(())
            } else {
                Err(self.err(
                    Some(name),
                    format!(
                        "function `{name}` takes {n} argument{}, got {}",
                        if n == 1 { "" } else { "s" },
                        args.len()
                    ),
                ))
            }
        };
        if let Some(f) = F1::named(short) {
            want(1)?;
            self.node(args[0])?;
            self.code.push(Instr::Call1(f));
            return Ok(());
        }
        let logic = self.dialect == Dialect::Logic;
        let (f2, variadic) = match short {
            "atan2" => (F2::Atan2, false),
            "pow" => (F2::Pow, false),
            "hypot" => (F2::Hypot, false),
            "log" => (F2::Log, false),
            "min" => (F2::Min, true),
            "max" => (F2::Max, true),
            "if" | "clamp" if logic => {
                want(3)?;
                for a in &args {
                    self.node(a)?;
                }
                self.code.push(if short == "if" {
                    Instr::Select
                } else {
                    Instr::Clamp
                });
                return Ok(());
            }
            _ => {
                return Err(self.err(
                    Some(name),
                    format!(
                        "unknown function `{name}` (known: {})",
                        self.dialect.functions()
                    ),
                ))
            }
        };
        if variadic {
            if args.is_empty() {
                return Err(self.err(
                    Some(name),
                    format!("function `{name}` needs at least 1 argument"),
                ));
            }
            self.node(args[0])?;
            for a in &args[1..] {
                self.node(a)?;
                self.code.push(Instr::Call2(f2));
            }
            return Ok(());
        }
        want(2)?;
        self.node(args[0])?;
        self.node(args[1])?;
        self.code.push(Instr::Call2(f2));
        Ok(())
    }
}
