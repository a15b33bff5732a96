//! `faultmon-lab experiment`: the detection study's driver — the cases, the runs in parallel, the
//! tables and Figure 3 (the measurements themselves are in `experiment`).
use crate::error::LabError;
use faultmon_config::Config;
use std::path::Path;

fn fmt_det(d: &[crate::experiment::Detection]) -> String {
    let (n, mean, sd, med) = crate::experiment::delay_stats(d);
    if n == 0 {
        format!("0/{}", d.len())
    } else {
        format!("{n}/{}: {mean:.1} ± {sd:.1} s (median {med:.1})", d.len())
    }
}

/// The size of a detection study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Study {
    /// Runs (seeds) per case.
    pub runs: u64,
    /// Simulated hours of normal driving for the false-alarm count.
    pub fa_hours: f64,
    /// Onset of the "long history" cases (s).
    pub long_onset_s: f64,
    /// Seconds after the onset before a run counts as a miss.
    pub after_s: f64,
}

/// The simulated study's table and the points of Figure 3.
pub struct SimStudy {
    /// The table as Markdown (what `experiment` prints, and writes to `simulated.md`).
    pub markdown: String,
    /// Figure 3's points of the paper's test: (ε, mean delay, sd).
    pub paper_points: Vec<(f64, f64, f64)>,
    /// Figure 3's points of the active detectors.
    pub default_points: Vec<(f64, f64, f64)>,
}

/// The detection study on the simulated robot `robot` (its motion profile and noise): the
/// paper's test beside the active detectors, case by case. Deterministic (seeds fixed), so a
/// test keeps the committed `docs/results/simulated.md` equal to a rerun.
pub fn sim_study(
    cfg: &Config,
    robot: &crate::sim::SimParams,
    study: &Study,
) -> Result<SimStudy, LabError> {
    use crate::experiment::{false_alarms, sim_fault_run};
    let Study {
        runs,
        fa_hours,
        long_onset_s,
        after_s,
    } = *study;
    use crate::sim::FaultKind;
    use std::fmt::Write as _;
    let mut out = String::new();
    let n = cfg.kinematics.wheel_count();
    let active: Vec<&str> = faultmon_core::params::DetectorKind::ALL
        .iter()
        .filter(|k| cfg.detectors.is_active(**k))
        .map(|k| k.name())
        .collect();
    let active = active.join("+");
    let _ = writeln!(out, "### Simulated robot ({} wheels, motion profile {}), {runs} runs per case, fault on wheel seed mod {n}, onset 60 s unless said\n", n, robot.profile.name());
    let _ = writeln!(
        out,
        "| fault | paper's test | default ({active}) | wheel named, ε̂ within ±0.03 |"
    );
    let _ = writeln!(out, "|---|---|---|---|");
    // A run whose thread panicked is an error naming its case, never a smaller denominator.
    let run_case = |kind_of: &(dyn Fn(usize) -> FaultKind + Sync), onset: f64, after: f64| {
        crate::parallel::map(
            runs as usize,
            |seed| {
                format!(
                    "{:?} (onset {onset} s, seed {})",
                    kind_of(seed % n),
                    1000 + seed
                )
            },
            |seed| {
                sim_fault_run(
                    cfg,
                    robot,
                    1000 + seed as u64,
                    kind_of(seed % n),
                    onset,
                    after,
                )
            },
        )
    };
    let (fig_paper, fig_default) = scale_rows(&mut out, &run_case, n, after_s)?;
    other_rows(&mut out, &run_case, long_onset_s, after_s)?;
    let run_h = if fa_hours.is_finite() {
        fa_hours.clamp(0.1, 5.0)
    } else {
        5.0
    };
    let (fp, fd) = false_alarms(cfg, robot, fa_hours, run_h, 50_000)?;
    let _ = writeln!(
        out,
        "| false alarms in {fa_hours:.0} simulated hours of normal driving | {fp} | {fd} | |"
    );
    Ok(SimStudy {
        markdown: out,
        paper_points: fig_paper,
        default_points: fig_default,
    })
}

/// One case's runs, one per seed: the fault on wheel `seed mod n` at `onset` s, watched for
/// `after` s.
type RunCase<'a> = dyn Fn(
        &(dyn Fn(usize) -> crate::sim::FaultKind + Sync),
        f64,
        f64,
    ) -> Result<Vec<crate::experiment::FaultRun>, LabError>
    + 'a;

/// A figure's points: (ε, mean delay, its spread).
type Points = Vec<(f64, f64, f64)>;

/// The scale faults at 60 s, with the figure's points (ε, mean delay, its spread) of the paper's
/// test and the default set.
fn scale_rows(
    out: &mut String,
    run_case: &RunCase<'_>,
    n: usize,
    after_s: f64,
) -> Result<(Points, Points), LabError> {
    use crate::sim::FaultKind;
    use std::fmt::Write as _;
    let mut fig_paper = Vec::new();
    let mut fig_default = Vec::new();
    for eps in [-0.05, -0.1, -0.2, -0.3, -0.4, -0.01, 0.2] {
        let res = run_case(&|w| FaultKind::Scale { wheel: w, eps }, 60.0, after_s)?;
        let paper: Vec<_> = res.iter().map(|r| r.paper).collect();
        let def: Vec<_> = res.iter().map(|r| r.active).collect();
        let named = res
            .iter()
            .filter(|r| {
                let d = &r.active;
                d.delay_s.is_some()
                    && d.named_wheel == Some((r.seed - 1000) as usize % n)
                    && (d.eps_hat - eps).abs() <= 0.03
            })
            .count();
        let detected = def.iter().filter(|d| d.delay_s.is_some()).count();
        let _ = writeln!(
            out,
            "| ε = {eps:+.2} | {} | {} | {named}/{detected} |",
            fmt_det(&paper),
            fmt_det(&def)
        );
        if eps < -0.04 {
            let (_, pm, psd, _) = crate::experiment::delay_stats(&paper);
            let (_, dm, dsd, _) = crate::experiment::delay_stats(&def);
            fig_paper.push((eps, pm, psd));
            fig_default.push((eps, dm, dsd));
        }
    }
    Ok((fig_paper, fig_default))
}

/// The scale faults after a long history, the collision and the frozen pose.
fn other_rows(
    out: &mut String,
    run_case: &RunCase<'_>,
    long_onset_s: f64,
    after_s: f64,
) -> Result<(), LabError> {
    use crate::sim::FaultKind;
    use std::fmt::Write as _;
    for eps in [-0.05, -0.1, -0.2] {
        let res = run_case(
            &|w| FaultKind::Scale { wheel: w, eps },
            long_onset_s,
            after_s,
        )?;
        let paper: Vec<_> = res.iter().map(|r| r.paper).collect();
        let def: Vec<_> = res.iter().map(|r| r.active).collect();
        let early = def.iter().map(|d| d.early_alarms).sum::<u32>();
        let _ = writeln!(out, "| ε = {eps:+.2}, onset after {:.0} s | {} | {} | (false alarms before the onset: {early}) |", long_onset_s, fmt_det(&paper), fmt_det(&def));
    }
    let res = run_case(&|_| FaultKind::Collision, 60.0, 60.0)?;
    let paper: Vec<_> = res.iter().map(|r| r.paper).collect();
    let def: Vec<_> = res.iter().map(|r| r.active).collect();
    let _ = writeln!(
        out,
        "| collision (paper: 1.98 s; its ref. [4]: 0.65 s) | {} | {} | |",
        fmt_det(&paper),
        fmt_det(&def)
    );
    let res = run_case(&|_| FaultKind::PoseFreeze, 60.0, 60.0)?;
    let paper: Vec<_> = res.iter().map(|r| r.paper).collect();
    let def: Vec<_> = res.iter().map(|r| r.active).collect();
    let _ = writeln!(
        out,
        "| pose frozen (wheels turn) | {} | {} | |",
        fmt_det(&paper),
        fmt_det(&def)
    );
    Ok(())
}

/// Runs [`sim_study`], prints its table and, with a `figure` path, writes Figure 3 there (SVG
/// or PNG by its extension) with the figures of a few representative runs beside it. Returns
/// the table.
pub fn experiment(
    cfg: &Config,
    robot: &crate::sim::SimParams,
    study: &Study,
    figure: Option<&Path>,
) -> Result<String, LabError> {
    if let Some(f) = figure {
        crate::plot::format_of(f)?;
    }
    let SimStudy {
        markdown,
        paper_points: fig_paper,
        default_points: fig_default,
    } = sim_study(cfg, robot, study)?;
    print!("{markdown}");
    use crate::sim::FaultKind;
    let Some(figure) = figure else {
        return Ok(markdown);
    };
    use crate::plot::{figure3, replay_figure, DelaySeries};
    use plotters::style::RGBColor;
    figure3(
        figure,
        "Time to detection vs. encoder error (simulated CoBot, onset 60 s)",
        &[
            DelaySeries {
                name: "paper's test (all data since start)".into(),
                color: RGBColor(0xc0, 0x39, 0x2b),
                points: fig_paper,
            },
            DelaySeries {
                name: "default detectors".into(),
                color: RGBColor(0x24, 0x71, 0xa3),
                points: fig_default,
            },
        ],
    )?;
    println!("\nfigure written to {}", figure.display());
    // A few representative runs beside it, each as `replay --plot` draws a run.
    let ext = figure.extension().and_then(|e| e.to_str()).unwrap_or("svg");
    for (slug, title, kind) in [
        (
            "scale-0.1",
            "Simulated CoBot, seed 1000: ε = −0.1 on front_right from 60 s",
            FaultKind::Scale {
                wheel: 1,
                eps: -0.1,
            },
        ),
        (
            "collision",
            "Simulated CoBot, seed 1000: collision at 60 s",
            FaultKind::Collision,
        ),
    ] {
        let mut verdicts = Vec::new();
        let faults = vec![crate::sim::Fault {
            kind,
            onset_s: 60.0,
        }];
        let params = crate::sim::SimParams {
            seed: 1000,
            ..robot.clone()
        };
        crate::experiment::simulate_with(cfg, params, faults, 90.0, &mut |v| verdicts.push(*v));
        let run = crate::replay_case::ReplayResult {
            verdicts,
            counters: faultmon_core::align::Counters::default(),
            span_ns: (1_000_000_000, 91_000_000_000),
            arrival_ns: Vec::new(),
        };
        let path = figure.with_file_name(format!("run-{slug}.{ext}"));
        replay_figure(&path, title, cfg, &run, Some(61_000_000_000))?;
        println!("figure written to {}", path.display());
    }
    Ok(markdown)
}

/// The real-data part of `faultmon-lab experiment`: faults injected into the RB-Kairos sessions of
/// `data` (replayed with `cfg`), and the false alarms of the sessions as recorded.
pub fn real_study(
    cfg: &Config,
    source: &crate::replay::Source,
    config_name: &Path,
) -> Result<(), LabError> {
    let recs = crate::replay::load_recordings(cfg, source, &[], 0.0, crate::bag::Purpose::Monitor)?;
    real_study_on(cfg, &recs, &source.describe(), config_name);
    Ok(())
}

/// [`real_study`] on sessions already loaded (`from` names where they came from): prints
/// [`real_study_markdown`].
pub fn real_study_on(
    cfg: &Config,
    recs: &[crate::recording::Recording],
    from: &str,
    config_name: &Path,
) {
    print!("\n{}", real_study_markdown(cfg, recs, from, config_name));
}

/// The real-data study as Markdown: faults injected into the recorded sessions (each wheel,
/// onsets at 25 % and 50 %), and the false alarms of the sessions as recorded. Deterministic:
/// `faultmon-lab experiment --markdown DIR` writes it, and a test keeps the committed copy equal
/// to a rerun.
pub fn real_study_markdown(
    cfg: &Config,
    recs: &[crate::recording::Recording],
    from: &str,
    config_name: &Path,
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "### Real sessions ({} sessions from {from}; onsets at 25 % and 50 %; config {})\n",
        recs.len(),
        config_name.display()
    );
    let _ = writeln!(out, "| injected | trials | detected | median delay | slowest | right wheel named | wrong wheel named | wheel travel to detection: median / slowest |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|");
    for r in crate::experiment::real::real_injection_study(
        cfg,
        recs,
        &[-0.05, -0.1, -0.2, -0.4, 0.2],
        &[0.25, 0.5],
    ) {
        let _ = writeln!(
            out,
            "| {} | {} | {} ({:.0} %) | {:.1} s | {:.1} s | {} | {} | {:.2} m, {:.2} rad / {:.2} m, {:.2} rad |",
            r.label,
            r.trials,
            r.detected,
            100.0 * r.detected as f64 / r.trials.max(1) as f64,
            r.median_s,
            r.max_s,
            r.right_wheel,
            r.wrong_wheel,
            r.median_travel.path_m,
            r.median_travel.turn_rad,
            r.slowest_travel.path_m,
            r.slowest_travel.turn_rad
        );
    }
    let quiet = recs
        .iter()
        .filter(|r| {
            crate::replay::replay(cfg, r)
                .verdicts
                .iter()
                .all(|v| !v.fault)
        })
        .count();
    let _ = writeln!(
        out,
        "\nnormal sessions without a false alarm: {quiet} of {}",
        recs.len()
    );
    out
}

fn attribution_table(rows: &[crate::experiment::attribution::AttributionRow]) {
    println!("| fault | trials | detected | median delay | without IMU: detected, median | later than without | right | wrong | ambiguous | warned before the stop | median warning lead |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let pct = |k: usize| 100.0 * k as f64 / r.detected.max(1) as f64;
        println!(
            "| {} | {} | {} | {:.2} s | {}, {:.2} s | {} | {} ({:.0} %) | {} ({:.0} %) | {} | {} | {:.2} s |",
            r.label,
            r.trials,
            r.detected,
            r.median_s,
            r.baseline_detected,
            r.baseline_median_s,
            r.slower,
            r.right,
            pct(r.right),
            r.wrong,
            pct(r.wrong),
            r.ambiguous,
            r.warned,
            r.median_lead_s
        );
    }
}

/// The attribution study on the simulated robot: every case of
/// [`sim_attribution_cases`](crate::experiment::attribution::sim_attribution_cases) with `imu_cfg` and
/// with `baseline` (the same robot, no IMU), `runs` seeds each, and normal driving for
/// `fa_hours` with the IMU config (alarms and warnings).
pub fn attribution_sim(
    imu_cfg: &Config,
    baseline: &Config,
    robot: &crate::sim::SimParams,
    study: &Study,
) -> Result<(), LabError> {
    use crate::experiment::attribution::{
        attribution_row, sim_attribution_cases, sim_attribution_run,
    };
    let n = imu_cfg.kinematics.wheel_count();
    let after = study.after_s.min(120.0);
    println!(
        "\n### Which source failed: simulated robot with a gyro ({} runs per case, onset 60 s, {after:.0} s after)\n",
        study.runs
    );
    let mut rows = Vec::new();
    for (label, source, kind_of) in sim_attribution_cases() {
        let kind_of = &kind_of;
        let runs = crate::parallel::map(
            study.runs as usize,
            |seed| format!("{label} (seed {})", 2000 + seed),
            |seed| {
                sim_attribution_run(
                    imu_cfg,
                    baseline,
                    robot,
                    2000 + seed as u64,
                    kind_of(seed % n),
                    60.0,
                    after,
                )
            },
        );
        rows.push(attribution_row(label, source, &runs?));
    }
    attribution_table(&rows);
    let run_h = study.fa_hours.clamp(0.1, 5.0);
    let (alarms, warnings) = crate::experiment::attribution::normal_episodes(
        imu_cfg,
        robot,
        study.fa_hours,
        run_h,
        50_000,
    )?;
    println!(
        "\nnormal driving with the gyro, {:.0} simulated hours: {alarms} false alarms, {warnings} warnings ({:.2} per hour)",
        study.fa_hours,
        f64::from(warnings) / study.fa_hours.max(1e-9)
    );
    Ok(())
}

/// The attribution study on the recordings (the sessions [`real_study`] reads): every fault of
/// [`real_attribution_study`](crate::experiment::attribution::real_attribution_study) with `imu_cfg` and
/// `baseline`, and the false alarms and warnings of the sessions as recorded (with the config,
/// and tuned without the session).
pub fn attribution_real(
    imu_cfg: &Config,
    baseline: &Config,
    recs: &[crate::recording::Recording],
    config_name: &Path,
) -> Result<(), LabError> {
    if recs.iter().all(|r| r.imu.is_empty()) {
        println!("\nattribution study on the recordings SKIPPED: they have no IMU samples");
        return Ok(());
    }
    println!(
        "\n### Which source failed: real sessions ({} sessions; onsets at 25 % and 50 %; config {})\n",
        recs.len(),
        config_name.display()
    );
    let rows = crate::experiment::attribution::real_attribution_study(
        imu_cfg,
        baseline,
        recs,
        &[0.25, 0.5],
    );
    attribution_table(&rows);
    let replays: Vec<Vec<faultmon_core::monitor::Verdict>> = recs
        .iter()
        .map(|r| crate::replay::replay(imu_cfg, r).verdicts)
        .collect();
    let refs: Vec<&[faultmon_core::monitor::Verdict]> = replays.iter().map(Vec::as_slice).collect();
    let (per_hour, alarms) = crate::experiment::attribution::warnings_per_hour(&refs);
    let base_alarms = recs
        .iter()
        .map(|r| {
            crate::replay::replay(baseline, r)
                .verdicts
                .iter()
                .filter(|v| v.fault)
                .count()
        })
        .sum::<usize>();
    println!(
        "\nnormal sessions with the gyro: {alarms} false alarms (without it: {base_alarms} faulty verdicts), {per_hour:.1} warnings per hour"
    );
    let per_hour_target = 0.01;
    let with = crate::tune::holdout(imu_cfg, recs, per_hour_target)?;
    let without = crate::tune::holdout(baseline, recs, per_hour_target)?;
    for (a, b) in with.iter().zip(&without) {
        println!(
            "leave {} out (tuned on the others): {} faulty verdicts with the gyro, {} without",
            a.session, a.faulty_verdicts, b.faulty_verdicts
        );
    }
    Ok(())
}
