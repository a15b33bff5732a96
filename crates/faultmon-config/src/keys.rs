//! Every config key, once: its unit, default, allowed values, whether the daemon takes a change
//! on SIGHUP, and one line of what it means.
//!
//! This table is the definition the rest is held to. The daemon's reload decides from
//! [`Key::takes`] alone ([`restart_key`]); `crates/faultmon-config/tests/keys.rs` checks, on
//! every run, that
//! - the raw layer's defaults are the table's (every key, every section);
//! - validation refuses each bound's outside and accepts its inside (each range probed at both
//!   ends, so a literal in `validate/` and the table cannot disagree);
//! - every key of a file the parser accepts is in the table, and every key of the table is in
//!   `config/faultmon.toml`, with a facts line (`#: unit · allowed · default · takes`) written
//!   from the table;
//! - the key reference in `docs/configuration.md` and the SIGHUP list in `docs/contract.md` are
//!   the table's (`FAULTMON_WRITE_DOCS=1` rewrites the facts lines and both lists).

use crate::raw::RawConfig;

/// What a change of the key does to a running daemon on SIGHUP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Takes {
    /// Applied at once.
    Live,
    /// Refused, naming the key; the old config stays in force until a restart.
    Restart,
    /// Not read by the daemon (the ROS 2 adapter and the lab tools read it at their start).
    NotDaemon,
}

/// The key's value when the file does not set it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Given {
    /// This TOML literal.
    Value(&'static str),
    /// None: the file must set it (for the geometries that use it).
    Required,
    /// None, and absent means what [`Key::doc`] says.
    Unset,
}

/// What the validation accepts. Numeric bounds apply to every element of an array.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Allowed {
    /// A number between `min` and `max` (`*_open`: the bound itself is refused); an infinite
    /// `max` means any finite number.
    Number {
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
        /// `min` itself refused.
        min_open: bool,
        /// `max` itself refused.
        max_open: bool,
    },
    /// An integer between `min` and `max`, both included.
    Integer {
        /// Lower bound.
        min: i64,
        /// Upper bound.
        max: i64,
    },
    /// One of these strings.
    OneOf(&'static [&'static str]),
    /// `true` or `false`.
    Flag,
    /// A value described in words (names, paths, lists).
    Text(&'static str),
}

/// One config key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// The dotted path, as errors name it: `section.key`.
    pub name: &'static str,
    /// The unit of a number ("" for none).
    pub unit: &'static str,
    /// The default.
    pub default: Given,
    /// The allowed values on their own.
    pub allowed: Allowed,
    /// A bound that depends on another key ("" when none).
    pub also: &'static str,
    /// What SIGHUP does with a change.
    pub takes: Takes,
    /// One line: what the key means.
    pub doc: &'static str,
}

impl Key {
    const fn also(mut self, also: &'static str) -> Key {
        self.also = also;
        self
    }

    /// The section the key lives in (`daemon`, `detectors.wheel`, …).
    pub fn section(&self) -> &'static str {
        self.name.rsplit_once('.').map_or("", |(s, _)| s)
    }

    /// The key's own name inside its section.
    pub fn leaf(&self) -> &'static str {
        self.name.rsplit_once('.').map_or(self.name, |(_, l)| l)
    }

    /// The allowed values in words, the dependent bound included.
    pub fn allowed_text(&self) -> String {
        let own = match self.allowed {
            Allowed::Number {
                min,
                max,
                min_open,
                max_open,
            } => {
                let lo = format!("{} {}", if min_open { ">" } else { "≥" }, num(min));
                if max.is_infinite() {
                    format!("{lo}, finite")
                } else {
                    format!("{lo} and {} {}", if max_open { "<" } else { "≤" }, num(max))
                }
            }
            Allowed::Integer { min, max } if max == i64::MAX => format!("integer ≥ {min}"),
            Allowed::Integer { min, max } => format!("integer {min} to {max}"),
            Allowed::OneOf(names) => names
                .iter()
                .map(|n| format!("\"{n}\""))
                .collect::<Vec<_>>()
                .join(" | "),
            Allowed::Flag => "true | false".to_string(),
            Allowed::Text(t) => t.to_string(),
        };
        if self.also.is_empty() {
            own
        } else {
            format!("{own}; {}", self.also)
        }
    }

    /// The default in words: the literal, `required` or `unset`.
    pub fn default_text(&self) -> &'static str {
        match self.default {
            Given::Value(v) => v,
            Given::Required => "required",
            Given::Unset => "unset",
        }
    }

    /// What SIGHUP does, in the words the config file and the docs use.
    pub fn takes_text(&self) -> &'static str {
        match self.takes {
            Takes::Live => "live",
            Takes::Restart => "restart",
            Takes::NotDaemon => "not the daemon's",
        }
    }

    /// The facts line `config/faultmon.toml` carries above the key.
    pub fn facts_line(&self) -> String {
        let mut parts = Vec::with_capacity(4);
        if !self.unit.is_empty() {
            parts.push(self.unit.to_string());
        }
        parts.push(self.allowed_text());
        parts.push(format!("default {}", self.default_text()));
        parts.push(self.takes_text().to_string());
        format!("#: {}", parts.join(" · "))
    }
}

/// A bound as people write it: 10000, 0.05, 1e-12.
fn num(v: f64) -> String {
    if v != 0.0 && v.abs() < 1e-3 {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

const fn key(
    name: &'static str,
    unit: &'static str,
    default: Given,
    allowed: Allowed,
    takes: Takes,
    doc: &'static str,
) -> Key {
    Key {
        name,
        unit,
        default,
        allowed,
        also: "",
        takes,
        doc,
    }
}

const fn v(literal: &'static str) -> Given {
    Given::Value(literal)
}
/// (0, max].
const fn above0(max: f64) -> Allowed {
    Allowed::Number {
        min: 0.0,
        max,
        min_open: true,
        max_open: false,
    }
}
/// [min, max].
const fn between(min: f64, max: f64) -> Allowed {
    Allowed::Number {
        min,
        max,
        min_open: false,
        max_open: false,
    }
}
/// (0, 1).
const FRACTION: Allowed = Allowed::Number {
    min: 0.0,
    max: 1.0,
    min_open: true,
    max_open: true,
};
/// [1e-15, 1): an alarm probability (below it no realistic P ever falls).
const PROBABILITY: Allowed = Allowed::Number {
    min: 1e-15,
    max: 1.0,
    min_open: false,
    max_open: true,
};
/// Finite and at least this (a spread below which the statistic underflows).
const fn at_least(min: f64) -> Allowed {
    Allowed::Number {
        min,
        max: f64::INFINITY,
        min_open: false,
        max_open: true,
    }
}
const fn count(min: i64, max: i64) -> Allowed {
    Allowed::Integer { min, max }
}
const SERVICE: Allowed = Allowed::Text("an iceoryx2 service name: 1 to 200 printable characters");
const ROS_NAME: Allowed =
    Allowed::Text("an absolute ROS 2 name: /a/b, each part letters, digits and _");
const NONEMPTY: Allowed = Allowed::Text("a non-empty name");
const ENDPOINTS: Allowed =
    Allowed::Text("a list of zenoh endpoints: tcp/HOST:PORT or tls/HOST:PORT");
const ABS_OR_EMPTY: Allowed = Allowed::Text("empty, or an absolute path");

use Given::{Required, Unset};
use Takes::{Live, NotDaemon, Restart};

/// Every key, section by section in the order of `config/faultmon.toml`.
#[rustfmt::skip]
pub const KEYS: &[Key] = &[
    // [robot]
    key("robot.geometry", "", Required, Allowed::OneOf(&["omni4", "mecanum4", "differential", "custom"]), Restart,
        "Wheel layout; a wrong geometry must not pass silently, so it has no default."),
    key("robot.name", "", v("\"\""), Allowed::Text("empty (the host's name), or 1 to 64 letters, digits, - and _"), Restart,
        "The robot's name in the fleet: zenoh keys, /diagnostics' hardware_id, the recordings' metadata."),
    key("robot.wheel_radius_m", "m", Required, above0(2.0), Restart,
        "Rolling radius of every wheel (presets only)."),
    key("robot.half_length_m", "m", Required, above0(10.0), Restart,
        "Centre to the front/back wheel line (omni4 and mecanum4 only)."),
    key("robot.half_width_m", "m", Required, above0(10.0), Restart,
        "Centre to the left/right wheel line; differential: half the track (presets only)."),
    key("robot.lateral_constrained", "", Unset, Allowed::Flag, Restart,
        "custom only: solve for (dx, dθ) and set dy = 0, for wheels that cannot slide sideways (unset: false)."),
    key("robot.wheels", "", Unset, Allowed::Text("custom only: one [[robot.wheels]] table per wheel, in position_rad order"), Restart,
        "custom only: each wheel's name, x_m, y_m, heading_deg, roller_deg and radius_m."),
    // [alignment]
    key("alignment.max_pose_interval_ms", "ms", v("500.0"), above0(10_000.0), Live,
        "Longest pose interval that yields an observation; a longer one is rejected, never guessed across."),
    key("alignment.max_encoder_gap_ms", "ms", v("100.0"), above0(10_000.0), Live,
        "Longest gap between two encoder samples inside an interval."),
    key("alignment.repeat_hold_ms", "ms", v("300.0"), above0(10_000.0), Live,
        "An exactly repeated pose merges into the next interval until it has been held this long.")
        .also("≤ alignment.max_pose_interval_ms"),
    key("alignment.max_wheel_rate_rad_s", "rad/s", v("200.0"), above0(10_000.0), Live,
        "Fastest plausible wheel rate; a faster step is an invalid sample."),
    key("alignment.encoder_history", "samples", v("4096"), count(16, 1_000_000), Restart,
        "Encoder samples kept to cover the pose latency plus one interval."),
    key("alignment.pose_queue", "poses", v("64"), count(1, 4096), Restart,
        "Poses that may wait for the encoders to catch up."),
    // [detectors]
    key("detectors.active", "", v("[\"cusum\", \"wheel\", \"wheel-seq\"]"),
        Allowed::Text("a non-empty list of \"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\", \"heading\", each once"), Live,
        "Detectors whose alarm is a fault; all run and are reported."),
    key("detectors.warn_fraction", "", v("0.7"), above0(1.0), Live,
        "The advisory warning bit is set once an active detector has passed this fraction of its threshold."),
    key("detectors.band.mu_minus", "m, m, rad", v("[-0.001, -0.001, -0.001]"), between(-1000.0, 1000.0), Live,
        "Lower end of the acceptable mean residual per observation, per dimension.")
        .also("< detectors.band.mu_plus"),
    key("detectors.band.mu_plus", "m, m, rad", v("[0.001, 0.001, 0.001]"), between(-1000.0, 1000.0), Live,
        "Upper end of the acceptable mean residual per observation, per dimension.")
        .also("> detectors.band.mu_minus"),
    key("detectors.paper.sigma2", "m², m², rad²", v("[0.001, 0.001, 0.001]"), at_least(1e-12), Live,
        "σ² of one observation, per dimension."),
    key("detectors.paper.p_thresh", "", v("[0.01, 0.01, 0.01]"), PROBABILITY, Live,
        "The paper's test: a fault when P(μ− ≤ μ ≤ μ+) falls below this, per dimension."),
    key("detectors.window.window_s", "s", v("5.0"), between(0.5, 600.0), Live,
        "Length of the sliding window (at most 4096 observations are held)."),
    key("detectors.window.sum_std", "m, m, rad", v("[0.0234, 0.0251, 0.0095]"), at_least(1e-12), Live,
        "Standard deviation of one window's sum in normal driving, per dimension."),
    key("detectors.window.p_thresh", "", v("[4.6e-6, 4.6e-6, 4.6e-6]"), PROBABILITY, Live,
        "The window test: a fault when the window's P falls below this, per dimension."),
    key("detectors.cusum.threshold", "m, m, rad", v("[0.173, 0.167, 0.069]"), at_least(1e-12), Live,
        "CUSUM alarm threshold h per dimension."),
    key("detectors.cusum.reference_interval_s", "s", v("0.1"), between(0.001, 10.0), Live,
        "The pose interval the band μ± holds for; shorter intervals are allowed μ±·Δt/T."),
    key("detectors.wheel.chunk_s", "s", v("1.0"), between(0.05, 60.0), Live,
        "Per-wheel residuals are summed over chunks this long."),
    key("detectors.wheel.window_chunks", "chunks", v("10"), count(2, 1000), Restart,
        "The scale error is regressed over this many chunks."),
    key("detectors.wheel.margin", "", v("0.05"), FRACTION, Live,
        "A scale error within ±margin is normal (0.05: 5 % of the wheel's travel)."),
    key("detectors.wheel.z", "", v("4.83"), between(1e-6, 100.0), Live,
        "A fault when the scale error lies this many standard errors beyond the margin."),
    key("detectors.wheel.min_travel_m", "m", v("0.53"), between(0.0, 100.0), Live,
        "No verdict until the window holds this much wheel travel."),
    key("detectors.wheel.seq_margin", "", v("0.01"), FRACTION, Live,
        "The sequential wheel test: a scale error within ±seq_margin is normal."),
    key("detectors.wheel.seq_noise_m", "m", v("0.0266"), between(1e-6, 10.0), Live,
        "The sequential wheel test: one chunk's residual noise along the wheel's travel."),
    key("detectors.wheel.seq_min_eps", "", v("0.1"), FRACTION, Live,
        "The sequential wheel test: the smallest scale error it is built to find.")
        .also("> detectors.wheel.seq_margin"),
    key("detectors.wheel.seq_threshold", "", v("14.9"), between(1e-6, 1000.0), Live,
        "The sequential wheel test: alarm threshold of its log-likelihood ratio."),
    // [detectors.attribution]
    key("detectors.attribution.z", "", v("3.0"), above0(100.0), Live,
        "A heading pair disagrees when its window sum is this many standard deviations from normal (with [imu])."),
    key("detectors.attribution.margin", "", v("3.0"), above0(100.0), Live,
        "The runner-up source's fit must be this many standard deviations worse for a source to be named."),
    key("detectors.attribution.persist", "verdicts", v("3"), count(1, 1000), Live,
        "A source is settled when it has been named on this many fault verdicts in a row."),
    key("detectors.attribution.jump_z", "", v("6.0"), above0(1000.0), Live,
        "An interval's x or y residual beyond this many σ is a jump no wheel can make: the localization's."),
    key("detectors.attribution.consistency_noise_m", "m", v("0.0"), Allowed::Text("0 (off) or ≥ 1e-6 and ≤ 10"), Live,
        "One chunk's standard deviation of the wheels' travel no rigid motion explains (more wheels than freedoms); 0: unread."),
    // [daemon]
    key("daemon.iceoryx2_config", "", Unset, Allowed::Text("a path: the iceoryx2 config every robot process shares"), Restart,
        "Unset: iceoryx2's own lookup."),
    key("daemon.iceoryx2_root_path", "", Unset, Allowed::Text("an absolute path"), Restart,
        "Overrides global.root-path of the iceoryx2 config."),
    key("daemon.iceoryx2_prefix", "", Unset, Allowed::Text("1 to 64 characters of [A-Za-z0-9_.-]"), Restart,
        "Overrides global.prefix of the iceoryx2 config."),
    key("daemon.node_name", "", v("\"faultmon\""), SERVICE, Restart, "The daemon's iceoryx2 node name."),
    key("daemon.service_prefix", "", v("\"faultmon\""), Allowed::Text("a service name without a leading or trailing /: 1 to 187 printable characters"), Restart,
        "The daemon's own services are <prefix>/safety, /reset, /status, /telemetry, /recorder, /heading."),
    key("daemon.encoder_service", "", v("\"robot/encoders\""), SERVICE, Restart, "Encoder samples come on this service."),
    key("daemon.pose_service", "", v("\"robot/pose\""), SERVICE, Restart, "Pose samples come on this service."),
    key("daemon.encoder_deadline_ms", "ms", v("100.0"), between(1.0, 60_000.0), Live,
        "Encoders silent or invalid this long make the state STALE."),
    key("daemon.pose_deadline_ms", "ms", v("500.0"), between(1.0, 60_000.0), Live,
        "Poses silent or invalid this long make the state STALE."),
    key("daemon.observation_deadline_ms", "ms", v("1000.0"), between(1.0, 60_000.0), Live,
        "While both inputs flow, an observation must complete this often, else STALE (no-evidence).")
        .also("≥ alignment.max_pose_interval_ms"),
    key("daemon.evidence_floor", "", v("0.5"), between(0.05, 0.9), Live,
        "The observed intervals must cover this fraction of observation_deadline_ms, else STALE."),
    key("daemon.state_file", "", v("\"\""), ABS_OR_EMPTY, Restart,
        "Where a latched FAULT is persisted (empty: $STATE_DIRECTORY/latch)."),
    key("daemon.restart_interlock", "", v("false"), Allowed::Flag, Restart,
        "true: every start is FAULT (restart-interlock) until a reset."),
    key("daemon.heartbeat_ms", "ms", v("20.0"), between(1.0, 1000.0), Restart,
        "The safety state is republished, and every input read, at least this often."),
    key("daemon.busy_poll", "", v("false"), Allowed::Flag, Restart,
        "true: spin instead of waiting (a core of its own, for the lowest latency)."),
    key("daemon.status_ms", "ms", v("100.0"), between(50.0, 60_000.0), Live,
        "Diagnostics are published this often."),
    key("daemon.stale_latches", "", v("false"), Allowed::Flag, Live,
        "true: STALE latches like FAULT until a reset."),
    key("daemon.max_future_ms", "ms", v("50.0"), above0(60_000.0), Live,
        "A sample stamped further in the future than this is rejected."),
    key("daemon.reset_max_age_ms", "ms", v("5000.0"), above0(3_600_000.0), Live,
        "A reset request older than this is ignored."),
    key("daemon.reset_ack_ms", "ms", v("500.0"), between(1.0, 60_000.0), Live,
        "A reset is acknowledged within this."),
    key("daemon.input_buffer", "samples", v("256"), count(1, 65_536), Restart,
        "Each input's subscriber buffer."),
    // [imu]
    key("imu.service", "", v("\"robot/imu\""), Allowed::Text("an iceoryx2 service name, or empty for no IMU"), Restart,
        "IMU samples come on this service (the [imu] section absent: no IMU)."),
    key("imu.deadline_ms", "ms", v("100.0"), between(1.0, 60_000.0), Live, "The IMU silent or invalid this long makes the state STALE."),
    key("imu.max_gap_ms", "ms", v("100.0"), above0(10_000.0), Live, "A longer step between two IMU samples is a gap, not integrated across."),
    key("imu.max_wait_ms", "ms", v("200.0"), above0(10_000.0), Live,
        "An observation waits at most this long (arrival time) for the gyro to cover it; within it the verdicts do not depend on arrival.")
        .also("≤ alignment.max_pose_interval_ms"),
    key("imu.max_rate_rad_s", "rad/s", v("35.0"), above0(1000.0), Live, "|ω| beyond this on any axis: the sample is rejected."),
    key("imu.history", "samples", v("4096"), count(16, 1_000_000), Restart, "IMU samples held for the interval lookups."),
    key("imu.gyro_scale", "", v("1.0"), between(0.1, 10.0), Live, "The gyro's yaw rate × this = the robot's yaw rate."),
    key("imu.gyro_bias_rad_s", "rad/s", v("0.0"), between(-1.0, 1.0), Live, "The bias the online estimate starts from.")
        .also("|value| ≤ imu.bias_limit_rad_s"),
    key("imu.gyro_bias_std_rad_s", "rad/s", v("0.005"), between(0.0, 1.0), Live,
        "How far the true bias may be from gyro_bias_rad_s at a start (one standard deviation).")
        .also("≤ imu.bias_limit_rad_s"),
    key("imu.bias_limit_rad_s", "rad/s", v("0.02"), above0(1.0), Live, "The online bias estimate stays within ± this."),
    key("imu.gyro_noise_density", "rad/s/√Hz", v("0.001"), above0(1.0), Live, "The gyro's rate noise density standing still."),
    key("imu.bias_tau_still_s", "s", v("30.0"), above0(86_400.0), Live, "The longest memory of the bias estimate while standing still."),
    key("imu.bias_tau_moving_s", "s", v("120.0"), above0(86_400.0), Live,
        "Time constant of the bias estimate from the encoder–gyro residual while driving."),
    key("imu.still_travel_m", "m", v("0.0001"), above0(1.0), Live, "Every wheel travelled less than this over an interval: standing still."),
    key("imu.wheel_yaw_ratio", "", v("1.0"), between(0.5, 2.0), Live, "The wheel test's heading channel: the encoders' yaw over the gyro's."),
    key("imu.wheel_heading_noise_rad", "rad", v("0.0"), between(1e-6, 10.0), Live,
        "The heading channel's noise: one chunk's standard deviation of θ_enc − ratio·g.")
        .also("or 0 (off)"),
    key("imu.wheel_heading_margin", "", v("0.03"), between(0.0, 0.5), Live, "The heading channel's margin in ε."),
    key("imu.heading.mu_minus", "rad", v("[-0.001, -0.001, -0.001]"), between(-10.0, 10.0), Live,
        "CUSUM allowance, lower end per pair (encoders−gyro, localization−gyro, encoders−localization).")
        .also("< imu.heading.mu_plus"),
    key("imu.heading.mu_plus", "rad", v("[0.001, 0.001, 0.001]"), between(-10.0, 10.0), Live, "CUSUM allowance, upper end per pair.")
        .also("> imu.heading.mu_minus"),
    key("imu.heading.threshold", "rad", v("[0.05, 0.05, 0.069]"), above0(100.0), Live, "CUSUM alarm threshold per pair."),
    key("imu.heading.window_s", "s", v("5.0"), above0(600.0), Live, "The window attribution sums each pair over."),
    key("imu.heading.sum_std", "rad", v("[0.01, 0.02, 0.02]"), above0(100.0), Live,
        "Standard deviation of one window's sum per pair in normal driving."),
    // [realtime]
    key("realtime.lock_memory", "", v("false"), Allowed::Flag, Restart, "Lock all current and future memory (mlockall)."),
    key("realtime.priority", "", v("0"), count(0, 99), Restart,
        "SCHED_FIFO priority of the monitor thread; 0 leaves the default scheduler."),
    key("realtime.cpu_affinity", "", v("[]"), count(0, 1023), Restart, "CPUs the monitor thread may run on; empty: any."),
    key("realtime.required", "", v("false"), Allowed::Flag, Restart,
        "Failing to obtain any of the above is an error (exit 70) instead of a warning."),
    // [recorder]
    key("recorder.enabled", "", v("false"), Allowed::Flag, Restart,
        "Write a recording at every transition into FAULT or STALE and at every reset."),
    key("recorder.directory", "", v("\"\""), ABS_OR_EMPTY, Restart, "Where (empty: $STATE_DIRECTORY/recordings)."),
    key("recorder.pre_s", "s", v("30.0"), above0(600.0), Restart, "Seconds kept before the transition."),
    key("recorder.post_s", "s", v("5.0"), between(0.0, 60.0), Restart, "Seconds recorded after it."),
    key("recorder.max_files", "", v("100"), count(1, 100_000), Restart, "At most this many recordings are kept (the oldest go first)."),
    key("recorder.max_bytes", "bytes", v("1073741824"), count(4096, i64::MAX), Restart, "At most this many bytes of recordings are kept."),
    key("recorder.max_input_hz", "Hz", v("200.0"), above0(10_000.0), Restart,
        "The rings are sized for this many samples per second of each input.")
        .also("(pre_s + post_s) × max_input_hz ≤ 200000"),
    // [ros]
    key("ros.joint_states_topic", "", v("\"/joint_states\""), NONEMPTY, NotDaemon, "sensor_msgs/msg/JointState topic of the wheels."),
    key("ros.pose_topic", "", v("\"/amcl_pose\""), NONEMPTY, NotDaemon,
        "The localization: a PoseWithCovarianceStamped, PoseStamped or Odometry topic, or /tf."),
    key("ros.tf_static_topic", "", v("\"/tf_static\""), NONEMPTY, NotDaemon, "With pose_topic = \"/tf\": the static transforms' topic."),
    key("ros.map_frame", "", v("\"map\""), NONEMPTY, NotDaemon, "With /tf: the fixed frame of the localization."),
    key("ros.base_frame", "", v("\"base_link\""), NONEMPTY, NotDaemon, "With /tf: the robot's base frame."),
    key("ros.odom_topic", "", v("\"/odom\""), NONEMPTY, NotDaemon, "nav_msgs/msg/Odometry of the base controller, for calibrate."),
    key("ros.imu_topic", "", v("\"/imu/data\""), NONEMPTY, NotDaemon, "sensor_msgs/msg/Imu, the third source (read when present)."),
    key("ros.adapter.node_name", "", v("\"faultmon\""), Allowed::Text("letters, digits and _, not starting with a digit, at most 100"), NotDaemon,
        "The ROS 2 node's name."),
    key("ros.adapter.namespace", "", v("\"/\""), ROS_NAME, NotDaemon, "The node's namespace."),
    key("ros.adapter.domain_id", "", v("-1"), count(-1, 232), NotDaemon, "The DDS domain; -1: $ROS_DOMAIN_ID, else 0."),
    key("ros.adapter.lock_topic", "", v("\"/faultmon/lock\""), ROS_NAME, NotDaemon, "The twist_mux lock topic (std_msgs/msg/Bool, true = locked)."),
    key("ros.adapter.lock_rate_hz", "Hz", v("50.0"), between(20.0, 1000.0), NotDaemon, "How often the lock is published, besides on every change."),
    key("ros.adapter.diagnostics_topic", "", v("\"/diagnostics\""), ROS_NAME, NotDaemon, "The diagnostics topic."),
    key("ros.adapter.diagnostics_rate_hz", "Hz", v("2.0"), between(0.2, 50.0), NotDaemon,
        "How often diagnostics are published, besides on every change of state."),
    key("ros.adapter.reset_service", "", v("\"/faultmon/reset\""), ROS_NAME, NotDaemon, "The reset service (std_srvs/srv/Trigger)."),
    key("ros.adapter.service_mapping", "", v("\"enhanced\""), Allowed::OneOf(&["enhanced", "cyclone", "basic"]), NotDaemon,
        "How service requests and replies are framed on DDS (enhanced: Fast DDS, Connext; cyclone: Cyclone DDS)."),
    key("ros.adapter.clock_step_ms", "ms", v("50.0"), between(1.0, 10_000.0), NotDaemon,
        "A change of (system − monotonic clock) larger than this is a clock step."),
    key("ros.adapter.use_sim_time", "", v("false"), Allowed::Flag, NotDaemon, "Simulated time is not supported: true is refused.")
        .also("only false"),
    key("ros.adapter.state_timeout_ms", "ms", v("100.0"), between(10.0, 1000.0), NotDaemon,
        "A safety state older than this means the daemon is dead: locked."),
    key("ros.adapter.reset", "", v("\"disabled\""), Allowed::OneOf(&["disabled", "sros2", "unauthenticated"]), NotDaemon,
        "Who may reset over ROS 2.")
        .also("\"sros2\" needs ros.adapter.security_enclave"),
    key("ros.adapter.security_enclave", "", v("\"\""), ABS_OR_EMPTY, NotDaemon,
        "The adapter's SROS2 enclave; empty: no DDS Security."),
    key("ros.adapter.reset_standstill_rad_s", "rad/s", v("0.05"), between(0.001, 1.0), NotDaemon,
        "A ROS 2 reset acts only while every wheel turns slower than this…"),
    key("ros.adapter.reset_standstill_s", "s", v("1.0"), between(0.5, 10.0), NotDaemon, "…for at least this long."),
    key("ros.adapter.stop_topic", "", v("\"/faultmon/cmd_vel_stop\""), ROS_NAME, NotDaemon,
        "While motion is not allowed, a zero velocity command is published here."),
    key("ros.adapter.stop_stamped", "", v("false"), Allowed::Flag, NotDaemon, "The stop command as TwistStamped (twist_mux's use_stamped)."),
    key("ros.adapter.twist_mux_node", "", v("\"/twist_mux\""), ROS_NAME, NotDaemon,
        "The twist_mux node whose parameters say how the stop path is wired."),
    key("ros.adapter.base_command_topic", "", v("\"/cmd_vel\""), ROS_NAME, NotDaemon,
        "twist_mux's output: the base's command topic."),
    key("ros.adapter.require_armed", "", v("true"), Allowed::Flag, NotDaemon, "Motion is allowed only while the stop path is armed."),
    key("ros.adapter.arm_check_s", "s", v("2.0"), between(0.5, 60.0), NotDaemon, "How often the stop path is checked."),
    key("ros.adapter.rearm_ms", "ms", v("1000.0"), between(0.0, 10_000.0), NotDaemon,
        "After a reset, motion stays not allowed until every command input has been zero or silent this long."),
    key("ros.adapter.rearm_inputs", "", v("[]"), Allowed::Text("a list of absolute ROS 2 names"), NotDaemon,
        "Velocity command topics watched for the re-arm besides twist_mux's inputs."),
    key("ros.adapter.stop_speed_rad_s", "rad/s", v("0.05"), between(0.001, 1.0), NotDaemon,
        "A stop is complete once every wheel turns slower than this."),
    key("ros.adapter.stop_timeout_s", "s", v("2.0"), between(0.1, 30.0), NotDaemon, "A stop not complete after this long is an ERROR."),
    key("ros.joints", "", v("{}"), Allowed::Text("a table: wheel = \"joint name\", each wheel a configured one"), NotDaemon,
        "The joint name of each wheel whose joint is named otherwise (unset: the wheels' names)."),
    // [fleet]
    key("fleet.mode", "", v("\"client\""), Allowed::OneOf(&["client", "peer"]), NotDaemon,
        "client: through a router (connect); peer: also directly with other peers."),
    key("fleet.connect", "", v("[]"), ENDPOINTS, NotDaemon, "zenoh endpoints to connect to: the fleet's router."),
    key("fleet.listen", "", v("[]"), ENDPOINTS, NotDaemon, "zenoh endpoints to listen on (peer mode)."),
    key("fleet.multicast_scouting", "", v("false"), Allowed::Flag, NotDaemon, "Find routers and peers by UDP multicast (one LAN)."),
    key("fleet.zenoh_config", "", v("\"\""), ABS_OR_EMPTY, NotDaemon,
        "A zenoh JSON5 config for TLS, credentials and access control; the keys here override its mode, endpoints and scouting."),
    key("fleet.lease_ms", "ms", v("10000"), count(500, 60_000), NotDaemon, "A link silent this long is gone, the robot's liveliness token with it."),
    key("fleet.publish_interval_s", "s", v("1.0"), between(0.1, 60.0), NotDaemon, "The state is published on every change and at least this often."),
    key("fleet.state_timeout_ms", "ms", v("500.0"), between(10.0, 10_000.0), NotDaemon,
        "A safety state older than this means the daemon is dead or hung: NO_MONITOR."),
    key("fleet.max_stop_bytes", "bytes", v("67108864"), count(4096, 1 << 30), NotDaemon, "A recording larger than this is listed, not sent."),
    key("fleet.stop_queries_per_min", "", v("30"), count(1, 600), NotDaemon, "At most this many recordings are sent per minute."),
];

/// A key that no longer exists, and what to write instead. A file that sets one is refused with
/// that text (exit 64): an old config never runs half-read, and its owner learns the new
/// spelling from the refusal.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Removed {
    /// The old dotted name.
    pub name: &'static str,
    /// What to write instead.
    pub instead: &'static str,
}

const OWN_SERVICES_INSTEAD: &str = "the daemon's own services are named from one key now, daemon.service_prefix (default \"faultmon\": faultmon/safety, faultmon/reset, faultmon/status, faultmon/telemetry, faultmon/recorder, faultmon/heading); delete this line, and set service_prefix = \"…\" if yours are not under faultmon/";

/// Every removed key.
pub const REMOVED: &[Removed] = &[
    Removed { name: "daemon.safety_service", instead: OWN_SERVICES_INSTEAD },
    Removed { name: "daemon.reset_service", instead: OWN_SERVICES_INSTEAD },
    Removed { name: "daemon.status_service", instead: OWN_SERVICES_INSTEAD },
    Removed { name: "daemon.telemetry_service", instead: OWN_SERVICES_INSTEAD },
    Removed { name: "daemon.recorder_service", instead: OWN_SERVICES_INSTEAD },
    Removed { name: "daemon.heading_service", instead: OWN_SERVICES_INSTEAD },
    Removed {
        name: "daemon.poll_ms",
        instead: "the loop has one wake-up interval now, daemon.heartbeat_ms: it reads every input at each heartbeat; delete this line (if poll_ms was the shorter, write its value as heartbeat_ms)",
    },
    Removed { name: "imu.attribution_z", instead: "moved: write it as z = … under [detectors.attribution]" },
    Removed { name: "imu.attribution_margin", instead: "moved: write it as margin = … under [detectors.attribution]" },
    Removed { name: "imu.attribution_persist", instead: "moved: write it as persist = … under [detectors.attribution]" },
    Removed { name: "imu.jump_z", instead: "moved: write it as jump_z = … under [detectors.attribution]" },
];

/// The first removed key the file sets, in the table's order.
pub fn removed_in(tree: &toml::Value) -> Option<&'static Removed> {
    REMOVED.iter().find(|r| lookup(tree, r.name).is_some())
}

/// The key of this dotted name.
pub fn find(name: &str) -> Option<&'static Key> {
    KEYS.iter().find(|k| k.name == name)
}

/// The value at a dotted path of a TOML tree.
pub fn lookup<'a>(tree: &'a toml::Value, name: &str) -> Option<&'a toml::Value> {
    name.split('.').try_fold(tree, |t, part| t.get(part))
}

/// The raw config as a TOML tree, with an `[imu]` whose service is empty dropped (it means no
/// IMU, like no section).
fn tree(raw: &RawConfig) -> Option<toml::Value> {
    let mut t = toml::Value::try_from(raw).ok()?;
    let no_imu = lookup(&t, "imu.service").and_then(toml::Value::as_str) == Some("");
    if no_imu {
        if let Some(table) = t.as_table_mut() {
            table.remove("imu");
        }
    }
    Some(t)
}

/// The first key, in the table's order, that needs a restart and differs between `old` and
/// `new` (`None`: every change is live). A config that cannot be printed as TOML counts as
/// changed everywhere: the first restart key is named.
pub fn restart_key(old: &RawConfig, new: &RawConfig) -> Option<&'static str> {
    let (o, n) = (tree(old), tree(new));
    KEYS.iter()
        .filter(|k| k.takes == Takes::Restart)
        .find(|k| match (&o, &n) {
            (Some(o), Some(n)) => lookup(o, k.name) != lookup(n, k.name),
            _ => true,
        })
        .map(|k| k.name)
}
