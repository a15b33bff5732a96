//! "Is motion allowed now?": the safety state as a motor controller must judge it.
//!
//! Fail-safe by construction: motion is allowed only while the newest SafetyState *received*
//! says OK, is stamped no later than [`FUTURE_TOLERANCE_NS`] after the caller's clock and no
//! earlier than the timeout before it, and comes from an established publisher (at least
//! [`ESTABLISHED_AFTER`] states in a row from the same publisher, with increasing seq and stamps).
//! No state yet, a FAULT, a STALE, a dead or hung monitor, a failing shared-memory read, a state
//! stamped in the future (a forged `u64::MAX` that would look fresh forever), or a publisher that
//! just changed: all answer "no". The C header documents the same algorithm for other languages.

use crate::domain::Domain;
use crate::ports::{self, IpcError, Receiver, SAFETY_LIMITS};
use faultmon_contract::{cause, state, SafetyState};
use iceoryx2::prelude::*;
use std::time::Duration;

/// A state stamped this far after the reader's clock is refused: the daemon stamps with the
/// same CLOCK_MONOTONIC just before it sends, so only a forger's or another clock's state is
/// ever later than the moment it is read (plus the reader's own clock read, a few µs).
pub const FUTURE_TOLERANCE_NS: u64 = 5_000_000;

/// States in a row from one publisher, in order, before it is believed: a new publisher (a
/// restarted daemon, or a one-shot forger after the daemon died) is not trusted on one message.
pub const ESTABLISHED_AFTER: u32 = 2;

/// The judgement of one state at one instant (pure; what [`SafetyClient::motion_allowed`] and
/// every other language's client compute).
pub fn judge(s: &SafetyState, streak: u32, now_ns: u64, timeout_ns: u64) -> bool {
    s.state == state::OK
        && streak >= ESTABLISHED_AFTER
        && s.stamp_ns <= now_ns.saturating_add(FUTURE_TOLERANCE_NS)
        && now_ns.saturating_sub(s.stamp_ns) <= timeout_ns
}

/// A subscriber to the safety state.
pub struct SafetyClient {
    receiver: Receiver<SafetyState>,
    latest: Option<SafetyState>,
    publisher: Option<u128>,
    streak: u32,
    publisher_changes: u64,
    timeout_ns: u64,
    _node: Node<ipc::Service>,
}

impl SafetyClient {
    /// Opens the safety service of the config's domain (creating it with faultmon's own limits
    /// if the daemon is not up yet, so that it keeps admitting exactly one publisher).
    pub fn open(domain: impl Into<Domain>, timeout: Duration) -> Result<SafetyClient, IpcError> {
        let d: Domain = domain.into();
        let node = ports::node(&d.iceoryx2()?, &format!("{}-client", d.node_name))?;
        let receiver = Receiver::open(&node, &d.safety_service(), None, SAFETY_LIMITS)?;
        Ok(SafetyClient {
            receiver,
            latest: None,
            publisher: None,
            streak: 0,
            publisher_changes: 0,
            timeout_ns: timeout.as_nanos() as u64,
            _node: node,
        })
    }

    /// Reads every pending state; returns the newest one received (arrival order: a state's
    /// own stamp never makes it "newer" than one that came after it).
    pub fn poll(&mut self) -> Result<Option<SafetyState>, IpcError> {
        self.receiver.drain_events();
        while let Some((s, origin)) = self.receiver.receive_with_origin()? {
            let in_order = self.publisher == Some(origin)
                && self
                    .latest
                    .is_some_and(|l| s.seq > l.seq && s.stamp_ns > l.stamp_ns);
            if in_order {
                self.streak = self.streak.saturating_add(1);
            } else {
                if self.publisher.is_some() {
                    self.publisher_changes += 1;
                }
                self.publisher = Some(origin);
                self.streak = 1;
            }
            self.latest = Some(s);
        }
        Ok(self.latest)
    }

    /// Blocks up to `timeout` for the next publication, then polls.
    pub fn wait(&mut self, timeout: Duration) -> Result<Option<SafetyState>, IpcError> {
        let _ = self.receiver.listener.timed_wait(|_| {}, timeout);
        self.poll()
    }

    /// True only when the newest state received is OK, from an established publisher, and
    /// stamped within `[now − timeout, now + FUTURE_TOLERANCE_NS]`.
    pub fn motion_allowed(&mut self, now_ns: u64) -> bool {
        match self.poll() {
            Ok(Some(s)) => judge(&s, self.streak, now_ns, self.timeout_ns),
            _ => false,
        }
    }

    /// Whether the newest state received is to be believed at `now_ns` as far as its stamp and
    /// publisher go (whatever its state value): what a display shows as "live".
    pub fn is_live(&self, now_ns: u64) -> bool {
        self.latest.is_some_and(|s| {
            let ok = SafetyState {
                state: state::OK,
                ..s
            };
            judge(&ok, self.streak, now_ns, self.timeout_ns)
        })
    }

    /// The newest state received, without reading.
    pub fn latest(&self) -> Option<SafetyState> {
        self.latest
    }

    /// How often the publisher changed (a new publisher id, or seq or stamp going backwards).
    pub fn publisher_changes(&self) -> u64 {
        self.publisher_changes
    }
}

/// One line for a state, as `faultmon watch`, the soak and the dashboard print it.
pub fn describe(s: &SafetyState) -> String {
    format!(
        "{} cause=[{}] min_probability={:.3e} seq={}",
        state::name(s.state),
        if s.cause == 0 {
            String::new()
        } else {
            cause::names(s.cause, ",")
        },
        s.min_probability,
        s.seq
    )
}
