//! `faultmon tune`: detector parameters from recordings of normal driving, the way the paper
//! chose its own (measure the variance and the long-term mean of x per dimension, then choose
//! conservative values), plus thresholds for a target false-alarm rate, and the margin each
//! session had to a false alarm.

use crate::config::{Config, RawConfig};
use crate::lab::error::LabError;
use crate::lab::recording::Recording;
use crate::lab::replay::replay;
use crate::monitor::Verdict;
use crate::tuning::{cusum_threshold, per_test_alpha, summarize, z_for_alpha};

/// What the recordings say, and what to configure.
#[derive(Clone, Debug)]
pub struct Proposal {
    /// The raw config with the proposed detector values.
    pub raw: RawConfig,
    /// Hours of driving the proposal is based on.
    pub hours: f64,
    /// Mean residual per observation, per dimension.
    pub mean: [f64; 3],
    /// Variance of one observation.
    pub variance: [f64; 3],
    /// Long-run variance per observation (10 s chunks).
    pub long_run_variance: [f64; 3],
    /// The wheels' chunk noise and normal mismatch.
    pub wheel_noise: crate::tuning::WheelNoise,
    /// Per session, how close normal driving came to a false alarm with the tuned parameters.
    pub margins: Vec<Margin>,
}

/// How close one session of normal driving came to a false alarm (< 1 is quiet).
#[derive(Clone, Debug, PartialEq)]
pub struct Margin {
    /// The session.
    pub session: String,
    /// The largest CUSUM statistic over its threshold, over the dimensions.
    pub cusum: f64,
    /// The largest wheel-space z excess over the wheel test's z.
    pub wheel: f64,
    /// The sequential wheel test's largest statistic over its threshold.
    pub wheel_seq: f64,
}

/// The largest statistics normal driving reached: the wheel-space z excess, the CUSUM per
/// dimension, the sequential wheel test.
#[derive(Clone, Copy, Debug, Default)]
struct Worst {
    z: f64,
    cusum: [f64; 3],
    seq: f64,
}

fn stats(verdicts: &[Verdict]) -> Worst {
    let mut w = Worst {
        z: f64::NEG_INFINITY,
        ..Worst::default()
    };
    for v in verdicts {
        for d in 0..3 {
            w.cusum[d] = w.cusum[d].max(v.cusum[d].upper.max(v.cusum[d].lower));
        }
        for e in &v.wheels {
            w.seq = w.seq.max(e.seq);
            if e.evaluated {
                w.z = w.z.max(e.z_excess);
            }
        }
    }
    w
}

/// Why no parameters could be proposed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// Not enough normal driving.
    #[error("too little normal driving to tune (fewer than 3 chunks)")]
    TooLittleData,
    /// The proposed values make an invalid config (the data are unlike normal driving).
    #[error("the proposed parameters are not a valid config: {0}")]
    Invalid(#[source] crate::config::ConfigError),
}

/// Proposes detector parameters from `recs` for `per_hour` false alarms per hour, starting from
/// `base` (its geometry and alignment are kept).
pub fn propose(base: &Config, recs: &[Recording], per_hour: f64) -> Result<Proposal, TuneError> {
    // 1. Residuals of normal driving with the base config, and the wheels' travel per
    //    observation (one replay of each recording serves both).
    let mut residuals = Vec::new();
    let mut wheel_travel = Vec::new();
    let mut seconds = 0.0;
    for r in recs {
        let res = replay(base, r);
        seconds += res.span_ns.1.saturating_sub(res.span_ns.0) as f64 * 1e-9;
        for v in &res.verdicts {
            let o = &v.observation;
            residuals.push((o.t1_ns - o.t0_ns, o.residual));
            wheel_travel.push((o.t1_ns - o.t0_ns, o.wheel_travel_m, o.wheel_implied_m));
        }
    }
    let s = summarize(&residuals, 10_000_000_000)
        .or_else(|| summarize(&residuals, 1_000_000_000))
        .ok_or(TuneError::TooLittleData)?;
    let obs_per_s = s.observations as f64 / seconds.max(1e-9);
    let wheels = base.kinematics.wheel_count();
    let noise = crate::tuning::wheel_noise(
        wheel_travel.into_iter(),
        wheels,
        base.detectors.wheel_chunk_ns,
    )
    .ok_or(TuneError::TooLittleData)?;
    let mut raw = base.raw.clone();
    let d = &mut raw.detectors;
    // 2. The paper's way: a conservative band around the measured long-term mean, σ² above the
    //    measured variance (the paper: 0.001 for a measured 0.00005–0.00019).
    for k in 0..3 {
        let half = (3.0 * s.mean[k].abs()).max(0.001);
        d.band.mu_minus[k] = s.mean[k] - half;
        d.band.mu_plus[k] = s.mean[k] + half;
        d.paper.sigma2[k] = 5.0 * s.variance[k];
    }
    // The sequential wheel test's margin from the data: the robot's own long-run mismatch (the
    //    largest |ε̂| any wheel's fit over all of normal driving reads: a radius a little off,
    //    mecanum slip) with half again on top and a 1 % floor. The window test keeps its
    //    configured margin: a 10-chunk window reads more than the long-run mismatch (noise,
    //    jumps), which a margin from the fit alone made false alarms of in the holonomic suite.
    d.wheel.seq_margin = (1.5 * noise.max_abs_eps + 0.01).clamp(0.01, 0.5);
    // The sequential wheel test: the measured chunk noise (never below a millimetre), and the
    //    smallest fault worth stopping for kept as configured but beyond the margin.
    d.wheel.seq_noise_m = noise.sigma_m.max(1e-3);
    // The window wheel test needs enough travel that one localization jump (a few chunk noises)
    //    cannot read as a scale error: 20 chunk noises of travel at least (the holonomic suite
    //    raised one false alarm per 100 h from a 5 cm jump over 0.3 m of slow travel).
    d.wheel.min_travel_m = d.wheel.min_travel_m.max(20.0 * noise.sigma_m).min(100.0);
    d.wheel.seq_min_eps = d.wheel.seq_min_eps.max(d.wheel.seq_margin + 0.01).min(0.99);
    d.wheel.seq_threshold =
        crate::tuning::wheel_seq_threshold(per_hour, d.wheel.chunk_s, wheels).min(1000.0);
    // 3. Thresholds for the target rate: the CUSUM's from its run length, the window's and the
    //    wheel test's from a per-evaluation α — and never below 1.5× what normal driving reached.
    let target_obs = 3600.0 * obs_per_s / per_hour;
    let tmp = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let mut worst_cusum = [0.0f64; 3];
    let mut worst_z = f64::NEG_INFINITY;
    let mut worst_seq = 0.0f64;
    for r in recs {
        let w = stats(&replay(&tmp, r).verdicts);
        worst_z = worst_z.max(w.z);
        worst_seq = worst_seq.max(w.seq);
        for k in 0..3 {
            worst_cusum[k] = worst_cusum[k].max(w.cusum[k]);
        }
    }
    let d = &mut raw.detectors;
    for k in 0..3 {
        let h = cusum_threshold(
            d.band.mu_minus[k],
            d.band.mu_plus[k],
            s.mean[k],
            s.long_run_variance[k],
            target_obs,
        );
        d.cusum.threshold[k] = h.max(1.5 * worst_cusum[k]);
        d.window.sum_std[k] = (s.long_run_variance[k] * obs_per_s * d.window.window_s)
            .sqrt()
            .max(1e-6);
        d.window.p_thresh[k] = per_test_alpha(per_hour, d.window.window_s, 3);
    }
    let z_rate = z_for_alpha(per_test_alpha(per_hour, d.wheel.chunk_s, wheels));
    d.wheel.z = z_rate.max(worst_z + 1.5).min(100.0);
    d.wheel.seq_threshold = d.wheel.seq_threshold.max(1.5 * worst_seq).min(1000.0);
    let tuned = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let margins = recs
        .iter()
        .map(|r| {
            let w = stats(&replay(&tuned, r).verdicts);
            let cu = (0..3)
                .map(|k| w.cusum[k] / tuned.detectors.cusum_threshold[k])
                .fold(0.0, f64::max);
            Margin {
                session: r.name.clone(),
                cusum: cu,
                wheel: w.z / tuned.detectors.wheel_z,
                wheel_seq: w.seq / tuned.detectors.wheel_seq_threshold,
            }
        })
        .collect();
    Ok(Proposal {
        raw,
        hours: seconds / 3600.0,
        mean: s.mean,
        variance: s.variance,
        long_run_variance: s.long_run_variance,
        wheel_noise: noise,
        margins,
    })
}

impl Proposal {
    /// The `[detectors]` tables, ready to paste.
    pub fn detectors_toml(&self) -> String {
        #[derive(serde::Serialize)]
        struct Wrap<'a> {
            detectors: &'a crate::config::RawDetectors,
        }
        toml::to_string(&Wrap {
            detectors: &self.raw.detectors,
        })
        .unwrap_or_default()
    }
}

/// One session replayed with parameters tuned on the other sessions.
#[derive(Clone, Debug, PartialEq)]
pub struct Holdout {
    /// The session held out.
    pub session: String,
    /// Verdicts with a fault on it (false alarms: the recordings are normal driving).
    pub faulty_verdicts: usize,
    /// Seconds from its start to the first of them.
    pub first_fault_s: Option<f64>,
}

/// Leave one session out: for each session, tune on the others and replay it.
pub fn holdout(
    base: &Config,
    recs: &[Recording],
    per_hour: f64,
) -> Result<Vec<Holdout>, TuneError> {
    let mut out = Vec::with_capacity(recs.len());
    for (k, held) in recs.iter().enumerate() {
        let rest: Vec<Recording> = recs
            .iter()
            .enumerate()
            .filter(|(i, _)| *i != k)
            .map(|(_, r)| r.clone())
            .collect();
        let tuned =
            Config::validate(propose(base, &rest, per_hour)?.raw).map_err(TuneError::Invalid)?;
        let r = replay(&tuned, held);
        out.push(Holdout {
            session: held.name.clone(),
            faulty_verdicts: r.verdicts.iter().filter(|v| v.fault).count(),
            first_fault_s: r
                .first_fault(0)
                .map(|v| (v.observation.t1_ns - r.span_ns.0) as f64 * 1e-9),
        });
    }
    Ok(out)
}

/// Whether `tune` also replays each session with the values tuned on the others.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeaveOneOut {
    /// Tune on all sessions but one, replay that one; for each session.
    Run,
    /// Only the proposal.
    Skip,
}

/// `faultmon tune`: proposes the `[detectors]` tables from the sessions of `data` and prints
/// them with what the recordings measured (and, with `holdout`, each session replayed with the
/// values tuned on the others).
pub fn tune(
    cfg: &Config,
    source: &crate::lab::replay::Source,
    sessions: &[String],
    per_hour: f64,
    leave_one_out: LeaveOneOut,
) -> Result<(), LabError> {
    if !(per_hour.is_finite() && per_hour > 0.0) {
        return Err(LabError::Argument {
            flag: "--false-alarms-per-hour",
            value: per_hour.to_string(),
            allowed: "must be > 0",
        });
    }
    let recs = crate::lab::replay::load_recordings(
        cfg,
        source,
        sessions,
        0.0,
        crate::lab::bag::Purpose::Monitor,
    )?;
    let p = propose(cfg, &recs, per_hour)?;
    println!(
        "# faultmon tune: {} session(s), {:.3} h of normal driving, target {per_hour} false alarms/h",
        recs.len(),
        p.hours
    );
    let row = |label: &str, fmt: &dyn Fn(f64) -> String, v: [f64; 3]| {
        println!("# {label:<25}{} {} {}", fmt(v[0]), fmt(v[1]), fmt(v[2]));
    };
    row("mean x per observation", &|v| format!("{v:+.3e}"), p.mean);
    row("variance", &|v| format!("{v:.3e}"), p.variance);
    row(
        "long-run variance (10 s)",
        &|v| format!("{v:.3e}"),
        p.long_run_variance,
    );
    println!(
        "# wheel chunks: {} of {:.1} s; residual sd {:.4} m per chunk; largest normal |ε̂| {:.3} → seq_margin {:.3} (the smallest fault worth stopping for, detectors.wheel.seq_min_eps, must lie beyond it)",
        p.wheel_noise.chunks,
        cfg.raw.detectors.wheel.chunk_s,
        p.wheel_noise.sigma_m,
        p.wheel_noise.max_abs_eps,
        p.raw.detectors.wheel.seq_margin
    );
    println!("# margin to a false alarm (max statistic / threshold; < 1 is quiet):");
    for m in &p.margins {
        println!(
            "#   {:<16} CUSUM {:.2}   wheel {:.2}   wheel-seq {:.2}",
            m.session, m.cusum, m.wheel, m.wheel_seq
        );
    }
    if leave_one_out == LeaveOneOut::Run && recs.len() > 1 {
        println!("# leave one session out (tuned on the others, replayed on it):");
        for h in &holdout(cfg, &recs, per_hour)? {
            match h.first_fault_s {
                None => println!("#   {:<16} no false alarm", h.session),
                Some(t) => println!(
                    "#   {:<16} {} faulty verdicts (first at {t:.1} s)",
                    h.session, h.faulty_verdicts
                ),
            }
        }
    }
    print!("{}", p.detectors_toml());
    Ok(())
}
