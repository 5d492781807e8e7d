//! Rendering graph diagnostics, each once, rustc-style: one greppable header line
//! `path:line:col: error[code]: …`, then the source line(s) with the span underlined, then the
//! help.
//!
//! ```text
//! graph.ron:7:19: error[unknown-type]: node `trace`: unknown node type `nband_trac`
//!    |
//!  7 |             type: "nband_trac",
//!    |                   ^^^^^^^^^^^^
//!    = help: did you mean `nband_trace`?
//! ```
//!
//! (An earlier version printed the header and then ariadne's report, which repeats the message
//! in its own header: every problem appeared twice.)

use specgraph_core::graph::LoadError;

/// Most source lines a span is shown over; longer spans show their first lines and `…`.
const MAX_LINES: usize = 4;

pub fn print_load_error(e: &LoadError) {
    eprint!("{}", render_load_error(e));
}

/// The whole report as text (what [`print_load_error`] prints).
pub fn render_load_error(e: &LoadError) -> String {
    let path = e.path.display().to_string();
    let mut out = String::new();
    for d in &e.diagnostics {
        out += &d.header(&path);
        out.push('\n');
        if let (Some(span), true) = (&d.span, d.line > 0) {
            out += &snippet(&e.text, span.clone(), d.line);
        }
        if let Some(h) = d.help_text() {
            out += &format!("   = help: {h}\n");
        }
    }
    out += &e.summary();
    out.push('\n');
    out
}

/// The lines of `text` that `span` covers (the first is `first_line`, 1-based), each with `^`
/// under the part of it inside the span.
fn snippet(text: &str, span: std::ops::Range<usize>, first_line: usize) -> String {
    let start = floor_boundary(text, span.start);
    let end = floor_boundary(text, span.end.max(start));
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let last = first_line + text[start..end].matches('\n').count();
    let width = last.to_string().len();
    let pad = " ".repeat(width);
    let mut out = format!(" {pad} |\n");
    let mut offset = line_start;
    for (k, line) in text[line_start..].split('\n').enumerate() {
        let number = first_line + k;
        if number > last {
            break;
        }
        if k == MAX_LINES {
            out += &format!(" {pad} | …\n");
            break;
        }
        let raw_len = line.len();
        let line = line.strip_suffix('\r').unwrap_or(line);
        // The part of this line inside the span, in chars (as editors count columns).
        let from = start.max(offset) - offset;
        let to = (end.min(offset + line.len()).max(start.max(offset))) - offset;
        let lead = line.get(..from).map_or(0, |s| s.chars().count());
        let marked = line.get(from..to).map_or(0, |s| s.chars().count()).max(1);
        let (shown, lead, marked) = window(line, lead, marked);
        out += &format!(" {number:>width$} | {shown}\n");
        out += &format!(" {pad} | {}{}\n", " ".repeat(lead), "^".repeat(marked));
        offset += raw_len + 1;
    }
    out
}

/// Most characters of a source line shown; a longer line (a 1 MB string param, 100 000 `[`)
/// is shown around the span, `…` marking what is left out.
const MAX_LINE_CHARS: usize = 160;
/// Characters shown before the span's start on a cut line.
const CONTEXT_BEFORE: usize = 40;

/// `line` cut to at most [`MAX_LINE_CHARS`] characters around the span that starts `lead`
/// characters in and is `marked` long; the span's start and length within what is shown.
fn window(line: &str, lead: usize, marked: usize) -> (String, usize, usize) {
    let total = line.chars().count();
    if total <= MAX_LINE_CHARS {
        return (line.to_string(), lead, marked);
    }
    let first = lead.saturating_sub(CONTEXT_BEFORE).min(total);
    let last = (first + MAX_LINE_CHARS).min(total);
    let mut shown: String = line.chars().skip(first).take(last - first).collect();
    let before = usize::from(first > 0);
    if first > 0 {
        shown.insert(0, '…');
    }
    if last < total {
        shown.push('…');
    }
    let lead = lead - first + before;
    let marked = marked
        .min(last.saturating_sub(lead - before + first))
        .max(1);
    (shown, lead, marked)
}

fn floor_boundary(text: &str, offset: usize) -> usize {
    let mut o = offset.min(text.len());
    while o > 0 && !text.is_char_boundary(o) {
        o -= 1;
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use specgraph_core::graph::Diagnostic;

    fn error(text: &str, span: std::ops::Range<usize>, line: usize, col: usize) -> LoadError {
        LoadError {
            path: "g.ron".into(),
            text: text.into(),
            diagnostics: vec![Diagnostic {
                code: "unknown-type",
                message: "unknown node type `foo`".into(),
                node: Some("n".into()),
                span: Some(span),
                line,
                col,
                help: Some("did you mean `bar`?".into()),
            }],
        }
    }

    #[test]
    fn each_problem_is_printed_once_with_its_line_underlined() {
        let text = "(nodes: [\n  (id: \"n\", type: \"foo\"),\n])\n";
        let at = text.find("\"foo\"").unwrap();
        let r = render_load_error(&error(text, at..at + 5, 2, 19));
        // The carets start under the opening quote: column 19 of the source line, which is
        // printed after the same five-character gutter (" 2 | ") as the caret line ("   | ").
        assert_eq!(
            r,
            "g.ron:2:19: error[unknown-type]: node `n`: unknown node type `foo`\n   |\n 2 |   (id: \"n\", type: \"foo\"),\n   |                   ^^^^^\n   = help: did you mean `bar`?\ng.ron: 1 problem(s); nothing was run\n"
        );
        assert_eq!(r.matches("unknown node type").count(), 1, "{r}");
    }

    #[test]
    fn spans_over_several_lines_and_odd_offsets_do_not_panic() {
        let text = "(a: [\n  1,\n  2,\n  3,\n  4,\n  5,\n])é";
        let r = render_load_error(&error(text, 3..text.len(), 1, 4));
        assert!(r.contains("| …\n"), "{r}");
        let r = render_load_error(&error(text, text.len() - 1..text.len() + 9, 7, 3));
        assert!(r.contains("^"), "{r}");
        let r = render_load_error(&error("", 0..0, 1, 1));
        assert!(r.contains(" 1 | \n"), "{r}");
    }
}
