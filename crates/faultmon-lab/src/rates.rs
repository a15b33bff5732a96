//! `faultmon-lab experiment --rates`: the same robot, the same faults and the same tuned config
//! at other sensor rates — poses at 5 to 1000 Hz, encoders at 50 to 1000 Hz — to show that the
//! delay does not depend on how often the robot reports (the CUSUM's allowance is per unit of
//! time, `detectors.cusum.reference_interval_s`), and that no false alarm comes with a rate.

use crate::error::LabError;
use crate::experiment::{delay_stats, false_alarms, sim_fault_run};
use faultmon::config::Config;
use faultmon_core::sim::{FaultKind, SimParams};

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
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                    (a.min(x), b.max(x))
                });
            let (_, fa) = false_alarms(cfg, &robot, fa_hours, fa_hours.min(0.5), 50_000)?;
            if k > 0 {
                medians.push(med);
            }
            let _ = write!(row, " {k}/{runs}, {med:.2} s ({lo:.2}–{hi:.2}) | {fa} |");
        }
        let _ = writeln!(out, "{row}");
    }
    if let (Some(lo), Some(hi)) = (
        medians.iter().copied().reduce(f64::min),
        medians.iter().copied().reduce(f64::max),
    ) {
        let mid = 0.5 * (lo + hi);
        let _ = writeln!(
            out,
            "\nmedians {lo:.2}–{hi:.2} s across every pair of rates: within ±{:.0} % of their midpoint",
            100.0 * (hi - mid) / mid
        );
    }
    Ok(out)
}
