//! The check that the daemon's services still exist in the domain, on a thread of its own.
//!
//! The domain's files can be deleted under a running daemon (a cleanup of `/tmp`, an operator):
//! new peers could then no longer meet it, so the daemon must notice and stop. Asking iceoryx2
//! whether a service exists reads its static config from the file system — about a hundred
//! microseconds each, six services every status interval — which on the loop's thread delayed
//! every input that arrived meanwhile (the e2e bench's tail). Here a thread asks at the status
//! interval and raises a flag; the loop reads one atomic per status interval and stops with the
//! error the thread found.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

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
    /// Starts the thread: every `every`, the root path and each of `services` must exist.
    pub fn start(
        domain: iceoryx2::config::Config,
        root_path: PathBuf,
        services: Vec<String>,
        every: Duration,
    ) -> std::io::Result<DomainGuard> {
        let shared = Arc::new(Shared::default());
        let s = Arc::clone(&shared);
        std::thread::Builder::new()
            .name("faultmon-domain".into())
            .spawn(move || {
                while !s.stop.load(Ordering::Relaxed) {
                    std::thread::sleep(every);
                    let root_gone = || {
                        (!root_path.exists())
                            .then(|| Gone::RootPath(root_path.display().to_string()))
                    };
                    let gone = root_gone().or_else(|| {
                        let missing = services
                            .iter()
                            .find(|name| !faultmon_client::ports::service_exists(&domain, name))?;
                        // A removal of the whole root path deletes the services' files first and
                        // the directory last: name the root path when that is what went.
                        std::thread::sleep(Duration::from_millis(50));
                        Some(root_gone().unwrap_or_else(|| Gone::Service(missing.clone())))
                    });
                    if let Some(g) = gone {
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
