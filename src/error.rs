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
    /// The checkpoint's own code or numbers misbehaved at run time: a chat template over its budget, NaN or
    /// infinite logits. Never the request's fault.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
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
    /// The model does not fit the memory available (said before loading, with what to try).
    #[error("not enough memory: {0}")]
    Memory(String),
    /// The caller stopped wanting the result (client gone, timeout).
    #[error("cancelled")]
    Cancelled,
    /// A fault of the server or the model, not of the request (e.g. decoding generated tokens failed).
    #[error("internal error: {0}")]
    Internal(String),
    /// A tensor operation failed: a bug or a model problem, never the request's fault (inputs are validated
    /// before they reach tensors).
    #[error(transparent)]
    Candle(#[from] candle_core::Error),
}

/// Whose fault an error is: what decides 400 against 500 and exit code 2 against 1, in one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cause {
    /// The request or its inputs (bad image, too many tokens, unknown token, bad instruction).
    Input,
    /// The server, the checkpoint or the model (weights, configs, tensor shapes, decoding).
    Server,
    Cancelled,
}

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn cause(&self) -> Cause {
        match self {
            Error::Image(_) | Error::Input(_) | Error::Prompt(_) => Cause::Input,
            Error::Cancelled => Cause::Cancelled,
            Error::Io { .. }
            | Error::Config { .. }
            | Error::Checkpoint(_)
            | Error::Weights(_)
            | Error::Memory(_)
            | Error::Internal(_)
            | Error::Candle(_) => Cause::Server,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}
