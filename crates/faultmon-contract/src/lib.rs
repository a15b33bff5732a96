//! The message contract: the bytes other processes, in any language, exchange with faultmon.
//!
//! This crate is what a robot process needs to talk to faultmon and nothing more: the wire types
//! (with their iceoryx2 derive behind the default feature `iceoryx2`), the state values and cause
//! bits with their names — defined here once, used by the monitor core's safety state machine
//! (without iceoryx2) and by every client — and `include/faultmon.h`, the same layout for C and
//! C++, which `tests/c_header.rs` compiles and compares byte for byte.
//!
//! Every type is `#[repr(C)]`, native endianness, with an explicit iceoryx2 type name (iceoryx2
//! compares the name, size and alignment only — never the fields — so the layout below is the
//! whole contract; `include/faultmon.h` mirrors it for C and C++). Stamps are CLOCK_MONOTONIC
//! nanoseconds, shared by every process on the robot. Size checks at the bottom of this file
//! fail the build if a layout drifts.

#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod layout;

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// Most wheels a sample carries.
pub const MAX_WIRE_WHEELS: usize = 8;

/// `"faultmon.EncoderSample.v1"` on `robot/encoders` (88 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.EncoderSample.v1")
)]
#[repr(C)]
pub struct EncoderSample {
    /// Time of the measurement (CLOCK_MONOTONIC ns).
    pub stamp_ns: u64,
    /// +1 per sample; a gap means samples were lost.
    pub seq: u64,
    /// How many entries of `position_rad` are valid (must match the config).
    pub wheel_count: u32,
    /// 0.
    pub _reserved: u32,
    /// Cumulative angle of each wheel (rad), in the config's wheel order.
    pub position_rad: [f64; MAX_WIRE_WHEELS],
}

/// `"faultmon.PoseSample.v1"` on `robot/pose` (48 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.PoseSample.v1")
)]
#[repr(C)]
pub struct PoseSample {
    /// Time the pose refers to, not when it was published (ns).
    pub stamp_ns: u64,
    /// +1 per sample.
    pub seq: u64,
    /// Map x (m).
    pub x_m: f64,
    /// Map y (m).
    pub y_m: f64,
    /// Heading (rad), any real number (differenced modulo 2π).
    pub theta_rad: f64,
    /// Bit 0: discontinuity (relocalized; do not difference across it). Other bits: 0.
    pub flags: u32,
    /// 0.
    pub _reserved: u32,
}

/// `PoseSample::flags` bit 0.
pub const POSE_FLAG_DISCONTINUITY: u32 = 1;

/// `"faultmon.ImuSample.v1"` on `robot/imu` (72 bytes): the optional third source. Only the
/// gyro's z (yaw rate) is used; every value must be finite all the same (a sample that is not
/// is refused, not half-used). Robot frame, z up, counter-clockwise positive.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.ImuSample.v1")
)]
#[repr(C)]
pub struct ImuSample {
    /// Time of the measurement (CLOCK_MONOTONIC ns).
    pub stamp_ns: u64,
    /// +1 per sample.
    pub seq: u64,
    /// Angular velocity about x, y, z of the robot frame (rad/s).
    pub angular_velocity_rad_s: [f64; 3],
    /// Linear acceleration along x, y, z (m/s², gravity included).
    pub linear_acceleration_m_s2: [f64; 3],
    /// No bit is defined yet: 0 (a sample with another value is refused).
    pub flags: u32,
    /// 0.
    pub _reserved: u32,
}

/// State values of [`SafetyState::state`].
pub mod state {
    /// Motion allowed.
    pub const OK: u32 = 0;
    /// Statistical fault, latched until reset.
    pub const FAULT: u32 = 1;
    /// An input is missing or invalid beyond its deadline, or no evidence within its deadline.
    pub const STALE: u32 = 2;

    /// The name of a state value (`UNKNOWN` for any other).
    pub fn name(s: u32) -> &'static str {
        match s {
            OK => "OK",
            FAULT => "FAULT",
            STALE => "STALE",
            _ => "UNKNOWN",
        }
    }
}

/// Bits of [`SafetyState::cause`].
pub mod cause {
    /// Fault on x.
    pub const FAULT_X: u32 = 1 << 0;
    /// Fault on y.
    pub const FAULT_Y: u32 = 1 << 1;
    /// Fault on θ.
    pub const FAULT_THETA: u32 = 1 << 2;
    /// Encoders silent or invalid beyond their deadline.
    pub const ENCODERS_STALE: u32 = 1 << 3;
    /// Pose silent or invalid beyond its deadline.
    pub const POSE_STALE: u32 = 1 << 4;
    /// The stale input did send, but nothing valid (with bit 3 or 4).
    pub const INVALID_INPUT: u32 = 1 << 5;
    /// The wheel-space detector found a wheel outside its margin (see the status service for which).
    pub const FAULT_WHEEL: u32 = 1 << 6;
    /// A reset request was accepted within the last `reset_ack_ms` (what `faultmon reset` waits for).
    pub const RESET_ACK: u32 = 1 << 7;
    /// The daemon is shutting down (the last publication before it exits).
    pub const SHUTDOWN: u32 = 1 << 8;
    /// Both inputs flow, but no observation (one aligned pose interval) completed within
    /// `observation_deadline_ms`: samples arrive but none of them is evidence (the status
    /// service's `no_evidence_reason` says which rejection is growing).
    pub const NO_EVIDENCE: u32 = 1 << 9;
    /// A FAULT latched before the daemon restarted (read from its state file), or the state
    /// file could not be read: FAULT until a reset.
    pub const LATCHED_BEFORE_RESTART: u32 = 1 << 10;
    /// `restart_interlock = true`: every start is FAULT until a reset.
    pub const RESTART_INTERLOCK: u32 = 1 << 11;
    /// The IMU (configured in `[imu]`) is silent or invalid beyond `imu.deadline_ms`.
    pub const IMU_STALE: u32 = 1 << 12;
    /// The heading test (encoders, localization and gyro compared pairwise) fired.
    pub const FAULT_HEADING: u32 = 1 << 13;
    /// Attribution (with FAULT, when an IMU is configured): the encoders disagree with the gyro
    /// and the localization, which agree with each other (a wheel: see the status service).
    pub const SOURCE_ENCODERS: u32 = 1 << 14;
    /// Attribution: the localization disagrees with the encoders and the gyro, which agree (also
    /// a translation-only jump or drift that no single wheel explains).
    pub const SOURCE_LOCALIZATION: u32 = 1 << 15;
    /// Attribution: the gyro disagrees with the encoders and the localization, which agree.
    pub const SOURCE_IMU: u32 = 1 << 16;
    /// Attribution: no single source stands out (the heading service says why).
    pub const SOURCE_AMBIGUOUS: u32 = 1 << 17;
    /// Advisory, only while the state is OK: an active detector has passed
    /// `detectors.warn_fraction` of its threshold, or a wheel's ε interval has left its margin
    /// without being significant yet. A motor controller may slow down; motion is still allowed.
    pub const WARNING: u32 = 1 << 18;

    /// The attribution bits together.
    pub const SOURCES: u32 = SOURCE_ENCODERS | SOURCE_LOCALIZATION | SOURCE_IMU | SOURCE_AMBIGUOUS;

    /// Every bit with its name, in bit order.
    pub const NAMES: [(u32, &str); 19] = [
        (FAULT_X, "x"),
        (FAULT_Y, "y"),
        (FAULT_THETA, "theta"),
        (ENCODERS_STALE, "encoders-stale"),
        (POSE_STALE, "pose-stale"),
        (INVALID_INPUT, "invalid-input"),
        (FAULT_WHEEL, "wheel"),
        (RESET_ACK, "reset-ack"),
        (SHUTDOWN, "shutdown"),
        (NO_EVIDENCE, "no-evidence"),
        (LATCHED_BEFORE_RESTART, "latched-before-restart"),
        (RESTART_INTERLOCK, "restart-interlock"),
        (IMU_STALE, "imu-stale"),
        (FAULT_HEADING, "heading"),
        (SOURCE_ENCODERS, "source-encoders"),
        (SOURCE_LOCALIZATION, "source-localization"),
        (SOURCE_IMU, "source-imu"),
        (SOURCE_AMBIGUOUS, "source-ambiguous"),
        (WARNING, "warning"),
    ];

    /// The names of the bits set in `c`, joined by `sep` (`none` when empty).
    pub fn names(c: u32, sep: &str) -> String {
        crate::bit_names(&NAMES, c, sep)
    }
}

/// The names in `table` of the bits set in `bits`, joined by `sep` (`none` when none is).
fn bit_names(table: &[(u32, &str)], bits: u32, sep: &str) -> String {
    let v: Vec<&str> = table
        .iter()
        .filter(|(b, _)| bits & b != 0)
        .map(|(_, n)| *n)
        .collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(sep)
    }
}

/// `"faultmon.SafetyState.v1"` on `faultmon/safety` (40 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.SafetyState.v1")
)]
#[repr(C)]
pub struct SafetyState {
    /// Daemon's clock when published (ns).
    pub stamp_ns: u64,
    /// +1 per publication.
    pub seq: u64,
    /// The newest stamp among the input samples this publication's evaluation processed (on a
    /// heartbeat: the previous publication's); a state covers every sample of a stream stamped at
    /// or before it. What latency is measured from.
    pub input_stamp_ns: u64,
    /// [`state`]: 0 OK, 1 FAULT, 2 STALE.
    pub state: u32,
    /// [`cause`] bits.
    pub cause: u32,
    /// Smallest probability of "normal" the active detectors report; 1.0 before any evidence.
    pub min_probability: f64,
}

/// `"faultmon.ResetRequest.v1"` on `faultmon/reset` (16 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.ResetRequest.v1")
)]
#[repr(C)]
pub struct ResetRequest {
    /// Sender's clock when sent (ns). A request acts only when it is stamped after every
    /// request that acted before (and after the daemon started), not after the daemon's own
    /// clock, and not older than `reset_max_age_ms`.
    pub stamp_ns: u64,
    /// Sender's sequence (for its own bookkeeping and the logs).
    pub seq: u64,
}

/// Indices of [`Status::counters`].
pub mod counter {
    /// Encoder samples accepted.
    pub const ENCODER_ACCEPTED: usize = 0;
    /// Encoder samples rejected (stamp, non-finite, wheel count, implausible, future, reserved).
    pub const ENCODER_REJECTED: usize = 1;
    /// Encoder samples lost (seq gaps).
    pub const ENCODER_LOST: usize = 2;
    /// Pose samples accepted.
    pub const POSE_ACCEPTED: usize = 3;
    /// Pose samples rejected.
    pub const POSE_REJECTED: usize = 4;
    /// Pose samples lost (seq gaps).
    pub const POSE_LOST: usize = 5;
    /// Observations evaluated.
    pub const OBSERVATIONS: usize = 6;
    /// Intervals rejected (too long, encoder gap, no coverage, non-finite).
    pub const INTERVALS_REJECTED: usize = 7;
    /// Repeated poses merged.
    pub const POSE_REPEATS: usize = 8;
    /// Pose discontinuities.
    pub const POSE_DISCONTINUITIES: usize = 9;
    /// Publisher restarts seen (encoders + pose).
    pub const RESTARTS: usize = 10;
    /// Resets accepted.
    pub const RESETS: usize = 11;
    /// Reset requests ignored (repeated or too old).
    pub const RESETS_IGNORED: usize = 12;
    /// Samples rejected because their stamp is in the daemon's future.
    pub const FUTURE_STAMPS: usize = 13;
    /// Config reloads applied.
    pub const RELOADS: usize = 14;
    /// Config reloads refused.
    pub const RELOADS_REFUSED: usize = 15;
    /// Samples (encoders + pose) rejected for their seq: a duplicate, or a "restart" too soon
    /// after the last one (included in the rejected counts above).
    pub const SEQ_REJECTED: usize = 16;
    /// Waiting poses dropped because the encoders never covered their stamps (the queue was full).
    pub const POSE_QUEUE_OVERFLOW: usize = 17;
    /// Intervals rejected: longer than `max_pose_interval_ms`.
    pub const INTERVALS_TOO_LONG: usize = 18;
    /// Intervals rejected: across an encoder gap.
    pub const INTERVALS_ENCODER_GAP: usize = 19;
    /// Intervals rejected: not covered by the encoder history.
    pub const INTERVALS_NO_COVERAGE: usize = 20;
    /// Writes of the persisted latch (state file) that failed.
    pub const LATCH_WRITE_FAILURES: usize = 21;
}

/// Number of [`Status::counters`].
pub const STATUS_COUNTERS: usize = 22;

/// Values of [`Status::no_evidence_reason`]: while the cause has `NO_EVIDENCE`, what grew most
/// since the last observation completed — why the samples that arrive are not evidence.
pub mod evidence {
    /// Evidence is flowing (no `NO_EVIDENCE`).
    pub const NONE: u32 = 0;
    /// Encoder samples are being rejected (seq, stamps, values, wheel count, wire checks).
    pub const ENCODER_REJECTED: u32 = 1;
    /// Pose samples are being rejected.
    pub const POSE_REJECTED: u32 = 2;
    /// Every pose is flagged as a discontinuity.
    pub const POSE_DISCONTINUITIES: u32 = 3;
    /// Pose intervals are longer than `alignment.max_pose_interval_ms`.
    pub const INTERVALS_TOO_LONG: u32 = 4;
    /// Pose intervals cross encoder gaps.
    pub const ENCODER_GAPS: u32 = 5;
    /// The encoder stamps never cover the poses' (encoders lag, or run on another clock).
    pub const NO_ENCODER_COVERAGE: u32 = 6;
    /// The pose repeats itself (merged, not yet believed).
    pub const POSE_REPEATS: u32 = 7;
    /// The publishers keep restarting.
    pub const RESTARTS: u32 = 8;
    /// Nothing is growing: samples arrive but no pose interval completes (waiting).
    pub const WAITING: u32 = 9;
    /// Observations complete, but the intervals of the last `observation_deadline_ms` cover
    /// less than `daemon.evidence_floor` of it (short intervals, far apart: every pose but a
    /// few flagged as a discontinuity, most intervals rejected).
    pub const THIN: u32 = 10;

    /// Every value with its name.
    pub const NAMES: [(u32, &str); 11] = [
        (NONE, "none"),
        (ENCODER_REJECTED, "encoder samples rejected"),
        (POSE_REJECTED, "pose samples rejected"),
        (POSE_DISCONTINUITIES, "every pose a discontinuity"),
        (INTERVALS_TOO_LONG, "pose intervals too long"),
        (ENCODER_GAPS, "pose intervals across encoder gaps"),
        (NO_ENCODER_COVERAGE, "encoder stamps never cover the poses"),
        (POSE_REPEATS, "the pose repeats itself"),
        (RESTARTS, "publishers restarting"),
        (WAITING, "no pose interval completes"),
        (
            THIN,
            "observed intervals cover less than the evidence floor",
        ),
    ];

    /// The name of a value (`unknown` for any other).
    pub fn name(v: u32) -> &'static str {
        NAMES
            .iter()
            .find(|(k, _)| *k == v)
            .map_or("unknown", |(_, n)| n)
    }
}

/// `"faultmon.Status.v2"` on `faultmon/status`: diagnostics, every `status_ms` (480 bytes).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.Status.v2")
)]
#[repr(C)]
pub struct Status {
    /// Daemon's clock (ns).
    pub stamp_ns: u64,
    /// +1 per publication.
    pub seq: u64,
    /// As in [`SafetyState`].
    pub state: u32,
    /// As in [`SafetyState`].
    pub cause: u32,
    /// Observations since the last reset (the paper's n).
    pub n: u64,
    /// Mean residual since reset per dimension (x, y, θ).
    pub mean: [f64; 3],
    /// The paper's P per dimension.
    pub p_paper: [f64; 3],
    /// The sliding window's P per dimension.
    pub p_window: [f64; 3],
    /// The CUSUM statistic max(S⁺, S⁻) per dimension.
    pub cusum: [f64; 3],
    /// Wheel-space ε̂ per wheel (NaN: not evaluated).
    pub wheel_scale_error: [f64; MAX_WIRE_WHEELS],
    /// Wheel-space standard errors beyond the margin per wheel (NaN: not evaluated).
    pub wheel_z: [f64; MAX_WIRE_WHEELS],
    /// Likely faulty wheel (index), −1 when none.
    pub isolated_wheel: i32,
    /// Wheels configured.
    pub wheel_count: u32,
    /// Encoder samples per second over the last status interval.
    pub encoder_rate_hz: f64,
    /// Pose samples per second over the last status interval.
    pub pose_rate_hz: f64,
    /// Stamp of the last reset accepted (0: none).
    pub last_reset_stamp_ns: u64,
    /// See [`counter`].
    pub counters: [u64; STATUS_COUNTERS],
    /// Daemon's clock when the last observation completed (0: none yet).
    pub last_observation_ns: u64,
    /// See [`evidence`]: why there is no evidence, while the cause has `NO_EVIDENCE`.
    pub no_evidence_reason: u32,
    /// 0.
    pub _reserved: u32,
}

/// `"faultmon.Telemetry.v1"` on `faultmon/telemetry` (496 bytes): what a dashboard needs next
/// to each [`Status`] — the thresholds the statistics are compared with, the wheels' intervals,
/// and the daemon's own processing latency. Published right after the status it belongs to
/// (same `stamp_ns`, `status_seq` = its `seq`). A separate service, so that [`Status`] v2
/// consumers keep working unchanged: a layout is never changed in place (a change is a new type
/// name, `…v2`, published beside the old one).
///
/// Latency is the daemon's own: from the wake-up that brought an input to the moment the
/// SafetyState that includes it was in shared memory (sent; the notification that wakes a
/// waiting consumer follows, and is the kernel's cost), for every input (each input of a batch counts with
/// its batch's latency). The input age adds what came before the wake-up: from the input's
/// stamp to that send. Both are fixed-bucket histograms (relative resolution 1/8: a percentile
/// is the upper edge of its bucket, at most 12.5 % above the true value; `max` is exact).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.Telemetry.v1")
)]
#[repr(C)]
pub struct Telemetry {
    /// The [`Status::stamp_ns`] this belongs to.
    pub stamp_ns: u64,
    /// The [`Status::seq`] this belongs to.
    pub status_seq: u64,
    /// Inputs whose latency was measured since the daemon started.
    pub latency_count: u64,
    /// Median latency since start (ns).
    pub latency_p50_ns: u64,
    /// 99th percentile since start (ns).
    pub latency_p99_ns: u64,
    /// Largest latency since start (ns).
    pub latency_max_ns: u64,
    /// Inputs measured over the last status interval.
    pub interval_latency_count: u64,
    /// Median latency over the last status interval (ns; 0 without inputs).
    pub interval_latency_p50_ns: u64,
    /// 99th percentile over the last status interval (ns).
    pub interval_latency_p99_ns: u64,
    /// Largest latency over the last status interval (ns).
    pub interval_latency_max_ns: u64,
    /// Median input age at publication since start (ns): from an input's stamp to the moment
    /// the SafetyState that includes it was sent (for a publisher that stamps when it sends,
    /// publication → state sent: the IPC hop plus the daemon's processing).
    pub input_age_p50_ns: u64,
    /// 99th percentile of the input age since start (ns).
    pub input_age_p99_ns: u64,
    /// Largest input age since start (ns).
    pub input_age_max_ns: u64,
    /// Median input age over the last status interval (ns).
    pub interval_input_age_p50_ns: u64,
    /// 99th percentile of the input age over the last status interval (ns).
    pub interval_input_age_p99_ns: u64,
    /// Largest input age over the last status interval (ns).
    pub interval_input_age_max_ns: u64,
    /// Inputs since start that arrived in a wake-up together with another input (one
    /// SafetyState covers them all).
    pub batched_inputs: u64,
    /// The loop's wake-ups per second over the last status interval.
    pub wakeups_per_s: f64,
    /// The active detectors (bit 0 paper, 1 window, 2 cusum, 3 wheel, 4 wheel-seq, 5 heading).
    pub active_detectors: u32,
    /// 0.
    pub _reserved: u32,
    /// The acceptable band's lower end μ− per dimension (x, y, θ).
    pub mu_minus: [f64; 3],
    /// The acceptable band's upper end μ+ per dimension.
    pub mu_plus: [f64; 3],
    /// The paper's test fires when its P falls below this, per dimension.
    pub p_thresh: [f64; 3],
    /// The window's test fires when its P falls below this, per dimension.
    pub window_p_thresh: [f64; 3],
    /// The CUSUM fires when its statistic exceeds this, per dimension.
    pub cusum_threshold: [f64; 3],
    /// The wheel test's margin: |ε| inside it is tolerated.
    pub wheel_margin: f64,
    /// The wheel test fires at this many standard errors beyond the margin.
    pub wheel_z: f64,
    /// Lower end of each wheel's 95 % interval of ε (NaN: not evaluated).
    pub wheel_ci_low: [f64; MAX_WIRE_WHEELS],
    /// Upper end of each wheel's 95 % interval of ε (NaN: not evaluated).
    pub wheel_ci_high: [f64; MAX_WIRE_WHEELS],
    /// The sequential wheel test (`wheel-seq`): its statistic per wheel, max(S⁺, S⁻)
    /// (log-likelihood ratio; 0 with no evidence).
    pub wheel_seq: [f64; MAX_WIRE_WHEELS],
    /// `wheel-seq` fires when a wheel's statistic exceeds this.
    pub wheel_seq_threshold: f64,
    /// `wheel-seq`'s margin: |ε| inside it is tolerated by that test.
    pub wheel_seq_margin: f64,
}

/// `"faultmon.RecorderStatus.v1"` on `faultmon/recorder` (72 bytes): the flight recorder's
/// counters, published right after each [`Status`] (same `stamp_ns`, `status_seq` = its `seq`).
/// Every recording the recorder could not write is counted here; none is lost silently.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.RecorderStatus.v1")
)]
#[repr(C)]
pub struct RecorderStatus {
    /// The [`Status::stamp_ns`] this belongs to.
    pub stamp_ns: u64,
    /// The [`Status::seq`] this belongs to.
    pub status_seq: u64,
    /// 1 when the recorder is on (enabled, with a directory), else 0.
    pub enabled: u32,
    /// Recordings whose window is still open (waiting for `post_s`).
    pub pending: u32,
    /// Recordings written since start.
    pub files_written: u64,
    /// Transitions and resets whose recording was not written: the writer was still busy with
    /// the one before, the window could not be kept, or the file alone exceeds `max_bytes`.
    pub recordings_lost: u64,
    /// Writes that failed (directory missing or not writable, disk full, …).
    pub write_failures: u64,
    /// Old recordings removed to stay within `max_files` and `max_bytes`.
    pub files_removed: u64,
    /// Bytes of recordings in the directory after the last write.
    pub bytes_on_disk: u64,
    /// Samples that fell out of the rings before a window closed (`max_input_hz` too low for
    /// the inputs): the recordings of those windows start later than `pre_s`; and verdicts the
    /// daemon's tap could not hold (more than 16 completed in one pass, a long catch-up), which
    /// the recordings lack.
    pub ring_overwrites: u64,
}

/// Values of [`HeadingStatus::ambiguous_reason`]: why an attribution is `source-ambiguous`.
pub mod ambiguous {
    /// Not ambiguous (or no attribution).
    pub const NONE: u32 = 0;
    /// All three pairs disagree: more than one source is wrong, or the robot was moved.
    pub const ALL_DISAGREE: u32 = 1;
    /// Some pairs disagree, but no source is the odd one out by a clear margin.
    pub const NONE_STANDS_OUT: u32 = 2;
    /// The interval the fault fired on had no gyro coverage, and no heading evidence yet.
    pub const NO_GYRO: u32 = 3;
    /// A source would be named, but a gyro bias within the estimate's uncertainty (three
    /// standard deviations) would name another or none: the bias has not settled since the start.
    pub const BIAS_NOT_SETTLED: u32 = 4;

    /// Every value with its name.
    pub const NAMES: [(u32, &str); 5] = [
        (NONE, "none"),
        (ALL_DISAGREE, "all three pairs disagree"),
        (NONE_STANDS_OUT, "no source stands out"),
        (NO_GYRO, "no gyro evidence"),
        (BIAS_NOT_SETTLED, "gyro bias not settled"),
    ];

    /// The name of a value (`unknown` for any other).
    pub fn name(v: u32) -> &'static str {
        NAMES
            .iter()
            .find(|(k, _)| *k == v)
            .map_or("unknown", |(_, n)| n)
    }
}

/// Indices of the pairwise heading residuals in [`HeadingStatus`].
pub mod pair {
    /// Encoders − gyro.
    pub const ENCODERS_GYRO: usize = 0;
    /// Localization − gyro.
    pub const LOCALIZATION_GYRO: usize = 1;
    /// Encoders − localization.
    pub const ENCODERS_LOCALIZATION: usize = 2;
    /// Their names, in index order.
    pub const NAMES: [&str; 3] = [
        "encoders-gyro",
        "localization-gyro",
        "encoders-localization",
    ];
}

/// `"faultmon.HeadingStatus.v1"` on `faultmon/heading` (160 bytes): the third source's
/// diagnostics, published right after each [`Status`] (same `stamp_ns`, `status_seq` = its
/// `seq`) — whether an IMU is configured, its rate and counters, the gyro bias estimate, the
/// three pairwise statistics, and the attribution of the latched fault.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.HeadingStatus.v1")
)]
#[repr(C)]
pub struct HeadingStatus {
    /// The [`Status::stamp_ns`] this belongs to.
    pub stamp_ns: u64,
    /// The [`Status::seq`] this belongs to.
    pub status_seq: u64,
    /// 1 when `[imu]` is configured, else 0 (then every other field is 0).
    pub configured: u32,
    /// The bias estimate is frozen (a fault or a warning since the last reset) = 1.
    pub bias_frozen: u32,
    /// The gyro's z bias as estimated online (rad/s, in the robot frame after `imu.gyro_scale`).
    pub gyro_bias_rad_s: f64,
    /// `imu.gyro_scale` in force.
    pub gyro_scale: f64,
    /// IMU samples per second over the last status interval.
    pub imu_rate_hz: f64,
    /// The pairwise CUSUM statistic max(S⁺, S⁻) divided by its threshold, per [`pair`]
    /// (1.0 = alarm level; 0 with no evidence).
    pub pair_score: [f64; 3],
    /// The newest interval's pairwise heading residuals (rad), per [`pair`].
    pub pair_residual: [f64; 3],
    /// Each pair's sum over the attribution window in standard deviations of normal driving,
    /// per [`pair`] (what the attribution reads).
    pub pair_z: [f64; 3],
    /// The latched fault's attribution: [`cause`] `SOURCE_*` bits (0: none).
    pub attribution: u32,
    /// See [`ambiguous`].
    pub ambiguous_reason: u32,
    /// IMU samples accepted.
    pub imu_accepted: u64,
    /// IMU samples rejected (stamp, seq, values, flags, future), core and wire checks together.
    pub imu_rejected: u64,
    /// IMU samples lost (seq gaps).
    pub imu_lost: u64,
    /// Observations evaluated without the gyro (the IMU did not cover the interval in time).
    pub intervals_without_gyro: u64,
}

/// `"faultmon.GyroBiasStatus.v1"` on `faultmon/heading/bias` (the heading service's name +
/// `/bias`; 48 bytes), published right after each [`HeadingStatus`] (same `stamp_ns`,
/// `status_seq`): the gyro bias estimate with its uncertainty, and whether it has settled. A
/// service of its own beside the heading service, whose layout stays as it is.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.GyroBiasStatus.v1")
)]
#[repr(C)]
pub struct GyroBiasStatus {
    /// The [`Status::stamp_ns`] this belongs to.
    pub stamp_ns: u64,
    /// The [`Status::seq`] this belongs to.
    pub status_seq: u64,
    /// 1 when `[imu]` is configured, else 0 (then every other field is 0).
    pub configured: u32,
    /// 1 once the bias has settled since the start: three standard deviations of it move neither
    /// gyro pair's window sum by more than one standard deviation of normal driving. Before it,
    /// an attribution a bias in that band would change is [`ambiguous::BIAS_NOT_SETTLED`].
    pub settled: u32,
    /// The online estimate (rad/s; the same as [`HeadingStatus::gyro_bias_rad_s`]).
    pub bias_rad_s: f64,
    /// Its standard deviation (rad/s): `imu.gyro_bias_std_rad_s` at the start, shrinking as the
    /// bias is learnt.
    pub bias_std_rad_s: f64,
    /// Seconds from the first interval with the gyro until the bias settled; −1 until then.
    pub settled_after_s: f64,
}

/// Bits of [`RosStatus::flags`].
pub mod ros_flag {
    /// The adapter's lock says motion is allowed now.
    pub const MOTION_ALLOWED: u32 = 1 << 0;
    /// The stop path passed its last check (twist_mux's parameters and the base's one writer).
    pub const ARMED: u32 = 1 << 1;
    /// `ros.adapter.require_armed`: motion is not allowed while the stop path is not armed.
    pub const ARM_REQUIRED: u32 = 1 << 2;
    /// After a reset, motion is held until every command input has been quiet for `rearm_ms`.
    pub const REARM_HOLD: u32 = 1 << 3;
    /// A stop is running: motion was disallowed and a wheel still turns.
    pub const STOPPING: u32 = 1 << 4;
    /// The running stop is past `ros.adapter.stop_timeout_s`.
    pub const STOP_OVERDUE: u32 = 1 << 5;
    /// A quantity (a wheel, the pose, a transform, the IMU) has more than one writer.
    pub const INPUT_CONFLICT: u32 = 1 << 6;
    /// Another participant writes a topic only the adapter may write (the lock, the stop topic,
    /// the reset's reply).
    pub const FOREIGN_WRITER: u32 = 1 << 7;
    /// `ros.adapter.reset = "unauthenticated"`: any participant may ask for a reset.
    pub const RESET_UNAUTHENTICATED: u32 = 1 << 8;
    /// The adapter hears its own lock back (its DDS works).
    pub const HEARS_ITSELF: u32 = 1 << 9;
    /// Names, in bit order.
    pub const NAMES: [(u32, &str); 10] = [
        (MOTION_ALLOWED, "motion-allowed"),
        (ARMED, "armed"),
        (ARM_REQUIRED, "arm-required"),
        (REARM_HOLD, "rearm-hold"),
        (STOPPING, "stopping"),
        (STOP_OVERDUE, "stop-overdue"),
        (INPUT_CONFLICT, "input-conflict"),
        (FOREIGN_WRITER, "foreign-writer"),
        (RESET_UNAUTHENTICATED, "reset-unauthenticated"),
        (HEARS_ITSELF, "hears-itself"),
    ];

    /// The names of the bits set in `f`, joined by `sep` ("none" when none is).
    pub fn names(f: u32, sep: &str) -> String {
        crate::bit_names(&NAMES, f, sep)
    }
}

/// Values of [`RosStatus::last_reset_outcome`].
pub mod ros_reset {
    /// No reset request over ROS 2 since the adapter started.
    pub const NONE: u32 = 0;
    /// Refused by the adapter (resets disabled, the robot not standing still, a conflict).
    pub const REFUSED: u32 = 1;
    /// Passed to the daemon; its answer is pending.
    pub const ASKED: u32 = 2;
    /// The daemon confirmed it.
    pub const CONFIRMED: u32 = 3;
    /// Passed to the daemon, which did not confirm it in time.
    pub const UNCONFIRMED: u32 = 4;
    /// Names, by value.
    pub const NAMES: [&str; 5] = ["none", "refused", "asked", "confirmed", "unconfirmed"];
}

/// Bytes of [`RosStatus::problem`].
pub const ROS_PROBLEM_BYTES: usize = 256;

/// `"faultmon.RosStatus.v1"` on the status service's name + `/ros` (`faultmon/status/ros`, 360
/// bytes): what `faultmon-ros` knows of the ROS 2 side — the stop path (armed, re-arm, every
/// stop measured), resets asked for over ROS 2 and by whom, the graph's problems. Published by
/// the adapter (not the daemon) on every change and at its diagnostics period; the daemon's
/// flight recorder keeps each one in the black box, `faultmon-top` shows the newest. Nothing
/// on the robot's safety path reads it: the lock and the daemon's state decide motion.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("faultmon.RosStatus.v1")
)]
#[repr(C)]
pub struct RosStatus {
    /// When published (CLOCK_MONOTONIC ns, the adapter's clock).
    pub stamp_ns: u64,
    /// Increments by one per publication.
    pub seq: u64,
    /// [`ros_flag`] bits.
    pub flags: u32,
    /// The newest ROS 2 reset request's outcome, a [`ros_reset`] value.
    pub last_reset_outcome: u32,
    /// When the running (or the last completed) stop began: the first state that disallowed
    /// motion (ns; 0: no stop yet).
    pub stop_started_ns: u64,
    /// The last completed stop: from its start to the first wheel sample with every wheel
    /// below `ros.adapter.stop_speed_rad_s` (s; NaN: none yet).
    pub last_stop_time_s: f64,
    /// What the wheels rolled during the last completed stop (m, mean over the wheels; NaN:
    /// none yet).
    pub last_stop_distance_m: f64,
    /// Stops completed since the adapter started.
    pub stops: u64,
    /// Stops not complete within `ros.adapter.stop_timeout_s`.
    pub stops_overdue: u64,
    /// Reset requests over ROS 2 since the adapter started (each counted, even beyond the log's
    /// rate limit).
    pub resets_requested: u64,
    /// Of those, the ones the daemon confirmed.
    pub resets_confirmed: u64,
    /// When the newest request arrived (ns; 0: none).
    pub last_reset_at_ns: u64,
    /// The newest request's caller: the DDS GUID of its writer (16 bytes, zero: none).
    pub last_reset_caller: [u8; 16],
    /// The first problem `/diagnostics` names (ERROR, else WARN), UTF-8, NUL-padded, cut at a
    /// character boundary; empty: none.
    pub problem: [u8; ROS_PROBLEM_BYTES],
}

impl Default for RosStatus {
    fn default() -> RosStatus {
        RosStatus {
            stamp_ns: 0,
            seq: 0,
            flags: 0,
            last_reset_outcome: ros_reset::NONE,
            stop_started_ns: 0,
            last_stop_time_s: f64::NAN,
            last_stop_distance_m: f64::NAN,
            stops: 0,
            stops_overdue: 0,
            resets_requested: 0,
            resets_confirmed: 0,
            last_reset_at_ns: 0,
            last_reset_caller: [0; 16],
            problem: [0; ROS_PROBLEM_BYTES],
        }
    }
}

impl RosStatus {
    /// Sets [`RosStatus::problem`] to `text`, cut at a character boundary to fit.
    pub fn set_problem(&mut self, text: &str) {
        let mut n = text.len().min(ROS_PROBLEM_BYTES);
        while !text.is_char_boundary(n) {
            n -= 1;
        }
        self.problem = [0; ROS_PROBLEM_BYTES];
        self.problem[..n].copy_from_slice(&text.as_bytes()[..n]);
    }

    /// [`RosStatus::problem`] as text (what a foreign writer put there may not be UTF-8: the
    /// valid prefix).
    pub fn problem(&self) -> &str {
        let n = self
            .problem
            .iter()
            .position(|b| *b == 0)
            .unwrap_or(ROS_PROBLEM_BYTES);
        match core::str::from_utf8(&self.problem[..n]) {
            Ok(s) => s,
            Err(e) => core::str::from_utf8(&self.problem[..e.valid_up_to()]).unwrap_or(""),
        }
    }

    /// The caller's GUID as DDS tools print it, `01020304.05060708.090a0b0c.0d0e0f10` (the
    /// prefix in three words, then the entity; empty: none).
    pub fn last_reset_caller_text(&self) -> String {
        if self.last_reset_caller == [0; 16] {
            return String::new();
        }
        let mut t = String::with_capacity(35);
        for (i, b) in self.last_reset_caller.iter().enumerate() {
            if i > 0 && i % 4 == 0 {
                t.push('.');
            }
            t.push_str(&format!("{b:02x}"));
        }
        t
    }
}

const _: () = assert!(core::mem::size_of::<ImuSample>() == 72);
const _: () = assert!(core::mem::size_of::<RosStatus>() == 360);
const _: () = assert!(core::mem::size_of::<GyroBiasStatus>() == 48);
const _: () = assert!(core::mem::size_of::<HeadingStatus>() == 160);
const _: () = assert!(core::mem::size_of::<RecorderStatus>() == 72);
const _: () = assert!(core::mem::size_of::<EncoderSample>() == 88);
const _: () = assert!(core::mem::size_of::<PoseSample>() == 48);
const _: () = assert!(core::mem::size_of::<SafetyState>() == 40);
const _: () = assert!(core::mem::size_of::<ResetRequest>() == 16);
const _: () = assert!(core::mem::size_of::<Status>() == 480);
const _: () = assert!(core::mem::size_of::<Telemetry>() == 496);
