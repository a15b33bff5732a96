//! Detector parameters from a target false-alarm rate and measured normal residuals.
//!
//! The residuals of real robots are strongly autocorrelated (lag-1 ≈ −0.5: one pose error enters
//! two consecutive differences with opposite signs), so σ²/n of single steps misstates the
//! variance of a mean several-fold. Everything here works with the variance of *sums over
//! chunks* (about a second long), the long-run variance that governs windows and CUSUMs alike.

use faultmon_core::gaussian::upper_quantile;

/// Per-dimension summary of normal residuals.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalSummary {
    /// Observations used.
    pub observations: u64,
    /// Mean residual per observation.
    pub mean: [f64; 3],
    /// Variance of one observation.
    pub variance: [f64; 3],
    /// Long-run variance per observation: Var(chunk sum) / observations per chunk.
    pub long_run_variance: [f64; 3],
    /// Chunks the long-run variance came from.
    pub chunks: u64,
}

/// Summarizes residuals `(duration_ns, x)` of normal driving, with chunks of `chunk_ns`.
///
/// Returns `None` with fewer than 3 complete chunks.
pub fn summarize(residuals: &[(u64, [f64; 3])], chunk_ns: u64) -> Option<NormalSummary> {
    let n = residuals.len();
    if n == 0 {
        return None;
    }
    let mut mean = [0.0; 3];
    for (_, x) in residuals {
        for d in 0..3 {
            mean[d] += x[d] / n as f64;
        }
    }
    let mut variance = [0.0; 3];
    for (_, x) in residuals {
        for d in 0..3 {
            variance[d] += (x[d] - mean[d]).powi(2) / (n.max(2) - 1) as f64;
        }
    }
    // Sums of deviations from the mean over consecutive chunks.
    let mut chunk_sums: Vec<([f64; 3], u64)> = Vec::new();
    let (mut acc, mut count, mut dur) = ([0.0; 3], 0u64, 0u64);
    for (dt, x) in residuals {
        for d in 0..3 {
            acc[d] += x[d] - mean[d];
        }
        count += 1;
        dur += dt;
        if dur >= chunk_ns {
            chunk_sums.push((acc, count));
            (acc, count, dur) = ([0.0; 3], 0, 0);
        }
    }
    if chunk_sums.len() < 3 {
        return None;
    }
    let per_chunk = chunk_sums.iter().map(|c| c.1).sum::<u64>() as f64 / chunk_sums.len() as f64;
    let mut lrv = [0.0; 3];
    for (s, _) in &chunk_sums {
        for d in 0..3 {
            lrv[d] += s[d] * s[d] / (chunk_sums.len() - 1) as f64;
        }
    }
    for v in lrv.iter_mut() {
        *v /= per_chunk;
    }
    Some(NormalSummary {
        observations: n as u64,
        mean,
        variance,
        long_run_variance: lrv,
        chunks: chunk_sums.len() as u64,
    })
}

/// Expected observations until a one-sided CUSUM with allowance margin `delta` (allowance minus
/// the true mean, per observation) and long-run variance `var` per observation crosses `h`
/// (Brownian approximation; without Siegmund's correction, which makes the h derived from it
/// slightly conservative).
pub fn cusum_arl(h: f64, delta: f64, var: f64) -> f64 {
    if delta.abs() < 1e-15 {
        return h * h / var;
    }
    let a = 2.0 * delta * h / var;
    var / (2.0 * delta * delta) * (a.exp_m1() - a)
}

/// The CUSUM threshold h for one dimension so that both sides together alarm on average once per
/// `target_observations` normal observations. `mean` is the normal mean residual, `mu_minus` /
/// `mu_plus` the allowances, `var` the long-run variance per observation.
pub fn cusum_threshold(
    mu_minus: f64,
    mu_plus: f64,
    mean: f64,
    var: f64,
    target_observations: f64,
) -> f64 {
    let rate =
        |h: f64| 1.0 / cusum_arl(h, mu_plus - mean, var) + 1.0 / cusum_arl(h, mean - mu_minus, var);
    let (mut lo, mut hi) = (0.0, var.sqrt().max(1e-12));
    while rate(hi) > 1.0 / target_observations && hi < 1e12 {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if rate(mid) > 1.0 / target_observations {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// The per-evaluation false-alarm probability that gives `per_hour` false alarms per hour when a
/// test is evaluated on independent stretches of `stretch_s` seconds and `tests` tests run side by
/// side (Bonferroni).
pub fn per_test_alpha(per_hour: f64, stretch_s: f64, tests: usize) -> f64 {
    (per_hour * stretch_s / 3600.0 / tests.max(1) as f64).clamp(1e-300, 0.5)
}

/// The z beyond which a normal statistic passes with probability `alpha` (one-sided).
pub fn z_for_alpha(alpha: f64) -> f64 {
    upper_quantile(alpha)
}

/// The per-chunk residual noise of each wheel in normal driving: what the sequential wheel
/// test's `seq_noise_m` is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelNoise {
    /// Chunks measured.
    pub chunks: usize,
    /// Standard deviation of a chunk's residual about the wheel's own fitted scale, pooled over
    /// the wheels (m).
    pub sigma_m: f64,
    /// The largest |ε̂| of any wheel fitted over all the chunks (the robot's own normal
    /// mismatch, e.g. a wheel radius a little off).
    pub max_abs_eps: f64,
    /// The mean square of a wheel's travel per chunk (m²): how much evidence a chunk of this
    /// driving carries about a scale error.
    pub mean_sq_travel_m2: f64,
}

/// Sums `(dt_ns, wheel travel, implied travel)` of consecutive observations into chunks of
/// `chunk_ns`, as the wheel-space detector does, fits each wheel's scale on its own travel and
/// measures the scatter. `None` with fewer than 10 chunks.
pub fn wheel_noise(
    obs: impl Iterator<
        Item = (
            u64,
            [f64; faultmon_core::kinematics::MAX_WHEELS],
            [f64; faultmon_core::kinematics::MAX_WHEELS],
        ),
    >,
    wheels: usize,
    chunk_ns: u64,
) -> Option<WheelNoise> {
    use faultmon_core::kinematics::MAX_WHEELS;
    let n = wheels.min(MAX_WHEELS);
    let (mut see, mut sre, mut srr) = (
        [0.0f64; MAX_WHEELS],
        [0.0f64; MAX_WHEELS],
        [0.0f64; MAX_WHEELS],
    );
    let (mut e, mut r) = ([0.0f64; MAX_WHEELS], [0.0f64; MAX_WHEELS]);
    let (mut acc, mut chunks) = (0u64, 0usize);
    for (dt, travel, implied) in obs {
        for i in 0..n {
            e[i] += travel[i];
            r[i] += travel[i] - implied[i];
        }
        acc = acc.saturating_add(dt);
        if acc >= chunk_ns {
            if (0..n).all(|i| e[i].is_finite() && r[i].is_finite()) {
                for i in 0..n {
                    see[i] += e[i] * e[i];
                    sre[i] += r[i] * e[i];
                    srr[i] += r[i] * r[i];
                }
                chunks += 1;
            }
            e = [0.0; MAX_WHEELS];
            r = [0.0; MAX_WHEELS];
            acc = 0;
        }
    }
    if chunks < 10 || n == 0 {
        return None;
    }
    let (mut var, mut max_abs_eps) = (0.0, 0.0f64);
    for i in 0..n {
        let s = if see[i] > 0.0 { sre[i] / see[i] } else { 0.0 };
        var += ((srr[i] - s * sre[i]) / (chunks - 1) as f64).max(0.0);
        if s < 1.0 {
            max_abs_eps = max_abs_eps.max((s / (1.0 - s)).abs());
        }
    }
    Some(WheelNoise {
        chunks,
        sigma_m: (var / n as f64).sqrt(),
        max_abs_eps,
        mean_sq_travel_m2: see[..n].iter().sum::<f64>() / (chunks * n) as f64,
    })
}

/// The sequential wheel test's expected delay (s) for a scale error `eps` (|ε| beyond
/// `margin`), tuned for `min_eps`, with chunk noise `sigma_m`, chunks of `chunk_s` carrying a
/// mean square travel `mean_sq_travel_m2`, and threshold `h`: Wald's approximation, `h` over the
/// statistic's mean growth per chunk, `δ/σ² · (|ε| − margin − δ/2) · E[e²]` with
/// `δ = min_eps − margin`. Infinite when the statistic does not grow (|ε| at or below the
/// midpoint between the margin and `min_eps`).
pub fn wheel_seq_expected_delay_s(
    eps: f64,
    margin: f64,
    min_eps: f64,
    sigma_m: f64,
    mean_sq_travel_m2: f64,
    h: f64,
    chunk_s: f64,
) -> f64 {
    let delta = min_eps - margin;
    let growth =
        delta / (sigma_m * sigma_m) * (eps.abs() - margin - 0.5 * delta) * mean_sq_travel_m2;
    if growth > 0.0 && growth.is_finite() {
        h / growth * chunk_s
    } else {
        f64::INFINITY
    }
}

/// The sequential wheel test's threshold for `per_hour` false alarms: its log-likelihood ratio
/// exceeds `h` about once in `e^h` chunks, and it runs two sides per wheel, so
/// `h = ln(2 · wheels · chunks per hour / per_hour)`.
pub fn wheel_seq_threshold(per_hour: f64, chunk_s: f64, wheels: usize) -> f64 {
    (2.0 * wheels.max(1) as f64 * (3600.0 / chunk_s.max(1e-3)) / per_hour.max(1e-12)).ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequential_delay_shrinks_with_the_fault_and_the_travel() {
        let d = |eps, travel| wheel_seq_expected_delay_s(eps, 0.03, 0.05, 0.02, travel, 15.0, 1.0);
        assert!(d(0.05, 0.04) < d(0.045, 0.04));
        assert!(d(0.05, 0.09) < d(0.05, 0.04));
        // At or below the midpoint between the margin and min_eps it never accumulates.
        assert!(d(0.04, 0.04).is_infinite());
        // At ε = min_eps the growth per chunk is δ² E[e²] / (2σ²).
        let expected = 15.0 / (0.02f64.powi(2) * 0.04 / (2.0 * 0.02f64.powi(2)));
        assert!((d(0.05, 0.04) - expected).abs() < 1e-6 * expected);
    }

    #[test]
    fn arl_grows_with_h_and_threshold_inverts_it() {
        let (var, delta) = (1e-4, 1e-3);
        assert!(cusum_arl(0.1, delta, var) > cusum_arl(0.05, delta, var));
        let h = cusum_threshold(-1e-3, 1e-3, 0.0, var, 36_000.0 * 100.0);
        let two_sided = 1.0 / (2.0 / cusum_arl(h, delta, var));
        assert!((two_sided / 3.6e6 - 1.0).abs() < 1e-6, "{two_sided}");
        // A normal mean near the band edge needs a larger h.
        assert!(cusum_threshold(-1e-3, 1e-3, 8e-4, var, 3.6e6) > h);
    }

    #[test]
    fn long_run_variance_sees_negative_autocorrelation() {
        // x_k = e_k − e_{k−1}: sums telescope, so the long-run variance is far below σ².
        let mut state = 12345u64;
        let mut noise = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut prev = noise();
        let xs: Vec<(u64, [f64; 3])> = (0..20_000)
            .map(|_| {
                let e = noise();
                let x = e - prev;
                prev = e;
                (100_000_000, [x, x, x])
            })
            .collect();
        let s = summarize(&xs, 1_000_000_000).unwrap();
        assert!(s.long_run_variance[0] < 0.15 * s.variance[0], "{s:?}");
        assert_eq!(s.chunks, 2000);
    }

    #[test]
    fn alpha_and_z() {
        let a = per_test_alpha(0.01, 10.0, 4);
        assert!((a - 0.01 * 10.0 / 3600.0 / 4.0).abs() < 1e-18);
        assert!((z_for_alpha(0.001) - 3.090_232_306_167_813_5).abs() < 1e-9);
    }
}
