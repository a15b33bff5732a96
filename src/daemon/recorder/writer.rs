//! The recorder's writer thread: windows in, MCAP files out, the directory kept within
//! `max_files` and `max_bytes`; the buffer goes back to the loop after each file.

use super::Window;
use faultmon_contract::RecorderStatus;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;

/// The counters both sides see (relaxed atomics: figures, not synchronisation).
#[derive(Debug, Default)]
pub struct Shared {
    written: AtomicU64,
    lost: AtomicU64,
    failures: AtomicU64,
    removed: AtomicU64,
    bytes: AtomicU64,
    overwrites: AtomicU64,
}

impl Shared {
    /// Counts a lost recording; the count so far.
    pub fn lost(&self) -> u64 {
        self.lost.fetch_add(1, Relaxed) + 1
    }

    /// The rings' overwrites so far.
    pub fn set_overwrites(&self, n: u64) {
        self.overwrites.store(n, Relaxed);
    }

    /// The counters as published.
    pub fn snapshot(&self) -> RecorderStatus {
        RecorderStatus {
            files_written: self.written.load(Relaxed),
            recordings_lost: self.lost.load(Relaxed),
            write_failures: self.failures.load(Relaxed),
            files_removed: self.removed.load(Relaxed),
            bytes_on_disk: self.bytes.load(Relaxed),
            ring_overwrites: self.overwrites.load(Relaxed),
            ..RecorderStatus::default()
        }
    }
}

/// The loop's ends of the two channels, the counters and the thread.
pub type Spawned = (
    SyncSender<Box<Window>>,
    Receiver<Box<Window>>,
    Arc<Shared>,
    std::thread::JoinHandle<()>,
);

/// Starts the writer for `dir`.
pub fn spawn(dir: PathBuf, max_files: u64, max_bytes: u64) -> std::io::Result<Spawned> {
    let (jobs_tx, jobs_rx) = sync_channel::<Box<Window>>(1);
    let (back_tx, back_rx) = sync_channel::<Box<Window>>(1);
    let shared = Arc::new(Shared::default());
    let s = shared.clone();
    let handle = std::thread::Builder::new()
        .name("faultmon-recorder".into())
        .spawn(move || {
            let mut n = 0u64;
            while let Ok(w) = jobs_rx.recv() {
                n += 1;
                write_one(&dir, &w, n, max_files, max_bytes, &s);
                // The loop may be gone (shutdown): then the buffer is simply dropped.
                let _ = back_tx.send(w);
            }
        })?;
    Ok((jobs_tx, back_rx, shared, handle))
}

/// `YYYYmmddTHHMMSS.mmmZ` of a Unix time in ns (UTC; the civil calendar from days).
pub fn utc_name(unix_ns: u64) -> String {
    let secs = unix_ns / 1_000_000_000;
    let ms = (unix_ns / 1_000_000) % 1000;
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Howard Hinnant's days-to-civil.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}.{ms:03}Z",
        rem / 3600,
        (rem / 60) % 60,
        rem % 60
    )
}

fn log_failure(s: &Shared, dir: &Path, what: &str, e: &dyn std::fmt::Display) {
    let n = s.failures.fetch_add(1, Relaxed) + 1;
    if n.is_power_of_two() {
        tracing::error!(directory = %dir.display(), write_failures = n, "flight recorder: cannot {what}: {e} (the monitor is unaffected; see the recorder service)");
    }
}

fn write_one(dir: &Path, w: &Window, n: u64, max_files: u64, max_bytes: u64, s: &Shared) {
    if let Err(e) = std::fs::create_dir_all(dir) {
        log_failure(s, dir, "create the directory", &e);
        s.lost();
        return;
    }
    // The wall-clock time of the transition, for the name (the file itself keeps the daemon's
    // monotonic stamps).
    let mono_now = faultmon_client::clock::monotonic_ns();
    let unix_now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    let unix_at = unix_now.saturating_sub(mono_now.saturating_sub(w.event.at_ns));
    let name = format!(
        "faultmon-{}-{}-{n:04}.mcap",
        utc_name(unix_at),
        w.event.trigger.name()
    );
    let path = dir.join(&name);
    let partial = dir.join(format!(".{name}.partial"));
    let written = faultmon_flight_file::write(&partial, w, unix_now.wrapping_sub(mono_now))
        .and_then(|()| {
            std::fs::rename(&partial, &path).map_err(faultmon_flight_file::FileError::Io)
        });
    if let Err(e) = written {
        let _ = std::fs::remove_file(&partial);
        log_failure(s, dir, "write a recording", &e);
        s.lost();
        return;
    }
    let size = std::fs::metadata(&path).map_or(0, |m| m.len());
    if size > max_bytes {
        let _ = std::fs::remove_file(&path);
        let lost = s.lost();
        if lost.is_power_of_two() {
            tracing::error!(
                bytes = size,
                max_bytes,
                "flight recorder: a recording alone exceeds recorder.max_bytes; not kept"
            );
        }
        return;
    }
    s.written.fetch_add(1, Relaxed);
    tracing::warn!(file = %path.display(), bytes = size, trigger = w.event.trigger.name(), "flight recorder: recording written");
    retain(dir, &path, max_files, max_bytes, s);
}

/// Removes the oldest recordings (by name: they start with their UTC time) beyond the limits,
/// never the one just written.
fn retain(dir: &Path, newest: &Path, max_files: u64, max_bytes: u64, s: &Shared) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut files: Vec<(PathBuf, u64)> = rd
        .flatten()
        .filter(|e| {
            let n = e.file_name();
            let n = n.to_string_lossy();
            n.starts_with("faultmon-") && n.ends_with(".mcap")
        })
        .map(|e| (e.path(), e.metadata().map_or(0, |m| m.len())))
        .collect();
    files.sort();
    let mut count = files.len() as u64;
    let mut bytes: u64 = files.iter().map(|f| f.1).sum();
    for (p, len) in &files {
        if count <= max_files && bytes <= max_bytes {
            break;
        }
        if p == newest {
            continue;
        }
        if std::fs::remove_file(p).is_ok() {
            s.removed.fetch_add(1, Relaxed);
            count -= 1;
            bytes -= len;
        }
    }
    s.bytes.store(bytes, Relaxed);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retention_removes_the_oldest_beyond_either_limit_never_the_newest() {
        let dir = std::env::temp_dir().join(format!("faultmon-retain-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let name = |i: u32| dir.join(format!("faultmon-2026121{i}T000000.000Z-fault-{i:04}.mcap"));
        for i in 1..=5 {
            std::fs::write(name(i), vec![0u8; 1000]).unwrap();
        }
        // Not a recording: never touched.
        std::fs::write(dir.join("notes.txt"), b"keep").unwrap();
        let s = Shared::default();
        retain(&dir, &name(5), 3, 1 << 20, &s);
        let left: Vec<bool> = (1..=5).map(|i| name(i).exists()).collect();
        assert_eq!(left, [false, false, true, true, true]);
        assert_eq!(s.snapshot().files_removed, 2);
        // max_bytes: 2500 bytes keep two files of 1000; the newest stays even when alone over.
        retain(&dir, &name(5), 100, 2500, &s);
        assert_eq!(
            (name(3).exists(), name(4).exists(), name(5).exists()),
            (false, true, true)
        );
        assert_eq!(s.snapshot().bytes_on_disk, 2000);
        retain(&dir, &name(5), 100, 500, &s);
        assert!(name(5).exists() && !name(4).exists());
        assert!(dir.join("notes.txt").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn utc_names_are_calendar_times() {
        assert_eq!(super::utc_name(0), "19700101T000000.000Z");
        // 2026-12-17 21:04:24.5 UTC.
        assert_eq!(
            super::utc_name(1_797_541_464_500_000_000),
            "20261217T210424.500Z"
        );
        assert_eq!(
            super::utc_name(951_782_400_000_000_000),
            "20000229T000000.000Z"
        );
    }
}
