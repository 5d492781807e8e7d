//! Quoting a user's input in a message, cut short (issue 23).
//!
//! **Architecture Invariant:** a message that quotes a value the user gave (a param, a `--set`
//! value, a cell of a CSV, a line of a mesh) quotes it through [`excerpt`], so one 50 MB string
//! param cannot put 150 MB on stderr (once in the message, once in the help, once in the source
//! snippet). The excerpt says how long the whole was, so the user still knows what they gave.

use std::borrow::Cow;

/// Most characters of an input a message quotes.
pub const MAX_QUOTED_CHARS: usize = 200;

/// `text` if it has at most [`MAX_QUOTED_CHARS`] characters, else its first ones, `…` and the
/// whole length (`abc… (1048576 characters)`). Cut on a character, never inside one.
pub fn excerpt(text: &str) -> Cow<'_, str> {
    excerpt_to(text, MAX_QUOTED_CHARS)
}

/// As [`excerpt`], at most `max` characters of `text`.
pub fn excerpt_to(text: &str, max: usize) -> Cow<'_, str> {
    match text.char_indices().nth(max) {
        None => Cow::Borrowed(text),
        Some((cut, _)) => {
            let total = text.chars().count();
            Cow::Owned(format!("{}… ({total} characters)", &text[..cut]))
        }
    }
}

/// `message` with every backquoted part (`` `…` ``) longer than [`MAX_QUOTED_CHARS`] cut by
/// [`excerpt`], and the whole cut to `max_total` characters: for messages built by code that
/// quotes values it did not check the length of (a node's `check`, a parser's error).
pub fn shorten_quotes(message: &str, max_total: usize) -> Cow<'_, str> {
    if message.len() <= MAX_QUOTED_CHARS {
        return Cow::Borrowed(message);
    }
    let mut out = String::new();
    let mut inside = false;
    for (k, part) in message.split('`').enumerate() {
        if k > 0 {
            out.push('`');
        }
        if inside {
            out += &excerpt(part);
        } else {
            out += part;
        }
        inside = !inside;
    }
    match excerpt_to(&out, max_total) {
        Cow::Borrowed(_) => Cow::Owned(out),
        Cow::Owned(cut) => Cow::Owned(cut),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_text_is_unchanged_and_long_text_is_cut_with_its_length() {
        assert_eq!(excerpt("D65"), "D65");
        let exact = "x".repeat(MAX_QUOTED_CHARS);
        assert_eq!(excerpt(&exact), exact.as_str());
        let long = "é".repeat(1 << 20);
        let cut = excerpt(&long);
        assert_eq!(
            cut,
            format!("{}… (1048576 characters)", "é".repeat(MAX_QUOTED_CHARS))
        );
    }

    #[test]
    fn long_quoted_parts_of_a_message_are_cut_and_the_rest_kept() {
        let value = "A".repeat(1 << 20);
        let m = format!("unknown illuminant `{value}` (did you mean `D65`?)");
        let s = shorten_quotes(&m, 2000);
        assert_eq!(
            s,
            format!(
                "unknown illuminant `{}… (1048576 characters)` (did you mean `D65`?)",
                "A".repeat(MAX_QUOTED_CHARS)
            )
        );
        let unquoted = "B".repeat(5000);
        assert_eq!(shorten_quotes(&unquoted, 1000).chars().count(), 1000 + 19);
    }
}
