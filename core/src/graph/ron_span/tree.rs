//! The span tree: every value with the bytes of the source it came from.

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

pub(super) fn number_to_f64(text: &str) -> Option<f64> {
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
