//! SIGHUP: which keys take effect live and which need a restart.

use super::{safety_limits, Engine};
use faultmon_config::Config;

/// Why a reloaded config was not applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReloadError {
    /// A key that takes effect only at start changed.
    #[error("{key} changed; it needs a restart (the old config stays in force)")]
    NeedsRestart {
        /// The first such key, as the config file names it.
        key: &'static str,
    },
}

/// The first key that differs between `old` and `new` and takes effect only at start (`None`:
/// every change is live). Every field of every section is named here — no `..` — so that a new
/// key cannot be added without deciding whether it is live.
fn restart_key(old: &Config, new: &Config) -> Option<&'static str> {
    let Config {
        geometry,
        wheels,
        kinematics,
        alignment,
        detectors,
        daemon,
        realtime,
        // Read by the lab tools only: the daemon never reads a recording.
        ros: _,
        recorder,
        imu,
        raw: _,
    } = new;
    let faultmon_core::params::AlignmentParams {
        max_pose_interval_ns: _,
        max_encoder_gap_ns: _,
        repeat_hold_ns: _,
        max_wheel_rate_rad_s: _,
        encoder_history,
        pose_queue,
    } = alignment;
    let faultmon_core::params::DetectorParams {
        active: _,
        mu_minus: _,
        mu_plus: _,
        sigma2: _,
        p_thresh: _,
        window_ns: _,
        window_sum_std: _,
        window_p_thresh: _,
        cusum_threshold: _,
        cusum_reference_ns: _,
        wheel_chunk_ns: _,
        wheel_window_chunks,
        wheel_margin: _,
        wheel_z: _,
        wheel_min_travel_m: _,
        wheel_seq_margin: _,
        wheel_seq_noise_m: _,
        wheel_seq_min_eps: _,
        wheel_seq_threshold: _,
        warn_fraction: _,
    } = detectors;
    let faultmon_config::DaemonConfig {
        domain:
            faultmon_client::Domain {
                iceoryx2_config,
                root_path: iceoryx2_root_path,
                prefix: iceoryx2_prefix,
                node_name,
                encoder_service,
                pose_service,
                safety_service,
                reset_service,
                status_service,
                telemetry_service,
                recorder_service,
                imu_service,
                heading_service,
            },
        encoder_deadline_ns: _,
        pose_deadline_ns: _,
        observation_deadline_ns: _,
        evidence_floor: _,
        state_file,
        restart_interlock,
        heartbeat_ns,
        poll_ns,
        busy_poll,
        status_ns: _,
        stale_latches: _,
        max_future_ns: _,
        reset_max_age_ns: _,
        reset_ack_ns: _,
        input_buffer,
    } = daemon;
    let (o, od) = (old, &old.daemon);
    [
        ("robot.geometry", o.geometry != *geometry),
        ("robot", o.wheels != *wheels),
        (
            "robot.lateral_constrained",
            o.kinematics.lateral_constrained() != kinematics.lateral_constrained(),
        ),
        (
            "alignment.encoder_history",
            o.alignment.encoder_history != *encoder_history,
        ),
        (
            "alignment.pose_queue",
            o.alignment.pose_queue != *pose_queue,
        ),
        (
            "detectors.wheel.window_chunks",
            o.detectors.wheel_window_chunks != *wheel_window_chunks,
        ),
        ("realtime", o.realtime != *realtime),
        (
            "daemon.iceoryx2_config",
            od.domain.iceoryx2_config != *iceoryx2_config,
        ),
        (
            "daemon.iceoryx2_root_path",
            od.domain.root_path != *iceoryx2_root_path,
        ),
        (
            "daemon.iceoryx2_prefix",
            od.domain.prefix != *iceoryx2_prefix,
        ),
        ("daemon.node_name", od.domain.node_name != *node_name),
        (
            "daemon.encoder_service",
            od.domain.encoder_service != *encoder_service,
        ),
        (
            "daemon.pose_service",
            od.domain.pose_service != *pose_service,
        ),
        (
            "daemon.safety_service",
            od.domain.safety_service != *safety_service,
        ),
        (
            "daemon.reset_service",
            od.domain.reset_service != *reset_service,
        ),
        (
            "daemon.status_service",
            od.domain.status_service != *status_service,
        ),
        (
            "daemon.telemetry_service",
            od.domain.telemetry_service != *telemetry_service,
        ),
        (
            "daemon.recorder_service",
            od.domain.recorder_service != *recorder_service,
        ),
        ("recorder", o.recorder != *recorder),
        // With or without an IMU, its service and its history size are fixed at start; its
        // deadline and every parameter of the heading test are live.
        ("imu", o.imu.is_some() != imu.is_some()),
        ("imu.service", od.domain.imu_service != *imu_service),
        (
            "imu.history",
            o.imu.as_ref().map(|i| i.heading.history) != imu.as_ref().map(|i| i.heading.history),
        ),
        (
            "daemon.heading_service",
            od.domain.heading_service != *heading_service,
        ),
        ("daemon.state_file", od.state_file != *state_file),
        (
            "daemon.restart_interlock",
            od.restart_interlock != *restart_interlock,
        ),
        ("daemon.heartbeat_ms", od.heartbeat_ns != *heartbeat_ns),
        ("daemon.poll_ms", od.poll_ns != *poll_ns),
        ("daemon.busy_poll", od.busy_poll != *busy_poll),
        ("daemon.input_buffer", od.input_buffer != *input_buffer),
    ]
    .into_iter()
    .find_map(|(key, differs)| differs.then_some(key))
}

impl Engine {
    /// Applies a reloaded config when only keys that take effect live differ; otherwise names
    /// the first key that needs a restart and keeps the old config.
    pub fn reload(&mut self, new: Config) -> Result<(), ReloadError> {
        if let Some(key) = restart_key(&self.cfg, &new) {
            self.wire.reloads_refused += 1;
            return Err(ReloadError::NeedsRestart { key });
        }
        self.monitor.apply(&new);
        self.safety.set_limits(safety_limits(&new));
        self.cfg = new;
        self.wire.reloads += 1;
        Ok(())
    }
}
