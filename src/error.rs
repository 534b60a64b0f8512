//! The library's error: every failure is one line that names the file (or the GPU step) and the
//! problem. Callers match on the kind; the `ibl` binary prints it and exits with code 2.

use std::path::{Path, PathBuf};

pub use crate::gpu::NoAdapter;
pub use crate::probe::ProbeError;
pub use crate::scene::SceneError;

/// Every way the library fails; `Display` is the one-line message.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The scene file (syntax, keys, values, meshes it names).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A probe image (missing, truncated, wrong layout, absurd size).
    #[error(transparent)]
    Probe(#[from] ProbeError),
    /// No usable GPU adapter or device.
    #[error(transparent)]
    NoAdapter(#[from] NoAdapter),
    /// A GPU step failed: validation, device loss, a buffer that would not map.
    #[error("{0}")]
    Gpu(String),
    /// Another file that could not be read, decoded or written (prefiltered folders, vignette
    /// images, dumps).
    #[error("{}: {message}", .path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong, one line.
        message: String,
    },
    /// An output that could not be encoded (PNG, EXR).
    #[error("{0}")]
    Encode(String),
    /// A valid scene this adapter or renderer cannot render (sizes over a device limit, more
    /// lights than the forward pass holds); the message names the file.
    #[error("{0}")]
    Unsupported(String),
}

impl Error {
    /// `path: message` about a file.
    pub fn file(path: &Path, message: impl std::fmt::Display) -> Error {
        Error::File { path: path.to_path_buf(), message: crate::gpu::one_line(&message.to_string()) }
    }
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
