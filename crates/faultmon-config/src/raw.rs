//! The raw layer: what the file says, with the documented defaults. Unknown keys are refused.

use serde::{Deserialize, Serialize};

/// A per-dimension array must have exactly three elements (x, y, θ): serde's fixed-size array
/// takes the first three of a longer one and drops the rest silently.
fn exactly_three<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v: Vec<f64> = Deserialize::deserialize(d)?;
    <[f64; 3]>::try_from(v.as_slice()).map_err(|_| {
        serde::de::Error::custom(format!(
            "expected exactly 3 numbers (x, y, theta), found {}",
            v.len()
        ))
    })
}

// ---------------------------------------------------------------------------------------------
// Raw layer: what the file says.

/// The file as written; every section optional except `[robot]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// Wheel geometry.
    pub robot: RawRobot,
    /// How the two streams are aligned.
    #[serde(default)]
    pub alignment: RawAlignment,
    /// Detector parameters.
    #[serde(default)]
    pub detectors: RawDetectors,
    /// The daemon: shared-memory domain, services, deadlines.
    #[serde(default)]
    pub daemon: RawDaemon,
    /// Real-time options of the daemon, all off by default.
    #[serde(default)]
    pub realtime: RawRealtime,
    /// The flight recorder: what the daemon saw around every stop, written as MCAP.
    #[serde(default)]
    pub recorder: RawRecorder,
    /// How the lab tools read recordings made by the robot's own stack (rosbag2).
    #[serde(default)]
    pub ros: RawRos,
    /// How `faultmon-fleet` carries the robot's state to the fleet over zenoh.
    #[serde(default)]
    pub fleet: RawFleet,
    /// The old home of `[ros]` (before the live adapter): refused with a message saying what to
    /// write, never half-read.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recording: Option<toml::Table>,
    /// The IMU, the optional third source (absent, or `service = ""`: no IMU).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imu: Option<RawImu>,
}

/// `[imu]`: the gyro as a third redundant source of the heading change.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawImu {
    /// IMU samples (`faultmon.ImuSample.v1`) come on this service; empty: no IMU.
    pub service: String,
    /// The IMU silent or invalid this long makes the state STALE (ms).
    pub deadline_ms: f64,
    /// A step between two IMU samples longer than this is a gap, not integrated across (ms).
    pub max_gap_ms: f64,
    /// An observation waits at most this long (the daemon's arrival time) for the gyro to cover
    /// it; then it is evaluated without the gyro, and counted (ms).
    pub max_wait_ms: f64,
    /// |ω| beyond this on any axis is implausible: the sample is rejected (rad/s).
    pub max_rate_rad_s: f64,
    /// IMU samples held for the interval lookups.
    pub history: usize,
    /// The gyro's yaw rate × this = the robot's yaw rate (`faultmon-lab tune` estimates it).
    pub gyro_scale: f64,
    /// The bias the online estimate starts from (rad/s; `faultmon-lab tune` estimates it).
    pub gyro_bias_rad_s: f64,
    /// How far the true bias may be from `gyro_bias_rad_s` at a start: its standard deviation
    /// (rad/s).
    pub gyro_bias_std_rad_s: f64,
    /// The online bias estimate stays within ± this (rad/s).
    pub bias_limit_rad_s: f64,
    /// The gyro's rate noise density standing still (rad/s/√Hz).
    pub gyro_noise_density: f64,
    /// The longest memory of the bias estimate while the wheels stand still (s).
    pub bias_tau_still_s: f64,
    /// Time constant of the bias estimate from the encoder–gyro residual while driving (s).
    pub bias_tau_moving_s: f64,
    /// Every wheel travelled less than this over an interval: standing still (m).
    pub still_travel_m: f64,
    /// The sequential wheel test's heading channel: the encoders' yaw over the gyro's.
    pub wheel_yaw_ratio: f64,
    /// Its noise: one chunk's standard deviation of θ_enc − ratio·g (rad); 0: off.
    pub wheel_heading_noise_rad: f64,
    /// Its margin in ε.
    pub wheel_heading_margin: f64,
    /// The pairwise heading CUSUMs.
    pub heading: RawHeading,
}

impl Default for RawImu {
    fn default() -> Self {
        RawImu {
            service: faultmon_client::Domain::default().imu_service,
            deadline_ms: 100.0,
            max_gap_ms: 100.0,
            max_wait_ms: 200.0,
            max_rate_rad_s: 35.0,
            history: 4096,
            gyro_scale: 1.0,
            gyro_bias_rad_s: 0.0,
            gyro_bias_std_rad_s: 0.005,
            bias_limit_rad_s: 0.02,
            gyro_noise_density: 0.001,
            bias_tau_still_s: 30.0,
            bias_tau_moving_s: 120.0,
            still_travel_m: 1e-4,
            wheel_yaw_ratio: 1.0,
            wheel_heading_noise_rad: 0.0,
            wheel_heading_margin: 0.03,
            heading: RawHeading::default(),
        }
    }
}

/// `[imu.heading]`: per pair — encoders−gyro, localization−gyro, encoders−localization.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawHeading {
    /// CUSUM allowance, lower end per pair (rad per pose interval).
    #[serde(deserialize_with = "exactly_three")]
    pub mu_minus: [f64; 3],
    /// CUSUM allowance, upper end per pair.
    #[serde(deserialize_with = "exactly_three")]
    pub mu_plus: [f64; 3],
    /// CUSUM alarm threshold per pair (rad).
    #[serde(deserialize_with = "exactly_three")]
    pub threshold: [f64; 3],
    /// The window attribution sums each pair over (s).
    pub window_s: f64,
    /// Standard deviation of one window's sum per pair in normal driving (rad).
    #[serde(deserialize_with = "exactly_three")]
    pub sum_std: [f64; 3],
}

impl Default for RawHeading {
    fn default() -> Self {
        RawHeading {
            mu_minus: [-0.001; 3],
            mu_plus: [0.001; 3],
            threshold: [0.05, 0.05, 0.069],
            window_s: 5.0,
            sum_std: [0.01, 0.02, 0.02],
        }
    }
}

/// `[recorder]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRecorder {
    /// Write a recording at every transition into FAULT or STALE and at every reset.
    pub enabled: bool,
    /// Where (empty: `recordings` in `$STATE_DIRECTORY`; without it the recorder stays off).
    pub directory: String,
    /// Seconds kept before the transition.
    pub pre_s: f64,
    /// Seconds recorded after it.
    pub post_s: f64,
    /// At most this many recordings are kept (the oldest go first).
    pub max_files: u64,
    /// At most this many bytes of recordings are kept.
    pub max_bytes: u64,
    /// The rings are sized for this many samples per second of each input.
    pub max_input_hz: f64,
}

impl Default for RawRecorder {
    fn default() -> Self {
        RawRecorder {
            enabled: false,
            directory: String::new(),
            pre_s: 30.0,
            post_s: 5.0,
            max_files: 100,
            max_bytes: 1 << 30,
            max_input_hz: 200.0,
        }
    }
}

/// `[ros]`: where a ROS 2 robot keeps the wheels and the localization, on its live topics and in
/// its bags alike (one mapping for `faultmon-ros` and `faultmon-lab --bag`), and how the adapter
/// stops it. The defaults are the nav2 conventions, so that a nav2 robot needs no mapping at all.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRos {
    /// `sensor_msgs/msg/JointState` topic of the wheels.
    pub joint_states_topic: String,
    /// The localization: a `PoseWithCovarianceStamped`, `PoseStamped` or `Odometry` topic, or
    /// `/tf` (then the pose is the chain `map_frame` → `base_frame`).
    pub pose_topic: String,
    /// With `pose_topic = "/tf"`: the static transforms' topic.
    pub tf_static_topic: String,
    /// With `/tf`: the fixed frame of the localization.
    pub map_frame: String,
    /// With `/tf`: the robot's base frame.
    pub base_frame: String,
    /// `nav_msgs/msg/Odometry` of the base controller, for `calibrate`; empty: none.
    pub odom_topic: String,
    /// `sensor_msgs/msg/Imu`, the third source (read when present; its frame is taken to be the
    /// robot's, z up); empty: none.
    pub imu_topic: String,
    /// Joint name of each configured wheel whose joint is named otherwise (wheel = "joint").
    pub joints: std::collections::BTreeMap<String, String>,
    /// `[ros.adapter]`: the live adapter's own settings.
    pub adapter: RawRosAdapter,
}

/// `[ros.adapter]`: how `faultmon-ros` joins the ROS 2 graph and what it publishes there.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRosAdapter {
    /// The ROS 2 node's name.
    pub node_name: String,
    /// The node's namespace.
    pub namespace: String,
    /// The DDS domain (ROS_DOMAIN_ID), 0 to 232; -1: take `$ROS_DOMAIN_ID`, else 0.
    pub domain_id: i32,
    /// The twist_mux lock topic (`std_msgs/msg/Bool`, true = locked).
    pub lock_topic: String,
    /// How often the lock is published (Hz, 20 to 1000), besides on every change.
    pub lock_rate_hz: f64,
    /// The diagnostics topic (`diagnostic_msgs/msg/DiagnosticArray`).
    pub diagnostics_topic: String,
    /// How often diagnostics are published (Hz, 0.2 to 50), besides on every change of state.
    pub diagnostics_rate_hz: f64,
    /// The reset service (`std_srvs/srv/Trigger`).
    pub reset_service: String,
    /// How requests and replies of services are framed on DDS: "enhanced" (rmw_fastrtps_cpp,
    /// rmw_connextdds), "cyclone" (rmw_cyclonedds_cpp) or "basic".
    pub service_mapping: String,
    /// A change of (system clock − monotonic clock) larger than this is a clock step (ms, 1 to
    /// 10000): logged, counted, and the mapping re-based.
    pub clock_step_ms: f64,
    /// `use_sim_time` robots (Gazebo's /clock) are not supported: `true` is refused.
    pub use_sim_time: bool,
    /// A safety state older than this means the daemon is dead: locked (ms, 10 to 1000).
    pub state_timeout_ms: f64,
    /// Who may reset over ROS 2: "disabled" (nobody; reset on the robot), "sros2" (the
    /// participants DDS Security lets write the reset's requests: `security_enclave` must be
    /// set) or "unauthenticated" (any participant of the DDS domain, WARN on /diagnostics while
    /// it runs).
    pub reset: String,
    /// The adapter's SROS2 enclave (a directory with `cert.pem`, `key.pem`,
    /// `identity_ca.cert.pem`, `permissions_ca.cert.pem`, `governance.p7s`, `permissions.p7s`):
    /// its participant joins with DDS Security. Empty: no DDS Security.
    pub security_enclave: String,
    /// A ROS 2 reset acts only while every wheel turns slower than this (rad/s, 0.001 to 1)…
    pub reset_standstill_rad_s: f64,
    /// …for at least this long (s, 0.5 to 10).
    pub reset_standstill_s: f64,
    /// While motion is not allowed, a zero velocity command is published here at the lock's
    /// rate (twist_mux's highest-priority input), nothing while it is allowed.
    pub stop_topic: String,
    /// The stop command as `geometry_msgs/msg/TwistStamped` (twist_mux's `use_stamped`).
    pub stop_stamped: bool,
    /// The twist_mux node whose parameters say how the stop path is wired.
    pub twist_mux_node: String,
    /// twist_mux's output: the base's command topic (exactly one writer when armed).
    pub base_command_topic: String,
    /// Motion is allowed only while the stop path is armed (false: no twist_mux, e.g. a motor
    /// controller on the shared-memory contract).
    pub require_armed: bool,
    /// How often the stop path is checked (s, 0.5 to 60).
    pub arm_check_s: f64,
    /// After a reset, motion stays not allowed until every command input has been zero or
    /// silent this long (ms, 0 to 10000).
    pub rearm_ms: f64,
    /// Velocity command topics watched for the re-arm besides the inputs twist_mux lists (of the
    /// stop topic's type): for a robot with another mux, or with `require_armed = false`.
    pub rearm_inputs: Vec<String>,
    /// A stop is complete once every wheel turns slower than this (rad/s, 0.001 to 1).
    pub stop_speed_rad_s: f64,
    /// A stop not complete after this long is an ERROR (s, 0.1 to 30).
    pub stop_timeout_s: f64,
}

impl Default for RawRosAdapter {
    fn default() -> Self {
        RawRosAdapter {
            node_name: "faultmon".into(),
            namespace: "/".into(),
            domain_id: -1,
            lock_topic: "/faultmon/lock".into(),
            lock_rate_hz: 50.0,
            diagnostics_topic: "/diagnostics".into(),
            diagnostics_rate_hz: 2.0,
            reset_service: "/faultmon/reset".into(),
            service_mapping: "enhanced".into(),
            clock_step_ms: 50.0,
            use_sim_time: false,
            state_timeout_ms: 100.0,
            reset: "disabled".into(),
            security_enclave: String::new(),
            reset_standstill_rad_s: 0.05,
            reset_standstill_s: 1.0,
            stop_topic: "/faultmon/cmd_vel_stop".into(),
            stop_stamped: false,
            twist_mux_node: "/twist_mux".into(),
            base_command_topic: "/cmd_vel".into(),
            require_armed: true,
            arm_check_s: 2.0,
            rearm_ms: 1000.0,
            rearm_inputs: Vec::new(),
            stop_speed_rad_s: 0.05,
            stop_timeout_s: 2.0,
        }
    }
}

impl Default for RawRos {
    fn default() -> Self {
        RawRos {
            joint_states_topic: "/joint_states".into(),
            pose_topic: "/amcl_pose".into(),
            tf_static_topic: "/tf_static".into(),
            map_frame: "map".into(),
            base_frame: "base_link".into(),
            odom_topic: "/odom".into(),
            imu_topic: "/imu/data".into(),
            joints: Default::default(),
            adapter: RawRosAdapter::default(),
        }
    }
}

/// `[realtime]`.
#[derive(Debug, Clone, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawRealtime {
    /// Lock all current and future memory (mlockall).
    pub lock_memory: bool,
    /// SCHED_FIFO priority of the monitor thread, 1 to 99; 0 leaves the default scheduler.
    pub priority: u8,
    /// CPUs the monitor thread may run on; empty: any.
    pub cpu_affinity: Vec<usize>,
    /// Failing to obtain any of the above is an error (exit 70) instead of a warning.
    pub required: bool,
}

/// `[daemon]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawDaemon {
    /// iceoryx2 config file every robot process shares (default: iceoryx2's own lookup).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_config: Option<String>,
    /// Overrides `global.root-path` of the iceoryx2 config.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_root_path: Option<String>,
    /// Overrides `global.prefix` of the iceoryx2 config.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub iceoryx2_prefix: Option<String>,
    /// iceoryx2 node name.
    pub node_name: String,
    /// The daemon's own services are named under this (`<prefix>/safety`, `/reset`, `/status`,
    /// `/telemetry`, `/recorder`, `/heading`).
    pub service_prefix: String,
    /// Encoder samples come on this service.
    pub encoder_service: String,
    /// Pose samples come on this service.
    pub pose_service: String,
    /// Encoders silent or invalid this long make the state STALE (ms).
    pub encoder_deadline_ms: f64,
    /// Poses silent or invalid this long make the state STALE (ms).
    pub pose_deadline_ms: f64,
    /// While both inputs flow, an observation (one aligned pose interval) must complete this
    /// often, else the state is STALE with the cause `no-evidence` (ms).
    pub observation_deadline_ms: f64,
    /// The observed intervals completed within `observation_deadline_ms` must cover at least
    /// this fraction of it (evidence worth the name), else STALE with `no-evidence`.
    pub evidence_floor: f64,
    /// Where a latched FAULT is persisted so that it survives a restart. Empty: the file
    /// `latch` in `$STATE_DIRECTORY` (systemd's `StateDirectory=`), or nowhere when that is unset.
    pub state_file: String,
    /// Start in FAULT after every start, until a reset (the restart interlock).
    pub restart_interlock: bool,
    /// The safety state is republished at least this often, and the loop wakes at least this
    /// often to read every input (for publishers that never notify) and check its deadlines (ms).
    pub heartbeat_ms: f64,
    /// Spin on the inputs instead of sleeping in the WaitSet: the wake-up of a sleeping thread
    /// is most of the latency on a VM, so a dedicated core buys it back at 100 % of that core.
    pub busy_poll: bool,
    /// The status service is published this often (ms).
    pub status_ms: f64,
    /// STALE latches until reset (otherwise it clears when fresh valid data flows again).
    pub stale_latches: bool,
    /// A sample stamped further than this in the daemon's future is rejected (ms).
    pub max_future_ms: f64,
    /// A reset request older than this is ignored (ms).
    pub reset_max_age_ms: f64,
    /// The safety state carries the reset acknowledgement bit this long after a reset (ms).
    pub reset_ack_ms: f64,
    /// Subscriber buffer the daemon creates the input services with (samples).
    pub input_buffer: usize,
}

impl Default for RawDaemon {
    fn default() -> Self {
        // The names' defaults are the client's, so that a client opened with
        // `Domain::default()` meets a daemon whose config names none.
        let names = faultmon_client::Domain::default();
        RawDaemon {
            iceoryx2_config: None,
            iceoryx2_root_path: None,
            iceoryx2_prefix: None,
            node_name: names.node_name,
            service_prefix: names.service_prefix,
            encoder_service: names.encoder_service,
            pose_service: names.pose_service,
            encoder_deadline_ms: 100.0,
            pose_deadline_ms: 500.0,
            observation_deadline_ms: 1000.0,
            evidence_floor: 0.5,
            state_file: String::new(),
            restart_interlock: false,
            heartbeat_ms: 20.0,
            busy_poll: false,
            status_ms: 100.0,
            stale_latches: false,
            max_future_ms: 50.0,
            reset_max_age_ms: 5000.0,
            reset_ack_ms: 500.0,
            input_buffer: 256,
        }
    }
}

/// `[robot]`: the wheel layout.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawRobot {
    /// `omni4`, `mecanum4`, `differential` or `custom`.
    pub geometry: String,
    /// The robot's name in the fleet (zenoh keys, `/diagnostics`' hardware_id, the flight
    /// recordings' metadata); empty: the host's name.
    #[serde(default)]
    pub name: String,
    /// Presets: wheel radius (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheel_radius_m: Option<f64>,
    /// `omni4`/`mecanum4`: centre to the front/back axle line (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_length_m: Option<f64>,
    /// `omni4`/`mecanum4`: centre to the left/right wheel line (m); `differential`: half the track.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_width_m: Option<f64>,
    /// `custom`: assume no lateral motion (a differential-like base).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lateral_constrained: Option<bool>,
    /// `custom`: the wheels, in the order of `position_rad`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wheels: Option<Vec<RawWheel>>,
}

/// One `[[robot.wheels]]` entry.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RawWheel {
    /// Name for messages and isolation reports.
    pub name: String,
    /// Contact point forward of the centre (m).
    pub x_m: f64,
    /// Contact point left of the centre (m).
    pub y_m: f64,
    /// Drive direction from the robot's x axis (degrees).
    pub heading_deg: f64,
    /// Free roller direction from the drive direction (degrees): 90 omni/plain, ±45 mecanum.
    #[serde(default = "default_roller")]
    pub roller_deg: f64,
    /// Rolling radius (m).
    pub radius_m: f64,
}

fn default_roller() -> f64 {
    90.0
}

/// `[alignment]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAlignment {
    /// Longest pose interval that yields an observation (ms).
    pub max_pose_interval_ms: f64,
    /// Longest encoder gap inside an interval before the interval is rejected (ms).
    pub max_encoder_gap_ms: f64,
    /// How long an exactly repeated pose is merged into the next interval before it is believed (ms).
    pub repeat_hold_ms: f64,
    /// Fastest plausible wheel rate (rad/s); a faster step rejects the encoder sample.
    pub max_wheel_rate_rad_s: f64,
    /// Encoder samples kept to cover the pose latency.
    pub encoder_history: usize,
    /// Poses that may wait for the encoders to catch up.
    pub pose_queue: usize,
}

impl Default for RawAlignment {
    fn default() -> Self {
        RawAlignment {
            max_pose_interval_ms: 500.0,
            max_encoder_gap_ms: 100.0,
            repeat_hold_ms: 300.0,
            max_wheel_rate_rad_s: 200.0,
            encoder_history: 4096,
            pose_queue: 64,
        }
    }
}

/// `[detectors]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawDetectors {
    /// Detectors whose alarm is a fault: any of `paper`, `window`, `cusum`, `wheel`,
    /// `wheel-seq`, and `heading` (only with `[imu]`).
    pub active: Vec<String>,
    /// The warning bit: an active detector past this fraction of its threshold (in log
    /// probability for the P tests), while the state is still OK.
    pub warn_fraction: f64,
    /// `[detectors.band]`: the acceptable interval of the mean residual per observation.
    pub band: RawBand,
    /// `[detectors.paper]`.
    pub paper: RawPaper,
    /// `[detectors.window]`.
    pub window: RawWindow,
    /// `[detectors.cusum]`.
    pub cusum: RawCusum,
    /// `[detectors.wheel]`.
    pub wheel: RawWheelSpace,
    /// `[detectors.attribution]`.
    pub attribution: RawAttribution,
}

impl Default for RawDetectors {
    fn default() -> Self {
        RawDetectors {
            active: vec!["cusum".into(), "wheel".into(), "wheel-seq".into()],
            warn_fraction: 0.7,
            band: RawBand::default(),
            paper: RawPaper::default(),
            window: RawWindow::default(),
            cusum: RawCusum::default(),
            wheel: RawWheelSpace::default(),
            attribution: RawAttribution::default(),
        }
    }
}

/// `[detectors.attribution]`: how a FAULT's source (a wheel's encoder, the localization) is
/// named from the heading pairs; read only with `[imu]`, the third source it needs.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawAttribution {
    /// A pair disagrees when its window sum is this many standard deviations from normal.
    pub z: f64,
    /// The runner-up source's fit must be this many standard deviations worse for a source to be
    /// named.
    pub margin: f64,
    /// A source is settled when it has been named on this many fault verdicts in a row.
    pub persist: u32,
    /// An interval's x or y residual beyond this many standard deviations (`detectors.paper.sigma2`)
    /// is a jump no wheel can make: the localization's.
    pub jump_z: f64,
    /// One chunk's standard deviation (m) of the wheels' travel that no rigid motion explains
    /// (along one direction of that residual), in normal driving: with more wheels than the body
    /// has freedoms, a residual beyond it names the encoders. 0: not used.
    pub consistency_noise_m: f64,
}

impl Default for RawAttribution {
    fn default() -> Self {
        RawAttribution {
            z: 3.0,
            margin: 3.0,
            persist: 3,
            jump_z: 6.0,
            consistency_noise_m: 0.0,
        }
    }
}

/// `[detectors.band]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawBand {
    /// μ− per dimension (m, m, rad per observation).
    #[serde(deserialize_with = "exactly_three")]
    pub mu_minus: [f64; 3],
    /// μ+ per dimension.
    #[serde(deserialize_with = "exactly_three")]
    pub mu_plus: [f64; 3],
}

impl Default for RawBand {
    fn default() -> Self {
        RawBand {
            mu_minus: [-0.001; 3],
            mu_plus: [0.001; 3],
        }
    }
}

/// `[detectors.paper]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawPaper {
    /// σ² of one observation per dimension.
    #[serde(deserialize_with = "exactly_three")]
    pub sigma2: [f64; 3],
    /// Fault when P(μ− ≤ μ ≤ μ+) falls below this.
    #[serde(deserialize_with = "exactly_three")]
    pub p_thresh: [f64; 3],
}

impl Default for RawPaper {
    fn default() -> Self {
        RawPaper {
            sigma2: [0.001; 3],
            p_thresh: [0.01; 3],
        }
    }
}

/// `[detectors.window]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawWindow {
    /// Window length (s).
    pub window_s: f64,
    /// Standard deviation of the sum of x over one window in normal driving.
    #[serde(deserialize_with = "exactly_three")]
    pub sum_std: [f64; 3],
    /// Fault when the window's P(μ− ≤ μ ≤ μ+) falls below this.
    #[serde(deserialize_with = "exactly_three")]
    pub p_thresh: [f64; 3],
}

impl Default for RawWindow {
    fn default() -> Self {
        RawWindow {
            window_s: 5.0,
            sum_std: [0.0234, 0.0251, 0.0095],
            p_thresh: [4.6e-6; 3],
        }
    }
}

/// `[detectors.cusum]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawCusum {
    /// Alarm when either one-sided sum exceeds this (m, m, rad).
    #[serde(deserialize_with = "exactly_three")]
    pub threshold: [f64; 3],
    /// The pose interval μ± hold for (s): a shorter observation of Δt is allowed μ±·Δt/T, so
    /// the CUSUM's delay does not depend on the pose rate. Also the heading test's.
    pub reference_interval_s: f64,
}

impl Default for RawCusum {
    fn default() -> Self {
        RawCusum {
            threshold: [0.173, 0.167, 0.069],
            reference_interval_s: 0.1,
        }
    }
}

/// `[detectors.wheel]`.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawWheelSpace {
    /// Residuals are summed over chunks of this length (s).
    pub chunk_s: f64,
    /// The scale error is regressed over this many chunks.
    pub window_chunks: usize,
    /// A scale error within ±margin is normal.
    pub margin: f64,
    /// Fault when the scale error is this many standard errors beyond the margin.
    pub z: f64,
    /// No verdict until the window holds this much wheel travel (root of sum of squares, m).
    pub min_travel_m: f64,
    /// `wheel-seq`: a scale error within ±seq_margin is normal (the long-run mismatch).
    pub seq_margin: f64,
    /// `wheel-seq`: standard deviation of one chunk's residual in normal driving (m).
    pub seq_noise_m: f64,
    /// `wheel-seq`: the smallest scale error worth stopping for, |ε| > margin.
    pub seq_min_eps: f64,
    /// `wheel-seq`: alarm threshold on the log-likelihood ratio.
    pub seq_threshold: f64,
}

impl Default for RawWheelSpace {
    fn default() -> Self {
        RawWheelSpace {
            chunk_s: 1.0,
            window_chunks: 10,
            margin: 0.05,
            z: 4.83,
            min_travel_m: 0.53,
            seq_margin: 0.01,
            seq_noise_m: 0.0266,
            seq_min_eps: 0.1,
            seq_threshold: 14.9,
        }
    }
}

/// `[fleet]`: how `faultmon-fleet` joins the fleet's zenoh network and what it offers there.
/// Never the daemon's: the sidecar reads the daemon's services like any other client.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RawFleet {
    /// "client" (through a router: `connect`) or "peer" (also directly with other peers).
    pub mode: String,
    /// zenoh endpoints to connect to (`tcp/host:port`, `tls/host:port`): the fleet's router.
    pub connect: Vec<String>,
    /// zenoh endpoints to listen on (peer mode); empty: none.
    pub listen: Vec<String>,
    /// Find routers and peers by UDP multicast on the local network (one LAN, no router address).
    pub multicast_scouting: bool,
    /// A zenoh config file (JSON5) for what the keys here do not say: TLS certificates, user
    /// and password, access control. The keys here override its mode, endpoints and scouting.
    pub zenoh_config: String,
    /// zenoh's lease: a robot whose link is silent this long is gone, its liveliness token
    /// with it (ms).
    pub lease_ms: u64,
    /// The state is published on every change and at least this often (s).
    pub publish_interval_s: f64,
    /// A safety state older than this means the daemon is dead or hung: published as
    /// NO_MONITOR (ms).
    pub state_timeout_ms: f64,
    /// A recording larger than this is listed but not sent (bytes).
    pub max_stop_bytes: u64,
    /// At most this many recordings are sent per minute (the rest are refused, saying so).
    pub stop_queries_per_min: u32,
}

impl Default for RawFleet {
    fn default() -> Self {
        RawFleet {
            mode: "client".into(),
            connect: Vec::new(),
            listen: Vec::new(),
            multicast_scouting: false,
            zenoh_config: String::new(),
            lease_ms: 10_000,
            publish_interval_s: 1.0,
            state_timeout_ms: 500.0,
            max_stop_bytes: 64 << 20,
            stop_queries_per_min: 30,
        }
    }
}
