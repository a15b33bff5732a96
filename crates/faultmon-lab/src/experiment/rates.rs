//! `faultmon-lab experiment --rates`: the same robot, the same faults and the same tuned config
//! at other sensor rates — poses at 5 to 1000 Hz, encoders at 50 to 1000 Hz — to show that the
//! delay does not depend on how often the robot reports (the CUSUM's allowance is per unit of
//! time, `detectors.cusum.reference_interval_s`), and that no false alarm comes with a rate.

use crate::error::LabError;
use crate::experiment::{delay_stats, false_alarms, median, onsets, sim_fault_run};
use crate::recording::Recording;
use crate::replay::{inject, replay};
use crate::replay_case::Injection;
use crate::sim::{FaultKind, SimParams};
use faultmon_config::Config;

/// The pose rates of the table (Hz).
pub const POSE_HZ: [f64; 6] = [5.0, 10.0, 20.0, 50.0, 100.0, 1000.0];
/// The encoder rates (Hz).
pub const ENCODER_HZ: [f64; 3] = [50.0, 100.0, 1000.0];

/// The rate table as Markdown: for each pair of rates, the median delay of `eps` on wheel
/// `seed mod n` over `runs` runs (onset 60 s), and the false alarms in `fa_hours` of normal
/// driving; one row per pose rate, one column per encoder rate.
pub fn rates_markdown(
    cfg: &Config,
    base: &SimParams,
    eps: f64,
    runs: u64,
    fa_hours: f64,
) -> Result<String, LabError> {
    use std::fmt::Write as _;
    let n = cfg.kinematics.wheel_count();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "### Delay against the sensor rates (ε = {eps:+.2} on wheel seed mod {n}, onset 60 s, {runs} runs per cell; false alarms in {fa_hours} simulated hours per cell; one config, tuned at 10 Hz poses and 100 Hz encoders)\n"
    );
    let mut header = String::from("| poses \\ encoders |");
    let mut rule = String::from("|---|");
    for e in ENCODER_HZ {
        let _ = write!(
            header,
            " {e:.0} Hz: detected, median (min–max) | false alarms |"
        );
        rule.push_str("---|---|");
    }
    let _ = writeln!(out, "{header}\n{rule}");
    let mut medians = Vec::new();
    for p in POSE_HZ {
        let mut row = format!("| {p:.0} Hz |");
        for e in ENCODER_HZ {
            // A pose interval shorter than an encoder step still has encoder samples around it
            // (the aligner interpolates); the alignment's tolerances follow the slower stream.
            let robot = SimParams {
                pose_hz: p,
                encoder_hz: e,
                ..base.clone()
            };
            let res = crate::parallel::map(
                runs as usize,
                |seed| format!("rates {p} Hz / {e} Hz, seed {}", 1000 + seed),
                |seed| {
                    sim_fault_run(
                        cfg,
                        &robot,
                        1000 + seed as u64,
                        FaultKind::Scale {
                            wheel: seed % n,
                            eps,
                        },
                        60.0,
                        60.0,
                    )
                },
            )?;
            let dets: Vec<_> = res.iter().map(|r| r.active).collect();
            let (k, _, _, med) = delay_stats(&dets);
            let xs: Vec<f64> = dets.iter().filter_map(|d| d.delay_s).collect();
            let (lo, hi) = range(&xs);
            let (_, fa) = false_alarms(cfg, &robot, fa_hours, fa_hours.min(0.5), 50_000)?;
            if k > 0 {
                medians.push(med);
            }
            let _ = write!(row, " {k}/{runs}, {med:.2} s ({lo:.2}–{hi:.2}) | {fa} |");
        }
        let _ = writeln!(out, "{row}");
    }
    if let Some((lo, hi, pct)) = spread(&medians) {
        let _ = writeln!(
            out,
            "\nmedians {lo:.2}–{hi:.2} s across every pair of rates: within ±{pct:.0} % of their midpoint"
        );
    }
    Ok(out)
}

/// The smallest and largest of `medians`, and how far they are from their midpoint (%).
fn spread(medians: &[f64]) -> Option<(f64, f64, f64)> {
    let lo = medians.iter().copied().reduce(f64::min)?;
    let hi = medians.iter().copied().reduce(f64::max)?;
    let mid = 0.5 * (lo + hi);
    Some((lo, hi, 100.0 * (hi - mid) / mid))
}

/// The smallest and largest of `xs` (∞ and −∞ when there are none).
fn range(xs: &[f64]) -> (f64, f64) {
    xs.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// Every `k`-th sample of a stream, the first kept (a real recording can only be thinned).
fn thin<T: Clone>(v: &[T], k: usize) -> Vec<T> {
    v.iter().step_by(k.max(1)).cloned().collect()
}

/// `rec` with every `pose_k`-th pose and every `enc_k`-th encoder sample (and wheel rate).
pub fn resample(rec: &Recording, pose_k: usize, enc_k: usize) -> Recording {
    Recording {
        poses: thin(&rec.poses, pose_k),
        encoders: thin(&rec.encoders, enc_k),
        wheel_rates: thin(&rec.wheel_rates, enc_k),
        ..rec.clone()
    }
}

/// The median interval of a stream of stamps (s).
fn median_interval_s(stamps: impl Iterator<Item = u64>) -> f64 {
    let s: Vec<u64> = stamps.collect();
    median(
        s.windows(2)
            .map(|w| w[1].saturating_sub(w[0]) as f64 * 1e-9)
            .collect(),
    )
}

/// The real sessions thinned to lower rates — poses at their recorded rate, ½ and ¼ of it, the
/// encoders at theirs and ½ — with `eps` injected on each wheel at 25 % and 50 % of each session:
/// detected, the median delay, and the false alarms of the normal sessions at those rates.
pub fn real_rates_markdown(cfg: &Config, recs: &[Recording], eps: f64) -> String {
    use std::fmt::Write as _;
    let n = cfg.kinematics.wheel_count();
    let pose_hz =
        1.0 / median_interval_s(recs.iter().flat_map(|r| r.poses.iter().map(|p| p.stamp_ns)));
    let enc_hz = 1.0
        / median_interval_s(
            recs.iter()
                .flat_map(|r| r.encoders.iter().map(|e| e.stamp_ns)),
        );
    let mut out = String::new();
    let _ = writeln!(
        out,
        "### Real sessions thinned to lower rates (ε = {eps:+.2} on each wheel at 25 % and 50 % of each of {} sessions; recorded at {pose_hz:.0} Hz poses and {enc_hz:.0} Hz encoders; the one config of the real-data study)\n",
        recs.len()
    );
    let enc_ks = [1usize, 2];
    let mut header = String::from("| poses \\ encoders |");
    let mut rule = String::from("|---|");
    for k in enc_ks {
        let _ = write!(
            header,
            " {:.0} Hz: detected, median (min–max) | false alarms |",
            enc_hz / k as f64
        );
        rule.push_str("---|---|");
    }
    let _ = writeln!(out, "{header}\n{rule}");
    let mut medians = Vec::new();
    for pk in [1usize, 2, 4] {
        let mut row = format!("| {:.1} Hz |", pose_hz / pk as f64);
        for ek in enc_ks {
            let mut delays = Vec::new();
            let mut trials = 0;
            for rec in recs {
                for onset_ns in onsets(rec) {
                    for wheel in 0..n {
                        trials += 1;
                        let faulty = inject(
                            rec,
                            &Injection::Scale {
                                wheel,
                                eps,
                                onset_ns,
                            },
                        );
                        let r = replay(cfg, &resample(&faulty, pk, ek));
                        if let Some(v) = r.first_fault(onset_ns) {
                            delays.push((v.observation.t1_ns - onset_ns) as f64 * 1e-9);
                        }
                    }
                }
            }
            let alarms: usize = recs
                .iter()
                .map(|r| {
                    replay(cfg, &resample(r, pk, ek))
                        .verdicts
                        .iter()
                        .filter(|v| v.fault)
                        .count()
                        .min(1)
                })
                .sum();
            let med = median(delays.clone());
            let (lo, hi) = range(&delays);
            if !delays.is_empty() {
                medians.push(med);
            }
            let _ = write!(
                row,
                " {}/{trials}, {med:.1} s ({lo:.1}–{hi:.1}) | {alarms} |",
                delays.len()
            );
        }
        let _ = writeln!(out, "{row}");
    }
    if let Some((lo, hi, pct)) = spread(&medians) {
        let _ = writeln!(
            out,
            "\nmedians {lo:.1}–{hi:.1} s across the thinned rates: within ±{pct:.0} % of their midpoint (sessions with a false alarm at that rate in the false-alarm columns)"
        );
    }
    out
}
