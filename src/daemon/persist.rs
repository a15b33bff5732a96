//! The persisted latch, kept in step with the latch by a thread of its own.
//!
//! Writing the state file means fsync and rename, and a disk can stall for seconds: on the
//! loop's thread that would stop the heartbeat and every verdict behind it. So the loop only
//! hands over what the file should say (a bounded queue, never waited on), publishes the FAULT
//! first, and this thread does the I/O. It also keeps the promise that a restart never releases
//! a latched FAULT: while a FAULT is latched it verifies the file at every status interval and at
//! an orderly exit, and rewrites it when it is missing or says something else (someone deleted
//! or edited it), logging an error and counting it.

use crate::daemon::latch;
use faultmon_client::files;
use faultmon_engine::LatchRecord;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::Duration;

/// What the loop asks of the thread.
enum Job {
    /// The latch is now this (`None`: released).
    Latch(Option<LatchRecord>),
    /// Check that the file still says what it should.
    Verify,
    /// Verify once more, then end.
    Stop,
}

/// Jobs queued at most: the loop sends one per latch change and one per status interval, so a
/// thread stalled on the disk lets verifications be dropped (the next interval sends another),
/// never a latch change (the loop retries it).
const QUEUE: usize = 8;

/// What the thread reports back, read by the loop at each status interval.
#[derive(Debug, Default)]
pub struct PersistCounts {
    /// Writes or removals of the file that failed (each retried at the next verification).
    pub write_failures: AtomicU64,
    /// Times the file was found missing or altered while a FAULT was latched, and rewritten.
    pub repaired: AtomicU64,
}

/// The handle the loop keeps.
pub struct Persister {
    tx: SyncSender<Job>,
    counts: Arc<PersistCounts>,
    done: Receiver<()>,
    /// The latch cause last handed over (`None`: nothing handed over yet).
    sent: Option<u32>,
}

impl Persister {
    /// Starts the thread for the file at `path`.
    pub fn start(path: PathBuf) -> std::io::Result<Persister> {
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        let (done_tx, done) = mpsc::channel();
        let counts = Arc::new(PersistCounts::default());
        let worker = Worker {
            path,
            want: None,
            on_disk: None,
            dirty: false,
            counts: Arc::clone(&counts),
            #[cfg(feature = "test-hooks")]
            stall: std::env::var("FAULTMON_TEST_STALL_PERSIST_MS")
                .ok()
                .and_then(|v| v.parse().ok())
                .map(Duration::from_millis),
        };
        std::thread::Builder::new()
            .name("faultmon-latch".into())
            .spawn(move || {
                worker.run(rx);
                let _ = done_tx.send(());
            })?;
        Ok(Persister {
            tx,
            counts,
            done,
            sent: None,
        })
    }

    /// Hands over the latch when it changed since the last hand-over (`cause` is the latch's
    /// bits, `record` what the file should say). Never blocks: with the queue full it is tried
    /// again at the next call.
    pub fn latch(&mut self, cause: u32, record: impl FnOnce() -> Option<LatchRecord>) {
        if self.sent == Some(cause) {
            return;
        }
        match self.tx.try_send(Job::Latch(record())) {
            Ok(()) => self.sent = Some(cause),
            Err(TrySendError::Full(_)) => {}
            Err(TrySendError::Disconnected(_)) => {
                // The thread ended (it panicked): counted, and the latch in memory holds.
                self.counts.write_failures.fetch_add(1, Ordering::Relaxed);
            }
        }
    }

    /// Asks for a verification of the file (dropped when the thread is busy: the next status
    /// interval asks again).
    pub fn verify(&self) {
        let _ = self.tx.try_send(Job::Verify);
    }

    /// The counts so far: failed writes plus files found missing or altered.
    pub fn faults(&self) -> u64 {
        self.counts.write_failures.load(Ordering::Relaxed)
            + self.counts.repaired.load(Ordering::Relaxed)
    }

    /// At an orderly exit: the last latch, a last verification, and up to `budget` for the
    /// thread to finish (a disk stalled beyond it is logged, and the process exits anyway).
    pub fn finish(mut self, cause: u32, record: Option<LatchRecord>, budget: Duration) {
        self.latch(cause, || record);
        let deadline = std::time::Instant::now() + budget;
        let mut stop = Job::Stop;
        loop {
            match self.tx.try_send(stop) {
                Ok(()) => break,
                Err(TrySendError::Full(j)) if std::time::Instant::now() < deadline => {
                    stop = j;
                    std::thread::sleep(Duration::from_millis(5));
                }
                Err(_) => {
                    tracing::error!("the state file's thread did not take the last verification within {budget:?} (a stalled disk?): exiting without it");
                    return;
                }
            }
        }
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if self.done.recv_timeout(left).is_err() {
            tracing::error!("the state file's last verification did not finish within {budget:?} (a stalled disk?): exiting without it");
        }
    }
}

/// The thread's side.
struct Worker {
    path: PathBuf,
    /// What the file should hold: the text of the latched FAULT, or `None` (no file).
    want: Option<Vec<u8>>,
    /// What this thread last wrote (`None`: nothing, or it removed the file).
    on_disk: Option<Vec<u8>>,
    /// The last write failed: retried at the next verification.
    dirty: bool,
    counts: Arc<PersistCounts>,
    /// Test hook: every write waits this long first (a stalled disk).
    #[cfg(feature = "test-hooks")]
    stall: Option<Duration>,
}

impl Worker {
    fn run(mut self, rx: Receiver<Job>) {
        while let Ok(job) = rx.recv() {
            match job {
                Job::Latch(rec) => {
                    let unix_s = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_secs());
                    self.want = rec.map(|r| latch::render(&r, unix_s).into_bytes());
                    self.apply();
                }
                Job::Verify => self.verify(),
                Job::Stop => {
                    self.verify();
                    return;
                }
            }
        }
    }

    /// Makes the file say what it should.
    fn apply(&mut self) {
        #[cfg(feature = "test-hooks")]
        if let Some(d) = self.stall {
            std::thread::sleep(d);
        }
        let result = match &self.want {
            Some(text) => latch::write_atomic(&self.path, text),
            None => latch::clear(&self.path),
        };
        match result {
            Ok(()) => {
                self.dirty = false;
                self.on_disk = self.want.clone();
                tracing::info!(state_file = %self.path.display(), latched = self.want.is_some(), "persisted latch updated");
            }
            Err(e) => {
                self.dirty = true;
                let n = self.counts.write_failures.fetch_add(1, Ordering::Relaxed) + 1;
                // Retried at every status interval: the 1st, 2nd, 4th, 8th… failure is logged.
                if n.is_power_of_two() {
                    tracing::error!(state_file = %self.path.display(), error = %e, failures = n, "cannot update the persisted latch: a restart would not remember this FAULT");
                }
            }
        }
    }

    /// While a FAULT is latched, the file must hold exactly what this thread wrote.
    fn verify(&mut self) {
        if self.dirty {
            self.apply();
            return;
        }
        let Some(want) = &self.want else {
            return;
        };
        let found = files::read_bounded(&self.path, files::cap::STATE_FILE);
        let what = match &found {
            Ok(b) if Some(b) == self.on_disk.as_ref() && b == want => return,
            Ok(_) => "changed (it no longer says what the daemon wrote)".to_string(),
            Err(e) if e.is_not_found() => "missing".to_string(),
            Err(e) => format!("unreadable ({e})"),
        };
        let n = self.counts.repaired.fetch_add(1, Ordering::Relaxed) + 1;
        tracing::error!(
            state_file = %self.path.display(),
            repaired = n,
            "the state file is {what} while a FAULT is latched: rewriting it (a restart without it would release the FAULT)"
        );
        self.apply();
    }
}
