//! Error types shared by the library. Each variant says what was wrong and, where it can, how to fix it.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A checkpoint file is missing or unreadable.
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A config file is malformed or misses a required field.
    #[error("invalid config {path}: {message}")]
    Config { path: PathBuf, message: String },
    /// A weight is absent or has the wrong shape.
    #[error("weights: {0}")]
    Weights(String),
    /// The image could not be decoded or is outside the accepted sizes.
    #[error("image: {0}")]
    Image(String),
    /// The prompt could not be rendered or tokenised.
    #[error("prompt: {0}")]
    Prompt(String),
    /// Inputs are inconsistent (e.g. image tokens vs images).
    #[error("invalid input: {0}")]
    Input(String),
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
