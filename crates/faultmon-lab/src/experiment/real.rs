//! The real-data injection study: faults injected into recorded sessions, replayed through the
//! monitor, and how far the wheels drove before the detection.

use super::{delay_stats, detect, median, Travel};
use crate::recording::Recording;
use crate::replay::{inject, replay};
use crate::replay_case::Injection;
use faultmon_config::Config;

/// One row of the real-data injection table.
#[derive(Clone, Debug, PartialEq)]
pub struct RealRow {
    /// What was injected.
    pub label: String,
    /// Trials.
    pub trials: usize,
    /// Detections by the active detectors.
    pub detected: usize,
    /// Median delay of those (s).
    pub median_s: f64,
    /// Slowest detection (s).
    pub max_s: f64,
    /// Detections in which the wheel-space test named the injected wheel.
    pub right_wheel: usize,
    /// Detections in which it named another wheel.
    pub wrong_wheel: usize,
    /// Median of how far the wheels drove the robot between the onset and the detection: path
    /// length (m) and rotation (rad). The evidence a fault leaves grows with the motion, not with
    /// time, so a robot creeping at the onset is detected later in seconds but not in metres.
    pub median_travel: Travel,
    /// The same for the slowest detection.
    pub slowest_travel: Travel,
}

/// The path length and rotation the wheels report between `t0_ns` and `t1_ns`: per-step
/// least-squares body motion, summed in absolute value.
pub fn wheel_travel(cfg: &Config, rec: &Recording, t0_ns: u64, t1_ns: u64) -> Travel {
    let n = cfg.kinematics.wheel_count();
    let (mut path, mut turn) = (0.0, 0.0);
    for w in rec.encoders.windows(2) {
        let (ta, a, tb, b) = (
            w[0].stamp_ns,
            &w[0].angles_rad,
            w[1].stamp_ns,
            &w[1].angles_rad,
        );
        if ta < t0_ns || tb > t1_ns {
            continue;
        }
        let mut d = [0.0; faultmon_core::kinematics::MAX_WHEELS];
        for i in 0..n {
            d[i] = b[i] - a[i];
        }
        let m = cfg.kinematics.body_from_wheels(&d[..n]);
        path += m[0].hypot(m[1]);
        turn += m[2].abs();
    }
    Travel {
        path_m: path,
        turn_rad: turn,
    }
}

/// Injects each fault of `cases` into every session at each onset fraction; replays; tabulates.
pub fn real_injection_study(
    cfg: &Config,
    recs: &[Recording],
    eps: &[f64],
    onsets: &[f64],
) -> Vec<RealRow> {
    let n = cfg.kinematics.wheel_count();
    let active = cfg.detectors.active;
    let mut rows = Vec::new();
    let onset_of = |r: &Recording, f: f64| {
        let (t0, t1) = r.span_ns();
        t0 + ((t1 - t0) as f64 * f) as u64
    };
    let mut run = |label: String, trials: Vec<(Recording, Injection, Option<usize>)>| {
        let mut dets = Vec::new();
        let mut travels = Vec::new();
        let (mut right, mut wrong) = (0, 0);
        for (rec, inj, wheel) in &trials {
            let r = replay(cfg, &inject(rec, inj));
            let d = detect(&r.verdicts, active, inj.onset_ns());
            if let Some(delay) = d.delay_s {
                let t1 = inj.onset_ns() + (delay * 1e9) as u64;
                travels.push((delay, wheel_travel(cfg, rec, inj.onset_ns(), t1)));
                match (wheel, d.named_wheel) {
                    (Some(w), Some(named)) if *w == named => right += 1,
                    (Some(_), Some(_)) => wrong += 1,
                    _ => {}
                }
            }
            dets.push(d);
        }
        let (k, _, _, med) = delay_stats(&dets);
        let max = dets
            .iter()
            .filter_map(|d| d.delay_s)
            .fold(f64::NAN, f64::max);
        let median_travel = Travel {
            path_m: median(travels.iter().map(|t| t.1.path_m).collect()),
            turn_rad: median(travels.iter().map(|t| t.1.turn_rad).collect()),
        };
        let slowest_travel = travels.iter().max_by(|a, b| a.0.total_cmp(&b.0)).map_or(
            Travel {
                path_m: f64::NAN,
                turn_rad: f64::NAN,
            },
            |t| t.1,
        );
        rows.push(RealRow {
            label,
            trials: trials.len(),
            detected: k,
            median_s: med,
            max_s: max,
            right_wheel: right,
            wrong_wheel: wrong,
            median_travel,
            slowest_travel,
        });
    };
    for &e in eps {
        let mut trials = Vec::new();
        for rec in recs {
            for w in 0..n {
                for &f in onsets {
                    trials.push((
                        rec.clone(),
                        Injection::Scale {
                            wheel: w,
                            eps: e,
                            onset_ns: onset_of(rec, f),
                        },
                        Some(w),
                    ));
                }
            }
        }
        run(format!("ε = {e:+.2} on each wheel"), trials);
    }
    let mut trials = Vec::new();
    for rec in recs {
        for &f in onsets {
            trials.push((
                rec.clone(),
                Injection::FreezePose {
                    onset_ns: onset_of(rec, f),
                },
                None,
            ));
        }
    }
    run("stuck robot (pose frozen, wheels turn)".into(), trials);
    rows
}
