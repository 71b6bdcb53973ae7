//! gta1: a native inference server for GUI grounding models of the Qwen2.5-VL architecture.
//!
//! Data flows one way (see `docs/architecture.md`; comments citing "spec §N" mean `docs/qwen2_5_vl.md`):
//! screenshot → [`preprocess`] → pixel values; messages → [`prompt`] → token ids; both → [`model`] →
//! [`generate`] → text.

pub mod backend;
pub mod bench;
pub mod engine;
pub mod error;
pub mod generate;
pub mod grounding;
pub mod kernels;
pub mod memory;
pub mod model;
pub mod pipeline;
pub mod preprocess;
pub mod prompt;
pub mod screen;
pub mod server;

pub use error::{Error, Result};

#[cfg(test)]
mod test_util;
