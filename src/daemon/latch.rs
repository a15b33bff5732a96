//! The persisted latch: a latched FAULT written to a state file, so that it survives the daemon.
//!
//! A FAULT means "stop until someone qualified has looked"; a crash, `kill -9` or
//! `systemctl restart` must not be that look. The daemon writes the file when a FAULT latches
//! (and when its cause grows), removes it when a reset releases the latch, and reads it at start:
//! a file that says FAULT, or one that cannot be read or understood, starts the daemon in FAULT
//! with `latched-before-restart` until a reset. Writes are atomic: a temporary file beside it,
//! fsync, rename, fsync of the directory — a power cut leaves the old file or the new one.

use crate::contract::cause;
use crate::daemon::engine::LatchRecord;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

/// The file's name inside `$STATE_DIRECTORY` when `daemon.state_file` is empty.
pub const DEFAULT_FILE_NAME: &str = "latch";

/// Where the latch is persisted: `daemon.state_file`, else `$STATE_DIRECTORY/latch` (the
/// environment value is passed in; systemd sets it from `StateDirectory=`), else nowhere.
pub fn resolve(configured: Option<&Path>, state_directory: Option<&str>) -> Option<PathBuf> {
    if let Some(p) = configured {
        return Some(p.to_path_buf());
    }
    // systemd may list several directories separated by ':'; the first is faultmon's.
    let dir = state_directory?.split(':').next()?;
    (!dir.is_empty()).then(|| Path::new(dir).join(DEFAULT_FILE_NAME))
}

/// The file's content.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct LatchFile {
    latched: bool,
    cause: u32,
    cause_names: String,
    min_probability: f64,
    isolated_wheel: i32,
    scale_error: f64,
    observations: u64,
    written_unix_s: u64,
}

/// What the state file says at start.
#[derive(Debug, Clone, PartialEq)]
pub enum Loaded {
    /// No file: nothing was latched.
    Absent,
    /// A FAULT was latched with these cause bits; `detail` describes it for the log.
    Latched {
        /// The persisted cause bits.
        cause: u32,
        /// One line for the log.
        detail: String,
    },
    /// The file exists but cannot be read or understood: treated as a latched FAULT.
    Unreadable(String),
}

/// Reads the state file.
pub fn load(path: &Path) -> Loaded {
    let text = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Loaded::Absent,
        Err(e) => return Loaded::Unreadable(format!("cannot read {}: {e}", path.display())),
    };
    let Ok(text) = String::from_utf8(text) else {
        return Loaded::Unreadable(format!("{}: not UTF-8 text", path.display()));
    };
    match toml::from_str::<LatchFile>(&text) {
        Ok(f) if f.latched => Loaded::Latched {
            cause: f.cause,
            detail: format!(
                "cause {} (min probability {}, isolated wheel {}, ε̂ {}, {} observations), written at unix time {}",
                f.cause_names,
                f.min_probability,
                f.isolated_wheel,
                f.scale_error,
                f.observations,
                f.written_unix_s
            ),
        },
        Ok(_) => Loaded::Unreadable(format!(
            "{}: says latched = false, which faultmon never writes (it removes the file on reset)",
            path.display()
        )),
        Err(e) => Loaded::Unreadable(format!(
            "{}: {}",
            path.display(),
            e.message().trim()
        )),
    }
}

/// Writes the latch atomically; `unix_s` is the wall-clock time, for people reading the file.
pub fn store(path: &Path, rec: &LatchRecord, unix_s: u64) -> std::io::Result<()> {
    let f = LatchFile {
        latched: true,
        cause: rec.cause,
        cause_names: cause::names(rec.cause, "|"),
        min_probability: rec.min_probability,
        isolated_wheel: rec.isolated_wheel,
        scale_error: rec.scale_error,
        observations: rec.observations,
        written_unix_s: unix_s,
    };
    let body = toml::to_string(&f).map_err(std::io::Error::other)?;
    let text = format!(
        "# faultmon: a FAULT is latched. The daemon starts in FAULT while this file exists;\n\
         # `faultmon reset` releases the latch and removes the file. Do not edit.\n{body}"
    );
    let tmp = tmp_path(path);
    {
        let mut file = std::fs::File::create(&tmp)?;
        file.write_all(text.as_bytes())?;
        file.sync_all()?;
    }
    std::fs::rename(&tmp, path)?;
    sync_dir(path)
}

/// Removes the latch (a reset released it).
pub fn clear(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => sync_dir(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

fn sync_dir(path: &Path) -> std::io::Result<()> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::File::open(dir)?.sync_all(),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec() -> LatchRecord {
        LatchRecord {
            cause: cause::FAULT_X | cause::FAULT_WHEEL,
            min_probability: 1e-6,
            isolated_wheel: 1,
            scale_error: f64::NAN,
            observations: 42,
        }
    }

    #[test]
    fn store_load_clear() {
        let dir = std::env::temp_dir().join(format!("faultmon-latch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("latch");
        assert_eq!(load(&p), Loaded::Absent);
        store(&p, &rec(), 1).unwrap();
        match load(&p) {
            Loaded::Latched { cause: c, .. } => assert_eq!(c, rec().cause),
            other => panic!("{other:?}"),
        }
        assert!(!tmp_path(&p).exists());
        clear(&p).unwrap();
        assert_eq!(load(&p), Loaded::Absent);
        std::fs::write(&p, b"\x00\xff garbage").unwrap();
        assert!(matches!(load(&p), Loaded::Unreadable(_)));
        std::fs::write(&p, "latched = true\n").unwrap();
        assert!(matches!(load(&p), Loaded::Unreadable(_)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn resolves_the_state_directory() {
        assert_eq!(
            resolve(None, Some("/var/lib/faultmon")),
            Some(PathBuf::from("/var/lib/faultmon/latch"))
        );
        assert_eq!(
            resolve(Some(Path::new("/x/y")), Some("/var/lib/faultmon")),
            Some(PathBuf::from("/x/y"))
        );
        assert_eq!(resolve(None, None), None);
        assert_eq!(resolve(None, Some("")), None);
    }
}
