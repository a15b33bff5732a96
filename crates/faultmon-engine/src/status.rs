//! The status service's publication: counters, the detectors' statistics, and why there is no
//! evidence when there is none.

use super::figures::Figures;
use super::{Engine, WireCounters};
use faultmon_contract::{
    cause, counter, evidence, GyroBiasStatus, HeadingStatus, Status, Telemetry, MAX_WIRE_WHEELS,
    STATUS_COUNTERS,
};
use faultmon_core::align::Counters;

/// Which rejection grew most between two counter snapshots (see [`evidence`]); when none grew,
/// poses still waiting for encoder coverage say the encoders lag, else it is just waiting.
fn evidence_blocker(
    now: (&Counters, &WireCounters),
    then: (&Counters, &WireCounters),
    pending_poses: usize,
) -> u32 {
    let (c, w) = now;
    let (b, bw) = then;
    let grew = [
        (
            evidence::ENCODER_REJECTED,
            (c.encoder_rejected() + w.encoder_refused)
                - (b.encoder_rejected() + bw.encoder_refused),
        ),
        (
            evidence::POSE_REJECTED,
            (c.pose_rejected() + w.pose_refused) - (b.pose_rejected() + bw.pose_refused),
        ),
        (
            evidence::POSE_DISCONTINUITIES,
            c.pose_discontinuities - b.pose_discontinuities,
        ),
        (
            evidence::INTERVALS_TOO_LONG,
            c.interval_too_long - b.interval_too_long,
        ),
        (
            evidence::ENCODER_GAPS,
            c.interval_encoder_gap - b.interval_encoder_gap,
        ),
        (
            evidence::NO_ENCODER_COVERAGE,
            (c.interval_no_encoder_coverage + c.pose_queue_overflow)
                - (b.interval_no_encoder_coverage + b.pose_queue_overflow),
        ),
        (
            evidence::POSE_REPEATS,
            c.pose_repeats_merged - b.pose_repeats_merged,
        ),
        (
            evidence::RESTARTS,
            (c.encoder_restarts + c.pose_restarts) - (b.encoder_restarts + b.pose_restarts),
        ),
    ];
    grew.iter()
        .filter(|(_, n)| *n > 0)
        .max_by_key(|(_, n)| *n)
        .map_or(
            if pending_poses > 0 {
                evidence::NO_ENCODER_COVERAGE
            } else {
                evidence::WAITING
            },
            |(k, _)| *k,
        )
}

impl Engine {
    /// Why there is no evidence, when `cause` says so (see [`evidence`]).
    pub(super) fn no_evidence_reason(&self, cause_bits: u32, now: u64) -> u32 {
        if cause_bits & cause::NO_EVIDENCE == 0 {
            return evidence::NONE;
        }
        let deadline = self.cfg.daemon.observation_deadline_ns;
        if self.last_observation_ns != 0
            && now.saturating_sub(self.last_observation_ns) <= deadline
            && self.safety.evidence_thin(now)
        {
            return evidence::THIN;
        }
        let (b, bw) = &self.at_last_observation;
        evidence_blocker(
            (self.monitor.counters(), &self.wire),
            (b, bw),
            self.monitor.aligner().pending_poses(),
        )
    }

    /// The next status publication; `interval_ns` is the time since the previous one (for rates).
    pub fn status(&mut self, now: u64, interval_ns: u64) -> Status {
        let snap = self.safety.evaluate(now);
        let c = *self.monitor.counters();
        let counters = self.counters();
        let secs = (interval_ns as f64 * 1e-9).max(1e-9);
        let rates = (
            (c.encoder_accepted - self.rate_base.0) as f64 / secs,
            (c.pose_accepted - self.rate_base.1) as f64 / secs,
        );
        self.rate_base = (c.encoder_accepted, c.pose_accepted);
        let v = self.last_verdict;
        let mut scale = [f64::NAN; MAX_WIRE_WHEELS];
        let mut z = [f64::NAN; MAX_WIRE_WHEELS];
        if let Some(v) = &v {
            for (i, w) in v.wheels.iter().enumerate().take(MAX_WIRE_WHEELS) {
                if w.evaluated {
                    scale[i] = w.scale_error;
                    z[i] = w.z_excess;
                }
            }
        }
        self.seq_status += 1;
        Status {
            stamp_ns: now,
            seq: self.seq_status,
            state: snap.state,
            cause: snap.cause,
            n: v.map_or(0, |v| v.paper[0].n),
            mean: v.map_or([0.0; 3], |v| v.paper.map(|d| d.mean)),
            p_paper: v.map_or([1.0; 3], |v| v.paper.map(|d| d.p)),
            p_window: v.map_or([1.0; 3], |v| v.window.map(|d| d.p)),
            cusum: v.map_or([0.0; 3], |v| v.cusum.map(|d| d.upper.max(d.lower))),
            wheel_scale_error: scale,
            wheel_z: z,
            isolated_wheel: self.isolation.map_or(-1, |i| i.wheel as i32),
            wheel_count: self.cfg.kinematics.wheel_count() as u32,
            encoder_rate_hz: rates.0,
            pose_rate_hz: rates.1,
            last_reset_stamp_ns: self.last_reset_stamp,
            counters,
            last_observation_ns: self.last_observation_ns,
            no_evidence_reason: self.no_evidence_reason(snap.cause, now),
            _reserved: 0,
        }
    }

    /// The status counters now (see [`counter`]).
    pub fn counters(&self) -> [u64; STATUS_COUNTERS] {
        let c = self.monitor.counters();
        let mut counters = [0u64; STATUS_COUNTERS];
        counters[counter::ENCODER_ACCEPTED] = c.encoder_accepted;
        counters[counter::ENCODER_REJECTED] = c.encoder_rejected() + self.wire.encoder_refused;
        counters[counter::ENCODER_LOST] = c.encoder_lost;
        counters[counter::POSE_ACCEPTED] = c.pose_accepted;
        counters[counter::POSE_REJECTED] = c.pose_rejected() + self.wire.pose_refused;
        counters[counter::POSE_LOST] = c.pose_lost;
        counters[counter::OBSERVATIONS] = c.observations;
        counters[counter::INTERVALS_REJECTED] = c.intervals_rejected();
        counters[counter::POSE_REPEATS] = c.pose_repeats_merged;
        counters[counter::POSE_DISCONTINUITIES] = c.pose_discontinuities;
        counters[counter::RESTARTS] = c.encoder_restarts + c.pose_restarts;
        counters[counter::RESETS] = self.wire.resets;
        counters[counter::RESETS_IGNORED] = self.wire.resets_ignored;
        counters[counter::FUTURE_STAMPS] = self.wire.future_stamps;
        counters[counter::RELOADS] = self.wire.reloads;
        counters[counter::RELOADS_REFUSED] = self.wire.reloads_refused;
        counters[counter::SEQ_REJECTED] = c.encoder_seq_rejected + c.pose_seq_rejected;
        counters[counter::POSE_QUEUE_OVERFLOW] = c.pose_queue_overflow;
        counters[counter::INTERVALS_TOO_LONG] = c.interval_too_long;
        counters[counter::INTERVALS_ENCODER_GAP] = c.interval_encoder_gap;
        counters[counter::INTERVALS_NO_COVERAGE] = c.interval_no_encoder_coverage;
        counters[counter::LATCH_WRITE_FAILURES] = self.wire.latch_write_failures;
        counters
    }

    /// The heading publication that goes with `status`; `interval_ns` as for [`Engine::status`].
    pub fn heading_status(&mut self, status: &Status, interval_ns: u64) -> HeadingStatus {
        let mut out = HeadingStatus {
            stamp_ns: status.stamp_ns,
            status_seq: status.seq,
            ..HeadingStatus::default()
        };
        let (Some(h), Some(g)) = (self.monitor.heading(), self.monitor.gyro_counters()) else {
            return out;
        };
        let secs = (interval_ns as f64 * 1e-9).max(1e-9);
        let last = h.last();
        out.configured = 1;
        out.bias_frozen = u32::from(h.frozen());
        out.gyro_bias_rad_s = h.bias();
        out.gyro_scale = h.scale();
        out.imu_rate_hz = (g.accepted - self.imu_rate_base) as f64 / secs;
        self.imu_rate_base = g.accepted;
        out.pair_score = last.score;
        out.pair_residual = last.residual;
        out.pair_z = last.z;
        out.attribution = self.attribution.map_or(0, |a| a.bit());
        out.ambiguous_reason = self.attribution.map_or(0, |a| a.reason());
        out.imu_accepted = g.accepted;
        out.imu_rejected = g.rejected() + self.wire.imu_refused;
        out.imu_lost = g.lost;
        out.intervals_without_gyro = g.intervals_without_gyro;
        out
    }

    /// The gyro-bias publication that goes with `status`.
    pub fn gyro_bias_status(&self, status: &Status) -> GyroBiasStatus {
        let mut out = GyroBiasStatus {
            stamp_ns: status.stamp_ns,
            status_seq: status.seq,
            ..GyroBiasStatus::default()
        };
        if let Some(h) = self.monitor.heading() {
            let after = h.bias_settled_after_s();
            out.configured = 1;
            out.settled = u32::from(after.is_some());
            out.bias_rad_s = h.bias();
            out.bias_std_rad_s = h.bias_std();
            out.settled_after_s = after.unwrap_or(-1.0);
        }
        out
    }

    /// The telemetry publication that goes with `status`: the thresholds in force, the wheels'
    /// intervals of the newest verdict, and the loop's own figures.
    pub fn telemetry(&self, status: &Status, timing: &Figures) -> Telemetry {
        let d = &self.cfg.detectors;
        let mut low = [f64::NAN; MAX_WIRE_WHEELS];
        let mut high = [f64::NAN; MAX_WIRE_WHEELS];
        let mut seq = [0.0; MAX_WIRE_WHEELS];
        let n = self.cfg.kinematics.wheel_count().min(MAX_WIRE_WHEELS);
        if let Some(v) = &self.last_verdict {
            for (i, w) in v.wheels.iter().enumerate().take(n) {
                seq[i] = w.seq;
                if w.evaluated {
                    low[i] = w.ci_low;
                    high[i] = w.ci_high;
                }
            }
        }
        Telemetry {
            stamp_ns: status.stamp_ns,
            status_seq: status.seq,
            latency_count: timing.since_start.count,
            latency_p50_ns: timing.since_start.p50_ns,
            latency_p99_ns: timing.since_start.p99_ns,
            latency_max_ns: timing.since_start.max_ns,
            interval_latency_count: timing.interval.count,
            interval_latency_p50_ns: timing.interval.p50_ns,
            interval_latency_p99_ns: timing.interval.p99_ns,
            interval_latency_max_ns: timing.interval.max_ns,
            input_age_p50_ns: timing.age_since_start.p50_ns,
            input_age_p99_ns: timing.age_since_start.p99_ns,
            input_age_max_ns: timing.age_since_start.max_ns,
            interval_input_age_p50_ns: timing.age_interval.p50_ns,
            interval_input_age_p99_ns: timing.age_interval.p99_ns,
            interval_input_age_max_ns: timing.age_interval.max_ns,
            batched_inputs: timing.batched_inputs,
            wakeups_per_s: timing.wakeups_per_s,
            active_detectors: u32::from(d.active),
            _reserved: 0,
            mu_minus: d.mu_minus,
            mu_plus: d.mu_plus,
            p_thresh: d.p_thresh,
            window_p_thresh: d.window_p_thresh,
            cusum_threshold: d.cusum_threshold,
            wheel_margin: d.wheel_margin,
            wheel_z: d.wheel_z,
            wheel_ci_low: low,
            wheel_ci_high: high,
            wheel_seq: seq,
            wheel_seq_threshold: d.wheel_seq_threshold,
            wheel_seq_margin: d.wheel_seq_margin,
        }
    }
}
