//! The detectors: each parameter between the floor that keeps its detector able to fire and its ceiling.

use super::*;

pub(crate) fn validate_detectors(d: &RawDetectors) -> Result<DetectorParams, ConfigError> {
    let active = active_set(&d.active)?;
    let (mu_minus, mu_plus) = band(d)?;
    let w = &d.wheel;
    let wheel = validate_wheel(w)?;
    Ok(DetectorParams {
        active,
        mu_minus,
        mu_plus,
        sigma2: dims_positive("detectors.paper.sigma2", d.paper.sigma2)?,
        p_thresh: dims_probability("detectors.paper.p_thresh", d.paper.p_thresh)?,
        // Shorter than a pose interval, the window never holds an observation.
        window_ns: (within("detectors.window.window_s", d.window.window_s, 0.5, 600.0)? * 1e9)
            .round() as u64,
        window_sum_std: dims_positive("detectors.window.sum_std", d.window.sum_std)?,
        window_p_thresh: dims_probability("detectors.window.p_thresh", d.window.p_thresh)?,
        cusum_threshold: dims_positive("detectors.cusum.threshold", d.cusum.threshold)?,
        cusum_reference_ns: (within(
            "detectors.cusum.reference_interval_s",
            d.cusum.reference_interval_s,
            0.001,
            10.0,
        )? * 1e9)
            .round() as u64,
        wheel_chunk_ns: wheel.chunk_ns,
        wheel_window_chunks: w.window_chunks,
        wheel_margin: w.margin,
        wheel_z: wheel.z,
        wheel_min_travel_m: w.min_travel_m,
        wheel_seq_margin: w.seq_margin,
        wheel_seq_noise_m: wheel.seq_noise_m,
        wheel_seq_min_eps: w.seq_min_eps,
        wheel_seq_threshold: wheel.seq_threshold,
        warn_fraction: if d.warn_fraction > 0.0 && d.warn_fraction <= 1.0 {
            d.warn_fraction
        } else {
            return Err(out_of_range(
                "detectors.warn_fraction",
                d.warn_fraction,
                "must be > 0 and ≤ 1 (1: a warning only at the threshold itself)",
            ));
        },
    })
}

/// `detectors.active`: the detectors' bits, each named once.
fn active_set(names: &[String]) -> Result<u8, ConfigError> {
    let mut active = 0u8;
    if names.is_empty() {
        return Err(ConfigError::Invalid {
            key: "detectors.active".into(),
            message:
                "at least one detector must be active: \"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\""
                    .into(),
        });
    }
    for (i, name) in names.iter().enumerate() {
        let kind = DetectorKind::from_name(name).ok_or_else(|| ConfigError::Invalid {
            key: format!("detectors.active[{i}]"),
            message: format!(
                "unknown detector \"{name}\"; one of \"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\", \"heading\""
            ),
        })?;
        if active & kind.bit() != 0 {
            return Err(ConfigError::Invalid {
                key: format!("detectors.active[{i}]"),
                message: format!("\"{name}\" is listed twice"),
            });
        }
        active |= kind.bit();
    }
    Ok(active)
}

/// `[detectors.band]`: μ− < μ+ in each dimension.
fn band(d: &RawDetectors) -> Result<([f64; 3], [f64; 3]), ConfigError> {
    let finite = |key: &str, v: [f64; 3]| {
        each_dim(
            key,
            v,
            |x| x.is_finite() && x.abs() <= 1e3,
            "must be finite, |value| ≤ 1000",
        )
    };
    let mu_minus = finite("detectors.band.mu_minus", d.band.mu_minus)?;
    let mu_plus = finite("detectors.band.mu_plus", d.band.mu_plus)?;
    for i in 0..3 {
        if mu_minus[i] >= mu_plus[i] {
            return Err(out_of_range(
                format!("detectors.band.mu_minus[{i}] ({})", DIMS[i]),
                mu_minus[i],
                &format!("must be < detectors.band.mu_plus[{i}] ({})", mu_plus[i]),
            ));
        }
    }
    Ok((mu_minus, mu_plus))
}

/// What `[detectors.wheel]` gives besides the values it passes on as they are.
struct Wheel {
    chunk_ns: u64,
    z: f64,
    seq_noise_m: f64,
    seq_threshold: f64,
}

/// `[detectors.wheel]`: every key in its range, `seq_min_eps` above `seq_margin`.
fn validate_wheel(w: &RawWheelSpace) -> Result<Wheel, ConfigError> {
    let chunk_ns = (within("detectors.wheel.chunk_s", w.chunk_s, 0.05, 60.0)? * 1e9).round() as u64;
    if !(2..=1000).contains(&w.window_chunks) {
        return Err(out_of_range(
            "detectors.wheel.window_chunks",
            w.window_chunks,
            "between 2 and 1000",
        ));
    }
    if !(w.margin.is_finite() && w.margin > 0.0 && w.margin < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.margin",
            w.margin,
            "must be > 0 and < 1",
        ));
    }
    if !(w.min_travel_m.is_finite() && w.min_travel_m >= 0.0 && w.min_travel_m <= 100.0) {
        return Err(out_of_range(
            "detectors.wheel.min_travel_m",
            w.min_travel_m,
            "must be ≥ 0 and ≤ 100",
        ));
    }
    if !(w.seq_margin.is_finite() && w.seq_margin > 0.0 && w.seq_margin < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.seq_margin",
            w.seq_margin,
            "must be > 0 and < 1",
        ));
    }
    // Its square is the variance: 1e-300 squared is 0, and the test skips every chunk.
    let seq_noise_m = within("detectors.wheel.seq_noise_m", w.seq_noise_m, 1e-6, 10.0)?;
    if !(w.seq_min_eps.is_finite() && w.seq_min_eps > w.seq_margin && w.seq_min_eps < 1.0) {
        return Err(out_of_range(
            "detectors.wheel.seq_min_eps",
            w.seq_min_eps,
            &format!(
                "must be > detectors.wheel.seq_margin ({}) and < 1",
                w.seq_margin
            ),
        ));
    }
    let seq_threshold = within(
        "detectors.wheel.seq_threshold",
        w.seq_threshold,
        1e-6,
        1000.0,
    )?;
    Ok(Wheel {
        chunk_ns,
        z: within("detectors.wheel.z", w.z, 1e-6, 100.0)?,
        seq_noise_m,
        seq_threshold,
    })
}
