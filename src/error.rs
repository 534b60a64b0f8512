//! The library's error: every failure is one line that names the file (or the GPU step) and the
//! problem. Callers match on the kind; the `ibl` binary prints it and exits with code 2.

use std::io;
use std::path::{Path, PathBuf};

use crate::limits::{MAX_DIMENSION, MAX_PIXELS};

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
        Error::File { path: path.to_path_buf(), message: one_line(&message.to_string()) }
    }
}

/// The library's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Collapse a multi-line message into one line.
pub fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Why a GPU could not be had; the CLI maps this to exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("no GPU adapter: {0} (on a machine without a GPU install Mesa lavapipe: apt-get install mesa-vulkan-drivers)")]
pub struct NoAdapter(pub String);

/// A failure to load a probe. Every message is one line: `"{path}: {problem}"`.
#[derive(Debug, thiserror::Error)]
pub enum ProbeError {
    /// The file does not exist.
    #[error("{}: no such file", .path.display())]
    NotFound {
        /// The missing file.
        path: PathBuf,
    },
    /// Not marked `#[source]`: the message already contains it, and one line is the rule.
    #[error("{}: {error}", .path.display())]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// The I/O error.
        error: io::Error,
    },
    /// The contents could not be decoded.
    #[error("{}: {problem}", .path.display())]
    Decode {
        /// The image file.
        path: PathBuf,
        /// What is wrong with it.
        problem: DecodeProblem,
    },
    /// The image does not fit the layout (or six faces do not form a cube).
    #[error("{}: {problem}", .path.display())]
    Layout {
        /// The image file.
        path: PathBuf,
        /// What does not fit, one line.
        problem: String,
    },
}

impl ProbeError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ProbeError::NotFound { path }
            | ProbeError::Io { path, .. }
            | ProbeError::Decode { path, .. }
            | ProbeError::Layout { path, .. } => path,
        }
    }

    pub(crate) fn io(path: &Path, error: io::Error) -> ProbeError {
        if error.kind() == io::ErrorKind::NotFound {
            ProbeError::NotFound { path: path.to_path_buf() }
        } else {
            ProbeError::Io { path: path.to_path_buf(), error }
        }
    }

    pub(crate) fn decode(path: &Path, problem: DecodeProblem) -> ProbeError {
        ProbeError::Decode { path: path.to_path_buf(), problem }
    }
}

/// What is wrong with a file's contents (without the path; [`ProbeError`] adds it).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecodeProblem {
    /// Not a file of the expected format (its signature is wrong); the message says which.
    #[error("{0}")]
    BadMagic(String),
    /// Empty, or larger than [`MAX_DIMENSION`] / [`MAX_PIXELS`].
    #[error("image is {width}x{height}, {}", size_problem_text(*.width, *.height))]
    BadSize {
        /// Width the header claims, in pixels.
        width: u64,
        /// Height the header claims, in pixels.
        height: u64,
    },
    /// `scanline` is the 0-based index (in file order) of the first incomplete scanline.
    #[error("truncated at scanline {scanline} of {height}")]
    Truncated {
        /// 0-based index (file order) of the first incomplete scanline.
        scanline: u32,
        /// Scanlines the header announced.
        height: u32,
    },
    /// A valid file using a feature we do not read; the message names it.
    #[error("{0}")]
    Unsupported(String),
    /// A malformed file; the message says how.
    #[error("{0}")]
    Invalid(String),
    /// The OpenEXR decoder panicked; the payload is kept (first line) for bug reports.
    #[error("malformed OpenEXR file (decoder panicked: {0})")]
    MalformedExr(String),
}

fn size_problem_text(width: u64, height: u64) -> String {
    if width == 0 || height == 0 {
        "which is empty".to_string()
    } else if width > MAX_DIMENSION as u64 || height > MAX_DIMENSION as u64 {
        format!("larger than the {MAX_DIMENSION} limit")
    } else {
        format!("{} pixels, more than the {MAX_PIXELS} limit", width * height)
    }
}

/// Every error is one line that names the file (and for scene files the line and key).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file does not exist.
    #[error("{}: no such file", .path.display())]
    NotFound {
        /// The missing file.
        path: PathBuf,
    },
    /// Any other failure to read a file (permissions, not UTF-8, ...).
    #[error("{}: {message}", .path.display())]
    Io {
        /// The file that could not be read.
        path: PathBuf,
        /// What went wrong, one line.
        message: String,
    },
    /// A syntax or value error in the scene file. `key` is the dotted path of the offending
    /// key or table (`objects[1].radius`), empty for syntax errors and the top level.
    #[error("{}:{line}: {}{message}", .path.display(), key_prefix(.key))]
    At {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the offending key (for a missing key, of the table that should hold it).
        line: usize,
        /// Dotted key path, e.g. `objects[1].radius`; empty for syntax errors and the top level.
        key: String,
        /// What is wrong, one line.
        message: String,
    },
    /// A mesh file (glTF) that cannot be used.
    #[error("{}: {message}", .path.display())]
    Mesh {
        /// The model file (or the scene file when an object has no material).
        path: PathBuf,
        /// What is wrong, one line.
        message: String,
    },
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}
