//! The robot's black boxes for the fleet: the list of the flight recorder's files
//! (`faultmon/<robot>/stops`) and one file's MCAP bytes (`faultmon/<robot>/stops/<id>`),
//! bounded in size and in rate.
//!
//! An id is a file name the recorder writes (`faultmon-….mcap`) and nothing else: a query
//! naming `../etc/shadow`, a directory or a FIFO is refused before any file is opened, and the
//! file is read through [`faultmon_client::files::read_bounded`] (regular files only, at most
//! `fleet.max_stop_bytes`).

use serde::Serialize;
use std::path::{Path, PathBuf};

/// One recording, as the list shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stop {
    /// The file's name: the id to ask for.
    pub id: String,
    /// Its size (bytes).
    pub bytes: u64,
    /// When it was last written (UNIX ms).
    pub modified_unix_ms: u64,
    /// Whether it can be fetched (not beyond `fleet.max_stop_bytes`).
    pub fetchable: bool,
}

/// Why a recording was not sent.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum StopRefused {
    /// Not a name the recorder writes.
    #[error("{0:?} is not a recording's id (faultmon-….mcap, listed by faultmon/<robot>/stops)")]
    BadId(String),
    /// No such recording (removed by the recorder's bounds, or never written).
    #[error("no recording {0:?}")]
    Missing(String),
    /// Larger than `fleet.max_stop_bytes`.
    #[error("recording {id:?} is {bytes} bytes, beyond fleet.max_stop_bytes = {cap}")]
    TooLarge {
        /// The id.
        id: String,
        /// Its size.
        bytes: u64,
        /// The cap.
        cap: u64,
    },
    /// Beyond `fleet.stop_queries_per_min`.
    #[error("more than {0} recordings asked for this minute (fleet.stop_queries_per_min): ask again later")]
    RateLimited(u32),
    /// The recorder has no directory (off, or no `$STATE_DIRECTORY`).
    #[error(
        "this robot's flight recorder has no directory (recorder.enabled, recorder.directory)"
    )]
    NoRecorder,
    /// Reading it failed.
    #[error("{0}")]
    Read(String),
}

/// Whether `id` is a name the recorder writes: `faultmon-` then letters, digits, `-`, `_`, `.`,
/// ending `.mcap`, no path separator, at most 200 bytes.
pub fn is_recording_id(id: &str) -> bool {
    id.len() <= 200
        && id.starts_with("faultmon-")
        && id.ends_with(".mcap")
        && !id.contains("..")
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// At most `per_min` grants in any minute (a fixed window of 60 s; times passed in).
#[derive(Debug, Clone)]
pub struct RateLimit {
    per_min: u32,
    window_start_ns: u64,
    used: u32,
}

impl RateLimit {
    /// `per_min` grants per minute.
    pub fn new(per_min: u32) -> RateLimit {
        RateLimit {
            per_min,
            window_start_ns: 0,
            used: 0,
        }
    }

    /// Whether one more is allowed at `now_ns` (and counts it when it is).
    pub fn allow(&mut self, now_ns: u64) -> bool {
        if self.used == 0 || now_ns.saturating_sub(self.window_start_ns) >= 60_000_000_000 {
            self.window_start_ns = now_ns;
            self.used = 0;
        }
        if self.used >= self.per_min {
            return false;
        }
        self.used += 1;
        true
    }

    /// The limit.
    pub fn per_min(&self) -> u32 {
        self.per_min
    }
}

/// The recordings of `dir`, newest first.
pub fn list(dir: &Path, max_bytes: u64) -> Vec<Stop> {
    let mut v: Vec<Stop> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .filter_map(|e| {
                    let id = e.file_name().to_str()?.to_string();
                    let md = e.metadata().ok()?;
                    (is_recording_id(&id) && md.is_file()).then(|| Stop {
                        fetchable: md.len() <= max_bytes,
                        bytes: md.len(),
                        modified_unix_ms: md
                            .modified()
                            .ok()
                            .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                            .map_or(0, |d| d.as_millis() as u64),
                        id,
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort_by(|a, b| {
        b.modified_unix_ms
            .cmp(&a.modified_unix_ms)
            .then(b.id.cmp(&a.id))
    });
    v
}

/// The bytes of recording `id` in `dir` (at most `max_bytes`).
pub fn fetch(dir: Option<&Path>, id: &str, max_bytes: u64) -> Result<Vec<u8>, StopRefused> {
    if !is_recording_id(id) {
        return Err(StopRefused::BadId(id.to_string()));
    }
    let dir = dir.ok_or(StopRefused::NoRecorder)?;
    let path: PathBuf = dir.join(id);
    faultmon_client::files::read_bounded(&path, max_bytes).map_err(|e| match e {
        e if e.is_not_found() => StopRefused::Missing(id.to_string()),
        faultmon_client::files::FileError::TooLarge { size, cap, .. } => StopRefused::TooLarge {
            id: id.to_string(),
            bytes: size,
            cap,
        },
        e => StopRefused::Read(e.to_string()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_recorders_names_are_ids() {
        assert!(is_recording_id("faultmon-20261224T010203Z-fault-1.mcap"));
        for bad in [
            "../faultmon-x.mcap",
            "faultmon-../../etc/passwd.mcap",
            "faultmon-a/b.mcap",
            "faultmon-x.txt",
            "other.mcap",
            "",
            "faultmon-x.mcap\0",
        ] {
            assert!(!is_recording_id(bad), "{bad:?}");
        }
    }

    #[test]
    fn at_most_the_limit_per_minute() {
        let mut r = RateLimit::new(2);
        let s = 1_000_000_000u64;
        assert!(r.allow(5 * s) && r.allow(6 * s) && !r.allow(7 * s));
        assert!(!r.allow(64 * s), "the minute began at 5 s");
        assert!(r.allow(66 * s));
    }

    #[test]
    fn a_file_is_sent_whole_or_refused_saying_why() {
        let dir = std::env::temp_dir().join(format!("faultmon-fleet-stops-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("faultmon-a-fault-1.mcap"), b"12345").unwrap();
        std::fs::write(dir.join("notes.txt"), b"x").unwrap();
        let l = list(&dir, 4);
        assert_eq!(l.len(), 1);
        assert!(!l[0].fetchable);
        assert_eq!(
            fetch(Some(&dir), "faultmon-a-fault-1.mcap", 10).unwrap(),
            b"12345"
        );
        assert!(matches!(
            fetch(Some(&dir), "faultmon-a-fault-1.mcap", 4),
            Err(StopRefused::TooLarge { bytes: 5, .. })
        ));
        assert_eq!(
            fetch(Some(&dir), "faultmon-b.mcap", 10),
            Err(StopRefused::Missing("faultmon-b.mcap".into()))
        );
        assert_eq!(
            fetch(None, "faultmon-b.mcap", 10),
            Err(StopRefused::NoRecorder)
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
