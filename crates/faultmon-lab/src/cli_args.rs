//! The lab's command line: argument types only (clap derive); `faultmon-lab --help` prints them.

use crate::fault_spec::FaultSpec;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// faultmon-lab: the simulated robot, the demo, recordings (replay, tune, calibrate), the
/// detection study and the soak — beside the daemon's own commands.
#[derive(Debug, Parser)]
#[command(name = "faultmon-lab", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Streams `faultmon-lab sim` publishes.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StreamArg {
    /// Encoders and pose, and the IMU when the config has `[imu]`.
    Both,
    /// Encoders only.
    Encoders,
    /// Pose only.
    Pose,
    /// The IMU only (the config must have `[imu]`).
    Imu,
}

/// Where recordings come from: `--data` (CSV), or rosbag2 bags with the config's
/// `[ros]` mapping and these overrides.
#[derive(Debug, Clone, Args)]
pub struct BagArgs {
    /// A rosbag2 bag (a directory with metadata.yaml, or one .mcap file) instead of --data;
    /// repeatable, one session each.
    #[arg(long)]
    pub bag: Vec<PathBuf>,
    /// Overrides ros.joint_states_topic.
    #[arg(long)]
    pub joint_states_topic: Option<String>,
    /// Overrides ros.pose_topic (`/tf` for the transform chain).
    #[arg(long)]
    pub pose_topic: Option<String>,
    /// Overrides ros.odom_topic.
    #[arg(long)]
    pub odom_topic: Option<String>,
    /// Overrides ros.imu_topic.
    #[arg(long)]
    pub imu_topic: Option<String>,
    /// Overrides ros.map_frame.
    #[arg(long)]
    pub map_frame: Option<String>,
    /// Overrides ros.base_frame.
    #[arg(long)]
    pub base_frame: Option<String>,
    /// WHEEL=JOINT: the joint of a wheel, as in [ros.joints]; repeatable.
    #[arg(long)]
    pub joint: Vec<String>,
}

/// Subcommands: the lab's, and the daemon's (so that the demo's children, and anyone with only
/// the lab binary, run exactly the daemon's code).
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The daemon's commands (`run`, `check-config`, `watch`, `reset`, `install-unit`).
    #[command(flatten)]
    Daemon(faultmon::cli::Command),
    /// Publish a simulated robot's encoders and poses in real time (mock publishers).
    Sim(SimArgs),
    /// Publish one recorded session live on the config's services (stamps moved to now), each
    /// sample sent when the delivery model says it arrives: a real session through the daemon.
    Play(PlayArgs),
    /// Replay recorded sessions through the monitor core and print the verdicts over time.
    Replay(ReplayArgs),
    /// Measure detection on the simulated robot (the paper's Figure 3 and more) and on real
    /// recordings with injected faults; print the tables, write the figure.
    Experiment(ExperimentArgs),
    /// Propose detector parameters from recordings of normal driving (prints a config section).
    Tune(TuneArgs),
    /// Fit a mecanum base's wheel geometry from recordings with odometry (RB-Kairos layout or a
    /// bag with nav_msgs/Odometry).
    Calibrate {
        /// The config: wheel names, and the mapping of a bag.
        #[arg(long, short, default_value = "config/examples/rb-kairos.toml")]
        config: PathBuf,
        /// A directory of RB-Kairos sessions.
        #[arg(long, default_value = "data/rb-kairos")]
        data: PathBuf,
        /// rosbag2 input (with the base's odometry on ros.odom_topic).
        #[command(flatten)]
        bags: BagArgs,
    },
    /// Run the daemon with the simulated robot faster than real time and report observations,
    /// losses, false alarms, latency and memory (not part of the test suite).
    Soak {
        /// The TOML config file.
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// Wall-clock minutes.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Simulated seconds per wall-clock second.
        #[arg(long, default_value_t = 10.0)]
        speed: f64,
    },
    /// The daemon and a simulated robot together, on a private shared-memory domain: watch the
    /// state change when a fault is injected.
    Demo {
        /// The TOML config file.
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// The fault to inject (see `sim --fault`).
        #[arg(long, default_value = "scale:1:-0.3@15")]
        fault: FaultSpec,
        /// Seconds to run.
        #[arg(long, default_value_t = 30.0)]
        duration: f64,
    },
}

/// The arguments of `faultmon-lab sim`: see [`Command::Sim`].
#[derive(Debug, Args)]
pub struct SimArgs {
    /// The TOML config file (robot geometry, services).
    #[arg(long, short, default_value = "config/faultmon.toml")]
    pub config: PathBuf,
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// How the simulated robot drives: differential-like, holonomic or mixed.
    #[arg(long, default_value = "differential-like")]
    pub profile: crate::sim::MotionProfile,
    /// Inject a fault: scale:WHEEL:EPS@S, stuck:WHEEL@S, collision@S, jump:DX_M@S,
    /// jump-yaw:RAD@S, drift:RATE_M_S@S, freeze@S, gyro-bias:RATE_RAD_S@S, gyro-scale:EPS@S
    /// (onset S in seconds from the epoch; WHEEL an index or a name). Repeatable.
    #[arg(long)]
    pub fault: Vec<FaultSpec>,
    /// Simulated time zero (CLOCK_MONOTONIC ns), shared by cooperating sim processes.
    #[arg(long)]
    pub epoch_ns: Option<u64>,
    /// Stop after this many seconds from the epoch.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Which streams to publish.
    #[arg(long, value_enum, default_value = "both")]
    pub streams: StreamArg,
    /// Never notify after sending (the daemon must poll).
    #[arg(long)]
    pub no_notify: bool,
    /// Encoder rate (Hz).
    #[arg(long, default_value_t = 100.0)]
    pub encoder_hz: f64,
    /// Pose rate (Hz).
    #[arg(long, default_value_t = 10.0)]
    pub pose_hz: f64,
    /// Simulated seconds per wall-clock second (the soak runs at 10).
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
    /// Publish this many interpolated encoder samples per simulated one (a consistent flood).
    #[arg(long, default_value_t = 1)]
    pub oversample: u32,
    /// Instead of publishing, write `--duration` simulated seconds as a faultmon-CSV recording
    /// into this directory (as fast as the machine goes; for `replay` and `tune`).
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// The robot stands still this long after the epoch before it drives (s), as a robot
    /// does while its localization initializes: standing still, the gyro's bias is learnt.
    #[arg(long, default_value_t = 0.0)]
    pub still_s: f64,
}

/// The arguments of `faultmon-lab play`: see [`Command::Play`].
#[derive(Debug, Args)]
pub struct PlayArgs {
    /// The config (geometry, services, `[imu]`).
    #[arg(long, short, default_value = "config/examples/rb-kairos-imu.toml")]
    pub config: PathBuf,
    /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
    #[arg(long, default_value = "data/rb-kairos")]
    pub data: PathBuf,
    /// Session name (RB-Kairos).
    #[arg(long)]
    pub session: Option<String>,
    /// Each pose arrives this long after its stamp (ms); unset: the recording's own timing.
    #[arg(long)]
    pub pose_latency_ms: Option<f64>,
    /// ± this much uniform jitter on each pose's latency (ms).
    #[arg(long, default_value_t = 0.0)]
    pub pose_jitter_ms: f64,
    /// Encoders arrive this long after their stamps (ms).
    #[arg(long, default_value_t = 0.0)]
    pub encoder_latency_ms: f64,
    /// IMU samples arrive this long after their stamps (ms).
    #[arg(long, default_value_t = 0.0)]
    pub imu_latency_ms: f64,
    /// Samples of each stream handed over together.
    #[arg(long, default_value_t = 1)]
    pub batch: usize,
    /// Seed of the jitter.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The recording starts this long after the command (ms), so that a daemon started
    /// beside it is listening.
    #[arg(long, default_value_t = 500.0)]
    pub lead_ms: f64,
    /// Inject a fault before publishing, as `replay --inject` does (scale:WHEEL:EPS@FRACTION, …).
    #[arg(long)]
    pub inject: Option<FaultSpec>,
}

/// The arguments of `faultmon-lab replay`: see [`Command::Replay`].
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The config (geometry, thresholds).
    #[arg(long, short, default_value = "config/examples/rb-kairos.toml")]
    pub config: PathBuf,
    /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
    #[arg(long, default_value = "data/rb-kairos")]
    pub data: PathBuf,
    /// rosbag2 input.
    #[command(flatten)]
    pub bags: BagArgs,
    /// A flight recording (.mcap) the daemon wrote: replayed through the daemon's engine with
    /// its recorded config; exit 0 when it reproduces the recorded transition, 1 when not.
    #[arg(long, conflicts_with_all = ["bag", "session", "inject", "plot"])]
    pub recording: Option<PathBuf>,
    /// Session name (RB-Kairos); repeatable; default: every session in the directory.
    #[arg(long)]
    pub session: Vec<String>,
    /// Inject a fault: scale:WHEEL:EPS, jump:DX_M, jump-yaw:RAD, drift:RATE_M_S, freeze,
    /// gyro-bias:RATE_RAD_S or gyro-scale:EPS, each @FRACTION (onset as a fraction of the
    /// session; the gyro faults need a recording with an IMU).
    #[arg(long)]
    pub inject: Option<FaultSpec>,
    /// Extra localization lag (s) added to the recording delay when mapping pose times.
    #[arg(long, default_value_t = 0.0)]
    pub pose_lag_s: f64,
    /// Print a summary line every this many seconds.
    #[arg(long, default_value_t = 5.0)]
    pub every: f64,
    /// Draw each session's run to this file (.svg or .png; with several sessions, the
    /// session's name is added before the extension).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The arguments of `faultmon-lab experiment`: see [`Command::Experiment`].
#[derive(Debug, Args)]
pub struct ExperimentArgs {
    /// Config of the simulated robot (CoBot omni4 by default).
    #[arg(long, short, default_value = "config/faultmon.toml")]
    pub config: PathBuf,
    /// Runs (seeds) per case.
    #[arg(long, default_value_t = 10)]
    pub runs: u64,
    /// Simulated hours of normal driving for the false-alarm count.
    #[arg(long, default_value_t = 100.0)]
    pub fa_hours: f64,
    /// Onset of the "long history" cases (s).
    #[arg(long, default_value_t = 3600.0)]
    pub long_onset_s: f64,
    /// Seconds after the onset before a run counts as a miss.
    #[arg(long, default_value_t = 1800.0)]
    pub after_s: f64,
    /// Real recordings for the injection study (skipped, with a message, when absent).
    #[arg(long, default_value = "data/rb-kairos")]
    pub real: PathBuf,
    /// rosbag2 input for the real-data study, instead of --real.
    #[command(flatten)]
    pub bags: BagArgs,
    /// Config for the real recordings.
    #[arg(long, default_value = "config/examples/rb-kairos.toml")]
    pub real_config: PathBuf,
    /// The simulated robot with its gyro (`[imu]`, the heading test active): the attribution
    /// study compares it with `--config` on the same runs.
    #[arg(long, default_value = "config/examples/cobot-imu.toml")]
    pub imu_config: PathBuf,
    /// The real robot with its gyro, compared with `--real-config`.
    #[arg(long, default_value = "config/examples/rb-kairos-imu.toml")]
    pub real_imu_config: PathBuf,
    /// How the simulated robot drives: differential-like, holonomic or mixed.
    #[arg(long, default_value = "differential-like")]
    pub profile: crate::sim::MotionProfile,
    /// Instead of the one robot of `--config`: the CoBot omni base in every motion profile and
    /// at half and twice its noise, a mecanum and a differential base, each tuned first on
    /// one simulated hour of its own normal driving (see README, "More than one robot").
    #[arg(long)]
    pub suite: bool,
    /// Instead: the delay of ε = −0.2 and the false alarms at pose rates of 5 to 1000 Hz and
    /// encoder rates of 50 to 1000 Hz, with the one config of `--config` (docs/detection.md,
    /// "The delay does not depend on the rates").
    #[arg(long, conflicts_with = "suite")]
    pub rates: bool,
    /// Instead: attribution when every start has a gyro bias of its own — 50 simulated
    /// starts per fault with `--imu-config` (a bias within ±0.005 rad/s of the tuned one),
    /// and the real sessions with `--real-imu-config` and the bias moved by ±0.003 rad/s
    /// (docs/third-source.md, "A bias of its own at every start").
    #[arg(long, conflicts_with_all = ["suite", "rates"])]
    pub bias: bool,
    /// Instead: the real sessions with `--real-imu-config` and their poses 0, 15, 50, 100
    /// and 200 ms late (±20 ms jitter): the same verdicts, the same faults found and named,
    /// only later (docs/detection.md, "The same verdict whatever the delivery").
    #[arg(long, conflicts_with_all = ["suite", "rates", "bias"])]
    pub latency: bool,
    /// Also write the generated results pages into this directory (`real-data.md`: the
    /// real-data study, which a test keeps equal to the committed copy in docs/results).
    #[arg(long)]
    pub markdown: Option<PathBuf>,
    /// Where to write Figure 3 (.svg or .png).
    #[arg(long, alias = "svg", default_value = "target/figure3.svg")]
    pub figure: PathBuf,
}

/// The arguments of `faultmon-lab tune`: see [`Command::Tune`].
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// The base config (geometry, alignment; detector values are replaced).
    #[arg(long, short, default_value = "config/examples/rb-kairos.toml")]
    pub config: PathBuf,
    /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
    #[arg(long, default_value = "data/rb-kairos")]
    pub data: PathBuf,
    /// rosbag2 input.
    #[command(flatten)]
    pub bags: BagArgs,
    /// Session names; default: all.
    #[arg(long)]
    pub session: Vec<String>,
    /// Target false alarms per hour of driving.
    #[arg(long, default_value_t = 0.01)]
    pub false_alarms_per_hour: f64,
    /// Also check each session with parameters tuned on the others (leave one session out).
    #[arg(long)]
    pub holdout: bool,
    /// The smallest wheel scale error worth a stop (e.g. 0.05): sets
    /// detectors.wheel.seq_min_eps, and the expected delay for it is printed.
    #[arg(long)]
    pub min_fault: Option<f64>,
}
