//! A small client for a Rust motor controller: "is motion allowed now?".
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let cfg = faultmon::config::Config::from_file("config/faultmon.toml".as_ref())?;
//! let mut safety = faultmon::client::SafetyClient::open(&cfg, std::time::Duration::from_millis(100))?;
//! loop {
//!     let allowed = safety.motion_allowed(faultmon::clock::monotonic_ns());
//!     // command the motors only when `allowed`, else stop
//!     # break;
//! }
//! # Ok(()) }
//! ```
//! Fail-safe by construction: motion is allowed only while the newest SafetyState says OK and is
//! younger than the timeout. No state yet, a FAULT, a STALE, a dead or hung monitor, or a
//! failing shared-memory read: all answer "no".

use crate::config::Config;
use crate::contract::{state, ResetRequest, SafetyState, Status};
use crate::shm::{self, IpcError, Receiver, Sender, RESET_LIMITS, SAFETY_LIMITS};
use iceoryx2::prelude::*;
use std::time::Duration;

/// A subscriber to the safety state.
pub struct SafetyClient {
    receiver: Receiver<SafetyState>,
    latest: Option<SafetyState>,
    timeout_ns: u64,
    _node: Node<ipc::Service>,
}

impl SafetyClient {
    /// Opens the safety service of the config's domain (creating it with faultmon's own limits
    /// if the daemon is not up yet, so that it keeps admitting exactly one publisher).
    pub fn open(cfg: &Config, timeout: Duration) -> Result<SafetyClient, IpcError> {
        let domain = shm::domain_config(&cfg.daemon)?;
        let node = shm::node(&domain, &format!("{}-client", cfg.daemon.node_name))?;
        let receiver = Receiver::open(&node, &cfg.daemon.safety_service, None, SAFETY_LIMITS)?;
        Ok(SafetyClient {
            receiver,
            latest: None,
            timeout_ns: timeout.as_nanos() as u64,
            _node: node,
        })
    }

    /// Reads every pending state; returns the newest one seen so far.
    pub fn poll(&mut self) -> Result<Option<SafetyState>, IpcError> {
        self.receiver.drain_events();
        while let Some(s) = self.receiver.receive()? {
            if self.latest.is_none_or(|l| s.stamp_ns >= l.stamp_ns) {
                self.latest = Some(s);
            }
        }
        Ok(self.latest)
    }

    /// Blocks up to `timeout` for the next publication, then polls.
    pub fn wait(&mut self, timeout: Duration) -> Result<Option<SafetyState>, IpcError> {
        let _ = self.receiver.listener.timed_wait(|_| {}, timeout);
        self.poll()
    }

    /// True only when the newest state is OK and younger than the timeout at `now_ns`.
    pub fn motion_allowed(&mut self, now_ns: u64) -> bool {
        match self.poll() {
            Ok(Some(s)) => {
                s.state == state::OK && now_ns.saturating_sub(s.stamp_ns) <= self.timeout_ns
            }
            _ => false,
        }
    }

    /// The newest state seen, without reading.
    pub fn latest(&self) -> Option<SafetyState> {
        self.latest
    }
}

/// A subscriber to the status (diagnostics) service.
pub struct StatusClient {
    receiver: Receiver<Status>,
    _node: Node<ipc::Service>,
}

impl StatusClient {
    /// Opens the status service of the config's domain.
    pub fn open(cfg: &Config) -> Result<StatusClient, IpcError> {
        let domain = shm::domain_config(&cfg.daemon)?;
        let node = shm::node(&domain, &format!("{}-status", cfg.daemon.node_name))?;
        let receiver = Receiver::open(&node, &cfg.daemon.status_service, None, SAFETY_LIMITS)?;
        Ok(StatusClient {
            receiver,
            _node: node,
        })
    }

    /// The newest pending status, if any.
    pub fn latest(&mut self) -> Result<Option<Status>, IpcError> {
        self.receiver.drain_events();
        let mut last = None;
        while let Some(s) = self.receiver.receive()? {
            last = Some(s);
        }
        Ok(last)
    }
}

/// What became of a reset request.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResetOutcome {
    /// The daemon acknowledged it; the state it published then.
    Confirmed(SafetyState),
    /// No acknowledgement within the timeout (no daemon, or it refused the request).
    Unconfirmed,
}

/// Sends a reset request and waits until the daemon confirms that it acted on *this* request:
/// the status service names its stamp as the last reset accepted; the SafetyState published
/// after it is returned. A request is a fresh decision: the daemon ignores old or repeated ones.
pub fn request_reset(cfg: &Config, timeout: Duration) -> Result<ResetOutcome, IpcError> {
    let mut safety = SafetyClient::open(cfg, timeout)?;
    let mut status = StatusClient::open(cfg)?;
    let mut acted = false;
    let domain = shm::domain_config(&cfg.daemon)?;
    let node = shm::node(&domain, &format!("{}-reset", cfg.daemon.node_name))?;
    let sender: Sender<ResetRequest> =
        Sender::open(&node, &cfg.daemon.reset_service, None, RESET_LIMITS, false)?;
    let start = crate::clock::monotonic_ns();
    let req = ResetRequest {
        stamp_ns: start,
        seq: start ^ u64::from(std::process::id()),
    };
    let deadline = start + timeout.as_nanos() as u64;
    let mut sent_at = 0;
    loop {
        let now = crate::clock::monotonic_ns();
        // The daemon's subscriber may connect a moment after ours: repeat the same request (it
        // acts once per (stamp, seq)) until acknowledged.
        if now - sent_at > 50_000_000 {
            sender.send(req)?;
            sent_at = now;
        }
        if let Some(st) = status.latest()? {
            acted |= st.last_reset_stamp_ns == req.stamp_ns;
        }
        if let Some(s) = safety.wait(Duration::from_millis(10))? {
            if acted && s.stamp_ns >= start && s.cause & crate::contract::cause::RESET_ACK != 0 {
                return Ok(ResetOutcome::Confirmed(s));
            }
        }
        if now > deadline {
            return Ok(ResetOutcome::Unconfirmed);
        }
    }
}
