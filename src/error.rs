//! The library's error type. The CLI maps it to exit codes (see `main.rs`
//! and the README): usage 2, bad scene input 3, validation failure 4, and
//! everything else (runtime or Vulkan failure) 1.

use crate::scene::SceneError;
use crate::vk::GpuError;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Scene(#[from] SceneError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("image output: {0}")]
    Image(String),
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Truth(#[from] crate::truth::TruthError),
}
