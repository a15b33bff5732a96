//! A reset request, sent and confirmed: the daemon must say it acted on *this* request.

use crate::domain::Domain;
use crate::ports::{self, IpcError, Publishers, Sender, RESET_LIMITS};
use crate::{SafetyClient, StatusClient};
use faultmon_contract::{cause, ResetRequest, SafetyState};
use std::time::Duration;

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
        &d.reset_service(),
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
