//! The printer: a span tree back to RON text.

use std::fmt::Write as _;

use super::chars::{is_ident_continue, is_ident_start};
use super::tree::{RonNode, RonValue};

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

pub(super) fn write_value(out: &mut String, node: &RonNode) {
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

pub(super) fn write_items(out: &mut String, items: &[RonNode]) {
    for (i, item) in items.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        write_value(out, item);
    }
}

/// A plain identifier as is, anything else as a raw identifier `r#...`.
pub(super) fn write_ident(out: &mut String, name: &str) {
    let plain =
        name.bytes().next().is_some_and(is_ident_start) && name.bytes().all(is_ident_continue);
    if !plain {
        out.push_str("r#");
    }
    out.push_str(name);
}

pub(super) fn write_escaped(out: &mut String, c: char, quote: char) {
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
