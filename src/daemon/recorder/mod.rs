//! The flight recorder: the last `pre_s` seconds of what the daemon received and decided, kept
//! in preallocated rings, and at every transition into FAULT or STALE and at every reset one
//! MCAP file covering `pre_s` before and `post_s` after — written by a thread of its own.
//!
//! The loop's side ([`Recorder`]) only copies samples into rings; when a window closes it copies
//! the window into the one preallocated [`Window`] buffer and hands it to the writer over a
//! bounded channel (`try_send`: never waits). The writer ([`writer`]) turns it into a file
//! ([`file`]), keeps the directory within `max_files` and `max_bytes`, and hands the buffer back.
//! A window that closes while the buffer is still with the writer waits (it stays in the rings)
//! until the buffer returns or its oldest samples are about to be overwritten; what cannot be
//! written is counted on the recorder service and logged once — never silently dropped, and
//! never at the loop's expense.

pub mod ring;
pub mod writer;

use faultmon_config::Config;
use faultmon_contract::{
    state, EncoderSample, ImuSample, PoseSample, RecorderStatus, ResetRequest, RosStatus,
    SafetyState, Status, STATUS_COUNTERS,
};
use faultmon_core::monitor::Verdict;
use faultmon_engine::events::{Event as EngineEvent, Numbered};
use faultmon_flight_file::{Event, RecordedConfig, ResetRecord, Trigger, Window};
use ring::Ring;
use std::path::PathBuf;
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::Arc;

/// A buffer whose pages are touched at start ([`ring::prefault`]).
trait Prefault {
    fn prefault(&mut self);
}

impl<T> Prefault for Vec<T> {
    fn prefault(&mut self) {
        ring::prefault(self);
    }
}

/// A window waiting for its end.
#[derive(Clone, Copy, Debug)]
struct Pending {
    event: Event,
    from_ns: u64,
    to_ns: u64,
}

/// The ROS 2 adapter's statuses kept: a few a second plus one per reset request over ROS 2 (a
/// flood of requests overwrites the oldest, counted in `ring_overwrites`).
const ROS_STATUS_CAPACITY: usize = 1024;

/// At most this many windows open at once (a flapping state beyond it is counted as lost).
const MAX_PENDING: usize = 8;

/// The rings.
struct Rings {
    encoders: Ring<EncoderSample>,
    poses: Ring<PoseSample>,
    imu: Ring<ImuSample>,
    resets: Ring<ResetRecord>,
    states: Ring<SafetyState>,
    statuses: Ring<Status>,
    ros: Ring<RosStatus>,
    verdicts: Ring<Verdict>,
}

/// The loop's side of the recorder.
pub struct Recorder {
    rings: Rings,
    pending: [Option<Pending>; MAX_PENDING],
    /// The buffer, when it is here (else with the writer).
    buffer: Option<Box<Window>>,
    jobs: SyncSender<Box<Window>>,
    returned: Receiver<Box<Window>>,
    shared: Arc<writer::Shared>,
    writer: Option<std::thread::JoinHandle<()>>,
    config: Arc<RecordedConfig>,
    pre_ns: u64,
    post_ns: u64,
    daemon_start_ns: u64,
    /// The newest reset that acted (ns), 0: none.
    last_reset_ns: u64,
    last_state: Option<SafetySnapshotLite>,
}

/// The published state the recorder compares the next one with.
#[derive(Clone, Copy, Debug)]
struct SafetySnapshotLite {
    state: SafetyState,
}

/// Why the recorder could not start.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    /// The writer thread could not be spawned.
    #[error("cannot start the recorder's writer thread: {0}")]
    Thread(#[source] std::io::Error),
}

impl Recorder {
    /// The recorder for `cfg` writing to `dir`, or `None` when it is off. Allocates its rings
    /// and its buffer now, once.
    pub fn start(
        cfg: &Config,
        dir: PathBuf,
        daemon_start_ns: u64,
    ) -> Result<Recorder, RecorderError> {
        let r = &cfg.recorder;
        let cap = r.input_capacity;
        let span_s = (r.pre_ns + r.post_ns) as f64 * 1e-9;
        let status_cap = (span_s / (cfg.daemon.status_ns as f64 * 1e-9)).ceil() as usize + 4;
        let rings = Rings {
            encoders: Ring::new(cap),
            poses: Ring::new(cap),
            // Without an IMU nothing arrives: a token ring.
            imu: Ring::new(if cfg.imu.is_some() { cap } else { 1 }),
            resets: Ring::new(256),
            // A state per wake-up with an input, and the heartbeats between.
            states: Ring::new(
                2 * cap + (span_s / (cfg.daemon.heartbeat_ns as f64 * 1e-9)) as usize,
            ),
            statuses: Ring::new(status_cap),
            ros: Ring::new(ROS_STATUS_CAPACITY),
            verdicts: Ring::new(cap),
        };
        let config = Arc::new(RecordedConfig::of(cfg));
        let buffer = Box::new(Window {
            event: Event {
                trigger: Trigger::Fault,
                at_ns: 0,
                from: zero_state(),
                to: zero_state(),
                isolated_wheel: -1,
                scale_error: f64::NAN,
                reset: None,
            },
            from_ns: 0,
            to_ns: 0,
            daemon_start_ns,
            complete_history: false,
            counters_at_close: [0; STATUS_COUNTERS],
            ring_overwrites: 0,
            encoders: Vec::with_capacity(rings.encoders.capacity()),
            poses: Vec::with_capacity(rings.poses.capacity()),
            imu: Vec::with_capacity(rings.imu.capacity()),
            resets: Vec::with_capacity(rings.resets.capacity()),
            states: Vec::with_capacity(rings.states.capacity()),
            statuses: Vec::with_capacity(rings.statuses.capacity()),
            ros: Vec::with_capacity(rings.ros.capacity()),
            verdicts: Vec::with_capacity(rings.verdicts.capacity()),
            config: config.clone(),
        });
        let mut buffer = buffer;
        for touch in [
            &mut buffer.encoders as &mut dyn Prefault,
            &mut buffer.poses,
            &mut buffer.imu,
            &mut buffer.resets,
            &mut buffer.states,
            &mut buffer.statuses,
            &mut buffer.ros,
            &mut buffer.verdicts,
        ] {
            touch.prefault();
        }
        let (jobs, returned, shared, handle) =
            writer::spawn(dir, r.max_files, r.max_bytes).map_err(RecorderError::Thread)?;
        Ok(Recorder {
            rings,
            pending: [None; MAX_PENDING],
            buffer: Some(buffer),
            jobs,
            returned,
            shared,
            writer: Some(handle),
            config,
            pre_ns: r.pre_ns,
            post_ns: r.post_ns,
            daemon_start_ns,
            last_reset_ns: 0,
            last_state: None,
        })
    }

    /// One event of the engine's stream, kept with its number so that the recording's reader
    /// puts the inputs back in the order the engine took them. A transition into FAULT or
    /// STALE, and a reset that acted, opens a recording. The attribution's changes are in the
    /// verdicts that carry them.
    pub fn event(&mut self, e: &Numbered) {
        let (at, order) = (e.at_ns, e.order);
        match e.event {
            EngineEvent::Encoder(s) => self.rings.encoders.push(at, order, s),
            EngineEvent::Pose(p) => self.rings.poses.push(at, order, p),
            EngineEvent::Imu(s) => self.rings.imu.push(at, order, s),
            EngineEvent::Verdict(v) => self.rings.verdicts.push(at, order, v),
            EngineEvent::Reset {
                request,
                origin,
                accepted,
                isolation,
            } => self.reset(&request, origin, accepted, at, order, isolation),
            EngineEvent::State { state, isolation } => self.state(&state, order, isolation),
            EngineEvent::Attribution { .. } => {}
        }
    }

    /// A status was published.
    pub fn status(&mut self, s: &Status) {
        self.rings.statuses.push(s.stamp_ns, 0, *s);
    }

    /// A status of the ROS 2 adapter arrived at `now`.
    pub fn ros_status(&mut self, s: &RosStatus, now: u64) {
        self.rings.ros.push(now, 0, *s);
    }

    /// A reset request arrived at `now`; `accepted` when it acted (then a recording starts).
    fn reset(
        &mut self,
        r: &ResetRequest,
        publisher: u128,
        accepted: bool,
        now: u64,
        order: u64,
        iso: (i32, f64),
    ) {
        let rec = ResetRecord {
            request: *r,
            publisher,
            accepted,
        };
        self.rings.resets.push(now, order, rec);
        if accepted {
            let from = self.last_state.map_or_else(zero_state, |l| l.state);
            self.open(Event {
                trigger: Trigger::Reset,
                at_ns: now,
                from,
                to: from,
                isolated_wheel: iso.0,
                scale_error: iso.1,
                reset: Some(rec),
            });
            self.last_reset_ns = now;
        }
    }

    /// A safety state was published; a transition into FAULT or STALE (not the first state
    /// after the start) opens a recording. `iso` is the isolated wheel and its ε̂.
    fn state(&mut self, s: &SafetyState, order: u64, iso: (i32, f64)) {
        self.rings.states.push(s.stamp_ns, order, *s);
        // The reset's recording shows the state that followed it.
        for p in self.pending.iter_mut().flatten() {
            if p.event.trigger == Trigger::Reset && p.event.to.seq == p.event.from.seq {
                p.event.to = *s;
            }
        }
        if let Some(prev) = self.last_state {
            let into = |st: u32| s.state == st && prev.state.state != st;
            let trigger = if into(state::FAULT) {
                Some(Trigger::Fault)
            } else if into(state::STALE) {
                Some(Trigger::Stale)
            } else {
                None
            };
            if let Some(trigger) = trigger {
                self.open(Event {
                    trigger,
                    at_ns: s.stamp_ns,
                    from: prev.state,
                    to: *s,
                    isolated_wheel: iso.0,
                    scale_error: iso.1,
                    reset: None,
                });
            }
        }
        self.last_state = Some(SafetySnapshotLite { state: *s });
    }

    fn open(&mut self, event: Event) {
        let p = Pending {
            event,
            from_ns: event.at_ns.saturating_sub(self.pre_ns),
            to_ns: event.at_ns.saturating_add(self.post_ns),
        };
        match self.pending.iter_mut().find(|p| p.is_none()) {
            Some(slot) => *slot = Some(p),
            None => self.lose(),
        }
    }

    fn lose(&self) {
        let n = self.shared.lost();
        if n.is_power_of_two() {
            tracing::error!(
                recordings_lost = n,
                "flight recorder: a recording was lost (too many transitions at once, or the writer is still busy); see the recorder service"
            );
        }
    }

    /// The config changed (reload): recordings from now on carry the new one.
    pub fn set_config(&mut self, cfg: &Config) {
        self.config = Arc::new(RecordedConfig::of(cfg));
    }

    /// Closes the windows whose end has come (at most one per call: one buffer), handing them to
    /// the writer. `counters` are the status counters now. Allocates nothing; never waits.
    pub fn poll(&mut self, now: u64, counters: impl FnOnce() -> [u64; STATUS_COUNTERS]) {
        if self.pending.iter().all(|p| p.is_none_or(|p| p.to_ns > now)) {
            return;
        }
        self.reclaim();
        let due = self
            .pending
            .iter()
            .enumerate()
            .filter_map(|(i, p)| p.filter(|p| p.to_ns <= now).map(|p| (i, p)))
            .min_by_key(|(_, p)| p.to_ns);
        let Some((i, p)) = due else { return };
        match self.buffer.take() {
            Some(buf) => {
                self.pending[i] = None;
                // The window closes now: it holds everything up to this pass, which the counters
                // taken now include.
                let p = Pending { to_ns: now, ..p };
                self.hand_off(buf, &p, &counters());
            }
            None => {
                // The writer still has the buffer: wait while the window's start is safe in the
                // rings (with a second of slack); beyond that it cannot be kept whole.
                let oldest = self.oldest_kept();
                if oldest.is_some_and(|o| o > p.from_ns.saturating_add(1_000_000_000)) {
                    self.pending[i] = None;
                    self.lose();
                }
            }
        }
    }

    fn oldest_kept(&self) -> Option<u64> {
        let r = &self.rings;
        let full = |o: Option<u64>, len_full: bool| if len_full { o } else { None };
        [
            full(r.encoders.oldest_ns(), r.encoders.overwritten > 0),
            full(r.poses.oldest_ns(), r.poses.overwritten > 0),
            full(r.imu.oldest_ns(), r.imu.overwritten > 0),
            full(r.states.oldest_ns(), r.states.overwritten > 0),
        ]
        .into_iter()
        .flatten()
        .max()
    }

    fn reclaim(&mut self) {
        if self.buffer.is_none() {
            match self.returned.try_recv() {
                Ok(b) => self.buffer = Some(b),
                Err(TryRecvError::Empty) | Err(TryRecvError::Disconnected) => {}
            }
        }
    }

    fn hand_off(&mut self, mut w: Box<Window>, p: &Pending, counters: &[u64; STATUS_COUNTERS]) {
        let r = &self.rings;
        r.encoders.copy_window(p.from_ns, p.to_ns, &mut w.encoders);
        r.poses.copy_window(p.from_ns, p.to_ns, &mut w.poses);
        r.imu.copy_window(p.from_ns, p.to_ns, &mut w.imu);
        r.resets.copy_window(p.from_ns, p.to_ns, &mut w.resets);
        r.states.copy_window(p.from_ns, p.to_ns, &mut w.states);
        r.statuses.copy_window(p.from_ns, p.to_ns, &mut w.statuses);
        r.ros.copy_window(p.from_ns, p.to_ns, &mut w.ros);
        r.verdicts.copy_window(p.from_ns, p.to_ns, &mut w.verdicts);
        let overwrites = r.encoders.overwritten
            + r.poses.overwritten
            + r.imu.overwritten
            + r.states.overwritten
            + r.ros.overwritten;
        let kept_since = self.oldest_kept().unwrap_or(0);
        w.event = p.event;
        w.from_ns = p.from_ns;
        w.to_ns = p.to_ns;
        w.daemon_start_ns = self.daemon_start_ns;
        // Replaying the window reproduces the daemon only if it holds every input since the
        // statistics were last cleared: the daemon's start or a reset.
        let cleared = self.daemon_start_ns.max(self.last_reset_before(p.from_ns));
        w.complete_history = p.from_ns <= cleared && kept_since <= cleared;
        w.counters_at_close = *counters;
        w.ring_overwrites = overwrites;
        w.config = self.config.clone();
        self.shared.set_overwrites(overwrites);
        match self.jobs.try_send(w) {
            Ok(()) => {}
            Err(TrySendError::Full(w)) | Err(TrySendError::Disconnected(w)) => {
                self.buffer = Some(w);
                self.lose();
            }
        }
    }

    fn last_reset_before(&self, t: u64) -> u64 {
        self.rings
            .resets
            .iter()
            .filter(|e| e.value.accepted && e.at_ns <= t)
            .map(|e| e.at_ns)
            .max()
            .unwrap_or(0)
    }

    /// The recorder service's publication that goes with `status`.
    pub fn publication(&self, status: &Status) -> RecorderStatus {
        let mut s = self.shared.snapshot();
        s.stamp_ns = status.stamp_ns;
        s.status_seq = status.seq;
        s.enabled = 1;
        s.pending = self.pending.iter().flatten().count() as u32;
        s
    }

    /// At shutdown: closes every open window now (a stop is worth keeping too), waits up to
    /// `budget` for the writer to finish them, and stops it.
    pub fn finish(
        mut self,
        now: u64,
        counters: &[u64; STATUS_COUNTERS],
        budget: std::time::Duration,
    ) {
        let deadline = std::time::Instant::now() + budget;
        while let Some(i) = self.pending.iter().position(Option::is_some) {
            if let Some(p) = self.pending[i].as_mut() {
                p.to_ns = p.to_ns.min(now);
            }
            self.reclaim();
            if self.buffer.is_none() {
                match self
                    .returned
                    .recv_timeout(deadline.saturating_duration_since(std::time::Instant::now()))
                {
                    Ok(b) => self.buffer = Some(b),
                    Err(_) => {
                        for _ in self.pending.iter().flatten() {
                            self.lose();
                        }
                        break;
                    }
                }
            }
            self.poll(now, || *counters);
        }
        let Recorder {
            jobs,
            returned,
            writer,
            ..
        } = self;
        drop(jobs);
        if let Some(h) = writer {
            // The writer ends when the channel closes; wait for the file in progress.
            while !h.is_finished() && std::time::Instant::now() < deadline {
                let _ = returned.recv_timeout(std::time::Duration::from_millis(20));
            }
            if h.is_finished() {
                let _ = h.join();
            } else {
                tracing::error!("flight recorder: the writer did not finish within the stop budget; its file in progress is lost");
            }
        }
    }
}

/// The state before any was published.
fn zero_state() -> SafetyState {
    SafetyState {
        stamp_ns: 0,
        seq: 0,
        input_stamp_ns: 0,
        state: state::STALE,
        cause: 0,
        min_probability: 0.0,
    }
}
