//! The literals: escaped and raw strings, chars, numbers.

use super::parser::Parser;
use super::tree::{RonNode, RonValue, SyntaxError};

impl<'a> Parser<'a> {
    /// `"..."` with RON's escapes: `\" \' \\ \n \r \t \0 \xHH \u{H..}`.
    pub(super) fn escaped_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1; // `"`
        let mut out = String::new();
        loop {
            match self.rest().chars().next() {
                None => return Err(self.error_at(start, "unterminated string")),
                Some('"') => {
                    self.pos += 1;
                    return Ok(out);
                }
                Some('\\') => out.push(self.escape()?),
                Some(c) => {
                    out.push(c);
                    self.pos += c.len_utf8();
                }
            }
        }
    }

    /// One escape sequence starting at the backslash.
    pub(super) fn escape(&mut self) -> Result<char, SyntaxError> {
        let start = self.pos;
        self.pos += 1; // `\`
        let bad = |p: &Self, what: &str| p.error_at(start, format!("invalid escape: {what}"));
        let c = match self.peek() {
            Some(b'\'') => '\'',
            Some(b'"') => '"',
            Some(b'\\') => '\\',
            Some(b'n') => '\n',
            Some(b'r') => '\r',
            Some(b't') => '\t',
            Some(b'0') => '\0',
            Some(b'x') => {
                let hex = self
                    .rest()
                    .get(1..3)
                    .ok_or_else(|| bad(self, "`\\x` needs two hex digits"))?;
                let byte = u8::from_str_radix(hex, 16)
                    .map_err(|_| bad(self, "`\\x` needs two hex digits"))?;
                self.pos += 3;
                return Ok(char::from(byte));
            }
            Some(b'u') => {
                if self.peek_at(1) != Some(b'{') {
                    return Err(bad(self, "expected `{` after `\\u`"));
                }
                let body = self.rest().get(2..).unwrap_or("");
                let len = body.bytes().take_while(u8::is_ascii_hexdigit).count();
                if len == 0 || len > 6 || body.as_bytes().get(len) != Some(&b'}') {
                    return Err(bad(self, "`\\u{..}` needs 1 to 6 hex digits and a `}`"));
                }
                let code = body
                    .get(..len)
                    .and_then(|h| u32::from_str_radix(h, 16).ok())
                    .and_then(char::from_u32)
                    .ok_or_else(|| bad(self, "not a Unicode scalar value"))?;
                self.pos += 2 + len + 1;
                return Ok(code);
            }
            _ => return Err(bad(self, "unknown escape character")),
        };
        self.pos += 1;
        Ok(c)
    }

    /// `r"..."`, `r#"..."#`, ...: no escapes; ends at a quote followed by as many `#`.
    pub(super) fn raw_string(&mut self) -> Result<String, SyntaxError> {
        let start = self.pos;
        self.pos += 1; // `r`
        let hashes = self.rest().bytes().take_while(|b| *b == b'#').count();
        self.pos += hashes;
        if !self.eat(b'"') {
            return Err(self.error_here("expected `\"` in a raw string"));
        }
        let terminator = format!("\"{}", "#".repeat(hashes));
        let len = self
            .rest()
            .find(&terminator)
            .ok_or_else(|| self.error_at(start, "unterminated raw string"))?;
        let s = self.rest().get(..len).unwrap_or("").to_string();
        self.pos += len + terminator.len();
        Ok(s)
    }

    pub(super) fn char_literal(&mut self, start: usize) -> Result<RonNode, SyntaxError> {
        self.pos += 1; // `'`
        let c = match self.rest().chars().next() {
            None => return Err(self.error_at(start, "unterminated char")),
            Some('\\') => self.escape()?,
            Some('\'') => return Err(self.error_at(start, "empty char literal")),
            Some(c) => {
                self.pos += c.len_utf8();
                c
            }
        };
        if !self.eat(b'\'') {
            return Err(self.error_here("expected `'` closing a char"));
        }
        Ok(RonNode::new(RonValue::Char(c), start..self.pos))
    }

    /// An integer or float, kept as text: `[+-]` then `inf`/`NaN`, a `0x`/`0o`/`0b` integer, or
    /// digits with `_`, an optional fraction and an optional exponent.
    pub(super) fn number(&mut self, start: usize) -> Result<RonNode, SyntaxError> {
        if matches!(self.peek(), Some(b'+' | b'-')) {
            self.pos += 1;
        }
        if self.rest().starts_with("inf") || self.rest().starts_with("NaN") {
            self.pos += 3;
        } else if self.rest().starts_with("0x")
            || self.rest().starts_with("0o")
            || self.rest().starts_with("0b")
        {
            self.pos += 2;
            let len = self
                .rest()
                .bytes()
                .take_while(|b| b.is_ascii_hexdigit() || *b == b'_')
                .count();
            if len == 0 {
                return Err(self.error_here("expected digits after the radix prefix"));
            }
            self.pos += len;
        } else {
            let digits = |p: &mut Self| {
                let len = p
                    .rest()
                    .bytes()
                    .take_while(|b| b.is_ascii_digit() || *b == b'_')
                    .count();
                p.pos += len;
                len
            };
            let mut n = digits(self);
            if self.peek() == Some(b'.')
                && self.peek_at(1).is_some_and(|b| b.is_ascii_digit() || n > 0)
            {
                self.pos += 1;
                n += digits(self);
            }
            if n == 0 {
                return Err(self.error_at(start, "expected a number"));
            }
            if matches!(self.peek(), Some(b'e' | b'E')) {
                self.pos += 1;
                if matches!(self.peek(), Some(b'+' | b'-')) {
                    self.pos += 1;
                }
                if digits(self) == 0 {
                    return Err(self.error_here("expected digits in the exponent"));
                }
            }
        }
        let text = self.text.get(start..self.pos).unwrap_or("").to_string();
        Ok(RonNode::new(RonValue::Number(text), start..self.pos))
    }
}
