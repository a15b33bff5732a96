//! Signals as flags: SIGTERM and SIGINT ask for an orderly stop, SIGHUP for a config reload.
//! The rest of the program never sees a signal; the loop checks the flags on every wake-up (a
//! signal interrupts the WaitSet's wait, so it is seen at once).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// The flags the handlers set.
#[derive(Clone, Debug)]
pub struct Signals {
    stop: Arc<AtomicBool>,
    reload: Arc<AtomicBool>,
}

impl Signals {
    /// Installs the handlers.
    pub fn install() -> std::io::Result<Signals> {
        let s = Signals {
            stop: Arc::new(AtomicBool::new(false)),
            reload: Arc::new(AtomicBool::new(false)),
        };
        for sig in [signal_hook::consts::SIGTERM, signal_hook::consts::SIGINT] {
            signal_hook::flag::register(sig, Arc::clone(&s.stop))?;
        }
        signal_hook::flag::register(signal_hook::consts::SIGHUP, Arc::clone(&s.reload))?;
        Ok(s)
    }

    /// A stop was requested.
    pub fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Requests a stop from inside the program.
    pub fn request_stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// A reload was requested since the last call (clears the request).
    pub fn take_reload(&self) -> bool {
        self.reload.swap(false, Ordering::Relaxed)
    }
}

/// When `FAULTMON_DIE_WITH_PARENT` is set, the kernel kills this process when its parent dies:
/// test harnesses and `faultmon-lab demo` use it so that no child outlives them.
pub fn die_with_parent_if_asked() {
    if std::env::var_os("FAULTMON_DIE_WITH_PARENT").is_some() {
        let _ =
            rustix::process::set_parent_process_death_signal(Some(rustix::process::Signal::KILL));
    }
}
