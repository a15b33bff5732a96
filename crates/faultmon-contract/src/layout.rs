//! Every field of every wire type, with its offset and size as the compiler lays it out: the
//! one source the C header (`include/faultmon.h`) and the Python peer's ctypes structures are
//! checked against, field by field (`tests/c_header.rs`, and the integration test
//! `python_interop::the_python_peer_s_structures_are_the_contract_s`).

use crate::*;

/// One field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// Its name, the same in Rust, C and Python.
    pub name: &'static str,
    /// Its offset in the struct (bytes).
    pub offset: usize,
    /// Its size (bytes).
    pub size: usize,
}

/// One wire type.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// The Rust struct's name (`faultmon_` + it in C).
    pub name: &'static str,
    /// Its size (bytes).
    pub size: usize,
    /// Its fields, in declaration order.
    pub fields: Vec<Field>,
}

fn field_size<T, F>(_: fn(&T) -> &F) -> usize {
    core::mem::size_of::<F>()
}

macro_rules! layout {
    ($t:ident { $($f:ident),* $(,)? }) => {
        Layout {
            name: stringify!($t),
            size: core::mem::size_of::<$t>(),
            fields: vec![$(Field {
                name: stringify!($f),
                offset: core::mem::offset_of!($t, $f),
                size: field_size(|s: &$t| &s.$f),
            }),*],
        }
    };
}

/// Every wire type of the contract. A test checks that each one's fields tile it exactly (no
/// field left out of this list, no hidden padding).
pub fn layouts() -> Vec<Layout> {
    vec![
        layout!(EncoderSample {
            stamp_ns,
            seq,
            wheel_count,
            _reserved,
            position_rad
        }),
        layout!(PoseSample {
            stamp_ns,
            seq,
            x_m,
            y_m,
            theta_rad,
            flags,
            _reserved
        }),
        layout!(ImuSample {
            stamp_ns,
            seq,
            angular_velocity_rad_s,
            linear_acceleration_m_s2,
            flags,
            _reserved
        }),
        layout!(SafetyState {
            stamp_ns,
            seq,
            input_stamp_ns,
            state,
            cause,
            min_probability
        }),
        layout!(ResetRequest { stamp_ns, seq }),
        layout!(Status {
            stamp_ns,
            seq,
            state,
            cause,
            n,
            mean,
            p_paper,
            p_window,
            cusum,
            wheel_scale_error,
            wheel_z,
            isolated_wheel,
            wheel_count,
            encoder_rate_hz,
            pose_rate_hz,
            last_reset_stamp_ns,
            counters,
            last_observation_ns,
            no_evidence_reason,
            _reserved
        }),
        layout!(Telemetry {
            stamp_ns,
            status_seq,
            latency_count,
            latency_p50_ns,
            latency_p99_ns,
            latency_max_ns,
            interval_latency_count,
            interval_latency_p50_ns,
            interval_latency_p99_ns,
            interval_latency_max_ns,
            input_age_p50_ns,
            input_age_p99_ns,
            input_age_max_ns,
            interval_input_age_p50_ns,
            interval_input_age_p99_ns,
            interval_input_age_max_ns,
            batched_inputs,
            wakeups_per_s,
            active_detectors,
            _reserved,
            mu_minus,
            mu_plus,
            p_thresh,
            window_p_thresh,
            cusum_threshold,
            wheel_margin,
            wheel_z,
            wheel_ci_low,
            wheel_ci_high,
            wheel_seq,
            wheel_seq_threshold,
            wheel_seq_margin
        }),
        layout!(RecorderStatus {
            stamp_ns,
            status_seq,
            enabled,
            pending,
            files_written,
            recordings_lost,
            write_failures,
            files_removed,
            bytes_on_disk,
            ring_overwrites
        }),
        layout!(HeadingStatus {
            stamp_ns,
            status_seq,
            configured,
            bias_frozen,
            gyro_bias_rad_s,
            gyro_scale,
            imu_rate_hz,
            pair_score,
            pair_residual,
            pair_z,
            attribution,
            ambiguous_reason,
            imu_accepted,
            imu_rejected,
            imu_lost,
            intervals_without_gyro
        }),
        layout!(GyroBiasStatus {
            stamp_ns,
            status_seq,
            configured,
            settled,
            bias_rad_s,
            bias_std_rad_s,
            settled_after_s
        }),
        layout!(RosStatus {
            stamp_ns,
            seq,
            flags,
            last_reset_outcome,
            stop_started_ns,
            last_stop_time_s,
            last_stop_distance_m,
            stops,
            stops_overdue,
            resets_requested,
            resets_confirmed,
            last_reset_at_ns,
            last_reset_caller,
            problem
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_is_tiled_by_its_listed_fields() {
        for l in layouts() {
            let mut end = 0;
            for f in &l.fields {
                assert_eq!(
                    f.offset, end,
                    "{}.{}: a gap before it (padding, or a field missing from layouts())",
                    l.name, f.name
                );
                end = f.offset + f.size;
            }
            assert_eq!(
                end, l.size,
                "{}: the listed fields end at {end}, the type at {}",
                l.name, l.size
            );
        }
    }
}
