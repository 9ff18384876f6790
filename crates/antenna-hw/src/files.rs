//! Reading a file a user names (a configuration, say) without trusting it: a device or a pipe
//! is refused before it is read (`/dev/zero` has no end, and a FIFO blocks whoever opens it
//! until a writer comes), and nothing is read past the size such a file can have.

use std::io::Read;
#[cfg(unix)]
use std::os::unix::fs::OpenOptionsExt;
use std::path::{Path, PathBuf};

/// The largest configuration read: the antenna's TOML is a few kilobytes.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// A file that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: not a regular file (a device, a pipe or a directory)", path.display())]
    NotAFile { path: PathBuf },
    #[error("{}: more than the {limit} bytes a {what} can be", path.display())]
    TooLarge {
        path: PathBuf,
        limit: u64,
        what: &'static str,
    },
}

/// The bytes of the regular file at `path`, refused past `limit` bytes (`what` names the kind
/// of file in the error).
pub fn read(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>, FileError> {
    let io = |source| FileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    // Non-blocking, so that opening a FIFO returns at once; it is refused below. (Windows has
    // no FIFO a path opens that way.)
    #[cfg(unix)]
    options.custom_flags(libc::O_NONBLOCK);
    let file = options.open(path).map_err(io)?;
    if !file.metadata().map_err(io)?.is_file() {
        return Err(FileError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            limit,
            what,
        });
    }
    Ok(bytes)
}

/// The text of the configuration at `path` (at most [`MAX_CONFIG_BYTES`], UTF-8).
pub fn read_config_text(path: &Path) -> Result<String, FileError> {
    String::from_utf8(read(path, MAX_CONFIG_BYTES, "configuration")?).map_err(|e| FileError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A path in a directory of this test alone (tests run in parallel; each removes its own).
    fn temp(test: &str, name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("antenna-files-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    /// Remove a test's file and its directory.
    fn cleaned(path: &Path) {
        let _ = std::fs::remove_file(path);
        if let Some(dir) = path.parent() {
            let _ = std::fs::remove_dir(dir);
        }
    }

    #[test]
    fn a_device_a_pipe_and_a_directory_are_refused_without_being_read() {
        for path in [Path::new("/dev/zero"), Path::new("/dev/null")] {
            assert!(matches!(
                read_config_text(path),
                Err(FileError::NotAFile { .. })
            ));
        }
        let fifo = temp("fifo", "config.fifo");
        let _ = std::fs::remove_file(&fifo);
        let name = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path; mkfifo only creates the node.
        assert_eq!(unsafe { libc::mkfifo(name.as_ptr(), 0o600) }, 0);
        // No writer ever opens it: a blocking open would never return.
        assert!(matches!(
            read_config_text(&fifo),
            Err(FileError::NotAFile { .. })
        ));
        assert!(matches!(
            read_config_text(&std::env::temp_dir()),
            Err(FileError::NotAFile { .. })
        ));
        cleaned(&fifo);
    }

    #[test]
    fn a_file_past_the_limit_is_refused_and_one_at_it_is_read() {
        let path = temp("limit", "big.toml");
        std::fs::write(&path, vec![b'#'; MAX_CONFIG_BYTES as usize + 1]).unwrap();
        assert!(matches!(
            read_config_text(&path),
            Err(FileError::TooLarge {
                limit: MAX_CONFIG_BYTES,
                ..
            })
        ));
        std::fs::write(&path, vec![b'#'; MAX_CONFIG_BYTES as usize]).unwrap();
        assert_eq!(
            read_config_text(&path).unwrap().len() as u64,
            MAX_CONFIG_BYTES
        );
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        assert!(matches!(read_config_text(&path), Err(FileError::Io { .. })));
        cleaned(&path);
    }
}
