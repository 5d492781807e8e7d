//! The parser: trivia, values, identifiers, structs and tuples, lists and maps.

use std::ops::Range;

use super::chars::{is_ident_continue, is_ident_start, is_raw_ident_char};
use super::tree::{Field, MapEntry, RonNode, RonValue, SyntaxError, MAX_DEPTH};

/// Parse a whole text as one RON value (comments and whitespace around it allowed).
pub fn parse(text: &str) -> Result<RonNode, SyntaxError> {
    let mut p = Parser { text, pos: 0 };
    p.skip_trivia()?;
    let value = p.value(0)?;
    p.skip_trivia()?;
    if p.pos < text.len() {
        return Err(p.error_here("expected the end of the text after the value"));
    }
    Ok(value)
}

pub(super) struct Parser<'a> {
    pub(super) text: &'a str,
    /// Always on a char boundary: the parser only advances over whole chars.
    pub(super) pos: usize,
}

impl<'a> Parser<'a> {
    pub(super) fn peek(&self) -> Option<u8> {
        self.text.as_bytes().get(self.pos).copied()
    }

    pub(super) fn peek_at(&self, ahead: usize) -> Option<u8> {
        self.text.as_bytes().get(self.pos + ahead).copied()
    }

    pub(super) fn rest(&self) -> &'a str {
        self.text.get(self.pos..).unwrap_or("")
    }

    pub(super) fn error_at(&self, offset: usize, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            offset,
            message: message.into(),
        }
    }

    /// "unexpected `x`" at the current position, or "unexpected end" at the end.
    pub(super) fn error_here(&self, expected: &str) -> SyntaxError {
        let found = match self.rest().chars().next() {
            Some(c) => format!("found `{}`", c.escape_debug()),
            None => "found the end of the text".to_string(),
        };
        self.error_at(self.pos, format!("{expected}, {found}"))
    }

    pub(super) fn skip_trivia(&mut self) -> Result<(), SyntaxError> {
        loop {
            match self.peek() {
                Some(b' ' | b'\t' | b'\n' | b'\r') => self.pos += 1,
                Some(b'/') if self.peek_at(1) == Some(b'/') => {
                    let len = self.rest().find('\n').unwrap_or(self.rest().len());
                    self.pos += len;
                }
                Some(b'/') if self.peek_at(1) == Some(b'*') => self.block_comment()?,
                _ => return Ok(()),
            }
        }
    }

    /// `/* ... */`, nested as in RON 0.8.
    pub(super) fn block_comment(&mut self) -> Result<(), SyntaxError> {
        let start = self.pos;
        self.pos += 2;
        let mut level = 1usize;
        while level > 0 {
            match (self.peek(), self.peek_at(1)) {
                (Some(b'/'), Some(b'*')) => {
                    level += 1;
                    self.pos += 2;
                }
                (Some(b'*'), Some(b'/')) => {
                    level -= 1;
                    self.pos += 2;
                }
                (Some(_), _) => self.advance_char(),
                (None, _) => return Err(self.error_at(start, "unclosed block comment `/*`")),
            }
        }
        Ok(())
    }

    pub(super) fn advance_char(&mut self) {
        self.pos += self.rest().chars().next().map_or(1, char::len_utf8);
    }

    pub(super) fn eat(&mut self, b: u8) -> bool {
        if self.peek() == Some(b) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    pub(super) fn value(&mut self, depth: usize) -> Result<RonNode, SyntaxError> {
        if depth > MAX_DEPTH {
            return Err(self.error_here(&format!(
                "expected a value nested at most {MAX_DEPTH} levels deep"
            )));
        }
        let start = self.pos;
        match self.peek() {
            Some(b'(') => self.parenthesized(start, None, depth),
            Some(b'[') => self.list(start, depth),
            Some(b'{') => self.map(start, depth),
            Some(b'"') => {
                let s = self.escaped_string()?;
                Ok(RonNode::new(RonValue::Str(s), start..self.pos))
            }
            Some(b'r') if matches!(self.peek_at(1), Some(b'"' | b'#')) && !self.is_raw_ident() => {
                let s = self.raw_string()?;
                Ok(RonNode::new(RonValue::Str(s), start..self.pos))
            }
            Some(b'\'') => self.char_literal(start),
            Some(b'+' | b'-' | b'.' | b'0'..=b'9') => self.number(start),
            Some(b) if is_ident_start(b) => {
                let (name, name_span) = self.identifier()?;
                // RON allows trivia between a struct's name and its `(`; only consume it when
                // a `(` follows, so a bare identifier's span ends where the identifier does.
                let after_name = self.pos;
                self.skip_trivia()?;
                if self.peek() == Some(b'(') {
                    let paren = self.pos;
                    let mut node = self.parenthesized(paren, Some(name), depth)?;
                    node.span.start = start;
                    return Ok(node);
                }
                self.pos = after_name;
                let value = match name.as_str() {
                    "true" => RonValue::Bool(true),
                    "false" => RonValue::Bool(false),
                    _ => RonValue::Ident(name),
                };
                Ok(RonNode::new(value, name_span))
            }
            _ => Err(self.error_here("expected a value")),
        }
    }

    pub(super) fn is_raw_ident(&self) -> bool {
        self.peek() == Some(b'r')
            && self.peek_at(1) == Some(b'#')
            && self.peek_at(2).is_some_and(is_raw_ident_char)
    }

    /// An identifier or raw identifier (`r#name.with-dots`), and its span.
    pub(super) fn identifier(&mut self) -> Result<(String, Range<usize>), SyntaxError> {
        let start = self.pos;
        let (skip, accept): (usize, fn(u8) -> bool) = if self.is_raw_ident() {
            (2, is_raw_ident_char)
        } else if self.peek().is_some_and(is_ident_start) {
            (0, is_ident_continue)
        } else {
            return Err(self.error_here("expected an identifier"));
        };
        self.pos += skip;
        let len = self.rest().bytes().take_while(|b| accept(*b)).count();
        let name = self.rest().get(..len).unwrap_or("").to_string();
        self.pos += len;
        Ok((name, start..self.pos))
    }

    /// Whether the upcoming tokens are `identifier :`, i.e. the first field of a struct.
    /// Looks ahead without consuming anything.
    pub(super) fn at_field_name(&mut self) -> bool {
        let saved = self.pos;
        let is_field =
            self.identifier().is_ok() && self.skip_trivia().is_ok() && self.peek() == Some(b':');
        self.pos = saved;
        is_field
    }

    /// `(...)` after an optional name: unit, struct or tuple, decided by whether the first
    /// entry is `name:`.
    pub(super) fn parenthesized(
        &mut self,
        start: usize,
        name: Option<String>,
        depth: usize,
    ) -> Result<RonNode, SyntaxError> {
        self.pos += 1; // `(`
        self.skip_trivia()?;
        if self.eat(b')') {
            let value = match name {
                None => RonValue::Unit,
                Some(name) => RonValue::Tuple {
                    name: Some(name),
                    items: Vec::new(),
                },
            };
            return Ok(RonNode::new(value, start..self.pos));
        }
        if self.at_field_name() {
            let mut fields = Vec::new();
            loop {
                let (field_name, name_span) = self.identifier()?;
                self.skip_trivia()?;
                if !self.eat(b':') {
                    return Err(
                        self.error_here(&format!("expected `:` after field `{field_name}`"))
                    );
                }
                self.skip_trivia()?;
                let value = self.value(depth + 1)?;
                fields.push(Field {
                    name: field_name,
                    name_span,
                    value,
                });
                if self.separator(b')', "expected `,` or `)` after a struct field")? {
                    break;
                }
                if !self.peek().is_some_and(is_ident_start) {
                    return Err(self.error_here("expected a field name"));
                }
            }
            Ok(RonNode::new(
                RonValue::Struct { name, fields },
                start..self.pos,
            ))
        } else {
            let items = self.sequence(b')', "expected `,` or `)` in a tuple", depth)?;
            Ok(RonNode::new(
                RonValue::Tuple { name, items },
                start..self.pos,
            ))
        }
    }

    /// After an element: skips trivia, then either the closing byte (returns true, consumed)
    /// or a comma, which may be followed by the closing byte (a trailing comma).
    pub(super) fn separator(&mut self, close: u8, expected: &str) -> Result<bool, SyntaxError> {
        self.skip_trivia()?;
        if self.eat(close) {
            return Ok(true);
        }
        if !self.eat(b',') {
            return Err(self.error_here(expected));
        }
        self.skip_trivia()?;
        Ok(self.eat(close))
    }

    /// Comma-separated values up to `close`; the opening byte is already consumed.
    pub(super) fn sequence(
        &mut self,
        close: u8,
        expected: &str,
        depth: usize,
    ) -> Result<Vec<RonNode>, SyntaxError> {
        let mut items = Vec::new();
        self.skip_trivia()?;
        if self.eat(close) {
            return Ok(items);
        }
        loop {
            items.push(self.value(depth + 1)?);
            if self.separator(close, expected)? {
                return Ok(items);
            }
        }
    }

    pub(super) fn list(&mut self, start: usize, depth: usize) -> Result<RonNode, SyntaxError> {
        self.pos += 1; // `[`
        let items = self.sequence(b']', "expected `,` or `]` in a list", depth)?;
        Ok(RonNode::new(RonValue::List(items), start..self.pos))
    }

    pub(super) fn map(&mut self, start: usize, depth: usize) -> Result<RonNode, SyntaxError> {
        self.pos += 1; // `{`
        let mut entries = Vec::new();
        self.skip_trivia()?;
        if !self.eat(b'}') {
            loop {
                let key = self.value(depth + 1)?;
                self.skip_trivia()?;
                if !self.eat(b':') {
                    return Err(self.error_here("expected `:` after a map key"));
                }
                self.skip_trivia()?;
                let value = self.value(depth + 1)?;
                entries.push(MapEntry { key, value });
                if self.separator(b'}', "expected `,` or `}` in a map")? {
                    break;
                }
            }
        }
        Ok(RonNode::new(RonValue::Map(entries), start..self.pos))
    }
}
