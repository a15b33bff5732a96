//! The monitor on the simulated robot: normal driving stays quiet, injected faults are found.

use crate::util::shipped_config;
use faultmon_config::Config;
use faultmon_core::monitor::Verdict;
use faultmon_lab::sim::{Fault, FaultKind};

/// Runs `seconds` of simulation through the monitor (the experiment's own driver); returns the verdicts.
pub fn run(cfg: &Config, seed: u64, faults: Vec<Fault>, seconds: f64) -> Vec<Verdict> {
    let mut out = Vec::new();
    faultmon_lab::experiment::simulate(cfg, seed, faults, seconds, &mut |v| out.push(*v));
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

/// The motion profiles drive as named: differential-like almost never moves sideways in the
/// body frame; holonomic strafes in every direction (its body-frame direction of travel turns
/// all the way round), which a scaled wheel's body-frame bias follows; a differential base
/// drives differential-like whatever is asked. And the shipped config stays quiet on a holonomic
/// CoBot, while the sequential wheel test, fed the same chunks, finds a scaled wheel.
#[test]
fn motion_profiles_drive_as_named() {
    use faultmon_lab::sim::{MotionProfile, SimEvent, SimParams, Simulator};
    let cfg = shipped_config();
    let sideways = |kin: &faultmon_core::kinematics::Kinematics, profile: MotionProfile| {
        let params = SimParams {
            seed: 5,
            profile,
            ..SimParams::default()
        };
        let mut sim = Simulator::new(kin, params, vec![], 0);
        let (mut last, mut side, mut moving) = (sim.true_pose(), 0u32, 0u32);
        let mut quadrants = [false; 4];
        let mut encoders = 0u64;
        // Ten minutes, the true body-frame motion every 0.1 s.
        for step in 1..=6000u64 {
            sim.run_until(step * 100_000_000, &mut |e| {
                encoders += u64::from(matches!(e, SimEvent::Encoder { .. }));
            });
            let p = sim.true_pose();
            let m = last.inverse().compose(&p);
            let d = m.x.hypot(m.y);
            if d > 0.01 {
                moving += 1;
                side += u32::from(m.y.abs() > 0.5 * d);
                let q = (m.y.atan2(m.x) + std::f64::consts::PI) / std::f64::consts::FRAC_PI_2;
                quadrants[(q as usize).min(3)] = true;
            }
            last = p;
        }
        assert!(encoders > 50_000);
        (side as f64 / moving.max(1) as f64, quadrants)
    };
    let (diff, _) = sideways(&cfg.kinematics, MotionProfile::DifferentialLike);
    let (holo, quadrants) = sideways(&cfg.kinematics, MotionProfile::Holonomic);
    let (mixed, _) = sideways(&cfg.kinematics, MotionProfile::Mixed);
    assert!(diff < 0.02, "differential-like moved sideways {diff}");
    assert!(
        holo > 0.3 && quadrants.iter().all(|q| *q),
        "holonomic {holo} {quadrants:?}"
    );
    assert!(mixed > 0.05 && mixed < holo, "mixed {mixed}");
    let dd = faultmon_core::kinematics::Kinematics::new(
        &faultmon_core::kinematics::presets::differential(0.1, 0.25),
        faultmon_core::kinematics::Lateral::Constrained,
    )
    .unwrap();
    let (d2, _) = sideways(&dd, MotionProfile::Holonomic);
    assert!(d2 < 0.02, "a differential base strafed: {d2}");

    let holonomic = |seed, faults, seconds| {
        let mut out = Vec::new();
        let params = SimParams {
            seed,
            profile: MotionProfile::Holonomic,
            ..SimParams::default()
        };
        faultmon_lab::experiment::simulate_with(&cfg, params, faults, seconds, &mut |v| {
            out.push(*v)
        });
        out
    };
    let v = holonomic(21, vec![], 1800.0);
    assert!(
        v.iter().all(|v| !v.fault),
        "false alarm on the holonomic CoBot"
    );
    let v = holonomic(
        22,
        vec![Fault {
            kind: FaultKind::Scale {
                wheel: 3,
                eps: -0.2,
            },
            onset_s: 60.0,
        }],
        200.0,
    );
    let seq = v
        .iter()
        .find(|v| v.observation.t1_ns > 61_000_000_000 && v.wheels[3].seq_fired)
        .expect("the sequential wheel test finds ε = −0.2 on a strafing robot");
    assert!((0..3).all(|i| !seq.wheels[i].seq_fired), "{:?}", seq.wheels);
}

/// The paper's table in `docs/results/simulated.md` is what the code gives today: the full study
/// (the experiment's default size) rerun and compared line by line, so no number in the docs can
/// drift from the detectors.
#[test]
fn the_committed_simulated_results_are_a_rerun() {
    let cfg = shipped_config();
    let study = faultmon_lab::experiment::study::Study {
        runs: 10,
        fa_hours: 100.0,
        long_onset_s: 3600.0,
        after_s: 1800.0,
    };
    let rerun = faultmon_lab::experiment::study::sim_study(
        &cfg,
        &faultmon_lab::sim::SimParams::default(),
        &study,
    )
    .expect("the simulated study runs");
    let committed =
        std::fs::read_to_string(crate::util::root().join("docs/results/simulated.md")).unwrap();
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with('|') || l.starts_with("###"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        table(&committed),
        table(&rerun.markdown),
        "docs/results/simulated.md is stale: run `cargo run --release -p faultmon-lab -- experiment --markdown docs/results`"
    );
}

/// The rate table in `docs/results/rates.md` (one config tuned at 10 Hz poses and 100 Hz encoders,
/// driven at poses of 5 to 1000 Hz and encoders of 50 to 1000 Hz) is what the code gives today.
#[test]
fn the_committed_rate_table_is_a_rerun() {
    let cfg = shipped_config();
    let rerun = faultmon_lab::experiment::rates::rates_markdown(
        &cfg,
        &faultmon_lab::sim::SimParams::default(),
        -0.2,
        10,
        1.0,
    )
    .expect("the rate study runs");
    // And the real sessions thinned, with the real-data study's config.
    let Some(data) = crate::util::kairos_data() else {
        return;
    };
    let real_cfg = faultmon_config::Config::from_file(
        &crate::util::root().join("config/examples/rb-kairos.toml"),
    )
    .unwrap();
    let recs = crate::util::kairos_sessions(&real_cfg, data);
    let rerun = format!(
        "{rerun}\n{}",
        faultmon_lab::experiment::rates::real_rates_markdown(&real_cfg, &recs, -0.2)
    );
    let committed =
        std::fs::read_to_string(crate::util::root().join("docs/results/rates.md")).unwrap();
    let table = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with('|') || l.starts_with("###") || l.starts_with("medians"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        table(&committed),
        table(&rerun),
        "docs/results/rates.md is stale: run `cargo run --release -p faultmon-lab -- experiment --rates --markdown docs/results`"
    );
}
