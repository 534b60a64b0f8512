//! Reading and writing files as the renderer's contract asks: an input is a regular file of
//! bounded size (never a pipe or a device read forever), an output appears whole or not at all.

use crate::error::{Error, Result};
use std::path::Path;

/// Why `path` cannot be read as an input file, if it cannot: empty, a directory, not a regular
/// file (a pipe, socket or device: `/dev/zero` would be read forever), or over `cap` bytes. A
/// missing file is not refused here (its reader says "no such file").
pub fn regular_file_problem(path: &Path, cap: u64) -> Option<String> {
    if path.as_os_str().is_empty() {
        return Some("empty path".into());
    }
    let meta = std::fs::metadata(path).ok()?;
    if meta.is_dir() {
        Some("is a directory, not a file".into())
    } else if !meta.is_file() {
        Some("is not a regular file (a pipe, socket or device)".into())
    } else if meta.len() > cap {
        Some(format!("is {} bytes, over the limit of {cap} for one input file", meta.len()))
    } else {
        None
    }
}

/// The contents of the regular file `path` (at most `cap` bytes), or a one-line reason.
pub fn read_regular(path: &Path, cap: u64) -> Result<Vec<u8>, std::io::Error> {
    if let Some(problem) = regular_file_problem(path, cap) {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, problem));
    }
    std::fs::read(path)
}

/// Write `bytes` to `path` atomically (temp file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| Error::file(path, format!("cannot write: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_directories_empty_paths_and_big_files_are_refused() {
        assert_eq!(regular_file_problem(Path::new(""), 10).as_deref(), Some("empty path"));
        assert!(regular_file_problem(Path::new("."), 10).unwrap().contains("directory"));
        assert!(regular_file_problem(Path::new("/dev/zero"), 10).unwrap().contains("not a regular file"));
        let f = std::env::temp_dir().join(format!("ibl-limits-{}", std::process::id()));
        std::fs::write(&f, [0u8; 64]).unwrap();
        assert!(regular_file_problem(&f, 63).unwrap().contains("over the limit of 63"));
        assert_eq!(regular_file_problem(&f, 64), None);
        assert_eq!(read_regular(&f, 64).unwrap().len(), 64);
        std::fs::remove_file(&f).unwrap();
        assert_eq!(regular_file_problem(Path::new("/no/such/file"), 10), None);
    }
}
