//! The check that the daemon's services still exist in the domain, on a thread of its own.
//!
//! The domain's files can be deleted under a running daemon (a cleanup of `/tmp`, an operator):
//! new peers could then no longer meet it, so the daemon must notice and stop. Asking iceoryx2
//! whether a service exists reads and parses its static config — about a hundred microseconds
//! each, six services: asked ten times a second it was most of the idle daemon's CPU (1.7 % of a
//! core, profiled). So the thread sleeps on inotify: a deletion or rename in the root path or the
//! service directory wakes it at once, and only then does it ask iceoryx2; it also asks every
//! [`FULL_CHECK`] whatever inotify says (a watch that could not be added, a file system that does
//! not report), and falls back to asking at the status interval when inotify is unavailable. The
//! loop reads one atomic per status interval and stops with the error the thread found.

use rustix::event::{poll, PollFd, PollFlags};
use rustix::fd::OwnedFd;
use rustix::fs::inotify::{self, CreateFlags, WatchFlags};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The services are asked about this often even when inotify reported nothing.
pub const FULL_CHECK: Duration = Duration::from_secs(5);

/// The longest the thread sleeps at once (it notices a stop within this).
const WAKE: Duration = Duration::from_secs(1);

/// What the thread found missing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Gone {
    /// The iceoryx2 root path.
    RootPath(String),
    /// One of the daemon's services.
    Service(String),
}

#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    failed: AtomicBool,
    gone: Mutex<Option<Gone>>,
}

/// The loop's handle; dropping it stops the thread.
pub struct DomainGuard {
    shared: Arc<Shared>,
}

impl DomainGuard {
    /// Starts the thread: the root path and each of `services` must exist, checked when inotify
    /// reports a removal under `root_path` or `service_dir`, every [`FULL_CHECK`] in any case,
    /// and every `every` when inotify is unavailable.
    pub fn start(
        domain: iceoryx2::config::Config,
        root_path: PathBuf,
        service_dir: PathBuf,
        services: Vec<String>,
        every: Duration,
    ) -> std::io::Result<DomainGuard> {
        let shared = Arc::new(Shared::default());
        let s = Arc::clone(&shared);
        let watch = Watch::new(&root_path, &service_dir);
        if watch.is_none() {
            tracing::warn!(
                root = %root_path.display(),
                "inotify is unavailable: the domain's services are checked every {} ms instead",
                every.as_millis()
            );
        }
        std::thread::Builder::new()
            .name("faultmon-domain".into())
            .spawn(move || {
                let mut last_full = Instant::now();
                while !s.stop.load(Ordering::Relaxed) {
                    let reported = match &watch {
                        Some(w) => w.wait(WAKE),
                        None => {
                            std::thread::sleep(every);
                            true
                        }
                    };
                    if !reported && last_full.elapsed() < FULL_CHECK {
                        continue;
                    }
                    last_full = Instant::now();
                    if let Some(g) = missing(&domain, &root_path, &services) {
                        if let Ok(mut slot) = s.gone.lock() {
                            *slot = Some(g);
                        }
                        s.failed.store(true, Ordering::Release);
                        return;
                    }
                }
            })?;
        Ok(DomainGuard { shared })
    }

    /// What went missing, if anything (one atomic load when nothing did).
    pub fn gone(&self) -> Option<Gone> {
        if !self.shared.failed.load(Ordering::Acquire) {
            return None;
        }
        self.shared.gone.lock().ok().and_then(|g| g.clone())
    }
}

impl Drop for DomainGuard {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
    }
}

/// What of the domain is missing, if anything.
fn missing(
    domain: &iceoryx2::config::Config,
    root_path: &Path,
    services: &[String],
) -> Option<Gone> {
    let root_gone =
        || (!root_path.exists()).then(|| Gone::RootPath(root_path.display().to_string()));
    root_gone().or_else(|| {
        let missing = services
            .iter()
            .find(|name| !faultmon_client::ports::service_exists(domain, name))?;
        // A removal of the whole root path deletes the services' files first and the directory
        // last: name the root path when that is what went.
        std::thread::sleep(Duration::from_millis(50));
        Some(root_gone().unwrap_or_else(|| Gone::Service(missing.clone())))
    })
}

/// An inotify instance watching the root path and the service directory for removals.
struct Watch {
    fd: OwnedFd,
}

impl Watch {
    /// `None` when inotify or either watch is unavailable (then the caller polls).
    fn new(root_path: &Path, service_dir: &Path) -> Option<Watch> {
        let fd = inotify::init(CreateFlags::CLOEXEC | CreateFlags::NONBLOCK).ok()?;
        let gone = WatchFlags::DELETE
            | WatchFlags::DELETE_SELF
            | WatchFlags::MOVED_FROM
            | WatchFlags::MOVE_SELF;
        for dir in [root_path, service_dir] {
            inotify::add_watch(&fd, dir, gone).ok()?;
        }
        Some(Watch { fd })
    }

    /// Waits up to `timeout` for a report; true when one came (the queue is then emptied). An
    /// error of the wait counts as a report: the caller checks, fail-safe.
    fn wait(&self, timeout: Duration) -> bool {
        let ts = rustix::time::Timespec {
            tv_sec: timeout.as_secs() as i64,
            tv_nsec: i64::from(timeout.subsec_nanos()),
        };
        let mut fds = [PollFd::new(&self.fd, PollFlags::IN)];
        match poll(&mut fds, Some(&ts)) {
            Ok(0) => false,
            Ok(_) => {
                let mut buf = [std::mem::MaybeUninit::<u8>::uninit(); 4096];
                let mut events = inotify::Reader::new(&self.fd, &mut buf);
                while events.next().is_ok() {}
                true
            }
            Err(rustix::io::Errno::INTR) => false,
            Err(_) => {
                std::thread::sleep(timeout);
                true
            }
        }
    }
}
