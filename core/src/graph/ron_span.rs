//! A small RON parser that keeps the byte span of every value, and a printer back to RON.
//!
//! The `ron` crate deserializes straight into typed structs and forgets where things were, but
//! graph diagnostics must point at the line and column of an id, an input or a param, and
//! `--set` overrides must edit a node's params *as RON* before its type sees them. So the graph
//! loader first parses the file into this tree of [`RonNode`]s, validates the graph's own shape
//! on it, and hands each node's params to `ron` (via `NodeType::configure`) either as the exact
//! source slice or, after overrides, as [`print`]ed text.
//!
//! The grammar is the subset of RON 0.8 a graph file can meaningfully hold: structs (named or
//! not), tuples (named or not), lists, maps, strings (escaped and raw), numbers, bools, chars,
//! bare identifiers (unit enum variants, `None`, `inf`), unit `()`, `//` and nested `/* */`
//! comments and trailing commas. Extensions (`#![enable(..)]`) and byte strings are not
//! accepted: a graph file has no use for them.
//!
//! Nothing here panics on any input: every byte access goes through `get`, and nesting is
//! limited to [`MAX_DEPTH`] so hostile input cannot overflow the stack.

use std::fmt::Write as _;
use std::ops::Range;

/// Deepest container nesting accepted; `ron` itself stops at 128 too.
pub const MAX_DEPTH: usize = 128;

/// A value and the bytes of the source it came from.
#[derive(Clone, Debug, PartialEq)]
pub struct RonNode {
    pub value: RonValue,
    /// Byte range in the parsed text. Values synthesized by an edit (an override) carry the
    /// span of what they replaced, or an empty span.
    pub span: Range<usize>,
}

/// One RON value. Numbers keep their source text so that printing a tree gives back exactly
/// what the user wrote (`1e3` stays `1e3`, `0xff` stays `0xff`), and `ron` decides later what
/// integer or float type they must fit.
#[derive(Clone, Debug, PartialEq)]
pub enum RonValue {
    /// `()`.
    Unit,
    Bool(bool),
    /// Source text of an integer or float, sign included (`-3`, `1_000`, `2.5e-3`, `0x1F`).
    Number(String),
    /// A string literal, escapes decoded.
    Str(String),
    Char(char),
    /// A bare identifier: a unit enum variant (`Linear`), `None`, a unit struct, `inf`, `NaN`.
    Ident(String),
    List(Vec<RonNode>),
    Map(Vec<MapEntry>),
    /// `(a: 1)` or `Name(a: 1)`.
    Struct {
        name: Option<String>,
        fields: Vec<Field>,
    },
    /// `(1, 2)` or `Name(1, 2)` (a tuple struct or a tuple enum variant such as `Some(3)`).
    Tuple {
        name: Option<String>,
        items: Vec<RonNode>,
    },
}

/// `name: value` inside a struct.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub name: String,
    pub name_span: Range<usize>,
    pub value: RonNode,
}

/// `key: value` inside a map.
#[derive(Clone, Debug, PartialEq)]
pub struct MapEntry {
    pub key: RonNode,
    pub value: RonNode,
}

/// A RON syntax error at a byte offset of the parsed text.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message} (at byte {offset})")]
pub struct SyntaxError {
    pub offset: usize,
    pub message: String,
}

impl RonNode {
    pub fn new(value: RonValue, span: Range<usize>) -> Self {
        RonNode { value, span }
    }

    /// The fields when this is a struct (named or not). `()` counts as a struct with no
    /// fields, because that is how RON writes a struct whose fields all take their defaults.
    pub fn fields(&self) -> Option<&[Field]> {
        match &self.value {
            RonValue::Struct { fields, .. } => Some(fields),
            RonValue::Unit => Some(&[]),
            _ => None,
        }
    }

    /// The field named `name`, when this is a struct that has it.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields()?.iter().find(|f| f.name == name)
    }

    pub fn as_str(&self) -> Option<&str> {
        match &self.value {
            RonValue::Str(s) => Some(s),
            _ => None,
        }
    }

    /// The number as `f64` (integers included; `_` separators and `0x`/`0o`/`0b` prefixes
    /// understood), or `None` when this is not a number.
    pub fn as_f64(&self) -> Option<f64> {
        match &self.value {
            RonValue::Number(text) => number_to_f64(text),
            RonValue::Ident(i) if i == "inf" => Some(f64::INFINITY),
            RonValue::Ident(i) if i == "NaN" => Some(f64::NAN),
            _ => None,
        }
    }

    /// A short name of the value's kind, for "expected a string, found a list" messages.
    pub fn kind(&self) -> &'static str {
        match &self.value {
            RonValue::Unit => "`()`",
            RonValue::Bool(_) => "a bool",
            RonValue::Number(_) => "a number",
            RonValue::Str(_) => "a string",
            RonValue::Char(_) => "a char",
            RonValue::Ident(_) => "an identifier",
            RonValue::List(_) => "a list",
            RonValue::Map(_) => "a map",
            RonValue::Struct { .. } => "a struct",
            RonValue::Tuple { .. } => "a tuple",
        }
    }
}

impl RonNode {
    /// Replace the value at a path of struct fields (`["lens", "focal"]` in `(lens: (focal: 50))`),
    /// inserting missing fields, turning `()` into a struct, and looking through a one-item
    /// named tuple such as `Some((..))`, so `--set` can reach any field a user could write.
    /// Fails when a step of the path is not a struct; the message names that step.
    pub fn set_path(&mut self, path: &[String], value: RonNode) -> Result<(), String> {
        self.set_path_from(path, 0, value)
    }

    fn set_path_from(&mut self, path: &[String], at: usize, value: RonNode) -> Result<(), String> {
        let Some(name) = path.get(at) else {
            *self = value;
            return Ok(());
        };
        if self.value == RonValue::Unit {
            self.value = RonValue::Struct {
                name: None,
                fields: Vec::new(),
            };
        }
        match &mut self.value {
            RonValue::Tuple {
                name: Some(_),
                items,
            } if items.len() == 1 => match items.first_mut() {
                Some(inner) => inner.set_path_from(path, at, value),
                None => Err(String::from("empty tuple")),
            },
            RonValue::Struct { fields, .. } => {
                if let Some(field) = fields.iter_mut().find(|f| &f.name == name) {
                    return field.value.set_path_from(path, at + 1, value);
                }
                let span = self.span.end..self.span.end;
                let mut new_value = RonNode::new(
                    RonValue::Struct {
                        name: None,
                        fields: Vec::new(),
                    },
                    span.clone(),
                );
                new_value.set_path_from(path, at + 1, value)?;
                fields.push(Field {
                    name: name.clone(),
                    name_span: span,
                    value: new_value,
                });
                Ok(())
            }
            _ => {
                let kind = self.kind();
                let what = if at == 0 {
                    "the params".to_string()
                } else {
                    format!("`{}`", path.get(..at).unwrap_or_default().join("."))
                };
                Err(format!("{what} is {kind}, not a struct with fields"))
            }
        }
    }
}

fn number_to_f64(text: &str) -> Option<f64> {
    let clean: String = text.chars().filter(|c| *c != '_').collect();
    let (neg, body) = match clean.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, clean.strip_prefix('+').unwrap_or(&clean)),
    };
    let radix = if body.starts_with("0x") {
        Some(16)
    } else if body.starts_with("0o") {
        Some(8)
    } else if body.starts_with("0b") {
        Some(2)
    } else {
        None
    };
    let magnitude = match radix {
        Some(r) => u128::from_str_radix(body.get(2..)?, r).ok()? as f64,
        None => body.parse::<f64>().ok()?,
    };
    Some(if neg { -magnitude } else { magnitude })
}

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

struct Parser<'a> {
    text: &'a str,
    /// Always on a char boundary: the parser only advances over whole chars.
    pos: usize,
}

fn is_ident_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

fn is_ident_continue(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Characters RON allows in a raw identifier `r#...`.
fn is_raw_ident_char(b: u8) -> bool {
    is_ident_continue(b) || b == b'.' || b == b'+' || b == b'-'
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<u8> {
        self.text.as_bytes().get(self.pos).copied()
    }

    fn peek_at(&self, ahead: usize) -> Option<u8> {
        self.text.as_bytes().get(self.pos + ahead).copied()
    }

    fn rest(&self) -> &'a str {
        self.text.get(self.pos..).unwrap_or("")
    }

    fn error_at(&self, offset: usize, message: impl Into<String>) -> SyntaxError {
        SyntaxError {
            offset,
            message: message.into(),
        }
    }

    /// "unexpected `x`" at the current position, or "unexpected end" at the end.
    fn error_here(&self, expected: &str) -> SyntaxError {
        let found = match self.rest().chars().next() {
            Some(c) => format!("found `{}`", c.escape_debug()),
            None => "found the end of the text".to_string(),
        };
        self.error_at(self.pos, format!("{expected}, {found}"))
    }

    fn skip_trivia(&mut self) -> Result<(), SyntaxError> {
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
    fn block_comment(&mut self) -> Result<(), SyntaxError> {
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

    fn advance_char(&mut self) {
        self.pos += self.rest().chars().next().map_or(1, char::len_utf8);
    }

    fn eat(&mut self, b: u8) -> bool {
        if self.peek() == Some(b) {
            self.pos += 1;
            true
        } else {
            false
        }
    }

    fn value(&mut self, depth: usize) -> Result<RonNode, SyntaxError> {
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

    fn is_raw_ident(&self) -> bool {
        self.peek() == Some(b'r')
            && self.peek_at(1) == Some(b'#')
            && self.peek_at(2).is_some_and(is_raw_ident_char)
    }

    /// An identifier or raw identifier (`r#name.with-dots`), and its span.
    fn identifier(&mut self) -> Result<(String, Range<usize>), SyntaxError> {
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
    fn at_field_name(&mut self) -> bool {
        let saved = self.pos;
        let is_field =
            self.identifier().is_ok() && self.skip_trivia().is_ok() && self.peek() == Some(b':');
        self.pos = saved;
        is_field
    }

    /// `(...)` after an optional name: unit, struct or tuple, decided by whether the first
    /// entry is `name:`.
    fn parenthesized(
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
    fn separator(&mut self, close: u8, expected: &str) -> Result<bool, SyntaxError> {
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
    fn sequence(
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

    fn list(&mut self, start: usize, depth: usize) -> Result<RonNode, SyntaxError> {
        self.pos += 1; // `[`
        let items = self.sequence(b']', "expected `,` or `]` in a list", depth)?;
        Ok(RonNode::new(RonValue::List(items), start..self.pos))
    }

    fn map(&mut self, start: usize, depth: usize) -> Result<RonNode, SyntaxError> {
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

    /// `"..."` with RON's escapes: `\" \' \\ \n \r \t \0 \xHH \u{H..}`.
    fn escaped_string(&mut self) -> Result<String, SyntaxError> {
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
    fn escape(&mut self) -> Result<char, SyntaxError> {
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
    fn raw_string(&mut self) -> Result<String, SyntaxError> {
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

    fn char_literal(&mut self, start: usize) -> Result<RonNode, SyntaxError> {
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
    fn number(&mut self, start: usize) -> Result<RonNode, SyntaxError> {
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

/// Print a (sub)tree as compact RON that `ron` reads back to the same value.
pub fn print(node: &RonNode) -> String {
    let mut out = String::new();
    write_value(&mut out, node);
    out
}

impl std::fmt::Display for RonNode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&print(self))
    }
}

fn write_value(out: &mut String, node: &RonNode) {
    match &node.value {
        RonValue::Unit => out.push_str("()"),
        RonValue::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        RonValue::Number(text) => out.push_str(text),
        RonValue::Str(s) => {
            out.push('"');
            for c in s.chars() {
                write_escaped(out, c, '"');
            }
            out.push('"');
        }
        RonValue::Char(c) => {
            out.push('\'');
            write_escaped(out, *c, '\'');
            out.push('\'');
        }
        RonValue::Ident(name) => write_ident(out, name),
        RonValue::List(items) => {
            out.push('[');
            write_items(out, items);
            out.push(']');
        }
        RonValue::Map(entries) => {
            out.push('{');
            for (i, e) in entries.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_value(out, &e.key);
                out.push_str(": ");
                write_value(out, &e.value);
            }
            out.push('}');
        }
        RonValue::Struct { name, fields } => {
            if let Some(name) = name {
                write_ident(out, name);
            }
            out.push('(');
            for (i, f) in fields.iter().enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                write_ident(out, &f.name);
                out.push_str(": ");
                write_value(out, &f.value);
            }
            out.push(')');
        }
        RonValue::Tuple { name, items } => {
            if let Some(name) = name {
                write_ident(out, name);
            }
            out.push('(');
            write_items(out, items);
            out.push(')');
        }
    }
}

fn write_items(out: &mut String, items: &[RonNode]) {
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_value(out, item);
    }
}

/// A plain identifier as is, anything else as a raw identifier `r#...`.
fn write_ident(out: &mut String, name: &str) {
    let plain =
        name.bytes().next().is_some_and(is_ident_start) && name.bytes().all(is_ident_continue);
    if !plain {
        out.push_str("r#");
    }
    out.push_str(name);
}

fn write_escaped(out: &mut String, c: char, quote: char) {
    match c {
        '\\' => out.push_str("\\\\"),
        '\n' => out.push_str("\\n"),
        '\r' => out.push_str("\\r"),
        '\t' => out.push_str("\\t"),
        '\0' => out.push_str("\\0"),
        c if c == quote => {
            out.push('\\');
            out.push(c);
        }
        c if c.is_control() => {
            let _ = write!(out, "\\u{{{:x}}}", c as u32);
        }
        c => out.push(c),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> RonNode {
        match parse(text) {
            Ok(n) => n,
            Err(e) => panic!("`{text}` should parse: {e}"),
        }
    }

    fn slice<'a>(text: &'a str, span: &Range<usize>) -> &'a str {
        text.get(span.clone()).unwrap_or("<bad span>")
    }

    #[test]
    fn spans_cover_exactly_the_source_of_each_value() {
        // Expected spans are read off the text by hand.
        let text = r#"Cam( a : 1 , b: "x\"y", c: [1, 2,], d: {"k": Some(3)}, e: None )"#;
        let n = parsed(text);
        assert_eq!(n.span, 0..text.len());
        let fields = n.fields().unwrap_or_default();
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "c", "d", "e"]);
        let a = &fields[0];
        assert_eq!(slice(text, &a.name_span), "a");
        assert_eq!(slice(text, &a.value.span), "1");
        assert_eq!(slice(text, &fields[1].value.span), r#""x\"y""#);
        assert_eq!(fields[1].value.as_str(), Some("x\"y"));
        assert_eq!(slice(text, &fields[2].value.span), "[1, 2,]");
        assert_eq!(slice(text, &fields[3].value.span), r#"{"k": Some(3)}"#);
        assert_eq!(slice(text, &fields[4].value.span), "None");
        assert_eq!(fields[4].value.value, RonValue::Ident("None".into()));
        match &fields[3].value.value {
            RonValue::Map(entries) => {
                assert_eq!(slice(text, &entries[0].value.span), "Some(3)");
            }
            other => panic!("expected a map, got {other:?}"),
        }
    }

    #[test]
    fn scalars_decode_as_rust_would() {
        // Escapes as defined by RON 0.8 (`parse_escape` in ron's parse.rs).
        assert_eq!(
            parsed(r#""a\n\t\\\"\'\0\x41\u{e9}\u{1F600}""#).as_str(),
            Some("a\n\t\\\"'\0A\u{e9}\u{1F600}")
        );
        assert_eq!(
            parsed(r##"r#"no "escapes" \n"#"##).as_str(),
            Some(r#"no "escapes" \n"#)
        );
        assert_eq!(parsed(r#"r"plain""#).as_str(), Some("plain"));
        assert_eq!(parsed("'x'").value, RonValue::Char('x'));
        assert_eq!(parsed(r"'\''").value, RonValue::Char('\''));
        assert_eq!(parsed("true").value, RonValue::Bool(true));
        assert_eq!(parsed("()").value, RonValue::Unit);
        assert_eq!(parsed("r#a.b-c").value, RonValue::Ident("a.b-c".into()));
        let cases: [(&str, f64); 9] = [
            ("42", 42.0),
            ("-7", -7.0),
            ("+1_000", 1000.0),
            ("2.5", 2.5),
            ("-1.5e-3", -1.5e-3),
            ("6E2", 600.0),
            ("0xff", 255.0),
            ("0b101", 5.0),
            (".5", 0.5),
        ];
        for (text, want) in cases {
            let n = parsed(text);
            assert_eq!(n.value, RonValue::Number(text.into()), "{text}");
            assert_eq!(n.as_f64(), Some(want), "{text}");
        }
        assert_eq!(parsed("-inf").as_f64(), Some(f64::NEG_INFINITY));
    }

    #[test]
    fn comments_and_trailing_commas_are_trivia() {
        let text = "// head\n( /* a /* nested */ comment */ a: [1,], // tail\n b: (1, 2,), )";
        let n = parsed(text);
        let b = n.field("b").map(|f| &f.value);
        assert_eq!(
            b.map(|b| slice(text, &b.span)),
            Some("(1, 2,)"),
            "tuple span"
        );
        assert!(
            matches!(b.map(|b| &b.value), Some(RonValue::Tuple { name: None, items }) if items.len() == 2)
        );
    }

    #[test]
    fn syntax_errors_carry_the_offset_of_the_problem() {
        // Offsets counted by hand in each text.
        let cases: [(&str, usize); 9] = [
            ("(a: 1,, b: 2)", 6),
            ("(a: 1 b: 2)", 6),
            ("\"abc", 0),
            ("[1, 2", 5),
            ("(a 1)", 3),
            ("{\"k\" 1}", 5),
            ("/* open", 0),
            ("1 2", 2),
            ("'ab'", 2),
        ];
        for (text, offset) in cases {
            match parse(text) {
                Err(e) => assert_eq!(e.offset, offset, "`{text}`: {e}"),
                Ok(n) => panic!("`{text}` should not parse, got {n:?}"),
            }
        }
    }

    #[test]
    fn deep_nesting_is_an_error_not_a_stack_overflow() {
        let text = "[".repeat(100_000);
        let e = parse(&text).err().map(|e| e.offset);
        assert_eq!(e, Some(MAX_DEPTH + 1));
    }

    #[test]
    fn printing_round_trips_through_ron_itself() {
        // Independent reference: the `ron` crate's own parser must read the printed text to
        // the same `ron::Value` as the original text.
        let texts = [
            r#"(a: 1, b: "q\"\n\u{1}", c: [1.5, -2e3, 0x10], d: {"k": Some((x: 'c'))}, e: None)"#,
            r##"Named(s: r#"raw "str""#, t: (1, true, ()), u: Variant(2, 3), v: [])"##,
            "/* c */ [ (a: 1,), {}, (), ]",
        ];
        for text in texts {
            let printed = print(&parsed(text));
            let want: Result<ron::Value, _> = ron::from_str(text);
            let got: Result<ron::Value, _> = ron::from_str(&printed);
            assert!(want.is_ok(), "ron rejects the original `{text}`");
            assert_eq!(got.ok(), want.ok(), "printed `{printed}` from `{text}`");
            // And our own parser reads the printed text to the same tree shape.
            assert_eq!(print(&parsed(&printed)), printed);
        }
    }

    #[test]
    fn set_path_inserts_and_replaces_nested_fields() {
        let mut n = parsed("(a: 1, lens: Some((focal: 50)))");
        let v = |t: &str| parsed(t);
        assert_eq!(n.set_path(&["a".into()], v("2")), Ok(()));
        assert_eq!(
            n.set_path(&["lens".into(), "focal".into()], v("35")),
            Ok(())
        );
        assert_eq!(
            n.set_path(&["new".into(), "deep".into()], v("\"x\"")),
            Ok(())
        );
        assert_eq!(
            print(&n),
            r#"(a: 2, lens: Some((focal: 35)), new: (deep: "x"))"#
        );
        let mut unit = parsed("()");
        assert_eq!(unit.set_path(&["spec".into()], v("\"A\"")), Ok(()));
        assert_eq!(print(&unit), r#"(spec: "A")"#);
        assert_eq!(
            n.set_path(&["a".into(), "b".into()], v("1")),
            Err("`a` is a number, not a struct with fields".to_string())
        );
    }
}
