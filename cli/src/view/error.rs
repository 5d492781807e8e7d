//! Why the viewer refused to start or stopped.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("{}: {message}", file.display())]
    Input { file: PathBuf, message: String },
    #[error("{0}")]
    Server(String),
    #[error("{}: {message}", file.display())]
    Output { file: PathBuf, message: String },
}
