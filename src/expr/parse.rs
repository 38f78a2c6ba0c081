//! The parser: tokens, precedence, calls and the error positions of a
//! formula.

use super::*;

#[derive(Clone, Debug, PartialEq)]
pub(super) enum Tok {
    Num(f64),
    Name(String),
    Sym(&'static str),
}

#[derive(Clone, Debug)]
pub(super) struct Token {
    pub(super) tok: Tok,
    pub(super) pos: usize,
    pub(super) width: usize,
}

pub(super) fn tokenize(source: &str) -> Result<Vec<Token>, ExprError> {
    let chars: Vec<char> = source.chars().collect();
    let err = |pos: usize, width: usize, message: String| ExprError {
        source: source.to_string(),
        position: pos,
        width,
        message,
        unknown: None,
    };
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            if i < chars.len() && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < chars.len() && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < chars.len() && chars[j].is_ascii_digit() {
                    while j < chars.len() && chars[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                }
            }
            let text: String = chars[start..i].iter().collect();
            let v: f64 = text
                .parse()
                .map_err(|_| err(start, i - start, format!("malformed number `{text}`")))?;
            if !v.is_finite() {
                return Err(err(start, i - start, format!("number `{text}` overflows")));
            }
            out.push(Token {
                tok: Tok::Num(v),
                pos: start,
                width: i - start,
            });
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            out.push(Token {
                tok: Tok::Name(chars[start..i].iter().collect()),
                pos: start,
                width: i - start,
            });
            continue;
        }
        let sym = match c {
            '*' if chars.get(i + 1) == Some(&'*') => {
                i += 1;
                "^"
            }
            '+' => "+",
            '-' => "-",
            '*' => "*",
            '/' => "/",
            '^' => "^",
            '(' => "(",
            ')' => ")",
            ',' => ",",
            _ => {
                return Err(err(
                    start,
                    1,
                    format!(
                        "unexpected character `{c}` (allowed: numbers, names, + - * / ^ ( ) ,)"
                    ),
                ))
            }
        };
        i += 1;
        out.push(Token {
            tok: Tok::Sym(sym),
            pos: start,
            width: i - start,
        });
    }
    Ok(out)
}

pub(super) struct Parser<'a> {
    pub(super) source: &'a str,
    pub(super) tokens: Vec<Token>,
    pub(super) pos: usize,
    pub(super) vars: &'a [&'a str],
    pub(super) params: &'a Params,
    pub(super) depth: usize,
}

impl Parser<'_> {
    pub(super) fn error_at(&self, t: &Token, message: &str) -> ExprError {
        ExprError {
            source: self.source.to_string(),
            position: t.pos,
            width: t.width,
            message: message.to_string(),
            unknown: None,
        }
    }

    pub(super) fn error_end(&self, message: &str) -> ExprError {
        ExprError {
            source: self.source.to_string(),
            position: self.source.chars().count(),
            width: 1,
            message: message.to_string(),
            unknown: None,
        }
    }

    pub(super) fn peek_sym(&self) -> Option<&'static str> {
        match self.tokens.get(self.pos) {
            Some(Token {
                tok: Tok::Sym(s), ..
            }) => Some(s),
            _ => None,
        }
    }

    pub(super) fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            let t = self.tokens[self.pos.min(self.tokens.len() - 1)].clone();
            return Err(self.error_at(
                &t,
                &format!("formula is nested more than {MAX_DEPTH} levels deep"),
            ));
        }
        Ok(())
    }

    pub(super) fn expect(&mut self, sym: &str, what: &str) -> Result<(), ExprError> {
        match self.tokens.get(self.pos) {
            Some(Token {
                tok: Tok::Sym(s), ..
            }) if *s == sym => {
                self.pos += 1;
                Ok(())
            }
            Some(t) => {
                let t = t.clone();
                Err(self.error_at(&t, &format!("expected {what}")))
            }
            None => Err(self.error_end(&format!("expected {what}, found the end of the formula"))),
        }
    }

    pub(super) fn expr(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.term()?;
        while let Some(s @ ("+" | "-")) = self.peek_sym() {
            self.pos += 1;
            let rhs = self.term()?;
            let op = if s == "+" { BinOp::Add } else { BinOp::Sub };
            lhs = Node::Bin(op, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    pub(super) fn term(&mut self) -> Result<Node, ExprError> {
        let mut lhs = self.unary()?;
        while let Some(s @ ("*" | "/")) = self.peek_sym() {
            self.pos += 1;
            let rhs = self.unary()?;
            let op = if s == "*" { BinOp::Mul } else { BinOp::Div };
            lhs = Node::Bin(op, Box::new(lhs), Box::new(rhs));
        }
        Ok(lhs)
    }

    pub(super) fn unary(&mut self) -> Result<Node, ExprError> {
        self.enter()?;
        let node = match self.peek_sym() {
            Some("-") => {
                self.pos += 1;
                Node::Neg(Box::new(self.unary()?))
            }
            Some("+") => {
                self.pos += 1;
                self.unary()?
            }
            _ => self.power()?,
        };
        self.depth -= 1;
        Ok(node)
    }

    pub(super) fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.atom()?;
        if self.peek_sym() == Some("^") {
            self.pos += 1;
            let exp = self.unary()?;
            return Ok(Node::Bin(BinOp::Pow, Box::new(base), Box::new(exp)));
        }
        Ok(base)
    }

    pub(super) fn atom(&mut self) -> Result<Node, ExprError> {
        let Some(t) = self.tokens.get(self.pos).cloned() else {
            return Err(
                self.error_end("expected a number, a name or `(`, found the end of the formula")
            );
        };
        self.pos += 1;
        match &t.tok {
            Tok::Num(v) => Ok(Node::Num(*v)),
            Tok::Sym("(") => {
                self.enter()?;
                let e = self.expr()?;
                self.expect(")", "`)` to close the `(`")?;
                self.depth -= 1;
                Ok(e)
            }
            Tok::Sym(_) => Err(self.error_at(&t, "expected a number, a name or `(`")),
            Tok::Name(name) => {
                if self.peek_sym() == Some("(") {
                    return self.call(name, &t);
                }
                if let Some(i) = self.vars.iter().position(|v| v == name) {
                    return Ok(Node::Var(i));
                }
                if name == "pi" {
                    return Ok(Node::Num(std::f64::consts::PI));
                }
                if let Some(v) = self.params.get(name.as_str()) {
                    return Ok(Node::Num(*v));
                }
                if Func::from_name(name).is_some()
                    || ["atan2", "pow", "min", "max", "if"].contains(&name.as_str())
                {
                    return Err(self.error_at(
                        &t,
                        &format!("function `{name}` needs arguments in parentheses"),
                    ));
                }
                let mut known: Vec<String> = self.vars.iter().map(|s| s.to_string()).collect();
                known.extend(self.params.keys().cloned());
                known.push("pi".into());
                let mut e = self.error_at(
                    &t,
                    &format!(
                        "unknown name `{name}` (known here: {}; any other name needs a value as a parameter)",
                        known.join(", ")
                    ),
                );
                e.unknown = Some(name.clone());
                Err(e)
            }
        }
    }

    pub(super) fn call(&mut self, name: &str, t: &Token) -> Result<Node, ExprError> {
        self.enter()?;
        self.pos += 1; // '('
        let mut args = vec![self.expr()?];
        while self.peek_sym() == Some(",") {
            self.pos += 1;
            args.push(self.expr()?);
        }
        self.expect(")", "`)` or `,` in the argument list")?;
        self.depth -= 1;
        let arity = |n: usize| -> Result<(), ExprError> {
            if args.len() == n {
                Ok(())
            } else {
                Err(self.error_at(
                    t,
                    &format!("`{name}` takes {n} argument(s), got {}", args.len()),
                ))
            }
        };
        match name {
            "if" => {
                arity(3)?;
                let b = args.pop().unwrap_or(Node::Num(0.0));
                let a = args.pop().unwrap_or(Node::Num(0.0));
                let c = args.pop().unwrap_or(Node::Num(0.0));
                Ok(Node::If(Box::new(c), Box::new(a), Box::new(b)))
            }
            "atan2" | "pow" | "min" | "max" => {
                arity(2)?;
                let b = args.pop().unwrap_or(Node::Num(0.0));
                let a = args.pop().unwrap_or(Node::Num(0.0));
                let op = match name {
                    "pow" => BinOp::Pow,
                    "min" => BinOp::Min,
                    "max" => BinOp::Max,
                    _ => BinOp::Atan2,
                };
                Ok(Node::Bin(op, Box::new(a), Box::new(b)))
            }
            _ => match Func::from_name(name) {
                Some(f) => {
                    arity(1)?;
                    Ok(Node::Call(
                        f,
                        Box::new(args.pop().unwrap_or(Node::Num(0.0))),
                    ))
                }
                None => Err(self.error_at(
                    t,
                    &format!("unknown function `{name}` (known: {FUNCTION_NAMES})"),
                )),
            },
        }
    }
}
