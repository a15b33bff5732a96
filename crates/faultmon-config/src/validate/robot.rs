//! The robot section and the alignment limits.

use super::*;

pub(crate) fn validate_robot(
    r: &RawRobot,
) -> Result<(Geometry, Vec<WheelSpec>, Lateral), ConfigError> {
    const MAX_LEN: f64 = 10.0;
    let g = r.geometry.as_str();
    let geometry = match g {
        "omni4" => Geometry::Omni4,
        "mecanum4" => Geometry::Mecanum4,
        "differential" => Geometry::Differential,
        "custom" => Geometry::Custom,
        other => {
            return Err(ConfigError::Invalid {
                key: "robot.geometry".into(),
                message: format!("unknown geometry \"{other}\"; one of \"omni4\", \"mecanum4\", \"differential\", \"custom\""),
            })
        }
    };
    if geometry == Geometry::Custom {
        no_key("robot.wheel_radius_m", &r.wheel_radius_m, g)?;
        no_key("robot.half_length_m", &r.half_length_m, g)?;
        no_key("robot.half_width_m", &r.half_width_m, g)?;
        let list = r.wheels.as_ref().ok_or_else(|| ConfigError::Invalid {
            key: "robot.wheels".into(),
            message: "required with geometry = \"custom\": one [[robot.wheels]] table per wheel"
                .into(),
        })?;
        if list.is_empty() || list.len() > faultmon_core::kinematics::MAX_WHEELS {
            return Err(out_of_range(
                "robot.wheels",
                list.len(),
                "between 1 and 8 wheels",
            ));
        }
        let mut wheels = Vec::with_capacity(list.len());
        for (i, w) in list.iter().enumerate() {
            let key = |f: &str| format!("robot.wheels[{i}].{f}");
            for (f, v) in [("x_m", w.x_m), ("y_m", w.y_m)] {
                if !(v.is_finite() && v.abs() <= MAX_LEN) {
                    return Err(out_of_range(key(f), v, "must be finite, |value| ≤ 10 m"));
                }
            }
            for (f, v) in [("heading_deg", w.heading_deg), ("roller_deg", w.roller_deg)] {
                if !(v.is_finite() && v.abs() <= 360.0) {
                    return Err(out_of_range(key(f), v, "must be finite, |value| ≤ 360°"));
                }
            }
            if w.roller_deg.to_radians().sin().abs() < 0.1 {
                return Err(out_of_range(
                    key("roller_deg"),
                    w.roller_deg,
                    "must not be parallel to the drive direction: |sin(roller_deg)| ≥ 0.1 (90 for omni and plain wheels, ±45 for mecanum)",
                ));
            }
            positive(&key("radius_m"), w.radius_m, 2.0)?;
            if w.name.trim().is_empty() {
                return Err(ConfigError::Invalid {
                    key: key("name"),
                    message: "must not be empty".into(),
                });
            }
            wheels.push(WheelSpec {
                name: w.name.clone(),
                x_m: w.x_m,
                y_m: w.y_m,
                heading_rad: w.heading_deg.to_radians(),
                roller_rad: w.roller_deg.to_radians(),
                radius_m: w.radius_m,
            });
        }
        let lateral = if r.lateral_constrained.unwrap_or(false) {
            Lateral::Constrained
        } else {
            Lateral::Free
        };
        return Ok((geometry, wheels, lateral));
    }
    no_key("robot.wheels", &r.wheels, g)?;
    no_key("robot.lateral_constrained", &r.lateral_constrained, g)?;
    let radius = need("robot.wheel_radius_m", r.wheel_radius_m, g, 2.0)?;
    let w = need("robot.half_width_m", r.half_width_m, g, MAX_LEN)?;
    Ok(match geometry {
        Geometry::Omni4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::omni4(radius, l, w), Lateral::Free)
        }
        Geometry::Mecanum4 => {
            let l = need("robot.half_length_m", r.half_length_m, g, MAX_LEN)?;
            (geometry, presets::mecanum4(radius, l, w), Lateral::Free)
        }
        _ => {
            no_key("robot.half_length_m", &r.half_length_m, g)?;
            (
                geometry,
                presets::differential(radius, w),
                Lateral::Constrained,
            )
        }
    })
}

pub(crate) fn validate_alignment(a: &RawAlignment) -> Result<AlignmentParams, ConfigError> {
    let max_pose_interval_ns = ms_to_ns(
        "alignment.max_pose_interval_ms",
        a.max_pose_interval_ms,
        10_000.0,
    )?;
    let max_encoder_gap_ns = ms_to_ns(
        "alignment.max_encoder_gap_ms",
        a.max_encoder_gap_ms,
        10_000.0,
    )?;
    let repeat_hold_ns = ms_to_ns("alignment.repeat_hold_ms", a.repeat_hold_ms, 10_000.0)?;
    if repeat_hold_ns > max_pose_interval_ns {
        return Err(out_of_range(
            "alignment.repeat_hold_ms",
            a.repeat_hold_ms,
            &format!(
                "must be ≤ alignment.max_pose_interval_ms ({})",
                a.max_pose_interval_ms
            ),
        ));
    }
    let max_wheel_rate_rad_s = positive(
        "alignment.max_wheel_rate_rad_s",
        a.max_wheel_rate_rad_s,
        1e4,
    )?;
    if !(16..=1_000_000).contains(&a.encoder_history) {
        return Err(out_of_range(
            "alignment.encoder_history",
            a.encoder_history,
            "between 16 and 1000000 samples",
        ));
    }
    if !(1..=4096).contains(&a.pose_queue) {
        return Err(out_of_range(
            "alignment.pose_queue",
            a.pose_queue,
            "between 1 and 4096 poses",
        ));
    }
    Ok(AlignmentParams {
        max_pose_interval_ns,
        max_encoder_gap_ns,
        repeat_hold_ns,
        max_wheel_rate_rad_s,
        encoder_history: a.encoder_history,
        pose_queue: a.pose_queue,
    })
}
