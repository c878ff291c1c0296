//! A token checker that runs before evalexpr: evalexpr's own errors carry no
//! position, and it accepts `1 +` or `a b`. The checker gives every syntax
//! error the 1-based character column of its fault.

use crate::{Dialect, ExprError};

#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Tok {
    Num,
    Ident(String),
    /// A binary operator of the dialect (`+ - * / % ^`, with
    /// [`Dialect::Logic`] also `< <= > >= == != && ||`).
    Bin(String),
    /// `!`, [`Dialect::Logic`] only.
    Not,
    LParen,
    RParen,
    Comma,
    /// An operator the dialect does not support.
    Other(String),
}

#[derive(Debug, Clone)]
pub(crate) struct Token {
    pub(crate) tok: Tok,
    pub(crate) column: usize,
}

const TWO_CHAR: [&str; 12] = [
    "==", "!=", "<=", ">=", "&&", "||", "+=", "-=", "*=", "/=", "%=", "^=",
];
const LOGIC: [&str; 8] = ["<", "<=", ">", ">=", "==", "!=", "&&", "||"];

pub(crate) fn tokenize(src: &str, dialect: Dialect) -> Result<Vec<Token>, ExprError> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let column = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            i = crate::number_end(|k| chars.get(k).copied(), i);
            out.push(Token {
                tok: Tok::Num,
                column,
            });
            continue;
        }
        if c.is_alphabetic() || c == '_' {
            let start = i;
            while i < chars.len()
                && (chars[i].is_alphanumeric()
                    || chars[i] == '_'
                    || chars[i] == '.'
                    || (chars[i] == ':' && chars.get(i + 1) == Some(&':')))
            {
                i += if chars[i] == ':' { 2 } else { 1 };
            }
            out.push(Token {
                tok: Tok::Ident(chars[start..i].iter().collect()),
                column,
            });
            continue;
        }
        let two: String = chars[i..(i + 2).min(chars.len())].iter().collect();
        let tok = match c {
            '+' | '-' | '*' | '/' | '%' | '^'
                if !matches!(two.as_str(), "+=" | "-=" | "*=" | "/=" | "%=" | "^=") =>
            {
                Tok::Bin(c.to_string())
            }
            '(' => Tok::LParen,
            ')' => Tok::RParen,
            ',' => Tok::Comma,
            _ => {
                let op = if TWO_CHAR.contains(&two.as_str()) {
                    i += 1;
                    two
                } else {
                    c.to_string()
                };
                if !matches!(
                    c,
                    '=' | '!' | '<' | '>' | '&' | '|' | ';' | '+' | '-' | '*' | '/' | '%' | '^'
                ) {
                    return Err(ExprError {
                        column,
                        message: format!("unexpected character `{c}`"),
                    });
                }
                match dialect {
                    Dialect::Logic if LOGIC.contains(&op.as_str()) => Tok::Bin(op),
                    Dialect::Logic if op == "!" => Tok::Not,
                    _ => Tok::Other(op),
                }
            }
        };
        i += 1;
        out.push(Token { tok, column });
    }
    Ok(out)
}

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num => "a number".into(),
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Bin(s) | Tok::Other(s) => format!("`{s}`"),
        Tok::Not => "`!`".into(),
        Tok::LParen => "`(`".into(),
        Tok::RParen => "`)`".into(),
        Tok::Comma => "`,`".into(),
    }
}

/// Checks the token sequence: operands and operators alternate, parentheses
/// balance, commas only inside function calls.
pub(crate) fn check_syntax(src: &str, tokens: &[Token], dialect: Dialect) -> Result<(), ExprError> {
    let end_column = src.chars().count() + 1;
    if tokens.is_empty() {
        return Err(ExprError {
            column: 1,
            message: "empty expression".into(),
        });
    }
    let unsupported = |t: &Token, op: &str| ExprError {
        column: t.column,
        message: format!("operator `{op}` is not supported: {}", dialect.what()),
    };
    // Stack of open parentheses: (column, is_function_call).
    let mut parens: Vec<(usize, bool)> = Vec::new();
    let mut expect_operand = true;
    for (k, t) in tokens.iter().enumerate() {
        if expect_operand {
            match &t.tok {
                Tok::Num => expect_operand = false,
                Tok::Ident(_) => {
                    if matches!(tokens.get(k + 1).map(|n| &n.tok), Some(Tok::LParen)) {
                        if matches!(tokens.get(k + 2).map(|n| &n.tok), Some(Tok::RParen)) {
                            return Err(ExprError {
                                column: t.column,
                                message: format!(
                                    "function {} called without arguments",
                                    describe(&t.tok)
                                ),
                            });
                        }
                        // The `(` that follows is consumed as a call parenthesis.
                    } else {
                        expect_operand = false;
                    }
                }
                Tok::LParen => {
                    let is_call = k > 0 && matches!(tokens[k - 1].tok, Tok::Ident(_));
                    parens.push((t.column, is_call));
                }
                Tok::Not => {}
                Tok::Bin(op) if op == "-" => {}
                Tok::Other(op) => return Err(unsupported(t, op)),
                other => {
                    return Err(ExprError {
                        column: t.column,
                        message: format!(
                            "expected a number, a name or `(`, found {}",
                            describe(other)
                        ),
                    })
                }
            }
        } else {
            match &t.tok {
                Tok::Bin(_) => expect_operand = true,
                Tok::RParen => {
                    if parens.pop().is_none() {
                        return Err(ExprError {
                            column: t.column,
                            message: "unmatched `)`".into(),
                        });
                    }
                }
                Tok::Comma => {
                    if !parens.last().is_some_and(|p| p.1) {
                        return Err(ExprError {
                            column: t.column,
                            message: "`,` outside the argument list of a function call".into(),
                        });
                    }
                    expect_operand = true;
                }
                Tok::Other(op) => return Err(unsupported(t, op)),
                other => {
                    return Err(ExprError {
                        column: t.column,
                        message: format!("missing operator before {}", describe(other)),
                    })
                }
            }
        }
    }
    if expect_operand {
        return Err(ExprError {
            column: end_column,
            message: "expression ends where an operand is expected".into(),
        });
    }
    if let Some((column, _)) = parens.last() {
        return Err(ExprError {
            column: *column,
            message: "unmatched `(`".into(),
        });
    }
    Ok(())
}
