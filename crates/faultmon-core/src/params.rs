//! The parameters the core runs on: plain values, built and validated by the caller (the config
//! layer of the daemon, or a test), never read from a file here.

use crate::kinematics::Kinematics;

/// The detectors a config can activate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectorKind {
    /// The paper's test over all data since the last reset.
    Paper,
    /// The paper's statistic over a sliding window, with the variance of a window's sum.
    Window,
    /// Two-sided CUSUM per dimension, allowance μ±.
    Cusum,
    /// Per-wheel scale error from wheel travel against localization-implied travel.
    Wheel,
    /// Per-wheel sequential test (a log-likelihood CUSUM on the same chunks) that the scale error
    /// lies beyond the margin: sign-invariant, so direction changes do not cancel it.
    WheelSeq,
    /// The pairwise heading test (encoders, localization, gyro): needs `[imu]`.
    Heading,
}

impl DetectorKind {
    /// All kinds, in the order of [`DetectorKind::bit`].
    pub const ALL: [DetectorKind; 6] = [
        DetectorKind::Paper,
        DetectorKind::Window,
        DetectorKind::Cusum,
        DetectorKind::Wheel,
        DetectorKind::WheelSeq,
        DetectorKind::Heading,
    ];

    /// The config name.
    pub fn name(self) -> &'static str {
        match self {
            DetectorKind::Paper => "paper",
            DetectorKind::Window => "window",
            DetectorKind::Cusum => "cusum",
            DetectorKind::Wheel => "wheel",
            DetectorKind::WheelSeq => "wheel-seq",
            DetectorKind::Heading => "heading",
        }
    }

    /// A bit per kind, for sets of detectors.
    pub fn bit(self) -> u8 {
        match self {
            DetectorKind::Paper => 1,
            DetectorKind::Window => 2,
            DetectorKind::Cusum => 4,
            DetectorKind::Wheel => 8,
            DetectorKind::WheelSeq => 16,
            DetectorKind::Heading => 32,
        }
    }

    /// The kind of a config name.
    pub fn from_name(s: &str) -> Option<DetectorKind> {
        DetectorKind::ALL.into_iter().find(|k| k.name() == s)
    }
}

/// Alignment limits, in nanoseconds where they are times.
#[derive(Debug, Clone, PartialEq)]
pub struct AlignmentParams {
    /// `alignment.max_pose_interval_ms` of the config file (in ns where it is a time).
    pub max_pose_interval_ns: u64,
    /// `alignment.max_encoder_gap_ms` of the config file (in ns where it is a time).
    pub max_encoder_gap_ns: u64,
    /// `alignment.repeat_hold_ms` of the config file (in ns where it is a time).
    pub repeat_hold_ns: u64,
    /// `alignment.max_wheel_rate_rad_s` of the config file (in ns where it is a time).
    pub max_wheel_rate_rad_s: f64,
    /// `alignment.encoder_history` of the config file (in ns where it is a time).
    pub encoder_history: usize,
    /// `alignment.pose_queue` of the config file (in ns where it is a time).
    pub pose_queue: usize,
}

/// Detector parameters, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorParams {
    /// Bit set of active [`DetectorKind`]s.
    pub active: u8,
    /// μ− per dimension.
    pub mu_minus: [f64; 3],
    /// μ+ per dimension.
    pub mu_plus: [f64; 3],
    /// Paper: σ².
    pub sigma2: [f64; 3],
    /// Paper: p_thresh.
    pub p_thresh: [f64; 3],
    /// Window length (ns).
    pub window_ns: u64,
    /// Window: std of the window sum.
    pub window_sum_std: [f64; 3],
    /// Window: p_thresh.
    pub window_p_thresh: [f64; 3],
    /// CUSUM: alarm threshold h.
    pub cusum_threshold: [f64; 3],
    /// The CUSUM's reference interval T (ns): μ± are allowed per T of observation time, so an
    /// observation of Δt is allowed μ±·Δt/T (0: per observation, whatever its length).
    pub cusum_reference_ns: u64,
    /// Wheel space: chunk length (ns).
    pub wheel_chunk_ns: u64,
    /// Wheel space: chunks per regression window.
    pub wheel_window_chunks: usize,
    /// Wheel space: normal scale-error margin.
    pub wheel_margin: f64,
    /// Wheel space: standard errors beyond the margin for a fault.
    pub wheel_z: f64,
    /// Wheel space: minimum travel before a verdict (m).
    pub wheel_min_travel_m: f64,
    /// Sequential wheel test: its margin (the robot's long-run normal mismatch, in ε).
    pub wheel_seq_margin: f64,
    /// Sequential wheel test: standard deviation of one chunk's residual in normal driving (m).
    pub wheel_seq_noise_m: f64,
    /// Sequential wheel test: the smallest |ε| worth stopping for (beyond the margin).
    pub wheel_seq_min_eps: f64,
    /// Sequential wheel test: alarm threshold on the log-likelihood ratio.
    pub wheel_seq_threshold: f64,
    /// The warning level, a fraction of each threshold (in log-probability for the P tests).
    pub warn_fraction: f64,
}

impl DetectorParams {
    /// Whether `kind` may declare a fault.
    pub fn is_active(&self, kind: DetectorKind) -> bool {
        self.active & kind.bit() != 0
    }
}

/// The third source: the gyro, its calibration and bias model, and the pairwise heading test.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadingParams {
    /// Gyro samples held (the integrated yaw history the pose intervals are looked up in).
    pub history: usize,
    /// A step between gyro samples longer than this is a gap: no interval across it (ns).
    pub max_gap_ns: u64,
    /// Largest plausible |ω| on any axis (rad/s); a sample beyond it is rejected.
    pub max_rate_rad_s: f64,
    /// How long an observation may wait for the gyro to cover it, in encoder time (ns); after
    /// that it is evaluated without the gyro (counted).
    pub max_wait_ns: u64,
    /// The gyro's relative scale: heading change = scale·∫ω − bias·Δt.
    pub gyro_scale: f64,
    /// The bias the online estimate starts from (rad/s).
    pub initial_bias_rad_s: f64,
    /// The standard deviation of the true bias around `initial_bias_rad_s` at a start (rad/s):
    /// how far a power-up or the temperature may move it from the tuned value.
    pub initial_bias_std_rad_s: f64,
    /// |bias| is kept within this (rad/s); a larger true bias shows as a gyro fault.
    pub bias_limit_rad_s: f64,
    /// The gyro's rate noise density standing still (rad/s/√Hz): what one interval's standstill
    /// reading says about the bias.
    pub noise_density: f64,
    /// The longest memory of the bias estimate while the wheels stand still (ns).
    pub bias_tau_still_ns: u64,
    /// Time constant of the bias estimate from the encoder–gyro residual while driving (ns).
    pub bias_tau_moving_ns: u64,
    /// Each wheel travelled less than this over an interval: standing still (m).
    pub still_travel_m: f64,
    /// CUSUM allowance per pair (encoders−gyro, localization−gyro, encoders−localization),
    /// lower end (rad per interval).
    pub mu_minus: [f64; 3],
    /// CUSUM allowance per pair, upper end.
    pub mu_plus: [f64; 3],
    /// CUSUM alarm threshold per pair (rad).
    pub cusum_threshold: [f64; 3],
    /// The CUSUM's reference interval T (ns): μ± are allowed per T of observation time, so an
    /// observation of Δt is allowed μ±·Δt/T (0: per observation, whatever its length).
    pub cusum_reference_ns: u64,
    /// The window the attribution sums each pair over (ns).
    pub window_ns: u64,
    /// Standard deviation of one window's sum per pair in normal driving (rad).
    pub window_sum_std: [f64; 3],
    /// A pair disagrees when its window sum is this many standard deviations from normal.
    pub attribution_z: f64,
    /// The runner-up source's fit must be worse by this many standard deviations (in χ², its
    /// square) for a source to be named.
    pub attribution_margin: f64,
    /// A source is settled when it has been named on this many fault verdicts in a row.
    pub attribution_persist: u32,
    /// A pose-interval residual in x or y beyond this many single-interval standard deviations is
    /// a jump (which wheels cannot make): with no heading evidence it names the localization.
    pub jump_z: f64,
    /// One chunk's standard deviation of the wheels' travel no rigid motion explains, along one
    /// direction of that residual, in normal driving (m); 0: the encoders' consistency is not read.
    pub consistency_noise_m: f64,
    /// The wheels' heading channel of the sequential wheel test: the encoders' yaw over the
    /// gyro's in normal driving (`r = θ_enc − ratio·g` is what a wheel's scale error moves).
    pub wheel_yaw_ratio: f64,
    /// The standard deviation of one chunk's `r` in normal driving (rad); 0: the channel is off.
    pub wheel_heading_noise_rad: f64,
    /// The channel's margin in ε: the robot's own normal mismatch seen through the heading.
    pub wheel_heading_margin: f64,
}

/// What a [`Monitor`](crate::monitor::Monitor) is built from: the caller's config implements it.
pub trait MonitorSettings {
    /// The wheel geometry.
    fn kinematics(&self) -> &Kinematics;
    /// Alignment limits.
    fn alignment(&self) -> &AlignmentParams;
    /// Detector parameters.
    fn detectors(&self) -> &DetectorParams;
    /// The gyro and the heading test, when an IMU is configured.
    fn heading(&self) -> Option<&HeadingParams> {
        None
    }
}

/// The three parts together, for callers without a config of their own.
#[derive(Debug, Clone)]
pub struct MonitorParams {
    /// The wheel geometry.
    pub kinematics: Kinematics,
    /// Alignment limits.
    pub alignment: AlignmentParams,
    /// Detector parameters.
    pub detectors: DetectorParams,
    /// The gyro, when there is one.
    pub heading: Option<HeadingParams>,
}

impl MonitorSettings for MonitorParams {
    fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }
    fn alignment(&self) -> &AlignmentParams {
        &self.alignment
    }
    fn detectors(&self) -> &DetectorParams {
        &self.detectors
    }
    fn heading(&self) -> Option<&HeadingParams> {
        self.heading.as_ref()
    }
}
