//! `faultmon-lab experiment --suite`: the detection study on more than one robot. Each case — a base
//! (geometry), a motion profile, a noise level — is first tuned the way a robot owner would
//! tune it: one simulated hour of its own normal driving (seed 300, disjoint from the test runs'
//! 1000… and the false-alarm runs' 50000…) recorded, `faultmon-lab tune` on it for 0.001 false alarms
//! per hour with `cusum`, `wheel` and `wheel-seq` active; then the same table as the one-robot
//! study, on the tuned config.

use super::study::{experiment, Study};
use crate::error::LabError;
use crate::sim::{MotionProfile, SimParams};
use faultmon_config::raw::RawConfig;
use faultmon_config::Config;

/// The rate each case is tuned for: 0.001 per hour, so that 100 simulated hours expect 0.1
/// false alarms (at 0.01 per hour they would expect one).
pub const SUITE_FALSE_ALARMS_PER_HOUR: f64 = 0.001;

/// One robot of the suite.
#[derive(Clone, Copy, Debug)]
pub struct Case {
    /// What the table calls it.
    pub name: &'static str,
    /// Its `[robot]` section.
    pub robot_toml: &'static str,
    /// How it drives.
    pub profile: MotionProfile,
    /// Its slip and localization noise relative to the simulator's defaults.
    pub noise: f64,
}

const COBOT: &str =
    "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n";
const MECANUM: &str = "[robot]\ngeometry = \"mecanum4\"\nwheel_radius_m = 0.125\nhalf_length_m = 0.25\nhalf_width_m = 0.21\n";
const DIFFERENTIAL: &str =
    "[robot]\ngeometry = \"differential\"\nwheel_radius_m = 0.08\nhalf_width_m = 0.2\n";

/// The robots of the suite.
pub const CASES: [Case; 7] = [
    Case {
        name: "CoBot omni4",
        robot_toml: COBOT,
        profile: MotionProfile::DifferentialLike,
        noise: 1.0,
    },
    Case {
        name: "CoBot omni4",
        robot_toml: COBOT,
        profile: MotionProfile::Holonomic,
        noise: 1.0,
    },
    Case {
        name: "CoBot omni4",
        robot_toml: COBOT,
        profile: MotionProfile::Mixed,
        noise: 1.0,
    },
    Case {
        name: "CoBot omni4",
        robot_toml: COBOT,
        profile: MotionProfile::Holonomic,
        noise: 0.5,
    },
    Case {
        name: "CoBot omni4",
        robot_toml: COBOT,
        profile: MotionProfile::Holonomic,
        noise: 2.0,
    },
    Case {
        name: "mecanum4 (RB-Kairos-like)",
        robot_toml: MECANUM,
        profile: MotionProfile::Mixed,
        noise: 1.0,
    },
    Case {
        name: "differential",
        robot_toml: DIFFERENTIAL,
        profile: MotionProfile::DifferentialLike,
        noise: 1.0,
    },
];

/// The simulator of a case (its seed set by each run).
pub fn robot(case: &Case) -> SimParams {
    let d = SimParams::default();
    SimParams {
        profile: case.profile,
        slip: d.slip * case.noise,
        pose_noise_m: d.pose_noise_m * case.noise,
        pose_noise_rad: d.pose_noise_rad * case.noise,
        jump_m: d.jump_m * case.noise,
        ..d
    }
}

/// The config of a case before tuning: `base` with the case's robot and every wheel test active.
fn untuned(base: &Config, case: &Case) -> Result<Config, LabError> {
    let geometry = Config::from_toml(case.robot_toml, case.name)?;
    let mut raw: RawConfig = base.raw.clone();
    raw.robot = geometry.raw.robot.clone();
    raw.detectors.active = ["cusum", "wheel", "wheel-seq"].map(String::from).to_vec();
    Ok(Config::validate(raw)?)
}

/// Tunes each case on an hour of its own normal driving, prints its table and returns them all
/// (as `docs/results/suite.md` holds them).
pub fn suite(base: &Config, study: &Study) -> Result<String, LabError> {
    let mut out = String::new();
    for case in &CASES {
        let cfg = untuned(base, case)?;
        let sim = robot(case);
        let normal = crate::publishers::record(
            &cfg,
            &SimParams {
                seed: 300,
                ..sim.clone()
            },
            &[],
            3600.0,
        );
        let p = crate::tune::propose(&cfg, &[normal], SUITE_FALSE_ALARMS_PER_HOUR, None)?;
        let tuned = Config::validate(p.raw)?;
        let d = &tuned.detectors;
        let header = format!(
            "\n## {}, {} motion, noise ×{}: tuned on one simulated hour (seed 300) for 0.001 false alarms per hour: margin {:.3} (wheel-seq {:.3}), wheel z {:.2}, wheel-seq noise {:.4} m per chunk, threshold {:.1}, smallest fault {:.2}; CUSUM h {:.3} / {:.3} / {:.3}\n",
            case.name,
            case.profile.name(),
            case.noise,
            d.wheel_margin,
            d.wheel_seq_margin,
            d.wheel_z,
            d.wheel_seq_noise_m,
            d.wheel_seq_threshold,
            d.wheel_seq_min_eps,
            d.cusum_threshold[0],
            d.cusum_threshold[1],
            d.cusum_threshold[2],
        );
        println!("{header}");
        out.push_str(&header);
        out.push('\n');
        out.push_str(&experiment(&tuned, &sim, study, None)?);
    }
    Ok(out)
}
