//! The IMU section and its heading test.

use super::*;

/// `[detectors.attribution]`, checked with or without an IMU (a bad value is refused, not left
/// to wait for the day an IMU is added).
pub(crate) fn validate_attribution(a: &RawAttribution) -> Result<RawAttribution, ConfigError> {
    Ok(RawAttribution {
        z: positive("detectors.attribution.z", a.z, 100.0)?,
        margin: positive("detectors.attribution.margin", a.margin, 100.0)?,
        persist: if (1..=1000).contains(&a.persist) {
            a.persist
        } else {
            return Err(out_of_range(
                "detectors.attribution.persist",
                a.persist,
                "between 1 and 1000 fault verdicts",
            ));
        },
        jump_z: positive("detectors.attribution.jump_z", a.jump_z, 1000.0)?,
        consistency_noise_m: consistency_noise(a.consistency_noise_m)?,
    })
}

/// `[imu]`: `None` when absent or its service is empty; `a` is the checked attribution.
pub(crate) fn validate_imu(
    i: &Option<RawImu>,
    a: &RawAttribution,
    active: u8,
    max_pose_interval_ms: f64,
    cusum_reference_ns: u64,
) -> Result<Option<ImuConfig>, ConfigError> {
    let Some(i) = i.as_ref().filter(|i| !i.service.is_empty()) else {
        if active & DetectorKind::Heading.bit() != 0 {
            return Err(ConfigError::Invalid {
                key: "detectors.active".into(),
                message: "\"heading\" needs an IMU: add an [imu] section with its service".into(),
            });
        }
        return Ok(None);
    };
    let service = service_name("imu.service", &i.service)?;
    let deadline_ns = interval_ms("imu.deadline_ms", i.deadline_ms, 60_000.0)?;
    let max_gap_ns = ms_to_ns("imu.max_gap_ms", i.max_gap_ms, 10_000.0)?;
    let max_wait_ns = ms_to_ns(
        "imu.max_wait_ms",
        i.max_wait_ms,
        max_pose_interval_ms.max(1.0),
    )
    .map_err(|_| {
        out_of_range(
            "imu.max_wait_ms",
            i.max_wait_ms,
            &format!("must be > 0 and ≤ alignment.max_pose_interval_ms ({max_pose_interval_ms})"),
        )
    })?;
    if !(16..=1_000_000).contains(&i.history) {
        return Err(out_of_range(
            "imu.history",
            i.history,
            "between 16 and 1000000 samples",
        ));
    }
    let gyro = validate_gyro(i)?;
    let Pairs {
        mu_minus,
        mu_plus,
        threshold,
    } = validate_pairs(&i.heading)?;
    let secs = |key: &str, v: f64| positive(key, v, 86_400.0).map(|s| (s * 1e9).round() as u64);
    Ok(Some(ImuConfig {
        service,
        deadline_ns,
        heading: HeadingParams {
            history: i.history,
            max_gap_ns,
            max_rate_rad_s: positive("imu.max_rate_rad_s", i.max_rate_rad_s, 1000.0)?,
            max_wait_ns,
            gyro_scale: gyro.scale,
            initial_bias_rad_s: i.gyro_bias_rad_s,
            initial_bias_std_rad_s: i.gyro_bias_std_rad_s,
            bias_limit_rad_s: gyro.bias_limit,
            noise_density: positive("imu.gyro_noise_density", i.gyro_noise_density, 1.0)?,
            bias_tau_still_ns: secs("imu.bias_tau_still_s", i.bias_tau_still_s)?,
            bias_tau_moving_ns: secs("imu.bias_tau_moving_s", i.bias_tau_moving_s)?,
            still_travel_m: positive("imu.still_travel_m", i.still_travel_m, 1.0)?,
            mu_minus,
            mu_plus,
            cusum_threshold: threshold,
            cusum_reference_ns,
            window_ns: (positive("imu.heading.window_s", i.heading.window_s, 600.0)? * 1e9).round()
                as u64,
            window_sum_std: each_pair(
                "imu.heading.sum_std",
                i.heading.sum_std,
                |x| x.is_finite() && x > 0.0 && x <= 100.0,
                "must be > 0 and ≤ 100",
            )?,
            attribution_z: a.z,
            attribution_margin: a.margin,
            attribution_persist: a.persist,
            jump_z: a.jump_z,
            consistency_noise_m: a.consistency_noise_m,
            wheel_yaw_ratio: within("imu.wheel_yaw_ratio", i.wheel_yaw_ratio, 0.5, 2.0)?,
            wheel_heading_noise_rad: wheel_heading_noise(i.wheel_heading_noise_rad)?,
            wheel_heading_margin: within(
                "imu.wheel_heading_margin",
                i.wheel_heading_margin,
                0.0,
                0.5,
            )?,
        },
    }))
}

fn each_pair(
    key: &str,
    vals: [f64; 3],
    check: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<[f64; 3], ConfigError> {
    for (k, &v) in vals.iter().enumerate() {
        if !check(v) {
            return Err(out_of_range(
                format!("{key}[{k}] ({})", faultmon_contract::pair::NAMES[k]),
                v,
                allowed,
            ));
        }
    }
    Ok(vals)
}

/// The gyro's calibration, checked against each other: the bias within its limit.
struct Gyro {
    bias_limit: f64,
    scale: f64,
}

fn validate_gyro(i: &RawImu) -> Result<Gyro, ConfigError> {
    let bias_limit = positive("imu.bias_limit_rad_s", i.bias_limit_rad_s, 1.0)?;
    if !(i.gyro_bias_rad_s.abs() <= bias_limit) {
        return Err(out_of_range(
            "imu.gyro_bias_rad_s",
            i.gyro_bias_rad_s,
            &format!("|value| must be ≤ imu.bias_limit_rad_s ({bias_limit})"),
        ));
    }
    if !(i.gyro_bias_std_rad_s >= 0.0 && i.gyro_bias_std_rad_s <= bias_limit) {
        return Err(out_of_range(
            "imu.gyro_bias_std_rad_s",
            i.gyro_bias_std_rad_s,
            &format!("must be ≥ 0 and ≤ imu.bias_limit_rad_s ({bias_limit})"),
        ));
    }
    let gyro_scale = positive("imu.gyro_scale", i.gyro_scale, 10.0)?;
    if gyro_scale < 0.1 {
        return Err(out_of_range(
            "imu.gyro_scale",
            gyro_scale,
            "must be ≥ 0.1 and ≤ 10",
        ));
    }
    Ok(Gyro {
        bias_limit,
        scale: gyro_scale,
    })
}

/// The three pairs' acceptable intervals and thresholds, checked.
struct Pairs {
    mu_minus: [f64; 3],
    mu_plus: [f64; 3],
    threshold: [f64; 3],
}

/// `[imu.heading]`'s acceptable interval [μ−, μ+] and threshold of each pair, μ− < μ+.
fn validate_pairs(h: &RawHeading) -> Result<Pairs, ConfigError> {
    let finite = |key: &str, v: [f64; 3]| {
        each_pair(
            key,
            v,
            |x| x.is_finite() && x.abs() <= 10.0,
            "must be finite, |value| ≤ 10",
        )
    };
    let mu_minus = finite("imu.heading.mu_minus", h.mu_minus)?;
    let mu_plus = finite("imu.heading.mu_plus", h.mu_plus)?;
    for k in 0..3 {
        if mu_minus[k] >= mu_plus[k] {
            return Err(out_of_range(
                format!(
                    "imu.heading.mu_minus[{k}] ({})",
                    faultmon_contract::pair::NAMES[k]
                ),
                mu_minus[k],
                &format!("must be < imu.heading.mu_plus[{k}] ({})", mu_plus[k]),
            ));
        }
    }
    let threshold = each_pair(
        "imu.heading.threshold",
        h.threshold,
        |x| x.is_finite() && x > 0.0 && x <= 100.0,
        "must be > 0 and ≤ 100",
    )?;
    Ok(Pairs {
        mu_minus,
        mu_plus,
        threshold,
    })
}

/// `detectors.attribution.consistency_noise_m`: 0 leaves the encoders' consistency unread.
fn consistency_noise(v: f64) -> Result<f64, ConfigError> {
    if v == 0.0 || (v.is_finite() && (1e-6..=10.0).contains(&v)) {
        return Ok(v);
    }
    Err(out_of_range(
        "detectors.attribution.consistency_noise_m",
        v,
        "0 (off) or between 1e-6 and 10 m",
    ))
}

/// `imu.wheel_heading_noise_rad`: 0 turns the wheel test's heading channel off.
fn wheel_heading_noise(v: f64) -> Result<f64, ConfigError> {
    if v == 0.0 {
        return Ok(0.0);
    }
    within("imu.wheel_heading_noise_rad", v, 1e-6, 10.0).map_err(|_| {
        out_of_range(
            "imu.wheel_heading_noise_rad",
            v,
            "0 (off) or between 1e-6 and 10",
        )
    })
}
