//! Parameters for tests, examples and benchmarks of the core alone: the values a config file
//! that names only its robot gets (the config layer is their authority; a test of the `faultmon`
//! crate keeps these equal to its defaults).

use crate::kinematics::{presets, Kinematics, Lateral};
use crate::params::{AlignmentParams, DetectorKind, DetectorParams};

const MS: u64 = 1_000_000;

/// The default alignment limits.
pub fn alignment() -> AlignmentParams {
    AlignmentParams {
        max_pose_interval_ns: 500 * MS,
        max_encoder_gap_ns: 100 * MS,
        repeat_hold_ns: 300 * MS,
        max_wheel_rate_rad_s: 200.0,
        encoder_history: 4096,
        pose_queue: 64,
    }
}

/// The default detector parameters (CUSUM, the wheel-space test and the sequential wheel test
/// active).
pub fn detectors() -> DetectorParams {
    DetectorParams {
        active: DetectorKind::Cusum.bit()
            | DetectorKind::Wheel.bit()
            | DetectorKind::WheelSeq.bit(),
        mu_minus: [-0.001; 3],
        mu_plus: [0.001; 3],
        sigma2: [0.001; 3],
        p_thresh: [0.01; 3],
        window_ns: 5_000 * MS,
        window_sum_std: [0.0234, 0.0251, 0.0095],
        window_p_thresh: [4.6e-6; 3],
        cusum_threshold: [0.173, 0.167, 0.069],
        cusum_reference_ns: 100_000_000,
        wheel_chunk_ns: 1_000 * MS,
        wheel_window_chunks: 10,
        wheel_margin: 0.05,
        wheel_z: 4.83,
        wheel_min_travel_m: 0.53,
        wheel_seq_margin: 0.01,
        wheel_seq_noise_m: 0.0266,
        wheel_seq_min_eps: 0.1,
        wheel_seq_threshold: 14.9,
        warn_fraction: 0.7,
    }
}

/// The default gyro and heading-test parameters (the config layer's defaults).
pub fn heading() -> crate::params::HeadingParams {
    crate::params::HeadingParams {
        history: 4096,
        max_gap_ns: 100 * MS,
        max_wait_ns: 200 * MS,
        max_rate_rad_s: 35.0,
        gyro_scale: 1.0,
        initial_bias_rad_s: 0.0,
        initial_bias_std_rad_s: 0.005,
        bias_limit_rad_s: 0.02,
        noise_density: 0.001,
        bias_tau_still_ns: 30_000 * MS,
        bias_tau_moving_ns: 120_000 * MS,
        still_travel_m: 1e-4,
        mu_minus: [-0.001; 3],
        mu_plus: [0.001; 3],
        cusum_threshold: [0.05, 0.05, 0.069],
        cusum_reference_ns: 100_000_000,
        window_ns: 5_000 * MS,
        window_sum_std: [0.01, 0.02, 0.02],
        attribution_z: 3.0,
        attribution_margin: 3.0,
        attribution_persist: 3,
        jump_z: 6.0,
        consistency_noise_m: 0.0,
        wheel_yaw_ratio: 1.0,
        wheel_heading_noise_rad: 0.0,
        wheel_heading_margin: 0.03,
    }
}

/// The CoBot-like omni4 base of the tests: radius 0.1 m, wheels at (±0.2, ±0.2) m.
pub fn omni4() -> Kinematics {
    Kinematics::new(&presets::omni4(0.1, 0.2, 0.2), Lateral::Free).expect("a valid preset")
}

/// A differential base: radius 0.1 m, half width 0.2 m.
pub fn differential() -> Kinematics {
    Kinematics::new(&presets::differential(0.1, 0.2), Lateral::Constrained).expect("a valid preset")
}

/// One generated encoder sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveEncoder {
    /// Sensor time (ns).
    pub stamp_ns: u64,
    /// Cumulative angles as the encoders report them (rad).
    pub angles_rad: [f64; crate::kinematics::MAX_WHEELS],
}

/// One generated pose (the true pose: localization without noise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrivePose {
    /// Sensor time (ns).
    pub stamp_ns: u64,
    /// The pose.
    pub pose: crate::se2::Se2,
}

/// A generated drive: noise-free encoders and poses of one motion.
#[derive(Clone, Debug, Default)]
pub struct Drive {
    /// Encoder samples, the first at the start.
    pub encoders: Vec<DriveEncoder>,
    /// Poses, the first at the start.
    pub poses: Vec<DrivePose>,
}

/// Integrates `steps` encoder periods at `enc_hz`, the body twist (per second) of step `i`
/// given by `twist(i)`, with a pose every `pose_every` steps; wheel `i` reports `scale[i]` of
/// its travel (1 everywhere: a consistent drive). Starts at 5 s, pose (1, −2, 0.3). The one
/// generator of the tests, the benchmarks and the property tests, so they drive alike.
pub fn drive_with(
    kin: &Kinematics,
    steps: u32,
    enc_hz: u32,
    pose_every: u32,
    mut twist: impl FnMut(u32) -> [f64; 3],
    scale: [f64; crate::kinematics::MAX_WHEELS],
) -> Drive {
    use crate::kinematics::MAX_WHEELS;
    use crate::se2::Se2;
    let n = kin.wheel_count();
    let dt_ns = 1_000_000_000 / u64::from(enc_hz.max(1));
    let dt = dt_ns as f64 * 1e-9;
    let mut pose = Se2::new(1.0, -2.0, 0.3);
    let mut reported = [0.0; MAX_WHEELS];
    let mut t = 5_000_000_000u64;
    let mut out = Drive {
        encoders: vec![DriveEncoder {
            stamp_ns: t,
            angles_rad: reported,
        }],
        poses: vec![DrivePose { stamp_ns: t, pose }],
    };
    for i in 0..steps {
        let v = twist(i);
        let v = if kin.lateral_constrained() {
            [v[0], 0.0, v[2]]
        } else {
            v
        };
        let m = [v[0] * dt, v[1] * dt, v[2] * dt];
        let mut w = [0.0; MAX_WHEELS];
        kin.wheels_from_body(m, &mut w);
        t += dt_ns;
        pose = pose.compose(&Se2::exp(m[0], m[1], m[2]));
        for k in 0..n {
            reported[k] += w[k] * scale[k];
        }
        out.encoders.push(DriveEncoder {
            stamp_ns: t,
            angles_rad: reported,
        });
        if (i + 1) % pose_every.max(1) == 0 {
            out.poses.push(DrivePose { stamp_ns: t, pose });
        }
    }
    out
}

/// [`drive_with`] over `segments` of (encoder steps, twist per second); wheel `faulty.0`
/// reports `1 + faulty.1` of its travel.
pub fn drive(
    kin: &Kinematics,
    segments: &[(u32, [f64; 3])],
    enc_hz: u32,
    pose_every: u32,
    faulty: Option<(usize, f64)>,
) -> Drive {
    let mut scale = [1.0; crate::kinematics::MAX_WHEELS];
    if let Some((w, eps)) = faulty {
        if let Some(s) = scale.get_mut(w) {
            *s = 1.0 + eps;
        }
    }
    let steps: u32 = segments.iter().map(|s| s.0).sum();
    // The twist of step i: the segment it falls in.
    let twist = |i: u32| {
        let mut left = i;
        for &(n, v) in segments {
            if left < n {
                return v;
            }
            left -= n;
        }
        [0.0; 3]
    };
    drive_with(kin, steps, enc_hz, pose_every, twist, scale)
}
