//! The daemon's ports on the domain: what it opens (and the least it needs of a service someone
//! else created), and the cleanup of what crashed peers left behind.

use faultmon_client::ports::{
    input_limits, IpcError, PubSubLimits, Publishers, Receiver, Sender, RESET_LIMITS,
    ROS_STATUS_LIMITS, SAFETY_LIMITS,
};
use faultmon_config::Config;
use faultmon_contract::{
    EncoderSample, GyroBiasStatus, HeadingStatus, ImuSample, PoseSample, RecorderStatus,
    ResetRequest, RosStatus, SafetyState, Status, Telemetry,
};
use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

/// The minimum faultmon needs of a safety or status service someone else created.
const SINGLE_NEED: PubSubLimits = PubSubLimits {
    publishers: 1,
    subscribers: 1,
    history: 1,
    buffer: 1,
};

/// The daemon's ports on the domain.
pub(super) struct Ports {
    pub(super) safety: Sender<SafetyState>,
    pub(super) status: Sender<Status>,
    pub(super) telemetry: Sender<Telemetry>,
    pub(super) recorder: Sender<RecorderStatus>,
    pub(super) heading: Sender<HeadingStatus>,
    pub(super) gyro_bias: Sender<GyroBiasStatus>,
    pub(super) encoders: Receiver<EncoderSample>,
    pub(super) pose: Receiver<PoseSample>,
    /// Only with `[imu]`.
    pub(super) imu: Option<Receiver<ImuSample>>,
    pub(super) reset: Receiver<ResetRequest>,
    /// `faultmon-ros`'s status, for the black box only (`None`: the service could not be
    /// opened, said at start; nothing on the safety path depends on it).
    pub(super) ros_status: Option<Receiver<RosStatus>>,
}

impl Ports {
    /// Empties the input listeners: a listener that woke the WaitSet and is not drained wakes it
    /// again at once.
    pub(super) fn drain_events(&self) {
        self.encoders.drain_events();
        self.pose.drain_events();
        if let Some(imu) = &self.imu {
            imu.drain_events();
        }
        self.reset.drain_events();
        if let Some(r) = &self.ros_status {
            r.drain_events();
        }
    }
}

pub(super) fn open_ports(node: &Node<ipc::Service>, cfg: &Config) -> Result<Ports, IpcError> {
    let d = &cfg.daemon;
    // The safety service first: a second daemon fails here, before touching anything else.
    let safety = Sender::open(
        node,
        &d.domain.safety_service,
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let status = Sender::open(
        node,
        &d.domain.status_service,
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let telemetry = Sender::open(
        node,
        &d.domain.telemetry_service,
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let recorder = Sender::open(
        node,
        &d.domain.recorder_service,
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let heading = Sender::open(
        node,
        &d.domain.heading_service,
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let gyro_bias = Sender::open(
        node,
        &d.domain.gyro_bias_service(),
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let imu = match &cfg.imu {
        Some(i) => Some(Receiver::open(
            node,
            &i.service,
            None,
            input_limits(d.input_buffer),
        )?),
        None => None,
    };
    let encoders = Receiver::open(
        node,
        &d.domain.encoder_service,
        None,
        input_limits(d.input_buffer),
    )?;
    let pose = Receiver::open(
        node,
        &d.domain.pose_service,
        None,
        input_limits(d.input_buffer),
    )?;
    let reset = Receiver::open(node, &d.domain.reset_service, None, RESET_LIMITS)?;
    // Another process's service: if it cannot be opened (someone created it with other limits
    // or another type), the daemon runs without it and says so.
    let ros_service = d.domain.ros_status_service();
    let ros_status = match Receiver::open(node, &ros_service, None, ROS_STATUS_LIMITS) {
        Ok(r) => Some(r),
        Err(e) => {
            tracing::warn!(service = %ros_service, "the ROS 2 adapter's status cannot be recorded in the black box: {e}");
            None
        }
    };
    Ok(Ports {
        safety,
        status,
        telemetry,
        recorder,
        heading,
        gyro_bias,
        encoders,
        pose,
        imu,
        reset,
        ros_status,
    })
}

/// Removes what crashed peers left behind (their ports still count against the services'
/// limits until then); returns how many dead nodes were found.
pub(super) fn cleanup_dead_nodes(cfg: &iceoryx2::config::Config) -> usize {
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(cfg, |state| {
        if let NodeState::Dead(view) = state {
            dead += 1;
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().to_string())
                .unwrap_or_default();
            match view.try_remove_stale_resources() {
                Ok(_) => {
                    tracing::warn!(node = %name, "removed the resources of a dead iceoryx2 node")
                }
                Err(e) => {
                    tracing::warn!(node = %name, error = ?e, "could not remove the resources of a dead node")
                }
            }
        }
        CallbackProgression::Continue
    });
    dead
}
