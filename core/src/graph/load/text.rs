//! Places in the graph text: byte offsets → line:column, and `ron`'s positions inside a
//! params slice → the smallest part of the span tree there.

use std::ops::Range;

use crate::graph::ron_span::{RonNode, RonValue};

/// Byte offset → 1-based line and column (columns count chars, as editors do).
pub(super) struct LineIndex {
    starts: Vec<usize>,
}

impl LineIndex {
    pub(super) fn new(text: &str) -> Self {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        LineIndex { starts }
    }

    pub(super) fn line_col(&self, text: &str, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(text, offset);
        let line = self.starts.partition_point(|s| *s <= offset).max(1);
        let start = self.starts.get(line - 1).copied().unwrap_or(0);
        let col = text.get(start..offset).map_or(0, |s| s.chars().count()) + 1;
        (line, col)
    }
}

pub(super) fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while o > 0 && !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

/// `ron`'s 1-based (line, byte column) inside `slice` → byte offset inside `slice`. Line 1
/// starts at the slice's first byte, which in the file is somewhere in the middle of a line;
/// converting to an offset first and to a file line:col after avoids that trap.
pub(super) fn offset_in_slice(slice: &str, line: usize, col: usize) -> usize {
    let line_start = if line <= 1 {
        Some(0)
    } else {
        slice.match_indices('\n').nth(line - 2).map(|(i, _)| i + 1)
    };
    match line_start {
        Some(start) => (start + col.saturating_sub(1)).min(slice.len()),
        None => slice.len(),
    }
}

/// The smallest part of `node` at `offset` (end inclusive, since `ron` reports many errors just
/// after the token): a field name if the offset is on or just after one, else the innermost
/// value.
pub(super) fn locate(node: &RonNode, offset: usize) -> Option<Range<usize>> {
    if offset < node.span.start || offset > node.span.end {
        return None;
    }
    let inner = match &node.value {
        RonValue::Struct { fields, .. } => fields.iter().find_map(|f| {
            if f.name_span.start <= offset && offset <= f.name_span.end {
                Some(f.name_span.clone())
            } else {
                locate(&f.value, offset)
            }
        }),
        RonValue::List(items) | RonValue::Tuple { items, .. } => {
            items.iter().find_map(|i| locate(i, offset))
        }
        RonValue::Map(entries) => entries
            .iter()
            .find_map(|e| locate(&e.key, offset).or_else(|| locate(&e.value, offset))),
        _ => None,
    };
    Some(inner.unwrap_or_else(|| node.span.clone()))
}
