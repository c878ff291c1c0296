//! `lpv-expr`: the arithmetic expressions of lpvkit's files — design files
//! (scheduling parameters and matrix entries), scenarios (references and
//! forces over time) and the controller file's scheduling functions.
//!
//! Expressions are written in evalexpr syntax (`"C21 * qd1"`,
//! `"2*phi2/phi1"`, `"math::sin(q2)^2"`, `"if(t < 5, 1, -1)"`). They are
//! parsed once, at load time, with [`evalexpr::build_operator_tree`], and the
//! operator tree (walked through `Node::operator()` / `Node::children()`) is
//! lowered to a short postfix program over `f64` slots. Evaluating that
//! program allocates nothing: it runs on a fixed-size stack array, which is
//! what the 10 ms control step and the simulator's plant step need.
//!
//! Semantics differ from evalexpr's own evaluator in one deliberate way: all
//! arithmetic is in `f64`, so `1/2` is `0.5` (evalexpr would do integer
//! division on two integer literals).
//!
//! Two [`Dialect`]s:
//! - [`Dialect::Arithmetic`] (design and controller files): `+ - * / % ^`,
//!   unary `-`, parentheses, the constant `pi`, and the functions `sin cos tan
//!   asin acos atan sinh cosh tanh asinh acosh atanh exp exp2 ln log2 log10
//!   sqrt cbrt abs floor ceil round signum` (one argument) and `atan2 pow
//!   hypot log(x, base)` (two), `min max` (one or more), each with or without
//!   the `math::` prefix evalexpr uses. Comparisons, booleans, strings,
//!   assignments and `;` chains are rejected with an error naming the
//!   operator.
//! - [`Dialect::Logic`] (scenarios): the same, and the comparisons `< <= > >=
//!   == !=`, `&&`, `||`, `!`, `true`/`false` (true = 1, false = 0; any
//!   non-zero number is true), `if(cond, a, b)` (both branches are evaluated,
//!   the result is selected) and `clamp(x, lo, hi)`.
//!
//! Syntax errors carry the 1-based character column in the expression. They
//! are found by a small token checker that runs before evalexpr, because
//! evalexpr's own errors carry no position (and it accepts `1 +` or `a b`).

mod lower;
mod ops;
mod syntax;

use evalexpr::DefaultNumericTypes;
use ops::{fold_constants, ternary, Instr, F2};
use serde::{Deserialize, Serialize};
use std::fmt;

/// Deepest evaluation stack an expression may need.
pub const MAX_STACK: usize = 64;

/// Longest expression accepted, in characters. Parsing and lowering recurse
/// over the operator tree, whose depth grows with the length (`q1+q1+…`), so
/// the length is bounded to keep the recursion far from any thread's stack.
pub const MAX_LEN: usize = 4096;

/// The end of the unsigned number literal that starts at `i` of a text whose
/// `k`-th character is `at(k)` (`None` past the end): digits and `.`, then an
/// exponent `e`/`E`, an optional sign and digits, kept only if it has digits
/// (so `2 eV` or `3em` end before the `e`). Shared by the expressions' token
/// checker and the design files' quantities (`"-75 deg"`, lpv-model's
/// units): one reading of a number for both.
pub fn number_end(at: impl Fn(usize) -> Option<char>, mut i: usize) -> usize {
    while at(i).is_some_and(|c| c.is_ascii_digit() || c == '.') {
        i += 1;
    }
    if matches!(at(i), Some('e' | 'E')) {
        let mut j = i + 1;
        if matches!(at(j), Some('+' | '-')) {
            j += 1;
        }
        let digits = j;
        while at(j).is_some_and(|c| c.is_ascii_digit()) {
            j += 1;
        }
        if j > digits {
            i = j;
        }
    }
    i
}

/// Why an expression was rejected; `column` is 1-based, in characters.
#[derive(Debug, Clone, PartialEq)]
pub struct ExprError {
    /// 1-based character column of the fault in the expression.
    pub column: usize,
    /// What is wrong, one sentence.
    pub message: String,
}

impl fmt::Display for ExprError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (column {})", self.message, self.column)
    }
}

impl std::error::Error for ExprError {}

/// Which operators and functions an expression may use (see the crate docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dialect {
    /// Arithmetic over numbers: design and controller files.
    Arithmetic,
    /// Arithmetic, comparisons, `&& || !`, `if` and `clamp`: scenarios.
    Logic,
}

impl Dialect {
    /// What an expression of this dialect is, for error messages.
    fn what(self) -> &'static str {
        match self {
            Dialect::Arithmetic => {
                "an expression here is arithmetic over numbers (+ - * / % ^ and functions)"
            }
            Dialect::Logic => {
                "an expression here is arithmetic over numbers (+ - * / % ^, comparisons, && || !, functions)"
            }
        }
    }

    /// The known functions, for error messages.
    fn functions(self) -> &'static str {
        match self {
            Dialect::Arithmetic => "sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp exp2 ln log log2 log10 sqrt cbrt abs floor ceil round signum pow hypot min max",
            Dialect::Logic => "sin cos tan asin acos atan atan2 sinh cosh tanh asinh acosh atanh exp exp2 ln log log2 log10 sqrt cbrt abs floor ceil round signum pow hypot min max clamp if",
        }
    }
}

/// What a name in an expression stands for, as the caller's resolver says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Operand {
    /// Read slot `i` of the slice given to [`Expr::eval`].
    Slot(usize),
    /// A constant, folded at compile time.
    Const(f64),
}

/// A compiled expression: evaluates over a slice of `f64` slots, no allocation.
///
/// Serialises as `{"source": "...", "code": [...]}`: the text as written and
/// the compiled postfix program (see the crate docs), so that a run-time file
/// (controller.json) carries the program itself and loading it needs no
/// parser. Deserialising checks the program: every instruction finds its
/// operands on the stack, it leaves exactly one value, and it needs at most
/// [`MAX_STACK`] stack slots. Slot indices are checked by the reader against
/// its slot table (an index beyond it evaluates to NaN, never panics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ExprRepr")]
pub struct Expr {
    source: String,
    code: Vec<Instr>,
}

/// The serialised form of [`Expr`], checked by `TryFrom`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ExprRepr {
    source: String,
    code: Vec<Instr>,
}

impl TryFrom<ExprRepr> for Expr {
    type Error = String;

    fn try_from(r: ExprRepr) -> Result<Expr, String> {
        let mut depth = 0usize;
        let mut max = 0usize;
        for (k, i) in r.code.iter().enumerate() {
            let (need, push) = i.arity();
            if depth < need {
                return Err(format!(
                    "expression `{}`: instruction {k} needs {need} operand(s), the stack holds {depth}",
                    r.source
                ));
            }
            depth = depth - need + push;
            max = max.max(depth);
            if max > MAX_STACK {
                return Err(format!(
                    "expression `{}` needs more than {MAX_STACK} stack slots",
                    r.source
                ));
            }
        }
        if depth != 1 {
            return Err(format!(
                "expression `{}`: the program leaves {depth} values on the stack, not 1",
                r.source
            ));
        }
        Ok(Expr {
            source: r.source,
            code: r.code,
        })
    }
}

impl Expr {
    /// Parses and compiles `source` in [`Dialect::Arithmetic`]. `resolve`
    /// maps a variable name to its slot index, or explains why the name is
    /// not available.
    pub fn compile(
        source: &str,
        resolve: &mut dyn FnMut(&str) -> Result<usize, String>,
    ) -> Result<Expr, ExprError> {
        Expr::compile_in(source, Dialect::Arithmetic, &mut |name| {
            resolve(name).map(Operand::Slot)
        })
    }

    /// Parses and compiles `source` in `dialect`. `resolve` maps a variable
    /// name (other than `pi`) to a slot or a constant, or explains why the
    /// name is not available; the error names the column of the name's first
    /// occurrence.
    pub fn compile_in(
        source: &str,
        dialect: Dialect,
        resolve: &mut dyn FnMut(&str) -> Result<Operand, String>,
    ) -> Result<Expr, ExprError> {
        if source.chars().count() > MAX_LEN {
            return Err(ExprError {
                column: MAX_LEN + 1,
                message: format!("expression longer than {MAX_LEN} characters"),
            });
        }
        let tokens = syntax::tokenize(source, dialect)?;
        syntax::check_syntax(source, &tokens, dialect)?;
        let tree = evalexpr::build_operator_tree::<DefaultNumericTypes>(source).map_err(|e| {
            ExprError {
                column: 1,
                message: format!("evalexpr rejects the expression: {e}"),
            }
        })?;
        let mut lower = lower::Lowering {
            tokens: &tokens,
            dialect,
            resolve,
            code: Vec::new(),
        };
        lower.node(&tree)?;
        let code = fold_constants(lower.code);
        let expr = Expr {
            source: source.to_string(),
            code,
        };
        if expr.stack_depth() > MAX_STACK {
            return Err(ExprError {
                column: 1,
                message: format!(
                    "expression too deeply nested (needs more than {MAX_STACK} stack slots)"
                ),
            });
        }
        Ok(expr)
    }

    /// A constant expression (no slots).
    pub fn constant(value: f64) -> Expr {
        Expr {
            source: format!("{value:e}"),
            code: vec![Instr::Const(value)],
        }
    }

    /// A single slot read.
    pub fn slot(index: usize, name: &str) -> Expr {
        Expr {
            source: name.to_string(),
            code: vec![Instr::Slot(index)],
        }
    }

    /// The affine combination `c0 + Σ cᵢ·eᵢ` of compiled expressions over the
    /// same slots, labelled `source` (used by the parameter reduction). The
    /// stack need is one more than the deepest term's.
    pub fn affine(c0: f64, terms: &[(f64, &Expr)], source: String) -> Expr {
        let mut code = vec![Instr::Const(c0)];
        for (c, e) in terms {
            code.extend_from_slice(&e.code);
            code.push(Instr::Const(*c));
            code.push(Instr::Call2(F2::Mul));
            code.push(Instr::Call2(F2::Add));
        }
        Expr {
            source,
            code: fold_constants(code),
        }
    }

    /// The expression as written.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The value if the expression reads no slot (after constant folding).
    pub fn as_constant(&self) -> Option<f64> {
        match self.code.as_slice() {
            [Instr::Const(c)] => Some(*c),
            _ => None,
        }
    }

    /// The length of the compiled program, in instructions.
    pub fn len(&self) -> usize {
        self.code.len()
    }

    /// Whether the program is empty (never true for a compiled expression).
    pub fn is_empty(&self) -> bool {
        self.code.is_empty()
    }

    /// Slot indices the expression reads (with repetitions, in program order).
    pub fn slots(&self) -> impl Iterator<Item = usize> + '_ {
        self.code.iter().filter_map(|i| match i {
            Instr::Slot(s) => Some(*s),
            _ => None,
        })
    }

    fn stack_depth(&self) -> usize {
        let (mut d, mut m) = (0usize, 0usize);
        for i in &self.code {
            let (need, push) = i.arity();
            d = d.saturating_sub(need) + push;
            m = m.max(d);
        }
        m
    }

    /// Evaluates over `slots`. Does not allocate. A slot index beyond
    /// `slots.len()` reads NaN (it cannot happen for slots handed out by the
    /// resolver of [`Expr::compile`] when `slots` is that table).
    pub fn eval(&self, slots: &[f64]) -> f64 {
        let mut stack = [0.0f64; MAX_STACK];
        let mut sp = 0usize;
        for instr in &self.code {
            match *instr {
                Instr::Const(c) => {
                    stack[sp] = c;
                    sp += 1;
                }
                Instr::Slot(s) => {
                    stack[sp] = slots.get(s).copied().unwrap_or(f64::NAN);
                    sp += 1;
                }
                Instr::Neg => stack[sp - 1] = -stack[sp - 1],
                Instr::Call1(f) => stack[sp - 1] = f.apply(stack[sp - 1]),
                Instr::Call2(f) => {
                    sp -= 1;
                    stack[sp - 1] = f.apply(stack[sp - 1], stack[sp]);
                }
                Instr::Select | Instr::Clamp => {
                    sp -= 2;
                    stack[sp - 1] = ternary(*instr, stack[sp - 1], stack[sp], stack[sp + 1]);
                }
            }
        }
        if sp == 1 {
            stack[0]
        } else {
            f64::NAN
        }
    }
}

#[cfg(test)]
mod tests;
