//! Reads the plain infix text that [`Poly::to_plain`] writes (and that the thesis
//! transcriptions use) back into exact polynomials.
//!
//! Grammar: `expr := term (('+'|'-') term)*`, `term := unary (('*'|'/') unary)*`,
//! `unary := ('+'|'-') unary | power`, `power := atom ('^' integer)?`,
//! `atom := number | name | '(' expr ')'`. Numbers may have a decimal point and are read
//! exactly; division is only by a single term, which keeps every result a polynomial.

use std::fmt;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};

use crate::poly::{Poly, Var};

/// A parse failure at a byte offset of the input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseError {
    pub offset: usize,
    pub message: String,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "at character {}: {}", self.offset + 1, self.message)
    }
}

impl std::error::Error for ParseError {}

/// Parses with the standard symbol names ([`Var::from_name`]).
pub fn parse(text: &str) -> Result<Poly, ParseError> {
    parse_with(text, &|name| Var::from_name(name).map(Poly::var))
}

/// Parses, resolving each name with `resolve` (e.g. a legend of constants before symbols).
pub fn parse_with(text: &str, resolve: &dyn Fn(&str) -> Option<Poly>) -> Result<Poly, ParseError> {
    let mut p = Parser {
        s: text.as_bytes(),
        pos: 0,
        resolve,
    };
    let e = p.expr()?;
    p.skip_ws();
    if p.pos < p.s.len() {
        return Err(p.error(format!("unexpected '{}'", p.s[p.pos] as char)));
    }
    Ok(e)
}

struct Parser<'a> {
    s: &'a [u8],
    pos: usize,
    resolve: &'a dyn Fn(&str) -> Option<Poly>,
}

impl Parser<'_> {
    fn error(&self, message: String) -> ParseError {
        ParseError { offset: self.pos, message }
    }

    fn skip_ws(&mut self) {
        while self.pos < self.s.len() && self.s[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
    }

    fn peek(&mut self) -> Option<u8> {
        self.skip_ws();
        self.s.get(self.pos).copied()
    }

    fn expr(&mut self) -> Result<Poly, ParseError> {
        let mut acc = self.term()?;
        while let Some(op @ (b'+' | b'-')) = self.peek() {
            self.pos += 1;
            let t = self.term()?;
            acc = if op == b'+' { acc.add(&t) } else { acc.sub(&t) };
        }
        Ok(acc)
    }

    fn term(&mut self) -> Result<Poly, ParseError> {
        let mut acc = self.unary()?;
        while let Some(op @ (b'*' | b'/')) = self.peek() {
            self.pos += 1;
            let at = self.pos;
            let f = self.unary()?;
            acc = if op == b'*' {
                acc.mul(&f)
            } else {
                if f.is_zero() {
                    return Err(ParseError {
                        offset: at,
                        message: "division by zero".into(),
                    });
                }
                acc.div(&f).ok_or_else(|| ParseError {
                    offset: at,
                    message: format!("division by '{f}', which is not a single term"),
                })?
            };
        }
        Ok(acc)
    }

    fn unary(&mut self) -> Result<Poly, ParseError> {
        match self.peek() {
            Some(b'-') => {
                self.pos += 1;
                Ok(self.unary()?.neg())
            }
            Some(b'+') => {
                self.pos += 1;
                self.unary()
            }
            _ => self.power(),
        }
    }

    fn power(&mut self) -> Result<Poly, ParseError> {
        let base = self.atom()?;
        if self.peek() != Some(b'^') {
            return Ok(base);
        }
        self.pos += 1;
        let paren = self.peek() == Some(b'(');
        if paren {
            self.pos += 1;
        }
        let neg = self.peek() == Some(b'-');
        if neg {
            self.pos += 1;
        }
        self.skip_ws();
        let start = self.pos;
        while self.pos < self.s.len() && self.s[self.pos].is_ascii_digit() {
            self.pos += 1;
        }
        let digits = std::str::from_utf8(&self.s[start..self.pos]).unwrap();
        let n: u32 = digits.parse().map_err(|_| self.error("expected an integer exponent".into()))?;
        if paren {
            if self.peek() != Some(b')') {
                return Err(self.error("expected ')' after the exponent".into()));
            }
            self.pos += 1;
        }
        let p = base.pow(n);
        if neg {
            Poly::one()
                .div(&p)
                .ok_or_else(|| self.error(format!("negative power of '{base}', which is not a single term")))
        } else {
            Ok(p)
        }
    }

    fn atom(&mut self) -> Result<Poly, ParseError> {
        match self.peek() {
            Some(b'(') => {
                self.pos += 1;
                let e = self.expr()?;
                if self.peek() != Some(b')') {
                    return Err(self.error("expected ')'".into()));
                }
                self.pos += 1;
                Ok(e)
            }
            Some(b) if b.is_ascii_digit() || b == b'.' => self.number(),
            Some(b) if b.is_ascii_alphabetic() || b == b'_' => {
                let start = self.pos;
                while self.pos < self.s.len() && (self.s[self.pos].is_ascii_alphanumeric() || self.s[self.pos] == b'_') {
                    self.pos += 1;
                }
                let name = std::str::from_utf8(&self.s[start..self.pos]).unwrap();
                (self.resolve)(name).ok_or(ParseError {
                    offset: start,
                    message: format!("unknown symbol '{name}'"),
                })
            }
            Some(b) => Err(self.error(format!("unexpected '{}'", b as char))),
            None => Err(self.error("unexpected end of expression".into())),
        }
    }

    fn number(&mut self) -> Result<Poly, ParseError> {
        let start = self.pos;
        let mut int = BigInt::zero();
        let mut den = BigInt::one();
        let mut seen_point = false;
        let mut digits = 0;
        while let Some(&b) = self.s.get(self.pos) {
            if b.is_ascii_digit() {
                int = int * 10 + (b - b'0');
                if seen_point {
                    den *= 10;
                }
                digits += 1;
            } else if b == b'.' && !seen_point {
                seen_point = true;
            } else {
                break;
            }
            self.pos += 1;
        }
        if digits == 0 {
            return Err(ParseError {
                offset: start,
                message: "malformed number".into(),
            });
        }
        Ok(Poly::constant(BigRational::new(int, den)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poly::rat;

    #[test]
    fn reads_what_it_writes() {
        for text in ["3/(2*L)", "-10/L^3 + 2*x*L^-2", "(x - x^2/L)^2", "0.5*EA*L^(-1)", "181*L*m/462"] {
            let p = parse(text).unwrap();
            assert_eq!(parse(&p.to_plain()).unwrap(), p, "{text}");
        }
        assert_eq!(parse("0.25").unwrap(), Poly::constant(rat(1, 4)));
        assert_eq!(parse("-x^2").unwrap(), Poly::var(Var::X).pow(2).neg());
    }

    #[test]
    fn rejects_with_a_position() {
        assert_eq!(parse("1/(x+L)").unwrap_err().offset, 2);
        assert!(parse("3 * foo").unwrap_err().message.contains("foo"));
        assert!(parse("(x").is_err());
        assert!(parse("x y").is_err());
        assert!(parse("1/0").is_err());
    }
}
