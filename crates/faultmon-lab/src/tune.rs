//! `faultmon-lab tune`: detector parameters from recordings of normal driving, the way the paper
//! chose its own (measure the variance and the long-term mean of x per dimension, then choose
//! conservative values), plus thresholds for a target false-alarm rate, and the margin each
//! session had to a false alarm.

use crate::error::{LabError, TuneError};
use crate::recording::Recording;
use crate::replay::replay;
use crate::tuning::{cusum_threshold, per_test_alpha, summarize, z_for_alpha};
use faultmon_config::raw::RawConfig;
use faultmon_config::Config;
use faultmon_core::monitor::Verdict;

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
    /// The gyro's calibration and the pairwise residuals, when `[imu]` is configured and the
    /// recordings have an IMU.
    pub heading: Option<HeadingFit>,
}

/// What normal driving says about the gyro.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingFit {
    /// Intervals with the gyro used.
    pub intervals: usize,
    /// Least squares of the localization's heading change on the gyro's integral and the
    /// interval's length: the robot's yaw = scale × the gyro's − bias.
    pub scale: f64,
    /// The gyro's bias (rad/s).
    pub bias_rad_s: f64,
    /// The encoders' yaw over the gyro's (scaled): how much the wheel geometry's rotation differs.
    pub encoder_ratio: f64,
    /// Mean pairwise residual per interval (encoders−gyro, localization−gyro, encoders−localization).
    pub mean: [f64; 3],
    /// Long-run variance per interval, per pair.
    pub long_run_variance: [f64; 3],
    /// Standstill intervals, and the gyro's noise density measured on them (rad/s/√Hz; `None`
    /// with fewer than 20: `imu.gyro_noise_density` is left as it is).
    pub standstill_intervals: usize,
    /// See `standstill_intervals`.
    pub noise_density: Option<f64>,
    /// The sequential wheel test's heading channel (`None`: too little driving with the gyro).
    pub wheel_heading: Option<WheelHeadingFit>,
    /// The encoders' consistency (`None`: no redundant wheel, or too little driving).
    pub consistency: Option<ConsistencyFit>,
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
    /// The heading test's largest pair score (1.0 = its threshold; 0 without `[imu]`).
    pub heading: f64,
}

/// The largest statistics normal driving reached: the wheel-space z excess, the CUSUM per
/// dimension, the sequential wheel test.
#[derive(Clone, Copy, Debug, Default)]
struct Worst {
    z: f64,
    cusum: [f64; 3],
    seq: f64,
    /// The pairwise heading CUSUMs' largest sums (rad).
    heading: [f64; 3],
    /// The largest pair score.
    heading_score: f64,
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
        if let Some(h) = &v.heading {
            for k in 0..3 {
                w.heading[k] = w.heading[k].max(h.cusum[k].upper.max(h.cusum[k].lower));
                w.heading_score = w.heading_score.max(h.score[k]);
            }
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

/// Proposes detector parameters from `recs` for `per_hour` false alarms per hour, starting from
/// `base` (its geometry and alignment are kept).
pub fn propose(
    base: &Config,
    recs: &[Recording],
    per_hour: f64,
    min_fault: Option<f64>,
) -> Result<Proposal, TuneError> {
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
    // 1b. The band below holds per observation of the recordings; the CUSUM allows it per their
    //    median pose interval, so that the thresholds stay valid when only a rate changes.
    let mut intervals: Vec<u64> = residuals.iter().map(|(dt, _)| *dt).collect();
    intervals.sort_unstable();
    if let Some(&m) = intervals.get(intervals.len() / 2) {
        d.cusum.reference_interval_s = ((m as f64 * 1e-6).round() * 1e-3).clamp(0.001, 10.0);
    }
    set_band_and_wheel(&mut raw, &s, &noise, min_fault, per_hour, wheels);
    // 3. Thresholds for the target rate: the CUSUM's from its run length, the window's and the
    //    wheel test's from a per-evaluation α — and never below 1.5× what normal driving reached.
    let target_obs = 3600.0 * obs_per_s / per_hour;
    set_thresholds(&mut raw, recs, &s, obs_per_s, per_hour, target_obs)?;
    let heading = match base.imu {
        Some(_) if recs.iter().any(|r| !r.imu.is_empty()) => {
            Some(tune_heading(&mut raw, recs, target_obs)?)
        }
        _ => None,
    };
    let tuned = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    Ok(Proposal {
        raw,
        hours: seconds / 3600.0,
        mean: s.mean,
        variance: s.variance,
        long_run_variance: s.long_run_variance,
        wheel_noise: noise,
        margins: margins(&tuned, recs),
        heading,
    })
}

/// Step 2: the band and σ² the paper's way, and the wheel tests' margin, noise, travel, smallest
/// fault and threshold from the wheels' measured noise.
fn set_band_and_wheel(
    raw: &mut RawConfig,
    s: &crate::tuning::NormalSummary,
    noise: &crate::tuning::WheelNoise,
    min_fault: Option<f64>,
    per_hour: f64,
    wheels: usize,
) {
    let d = &mut raw.detectors;
    // The paper's way: a conservative band around the measured long-term mean, σ² above the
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
    // The owner's smallest fault worth a stop (`--min-fault`) when given; never inside the
    //    robot's own mismatch.
    if let Some(m) = min_fault {
        d.wheel.seq_min_eps = m;
    }
    d.wheel.seq_min_eps = d.wheel.seq_min_eps.max(d.wheel.seq_margin + 0.01).min(0.99);
    d.wheel.seq_threshold =
        crate::tuning::wheel_seq_threshold(per_hour, d.wheel.chunk_s, wheels).min(1000.0);
}

/// Step 3: the CUSUM's, the window's and the wheel test's thresholds for `per_hour` false alarms,
/// each at least 1.5× what the recordings reached under the config so far.
fn set_thresholds(
    raw: &mut RawConfig,
    recs: &[Recording],
    s: &crate::tuning::NormalSummary,
    obs_per_s: f64,
    per_hour: f64,
    target_obs: f64,
) -> Result<(), TuneError> {
    let tmp = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let wheels = tmp.kinematics.wheel_count();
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
    Ok(())
}

/// How close each recording comes to each threshold of the tuned config (1: at the threshold).
fn margins(tuned: &Config, recs: &[Recording]) -> Vec<Margin> {
    recs.iter()
        .map(|r| {
            let w = stats(&replay(tuned, r).verdicts);
            let cu = (0..3)
                .map(|k| w.cusum[k] / tuned.detectors.cusum_threshold[k])
                .fold(0.0, f64::max);
            Margin {
                session: r.name.clone(),
                cusum: cu,
                wheel: w.z / tuned.detectors.wheel_z,
                wheel_seq: w.seq / tuned.detectors.wheel_seq_threshold,
                heading: w.heading_score,
            }
        })
        .collect()
}

/// The gyro's rate noise density (rad/s/√Hz) from standstill intervals `(rate, Δt)`: the
/// variance of an interval's mean rate is density²/Δt. `None` with fewer than 20 intervals (the
/// config's value stays).
fn noise_density(still: &[(f64, f64)]) -> Option<f64> {
    if still.len() < 20 {
        return None;
    }
    let t: f64 = still.iter().map(|(_, dt)| dt).sum();
    let mean = still.iter().map(|(r, dt)| r * dt).sum::<f64>() / t;
    let var_dt = still
        .iter()
        .map(|(r, dt)| (r - mean) * (r - mean) * dt)
        .sum::<f64>()
        / still.len() as f64;
    let d = var_dt.sqrt();
    d.is_finite().then(|| d.clamp(1e-6, 1.0))
}

/// The gyro's scale and bias, and the pairwise CUSUMs' allowances and thresholds, from normal
/// driving; `raw` (with an `[imu]`) is updated in place.
fn tune_heading(
    raw: &mut RawConfig,
    recs: &[Recording],
    target_obs: f64,
) -> Result<HeadingFit, TuneError> {
    // 1. Scale and bias: the localization's heading change against the raw gyro integral,
    //    recovered from each interval's evaluation (g = scale·∫ω − b̂·Δt with the values in force).
    let cfg = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let gyro = fit_gyro(&cfg, recs)?;
    let i = raw.imu.get_or_insert_with(Default::default);
    i.gyro_scale = gyro.scale.clamp(0.1, 10.0);
    i.gyro_bias_rad_s = gyro.bias.clamp(-i.bias_limit_rad_s, i.bias_limit_rad_s);
    let density = noise_density(&gyro.still);
    if let Some(d) = density {
        i.gyro_noise_density = d;
    }
    let (s, banded) = tune_pairs(raw, recs, target_obs)?;
    // 3. The sequential wheel test's heading channel: the encoders' yaw against the calibrated
    //    gyro's, and one chunk's noise and each wheel's apparent scale error on normal driving.
    let wheel_heading = wheel_heading_channel(&banded, recs);
    if let Some(w) = &wheel_heading {
        let i = raw.imu.get_or_insert_with(Default::default);
        i.wheel_yaw_ratio = w.ratio;
        i.wheel_heading_noise_rad = w.noise_rad;
        i.wheel_heading_margin = w.margin;
    }
    // 4. The encoders' consistency, which the attribution reads (with redundant wheels only).
    let consistency = consistency_noise(&banded, recs);
    if let Some(c) = &consistency {
        raw.detectors.attribution.consistency_noise_m = c.noise_m;
    }
    Ok(HeadingFit {
        intervals: gyro.intervals,
        scale: gyro.scale,
        bias_rad_s: gyro.bias,
        encoder_ratio: gyro.encoder_ratio,
        mean: s.mean,
        long_run_variance: s.long_run_variance,
        standstill_intervals: gyro.still.len(),
        noise_density: density,
        wheel_heading,
        consistency,
    })
}

/// The gyro's scale and bias fitted to the localization's heading changes.
struct GyroFit {
    scale: f64,
    bias: f64,
    intervals: usize,
    /// The encoders' yaw over the calibrated gyro's.
    encoder_ratio: f64,
    /// Standstill intervals: (the gyro's bias-corrected rate, Δt), for its noise density.
    still: Vec<(f64, f64)>,
}

/// Least squares of `loc ≈ s·G − b·Δt` over every interval with the gyro.
fn fit_gyro(cfg: &Config, recs: &[Recording]) -> Result<GyroFit, TuneError> {
    let Some(imu) = &cfg.imu else {
        return Err(TuneError::TooLittleData);
    };
    let s0 = imu.heading.gyro_scale;
    // Normal equations of loc ≈ s·G − b·Δt.
    let (mut gg, mut gd, mut dd, mut lg, mut ld) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut eg, mut gg_enc) = (0.0, 0.0);
    let mut intervals = 0;
    let mut still: Vec<(f64, f64)> = Vec::new();
    for r in recs {
        for v in &replay(cfg, r).verdicts {
            let Some(h) = v.heading.filter(|h| h.with_gyro) else {
                continue;
            };
            let o = &v.observation;
            let dt = (o.t1_ns - o.t0_ns) as f64 * 1e-9;
            let g = (h.gyro_rad + h.bias_rad_s * dt) / s0;
            let l = o.localization.theta;
            gg += g * g;
            gd += g * dt;
            dd += dt * dt;
            lg += l * g;
            ld += l * dt;
            eg += o.encoder.theta * g;
            gg_enc += g * g;
            intervals += 1;
            let still_limit = imu.heading.still_travel_m;
            if o.wheel_travel_m[..o.wheel_count]
                .iter()
                .all(|d| d.abs() < still_limit)
                && dt > 0.0
            {
                still.push((h.gyro_rad / dt, dt));
            }
        }
    }
    // [gg −gd; −gd dd]·[s; b] = [lg; −ld]
    let det = gg * dd - gd * gd;
    if intervals < 30 || !(det.abs() > 1e-18) {
        return Err(TuneError::TooLittleData);
    }
    let scale = (lg * dd - gd * ld) / det;
    let bias = (gd * lg - gg * ld) / det;
    Ok(GyroFit {
        scale,
        bias,
        intervals,
        encoder_ratio: if gg_enc > 0.0 {
            eg / gg_enc / scale
        } else {
            f64::NAN
        },
        still,
    })
}

/// Step 2 of the heading: the pairwise residuals with the calibrated gyro: a band and a threshold per pair, as for
/// the body-space CUSUM, never below 1.5× what normal driving reached. Returns their summary
/// and the config so far.
fn tune_pairs(
    raw: &mut RawConfig,
    recs: &[Recording],
    target_obs: f64,
) -> Result<(crate::tuning::NormalSummary, Config), TuneError> {
    let cal = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let mut residuals = Vec::new();
    for r in recs {
        for v in &replay(&cal, r).verdicts {
            if let Some(h) = v.heading.filter(|h| h.with_gyro) {
                let o = &v.observation;
                residuals.push((o.t1_ns - o.t0_ns, h.residual));
            }
        }
    }
    let s = summarize(&residuals, 10_000_000_000)
        .or_else(|| summarize(&residuals, 1_000_000_000))
        .ok_or(TuneError::TooLittleData)?;
    let i = raw.imu.get_or_insert_with(Default::default);
    let obs_per_s = {
        let secs: f64 = residuals.iter().map(|(dt, _)| *dt as f64 * 1e-9).sum();
        residuals.len() as f64 / secs.max(1e-9)
    };
    for k in 0..3 {
        i.heading.sum_std[k] = (s.long_run_variance[k] * obs_per_s * i.heading.window_s)
            .sqrt()
            .clamp(1e-6, 100.0);
        let half = (3.0 * s.mean[k].abs()).max(0.001);
        i.heading.mu_minus[k] = s.mean[k] - half;
        i.heading.mu_plus[k] = s.mean[k] + half;
        i.heading.threshold[k] = cusum_threshold(
            i.heading.mu_minus[k],
            i.heading.mu_plus[k],
            s.mean[k],
            s.long_run_variance[k],
            target_obs,
        )
        .min(100.0);
    }
    let banded = Config::validate(raw.clone()).map_err(TuneError::Invalid)?;
    let mut worst = [0.0f64; 3];
    for r in recs {
        let w = stats(&replay(&banded, r).verdicts);
        for k in 0..3 {
            worst[k] = worst[k].max(w.heading[k]);
        }
    }
    let i = raw.imu.get_or_insert_with(Default::default);
    for k in 0..3 {
        i.heading.threshold[k] = i.heading.threshold[k].max(1.5 * worst[k]).min(100.0);
    }
    Ok((s, banded))
}

/// The heading channel's tuned values, and the chunks they come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelHeadingFit {
    /// The encoders' yaw over the calibrated gyro's.
    pub ratio: f64,
    /// One chunk's standard deviation of θ_enc − ratio·g (rad).
    pub noise_rad: f64,
    /// The largest |apparent ε| + 3 standard errors over the wheels, at least 0.01.
    pub margin: f64,
    /// Chunks measured.
    pub chunks: usize,
}

/// Measures the heading channel on normal driving with `cfg` (its gyro calibrated); `None` with
/// fewer than 20 chunks.
fn wheel_heading_channel(cfg: &Config, recs: &[Recording]) -> Option<WheelHeadingFit> {
    use faultmon_core::kinematics::MAX_WHEELS;
    let n = cfg.kinematics.wheel_count().min(MAX_WHEELS);
    let yaw_per_m = cfg.kinematics.yaw_per_metre();
    let replays: Vec<_> = recs.iter().map(|r| replay(cfg, r).verdicts).collect();
    let with_gyro = || {
        replays
            .iter()
            .flatten()
            .filter_map(|v| v.heading.filter(|h| h.with_gyro).map(|h| (v, h)))
    };
    let (eg, gg) = with_gyro().fold((0.0, 0.0), |(a, b), (v, h)| {
        (
            a + v.observation.encoder.theta * h.gyro_rad,
            b + h.gyro_rad * h.gyro_rad,
        )
    });
    if !(gg > 0.0) {
        return None;
    }
    let ratio = (eg / gg).clamp(0.5, 2.0);
    // Chunks of the wheel test's length, per session.
    let chunk_ns = cfg.detectors.wheel_chunk_ns.max(1);
    let mut chunks: Vec<(f64, [f64; MAX_WHEELS])> = Vec::new();
    for vs in &replays {
        let (mut r, mut he, mut t) = (0.0, [0.0; MAX_WHEELS], 0u64);
        for v in vs {
            let Some(h) = v.heading.filter(|h| h.with_gyro) else {
                continue;
            };
            let o = &v.observation;
            r += o.encoder.theta - ratio * h.gyro_rad;
            for w in 0..n {
                he[w] += yaw_per_m[w] * o.wheel_travel_m[w];
            }
            t += o.t1_ns - o.t0_ns;
            if t >= chunk_ns {
                chunks.push((r, he));
                (r, he, t) = (0.0, [0.0; MAX_WHEELS], 0);
            }
        }
    }
    if chunks.len() < 20 {
        return None;
    }
    let noise = (chunks.iter().map(|(r, _)| r * r).sum::<f64>() / chunks.len() as f64).sqrt();
    let mut margin = 0.01f64;
    for w in 0..n {
        let see: f64 = chunks.iter().map(|(_, he)| he[w] * he[w]).sum();
        if see > 0.0 {
            let s: f64 = chunks.iter().map(|(r, he)| r * he[w]).sum::<f64>() / see;
            margin = margin.max(s.abs() + 3.0 * noise / see.sqrt());
        }
    }
    (noise.is_finite() && noise > 0.0).then_some(WheelHeadingFit {
        ratio,
        noise_rad: noise.clamp(1e-6, 10.0),
        margin: margin.min(0.5),
        chunks: chunks.len(),
    })
}

/// The encoders' consistency measured on normal driving.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConsistencyFit {
    /// One chunk's standard deviation of the residual no rigid motion explains, along one
    /// direction of it (m): `detectors.attribution.consistency_noise_m`.
    pub noise_m: f64,
    /// Chunks measured (those in which some wheel travelled at least 5 cm).
    pub chunks: usize,
    /// The largest χ² one wheel's scale error beyond `detectors.wheel.seq_margin` explains in any
    /// window of normal driving, less the look-elsewhere, against the attribution's bar of `max(z, margin)²`: how near normal
    /// driving comes to naming the encoders.
    pub largest_fit: f64,
}

/// Measures the consistency residual's chunk noise on normal driving (chunks of the wheel test's
/// length; those in which the robot stood are left out, they would make the noise look smaller
/// than it is while driving); `None` without a redundant wheel or with fewer than 20 chunks.
fn consistency_noise(cfg: &Config, recs: &[Recording]) -> Option<ConsistencyFit> {
    use faultmon_core::detect::heading::beyond_band;
    use faultmon_core::detect::wheel::scale_band;
    use faultmon_core::kinematics::MAX_WHEELS;
    let n = cfg.kinematics.wheel_count().min(MAX_WHEELS);
    let p = cfg.kinematics.consistency_projector();
    let redundancy: f64 = (0..n).map(|i| p[i][i]).sum();
    if redundancy < 0.5 {
        return None;
    }
    let chunk_ns = cfg.detectors.wheel_chunk_ns.max(1);
    let mut sessions: Vec<Vec<[f64; MAX_WHEELS]>> = Vec::new();
    for r in recs {
        let (mut e, mut t, mut chunks) = ([0.0; MAX_WHEELS], 0u64, Vec::new());
        for v in replay(cfg, r).verdicts {
            let o = &v.observation;
            for (a, d) in e.iter_mut().zip(&o.wheel_travel_m).take(n) {
                *a += d;
            }
            t += o.t1_ns - o.t0_ns;
            if t >= chunk_ns {
                chunks.push(e);
                (e, t) = ([0.0; MAX_WHEELS], 0);
            }
        }
        sessions.push(chunks);
    }
    let residual = |e: &[f64; MAX_WHEELS]| -> [f64; MAX_WHEELS] {
        std::array::from_fn(|i| (0..n).map(|k| p[i][k] * e[k]).sum())
    };
    let moving = |e: &&[f64; MAX_WHEELS]| e.iter().any(|d| d.abs() >= 0.05);
    let (mut sq, mut count) = (0.0, 0usize);
    for e in sessions.iter().flatten().filter(moving) {
        sq += residual(e).iter().map(|r| r * r).sum::<f64>();
        count += 1;
    }
    if count < 20 {
        return None;
    }
    let noise = (sq / (count as f64 * redundancy)).sqrt();
    if !(noise.is_finite() && noise > 0.0) {
        return None;
    }
    // The attribution's statistic on every window of normal driving.
    let window = cfg.detectors.wheel_window_chunks.max(1);
    let band = scale_band(cfg.detectors.wheel_seq_margin);
    let mut largest = f64::NEG_INFINITY;
    for chunks in &sessions {
        for end in 1..=chunks.len() {
            let w = &chunks[end.saturating_sub(window)..end];
            for i in (0..n).filter(|&i| p[i][i] > 1e-9) {
                let s = p[i][i].sqrt();
                let (mut qe, mut ee) = (0.0, 0.0);
                for e in w.iter().rev() {
                    qe += residual(e)[i] / (noise * s) * (s * e[i] / noise);
                    ee += (s * e[i] / noise).powi(2);
                    if ee > 0.0 {
                        let look = 2.0 * ((w.len() * n) as f64).ln();
                        largest = largest.max(beyond_band(qe, ee, band) - look);
                    }
                }
            }
        }
    }
    Some(ConsistencyFit {
        noise_m: noise.clamp(1e-6, 10.0),
        chunks: count,
        largest_fit: largest,
    })
}

impl Proposal {
    /// The `[detectors]` tables (and `[imu]`, when configured), ready to paste.
    pub fn detectors_toml(&self) -> String {
        #[derive(serde::Serialize)]
        struct Wrap<'a> {
            detectors: &'a faultmon_config::raw::RawDetectors,
            #[serde(skip_serializing_if = "Option::is_none")]
            imu: Option<&'a faultmon_config::raw::RawImu>,
        }
        toml::to_string(&Wrap {
            detectors: &self.raw.detectors,
            imu: self.raw.imu.as_ref(),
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
        let tuned = Config::validate(propose(base, &rest, per_hour, None)?.raw)
            .map_err(TuneError::Invalid)?;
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

/// `faultmon-lab tune`: proposes the `[detectors]` tables from the sessions of `data` and prints
/// them with what the recordings measured (and, with `holdout`, each session replayed with the
/// values tuned on the others).
pub fn tune(
    cfg: &Config,
    source: &crate::replay::Source,
    sessions: &[String],
    per_hour: f64,
    leave_one_out: LeaveOneOut,
    min_fault: Option<f64>,
) -> Result<(), LabError> {
    check_tune_args(per_hour, min_fault)?;
    let recs =
        crate::replay::load_recordings(cfg, source, sessions, 0.0, crate::bag::Purpose::Monitor)?;
    let p = propose(cfg, &recs, per_hour, min_fault)?;
    println!(
        "# faultmon-lab tune: {} session(s), {:.3} h of normal driving, target {per_hour} false alarms/h",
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
    print_wheel_noise(cfg, &p, per_hour, min_fault);
    println!("# margin to a false alarm (max statistic / threshold; < 1 is quiet):");
    for m in &p.margins {
        println!(
            "#   {:<16} CUSUM {:.2}   wheel {:.2}   wheel-seq {:.2}   heading {:.2}",
            m.session, m.cusum, m.wheel, m.wheel_seq, m.heading
        );
    }
    print_heading(&p, cfg);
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

/// `--false-alarms-per-hour` and `--min-fault` in their ranges.
fn check_tune_args(per_hour: f64, min_fault: Option<f64>) -> Result<(), LabError> {
    if !(per_hour.is_finite() && per_hour > 0.0) {
        return Err(LabError::Argument {
            flag: "--false-alarms-per-hour",
            value: per_hour.to_string(),
            allowed: "must be > 0",
        });
    }
    if let Some(m) = min_fault {
        if !(m.is_finite() && m > 0.0 && m < 0.99) {
            return Err(LabError::Argument {
                flag: "--min-fault",
                value: m.to_string(),
                allowed: "a wheel scale error |ε| > 0 and < 0.99, e.g. 0.05",
            });
        }
    }
    Ok(())
}

/// The wheel tests' noise, margin and smallest fault worth a stop, with its expected delay.
fn print_wheel_noise(cfg: &Config, p: &Proposal, per_hour: f64, min_fault: Option<f64>) {
    println!(
        "# wheel chunks: {} of {:.1} s; residual sd {:.4} m per chunk; largest normal |ε̂| {:.3} → seq_margin {:.3} (the smallest fault worth stopping for, detectors.wheel.seq_min_eps, must lie beyond it)",
        p.wheel_noise.chunks,
        cfg.raw.detectors.wheel.chunk_s,
        p.wheel_noise.sigma_m,
        p.wheel_noise.max_abs_eps,
        p.raw.detectors.wheel.seq_margin
    );
    let w = &p.raw.detectors.wheel;
    let n = &p.wheel_noise;
    let min_eps = w.seq_min_eps;
    if let Some(m) = min_fault {
        if (min_eps - m).abs() > 1e-12 {
            println!(
                "# --min-fault {m}: inside the robot's own mismatch (seq_margin {:.3}); seq_min_eps raised to {min_eps:.3}: a smaller fault cannot be told from normal driving here",
                w.seq_margin
            );
        }
    }
    let delay = crate::tuning::wheel_seq_expected_delay_s(
        min_eps,
        w.seq_margin,
        min_eps,
        n.sigma_m.max(1e-3),
        n.mean_sq_travel_m2,
        w.seq_threshold,
        w.chunk_s,
    );
    println!(
        "# smallest fault worth a stop: ε = {min_eps:.3} (detectors.wheel.seq_min_eps); expected delay of the sequential wheel test for it: {delay:.0} s of driving like these recordings (wheel travel rms {:.3} m per {:.1} s chunk, Wald's bound with the measured noise); its false-alarm rate: the target, {per_hour} per hour (threshold {:.1})",
        n.mean_sq_travel_m2.sqrt(),
        w.chunk_s,
        w.seq_threshold
    );
}

/// The gyro's calibration and the heading channel, when the recordings have an IMU.
fn print_heading(p: &Proposal, cfg: &Config) {
    match (&p.heading, &cfg.imu) {
        (Some(h), _) => {
            println!(
            "# gyro over {} intervals: robot yaw = {:.4} × gyro − {:+.5} rad/s; the wheels' yaw reads {:.3}× it; pair residual mean {:+.2e} {:+.2e} {:+.2e}, long-run variance {:.2e} {:.2e} {:.2e} (encoders−gyro, localization−gyro, encoders−localization)",
            h.intervals, h.scale, h.bias_rad_s, h.encoder_ratio, h.mean[0], h.mean[1], h.mean[2],
            h.long_run_variance[0], h.long_run_variance[1], h.long_run_variance[2]
            );
            if let Some(w) = &h.wheel_heading {
                println!("# the wheel test's heading channel over {} chunks: wheels' yaw = {:.3} × gyro's, chunk noise {:.4} rad, margin ε {:.3} (wheel_yaw_ratio, wheel_heading_noise_rad, wheel_heading_margin)", w.chunks, w.ratio, w.noise_rad, w.margin);
            }
            if let Some(c) = &h.consistency {
                let a = &cfg.raw.detectors.attribution;
                let z = a.z.max(a.margin);
                println!("# the encoders' consistency over {} chunks: chunk noise {:.4} m (detectors.attribution.consistency_noise_m); the most a wheel's scale error explains in any window of normal driving is {:.1} in χ² beyond the look-elsewhere, the bar {:.1}", c.chunks, c.noise_m, c.largest_fit, z * z);
            }
            match h.noise_density {
                Some(d) => println!("# gyro noise density {d:.2e} rad/s/√Hz from {} standstill intervals (gyro_noise_density)", h.standstill_intervals),
                None => println!("# {} standstill intervals: too few to measure the gyro's noise density (gyro_noise_density left as it is)", h.standstill_intervals),
            }
        }
        (None, Some(_)) => println!(
            "# [imu] is configured but the recordings have no IMU samples: [imu] left as it is"
        ),
        (None, None) => {}
    }
}
