//! `faultmon experiment`: the evidence. On the simulated robot, the paper's Figure 3 (time to
//! detection against ε, 10 runs each), the same fault after 60 s and after 1 h of normal driving,
//! collisions, false alarms over long normal runs, isolation; on real recordings, injected
//! faults. The paper's test and the default detectors are measured on the same runs (every
//! detector runs on every observation; `fired` says which alarmed).

use crate::align::{EncoderSample, PoseSample};
use crate::config::{Config, DetectorKind};
use crate::lab::recording::Recording;
use crate::lab::replay::{inject, replay, Injection};
use crate::monitor::{Monitor, Verdict};
use crate::sim::{Fault, FaultKind, SimEvent, SimParams, Simulator};

/// What one run found for one detector set.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Detection {
    /// Seconds from the onset to the first alarm, if any.
    pub delay_s: Option<f64>,
    /// The wheel the wheel-space detector named (confidently) by the end of the run.
    pub named_wheel: Option<usize>,
    /// Its ε̂.
    pub eps_hat: f64,
    /// Alarms before the onset.
    pub early_alarms: u32,
}

/// One simulated fault run: what the paper's test and the active detectors found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRun {
    /// The simulator's seed.
    pub seed: u64,
    /// The paper's test.
    pub paper: Detection,
    /// The config's active detectors.
    pub active: Detection,
}

/// How far the wheels went between two instants.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Travel {
    /// Body translation per step, summed in absolute value (m).
    pub path_m: f64,
    /// Body rotation per step, summed in absolute value (rad).
    pub turn_rad: f64,
}

/// Scans verdicts for the first alarm of the detectors in `mask` at or after `onset_ns`.
pub fn detect(verdicts: &[Verdict], mask: u8, onset_ns: u64) -> Detection {
    let mut d = Detection::default();
    for v in verdicts {
        let hit = v.fired & mask != 0;
        if v.observation.t1_ns < onset_ns {
            d.early_alarms += u32::from(hit);
            continue;
        }
        if hit && d.delay_s.is_none() {
            d.delay_s = Some((v.observation.t1_ns - onset_ns) as f64 * 1e-9);
        }
        if v.fired & DetectorKind::Wheel.bit() != 0 {
            if let Some(i) = v.isolation.filter(|i| i.confident) {
                d.named_wheel = Some(i.wheel);
                d.eps_hat = i.scale_error;
            } else {
                // Isolation is computed only on active faults; fall back to the estimates.
                let best = v
                    .wheels
                    .iter()
                    .enumerate()
                    .filter(|(_, w)| w.fired)
                    .max_by(|a, b| a.1.z_excess.total_cmp(&b.1.z_excess));
                if let Some((i, w)) = best {
                    d.named_wheel = Some(i);
                    d.eps_hat = w.scale_error;
                }
            }
        }
    }
    d
}

/// Runs the simulator through a monitor for `seconds`, calling `each` on every verdict (no
/// verdict is kept, so hours of simulation cost no memory).
pub fn simulate(
    cfg: &Config,
    seed: u64,
    faults: Vec<Fault>,
    seconds: f64,
    each: &mut impl FnMut(&Verdict),
) {
    let params = SimParams {
        seed,
        ..SimParams::default()
    };
    simulate_with(cfg, params, faults, seconds, each);
}

/// [`simulate`] with every simulator parameter given (the motion profile, the noise).
pub fn simulate_with(
    cfg: &Config,
    params: SimParams,
    faults: Vec<Fault>,
    seconds: f64,
    each: &mut impl FnMut(&Verdict),
) {
    let start = 1_000_000_000;
    let mut sim = Simulator::new(&cfg.kinematics, params, faults, start);
    let mut m = Monitor::new(cfg);
    let n = sim.wheel_count();
    let (mut es, mut ps) = (0u64, 0u64);
    sim.run_until(start + (seconds * 1e9) as u64, &mut |e| match e {
        SimEvent::Encoder {
            stamp_ns,
            position_rad,
        } => {
            es += 1;
            let _ = m.push_encoder(
                &EncoderSample {
                    stamp_ns: *stamp_ns,
                    seq: es,
                    position_rad: &position_rad[..n],
                },
                each,
            );
        }
        SimEvent::Pose { stamp_ns, pose, .. } => {
            ps += 1;
            let p = PoseSample {
                stamp_ns: *stamp_ns,
                seq: ps,
                x_m: pose.x,
                y_m: pose.y,
                theta_rad: pose.theta,
                discontinuity: false,
            };
            let _ = m.push_pose(&p, each);
        }
    });
}

/// One simulated fault run: detections for the paper's test and for the active detectors.
pub fn sim_fault_run(
    cfg: &Config,
    robot: &SimParams,
    seed: u64,
    kind: FaultKind,
    onset_s: f64,
    after_s: f64,
) -> FaultRun {
    let onset_ns = 1_000_000_000 + (onset_s * 1e9) as u64;
    let mut verdicts: Vec<Verdict> = Vec::new();
    // Keep only what detection needs: verdicts from shortly before the onset on, plus alarms.
    let keep_from = onset_ns.saturating_sub(1_000_000_000);
    let mut early_paper = 0;
    let mut early_active = 0;
    let active = cfg.detectors.active;
    simulate_with(
        cfg,
        SimParams {
            seed,
            ..robot.clone()
        },
        vec![Fault { kind, onset_s }],
        onset_s + after_s,
        &mut |v| {
            if v.observation.t1_ns >= keep_from {
                verdicts.push(*v);
            } else {
                early_paper += u32::from(v.fired & DetectorKind::Paper.bit() != 0);
                early_active += u32::from(v.fired & active != 0);
            }
        },
    );
    let mut p = detect(&verdicts, DetectorKind::Paper.bit(), onset_ns);
    let mut a = detect(&verdicts, active, onset_ns);
    p.early_alarms += early_paper;
    a.early_alarms += early_active;
    FaultRun {
        seed,
        paper: p,
        active: a,
    }
}

/// Mean, standard deviation and median of the detected delays; and how many were detected.
pub fn delay_stats(d: &[Detection]) -> (usize, f64, f64, f64) {
    let mut xs: Vec<f64> = d.iter().filter_map(|d| d.delay_s).collect();
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n == 0 {
        return (0, f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n.max(2) - 1) as f64).sqrt();
    (n, mean, sd, median(xs))
}

/// The median (NaN of nothing).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        l if l % 2 == 1 => v[l / 2],
        l => 0.5 * (v[l / 2 - 1] + v[l / 2]),
    }
}

/// False alarms of the paper's test and of the active detectors over `hours` of normal
/// simulated driving split into runs of `run_h` hours. An alarm episode counts once; the
/// statistics run on without a reset (a reset would restart them from zero).
pub fn false_alarms(
    cfg: &Config,
    robot: &SimParams,
    hours: f64,
    run_h: f64,
    seed0: u64,
) -> (u32, u32) {
    let runs = (hours / run_h).ceil() as u64;
    let active = cfg.detectors.active;
    let results: Vec<(u32, u32)> = std::thread::scope(|s| {
        let workers = std::thread::available_parallelism()
            .map_or(2, |n| n.get())
            .min(runs as usize)
            .max(1);
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                s.spawn(move || {
                    let mut tot = (0u32, 0u32);
                    for r in (w as u64..runs).step_by(workers) {
                        let (mut paper, mut act) = (false, false);
                        let (mut np, mut na) = (0, 0);
                        // A latched alarm counts once; the statistics go on (the experiment
                        // measures alarm episodes, not how long they last).
                        let params = SimParams {
                            seed: seed0 + r,
                            ..robot.clone()
                        };
                        simulate_with(cfg, params, vec![], run_h * 3600.0, &mut |v| {
                            let p = v.fired & DetectorKind::Paper.bit() != 0;
                            let a = v.fired & active != 0;
                            np += u32::from(p && !paper);
                            na += u32::from(a && !act);
                            paper = p;
                            act = a;
                        });
                        tot.0 += np;
                        tot.1 += na;
                    }
                    tot
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or((u32::MAX, u32::MAX)))
            .collect()
    });
    results.iter().fold((0, 0), |a, b| {
        (a.0.saturating_add(b.0), a.1.saturating_add(b.1))
    })
}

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
        let mut d = [0.0; crate::kinematics::MAX_WHEELS];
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
