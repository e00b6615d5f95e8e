//! Errors of the engine. Each says what failed and, for user input, which field.

use crate::io::IoError;
use crate::scene::SceneError;

/// Any failure of the engine.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The scene is valid JSON but physically unusable (for example dt too large).
    #[error("{0}")]
    Physics(String),
    /// `--device cuda` was asked for but no GPU could be used.
    #[error("CUDA device unavailable: {0}")]
    NoGpu(String),
    /// A CUDA driver call failed.
    #[error("CUDA error during {stage}: {message}")]
    Cuda {
        /// The pipeline stage or setup step that failed.
        stage: &'static str,
        /// The driver's message.
        message: String,
    },
    /// The run became unstable and was stopped.
    #[error("{0}")]
    Unstable(String),
    /// Writing output failed.
    #[error(transparent)]
    Io(#[from] IoError),
}
