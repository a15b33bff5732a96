//! Shared helpers: the binary under test, generated robot streams.
#![allow(dead_code)]

use faultmon::config::Config;
use faultmon::kinematics::MAX_WHEELS;
use faultmon::se2::Se2;
use std::path::PathBuf;

/// The `faultmon` binary cargo built for this test run.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_faultmon"))
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped config.
pub fn shipped_config() -> Config {
    Config::from_file(&root().join("config/faultmon.toml")).expect("shipped config is valid")
}

/// A generated drive: piecewise-constant body twists, integrated exactly.
pub struct Drive {
    /// Encoder samples: (stamp, cumulative angles).
    pub encoders: Vec<(u64, [f64; MAX_WHEELS])>,
    /// Poses: (stamp, pose).
    pub poses: Vec<(u64, Se2)>,
}

/// Integrates `segments` of (duration in encoder steps, twist per second) at `enc_hz`, poses
/// every `pose_every` encoder steps; wheel `faulty` reports `(1 + eps)` of its travel.
pub fn drive(
    cfg: &Config,
    segments: &[(u32, [f64; 3])],
    enc_hz: u32,
    pose_every: u32,
    faulty: Option<(usize, f64)>,
) -> Drive {
    let k = &cfg.kinematics;
    let n = k.wheel_count();
    let dt_ns = 1_000_000_000 / enc_hz as u64;
    let dt = dt_ns as f64 * 1e-9;
    let mut pose = Se2::new(1.0, -2.0, 0.3);
    let mut angles = [0.0; MAX_WHEELS];
    let mut reported = [0.0; MAX_WHEELS];
    let mut t = 5_000_000_000u64;
    let mut step = 0u32;
    let mut out = Drive {
        encoders: vec![(t, reported)],
        poses: vec![(t, pose)],
    };
    for &(steps, twist) in segments {
        let twist = if k.lateral_constrained() {
            [twist[0], 0.0, twist[2]]
        } else {
            twist
        };
        let m = [twist[0] * dt, twist[1] * dt, twist[2] * dt];
        let mut w = [0.0; MAX_WHEELS];
        k.wheels_from_body(m, &mut w);
        for _ in 0..steps {
            t += dt_ns;
            step += 1;
            pose = pose.compose(&Se2::exp(m[0], m[1], m[2]));
            for i in 0..n {
                angles[i] += w[i];
                let scale = match faulty {
                    Some((f, eps)) if f == i => 1.0 + eps,
                    _ => 1.0,
                };
                reported[i] += w[i] * scale;
            }
            out.encoders.push((t, reported));
            if step % pose_every == 0 {
                out.poses.push((t, pose));
            }
        }
    }
    out
}
