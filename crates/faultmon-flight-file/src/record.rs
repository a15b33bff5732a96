//! What a recording holds, as the recorder hands it to the writer and the reader gives it back:
//! the event that opened it and the window of timed samples around it.

use faultmon_contract::{
    EncoderSample, ImuSample, PoseSample, ResetRequest, RosStatus, SafetyState, Status,
    STATUS_COUNTERS,
};
use faultmon_core::monitor::Verdict;
use std::sync::Arc;

/// `T` with the time it belongs to (arrival or stamp, ns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timed<T> {
    /// When (the daemon's CLOCK_MONOTONIC, ns).
    pub at_ns: u64,
    /// Its number in the engine's event stream (`faultmon_engine::events`): the order the engine
    /// took the inputs in and made its verdicts and states. 0: not from the engine (statuses),
    /// or a file written before the number was kept.
    pub order: u64,
    /// What.
    pub value: T,
}

/// A reset request as it arrived.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ResetRecord {
    /// The request.
    pub request: ResetRequest,
    /// The publisher, as iceoryx2 identifies it (its unique port id).
    pub publisher: u128,
    /// Whether it acted.
    pub accepted: bool,
}

/// Why a recording was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// The state went into FAULT.
    Fault,
    /// The state went into STALE.
    Stale,
    /// A reset acted.
    Reset,
}

impl Trigger {
    /// Its name in file names and records.
    pub fn name(self) -> &'static str {
        match self {
            Trigger::Fault => "fault",
            Trigger::Stale => "stale",
            Trigger::Reset => "reset",
        }
    }
}

/// The transition (or reset) a recording is about, with its numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// What.
    pub trigger: Trigger,
    /// When (ns, the daemon's clock).
    pub at_ns: u64,
    /// The state published before.
    pub from: SafetyState,
    /// The state published at the transition (for a reset: the next one).
    pub to: SafetyState,
    /// The isolated wheel (−1: none) and its ε̂ (NaN: none).
    pub isolated_wheel: i32,
    /// The wheel's ε̂.
    pub scale_error: f64,
    /// The reset that acted (for [`Trigger::Reset`]).
    pub reset: Option<ResetRecord>,
}

/// One recording's content, handed to the writer. Allocated once with the rings' capacities.
#[derive(Clone, Debug)]
pub struct Window {
    /// The transition.
    pub event: Event,
    /// First and last instant covered (ns).
    pub from_ns: u64,
    /// Last instant covered (ns).
    pub to_ns: u64,
    /// When the daemon started (ns): a window that starts at or before it holds every input.
    pub daemon_start_ns: u64,
    /// True when the window holds every input since the statistics were last cleared (the
    /// daemon's start or a reset): then a replay of it must reproduce the daemon exactly.
    pub complete_history: bool,
    /// The status counters when the window closed.
    pub counters_at_close: [u64; STATUS_COUNTERS],
    /// Samples overwritten in the rings before the window closed.
    pub ring_overwrites: u64,
    /// Encoder samples, by arrival.
    pub encoders: Vec<Timed<EncoderSample>>,
    /// Pose samples, by arrival.
    pub poses: Vec<Timed<PoseSample>>,
    /// IMU samples, by arrival (empty without `[imu]`).
    pub imu: Vec<Timed<ImuSample>>,
    /// Reset requests, by arrival.
    pub resets: Vec<Timed<ResetRecord>>,
    /// Published safety states, by stamp.
    pub states: Vec<Timed<SafetyState>>,
    /// Published statuses, by stamp.
    pub statuses: Vec<Timed<Status>>,
    /// The ROS 2 adapter's statuses, by arrival (empty without `faultmon-ros`).
    pub ros: Vec<Timed<RosStatus>>,
    /// The verdicts, by the time they were made.
    pub verdicts: Vec<Timed<Verdict>>,
    /// What is recorded about the config (updated on reload).
    pub config: Arc<crate::RecordedConfig>,
}
