//! Parameters for tests, examples and benchmarks of the core alone: the values a config file
//! that names only its robot gets (the config layer is their authority; a test of the `faultmon`
//! crate keeps these equal to its defaults).

use crate::kinematics::{presets, Kinematics};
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

/// The default detector parameters (CUSUM and the wheel-space test active).
pub fn detectors() -> DetectorParams {
    DetectorParams {
        active: DetectorKind::Cusum.bit() | DetectorKind::Wheel.bit(),
        mu_minus: [-0.001; 3],
        mu_plus: [0.001; 3],
        sigma2: [0.001; 3],
        p_thresh: [0.01; 3],
        window_ns: 5_000 * MS,
        window_sum_std: [0.0234, 0.0251, 0.0095],
        window_p_thresh: [4.6e-6; 3],
        cusum_threshold: [0.173, 0.167, 0.069],
        wheel_chunk_ns: 1_000 * MS,
        wheel_window_chunks: 10,
        wheel_margin: 0.05,
        wheel_z: 4.83,
        wheel_min_travel_m: 0.3,
    }
}

/// The CoBot-like omni4 base of the tests: radius 0.1 m, wheels at (±0.2, ±0.2) m.
pub fn omni4() -> Kinematics {
    Kinematics::new(&presets::omni4(0.1, 0.2, 0.2), false).expect("a valid preset")
}

/// A differential base: radius 0.1 m, half width 0.2 m.
pub fn differential() -> Kinematics {
    Kinematics::new(&presets::differential(0.1, 0.2), true).expect("a valid preset")
}

/// Monitor parameters of the omni4 base with the defaults.
pub fn omni4_params() -> crate::params::MonitorParams {
    crate::params::MonitorParams {
        kinematics: omni4(),
        alignment: alignment(),
        detectors: detectors(),
    }
}
