//! The persisted latch: a latched FAULT written to a state file, so that it survives the daemon.
//!
//! A FAULT means "stop until someone qualified has looked"; a crash, `kill -9` or
//! `systemctl restart` must not be that look. The daemon writes the file when a FAULT latches
//! (and when its cause grows), removes it when a reset releases the latch, and reads it at start:
//! a file that says FAULT, or one that cannot be read or understood, starts the daemon in FAULT
//! with `latched-before-restart` until a reset. Writes are atomic: a temporary file beside it,
//! fsync, rename, fsync of the directory — a power cut leaves the old file or the new one.
//!
//! This file holds the file's format and its safe reading and writing; [`super::persist`] runs
//! them on a thread of their own, keeps the file in step with the latch (rewriting it when it is
//! deleted or altered while latched), and never lets a slow disk hold up the loop.

use faultmon_client::files;
use faultmon_config::ConfigError;
use faultmon_contract::cause;
use faultmon_engine::LatchRecord;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::os::unix::fs::{MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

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

/// Reads the state file at start: opened non-blocking and read with a cap, so a FIFO or a device
/// at the path cannot hang or bloat the daemon ([`check_location`] refuses them before this).
pub fn load(path: &Path) -> Loaded {
    let text = match files::read_text_bounded(path, files::cap::STATE_FILE) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Loaded::Absent,
        Err(e) => return Loaded::Unreadable(e.to_string()),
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

/// Whether the state file's place is one faultmon can trust, checked before the daemon starts
/// (and by `check-config`): its directory exists, is a directory, belongs to this user or root
/// and is writable by nobody else — like sshd's `StrictModes`: whoever can write there can
/// remove the latch, or plant a link that the write would follow — and the file, if present, is
/// a regular file (not a link, FIFO, device or directory). `key` names the setting.
pub fn check_location(path: &Path, key: &str) -> Result<(), ConfigError> {
    let invalid = |message: String| ConfigError::Invalid {
        key: key.to_string(),
        message,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => return Err(invalid(format!("{}: no directory", path.display()))),
    };
    let meta = std::fs::metadata(dir).map_err(|e| {
        invalid(format!(
            "the state file's directory {} cannot be used: {e} (create it, owned by the daemon's user, mode 0700 or 0755; systemd's StateDirectory= does)",
            dir.display()
        ))
    })?;
    if !meta.is_dir() {
        return Err(invalid(format!(
            "{} is {}, not a directory",
            dir.display(),
            files::kind_of(meta.file_type())
        )));
    }
    let mode = meta.mode() & 0o7777;
    if mode & 0o022 != 0 {
        return Err(invalid(format!(
            "the state file's directory {} has mode {mode:04o}: writable by its group or by others, who could remove a latched FAULT or plant a link; make it writable by its owner only (chmod go-w)",
            dir.display()
        )));
    }
    let me = rustix::process::geteuid().as_raw();
    if meta.uid() != me && meta.uid() != 0 {
        return Err(invalid(format!(
            "the state file's directory {} belongs to uid {}, neither this user (uid {me}) nor root",
            dir.display(),
            meta.uid()
        )));
    }
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if !m.file_type().is_file() {
            return Err(invalid(format!(
                "{} is {}, not a regular file: remove it (faultmon creates the file when a FAULT latches)",
                path.display(),
                files::kind_of(m.file_type())
            )));
        }
    }
    // Writable in fact (a read-only mount, an immutable directory, another owner's 0755): a
    // FAULT that cannot be persisted would be released by the next restart.
    let (probe, _file) = create_tmp(path).map_err(|e| {
        invalid(format!(
            "the daemon cannot write in the state file's directory {} ({e}): a latched FAULT could not be persisted, and a restart would release it; make it writable by the daemon's user (systemd's StateDirectory= does)",
            dir.display()
        ))
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The file's text for a latched FAULT; `unix_s` is the wall-clock time, for people reading it.
pub fn render(rec: &LatchRecord, unix_s: u64) -> String {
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
    // Serializing plain numbers and strings cannot fail; should it, the file still says FAULT
    // (and an unreadable file starts the daemon in FAULT too).
    let body = toml::to_string(&f).unwrap_or_else(|_| "latched = true\n".to_string());
    format!(
        "# faultmon: a FAULT is latched. The daemon starts in FAULT while this file exists;\n\
         # `faultmon reset` releases the latch and removes the file. Do not edit.\n{body}"
    )
}

/// Writes `text` to `path` atomically: a temporary file of an unpredictable name beside it,
/// created exclusively and without following links (a link or file planted at any name is
/// never followed, never truncated, and only makes the write pick another name), fsync, rename,
/// fsync of the directory — a power cut leaves the old file or the new one.
pub fn write_atomic(path: &Path, text: &[u8]) -> std::io::Result<()> {
    let (tmp, mut file) = create_tmp(path)?;
    let written = (|| {
        file.write_all(text)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)?;
        sync_dir(path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// Names tried before giving up: 64 random bits each, so a collision with a planted name is
/// already once in 2^64; the retries are for the impossible case and for EEXIST storms.
const TMP_ATTEMPTS: usize = 16;

/// A fresh temporary file beside `path`, of a name no one can have prepared.
fn create_tmp(path: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let mut last = None;
    for _ in 0..TMP_ATTEMPTS {
        let tmp = tmp_path(path);
        match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32)
            .open(&tmp)
        {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| std::io::Error::other("no temporary name was free")))
}

/// Removes the latch (a reset released it).
pub fn clear(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Ok(()) => sync_dir(path),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// A name no one can have prepared: 64 bits from the kernel's random source (mixed with a
/// counter and the clock should that source fail), so that nobody with write access to the
/// directory can take the next names in advance and keep a deleted latch from being rewritten.
fn tmp_path(path: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let mut buf = [0u8; 8];
    let random = match rustix::rand::getrandom(&mut buf, rustix::rand::GetRandomFlags::empty()) {
        Ok(8) => u64::from_le_bytes(buf),
        _ => {
            let t = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64);
            t.rotate_left(17)
                ^ NEXT
                    .fetch_add(1, Ordering::Relaxed)
                    .wrapping_mul(0x9e37_79b9_7f4a_7c15)
        }
    };
    let mut name = std::ffi::OsString::from(".");
    name.push(path.file_name().unwrap_or_default());
    name.push(format!(".{random:016x}.tmp"));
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

    #[test]
    fn temporary_names_cannot_be_taken_in_advance() {
        let dir = std::env::temp_dir().join(format!("faultmon-latch-names-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("latch");
        // Every name the old scheme (pid + counter) would have used, taken.
        for n in 0..2000 {
            std::fs::write(
                dir.join(format!(".latch.{}.{n}.tmp", std::process::id())),
                "x",
            )
            .unwrap();
        }
        write_atomic(&path, b"latched = true\n").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"latched = true\n");
        // Names differ in 64 random bits, not by one.
        let a = tmp_path(&path);
        let b = tmp_path(&path);
        assert_ne!(a, b);
        let hex = |p: &Path| {
            let n = p.file_name().unwrap().to_string_lossy().to_string();
            u64::from_str_radix(&n[".latch.".len()..n.len() - ".tmp".len()], 16).unwrap()
        };
        assert!(hex(&a).abs_diff(hex(&b)) > 1_000_000);
        std::fs::remove_dir_all(&dir).ok();
    }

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
        write_atomic(&p, render(&rec(), 1).as_bytes()).unwrap();
        match load(&p) {
            Loaded::Latched { cause: c, .. } => assert_eq!(c, rec().cause),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary file left"
        );
        clear(&p).unwrap();
        assert_eq!(load(&p), Loaded::Absent);
        std::fs::write(&p, b"\x00\xff garbage").unwrap();
        assert!(matches!(load(&p), Loaded::Unreadable(_)));
        std::fs::write(&p, "latched = true\n").unwrap();
        assert!(matches!(load(&p), Loaded::Unreadable(_)));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn never_follows_a_planted_link_and_refuses_unsafe_places() {
        use std::os::unix::fs::PermissionsExt;
        let dir = std::env::temp_dir().join(format!("faultmon-latch-loc-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let p = dir.join("latch");
        let victim = dir.join("victim");
        std::fs::write(&victim, "precious").unwrap();
        // The old fixed temporary name, and the next names this process would pick.
        std::os::unix::fs::symlink(&victim, dir.join("latch.tmp")).unwrap();
        assert!(check_location(&p, "daemon.state_file").is_ok());
        write_atomic(&p, render(&rec(), 1).as_bytes()).unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        assert!(matches!(load(&p), Loaded::Latched { .. }));
        // The state file itself a link, a FIFO, a directory: refused.
        clear(&p).unwrap();
        std::os::unix::fs::symlink(&victim, &p).unwrap();
        let e = check_location(&p, "daemon.state_file")
            .unwrap_err()
            .to_string();
        assert!(e.contains("symbolic link"), "{e}");
        std::fs::remove_file(&p).unwrap();
        rustix::fs::mkfifoat(rustix::fs::CWD, &p, rustix::fs::Mode::from_raw_mode(0o600)).unwrap();
        let e = check_location(&p, "daemon.state_file")
            .unwrap_err()
            .to_string();
        assert!(e.contains("FIFO"), "{e}");
        // Loading a FIFO neither blocks nor says "absent".
        assert!(matches!(load(&p), Loaded::Unreadable(_)));
        std::fs::remove_file(&p).unwrap();
        // A directory writable by others.
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o777)).unwrap();
        let e = check_location(&p, "daemon.state_file")
            .unwrap_err()
            .to_string();
        assert!(e.contains("0777") && e.contains("daemon.state_file"), "{e}");
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o775)).unwrap();
        assert!(check_location(&p, "daemon.state_file").is_err());
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        assert!(check_location(&p, "daemon.state_file").is_ok());
        assert!(check_location(&dir.join("missing/latch"), "k").is_err());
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
