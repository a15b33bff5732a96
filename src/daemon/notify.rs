//! systemd's notify protocol from the monitor loop: READY=1 once every port exists, STATUS= on
//! each state change, WATCHDOG=1 after the loop made progress (never from a side timer, so a hung
//! loop is restarted), STOPPING=1 at shutdown. Without `NOTIFY_SOCKET` every call is a no-op.
//!
//! Test hook, only in builds with the `test-hooks` feature (the test suite's, never a robot's):
//! `FAULTMON_TEST_STALL_AFTER_MS=N` makes the loop hang N ms after it is ready, as a deadlocked
//! loop would, so that a test can see the watchdog pings stop.

use crate::daemon::Hooks;
use faultmon_contract::SafetyState;
use sd_notify::NotifyState;

/// The notify hooks.
pub struct SystemdHooks {
    watchdog_ns: Option<u64>,
    last_ping_ns: u64,
    last_status: Option<(u32, u32)>,
    stall_after_ns: Option<u64>,
    ready_ns: u64,
}

impl SystemdHooks {
    /// Reads `WATCHDOG_USEC` (pings at half of it) and the test hook.
    pub fn from_env() -> SystemdHooks {
        SystemdHooks {
            watchdog_ns: sd_notify::watchdog_enabled().map(|d| d.as_nanos() as u64 / 2),
            last_ping_ns: 0,
            last_status: None,
            stall_after_ns: stall_hook(),
            ready_ns: 0,
        }
    }

    fn status(&mut self, s: &SafetyState) {
        let key = (s.state, s.cause);
        if self.last_status != Some(key) {
            self.last_status = Some(key);
            let text = format!(
                "{} (cause bits {:#x})",
                faultmon_contract::state::name(s.state),
                s.cause
            );
            let _ = sd_notify::notify(&[NotifyState::Status(&text)]);
        }
    }
}

#[cfg(feature = "test-hooks")]
fn stall_hook() -> Option<u64> {
    std::env::var("FAULTMON_TEST_STALL_AFTER_MS")
        .ok()
        .and_then(|v| v.parse::<u64>().ok())
        .map(|ms| ms.saturating_mul(1_000_000))
}

#[cfg(not(feature = "test-hooks"))]
fn stall_hook() -> Option<u64> {
    None
}

impl Hooks for SystemdHooks {
    fn ready(&mut self, state: &SafetyState) {
        self.ready_ns = state.stamp_ns;
        let _ = sd_notify::notify(&[NotifyState::Ready]);
        self.status(state);
        if self.watchdog_ns.is_some() {
            let _ = sd_notify::notify(&[NotifyState::Watchdog]);
            self.last_ping_ns = state.stamp_ns;
        }
    }

    fn progress(&mut self, state: &SafetyState, now_ns: u64) {
        if let Some(after) = self.stall_after_ns {
            if now_ns.saturating_sub(self.ready_ns) > after {
                tracing::warn!("FAULTMON_TEST_STALL_AFTER_MS: the loop hangs now (test hook)");
                loop {
                    std::thread::sleep(std::time::Duration::from_secs(3600));
                }
            }
        }
        self.status(state);
        if let Some(every) = self.watchdog_ns {
            if now_ns.saturating_sub(self.last_ping_ns) >= every {
                let _ = sd_notify::notify(&[NotifyState::Watchdog]);
                self.last_ping_ns = now_ns;
            }
        }
    }

    fn stopping(&mut self) {
        let _ = sd_notify::notify(&[NotifyState::Stopping]);
    }
}
