//! A simulated robot: deterministic from a seed, pure (time is simulated), so that experiments,
//! tests and the mock shared-memory publishers (`faultmon-lab sim`) all see the same robot.
//!
//! The robot of a config drives between random waypoints in a building-sized area, in one of
//! three [`MotionProfile`]s: `differential-like` (it turns on the spot towards the next waypoint,
//! then drives with bounded acceleration and speed, steering as it goes), `holonomic` (it drives
//! straight to each waypoint in the world frame while turning to a random heading: strafing in
//! every direction), or `mixed` (a coin toss at each waypoint). A base whose lateral motion is
//! constrained always drives differential-like. Encoders are sampled at `encoder_hz` with slip noise and quantization; the
//! localization at `pose_hz`, `pose_latency_s` late, with a temporally correlated, bounded error
//! and rare small jumps. The gyro (when `imu` is on) is sampled with every encoder step: the true
//! yaw rate with white noise, a bias that starts at `gyro_bias_rad_s` and random-walks, and the
//! quantization of a 16-bit ±1000 °/s sensor; it draws from a random stream of its own, so that
//! every other output of a seed is the same with or without it. Faults start at their onset
//! time.

use faultmon_core::kinematics::{Kinematics, MAX_WHEELS};
use faultmon_core::se2::{wrap_angle, Se2};

/// How the simulated robot drives between waypoints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MotionProfile {
    /// Turn on the spot towards the waypoint, then drive forward, steering: the body-frame
    /// motion is almost always forward, like a differential base's.
    #[default]
    DifferentialLike,
    /// Straight to the waypoint in the world frame while turning to a random heading: the
    /// body-frame direction of travel changes all the time (a holonomic base strafing).
    Holonomic,
    /// Either, drawn at each waypoint.
    Mixed,
}

impl MotionProfile {
    /// Every profile, with its name.
    pub const ALL: [(MotionProfile, &'static str); 3] = [
        (MotionProfile::DifferentialLike, "differential-like"),
        (MotionProfile::Holonomic, "holonomic"),
        (MotionProfile::Mixed, "mixed"),
    ];

    /// The profile's name (as the command line spells it).
    pub fn name(self) -> &'static str {
        MotionProfile::ALL
            .iter()
            .find(|(p, _)| *p == self)
            .map_or("?", |(_, n)| n)
    }
}

impl std::str::FromStr for MotionProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<MotionProfile, String> {
        MotionProfile::ALL
            .iter()
            .find(|(_, n)| *n == s)
            .map(|(p, _)| *p)
            .ok_or_else(|| {
                format!("unknown motion profile {s:?}: differential-like, holonomic or mixed")
            })
    }
}

/// Noise and motion parameters. Every field is documented with its default.
#[derive(Clone, Debug, PartialEq)]
pub struct SimParams {
    /// How the robot drives. Default `differential-like`.
    pub profile: MotionProfile,
    /// PRNG seed (every run with the same seed and parameters is identical).
    pub seed: u64,
    /// Encoder sample rate (Hz). Default 100.
    pub encoder_hz: f64,
    /// Localization rate (Hz). Default 10.
    pub pose_hz: f64,
    /// Localization latency: time from the pose's stamp to its publication (s). Default 0.08.
    pub pose_latency_s: f64,
    /// Top speed (m/s). Default 0.75, an indoor service robot's pace.
    pub max_speed: f64,
    /// Acceleration limit (m/s²). Default 0.5.
    pub max_accel: f64,
    /// Top yaw rate (rad/s). Default 1.0.
    pub max_yaw_rate: f64,
    /// Yaw acceleration limit (rad/s²). Default 2.0.
    pub max_yaw_accel: f64,
    /// Side of the square area the waypoints are drawn in (m). Default 30.
    pub area_m: f64,
    /// Encoder resolution (ticks per wheel revolution). Default 4096.
    pub ticks_per_rev: f64,
    /// Slip: relative std of each wheel's travel per encoder step. Default 0.01.
    pub slip: f64,
    /// Localization error std in x and y (m), correlated over `pose_noise_tau_s`, clamped at 3σ. Default 0.02.
    pub pose_noise_m: f64,
    /// Localization heading error std (rad). Default 0.01.
    pub pose_noise_rad: f64,
    /// Correlation time of the localization error (s). Default 0.5.
    pub pose_noise_tau_s: f64,
    /// Rate of small localization jumps (per hour). Default 2.
    pub jumps_per_hour: f64,
    /// Size of a small jump (m); it decays with the correlation time. Default 0.05.
    pub jump_m: f64,
    /// Simulate an IMU (one sample per encoder step). Default true.
    pub imu: bool,
    /// Gyro white noise per sample (rad/s). Default 0.005.
    pub gyro_noise_rad_s: f64,
    /// Gyro bias at the start (rad/s). Default 0.0003 (the RB-Kairos standstill bias is
    /// 0.0001–0.0004).
    pub gyro_bias_rad_s: f64,
    /// Gyro bias random walk (rad/s per √s). Default 1e-5.
    pub gyro_bias_walk: f64,
    /// Gyro resolution (rad/s). Default 0.000533 (±1000 °/s over 16 bits).
    pub gyro_quantum_rad_s: f64,
    /// The robot stands still this long after the start before it drives (s), as a robot does
    /// while its localization initializes. Default 0.
    pub still_at_start_s: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            profile: MotionProfile::DifferentialLike,
            seed: 1,
            encoder_hz: 100.0,
            pose_hz: 10.0,
            pose_latency_s: 0.08,
            max_speed: 0.75,
            max_accel: 0.5,
            max_yaw_rate: 1.0,
            max_yaw_accel: 2.0,
            area_m: 30.0,
            ticks_per_rev: 4096.0,
            slip: 0.01,
            pose_noise_m: 0.02,
            pose_noise_rad: 0.01,
            pose_noise_tau_s: 0.5,
            jumps_per_hour: 2.0,
            jump_m: 0.05,
            imu: true,
            gyro_noise_rad_s: 0.005,
            gyro_bias_rad_s: 0.0003,
            gyro_bias_walk: 1e-5,
            gyro_quantum_rad_s: 1000.0_f64.to_radians() / 32768.0,
            still_at_start_s: 0.0,
        }
    }
}

/// A fault to inject.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultKind {
    /// One wheel's encoder reports (1 + ε)·d — the paper's fault.
    Scale {
        /// Wheel index.
        wheel: usize,
        /// Relative error ε.
        eps: f64,
    },
    /// One wheel's encoder is stuck at its value at the onset.
    Stuck {
        /// Wheel index.
        wheel: usize,
    },
    /// The robot stops against an unseen obstacle while the wheels keep turning.
    Collision,
    /// The localization jumps by `dx_m` (along the map x axis) and stays there.
    LocalizationJump {
        /// Jump size (m).
        dx_m: f64,
    },
    /// The localization drifts away along the map x axis.
    LocalizationDrift {
        /// Drift rate (m/s).
        rate_m_s: f64,
    },
    /// The localization publishes the same pose from the onset on.
    PoseFreeze,
    /// The localization's heading jumps by `dtheta_rad` and stays there.
    LocalizationYawJump {
        /// Jump (rad).
        dtheta_rad: f64,
    },
    /// The localization's heading drifts away at `rate_rad_s` from the onset: the fault that
    /// also corrupts its own word on the gyro's bias.
    LocalizationYawDrift {
        /// Drift rate (rad/s).
        rate_rad_s: f64,
    },
    /// The gyro's bias steps up by `rate_rad_s`.
    GyroBias {
        /// Added bias (rad/s).
        rate_rad_s: f64,
    },
    /// The gyro reads (1 + ε) of the yaw rate.
    GyroScale {
        /// Relative error ε.
        eps: f64,
    },
}

/// A fault and its onset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// When, in simulated seconds from the start.
    pub onset_s: f64,
}

/// One output of the simulator, in order of publication time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SimEvent {
    /// An encoder sample, published at its stamp.
    Encoder {
        /// Stamp (ns).
        stamp_ns: u64,
        /// Cumulative angles as reported.
        position_rad: [f64; MAX_WHEELS],
    },
    /// An IMU sample, published at its stamp.
    Imu {
        /// Stamp (ns).
        stamp_ns: u64,
        /// Angular velocity (rad/s), robot frame.
        angular_velocity_rad_s: [f64; 3],
        /// Linear acceleration (m/s²), gravity included.
        linear_acceleration_m_s2: [f64; 3],
    },
    /// A localization estimate.
    Pose {
        /// Time the pose refers to (ns).
        stamp_ns: u64,
        /// When it is published (ns).
        publish_ns: u64,
        /// The estimate.
        pose: Se2,
    },
}

impl SimEvent {
    /// When the event is published (ns).
    pub fn publish_ns(&self) -> u64 {
        match self {
            SimEvent::Encoder { stamp_ns, .. } | SimEvent::Imu { stamp_ns, .. } => *stamp_ns,
            SimEvent::Pose { publish_ns, .. } => *publish_ns,
        }
    }
}

/// xoshiro256** with a Gaussian on top: small, fast, and the same on every machine.
#[derive(Clone, Debug)]
pub struct Rng {
    s: [u64; 4],
    spare: Option<f64>,
}

impl Rng {
    /// Seeded through splitmix64.
    pub fn new(seed: u64) -> Rng {
        let mut z = seed;
        let mut next = || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^ (x >> 31)
        };
        Rng {
            s: [next(), next(), next(), next()],
            spare: None,
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let r = self.s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = self.s[1] << 17;
        self.s[2] ^= self.s[0];
        self.s[3] ^= self.s[1];
        self.s[1] ^= self.s[2];
        self.s[0] ^= self.s[3];
        self.s[2] ^= t;
        self.s[3] = self.s[3].rotate_left(45);
        r
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Standard normal (Box–Muller).
    pub fn gauss(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// The simulated robot.
#[derive(Clone, Debug)]
pub struct Simulator {
    p: SimParams,
    kin: Kinematics,
    faults: Vec<Fault>,
    rng: Rng,
    start_ns: u64,
    step: u64,
    pose: Se2,
    speed: f64,
    yaw_rate: f64,
    /// World-frame velocity on a holonomic leg (m/s).
    vel: (f64, f64),
    /// The heading a holonomic leg turns to.
    target_heading: f64,
    /// The current leg is driven holonomically.
    holonomic_leg: bool,
    waypoint: (f64, f64),
    true_angles: [f64; MAX_WHEELS],
    reported: [f64; MAX_WHEELS],
    pose_err: [f64; 3],
    jump: [f64; 2],
    frozen_pose: Option<Se2>,
    pending_pose: Option<SimEvent>,
    encoder_steps_per_pose: u64,
    /// The gyro's own random stream (see the module docs).
    gyro_rng: Rng,
    gyro_bias: f64,
}

impl Simulator {
    /// A robot with the config's wheels; stamps start at `start_ns`.
    pub fn new(
        kinematics: &Kinematics,
        params: SimParams,
        faults: Vec<Fault>,
        start_ns: u64,
    ) -> Simulator {
        let mut rng = Rng::new(params.seed);
        let half = params.area_m / 2.0;
        let waypoint = (
            (rng.uniform() - 0.5) * 2.0 * half,
            (rng.uniform() - 0.5) * 2.0 * half,
        );
        let per_pose = (params.encoder_hz / params.pose_hz).round().max(1.0) as u64;
        let holonomic_leg = !kinematics.lateral_constrained()
            && match params.profile {
                MotionProfile::DifferentialLike => false,
                MotionProfile::Holonomic => true,
                MotionProfile::Mixed => rng.uniform() < 0.5,
            };
        // Only the profiles that need them draw these, so a differential-like run is the same
        // random stream (the same robot) as before profiles existed.
        let target_heading = if params.profile == MotionProfile::DifferentialLike {
            0.0
        } else {
            (rng.uniform() - 0.5) * 2.0 * std::f64::consts::PI
        };
        Simulator {
            vel: (0.0, 0.0),
            target_heading,
            holonomic_leg,
            kin: kinematics.clone(),
            faults,
            rng,
            start_ns,
            step: 0,
            pose: Se2::IDENTITY,
            speed: 0.0,
            yaw_rate: 0.0,
            waypoint,
            true_angles: [0.0; MAX_WHEELS],
            reported: [0.0; MAX_WHEELS],
            pose_err: [0.0; 3],
            jump: [0.0; 2],
            frozen_pose: None,
            pending_pose: None,
            encoder_steps_per_pose: per_pose,
            gyro_rng: Rng::new(params.seed ^ 0x9e37_79b9_7f4a_7c15),
            gyro_bias: params.gyro_bias_rad_s,
            p: params,
        }
    }

    /// Wheels simulated.
    pub fn wheel_count(&self) -> usize {
        self.kin.wheel_count()
    }

    /// The true pose now.
    pub fn true_pose(&self) -> Se2 {
        self.pose
    }

    fn active(&self, t_s: f64) -> impl Iterator<Item = &FaultKind> + '_ {
        self.faults
            .iter()
            .filter(move |f| t_s >= f.onset_s)
            .map(|f| &f.kind)
    }

    /// Advances one encoder step; returns the encoder sample and, every pose period, a pose
    /// (to be published `pose_latency_s` after its stamp). Call [`Simulator::events`] for both
    /// in publication order.
    fn advance(&mut self) -> (SimEvent, Option<SimEvent>, Option<SimEvent>) {
        let dt = 1.0 / self.p.encoder_hz;
        self.step += 1;
        let t_s = self.step as f64 * dt;
        let stamp_ns = self.start_ns + (t_s * 1e9).round() as u64;

        let cmd = self.control(dt);
        let collided = self.active(t_s).any(|f| matches!(f, FaultKind::Collision));
        let mut w = [0.0; MAX_WHEELS];
        self.kin.wheels_from_body(cmd, &mut w);
        if !collided {
            self.pose = self.pose.compose(&Se2::exp(cmd[0], cmd[1], cmd[2]));
        }
        let faults: Vec<FaultKind> = self.active(t_s).copied().collect();
        // The draws keep their order (wheels, localization error, gyro): a seed's run stays the same.
        let position_rad = self.turn_wheels(&w, &faults);
        self.drift_localization(dt);
        let enc = SimEvent::Encoder {
            stamp_ns,
            position_rad,
        };
        let imu = self.p.imu.then(|| {
            self.gyro(
                stamp_ns,
                if collided { 0.0 } else { cmd[2] / dt },
                dt,
                &faults,
            )
        });
        let pose = (self.step % self.encoder_steps_per_pose == 0)
            .then(|| self.localization(stamp_ns, t_s, &faults));
        (enc, pose, imu)
    }

    /// The wheels turn by `w` as commanded (against an obstacle too); slip and the wheel faults
    /// perturb what they report, quantized to the encoder's ticks.
    fn turn_wheels(&mut self, w: &[f64; MAX_WHEELS], faults: &[FaultKind]) -> [f64; MAX_WHEELS] {
        let n = self.kin.wheel_count();
        let quantum = 2.0 * std::f64::consts::PI / self.p.ticks_per_rev;
        for i in 0..n {
            self.true_angles[i] += w[i];
            let mut d = w[i] * (1.0 + self.p.slip * self.rng.gauss());
            for f in faults {
                match *f {
                    FaultKind::Scale { wheel, eps } if wheel == i => d *= 1.0 + eps,
                    FaultKind::Stuck { wheel } if wheel == i => d = 0.0,
                    _ => {}
                }
            }
            self.reported[i] += d;
        }
        let mut position_rad = [0.0; MAX_WHEELS];
        for i in 0..n {
            position_rad[i] = (self.reported[i] / quantum).round() * quantum;
        }

        position_rad
    }

    /// The localization's error: first-order Gauss–Markov, bounded; rare jumps, decaying.
    fn drift_localization(&mut self, dt: f64) {
        let a = (-dt / self.p.pose_noise_tau_s).exp();
        let b = (1.0 - a * a).sqrt();
        let sd = [
            self.p.pose_noise_m,
            self.p.pose_noise_m,
            self.p.pose_noise_rad,
        ];
        for k in 0..3 {
            self.pose_err[k] = (a * self.pose_err[k] + b * sd[k] * self.rng.gauss())
                .clamp(-3.0 * sd[k], 3.0 * sd[k]);
        }
        if self.rng.uniform() < self.p.jumps_per_hour * dt / 3600.0 {
            let ang = self.rng.uniform() * 2.0 * std::f64::consts::PI;
            self.jump = [self.p.jump_m * ang.cos(), self.p.jump_m * ang.sin()];
        }
        self.jump = [self.jump[0] * a, self.jump[1] * a];
    }

    /// The gyro's sample at the body's true yaw rate: bias walk, noise, the gyro faults, the
    /// quantum; the other axes noise only.
    fn gyro(&mut self, stamp_ns: u64, true_rate: f64, dt: f64, faults: &[FaultKind]) -> SimEvent {
        self.gyro_bias += self.p.gyro_bias_walk * dt.sqrt() * self.gyro_rng.gauss();
        let mut w = true_rate + self.gyro_bias + self.p.gyro_noise_rad_s * self.gyro_rng.gauss();
        for f in faults {
            match *f {
                FaultKind::GyroBias { rate_rad_s } => w += rate_rad_s,
                FaultKind::GyroScale { eps } => w += eps * true_rate,
                _ => {}
            }
        }
        let q = self.p.gyro_quantum_rad_s;
        let quant = |v: f64| if q > 0.0 { (v / q).round() * q } else { v };
        let noise = |r: &mut Rng| 0.002 * r.gauss();
        SimEvent::Imu {
            stamp_ns,
            angular_velocity_rad_s: [
                quant(noise(&mut self.gyro_rng)),
                quant(noise(&mut self.gyro_rng)),
                quant(w),
            ],
            linear_acceleration_m_s2: [
                0.05 * self.gyro_rng.gauss(),
                0.05 * self.gyro_rng.gauss(),
                9.80665 + 0.05 * self.gyro_rng.gauss(),
            ],
        }
    }

    /// Seconds since the onset of the active fault `f` (0 if it is not one of the run's).
    fn since(&self, f: &FaultKind, t_s: f64) -> f64 {
        self.faults
            .iter()
            .find(|g| g.kind == *f)
            .map_or(0.0, |g| t_s - g.onset_s)
    }

    /// The localization's pose: the truth with its error, and the localization faults.
    fn localization(&mut self, stamp_ns: u64, t_s: f64, faults: &[FaultKind]) -> SimEvent {
        let mut est = Se2::new(
            self.pose.x + self.pose_err[0] + self.jump[0],
            self.pose.y + self.pose_err[1] + self.jump[1],
            self.pose.theta + self.pose_err[2],
        );
        for f in faults {
            match *f {
                FaultKind::LocalizationJump { dx_m } => est.x += dx_m,
                FaultKind::LocalizationYawJump { dtheta_rad } => est.theta += dtheta_rad,
                FaultKind::LocalizationDrift { rate_m_s } => est.x += rate_m_s * self.since(f, t_s),
                FaultKind::LocalizationYawDrift { rate_rad_s } => {
                    est.theta += rate_rad_s * self.since(f, t_s);
                }
                FaultKind::PoseFreeze => est = *self.frozen_pose.get_or_insert(est),
                _ => {}
            }
        }
        let latency = (self.p.pose_latency_s * 1e9).round() as u64;
        SimEvent::Pose {
            stamp_ns,
            publish_ns: stamp_ns + latency,
            pose: est,
        }
    }

    /// The controller's body-frame motion for one step of `dt`, within the acceleration limits.
    fn control(&mut self, dt: f64) -> [f64; 3] {
        if (self.step as f64) < self.p.still_at_start_s * self.p.encoder_hz {
            return [0.0; 3];
        }
        let (dx, dy) = (self.waypoint.0 - self.pose.x, self.waypoint.1 - self.pose.y);
        let dist = dx.hypot(dy);
        if dist < 0.3 {
            let half = self.p.area_m / 2.0;
            self.waypoint = (
                (self.rng.uniform() - 0.5) * 2.0 * half,
                (self.rng.uniform() - 0.5) * 2.0 * half,
            );
            if self.p.profile != MotionProfile::DifferentialLike {
                self.target_heading = (self.rng.uniform() - 0.5) * 2.0 * std::f64::consts::PI;
            }
            let holonomic = !self.kin.lateral_constrained()
                && match self.p.profile {
                    MotionProfile::DifferentialLike => false,
                    MotionProfile::Holonomic => true,
                    MotionProfile::Mixed => self.rng.uniform() < 0.5,
                };
            // Carry the velocity over from one way of driving to the other.
            let (c, s) = (self.pose.theta.cos(), self.pose.theta.sin());
            if holonomic && !self.holonomic_leg {
                self.vel = (self.speed * c, self.speed * s);
            } else if !holonomic && self.holonomic_leg {
                self.speed = (self.vel.0 * c + self.vel.1 * s).max(0.0);
            }
            self.holonomic_leg = holonomic;
        }
        let want_speed = self
            .p
            .max_speed
            .min((2.0 * self.p.max_accel * (dist - 0.2).max(0.0)).sqrt());
        let target = if self.holonomic_leg {
            self.target_heading
        } else {
            dy.atan2(dx)
        };
        let heading_err = wrap_angle(target - self.pose.theta);
        let want_yaw = (2.0 * heading_err).clamp(-self.p.max_yaw_rate, self.p.max_yaw_rate);
        let dw =
            (want_yaw - self.yaw_rate).clamp(-self.p.max_yaw_accel * dt, self.p.max_yaw_accel * dt);
        self.yaw_rate += dw;
        if self.holonomic_leg {
            // Straight at the waypoint in the world frame, whatever the heading.
            let (ux, uy) = if dist > 1e-9 {
                (dx / dist, dy / dist)
            } else {
                (0.0, 0.0)
            };
            let (wx, wy) = (ux * want_speed - self.vel.0, uy * want_speed - self.vel.1);
            let dv = wx.hypot(wy);
            let lim = self.p.max_accel * dt;
            let k = if dv > lim { lim / dv } else { 1.0 };
            self.vel = (self.vel.0 + wx * k, self.vel.1 + wy * k);
            let (c, s) = (self.pose.theta.cos(), self.pose.theta.sin());
            let (bx, by) = (
                c * self.vel.0 + s * self.vel.1,
                -s * self.vel.0 + c * self.vel.1,
            );
            [bx * dt, by * dt, self.yaw_rate * dt]
        } else {
            // Turn on the spot towards the waypoint, then drive, slowing down near it.
            let want = if heading_err.abs() > 0.4 {
                0.0
            } else {
                want_speed
            };
            let dv = (want - self.speed).clamp(-self.p.max_accel * dt, self.p.max_accel * dt);
            self.speed += dv;
            [self.speed * dt, 0.0, self.yaw_rate * dt]
        }
    }

    /// Runs the simulation up to `until_ns` of publication time, handing each event to `f` in
    /// publication order.
    pub fn run_until(&mut self, until_ns: u64, f: &mut impl FnMut(&SimEvent)) {
        loop {
            let next_enc =
                self.start_ns + (((self.step + 1) as f64 / self.p.encoder_hz) * 1e9).round() as u64;
            if let Some(p) = self.pending_pose {
                if p.publish_ns() <= next_enc.min(until_ns) {
                    self.pending_pose = None;
                    f(&p);
                    continue;
                }
            }
            if next_enc > until_ns {
                return;
            }
            let (enc, pose, imu) = self.advance();
            f(&enc);
            if let Some(i) = imu {
                f(&i);
            }
            if let Some(p) = pose {
                // At most one pose in flight: the latency is shorter than a pose period by config.
                if let Some(old) = self.pending_pose.replace(p) {
                    f(&old);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> Kinematics {
        faultmon_core::testing::omni4()
    }

    fn record(seed: u64, faults: Vec<Fault>) -> Vec<SimEvent> {
        let p = SimParams {
            seed,
            ..SimParams::default()
        };
        let mut s = Simulator::new(&cfg(), p, faults, 1_000_000_000);
        let mut out = vec![];
        s.run_until(61_000_000_000, &mut |e| out.push(*e));
        out
    }

    #[test]
    fn deterministic_for_a_seed_and_different_across_seeds() {
        let a = record(7, vec![]);
        let b = record(7, vec![]);
        let c = record(8, vec![]);
        assert_eq!(a, b);
        assert_ne!(a, c);
        // 60 s at 100 Hz / 10 Hz, in publication order.
        assert_eq!(
            a.iter()
                .filter(|e| matches!(e, SimEvent::Encoder { .. }))
                .count(),
            6000
        );
        assert!(
            a.iter()
                .filter(|e| matches!(e, SimEvent::Pose { .. }))
                .count()
                >= 599
        );
        assert!(a.windows(2).all(|w| w[0].publish_ns() <= w[1].publish_ns()));
    }

    #[test]
    fn robot_moves_at_indoor_speed_and_collision_stops_it() {
        let p = SimParams::default();
        let mut s = Simulator::new(&cfg(), p.clone(), vec![], 0);
        s.run_until(60_000_000_000, &mut |_| {});
        let moved = s.true_pose().x.hypot(s.true_pose().y);
        assert!(moved > 3.0, "{moved}");
        let mut s = Simulator::new(
            &cfg(),
            p,
            vec![Fault {
                kind: FaultKind::Collision,
                onset_s: 10.0,
            }],
            0,
        );
        s.run_until(10_000_000_000, &mut |_| {});
        let at = s.true_pose();
        s.run_until(20_000_000_000, &mut |_| {});
        assert_eq!(s.true_pose(), at);
    }
}
