//! The render crate's one error type. Its two kinds print as the engine's `NodeError::File`
//! and `NodeError::Invalid` do, so the node adapter converts them without changing a message.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum RenderError {
    /// A problem with a file that was read (a mesh); the message names what is wrong.
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },
    /// Anything else: bad settings, a bad scene, inputs that do not fit together.
    #[error("{0}")]
    Invalid(String),
}

impl RenderError {
    pub fn file(path: impl Into<PathBuf>, message: impl std::fmt::Display) -> Self {
        RenderError::File {
            path: path.into(),
            message: message.to_string(),
        }
    }

    pub fn invalid(message: impl std::fmt::Display) -> Self {
        RenderError::Invalid(message.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_print_as_written() {
        let e = RenderError::file("a/b.obj", "malformed OBJ");
        assert_eq!(e.to_string(), "a/b.obj: malformed OBJ");
        assert_eq!(RenderError::invalid("bad").to_string(), "bad");
    }
}
