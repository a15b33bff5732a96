//! "Is motion allowed now?": the safety state as a motor controller must judge it, the status
//! reader, and reset requests.
//!
//! Fail-safe by construction: motion is allowed only while the newest SafetyState *received*
//! says OK, is stamped no later than [`FUTURE_TOLERANCE_NS`] after the caller's clock and no
//! earlier than the timeout before it, and comes from an established publisher (at least
//! [`ESTABLISHED_AFTER`] states in a row from the same publisher, with increasing seq and stamps).
//! No state yet, a FAULT, a STALE, a dead or hung monitor, a failing shared-memory read, a state
//! stamped in the future (a forged `u64::MAX` that would look fresh forever), or a publisher that
//! just changed: all answer "no". The C header documents the same algorithm for other languages.

use crate::domain::Domain;
use crate::ports::{self, IpcError, Publishers, Receiver, Sender, RESET_LIMITS, SAFETY_LIMITS};
use faultmon_contract::{
    cause, state, GyroBiasStatus, HeadingStatus, RecorderStatus, ResetRequest, RosStatus,
    SafetyState, Status, Telemetry,
};
use iceoryx2::prelude::*;
use std::fmt::Debug;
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
        let receiver = Receiver::open(&node, &d.safety_service, None, SAFETY_LIMITS)?;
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

/// A subscriber to one of the daemon's diagnostics services, keeping only the newest sample:
/// [`StatusClient`] and [`TelemetryClient`].
pub struct Latest<T: Debug + ZeroCopySend + Copy + 'static> {
    receiver: Receiver<T>,
    _node: Node<ipc::Service>,
}

/// A subscriber to the status (diagnostics) service.
pub type StatusClient = Latest<Status>;
/// A subscriber to the telemetry service (thresholds, wheel intervals, the daemon's latency).
pub type TelemetryClient = Latest<Telemetry>;
/// A subscriber to the flight recorder's counters.
pub type RecorderClient = Latest<RecorderStatus>;
/// A subscriber to the heading test's diagnostics (the gyro bias, the pairs, the attribution).
pub type HeadingClient = Latest<HeadingStatus>;

impl Latest<HeadingStatus> {
    /// Opens the heading service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<HeadingClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.heading_service)
    }
}

/// A subscriber to the gyro bias and its uncertainty (beside the heading service).
pub type GyroBiasClient = Latest<GyroBiasStatus>;

impl Latest<GyroBiasStatus> {
    /// Opens the gyro-bias service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<GyroBiasClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.gyro_bias_service())
    }
}

/// A subscriber to `faultmon-ros`'s status (the stop path, stops, resets over ROS 2).
pub type RosStatusClient = Latest<RosStatus>;

impl Latest<RosStatus> {
    /// Opens the ROS 2 adapter's status service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<RosStatusClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service_with(&d, &d.ros_status_service(), ports::ROS_STATUS_LIMITS)
    }
}

impl Latest<RecorderStatus> {
    /// Opens the recorder service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<RecorderClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.recorder_service)
    }
}

impl Latest<Status> {
    /// Opens the status service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<StatusClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.status_service)
    }
}

impl Latest<Telemetry> {
    /// Opens the telemetry service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<TelemetryClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.telemetry_service)
    }
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Latest<T> {
    fn open_service(d: &Domain, service: &str) -> Result<Latest<T>, IpcError> {
        Latest::open_service_with(d, service, SAFETY_LIMITS)
    }

    fn open_service_with(
        d: &Domain,
        service: &str,
        create: ports::PubSubLimits,
    ) -> Result<Latest<T>, IpcError> {
        let node = ports::node(&d.iceoryx2()?, &format!("{}-status", d.node_name))?;
        let receiver = Receiver::open(&node, service, None, create)?;
        Ok(Latest {
            receiver,
            _node: node,
        })
    }

    /// The newest pending sample, if any.
    pub fn latest(&mut self) -> Result<Option<T>, IpcError> {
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
pub fn request_reset(
    domain: impl Into<Domain>,
    timeout: Duration,
) -> Result<ResetOutcome, IpcError> {
    let d: Domain = domain.into();
    let mut safety = SafetyClient::open(d.clone(), timeout)?;
    let mut status = StatusClient::open(d.clone())?;
    let mut acted = false;
    let node = ports::node(&d.iceoryx2()?, &format!("{}-reset", d.node_name))?;
    let sender: Sender<ResetRequest> = Sender::open(
        &node,
        &d.reset_service,
        None,
        RESET_LIMITS,
        Publishers::Shared,
    )?;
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
            if acted && s.stamp_ns >= start && s.cause & cause::RESET_ACK != 0 {
                return Ok(ResetOutcome::Confirmed(s));
            }
        }
        if now > deadline {
            return Ok(ResetOutcome::Unconfirmed);
        }
    }
}
