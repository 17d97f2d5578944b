//! User formulas: parsed with `evalexpr`, then compiled into a small numeric tree whose
//! variables are slots, so a formula is checked once (syntax, unknown names, with the column
//! where the problem is) and evaluated fast (no string look-ups per row).

use crate::error::{Error, Result};
use evalexpr::{DefaultNumericTypes, EvalexprError, Node, Operator, Value};

/// A parsed formula: its text, a numeric expression tree, and the names it reads.
#[derive(Debug, Clone)]
pub struct Formula {
    /// The formula as written.
    pub text: String,
    /// The names it reads (columns, parameters, observables), in order of first use.
    pub names: Vec<String>,
    expr: Expr,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Fun {
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    Tanh,
    Sin,
    Cos,
    Tan,
    Atan,
    Min,
    Max,
    Pow,
    If,
}

impl Fun {
    fn parse(name: &str) -> Option<(Fun, usize)> {
        let n = name.strip_prefix("math::").unwrap_or(name);
        Some(match n {
            "exp" => (Fun::Exp, 1),
            "ln" | "log" => (Fun::Ln, 1),
            "log10" => (Fun::Log10, 1),
            "sqrt" => (Fun::Sqrt, 1),
            "abs" => (Fun::Abs, 1),
            "tanh" => (Fun::Tanh, 1),
            "sin" => (Fun::Sin, 1),
            "cos" => (Fun::Cos, 1),
            "tan" => (Fun::Tan, 1),
            "atan" => (Fun::Atan, 1),
            "min" => (Fun::Min, 2),
            "max" => (Fun::Max, 2),
            "pow" => (Fun::Pow, 2),
            "if" => (Fun::If, 3),
            _ => return None,
        })
    }
}

/// The functions a formula may call (also accepted with a `math::` prefix).
/// The constants `pi` and `e` are names every formula knows.
pub const FUNCTIONS: &str = "exp, ln, log10, sqrt, abs, tanh, sin, cos, tan, atan, min(a,b), \
                             max(a,b), pow(a,b), if(cond,a,b)";

#[derive(Debug, Clone, Copy, PartialEq)]
enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Pow,
    Gt,
    Lt,
    Ge,
    Le,
    Eq,
    Ne,
    And,
    Or,
}

#[derive(Debug, Clone)]
enum Expr {
    Const(f64),
    Var(usize),
    Neg(Box<Expr>),
    Not(Box<Expr>),
    Bin(Bin, Box<Expr>, Box<Expr>),
    Call(Fun, Vec<Expr>),
}

fn b(x: bool) -> f64 {
    if x {
        1.0
    } else {
        0.0
    }
}

impl Expr {
    fn eval(&self, v: &[f64]) -> f64 {
        match self {
            Expr::Const(c) => *c,
            Expr::Var(i) => v[*i],
            Expr::Neg(a) => -a.eval(v),
            Expr::Not(a) => b(a.eval(v) == 0.0),
            Expr::Bin(op, l, r) => {
                let (x, y) = (l.eval(v), r.eval(v));
                match op {
                    Bin::Add => x + y,
                    Bin::Sub => x - y,
                    Bin::Mul => x * y,
                    Bin::Div => x / y,
                    Bin::Rem => x % y,
                    Bin::Pow => x.powf(y),
                    Bin::Gt => b(x > y),
                    Bin::Lt => b(x < y),
                    Bin::Ge => b(x >= y),
                    Bin::Le => b(x <= y),
                    Bin::Eq => b(x == y),
                    Bin::Ne => b(x != y),
                    Bin::And => b(x != 0.0 && y != 0.0),
                    Bin::Or => b(x != 0.0 || y != 0.0),
                }
            }
            Expr::Call(f, a) => {
                let x = a[0].eval(v);
                match f {
                    Fun::Exp => x.exp(),
                    Fun::Ln => x.ln(),
                    Fun::Log10 => x.log10(),
                    Fun::Sqrt => x.sqrt(),
                    Fun::Abs => x.abs(),
                    Fun::Tanh => x.tanh(),
                    Fun::Sin => x.sin(),
                    Fun::Cos => x.cos(),
                    Fun::Tan => x.tan(),
                    Fun::Atan => x.atan(),
                    Fun::Min => x.min(a[1].eval(v)),
                    Fun::Max => x.max(a[1].eval(v)),
                    Fun::Pow => x.powf(a[1].eval(v)),
                    Fun::If => {
                        if x != 0.0 {
                            a[1].eval(v)
                        } else {
                            a[2].eval(v)
                        }
                    }
                }
            }
        }
    }
}

/// Longest formula accepted, characters.
pub const MAX_FORMULA_CHARS: usize = 2000;
/// Deepest parenthesis nesting accepted.
pub const MAX_FORMULA_NESTING: usize = 32;

impl Formula {
    /// Parses `text`. `key` names where it came from (e.g. `effects.toml: effect.temp.factor`)
    /// and starts every error message.
    pub fn parse(text: &str, key: &str) -> Result<Formula> {
        let err = |msg: String| Error::param(key, format!("formula `{text}`: {msg}"));
        if text.trim().is_empty() {
            return Err(err("is empty".into()));
        }
        // The parser, the compiler and the evaluator recurse over the tree: bounded depth and
        // size keep a hostile formula from overflowing the stack.
        let n = text.chars().count();
        if n > MAX_FORMULA_CHARS {
            let head: String = text.chars().take(40).collect();
            return Err(Error::param(
                key,
                format!(
                    "formula `{head}…` is {n} characters long, above the limit of \
                     {MAX_FORMULA_CHARS}"
                ),
            ));
        }
        let mut depth = 0usize;
        for (col, c) in text.chars().enumerate() {
            match c {
                '(' => depth += 1,
                ')' => depth = depth.saturating_sub(1),
                _ => {}
            }
            if depth > MAX_FORMULA_NESTING {
                return Err(Error::param(
                    key,
                    format!(
                        "formula nests parentheses deeper than {MAX_FORMULA_NESTING} levels \
                         (at column {})",
                        col + 1
                    ),
                ));
            }
        }
        if let Some((col, tok, msg)) = lint_tokens(text) {
            return Err(err(format!(
                "syntax error at column {col} (`{tok}`): {msg}"
            )));
        }
        let node = match evalexpr::build_operator_tree::<DefaultNumericTypes>(text) {
            Ok(n) => n,
            Err(e) => {
                let (col, tok) = locate_syntax_error(text);
                let near = if tok.is_empty() {
                    "at the end".to_string()
                } else {
                    format!("at column {col} (`{tok}`)")
                };
                return Err(err(format!("syntax error {near}: {}", describe(&e))));
            }
        };
        let mut names = Vec::new();
        let expr = compile(&node, &mut names, text).map_err(err)?;
        Ok(Formula {
            text: text.to_string(),
            names,
            expr,
        })
    }

    /// The 1-based column of the first whole-word occurrence of `name` in the formula.
    pub fn column_of(&self, name: &str) -> Option<usize> {
        find_word(&self.text, name).map(|b| self.text[..b].chars().count() + 1)
    }

    /// Evaluates with `values[i]` the value of `names[i]`.
    ///
    /// # Panics
    /// When `values` is shorter than `names`.
    pub fn eval(&self, values: &[f64]) -> f64 {
        assert!(values.len() >= self.names.len());
        self.expr.eval(values)
    }
}

fn describe(e: &EvalexprError) -> String {
    match e {
        EvalexprError::UnmatchedLBrace => "unmatched `(`".into(),
        EvalexprError::UnmatchedRBrace => "unmatched `)`".into(),
        EvalexprError::WrongOperatorArgumentAmount { .. } => "an operator lacks an operand".into(),
        EvalexprError::AppendedToLeafNode | EvalexprError::PrecedenceViolation => {
            "two values without an operator between them".into()
        }
        EvalexprError::UnmatchedPartialToken { .. } => "unknown operator".into(),
        other => other.to_string(),
    }
}

/// True when an error on a prefix could still be fixed by what follows (an operand or a `)`).
fn incomplete(e: &EvalexprError) -> bool {
    matches!(
        e,
        EvalexprError::UnmatchedLBrace
            | EvalexprError::WrongOperatorArgumentAmount { .. }
            | EvalexprError::WrongFunctionArgumentAmount { .. }
    )
}

fn token_starts(text: &str) -> Vec<usize> {
    #[derive(PartialEq, Clone, Copy)]
    enum C {
        Word,
        Op,
        Paren,
        Space,
    }
    let class = |c: char| {
        if c.is_alphanumeric() || c == '_' || c == '.' || c == ':' {
            C::Word
        } else if c.is_whitespace() {
            C::Space
        } else if c == '(' || c == ')' || c == ',' {
            C::Paren
        } else {
            C::Op
        }
    };
    let mut out = Vec::new();
    let mut prev = C::Space;
    for (i, c) in text.char_indices() {
        let k = class(c);
        if k != C::Space && (k != prev || k == C::Paren) {
            out.push(i);
        }
        prev = k;
    }
    out
}

/// Catches the common slips before evalexpr sees them, with their position: an operator
/// without an operand, two values without an operator.
fn lint_tokens(text: &str) -> Option<(usize, String, &'static str)> {
    #[derive(PartialEq, Clone, Copy)]
    enum K {
        Val,
        Op,
        Open,
        Close,
        Comma,
    }
    let starts = token_starts(text);
    let toks: Vec<(usize, &str, K)> = starts
        .iter()
        .enumerate()
        .map(|(k, &s)| {
            let end = starts.get(k + 1).copied().unwrap_or(text.len());
            let t = text[s..end].trim();
            let kind = match t {
                "(" => K::Open,
                ")" => K::Close,
                "," => K::Comma,
                _ if t.starts_with(|c: char| c.is_alphanumeric() || c == '_' || c == '.') => K::Val,
                _ => K::Op,
            };
            (text[..s].chars().count() + 1, t, kind)
        })
        .collect();
    let unary = |t: &str| t == "-" || t == "!";
    for (i, &(col, t, k)) in toks.iter().enumerate() {
        let prev = if i == 0 { None } else { Some(toks[i - 1].2) };
        let next = toks.get(i + 1).map(|x| x.2);
        match k {
            K::Op if !unary(t) && matches!(prev, None | Some(K::Op | K::Open | K::Comma)) => {
                return Some((col, t.into(), "operator without a left operand"))
            }
            K::Op if matches!(next, None | Some(K::Close | K::Comma)) => {
                return Some((col, t.into(), "operator without a right operand"))
            }
            K::Val | K::Open if prev == Some(K::Close) => {
                return Some((col, t.into(), "two values without an operator between them"))
            }
            K::Val if prev == Some(K::Val) => {
                return Some((col, t.into(), "two values without an operator between them"))
            }
            _ => {}
        }
    }
    None
}

/// Finds the token where parsing first fails for good: the first prefix (cut at token ends)
/// whose error no continuation could repair. Returns its 1-based column and text, or
/// `(len+1, "")` when the formula only ends too early.
fn locate_syntax_error(text: &str) -> (usize, String) {
    let starts = token_starts(text);
    for (k, &s) in starts.iter().enumerate() {
        let end = starts.get(k + 1).copied().unwrap_or(text.len());
        let prefix = text[..end].trim_end();
        match evalexpr::build_operator_tree::<DefaultNumericTypes>(prefix) {
            Ok(_) => {}
            Err(e) if incomplete(&e) => {}
            Err(_) => {
                let tok = text[s..end].trim().to_string();
                return (text[..s].chars().count() + 1, tok);
            }
        }
    }
    (text.chars().count() + 1, String::new())
}

fn find_word(text: &str, name: &str) -> Option<usize> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let mut from = 0;
    while let Some(p) = text[from..].find(name) {
        let at = from + p;
        let before = text[..at].chars().next_back().is_none_or(|c| !is_word(c));
        let after = text[at + name.len()..]
            .chars()
            .next()
            .is_none_or(|c| !is_word(c));
        if before && after {
            return Some(at);
        }
        from = at + name.len();
    }
    None
}

fn compile(
    n: &Node<DefaultNumericTypes>,
    names: &mut Vec<String>,
    text: &str,
) -> std::result::Result<Expr, String> {
    let kids = n.children();
    let one = |names: &mut Vec<String>| -> std::result::Result<Box<Expr>, String> {
        match kids {
            [a] => Ok(Box::new(compile(a, names, text)?)),
            _ => Err("an operator lacks an operand".into()),
        }
    };
    let bin = |op: Bin, names: &mut Vec<String>| -> std::result::Result<Expr, String> {
        match kids {
            [a, c] => Ok(Expr::Bin(
                op,
                Box::new(compile(a, names, text)?),
                Box::new(compile(c, names, text)?),
            )),
            _ => Err("an operator lacks an operand".into()),
        }
    };
    Ok(match n.operator() {
        Operator::RootNode => match kids {
            [a] => compile(a, names, text)?,
            [] => return Err("empty parentheses".into()),
            _ => return Err("more than one value".into()),
        },
        Operator::Add => bin(Bin::Add, names)?,
        Operator::Sub => bin(Bin::Sub, names)?,
        Operator::Mul => bin(Bin::Mul, names)?,
        Operator::Div => bin(Bin::Div, names)?,
        Operator::Mod => bin(Bin::Rem, names)?,
        Operator::Exp => bin(Bin::Pow, names)?,
        Operator::Gt => bin(Bin::Gt, names)?,
        Operator::Lt => bin(Bin::Lt, names)?,
        Operator::Geq => bin(Bin::Ge, names)?,
        Operator::Leq => bin(Bin::Le, names)?,
        Operator::Eq => bin(Bin::Eq, names)?,
        Operator::Neq => bin(Bin::Ne, names)?,
        Operator::And => bin(Bin::And, names)?,
        Operator::Or => bin(Bin::Or, names)?,
        Operator::Neg => Expr::Neg(one(names)?),
        Operator::Not => Expr::Not(one(names)?),
        Operator::Const { value } => Expr::Const(match value {
            Value::Float(f) => *f,
            Value::Int(i) => *i as f64,
            Value::Boolean(x) => b(*x),
            other => return Err(format!("`{other}` is not a number")),
        }),
        // The constants π and e are names, not variables.
        Operator::VariableIdentifierRead { identifier } if identifier == "pi" => {
            Expr::Const(std::f64::consts::PI)
        }
        Operator::VariableIdentifierRead { identifier } if identifier == "e" => {
            Expr::Const(std::f64::consts::E)
        }
        Operator::VariableIdentifierRead { identifier } => {
            let i = match names.iter().position(|x| x == identifier) {
                Some(i) => i,
                None => {
                    names.push(identifier.clone());
                    names.len() - 1
                }
            };
            Expr::Var(i)
        }
        Operator::FunctionIdentifier { identifier } => {
            let at = find_word(text, identifier)
                .map(|b| format!(" at column {}", text[..b].chars().count() + 1))
                .unwrap_or_default();
            // evalexpr reads `a b` as the call `a(b)`: a name followed by anything but `(`
            // is a missing operator, not a function.
            if let Some(b) = find_word(text, identifier) {
                let rest = &text[b + identifier.len()..];
                let skip = rest.len() - rest.trim_start().len();
                if !rest.trim_start().starts_with('(') {
                    let at = b + identifier.len() + skip;
                    let tok: String = text[at..]
                        .chars()
                        .take_while(|c| !c.is_whitespace())
                        .collect();
                    return Err(format!(
                        "syntax error at column {} (`{tok}`): two values without an operator \
                         between them",
                        text[..at].chars().count() + 1
                    ));
                }
            }
            let Some((f, arity)) = Fun::parse(identifier) else {
                return Err(format!(
                    "unknown function `{identifier}`{at} (known: {FUNCTIONS})"
                ));
            };
            let args: Vec<&Node<DefaultNumericTypes>> = match kids {
                [a] => {
                    // The argument is a root node holding either one value or a tuple.
                    let inner = match (a.operator(), a.children()) {
                        (Operator::RootNode, [x]) => x,
                        _ => a,
                    };
                    if matches!(inner.operator(), Operator::Tuple) {
                        inner.children().iter().collect()
                    } else {
                        vec![a]
                    }
                }
                _ => kids.iter().collect(),
            };
            if args.len() != arity {
                return Err(format!(
                    "function `{identifier}`{at} takes {arity} argument(s), got {}",
                    args.len()
                ));
            }
            let args = args
                .into_iter()
                .map(|a| compile(a, names, text))
                .collect::<std::result::Result<Vec<_>, _>>()?;
            Expr::Call(f, args)
        }
        Operator::Tuple => return Err("a formula gives one number, not a list".into()),
        Operator::Chain => return Err("`;` is not allowed".into()),
        _ => return Err("assignments are not allowed".into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ev(text: &str, vals: &[(&str, f64)]) -> f64 {
        let f = Formula::parse(text, "k").unwrap();
        let v: Vec<f64> = f
            .names
            .iter()
            .map(|n| vals.iter().find(|(k, _)| k == n).unwrap().1)
            .collect();
        f.eval(&v)
    }

    #[test]
    fn arithmetic_is_floating_point_and_functions_work() {
        assert_eq!(ev("1/2", &[]), 0.5);
        assert_eq!(ev("1 + a * (m - 80)", &[("a", 0.5), ("m", 82.0)]), 2.0);
        assert_eq!(ev("2^3", &[]), 8.0);
        assert!((ev("exp(ln(3))", &[]) - 3.0).abs() < 1e-12);
        assert_eq!(ev("max(a, 2) + min(1, a)", &[("a", 5.0)]), 6.0);
        assert_eq!(ev("math::sqrt(x)", &[("x", 9.0)]), 3.0);
        assert_eq!(ev("if(x > 1, 10, 20)", &[("x", 2.0)]), 10.0);
        assert_eq!(ev("-x + 1", &[("x", 2.0)]), -1.0);
    }

    #[test]
    fn names_are_collected_once_in_order() {
        let f = Formula::parse("a * x + a / y", "k").unwrap();
        assert_eq!(f.names, ["a", "x", "y"]);
        assert_eq!(f.column_of("x"), Some(5));
        assert_eq!(f.column_of("y"), Some(13));
    }

    #[test]
    fn syntax_errors_point_at_the_token() {
        let e = Formula::parse("1 + a b", "effect.t.factor")
            .unwrap_err()
            .to_string();
        assert!(e.contains("column 7") && e.contains("`b`"), "{e}");
        assert!(e.contains("effect.t.factor"), "{e}");
        let e = Formula::parse("1 + a)", "k").unwrap_err().to_string();
        assert!(e.contains("column 6") && e.contains("`)`"), "{e}");
        let e = Formula::parse("1 + (a * 2", "k").unwrap_err().to_string();
        assert!(e.contains("at the end"), "{e}");
        let e = Formula::parse("1 + * a", "k").unwrap_err().to_string();
        assert!(e.contains("column 5"), "{e}");
        let e = Formula::parse("foo(a)", "k").unwrap_err().to_string();
        assert!(e.contains("unknown function `foo`"), "{e}");
        let e = Formula::parse("min(a)", "k").unwrap_err().to_string();
        assert!(e.contains("takes 2"), "{e}");
        assert!(Formula::parse("a = 2", "k").is_err());
        assert!(Formula::parse("  ", "k").is_err());
    }
}
