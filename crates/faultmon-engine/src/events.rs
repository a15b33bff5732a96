//! The engine's one ordered stream out: every input it took in, every verdict, every change of
//! attribution and every state it published, numbered in the order they happened.
//!
//! The flight recorder keeps every event with its number (the safety port sends the state
//! `Engine::safety_state` returns, the same value as its [`Event::State`]), and the recording's reader puts the inputs back in that order, so that
//! no consumer has to know in which order the loop drains its inputs: the engine says it.
//! Fixed-size, so that the per-sample path allocates nothing; a consumer that does not take the
//! events between two inputs loses the newest ones, counted in [`EventQueue::missed`].

use faultmon_contract::{EncoderSample, ImuSample, PoseSample, ResetRequest, SafetyState};
use faultmon_core::detect::heading::Attribution;
use faultmon_core::monitor::Verdict;

/// One thing the engine took in or decided.
// A verdict is 1.1 kB and an input under 100 B: boxing the verdict would allocate on the
// per-sample path, and the queue's 32 slots are 37 kB allocated once.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// An encoder sample, accepted or refused (a replay refuses it again).
    Encoder(EncoderSample),
    /// A pose sample, accepted or refused.
    Pose(PoseSample),
    /// An IMU sample, accepted or refused.
    Imu(ImuSample),
    /// A reset request and whether it acted.
    Reset {
        /// The request.
        request: ResetRequest,
        /// Who sent it, as the transport identifies the publisher (0: unknown).
        origin: u128,
        /// It acted: statistics cleared, latch released.
        accepted: bool,
        /// The wheel named for the fault it released (−1: none) and its ε̂, as they were before.
        isolation: (i32, f64),
    },
    /// An observation interval the core completed.
    Verdict(Verdict),
    /// The source blamed for the latched fault changed (the core's settled attribution).
    Attribution {
        /// What it names now.
        now: Attribution,
        /// What it named before (`None`: the first since the start or a reset).
        before: Option<Attribution>,
    },
    /// A safety state the engine handed out for publication.
    State {
        /// The state.
        state: SafetyState,
        /// The wheel named for the latched fault (−1: none) and its ε̂.
        isolation: (i32, f64),
    },
}

/// An [`Event`] with its place in the stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Numbered {
    /// Its number: 1, 2, 3… from the engine's start, never reused, never out of order.
    pub order: u64,
    /// The engine's clock when it happened (the caller's `now`, ns).
    pub at_ns: u64,
    /// What happened.
    pub event: Event,
}

/// The events not yet taken, oldest first.
pub struct EventQueue {
    buf: [Option<Numbered>; EventQueue::CAPACITY],
    len: usize,
    next: u64,
    /// Events dropped because the queue was full (their numbers are missing from the stream).
    pub missed: u64,
}

impl EventQueue {
    /// Events held between two takes: one input, the verdicts a long catch-up completes at
    /// once, an attribution and a state, with room to spare.
    pub const CAPACITY: usize = 32;

    pub(crate) fn new() -> EventQueue {
        EventQueue {
            buf: [None; Self::CAPACITY],
            len: 0,
            next: 1,
            missed: 0,
        }
    }

    /// Numbers `event` and keeps it; when full, it is counted as missed (its number is still
    /// used, so a consumer sees the gap).
    pub(crate) fn push(&mut self, at_ns: u64, event: Event) {
        let order = self.next;
        self.next += 1;
        if self.len < Self::CAPACITY {
            self.buf[self.len] = Some(Numbered {
                order,
                at_ns,
                event,
            });
            self.len += 1;
        } else {
            self.missed += 1;
        }
    }

    /// Hands every event held to `f`, oldest first, and empties the queue.
    pub(crate) fn take(&mut self, mut f: impl FnMut(&Numbered)) {
        for e in self.buf[..self.len].iter().flatten() {
            f(e);
        }
        self.len = 0;
    }
}
