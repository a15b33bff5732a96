//! `faultmon experiment`: the evidence. On the simulated robot, the paper's Figure 3 (time to
//! detection against ε, 10 runs each), the same fault after 60 s and after 1 h of normal driving,
//! collisions, false alarms over long normal runs, isolation; on real recordings, injected
//! faults. The paper's test and the default detectors are measured on the same runs (every
//! detector runs on every observation; `fired` says which alarmed).

use crate::recording::Recording;
use crate::replay::{inject, replay};
use crate::run::Injection;
use faultmon::config::{Config, DetectorKind};
use faultmon_core::align::{EncoderSample, ImuSample, PoseSample};
use faultmon_core::detect::heading::Attribution;
use faultmon_core::monitor::{Monitor, Verdict};
use faultmon_core::sim::{Fault, FaultKind, SimEvent, SimParams, Simulator};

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
    let (mut es, mut ps, mut is) = (0u64, 0u64, 0u64);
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
        SimEvent::Imu {
            stamp_ns,
            angular_velocity_rad_s,
            linear_acceleration_m_s2,
        } => {
            is += 1;
            let s = ImuSample {
                stamp_ns: *stamp_ns,
                seq: is,
                angular_velocity_rad_s: *angular_velocity_rad_s,
                linear_acceleration_m_s2: *linear_acceleration_m_s2,
            };
            let _ = m.push_imu(&s, each);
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
) -> Result<(u32, u32), crate::error::LabError> {
    let active = cfg.detectors.active;
    in_parallel_runs(robot, hours, run_h, seed0, |params| {
        let (mut paper, mut act) = (false, false);
        let (mut np, mut na) = (0, 0);
        // A latched alarm counts once; the statistics go on (the experiment measures alarm
        // episodes, not how long they last).
        simulate_with(cfg, params, vec![], run_h * 3600.0, &mut |v| {
            let p = v.fired & DetectorKind::Paper.bit() != 0;
            let a = v.fired & active != 0;
            np += u32::from(p && !paper);
            na += u32::from(a && !act);
            paper = p;
            act = a;
        });
        (np, na)
    })
}

/// Runs `run` on `hours / run_h` simulated runs (seeds from `seed0`) spread over every core
/// ([`crate::parallel::map`]) and sums the pairs of counts they return; a run that panicked is
/// an error naming its seed.
fn in_parallel_runs(
    robot: &SimParams,
    hours: f64,
    run_h: f64,
    seed0: u64,
    run: impl Fn(SimParams) -> (u32, u32) + Sync,
) -> Result<(u32, u32), crate::error::LabError> {
    let runs = (hours / run_h).ceil() as usize;
    let results = crate::parallel::map(
        runs,
        |r| format!("normal driving, seed {}", seed0 + r as u64),
        |r| {
            run(SimParams {
                seed: seed0 + r as u64,
                ..robot.clone()
            })
        },
    )?;
    Ok(results.iter().fold((0, 0), |a, b| {
        (a.0.saturating_add(b.0), a.1.saturating_add(b.1))
    }))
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

/// What one run says about attribution: the IMU config's detection and its attribution, the
/// baseline's (no IMU) detection, and how long before the FAULT the warning came.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttributionRun {
    /// Seconds from the onset to the IMU config's first fault.
    pub delay_s: Option<f64>,
    /// The baseline config's (no IMU) delay on the same run.
    pub baseline_delay_s: Option<f64>,
    /// The attribution as the daemon reports it (settled within
    /// [`ATTRIBUTION_SETTLE_NS`](crate::replay::ATTRIBUTION_SETTLE_NS)).
    pub attribution: Option<Attribution>,
    /// Seconds between the first warning after the onset and the fault (0: no warning before it).
    pub warning_lead_s: f64,
}

/// Scans the verdicts of one run (`imu`: the IMU config's; `baseline`: without IMU).
pub fn attribution_run(imu: &[Verdict], baseline: &[Verdict], onset_ns: u64) -> AttributionRun {
    let first = |vs: &[Verdict]| {
        vs.iter()
            .find(|v| v.observation.t1_ns >= onset_ns && v.fault)
            .map(|v| v.observation.t1_ns)
    };
    let fault = first(imu);
    let warn = imu
        .iter()
        .find(|v| v.observation.t1_ns >= onset_ns && (v.warning || v.fault))
        .map(|v| v.observation.t1_ns);
    let secs = |t: u64| (t - onset_ns) as f64 * 1e-9;
    AttributionRun {
        delay_s: fault.map(secs),
        baseline_delay_s: first(baseline).map(secs),
        attribution: crate::replay::attribution_after(imu, onset_ns),
        warning_lead_s: match (warn, fault) {
            (Some(w), Some(f)) => (f - w) as f64 * 1e-9,
            _ => 0.0,
        },
    }
}

/// One row of the attribution table.
#[derive(Clone, Debug, PartialEq)]
pub struct AttributionRow {
    /// The fault.
    pub label: String,
    /// The source a right attribution names.
    pub source: Attribution,
    /// Trials.
    pub trials: usize,
    /// Detected with the IMU config.
    pub detected: usize,
    /// Their median delay (s).
    pub median_s: f64,
    /// Detected by the baseline (no IMU).
    pub baseline_detected: usize,
    /// The baseline's median delay (s).
    pub baseline_median_s: f64,
    /// Runs the baseline detected that the IMU config detected later (must be 0).
    pub slower: usize,
    /// Detections attributed to the right source.
    pub right: usize,
    /// To a wrong source.
    pub wrong: usize,
    /// Ambiguous.
    pub ambiguous: usize,
    /// Detections a warning preceded.
    pub warned: usize,
    /// The median lead of the warning over the fault, over the detections (s).
    pub median_lead_s: f64,
}

/// Tabulates runs of one fault kind.
pub fn attribution_row(
    label: String,
    source: Attribution,
    runs: &[AttributionRun],
) -> AttributionRow {
    let detected: Vec<&AttributionRun> = runs.iter().filter(|r| r.delay_s.is_some()).collect();
    let count = |f: &dyn Fn(&Attribution) -> bool| {
        detected
            .iter()
            .filter(|r| r.attribution.as_ref().is_some_and(f))
            .count()
    };
    AttributionRow {
        label,
        source,
        trials: runs.len(),
        detected: detected.len(),
        median_s: median(detected.iter().filter_map(|r| r.delay_s).collect()),
        baseline_detected: runs.iter().filter(|r| r.baseline_delay_s.is_some()).count(),
        baseline_median_s: median(runs.iter().filter_map(|r| r.baseline_delay_s).collect()),
        slower: runs
            .iter()
            .filter(|r| match (r.baseline_delay_s, r.delay_s) {
                (Some(b), Some(d)) => d > b + 1e-9,
                (Some(_), None) => true,
                _ => false,
            })
            .count(),
        right: count(&|a| *a == source),
        wrong: count(&|a| *a != source && !matches!(a, Attribution::Ambiguous(_))),
        ambiguous: count(&|a| matches!(a, Attribution::Ambiguous(_))),
        warned: detected.iter().filter(|r| r.warning_lead_s > 0.0).count(),
        median_lead_s: median(detected.iter().map(|r| r.warning_lead_s).collect()),
    }
}

/// The attribution study on recordings: each fault of `cases` injected into every session at
/// each onset fraction, replayed with `imu_cfg` and with `baseline`.
pub fn real_attribution_study(
    imu_cfg: &Config,
    baseline: &Config,
    recs: &[Recording],
    onsets: &[f64],
) -> Vec<AttributionRow> {
    let n = imu_cfg.kinematics.wheel_count();
    let onset_of = |r: &Recording, f: f64| {
        let (t0, t1) = r.span_ns();
        t0 + ((t1 - t0) as f64 * f) as u64
    };
    type Make = Box<dyn Fn(u64, usize) -> Injection>;
    let mut cases: Vec<(String, bool, Make)> = Vec::new();
    for eps in [-0.1, -0.2] {
        cases.push((
            format!("ε = {eps:+.2} on each wheel"),
            true,
            Box::new(move |onset_ns, w| Injection::Scale {
                wheel: w,
                eps,
                onset_ns,
            }),
        ));
    }
    for dx in [0.1, 0.3] {
        cases.push((
            format!("localization jump {dx} m"),
            false,
            Box::new(move |onset_ns, _| Injection::Jump { dx_m: dx, onset_ns }),
        ));
    }
    cases.push((
        "localization jump 0.05 rad".into(),
        false,
        Box::new(|onset_ns, _| Injection::YawJump {
            dtheta_rad: 0.05,
            onset_ns,
        }),
    ));
    cases.push((
        "localization drift 0.05 m/s".into(),
        false,
        Box::new(|onset_ns, _| Injection::Drift {
            rate_m_s: 0.05,
            onset_ns,
        }),
    ));
    for rate in [0.01, 0.03] {
        cases.push((
            format!("gyro bias step {rate} rad/s"),
            false,
            Box::new(move |onset_ns, _| Injection::GyroBias {
                rate_rad_s: rate,
                onset_ns,
            }),
        ));
    }
    for eps in [0.1, -0.2] {
        cases.push((
            format!("gyro scale {eps:+.1}"),
            false,
            Box::new(move |onset_ns, _| Injection::GyroScale { eps, onset_ns }),
        ));
    }
    let mut rows = Vec::new();
    for (label, per_wheel, make) in &cases {
        let mut runs = Vec::new();
        let mut source = Attribution::Ambiguous(0);
        for rec in recs {
            for &f in onsets {
                for w in 0..if *per_wheel { n } else { 1 } {
                    let inj = make(onset_of(rec, f), w);
                    if let Some(s) = inj.source() {
                        source = s;
                    }
                    let faulty = inject(rec, &inj);
                    let a = replay(imu_cfg, &faulty);
                    let b = replay(baseline, &faulty);
                    runs.push(attribution_run(&a.verdicts, &b.verdicts, inj.onset_ns()));
                }
            }
        }
        rows.push(attribution_row(label.clone(), source, &runs));
    }
    rows
}

/// Warnings per hour (episodes: a warning that starts after a verdict without one) and false
/// alarms in normal driving, over verdicts of one or more runs.
pub fn warnings_per_hour(runs: &[&[Verdict]]) -> (f64, u32) {
    let (mut episodes, mut alarms, mut secs) = (0u32, 0u32, 0.0);
    for vs in runs {
        let (mut w, mut f) = (false, false);
        for v in vs.iter() {
            episodes += u32::from(v.warning && !w);
            alarms += u32::from(v.fault && !f);
            w = v.warning;
            f = v.fault;
        }
        if let (Some(a), Some(b)) = (vs.first(), vs.last()) {
            secs += (b.observation.t1_ns - a.observation.t0_ns) as f64 * 1e-9;
        }
    }
    (f64::from(episodes) * 3600.0 / secs.max(1e-9), alarms)
}

/// One simulated run of the attribution study: the same robot (seed) with the IMU config and
/// with the baseline.
pub fn sim_attribution_run(
    imu_cfg: &Config,
    baseline: &Config,
    robot: &SimParams,
    seed: u64,
    kind: FaultKind,
    onset_s: f64,
    after_s: f64,
) -> AttributionRun {
    let onset_ns = 1_000_000_000 + (onset_s * 1e9) as u64;
    let keep_from = onset_ns.saturating_sub(1_000_000_000);
    let run = |cfg: &Config| {
        let mut vs = Vec::new();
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
                    vs.push(*v);
                }
            },
        );
        vs
    };
    attribution_run(&run(imu_cfg), &run(baseline), onset_ns)
}

/// Normal simulated driving with `cfg`: alarm episodes and warning episodes over `hours`, split
/// into runs of `run_h` hours on every core (seeds from `seed0`).
pub fn normal_episodes(
    cfg: &Config,
    robot: &SimParams,
    hours: f64,
    run_h: f64,
    seed0: u64,
) -> Result<(u32, u32), crate::error::LabError> {
    in_parallel_runs(robot, hours, run_h, seed0, |params| {
        let (mut f, mut wn) = (false, false);
        let mut tot = (0u32, 0u32);
        simulate_with(cfg, params, vec![], run_h * 3600.0, &mut |v| {
            tot.0 += u32::from(v.fault && !f);
            tot.1 += u32::from(v.warning && !wn);
            f = v.fault;
            wn = v.warning;
        });
        tot
    })
}

/// One simulated case: its label, the source a right attribution names, the fault on wheel `w`.
pub type SimCase = (String, Attribution, Box<dyn Fn(usize) -> FaultKind + Sync>);

/// The simulated fault cases of the attribution study: label, source, the fault on wheel `w`.
pub fn sim_attribution_cases() -> Vec<SimCase> {
    let mut v: Vec<SimCase> = Vec::new();
    for eps in [-0.1, -0.2] {
        v.push((
            format!("ε = {eps:+.2} (wheel seed mod n)"),
            Attribution::Encoders,
            Box::new(move |w| FaultKind::Scale { wheel: w, eps }),
        ));
    }
    for dx in [0.1, 0.3] {
        v.push((
            format!("localization jump {dx} m"),
            Attribution::Localization,
            Box::new(move |_| FaultKind::LocalizationJump { dx_m: dx }),
        ));
    }
    v.push((
        "localization jump 0.05 rad".into(),
        Attribution::Localization,
        Box::new(|_| FaultKind::LocalizationYawJump { dtheta_rad: 0.05 }),
    ));
    v.push((
        "localization drift 0.05 m/s".into(),
        Attribution::Localization,
        Box::new(|_| FaultKind::LocalizationDrift { rate_m_s: 0.05 }),
    ));
    for rate in [0.01, 0.03] {
        v.push((
            format!("gyro bias step {rate} rad/s"),
            Attribution::Imu,
            Box::new(move |_| FaultKind::GyroBias { rate_rad_s: rate }),
        ));
    }
    for eps in [0.1, -0.2] {
        v.push((
            format!("gyro scale {eps:+.1}"),
            Attribution::Imu,
            Box::new(move |_| FaultKind::GyroScale { eps }),
        ));
    }
    v
}
