//! The monitor on the simulated robot: normal driving stays quiet, injected faults are found.

use crate::util::shipped_config;
use faultmon::config::Config;
use faultmon::monitor::Verdict;
use faultmon::sim::{Fault, FaultKind};

/// Runs `seconds` of simulation through the monitor (the experiment's own driver); returns the verdicts.
pub fn run(cfg: &Config, seed: u64, faults: Vec<Fault>, seconds: f64) -> Vec<Verdict> {
    let mut out = Vec::new();
    faultmon::lab::experiment::simulate(cfg, seed, faults, seconds, &mut |v| out.push(*v));
    out
}

/// Seconds from the onset to the first fault, if any.
pub fn delay(verdicts: &[Verdict], onset_s: f64) -> Option<f64> {
    let onset_ns = 1_000_000_000 + (onset_s * 1e9) as u64;
    verdicts
        .iter()
        .find(|v| v.fault && v.observation.t1_ns >= onset_ns)
        .map(|v| (v.observation.t1_ns - onset_ns) as f64 * 1e-9)
}

#[test]
fn normal_driving_raises_no_alarm_with_the_shipped_config() {
    let cfg = shipped_config();
    for seed in 1..=3 {
        let v = run(&cfg, seed, vec![], 600.0);
        let faults = v.iter().filter(|v| v.fault).count();
        let fired: u8 = v.iter().fold(0, |a, v| a | v.fired);
        eprintln!(
            "seed {seed}: {} observations, {faults} faults, fired bits {fired:04b}",
            v.len()
        );
        assert_eq!(faults, 0, "seed {seed}");
    }
}

#[test]
fn scaled_wheel_and_collision_are_detected() {
    let cfg = shipped_config();
    for (kind, within_s) in [
        (
            FaultKind::Scale {
                wheel: 1,
                eps: -0.3,
            },
            15.0,
        ),
        (FaultKind::Scale { wheel: 2, eps: 0.2 }, 20.0),
        (FaultKind::Collision, 2.0),
        (FaultKind::PoseFreeze, 3.0),
        (FaultKind::Stuck { wheel: 0 }, 10.0),
    ] {
        let v = run(
            &cfg,
            11,
            vec![Fault {
                kind,
                onset_s: 60.0,
            }],
            120.0,
        );
        let d = delay(&v, 60.0);
        let before = v
            .iter()
            .filter(|v| v.fault && v.observation.t1_ns < 61_000_000_000)
            .count();
        eprintln!("{kind:?}: delay {d:?}");
        assert_eq!(before, 0);
        assert!(d.is_some_and(|d| d <= within_s), "{kind:?}: {d:?}");
    }
}

/// The shipped thresholds keep a margin: over 2 simulated hours of normal driving (seeds the
/// tuning did not see) the CUSUM stays below 90 % of its threshold and the wheel test's excess
/// below 90 % of its z. (They were set for 0.01 false alarms per hour, so a 2 h maximum is
/// expected within some tens of percent of them.)
#[test]
fn shipped_thresholds_keep_a_margin_on_normal_driving() {
    let cfg = shipped_config();
    let (mut max, mut zmax) = ([0.0f64; 3], f64::NEG_INFINITY);
    for seed in 200..204 {
        for v in run(&cfg, seed, vec![], 1800.0) {
            for d in 0..3 {
                max[d] = max[d].max(v.cusum[d].upper.max(v.cusum[d].lower));
            }
            for w in v.wheels.iter().filter(|w| w.evaluated) {
                zmax = zmax.max(w.z_excess);
            }
        }
    }
    eprintln!("2 h normal: CUSUM max {max:?}, wheel z max {zmax:.2}");
    for d in 0..3 {
        assert!(
            max[d] < 0.9 * cfg.detectors.cusum_threshold[d],
            "dim {d}: {max:?}"
        );
    }
    assert!(zmax < 0.9 * cfg.detectors.wheel_z, "{zmax}");
}
