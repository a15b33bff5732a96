//! Reading a file that a config names, without trusting what is at that path.
//!
//! A path in a config file can name anything: a FIFO (an ordinary `open` blocks until a writer
//! comes, and a daemon blocked there never publishes a state and ignores SIGTERM), a device
//! (`/dev/zero` reads forever, growing the reader until the kernel kills it), a directory, or a
//! file far larger than any config. Every file faultmon reads because a config or a command line
//! named it goes through [`read_bounded`]: opened non-blocking, refused unless it is a regular
//! file, read up to a cap. The checks are on the opened descriptor (`fstat`), so a file swapped
//! between a check and the read cannot slip through.

use std::fs::File;
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Caps for the files faultmon reads (bytes).
pub mod cap {
    /// A faultmon config or an iceoryx2 config: the shipped one is about 20 KiB.
    pub const CONFIG: u64 = 1 << 20;
    /// The persisted latch: a few hundred bytes.
    pub const STATE_FILE: u64 = 64 << 10;
    /// A recording's text file (CSV, metadata): the real sessions' largest is about 2 MB.
    pub const RECORDING_TEXT: u64 = 256 << 20;
    /// One file of a rosbag2 bag, read whole into memory.
    pub const BAG_FILE: u64 = 4 << 30;
}

/// Why a named file was not read.
#[derive(Debug, Error)]
pub enum FileError {
    /// It could not be opened (missing, no permission, a loop of links…).
    #[error("cannot open {path}: {source}")]
    Open {
        /// The path given.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// It is not a regular file.
    #[error("{path} is {kind}, not a regular file")]
    NotRegular {
        /// The path given.
        path: PathBuf,
        /// What it is ("a FIFO", "a character device", …).
        kind: &'static str,
    },
    /// It is larger than the cap.
    #[error("{path} is larger than {cap} bytes (at least {size}): not a file faultmon reads")]
    TooLarge {
        /// The path given.
        path: PathBuf,
        /// Its size, or how much was read before giving up.
        size: u64,
        /// The cap.
        cap: u64,
    },
    /// Reading it failed.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The path given.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
}

impl FileError {
    /// Whether the file does not exist (the one error some callers treat as "nothing there").
    pub fn is_not_found(&self) -> bool {
        matches!(self, FileError::Open { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

impl From<FileError> for std::io::Error {
    /// As an I/O error of the same kind (not found stays not found), with the whole message.
    fn from(e: FileError) -> std::io::Error {
        let kind = match &e {
            FileError::Open { source, .. } | FileError::Read { source, .. } => source.kind(),
            FileError::NotRegular { .. } | FileError::TooLarge { .. } => {
                std::io::ErrorKind::InvalidInput
            }
        };
        std::io::Error::new(kind, e.to_string())
    }
}

/// What a non-regular file is, in words.
pub fn kind_of(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "a regular file"
    }
}

/// Reads the regular file at `path`, at most `cap` bytes; anything else is an error that names
/// the path and what is wrong. Never blocks on a FIFO or a device.
pub fn read_bounded(path: &Path, cap: u64) -> Result<Vec<u8>, FileError> {
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags((rustix::fs::OFlags::NONBLOCK | rustix::fs::OFlags::NOCTTY).bits() as i32)
        .open(path)
        .map_err(|source| FileError::Open {
            path: path.to_path_buf(),
            source,
        })?;
    let meta = file.metadata().map_err(|source| FileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    if !meta.file_type().is_file() {
        return Err(FileError::NotRegular {
            path: path.to_path_buf(),
            kind: kind_of(meta.file_type()),
        });
    }
    if meta.len() > cap {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            size: meta.len(),
            cap,
        });
    }
    read_capped(file, path, cap)
}

/// Reads at most `cap` bytes (a file that grows while it is read is cut off and refused).
fn read_capped(file: File, path: &Path, cap: u64) -> Result<Vec<u8>, FileError> {
    let mut buf = Vec::new();
    file.take(cap + 1)
        .read_to_end(&mut buf)
        .map_err(|source| FileError::Read {
            path: path.to_path_buf(),
            source,
        })?;
    if buf.len() as u64 > cap {
        return Err(FileError::TooLarge {
            path: path.to_path_buf(),
            size: buf.len() as u64,
            cap,
        });
    }
    Ok(buf)
}

/// [`read_bounded`] as UTF-8 text.
pub fn read_text_bounded(path: &Path, cap: u64) -> Result<String, FileError> {
    let bytes = read_bounded(path, cap)?;
    String::from_utf8(bytes).map_err(|e| FileError::Read {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at {})",
                e.utf8_error().valid_up_to()
            ),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("faultmon-files-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn refuses_what_is_not_a_regular_file_without_blocking() {
        let d = dir("kinds");
        let fifo = d.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        rustix::fs::mkfifoat(
            rustix::fs::CWD,
            &fifo,
            rustix::fs::Mode::from_raw_mode(0o600),
        )
        .unwrap();
        for (p, kind) in [
            (fifo.as_path(), "a FIFO"),
            (Path::new("/dev/zero"), "a character device"),
            (d.as_path(), "a directory"),
        ] {
            match read_bounded(p, cap::CONFIG) {
                Err(FileError::NotRegular { kind: k, .. }) => assert_eq!(k, kind),
                other => panic!("{}: {other:?}", p.display()),
            }
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn caps_the_size_and_reads_what_fits() {
        let d = dir("size");
        let f = d.join("f");
        std::fs::write(&f, vec![b'a'; 100]).unwrap();
        assert_eq!(read_bounded(&f, 100).unwrap().len(), 100);
        assert!(matches!(
            read_bounded(&f, 99),
            Err(FileError::TooLarge { size: 100, .. })
        ));
        assert!(read_bounded(&d.join("missing"), 10)
            .unwrap_err()
            .is_not_found());
        std::fs::write(&f, b"\xff\xfe").unwrap();
        assert!(read_text_bounded(&f, 10).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }
}
