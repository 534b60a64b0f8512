//! Reading and writing files as the renderer's contract asks: an input is a regular file of
//! bounded size (never a pipe or a device read forever), an output appears whole or not at all.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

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

fn invalid(problem: impl Into<String>) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidInput, problem.into())
}

/// `path` opened for reading as a regular file of at most `cap` bytes, checked on the opened
/// file itself (a path swapped for a pipe after [`regular_file_problem`] looked is still
/// refused: the open does not wait for a writer, O_NONBLOCK) -> (the file, its length).
pub fn open_regular(path: &Path, cap: u64) -> Result<(std::fs::File, u64), std::io::Error> {
    if let Some(problem) = regular_file_problem(path, cap) {
        return Err(invalid(problem));
    }
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options.open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(invalid("is not a regular file (a pipe, socket or device)"));
    }
    if meta.len() > cap {
        return Err(invalid(format!("is {} bytes, over the limit of {cap} for one input file", meta.len())));
    }
    Ok((file, meta.len()))
}

/// The contents of the regular file `path`, or a one-line reason: at most `cap` bytes, and
/// never more than the size it reports — a file whose size is a lie (`/proc/self/pagemap`
/// reports 0 and holds gigabytes) is refused after one byte too many, not read until memory
/// runs out.
pub fn read_regular(path: &Path, cap: u64) -> Result<Vec<u8>, std::io::Error> {
    use std::io::Read;
    let (file, len) = open_regular(path, cap)?;
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(len + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > len {
        return Err(invalid(format!(
            "holds more than the {len} bytes its size says (a /proc or other synthetic file is not an input)"
        )));
    }
    Ok(bytes)
}

/// Temporary files (and output locks) this process has made and not yet renamed or removed,
/// and whether a signal is ending the process (then no new one is made): the signal thread
/// ([`install_signal_cleanup`]) removes them all before the process exits.
static TEMPS: std::sync::Mutex<(bool, Vec<PathBuf>)> = std::sync::Mutex::new((false, Vec::new()));

fn register(p: &Path) -> std::io::Result<()> {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    if t.0 {
        return Err(std::io::Error::new(std::io::ErrorKind::Interrupted, "the process is ending on a signal"));
    }
    t.1.push(p.to_path_buf());
    Ok(())
}

fn forget(p: &Path) {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    t.1.retain(|q| q != p);
}

/// Remove every registered temporary file and lock, and refuse new ones (a signal is ending
/// the process).
pub fn abandon_temps() {
    let mut t = TEMPS.lock().unwrap_or_else(|e| e.into_inner());
    t.0 = true;
    for p in t.1.drain(..) {
        let _ = std::fs::remove_file(&p);
    }
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp{}", std::process::id()))
}

/// `bytes` into a registered temporary file beside `path` (removed again on failure).
fn write_temp(path: &Path, bytes: &[u8]) -> std::io::Result<PathBuf> {
    let tmp = temp_name(path);
    register(&tmp)?;
    match std::fs::write(&tmp, bytes) {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            forget(&tmp);
            Err(e)
        }
    }
}

/// Write `bytes` to `path` atomically (temp file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    publish(&[(path, bytes)])
}

/// Write a set of files whole or not at all: every one to a temporary name first, then (when
/// all are written and no target is a folder) renamed into place. A failure before the renames
/// leaves the folder as it was; the renames themselves fail only when the folder changes under
/// them (then the files renamed so far are removed again).
pub fn publish(files: &[(&Path, &[u8])]) -> Result<()> {
    let mut temps: Vec<(PathBuf, &Path)> = Vec::new();
    let undo = |temps: &[(PathBuf, &Path)]| {
        for (t, _) in temps {
            let _ = std::fs::remove_file(t);
            forget(t);
        }
    };
    for &(path, bytes) in files {
        if path.is_dir() {
            undo(&temps);
            return Err(Error::file(path, "cannot write: a folder is in its place"));
        }
        match write_temp(path, bytes) {
            Ok(t) => temps.push((t, path)),
            Err(e) => {
                undo(&temps);
                return Err(Error::file(path, format!("cannot write: {e}")));
            }
        }
    }
    for (k, (t, path)) in temps.iter().enumerate() {
        if let Err(e) = std::fs::rename(t, path) {
            for (_, done) in &temps[..k] {
                let _ = std::fs::remove_file(done);
            }
            undo(&temps[k..]);
            return Err(Error::file(path, format!("cannot write: {e}")));
        }
        forget(t);
    }
    Ok(())
}

/// An output folder held by this process ([`lock_dir`]); released on drop.
pub struct DirLock(PathBuf);

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
        forget(&self.0);
    }
}

/// Hold `dir` for writing a frame set: `dir/.ibl.lock` made exclusively, holding this process's
/// id. Another live process's lock is waited for (up to `wait`; frame sets of two renders into
/// one folder are then published one after the other, never mixed), then refused; a lock whose
/// process is gone is taken over.
pub fn lock_dir(dir: &Path, wait: std::time::Duration) -> Result<DirLock> {
    let path = dir.join(".ibl.lock");
    let start = std::time::Instant::now();
    loop {
        register(&path).map_err(|e| Error::file(dir, format!("cannot lock: {e}")))?;
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(mut f) => {
                use std::io::Write;
                let _ = write!(f, "{}", std::process::id());
                return Ok(DirLock(path));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                forget(&path);
                let holder = std::fs::read_to_string(&path).ok().and_then(|s| s.trim().parse::<u32>().ok());
                let alive = holder.is_some_and(|pid| Path::new(&format!("/proc/{pid}")).exists());
                if !alive && holder.is_some() {
                    let _ = std::fs::remove_file(&path); // its process is gone
                    continue;
                }
                if start.elapsed() >= wait {
                    let who = holder.map_or("another process".to_string(), |p| format!("process {p}"));
                    return Err(Error::file(
                        dir,
                        format!("another ibl ({who}) is writing into this folder (its lock: .ibl.lock)"),
                    ));
                }
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            Err(e) => {
                forget(&path);
                return Err(Error::file(dir, format!("cannot lock: {e}")));
            }
        }
    }
}

/// Signals end the run cleanly: SIGINT, SIGTERM and SIGHUP are taken by one thread, which
/// removes this process's temporary files and locks and exits with 128 + the signal; SIGXFSZ
/// (a file-size limit, `ulimit -f`) is ignored, so the write that passed the limit fails with
/// EFBIG and is reported as the write error it is. Call first thing in `main`, before any other
/// thread exists (the threads inherit the blocked mask).
#[cfg(unix)]
pub fn install_signal_cleanup() {
    // SAFETY: plain libc calls on a zeroed sigset owned here, before other threads run.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for s in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::sigaddset(&mut set, s);
        }
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let set = SigSet(set);
        std::thread::Builder::new()
            .name("ibl-signals".into())
            .spawn(move || {
                let set = set;
                let mut sig: libc::c_int = 0;
                // SAFETY: sigwait on the set blocked above.
                if libc::sigwait(&set.0, &mut sig) == 0 {
                    abandon_temps();
                    eprintln!("error: interrupted by signal {sig}: temporary files removed, no frame written");
                    // _exit, not exit: exit's atexit handlers tear down the driver (llvmpipe's
                    // threads, LLVM) while the render thread may still be using it, which can
                    // crash the exit itself; there is nothing left to flush (stderr is
                    // unbuffered, the temporary files are gone).
                    libc::_exit(128 + sig);
                }
            })
            .ok();
    }
}

#[cfg(not(unix))]
pub fn install_signal_cleanup() {}

#[cfg(unix)]
struct SigSet(libc::sigset_t);
// SAFETY: a sigset_t is plain data.
#[cfg(unix)]
unsafe impl Send for SigSet {}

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
