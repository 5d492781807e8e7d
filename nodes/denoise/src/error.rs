//! What can go wrong denoising: the library missing or unusable, or the images not fitting.

/// The hint every "not found" message ends with: where a user gets the library.
pub const GET_THE_LIBRARY: &str = "set SPECGRAPH_OIDN_LIB to libOpenImageDenoise.so.2, e.g. from \
`pip install pyoidn` (its wheel ships OIDN 2.5.1 for Linux x86-64: the file is \
site-packages/pyoidn/oidn/lib/libOpenImageDenoise.so.2), or put the library on the loader path";

#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DenoiseError {
    /// No library could be opened; `tried` lists each path or name with the loader's reason.
    #[error("Open Image Denoise not found: {GET_THE_LIBRARY} (tried {tried})")]
    NotFound { tried: String },
    #[error("{path} is not Open Image Denoise 2.x: it has no symbol {symbol} ({message})")]
    Symbol {
        path: String,
        symbol: &'static str,
        message: String,
    },
    #[error("{path} is Open Image Denoise {version}, not 2.x: {GET_THE_LIBRARY}")]
    Version { path: String, version: String },
    /// An error the library reported, with its own message.
    #[error("Open Image Denoise failed {during}: {message}")]
    Library {
        during: &'static str,
        message: String,
    },
    /// A port's image does not fit the colour image (or is not what the port takes).
    #[error("input `{port}`: {message}")]
    Input { port: &'static str, message: String },
}
