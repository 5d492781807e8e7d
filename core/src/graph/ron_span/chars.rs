//! The bytes of an identifier, bare (`Auto`) or raw (`r#1.5-x`).

pub(super) fn is_ident_start(b: u8) -> bool {
    b.is_ascii_alphabetic() || b == b'_'
}

pub(super) fn is_ident_continue(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// Characters RON allows in a raw identifier `r#...`.
pub(super) fn is_raw_ident_char(b: u8) -> bool {
    is_ident_continue(b) || b == b'.' || b == b'+' || b == b'-'
}
