//! The fresh-bias study: attribution when every start of the robot has a gyro bias of its own,
//! not the tuned one — on simulated starts (a bias drawn per start, the robot driving at once or
//! standing still first) and on the real sessions (a bias offset injected from the start).
//!
//! What a run records: whether the fault was found, the attribution as the daemon reports it,
//! whether the bias had settled before the onset (by the heading test's own criterion, read off
//! the verdicts' bias standard deviation), and when it settled.

use super::{median, onsets, simulate_with, MakeInjection};
use crate::recording::Recording;
use crate::replay::{inject, replay};
use crate::replay_case::Injection;
use crate::sim::{Fault, SimParams};
use faultmon_config::Config;
use faultmon_contract::ambiguous;
use faultmon_core::detect::heading::{bias_settled_at, Attribution};
use faultmon_core::monitor::Verdict;

/// What one start says.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiasRun {
    /// The fault was found after its onset.
    pub detected: bool,
    /// The attribution as the daemon reports it.
    pub attribution: Option<Attribution>,
    /// The bias had settled before the onset.
    pub settled_before_onset: bool,
    /// Seconds from the first verdict with the gyro to the bias settling (`None`: not in the run).
    pub settle_s: Option<f64>,
}

/// Scans a run's verdicts; `cfg` gives the settling criterion.
pub fn bias_run(cfg: &Config, verdicts: &[Verdict], onset_ns: u64) -> BiasRun {
    let Some(h) = cfg.imu.as_ref().map(|i| &i.heading) else {
        return BiasRun {
            detected: false,
            attribution: None,
            settled_before_onset: false,
            settle_s: None,
        };
    };
    let with_gyro = || verdicts.iter().filter_map(|v| v.heading.map(|e| (v, e)));
    let first = with_gyro()
        .find(|(_, e)| e.with_gyro)
        .map(|(v, _)| v.observation.t1_ns);
    let settled = with_gyro()
        .find(|(_, e)| e.with_gyro && bias_settled_at(h, e.bias_std_rad_s))
        .map(|(v, _)| v.observation.t1_ns);
    BiasRun {
        detected: verdicts
            .iter()
            .any(|v| v.observation.t1_ns >= onset_ns && v.fault),
        attribution: crate::replay::attribution_after(verdicts, onset_ns),
        settled_before_onset: settled.is_some_and(|t| t < onset_ns),
        settle_s: first
            .zip(settled)
            .map(|(a, b)| b.saturating_sub(a) as f64 * 1e-9),
    }
}

/// One row of the table: a fault kind over many starts.
#[derive(Clone, Debug, PartialEq)]
pub struct BiasRow {
    /// The fault.
    pub label: String,
    /// Starts.
    pub trials: usize,
    /// Found.
    pub detected: usize,
    /// Attributed to the right source.
    pub right: usize,
    /// To a wrong source (the target: 0).
    pub wrong: usize,
    /// Ambiguous because the bias had not settled.
    pub not_settled: usize,
    /// Ambiguous for another reason.
    pub ambiguous: usize,
    /// Found with the bias settled before the onset, and of those, right.
    pub detected_settled: usize,
    /// See `detected_settled`.
    pub right_settled: usize,
    /// The median settling time over the starts that settled (s), and how many did.
    pub median_settle_s: f64,
    /// See `median_settle_s`.
    pub settled: usize,
}

/// Tabulates the starts of one fault kind.
pub fn bias_row(label: String, source: Attribution, runs: &[BiasRun]) -> BiasRow {
    let found = || runs.iter().filter(|r| r.detected);
    let is = |r: &BiasRun, f: &dyn Fn(Attribution) -> bool| r.attribution.is_some_and(f);
    let right = |r: &BiasRun| is(r, &|a| a == source);
    BiasRow {
        label,
        trials: runs.len(),
        detected: found().count(),
        right: found().filter(|r| right(r)).count(),
        wrong: found()
            .filter(|r| {
                is(r, &|a| {
                    a != source && !matches!(a, Attribution::Ambiguous(_))
                })
            })
            .count(),
        not_settled: found()
            .filter(|r| {
                is(r, &|a| {
                    a == Attribution::Ambiguous(ambiguous::BIAS_NOT_SETTLED)
                })
            })
            .count(),
        ambiguous: found()
            .filter(|r| {
                is(
                    r,
                    &|a| matches!(a, Attribution::Ambiguous(x) if x != ambiguous::BIAS_NOT_SETTLED),
                )
            })
            .count(),
        detected_settled: found().filter(|r| r.settled_before_onset).count(),
        right_settled: found()
            .filter(|r| r.settled_before_onset && right(r))
            .count(),
        median_settle_s: median(runs.iter().filter_map(|r| r.settle_s).collect()),
        settled: runs.iter().filter(|r| r.settle_s.is_some()).count(),
    }
}

/// The bias of start `seed`: uniform in ±`spread` (rad/s), the same for every fault kind.
pub fn start_bias(seed: u64, spread: f64) -> f64 {
    // SplitMix64 of the seed: a fixed draw per start, independent of the simulator's streams.
    let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let u = (z >> 11) as f64 / (1u64 << 53) as f64;
    (2.0 * u - 1.0) * spread
}

/// One simulated start: the robot's gyro bias moved by `offset`, standing still `still_s` first,
/// the fault at `onset_s` after the start; verdicts are scanned over the whole run.
pub fn sim_bias_run(
    cfg: &Config,
    robot: &SimParams,
    offset: f64,
    still_s: f64,
    fault: Fault,
    after_s: f64,
) -> BiasRun {
    let onset_ns = 1_000_000_000 + (fault.onset_s * 1e9) as u64;
    let mut vs = Vec::new();
    let end = fault.onset_s + after_s;
    simulate_with(
        cfg,
        SimParams {
            gyro_bias_rad_s: robot.gyro_bias_rad_s + offset,
            still_at_start_s: still_s,
            ..robot.clone()
        },
        vec![fault],
        end,
        &mut |v| vs.push(*v),
    );
    bias_run(cfg, &vs, onset_ns)
}

/// One real session with the gyro's bias moved by `offset` from its start, and `fault`.
pub fn real_bias_run(cfg: &Config, rec: &Recording, offset: f64, fault: &Injection) -> BiasRun {
    let (t0, _) = rec.span_ns();
    let biased = inject(
        rec,
        &Injection::GyroBias {
            rate_rad_s: offset,
            onset_ns: t0.saturating_sub(1),
        },
    );
    let faulty = inject(&biased, fault);
    bias_run(cfg, &replay(cfg, &faulty).verdicts, fault.onset_ns())
}

/// The per-start bias spread of the simulated starts (rad/s): a MEMS gyro's turn-on bias.
pub const SIM_SPREAD_RAD_S: f64 = 0.005;
/// The bias offsets injected into the real sessions (rad/s).
pub const REAL_OFFSETS_RAD_S: [f64; 2] = [-0.003, 0.003];

fn table_head(out: &mut String) {
    out.push_str("| fault | starts | detected | right | wrong | ambiguous: bias not settled | ambiguous: other | settled before the onset: detected, right | bias settled (starts, median time) |\n");
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
}

fn table_row(out: &mut String, r: &BiasRow) {
    use std::fmt::Write as _;
    let pct = |k: usize, of: usize| {
        if of == 0 {
            "–".to_string()
        } else {
            format!("{:.0} %", 100.0 * k as f64 / of as f64)
        }
    };
    let _ = writeln!(
        out,
        "| {} | {} | {} | {} ({}) | {} | {} | {} | {}, {} ({}) | {}, {} |",
        r.label,
        r.trials,
        r.detected,
        r.right,
        pct(r.right, r.detected),
        r.wrong,
        r.not_settled,
        r.ambiguous,
        r.detected_settled,
        r.right_settled,
        pct(r.right_settled, r.detected_settled),
        r.settled,
        if r.settled == 0 {
            "–".to_string()
        } else {
            format!("{:.1} s", r.median_settle_s)
        },
    );
}

/// The fresh-bias study as Markdown: `starts` simulated starts per fault kind and kind of start
/// with `sim_cfg`, and the real sessions `recs` with `real_cfg` (skipped when empty).
pub fn bias_markdown(
    sim_cfg: &Config,
    robot: &SimParams,
    real_cfg: &Config,
    recs: &[Recording],
    starts: usize,
) -> Result<String, crate::error::LabError> {
    let mut out = String::new();
    let mut wrong = sim_tables(&mut out, sim_cfg, robot, starts)?;
    if !recs.is_empty() {
        wrong += real_table(&mut out, real_cfg, recs);
    }
    out.push_str(&format!("\nwrong attributions in every table: {wrong}\n"));
    Ok(out)
}

/// The simulated starts, driving at once and after standing still: one row per fault; the
/// wrong attributions counted.
fn sim_tables(
    out: &mut String,
    sim_cfg: &Config,
    robot: &SimParams,
    starts: usize,
) -> Result<usize, crate::error::LabError> {
    let n = sim_cfg.kinematics.wheel_count();
    let mut wrong = 0;
    for (still_s, what) in [
        (0.0, "driving from the start"),
        (10.0, "standing still for 10 s, then driving"),
    ] {
        out.push_str(&format!(
            "\n### Simulated starts {what} (a gyro bias of its own per start, uniform within ±{SIM_SPREAD_RAD_S} rad/s of the tuned one; fault 20–25 s after the start; {starts} starts per fault)\n\n"
        ));
        table_head(out);
        for (label, source, kind_of) in super::attribution::sim_attribution_cases() {
            let kind_of = &kind_of;
            let runs = crate::parallel::map(
                starts,
                |s| format!("{label}, start {s} ({what})"),
                |s| {
                    let seed = 7000 + s as u64;
                    let onset_s = 20.0 + 5.0 * (0.5 + 0.5 * start_bias(seed ^ 0xA5A5, 1.0));
                    sim_bias_run(
                        sim_cfg,
                        &SimParams {
                            seed,
                            ..robot.clone()
                        },
                        start_bias(seed, SIM_SPREAD_RAD_S),
                        still_s,
                        Fault {
                            kind: kind_of(s % n),
                            onset_s,
                        },
                        30.0,
                    )
                },
            )?;
            let row = bias_row(label, source, &runs);
            wrong += row.wrong;
            table_row(out, &row);
        }
    }
    Ok(wrong)
}

/// The real sessions' faults: (label, source, injections per onset, the injection).
fn real_cases(wheels: usize) -> Vec<(String, Attribution, usize, MakeInjection)> {
    let mut cases: Vec<(String, Attribution, usize, MakeInjection)> = Vec::new();
    for eps in [-0.1, -0.2] {
        cases.push((
            format!("ε = {eps:+.2} on each wheel"),
            Attribution::Encoders,
            wheels,
            Box::new(move |onset_ns, w| Injection::Scale {
                wheel: w,
                eps,
                onset_ns,
            }),
        ));
    }
    cases.push((
        "localization jump 0.3 m".into(),
        Attribution::Localization,
        1,
        Box::new(|onset_ns, _| Injection::Jump {
            dx_m: 0.3,
            onset_ns,
        }),
    ));
    cases.push((
        "localization drift 0.05 m/s".into(),
        Attribution::Localization,
        1,
        Box::new(|onset_ns, _| Injection::Drift {
            rate_m_s: 0.05,
            onset_ns,
        }),
    ));
    cases.push((
        "gyro bias step 0.03 rad/s".into(),
        Attribution::Imu,
        1,
        Box::new(|onset_ns, _| Injection::GyroBias {
            rate_rad_s: 0.03,
            onset_ns,
        }),
    ));
    cases
}

/// The real sessions with the gyro's bias moved: one row per fault; the wrong attributions.
fn real_table(out: &mut String, real_cfg: &Config, recs: &[Recording]) -> usize {
    out.push_str(&format!(
        "\n### Real sessions with the gyro's bias moved by {:+} and {:+} rad/s from the start ({} sessions; onsets at 25 % and 50 %)\n\n",
        REAL_OFFSETS_RAD_S[0], REAL_OFFSETS_RAD_S[1], recs.len()
    ));
    table_head(out);
    let mut wrong = 0;
    for (label, source, per, make) in &real_cases(real_cfg.kinematics.wheel_count()) {
        let mut runs = Vec::new();
        for rec in recs {
            for onset in onsets(rec) {
                for w in 0..*per {
                    for offset in REAL_OFFSETS_RAD_S {
                        runs.push(real_bias_run(real_cfg, rec, offset, &make(onset, w)));
                    }
                }
            }
        }
        let row = bias_row(label.clone(), *source, &runs);
        wrong += row.wrong;
        table_row(out, &row);
    }
    wrong
}
