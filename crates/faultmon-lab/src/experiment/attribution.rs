//! The attribution study: which source the heading test blames, on the simulated robot and on
//! recordings, with and without the gyro.

use super::{in_parallel_runs, median, simulate_with, MakeInjection};
use crate::recording::Recording;
use crate::replay::{inject, replay};
use crate::replay_case::Injection;
use crate::sim::{Fault, FaultKind, SimParams};
use faultmon_config::Config;
use faultmon_core::detect::heading::Attribution;
use faultmon_core::monitor::Verdict;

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
    let mut cases: Vec<(String, bool, MakeInjection)> = Vec::new();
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
        "localization yaw drift 0.01 rad/s".into(),
        Attribution::Localization,
        Box::new(|_| FaultKind::LocalizationYawDrift { rate_rad_s: 0.01 }),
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
