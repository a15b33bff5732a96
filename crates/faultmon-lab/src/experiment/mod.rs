//! `faultmon-lab experiment`: the evidence. On the simulated robot, the paper's Figure 3 (time to
//! detection against ε, 10 runs each), the same fault after 60 s and after 1 h of normal driving,
//! collisions, false alarms over long normal runs, isolation; on real recordings, injected
//! faults. The paper's test and the default detectors are measured on the same runs (every
//! detector runs on every observation; `fired` says which alarmed).

use crate::sim::{Fault, FaultKind, SimEvent, SimParams, Simulator};
use crate::through_engine::ThroughEngine;
use faultmon_config::Config;
use faultmon_core::align::{ImuSample, PoseSample};
use faultmon_core::monitor::Verdict;
use faultmon_core::params::DetectorKind;

pub mod attribution;
pub mod bias;
pub mod driver;
pub mod latency;
pub mod rates;
pub mod real;
pub mod report;
pub mod study;
pub mod suite;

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
    let mut m = ThroughEngine::new(cfg);
    let n = sim.wheel_count();
    let (mut es, mut ps, mut is) = (0u64, 0u64, 0u64);
    // The simulated samples arrive at their stamps.
    sim.run_until(start + (seconds * 1e9) as u64, &mut |e| match e {
        SimEvent::Encoder {
            stamp_ns,
            position_rad,
        } => {
            es += 1;
            m.encoder(*stamp_ns, es, &position_rad[..n], *stamp_ns, each);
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
            m.imu(&s, *stamp_ns, each);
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
            m.pose(&p, *stamp_ns, each);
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

/// A real-data study's injection at an onset (ns) on a wheel.
pub(crate) type MakeInjection = Box<dyn Fn(u64, usize) -> crate::replay_case::Injection>;

/// The real-data studies' fault onsets: 25 % and 50 % into the session.
pub(crate) fn onsets(rec: &crate::recording::Recording) -> [u64; 2] {
    let (t0, t1) = rec.span_ns();
    [0.25, 0.5].map(|f| t0 + ((t1 - t0) as f64 * f) as u64)
}

/// The median (NaN of nothing).
pub(crate) fn median(mut v: Vec<f64>) -> f64 {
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
pub(crate) fn in_parallel_runs(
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
