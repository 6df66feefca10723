/*!
Text files a user hands the program (`--config`, `--params-file`, sphere files): only regular
files (a FIFO, `/dev/stdin` or a device would block the reader or never end), opened without
blocking, their size checked before a byte is read, read within that bound; and, where the
caller says so ([`Access`]), only from directories allowed beforehand (a set that arrives over
the network must not make the node read what it likes). Errors name the file and the kind of
fault, never its content.
*/

use std::io::Read;
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// Why a text file was refused (each names the file).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TextFileError {
    /// It could not be opened or read.
    #[error("{path}: {why}")]
    Io {
        /// The file.
        path: String,
        /// What failed (the system's words).
        why: String,
    },
    /// Not a regular file (a FIFO, a device, a directory).
    #[error("{path}: not a regular file")]
    NotAFile {
        /// The file.
        path: String,
    },
    /// Larger than the bound.
    #[error("{path}: larger than {max} bytes")]
    TooLarge {
        /// The file.
        path: String,
        /// The bound.
        max: u64,
    },
    /// Not UTF-8.
    #[error("{path}: not UTF-8 text")]
    NotText {
        /// The file.
        path: String,
    },
    /// Outside the directories the operator allowed.
    #[error("{path}: outside the directories files may be read from ({allowed})")]
    NotAllowed {
        /// The file.
        path: String,
        /// The allowed directories, and where each comes from.
        allowed: String,
    },
}

/// Where files may be read from: anywhere (the command line: the operator names the file), or
/// only below directories allowed beforehand, each with the reason it is allowed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Access {
    /// None: anywhere. Some: each directory (canonical) and why it is allowed.
    allowed: Option<Vec<(PathBuf, String)>>,
}

impl Access {
    /// Any file may be read.
    pub fn anywhere() -> Self {
        Self { allowed: None }
    }

    /// Only files below these directories (with the reason each is allowed); a directory that
    /// does not exist allows nothing.
    pub fn within(dirs: impl IntoIterator<Item = (PathBuf, String)>) -> Self {
        let allowed = dirs.into_iter().filter_map(|(d, why)| d.canonicalize().ok().map(|c| (c, why))).collect();
        Self { allowed: Some(allowed) }
    }

    /// `path` as it will be read (symbolic links resolved), or why it may not be.
    pub fn check(&self, path: &Path) -> Result<PathBuf, TextFileError> {
        let shown = || crate::registry::short_path(path);
        let Some(allowed) = &self.allowed else { return Ok(path.to_path_buf()) };
        let real = path.canonicalize().map_err(|e| TextFileError::Io { path: shown(), why: e.kind().to_string() })?;
        if allowed.iter().any(|(d, _)| real.starts_with(d)) {
            return Ok(real);
        }
        let list: Vec<String> = allowed.iter().map(|(d, why)| format!("{} ({why})", d.display())).collect();
        let allowed = if list.is_empty() { "none".to_string() } else { list.join(", ") };
        Err(TextFileError::NotAllowed { path: shown(), allowed })
    }
}

/// The text of the regular file `path`, at most `max_bytes` long, if `access` allows it.
pub fn read_bounded(path: &Path, max_bytes: u64, access: &Access) -> Result<String, TextFileError> {
    let bytes = read_bytes_bounded(path, max_bytes, access)?;
    String::from_utf8(bytes).map_err(|_| TextFileError::NotText { path: crate::registry::short_path(path) })
}

/// The bytes of the regular file `path` (a mesh), at most `max_bytes`, if `access` allows it.
pub fn read_bytes_bounded(path: &Path, max_bytes: u64, access: &Access) -> Result<Vec<u8>, TextFileError> {
    let path = access.check(path)?;
    let shown = || crate::registry::short_path(&path);
    let io = |e: std::io::Error| TextFileError::Io { path: shown(), why: e.kind().to_string() };
    // Not blocking on open (a FIFO waits for a writer); the type and size from the open file.
    let f = std::fs::OpenOptions::new().read(true).custom_flags(O_NONBLOCK).open(&path).map_err(io)?;
    let meta = f.metadata().map_err(io)?;
    if !meta.is_file() {
        return Err(TextFileError::NotAFile { path: shown() });
    }
    if meta.len() > max_bytes {
        return Err(TextFileError::TooLarge { path: shown(), max: max_bytes });
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    f.take(max_bytes + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > max_bytes {
        return Err(TextFileError::TooLarge { path: shown(), max: max_bytes });
    }
    Ok(bytes)
}

/// `O_NONBLOCK` of Linux and the BSDs (std has no name for it).
#[cfg(target_os = "linux")]
const O_NONBLOCK: i32 = 0o4000;
#[cfg(not(target_os = "linux"))]
const O_NONBLOCK: i32 = 0x4;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_within_their_bound_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.yaml");
        std::fs::write(&p, "dt: 0.1\n").unwrap();
        assert_eq!(read_bounded(&p, 100, &Access::anywhere()).unwrap(), "dt: 0.1\n");
        assert!(matches!(read_bounded(&p, 4, &Access::anywhere()), Err(TextFileError::TooLarge { max: 4, .. })));
        assert!(matches!(read_bounded(Path::new("/dev/zero"), 1 << 20, &Access::anywhere()), Err(TextFileError::NotAFile { .. })));
        assert!(matches!(read_bounded(dir.path(), 1 << 20, &Access::anywhere()), Err(TextFileError::NotAFile { .. })));
        // A FIFO with no writer: refused at once, not waited on.
        let fifo = dir.path().join("fifo");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let t0 = std::time::Instant::now();
        assert!(matches!(read_bounded(&fifo, 1 << 20, &Access::anywhere()), Err(TextFileError::NotAFile { .. })));
        assert!(t0.elapsed().as_secs_f64() < 1.0);
        assert!(matches!(read_bounded(Path::new("/nonexistent/p.yaml"), 10, &Access::anywhere()), Err(TextFileError::Io { .. })));
    }

    #[test]
    fn outside_the_allowed_directories_nothing_is_read() {
        let dir = tempfile::tempdir().unwrap();
        let inside = dir.path().join("in.yml");
        std::fs::write(&inside, "x: 1\n").unwrap();
        let access = Access::within([(dir.path().to_path_buf(), "the start-up file's".to_string())]);
        assert_eq!(read_bounded(&inside, 100, &access).unwrap(), "x: 1\n");
        // A path that climbs out, and a link that points out, are both outside.
        let climb = dir.path().join("../../etc/passwd");
        let link = dir.path().join("link.yml");
        std::os::unix::fs::symlink("/etc/passwd", &link).unwrap();
        for p in [climb.as_path(), link.as_path(), Path::new("/etc/passwd")] {
            let e = read_bounded(p, 1 << 20, &access).unwrap_err();
            assert!(matches!(&e, TextFileError::NotAllowed { allowed, .. } if allowed.contains("the start-up file's")), "{e}");
        }
    }
}
