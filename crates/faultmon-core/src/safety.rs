//! The safety state machine: OK, FAULT (latched), STALE — pure, every time passed in.
//!
//! The invariant every path keeps: the state is OK only when every configured input had a valid
//! sample and an observation completed within their deadlines, the observations of the last
//! deadline cover the evidence floor, and no fault is latched; FAULT latches until a reset (stale
//! inputs add their bits to its cause); no news is STALE. The warning bit appears only with OK,
//! the attribution bits only with FAULT. Why each part is there, and the threats it answers:
//! `docs/safety.md`.

use crate::monitor::Verdict;
use faultmon_contract::{cause, state};

/// The inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InputKind {
    /// Wheel encoders.
    Encoder,
    /// Localization.
    Pose,
    /// The IMU (only when configured: [`SafetyLimits::imu_deadline_ns`]).
    Imu,
}

/// What the core made of one input sample: only accepted samples count as valid evidence that
/// the input is alive (a stream of rejected ones goes STALE at its deadline).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Judged {
    /// The sample was valid and taken into the alignment.
    Accepted,
    /// The sample was refused (malformed, duplicate, out of order, …).
    Rejected,
}

impl InputKind {
    fn index(self) -> usize {
        match self {
            InputKind::Encoder => 0,
            InputKind::Pose => 1,
            InputKind::Imu => 2,
        }
    }
}

/// The state and its cause bits at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SafetySnapshot {
    /// [`state`] value.
    pub state: u32,
    /// [`cause`] bits.
    pub cause: u32,
}

impl SafetySnapshot {
    /// The cause without the bits that come and go by themselves (the reset acknowledgement),
    /// for deciding what counts as a transition.
    pub fn essence(&self) -> (u32, u32) {
        (self.state, self.cause & !cause::RESET_ACK)
    }
}

/// Deadlines and latching, from the daemon config.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SafetyLimits {
    /// Per input: staleness deadline (ns).
    pub deadline_ns: [u64; 2],
    /// The IMU's deadline (ns) when one is configured; `None`: there is no IMU, and it is never
    /// stale.
    pub imu_deadline_ns: Option<u64>,
    /// Longest time without a completed observation while the inputs flow (ns).
    pub observation_deadline_ns: u64,
    /// The evidence floor: the observed intervals completed within the last
    /// `observation_deadline_ns` must cover at least this fraction of it (0 < f ≤ 0.9).
    pub evidence_floor: f64,
    /// STALE latches until reset.
    pub stale_latches: bool,
    /// How long the reset acknowledgement bit stays set (ns).
    pub reset_ack_ns: u64,
}

/// The machine.
#[derive(Clone, Debug)]
pub struct SafetyMachine {
    limits: SafetyLimits,
    fault_cause: u32,
    latched_stale: u32,
    last_valid: [Option<u64>; 3],
    last_any: [Option<u64>; 3],
    last_observation: Option<u64>,
    /// The interval time the recent observations covered, by when they completed.
    coverage: Coverage,
    /// The last observation the gyro covered (with an IMU configured).
    last_gyro_evidence: Option<u64>,
    ack_until: Option<u64>,
    min_probability: f64,
    attribution: u32,
    warning: bool,
}

const STALE_BIT: [u32; 3] = [cause::ENCODERS_STALE, cause::POSE_STALE, cause::IMU_STALE];

/// Buckets of the evidence window: fixed-size, so that accounting for an observation is O(1)
/// and allocates nothing.
const COVERAGE_BUCKETS: u64 = 20;

/// How much interval time the observations of the last deadline covered.
///
/// The deadline is cut into [`COVERAGE_BUCKETS`] buckets of the daemon's clock; each holds the
/// interval time of the observations that completed in it. The sum counts only whole buckets
/// inside the deadline plus the current one, so it never credits evidence older than the
/// deadline: it errs towards too little evidence (at most one bucket, 5 % of the deadline),
/// never towards too much.
#[derive(Clone, Debug)]
struct Coverage {
    width_ns: u64,
    /// (bucket index, covered ns), at `index % COVERAGE_BUCKETS`.
    buckets: [(u64, u64); COVERAGE_BUCKETS as usize],
}

impl Coverage {
    fn new(deadline_ns: u64) -> Coverage {
        Coverage {
            width_ns: (deadline_ns / COVERAGE_BUCKETS).max(1),
            // Index u64::MAX: no bucket holds anything yet.
            buckets: [(u64::MAX, 0); COVERAGE_BUCKETS as usize],
        }
    }

    fn add(&mut self, now_ns: u64, covered_ns: u64) {
        let idx = now_ns / self.width_ns;
        let slot = &mut self.buckets[(idx % COVERAGE_BUCKETS) as usize];
        if slot.0 != idx {
            *slot = (idx, 0);
        }
        slot.1 = slot.1.saturating_add(covered_ns);
    }

    /// The interval time covered by the observations of the last deadline (at `now`).
    fn covered(&self, now_ns: u64) -> u64 {
        let idx = now_ns / self.width_ns;
        let oldest = idx.saturating_sub(COVERAGE_BUCKETS - 1);
        self.buckets
            .iter()
            .filter(|(i, _)| *i != u64::MAX && *i >= oldest && *i <= idx)
            .fold(0u64, |a, (_, c)| a.saturating_add(*c))
    }
}

impl SafetyMachine {
    /// A machine with no evidence: every input stale.
    pub fn new(limits: SafetyLimits) -> SafetyMachine {
        SafetyMachine {
            limits,
            fault_cause: 0,
            latched_stale: 0,
            last_valid: [None; 3],
            last_any: [None; 3],
            last_observation: None,
            coverage: Coverage::new(limits.observation_deadline_ns),
            last_gyro_evidence: None,
            ack_until: None,
            min_probability: 1.0,
            attribution: 0,
            warning: false,
        }
    }

    /// New deadlines (a config reload); the state is kept.
    pub fn set_limits(&mut self, limits: SafetyLimits) {
        if limits.observation_deadline_ns != self.limits.observation_deadline_ns {
            // Evidence counted in buckets of the old width starts again (never OK on its
            // account: the new window fills from now).
            self.coverage = Coverage::new(limits.observation_deadline_ns);
        }
        self.limits = limits;
    }

    /// A sample of `input` arrived at `now`, and the core judged it so.
    pub fn on_sample(&mut self, input: InputKind, judged: Judged, now_ns: u64) {
        let i = input.index();
        self.last_any[i] = Some(now_ns);
        if judged == Judged::Accepted {
            self.last_valid[i] = Some(now_ns);
        }
    }

    /// An observation of an interval of `covered_ns` (its length on the inputs' clock)
    /// completed at `now`: evidence, whatever its verdict, worth its length. No observation is
    /// worth more than the deadline.
    pub fn on_observation(&mut self, now_ns: u64, covered_ns: u64) {
        self.last_observation = Some(now_ns);
        self.coverage
            .add(now_ns, covered_ns.min(self.limits.observation_deadline_ns));
    }

    /// The interval time the observations of the last `observation_deadline` covered, and the
    /// floor it must reach (ns).
    pub fn evidence(&self, now_ns: u64) -> (u64, u64) {
        (self.coverage.covered(now_ns), self.floor_ns())
    }

    fn floor_ns(&self) -> u64 {
        (self.limits.observation_deadline_ns as f64 * self.limits.evidence_floor) as u64
    }

    /// Observations complete, but too few and too short to be evidence: the intervals of the
    /// last deadline cover less than the floor.
    pub fn evidence_thin(&self, now_ns: u64) -> bool {
        self.coverage.covered(now_ns) < self.floor_ns()
    }

    /// An observation the gyro covered completed at `now`. With an IMU configured, observations
    /// that keep coming without it for `observation_deadline` make the IMU stale (with
    /// `invalid-input`): its samples arrive but none of them is evidence (another clock, a lag
    /// beyond `imu.max_wait_ms`, gaps) — a configured source must not be silently unused.
    pub fn on_gyro_evidence(&mut self, now_ns: u64) {
        self.last_gyro_evidence = Some(now_ns);
    }

    /// Latches a FAULT with `bits` without a verdict: a fault persisted before a restart, or the
    /// restart interlock. Only a reset clears it.
    pub fn latch(&mut self, bits: u32) {
        self.fault_cause |= bits;
    }

    /// The cause bits of the latched fault (0: none).
    pub fn fault_cause(&self) -> u32 {
        self.fault_cause
    }

    /// A verdict from the core: a fault latches its cause.
    pub fn on_verdict(&mut self, v: &Verdict) {
        self.min_probability = v.min_probability;
        self.warning = v.warning;
        if v.fault {
            // The verdict's cause bits are the safety state's own (x, y, θ, wheel, heading).
            self.fault_cause |= v.cause;
        }
    }

    /// The attribution of the latched fault (`cause::SOURCE_*` bits), replacing the previous
    /// one; shown only while a fault is latched, cleared by a reset.
    pub fn set_attribution(&mut self, bits: u32) {
        self.attribution = bits & cause::SOURCES;
    }

    /// The smallest probability of normal at the last evaluation (1.0 before any evidence).
    pub fn min_probability(&self) -> f64 {
        self.min_probability
    }

    /// Clears the latched fault (and latched staleness); the caller resets the core's statistics.
    pub fn reset(&mut self, now_ns: u64) {
        self.fault_cause = 0;
        self.latched_stale = 0;
        self.min_probability = 1.0;
        self.attribution = 0;
        self.warning = false;
        self.ack_until = Some(now_ns.saturating_add(self.limits.reset_ack_ns));
    }

    fn stale_bits(&mut self, now_ns: u64) -> u32 {
        let fresh =
            |t: Option<u64>, deadline: u64| t.is_some_and(|t| now_ns.saturating_sub(t) <= deadline);
        let mut bits = 0;
        let deadlines = [
            Some(self.limits.deadline_ns[0]),
            Some(self.limits.deadline_ns[1]),
            self.limits.imu_deadline_ns,
        ];
        for i in 0..3 {
            let Some(deadline) = deadlines[i] else {
                continue;
            };
            if !fresh(self.last_valid[i], deadline) {
                bits |= STALE_BIT[i];
                if fresh(self.last_any[i], deadline) {
                    bits |= cause::INVALID_INPUT;
                }
                // Only an input that was once valid latches: a daemon starting up is stale
                // until its inputs arrive, without needing a reset.
                if self.limits.stale_latches && self.last_valid[i].is_some() {
                    self.latched_stale |= STALE_BIT[i];
                }
            }
        }
        // The IMU's samples flow and observations complete, but none with the gyro.
        let obs_deadline = self.limits.observation_deadline_ns;
        if self.limits.imu_deadline_ns.is_some()
            && bits & cause::IMU_STALE == 0
            && fresh(self.last_observation, obs_deadline)
            && !fresh(self.last_gyro_evidence, obs_deadline)
        {
            bits |= cause::IMU_STALE | cause::INVALID_INPUT;
            if self.limits.stale_latches && self.last_gyro_evidence.is_some() {
                self.latched_stale |= cause::IMU_STALE;
            }
        }
        // Inputs flowing but no evidence coming of them: no observation within the deadline,
        // or observations of intervals too short, and too rare, to say anything.
        if bits == 0
            && (!fresh(self.last_observation, self.limits.observation_deadline_ns)
                || self.evidence_thin(now_ns))
        {
            bits |= cause::NO_EVIDENCE;
            if self.limits.stale_latches && self.last_observation.is_some() {
                self.latched_stale |= cause::NO_EVIDENCE;
            }
        }
        bits | self.latched_stale
    }

    /// The state at `now`.
    pub fn evaluate(&mut self, now_ns: u64) -> SafetySnapshot {
        let stale = self.stale_bits(now_ns);
        let ack = match self.ack_until {
            Some(t) if now_ns <= t => cause::RESET_ACK,
            _ => 0,
        };
        let state = if self.fault_cause != 0 {
            state::FAULT
        } else if stale != 0 {
            state::STALE
        } else {
            state::OK
        };
        let extra = match state {
            state::FAULT => self.attribution,
            // Advisory only while motion is allowed.
            state::OK if self.warning => cause::WARNING,
            _ => 0,
        };
        SafetySnapshot {
            state,
            cause: self.fault_cause | stale | ack | extra,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    /// An observation that covers the whole evidence window by itself.
    const FULL: u64 = 1000 * MS;

    fn machine(latch: bool) -> SafetyMachine {
        SafetyMachine::new(SafetyLimits {
            deadline_ns: [100 * MS, 500 * MS],
            imu_deadline_ns: None,
            observation_deadline_ns: 1000 * MS,
            evidence_floor: 0.5,
            stale_latches: latch,
            reset_ack_ns: 500 * MS,
        })
    }

    fn fault_verdict() -> Verdict {
        let params = crate::params::MonitorParams {
            kinematics: crate::testing::differential(),
            alignment: crate::testing::alignment(),
            detectors: crate::testing::detectors(),
            heading: None,
        };
        let mut m = crate::monitor::Monitor::new(&params);
        let o = crate::align::Observation {
            t0_ns: 0,
            t1_ns: 100 * MS,
            encoder: crate::se2::Se2::new(1.0, 0.0, 0.0),
            localization: crate::se2::Se2::IDENTITY,
            residual: [1.0, 0.0, 0.0],
            wheel_count: 2,
            wheel_travel_m: [0.0; 8],
            wheel_implied_m: [0.0; 8],
        };
        let v = m.evaluate(&o);
        assert!(v.fault);
        v
    }

    #[test]
    fn starts_stale_goes_ok_then_stale_on_silence() {
        let mut s = machine(false);
        assert_eq!(s.evaluate(0).state, state::STALE);
        assert_eq!(
            s.evaluate(0).cause,
            cause::ENCODERS_STALE | cause::POSE_STALE
        );
        s.on_sample(InputKind::Encoder, Judged::Accepted, 10 * MS);
        s.on_sample(InputKind::Pose, Judged::Accepted, 10 * MS);
        s.on_observation(10 * MS, FULL);
        assert_eq!(
            s.evaluate(20 * MS),
            SafetySnapshot {
                state: state::OK,
                cause: 0
            }
        );
        // Encoders silent past 100 ms.
        assert_eq!(s.evaluate(111 * MS).cause, cause::ENCODERS_STALE);
        // Encoders sending only invalid samples: stale with the invalid bit.
        s.on_sample(InputKind::Encoder, Judged::Rejected, 120 * MS);
        assert_eq!(
            s.evaluate(130 * MS).cause,
            cause::ENCODERS_STALE | cause::INVALID_INPUT
        );
        s.on_sample(InputKind::Encoder, Judged::Accepted, 140 * MS);
        assert_eq!(s.evaluate(150 * MS).state, state::OK);
    }

    #[test]
    fn fault_latches_through_staleness_until_reset() {
        let mut s = machine(false);
        s.on_sample(InputKind::Encoder, Judged::Accepted, 0);
        s.on_sample(InputKind::Pose, Judged::Accepted, 0);
        s.on_observation(0, FULL);
        s.on_verdict(&fault_verdict());
        let snap = s.evaluate(10 * MS);
        assert_eq!((snap.state, snap.cause), (state::FAULT, cause::FAULT_X));
        // Still FAULT when the pose goes stale, with the stale bit added.
        let snap = s.evaluate(600 * MS);
        assert_eq!(snap.state, state::FAULT);
        assert!(snap.cause & cause::POSE_STALE != 0 && snap.cause & cause::FAULT_X != 0);
        s.on_sample(InputKind::Encoder, Judged::Accepted, 700 * MS);
        s.on_sample(InputKind::Pose, Judged::Accepted, 700 * MS);
        s.on_observation(700 * MS, FULL);
        assert_eq!(s.evaluate(710 * MS).state, state::FAULT);
        s.reset(720 * MS);
        assert_eq!(
            s.evaluate(730 * MS),
            SafetySnapshot {
                state: state::OK,
                cause: cause::RESET_ACK
            }
        );
        assert_eq!(
            s.evaluate(790 * MS).cause & cause::RESET_ACK,
            cause::RESET_ACK
        );
        s.on_sample(InputKind::Encoder, Judged::Accepted, 1200 * MS);
        s.on_sample(InputKind::Pose, Judged::Accepted, 1200 * MS);
        s.on_observation(1200 * MS, FULL);
        assert_eq!(s.evaluate(1230 * MS).cause, 0);
    }

    #[test]
    fn stale_can_latch() {
        let mut s = machine(true);
        s.on_sample(InputKind::Encoder, Judged::Accepted, 0);
        s.on_sample(InputKind::Pose, Judged::Accepted, 0);
        s.on_observation(0, FULL);
        assert_eq!(s.evaluate(50 * MS).state, state::OK);
        assert_eq!(s.evaluate(150 * MS).state, state::STALE);
        s.on_sample(InputKind::Encoder, Judged::Accepted, 160 * MS);
        assert_eq!(s.evaluate(170 * MS).state, state::STALE, "latched");
        s.reset(180 * MS);
        assert_eq!(s.evaluate(190 * MS).state, state::OK);
    }

    #[test]
    fn valid_samples_without_observations_are_no_evidence() {
        let mut s = machine(false);
        for k in 0..30u64 {
            s.on_sample(InputKind::Encoder, Judged::Accepted, k * 50 * MS);
            s.on_sample(InputKind::Pose, Judged::Accepted, k * 50 * MS);
            let snap = s.evaluate(k * 50 * MS);
            assert_eq!(
                (snap.state, snap.cause),
                (state::STALE, cause::NO_EVIDENCE),
                "never OK before the first observation"
            );
        }
        s.on_observation(1500 * MS, FULL);
        assert_eq!(s.evaluate(1500 * MS).state, state::OK);
        for k in 31..60u64 {
            s.on_sample(InputKind::Encoder, Judged::Accepted, k * 50 * MS);
            s.on_sample(InputKind::Pose, Judged::Accepted, k * 50 * MS);
        }
        // Within the deadline (less the one bucket the evidence window may drop early).
        assert_eq!(
            s.evaluate(2450 * MS).state,
            state::OK,
            "within the deadline"
        );
        let snap = s.evaluate(2501 * MS);
        assert_eq!((snap.state, snap.cause), (state::STALE, cause::NO_EVIDENCE));
    }

    #[test]
    fn a_restored_latch_holds_until_reset() {
        let mut s = machine(false);
        s.latch(cause::LATCHED_BEFORE_RESTART | cause::FAULT_X);
        s.on_sample(InputKind::Encoder, Judged::Accepted, 0);
        s.on_sample(InputKind::Pose, Judged::Accepted, 0);
        s.on_observation(0, FULL);
        assert_eq!(s.evaluate(10 * MS).state, state::FAULT);
        s.reset(20 * MS);
        assert_eq!(s.evaluate(30 * MS).state, state::OK);
    }

    #[test]
    fn a_configured_imu_is_an_input_like_the_others() {
        let mut s = SafetyMachine::new(SafetyLimits {
            imu_deadline_ns: Some(100 * MS),
            ..machine(false).limits
        });
        for input in [InputKind::Encoder, InputKind::Pose] {
            s.on_sample(input, Judged::Accepted, 10 * MS);
        }
        s.on_observation(10 * MS, FULL);
        // Before its first valid sample the IMU is stale: no news means stop.
        let c = s.evaluate(20 * MS);
        assert_eq!((c.state, c.cause), (state::STALE, cause::IMU_STALE));
        s.on_sample(InputKind::Imu, Judged::Accepted, 15 * MS);
        s.on_gyro_evidence(15 * MS);
        assert_eq!(s.evaluate(20 * MS).state, state::OK);
        // Samples that are all rejected keep it stale, with the invalid-input bit.
        for t in [120, 160, 200] {
            s.on_sample(InputKind::Encoder, Judged::Accepted, t * MS);
            s.on_sample(InputKind::Pose, Judged::Accepted, t * MS);
            s.on_sample(InputKind::Imu, Judged::Rejected, t * MS);
            s.on_observation(t * MS, FULL);
        }
        let c = s.evaluate(200 * MS);
        assert_eq!(c.state, state::STALE);
        assert_eq!(c.cause, cause::IMU_STALE | cause::INVALID_INPUT);
        // Without an IMU configured its silence means nothing.
        let mut plain = machine(false);
        for input in [InputKind::Encoder, InputKind::Pose] {
            plain.on_sample(input, Judged::Accepted, 10 * MS);
        }
        plain.on_observation(10 * MS, FULL);
        assert_eq!(plain.evaluate(20 * MS).state, state::OK);
    }

    #[test]
    fn the_warning_shows_only_with_ok_and_the_attribution_only_with_fault() {
        let mut s = machine(false);
        for input in [InputKind::Encoder, InputKind::Pose] {
            s.on_sample(input, Judged::Accepted, 10 * MS);
        }
        s.on_observation(10 * MS, FULL);
        let mut v = fault_verdict();
        v.fault = false;
        v.cause = 0;
        v.warning = true;
        s.on_verdict(&v);
        assert_eq!(
            s.evaluate(20 * MS),
            SafetySnapshot {
                state: state::OK,
                cause: cause::WARNING
            }
        );
        // An attribution without a latched fault is not shown.
        s.set_attribution(cause::SOURCE_ENCODERS);
        assert_eq!(s.evaluate(20 * MS).cause, cause::WARNING);
        // Stale: no warning (motion is not allowed anyway).
        assert_eq!(s.evaluate(700 * MS).cause & cause::WARNING, 0);
        let f = fault_verdict();
        s.on_verdict(&f);
        s.set_attribution(cause::SOURCE_LOCALIZATION | cause::FAULT_X);
        let c = s.evaluate(20 * MS);
        assert_eq!(c.state, state::FAULT);
        assert_eq!(c.cause & cause::SOURCES, cause::SOURCE_LOCALIZATION);
        assert_eq!(c.cause & cause::WARNING, 0);
        s.reset(30 * MS);
        assert_eq!(
            s.evaluate(40 * MS).cause & (cause::SOURCES | cause::WARNING),
            0
        );
    }

    #[test]
    fn an_imu_whose_samples_never_cover_an_interval_is_stale() {
        let mut s = SafetyMachine::new(SafetyLimits {
            imu_deadline_ns: Some(100 * MS),
            ..machine(false).limits
        });
        // Every input valid and observations completing, the gyro covering them: OK.
        let feed = |s: &mut SafetyMachine, t: u64, gyro: bool| {
            for input in [InputKind::Encoder, InputKind::Pose, InputKind::Imu] {
                s.on_sample(input, Judged::Accepted, t * MS);
            }
            s.on_observation(t * MS, FULL);
            if gyro {
                s.on_gyro_evidence(t * MS);
            }
        };
        feed(&mut s, 10, true);
        assert_eq!(s.evaluate(20 * MS).state, state::OK);
        // The IMU's samples keep arriving, but no observation uses them (another clock, a lag
        // beyond max_wait_ms): within the observation deadline still OK, then stale.
        for t in (100..=1100).step_by(100) {
            feed(&mut s, t, false);
        }
        let c = s.evaluate(1100 * MS);
        assert_eq!(c.state, state::STALE);
        assert_eq!(c.cause, cause::IMU_STALE | cause::INVALID_INPUT);
        feed(&mut s, 1200, true);
        assert_eq!(s.evaluate(1200 * MS).state, state::OK);
    }

    #[test]
    fn short_rare_observations_are_not_evidence() {
        let mut s = machine(false);
        let inputs = |s: &mut SafetyMachine, t: u64| {
            for input in [InputKind::Encoder, InputKind::Pose] {
                s.on_sample(input, Judged::Accepted, t);
            }
        };
        // One 2 ms interval every 900 ms: the deadline is met, the floor is not.
        for k in 0..20u64 {
            let t = 100 * MS + k * 900 * MS;
            inputs(&mut s, t);
            s.on_observation(t, 2 * MS);
            let snap = s.evaluate(t);
            assert_eq!(
                (snap.state, snap.cause),
                (state::STALE, cause::NO_EVIDENCE),
                "k {k}"
            );
            assert!(s.evidence_thin(t));
        }
        // 100 ms intervals at 10 Hz: half the window covered after about half a second.
        let start = 20_000 * MS;
        let mut ok_at = None;
        for k in 0..30u64 {
            let t = start + k * 100 * MS;
            inputs(&mut s, t);
            s.on_observation(t, 100 * MS);
            if s.evaluate(t).state == state::OK && ok_at.is_none() {
                ok_at = Some(k);
            }
        }
        let k = ok_at.expect("full coverage is evidence");
        assert!((4..=6).contains(&k), "OK after {k} observations");
        let (covered, floor) = s.evidence(start + 29 * 100 * MS);
        assert!(
            covered >= 900 * MS && floor == 500 * MS,
            "{covered} {floor}"
        );
        // Evidence never counts beyond the deadline: 1 s after the last, nothing is left.
        assert_eq!(s.evidence(start + 29 * 100 * MS + 1001 * MS).0, 0);
    }
}
