//! # faultmon-engine — the daemon's logic without its ports: wire samples in, safety states and status out.
//!
//! Checks what the wire contract promises (wheel_count ≤ 8, reserved fields 0, known flag bits,
//! stamps not in the future), feeds the core, keeps the safety state machine, and logs each
//! transition once with its cause, isolation and numbers. What it takes in and decides leaves it
//! as one numbered stream ([`events`]), which the flight recorder, the recording's replay and the
//! lab read alike. The caller passes the time; the per-sample path allocates
//! nothing and logs nothing.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

use events::{Event, EventQueue, Numbered};
use faultmon_config::Config;
use faultmon_contract::{self as contract, cause, evidence, state, SafetyState, MAX_WIRE_WHEELS};
use faultmon_core::align::Counters;
use faultmon_core::align::EncoderSample as CoreEncoder;
use faultmon_core::align::ImuSample as CoreImu;
use faultmon_core::align::PoseSample as CorePose;
use faultmon_core::detect::heading::Attribution;
use faultmon_core::monitor::{Isolation, Monitor, Verdict};
use faultmon_core::safety::{InputKind, Judged, SafetyLimits, SafetyMachine, SafetySnapshot};

pub mod events;
pub mod figures;
mod reload;
mod status;

pub use reload::ReloadError;

/// Counts the daemon keeps on top of the core's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WireCounters {
    /// Encoder samples refused before the core (wheel_count > 8, reserved ≠ 0, future stamp).
    pub encoder_refused: u64,
    /// Pose samples refused before the core (unknown flags, reserved ≠ 0, future stamp).
    pub pose_refused: u64,
    /// IMU samples refused before the core (flags or reserved ≠ 0, future stamp).
    pub imu_refused: u64,
    /// Of those, for a stamp in the future.
    pub future_stamps: u64,
    /// Resets accepted.
    pub resets: u64,
    /// Reset requests ignored (not newer than the last that acted, too old, from the future).
    pub resets_ignored: u64,
    /// Faults of the persisted latch: writes that failed, and the file found missing or altered
    /// while a FAULT was latched (and rewritten).
    pub latch_write_failures: u64,
    /// Reloads applied.
    pub reloads: u64,
    /// Reloads refused.
    pub reloads_refused: u64,
}

/// The daemon's state.
pub struct Engine {
    cfg: Config,
    monitor: Monitor,
    safety: SafetyMachine,
    wire: WireCounters,
    logged: (u32, u32),
    seq_safety: u64,
    seq_status: u64,
    last_input_stamp: u64,
    /// The newest stamp among the inputs processed since the last safety-state publication.
    batch_newest: Option<u64>,
    /// A reset acts only when stamped after this: the newest reset that acted, or the start.
    newest_reset_stamp: u64,
    last_reset_stamp: u64,
    last_verdict: Option<Verdict>,
    fault_verdict: Option<Verdict>,
    /// The wheel named for the latched fault: the first fault verdict's, replaced once by a
    /// later one where the wheel test itself fired when the first was only a best guess behind a
    /// body-space alarm (which fires first, before the wheel test's window has the evidence).
    isolation: Option<Isolation>,
    /// The source blamed for the latched fault, as the newest fault verdict carries it (the
    /// core settles it: ambiguous until one source persists, then that source until a reset).
    attribution: Option<Attribution>,
    /// The bias's settling has been logged (once per start).
    bias_settled_logged: bool,
    rate_base: (u64, u64),
    imu_rate_base: u64,
    last_observation_ns: u64,
    /// The counters (and the daemon's refusals) when the last observation completed: what grew
    /// since says why there is no evidence.
    at_last_observation: (Counters, WireCounters),
    /// What happened since the consumer last took it: the one ordered stream out.
    events: EventQueue,
}

/// The safety machine's deadlines and latching, from the validated daemon config.
fn safety_limits(cfg: &Config) -> SafetyLimits {
    let d = &cfg.daemon;
    SafetyLimits {
        deadline_ns: [d.encoder_deadline_ns, d.pose_deadline_ns],
        imu_deadline_ns: cfg.imu.as_ref().map(|i| i.deadline_ns),
        observation_deadline_ns: d.observation_deadline_ns,
        evidence_floor: d.evidence_floor,
        stale_latches: d.stale_latches,
        reset_ack_ns: d.reset_ack_ns,
    }
}

/// What a latched FAULT leaves in the state file, so that it survives a restart.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatchRecord {
    /// The latched cause bits.
    pub cause: u32,
    /// Smallest probability of normal when it latched.
    pub min_probability: f64,
    /// The isolated wheel, −1 when none.
    pub isolated_wheel: i32,
    /// Its ε̂ (NaN when none).
    pub scale_error: f64,
    /// Observations since the last reset when it latched.
    pub observations: u64,
}

/// What one push into the core yielded, gathered as its verdicts come.
struct Pass<'a> {
    /// The newest verdict.
    fresh: Option<Verdict>,
    /// The first fault among them.
    faulted: Option<Verdict>,
    /// One of them used the gyro.
    with_gyro: bool,
    /// The interval time they cover (ns).
    covered: u64,
    events: &'a mut EventQueue,
    now: u64,
}

impl Pass<'_> {
    fn verdict(&mut self, v: &Verdict) {
        let o = &v.observation;
        self.covered = self.covered.saturating_add(o.t1_ns.saturating_sub(o.t0_ns));
        if v.fault && self.faulted.is_none() {
            self.faulted = Some(*v);
        }
        self.with_gyro |= v.heading.is_some_and(|h| h.with_gyro);
        self.fresh = Some(*v);
        self.events.push(self.now, Event::Verdict(*v));
    }
}

fn cause_names(c: u32) -> String {
    cause::names(c, "|")
}

impl Engine {
    /// A daemon state with no evidence yet (every input stale), started at `now_ns`: reset
    /// requests stamped before it never act. With `daemon.restart_interlock`, it starts in FAULT.
    pub fn new(cfg: Config, now_ns: u64) -> Engine {
        let mut safety = SafetyMachine::new(safety_limits(&cfg));
        if cfg.daemon.restart_interlock {
            safety.latch(cause::RESTART_INTERLOCK);
        }
        Engine {
            monitor: Monitor::new(&cfg),
            safety,
            cfg,
            wire: WireCounters::default(),
            logged: (u32::MAX, 0),
            seq_safety: 0,
            seq_status: 0,
            last_input_stamp: 0,
            batch_newest: None,
            newest_reset_stamp: now_ns,
            last_reset_stamp: 0,
            last_verdict: None,
            fault_verdict: None,
            isolation: None,
            attribution: None,
            bias_settled_logged: false,
            rate_base: (0, 0),
            imu_rate_base: 0,
            last_observation_ns: 0,
            at_last_observation: (Counters::default(), WireCounters::default()),
            events: EventQueue::new(),
        }
    }

    /// Hands every event since the last call to `f`, oldest first: the inputs, the verdicts they
    /// completed, the attribution's changes and the states handed out, in the order they
    /// happened. Take them after every input, or the queue fills ([`Engine::events_missed`]).
    pub fn take_events(&mut self, f: impl FnMut(&Numbered)) {
        self.events.take(f);
    }

    /// Events dropped because they were not taken in time.
    pub fn events_missed(&self) -> u64 {
        self.events.missed
    }

    /// A FAULT persisted before the restart (`Some(cause bits)`), or a state file that could not
    /// be read (`None`): latched as FAULT with `latched-before-restart` until a reset.
    pub fn restore_latch(&mut self, persisted_cause: Option<u32>) {
        let keep = cause::FAULT_X | cause::FAULT_Y | cause::FAULT_THETA | cause::FAULT_WHEEL;
        let bits = persisted_cause.map_or(0, |c| c & keep);
        self.safety.latch(bits | cause::LATCHED_BEFORE_RESTART);
    }

    /// The cause bits of the latch to persist (0: none; the restart interlock alone is not
    /// persisted: it latches at every start anyway). Cheap: the loop asks on every pass.
    pub fn persisted_cause(&self) -> u32 {
        self.safety.fault_cause() & !cause::RESTART_INTERLOCK
    }

    /// The latched FAULT to persist, with its numbers, if any.
    pub fn latch_record(&self) -> Option<LatchRecord> {
        let c = self.persisted_cause();
        if c == 0 {
            return None;
        }
        let v = self.fault_verdict;
        let iso = self.isolation;
        Some(LatchRecord {
            cause: c,
            min_probability: v.map_or(f64::NAN, |v| v.min_probability),
            isolated_wheel: iso.map_or(-1, |i| i.wheel as i32),
            scale_error: iso.map_or(f64::NAN, |i| i.scale_error),
            observations: v.map_or(0, |v| v.paper[0].n),
        })
    }

    /// The persisted latch's faults so far (failed writes, and files found missing or altered
    /// while latched), as the persistence thread counts them.
    pub fn set_latch_faults(&mut self, n: u64) {
        self.wire.latch_write_failures = n;
    }

    /// The wheel named for the latched fault, −1 when none, and its ε̂ (NaN when none).
    pub fn isolation_now(&self) -> (i32, f64) {
        self.isolation
            .map_or((-1, f64::NAN), |i| (i.wheel as i32, i.scale_error))
    }

    /// The config in force.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// The core (for its counters).
    pub fn monitor(&self) -> &Monitor {
        &self.monitor
    }

    fn future(&mut self, stamp: u64, now: u64) -> bool {
        let f = stamp > now.saturating_add(self.cfg.daemon.max_future_ns);
        self.wire.future_stamps += u64::from(f);
        f
    }

    fn take_verdict(&mut self, v: &Verdict, now: u64) {
        self.safety.on_verdict(v);
        if !self.bias_settled_logged {
            if let Some((after, h)) = self
                .monitor
                .heading()
                .and_then(|h| h.bias_settled_after_s().map(|a| (a, h)))
            {
                self.bias_settled_logged = true;
                tracing::info!(
                    "gyro bias settled {after:.1} s after the first gyro interval: {:+.5} ± {:.5} rad/s (until now an attribution it could change was \"gyro bias not settled\")",
                    h.bias(),
                    h.bias_std()
                );
            }
        }
        if let Some(a) = v.attribution.filter(|_| v.fault) {
            // One rule, the core's (`HeadingTest::settle`): its first reading until one source
            // persists, then that source until a reset. The newest fault verdict carries it, as
            // the lab's reports read it; the engine only reports each change.
            if self.attribution != Some(a) {
                self.events.push(
                    now,
                    Event::Attribution {
                        now: a,
                        before: self.attribution,
                    },
                );
                if let Some(first) = self.attribution {
                    tracing::warn!(
                        "attribution settled: {} (the first was {})",
                        a.describe(),
                        first.describe()
                    );
                }
                self.attribution = Some(a);
                self.safety.set_attribution(a.bit());
            }
        }
        if v.fault && self.fault_verdict.is_none() {
            self.fault_verdict = Some(*v);
        }
        if v.fault {
            match (self.isolation, v.isolation) {
                (None, Some(i)) => self.isolation = Some(i),
                (Some(cur), Some(i)) if i.confident && !cur.confident => {
                    let names = self.cfg.kinematics.names();
                    let name = |w: usize| names.get(w).map_or("?", String::as_str);
                    tracing::warn!(
                        "isolation confirmed by the wheel test: wheel {} (#{}) ε̂ {:+.3} [{:+.3}, {:+.3}] (the first guess was {})",
                        name(i.wheel),
                        i.wheel,
                        i.scale_error,
                        i.ci_low,
                        i.ci_high,
                        name(cur.wheel)
                    );
                    self.isolation = Some(i);
                }
                _ => {}
            }
        }
        self.last_verdict = Some(*v);
    }

    /// Runs one push of `input` into the core at `now`, taking the verdicts it yields: the first
    /// fault among them (so that none is missed when a catch-up completes several intervals) and
    /// the newest. Any verdict is evidence: an observation completed. The stream shows the
    /// verdicts the arrival clock completed, then the input, then the verdicts it completed.
    fn feed(
        &mut self,
        now: u64,
        input: Event,
        push: impl FnOnce(&mut Monitor, &mut dyn FnMut(&Verdict)) -> bool,
    ) -> bool {
        let mut pass = Pass {
            fresh: None,
            faulted: None,
            with_gyro: false,
            covered: 0,
            events: &mut self.events,
            now,
        };
        // The arrival clock first: observations that waited for the gyro beyond
        // `imu.max_wait_ms` of it go on without (the only use of arrival time in the verdicts).
        self.monitor.advance_to(now, &mut |v| pass.verdict(v));
        pass.events.push(now, input);
        let ok = push(&mut self.monitor, &mut |v| pass.verdict(v));
        let Pass {
            fresh,
            faulted,
            with_gyro,
            covered,
            ..
        } = pass;
        if with_gyro {
            self.safety.on_gyro_evidence(now);
        }
        if fresh.is_some() {
            self.safety.on_observation(now, covered);
            self.last_observation_ns = now;
            self.at_last_observation = (*self.monitor.counters(), self.wire);
        }
        for v in [faulted, fresh].into_iter().flatten() {
            self.take_verdict(&v, now);
        }
        ok
    }

    /// An encoder sample arrived at `now`.
    pub fn on_encoder(&mut self, s: &contract::EncoderSample, now: u64) {
        let n = s.wheel_count as usize;
        let valid = if n > MAX_WIRE_WHEELS || s._reserved != 0 || self.future(s.stamp_ns, now) {
            self.wire.encoder_refused += 1;
            self.monitor.refuse_encoder(s.seq);
            self.events.push(now, Event::Encoder(*s));
            false
        } else {
            let core = CoreEncoder {
                stamp_ns: s.stamp_ns,
                seq: s.seq,
                position_rad: &s.position_rad[..n],
            };
            self.feed(now, Event::Encoder(*s), |m, mut sink| {
                m.push_encoder(&core, &mut sink).is_ok()
            })
        };
        self.safety
            .on_sample(InputKind::Encoder, judged(valid), now);
        self.processed(s.stamp_ns, now);
    }

    /// A pose sample arrived at `now`.
    pub fn on_pose(&mut self, p: &contract::PoseSample, now: u64) {
        let valid = if p.flags & !contract::POSE_FLAG_DISCONTINUITY != 0
            || p._reserved != 0
            || self.future(p.stamp_ns, now)
        {
            self.wire.pose_refused += 1;
            self.monitor.refuse_pose(p.seq);
            self.events.push(now, Event::Pose(*p));
            false
        } else {
            let core = CorePose {
                stamp_ns: p.stamp_ns,
                seq: p.seq,
                x_m: p.x_m,
                y_m: p.y_m,
                theta_rad: p.theta_rad,
                discontinuity: p.flags & contract::POSE_FLAG_DISCONTINUITY != 0,
            };
            self.feed(now, Event::Pose(*p), |m, mut sink| {
                m.push_pose(&core, &mut sink).is_ok()
            })
        };
        self.safety.on_sample(InputKind::Pose, judged(valid), now);
        self.processed(p.stamp_ns, now);
    }

    /// An IMU sample arrived at `now` (only when `[imu]` is configured: the daemon subscribes to
    /// nothing else).
    pub fn on_imu(&mut self, s: &contract::ImuSample, now: u64) {
        let valid = if s.flags != 0 || s._reserved != 0 || self.future(s.stamp_ns, now) {
            self.wire.imu_refused += 1;
            self.monitor.refuse_imu(s.seq);
            self.events.push(now, Event::Imu(*s));
            false
        } else {
            let core = CoreImu {
                stamp_ns: s.stamp_ns,
                seq: s.seq,
                angular_velocity_rad_s: s.angular_velocity_rad_s,
                linear_acceleration_m_s2: s.linear_acceleration_m_s2,
            };
            self.feed(now, Event::Imu(*s), |m, mut sink| {
                m.push_imu(&core, &mut sink).is_ok()
            })
        };
        self.safety.on_sample(InputKind::Imu, judged(valid), now);
        self.processed(s.stamp_ns, now);
    }

    /// A reset request arrived; returns whether it acted. It acts only when stamped after
    /// every reset that acted before (and after the daemon started), not after its arrival, and
    /// not older than `reset_max_age_ms`: a replayed or pre-dated request never acts again.
    ///
    /// Its arrival lies between `earliest_arrival` (when the loop last read the reset queue)
    /// and `now`; a request stamped after `earliest_arrival + max_future_ms` may have been
    /// stamped after it arrived, and is ignored. A loop that reads the queue promptly (every
    /// heartbeat) loses nothing by it; one that was blocked no longer lets a request stamped
    /// ahead of the daemon's clock act once the clock has caught up (the client's repeat of
    /// the request, arriving after its stamp, acts).
    /// `origin` names the sender for the event stream (0: unknown).
    pub fn on_reset(
        &mut self,
        r: &contract::ResetRequest,
        origin: u128,
        now: u64,
        earliest_arrival: u64,
    ) -> bool {
        let accepted = self.judge_reset(r, now, earliest_arrival);
        self.events.push(
            now,
            Event::Reset {
                request: *r,
                origin,
                accepted: accepted.is_some(),
                isolation: accepted.unwrap_or_else(|| self.isolation_now()),
            },
        );
        accepted.is_some()
    }

    /// [`Engine::on_reset`]'s decision, and when it acts, the isolation it released.
    fn judge_reset(
        &mut self,
        r: &contract::ResetRequest,
        now: u64,
        earliest_arrival: u64,
    ) -> Option<(i32, f64)> {
        let d = &self.cfg.daemon;
        let why = if r.stamp_ns > now {
            Some("stamped after the daemon's clock")
        } else if r.stamp_ns > earliest_arrival.saturating_add(d.max_future_ns) {
            Some("stamped after it can have arrived: the daemon was not reading requests for a while; a repeat acts")
        } else if now - r.stamp_ns > d.reset_max_age_ns {
            Some("older than daemon.reset_max_age_ms")
        } else if r.stamp_ns <= self.newest_reset_stamp {
            Some("not newer than the last reset that acted (or the daemon's start)")
        } else {
            None
        };
        if let Some(why) = why {
            self.wire.resets_ignored += 1;
            // A flood of requests must not become a flood of log lines: the 1st, 2nd, 4th, 8th…
            // (the status counter has them all).
            if self.wire.resets_ignored.is_power_of_two() {
                tracing::warn!(
                    stamp_ns = r.stamp_ns,
                    seq = r.seq,
                    ignored_so_far = self.wire.resets_ignored,
                    "reset request ignored ({why})"
                );
            }
            return None;
        }
        let released_isolation = self.isolation_now();
        self.newest_reset_stamp = r.stamp_ns;
        self.last_reset_stamp = r.stamp_ns;
        self.wire.resets += 1;
        let before = self.safety.evaluate(now);
        self.monitor.reset();
        self.safety.reset(now);
        self.fault_verdict = None;
        self.isolation = None;
        self.attribution = None;
        // A reset that releases a FAULT is always logged (an operator's decision); the others
        // are throttled like ignored ones: a flood of valid
        // requests must not flood the journal, whose rate limit would then drop transitions.
        let released = before.state == state::FAULT;
        if released || self.wire.resets.is_power_of_two() {
            tracing::info!(
                was = state::name(before.state),
                cause = %cause_names(before.cause),
                seq = r.seq,
                accepted_so_far = self.wire.resets,
                "reset accepted: statistics cleared, fault latch released"
            );
        }
        Some(released_isolation)
    }

    /// Evaluates the state at `now` and logs a transition, once.
    pub fn snapshot(&mut self, now: u64) -> SafetySnapshot {
        let snap = self.safety.evaluate(now);
        let essence = snap.essence();
        if essence != self.logged {
            self.log_transition(self.logged, snap, now);
            self.logged = essence;
        }
        snap
    }

    fn log_transition(&self, from: (u32, u32), to: SafetySnapshot, now: u64) {
        let from_name = if from.0 == u32::MAX {
            "START"
        } else {
            state::name(from.0)
        };
        let c = self.monitor.counters();
        match to.state {
            state::FAULT if from.0 != state::FAULT => {
                let v = self.fault_verdict.or(self.last_verdict);
                let iso = self.isolation.or(v.and_then(|v| v.isolation)).map(|i| {
                    let names = self.cfg.kinematics.names();
                    let name = names.get(i.wheel).map_or("?", |s| s.as_str());
                    format!(
                        "wheel {name} (#{}) ε̂ {:+.3} [{:+.3}, {:+.3}]{}{}",
                        i.wheel,
                        i.scale_error,
                        i.ci_low,
                        i.ci_high,
                        if i.confident { "" } else { " (best guess)" },
                        if i.wheels_beyond_margin.count_ones() > 1 { "; several wheels beyond margin: the body did not move as the wheels say (collision, stuck, lost localization?)" } else { "" }
                    )
                });
                let (p, mean, n) = v.map_or(([1.0; 3], [0.0; 3], 0), |v| {
                    (v.paper.map(|d| d.p), v.paper.map(|d| d.mean), v.paper[0].n)
                });
                let cusum = v.map_or([0.0; 3], |v| v.cusum.map(|d| d.upper.max(d.lower)));
                let source = match self.attribution {
                    Some(a) => a.describe(),
                    None if self.cfg.imu.is_some() => "not attributed (no fault verdict)",
                    None => "not attributed (no [imu]: two sources cannot say which)",
                };
                let pair_score = v.and_then(|v| v.heading).map(|h| h.score);
                tracing::error!(
                    from = from_name,
                    cause = %cause_names(to.cause),
                    source,
                    pair_score = ?pair_score,
                    isolation = iso.as_deref().unwrap_or("none"),
                    min_probability = v.map_or(1.0, |v| v.min_probability),
                    n,
                    mean = ?mean,
                    p_paper = ?p,
                    cusum = ?cusum,
                    "FAULT: the motion sources disagree; motion must stop until reset"
                );
            }
            state::STALE if to.cause & cause::NO_EVIDENCE != 0 => tracing::warn!(
                from = from_name,
                cause = %cause_names(to.cause),
                reason = evidence::name(self.no_evidence_reason(to.cause, now)),
                evidence_ms = self.safety.evidence(now).0 / 1_000_000,
                floor_ms = self.safety.evidence(now).1 / 1_000_000,
                encoder_accepted = c.encoder_accepted,
                pose_accepted = c.pose_accepted,
                observations = c.observations,
                "STALE: samples arrive but the observations of the last daemon.observation_deadline_ms do not cover daemon.evidence_floor of it; motion must stop"
            ),
            state::STALE => tracing::warn!(
                from = from_name,
                cause = %cause_names(to.cause),
                encoder_accepted = c.encoder_accepted,
                pose_accepted = c.pose_accepted,
                imu_accepted = self.monitor.gyro_counters().map_or(0, |g| g.accepted),
                rejected = c.rejected_total() + self.wire.encoder_refused + self.wire.pose_refused,
                "STALE: an input is missing or invalid beyond its deadline; motion must stop"
            ),
            state::OK if to.cause & cause::WARNING != 0 => tracing::warn!(
                from = from_name,
                min_probability = self.last_verdict.map_or(1.0, |v| v.min_probability),
                "OK with a warning: an active detector is past detectors.warn_fraction of its threshold; motion still allowed, a motor controller may slow down"
            ),
            state::OK if from.0 == state::OK => {
                tracing::info!("OK: the warning cleared")
            }
            state::OK => tracing::info!(from = from_name, "OK: motion allowed"),
            _ => {
                tracing::warn!(from = from_name, state = state::name(to.state), cause = %cause_names(to.cause), "state changed")
            }
        }
    }

    /// Whether the state at `now` differs from the last one logged (a publication is due at once).
    pub fn changed(&mut self, now: u64) -> bool {
        self.safety.evaluate(now).essence() != self.logged
    }

    /// An input stamped `stamp` was processed at `now`: the next publication covers it. A stamp
    /// refused as being in the future names nothing.
    fn processed(&mut self, stamp: u64, now: u64) {
        if stamp <= now.saturating_add(self.cfg.daemon.max_future_ns) {
            self.batch_newest = Some(self.batch_newest.map_or(stamp, |t| t.max(stamp)));
        }
    }

    /// The next safety-state publication at `now`. Its `input_stamp_ns` is the newest stamp among
    /// the inputs processed since the previous one (unchanged on a heartbeat).
    pub fn safety_state(&mut self, now: u64) -> SafetyState {
        let s = self.next_state(now);
        self.hand_out(s, now)
    }

    /// The last publication before exit: STALE with the shutdown bit (a fault stays FAULT), so a
    /// consumer stops at once instead of waiting for its timeout.
    pub fn shutdown_state(&mut self, now: u64) -> SafetyState {
        let mut s = self.next_state(now);
        if s.state == state::OK {
            s.state = state::STALE;
        }
        s.cause |= cause::SHUTDOWN;
        self.hand_out(s, now)
    }

    fn next_state(&mut self, now: u64) -> SafetyState {
        if let Some(t) = self.batch_newest.take() {
            self.last_input_stamp = t;
        }
        let snap = self.snapshot(now);
        self.seq_safety += 1;
        SafetyState {
            stamp_ns: now,
            seq: self.seq_safety,
            input_stamp_ns: self.last_input_stamp,
            state: snap.state,
            cause: snap.cause,
            min_probability: self.safety.min_probability(),
        }
    }

    /// A state leaves the engine through the stream, as every consumer sees it.
    fn hand_out(&mut self, state: SafetyState, now: u64) -> SafetyState {
        let isolation = self.isolation_now();
        self.events.push(now, Event::State { state, isolation });
        state
    }

    /// True when an input is stale now (the caller then looks for dead peers to clean up).
    pub fn any_stale(&mut self, now: u64) -> bool {
        self.safety.evaluate(now).cause
            & (cause::ENCODERS_STALE | cause::POSE_STALE | cause::IMU_STALE)
            != 0
    }

    /// Counts a reload refused for being invalid.
    pub fn reload_invalid(&mut self) {
        self.wire.reloads_refused += 1;
    }
}

/// The safety machine's word for the core's answer.
fn judged(accepted: bool) -> Judged {
    if accepted {
        Judged::Accepted
    } else {
        Judged::Rejected
    }
}
