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
        self.drain(Woke::ALL);
    }

    /// Empties the listeners that woke the WaitSet, and only those: an idle wake-up (the
    /// heartbeat's interval alone) then makes no system call for them.
    pub(super) fn drain(&self, woke: Woke) {
        if woke.encoders {
            self.encoders.drain_events();
        }
        if woke.pose {
            self.pose.drain_events();
        }
        if let (true, Some(imu)) = (woke.imu, &self.imu) {
            imu.drain_events();
        }
        if woke.reset {
            self.reset.drain_events();
        }
        // Not attached to the WaitSet (recorded, never waited for): emptied with the others, or
        // at the status interval.
        if let (true, Some(r)) = (woke.ros_status, &self.ros_status) {
            r.drain_events();
        }
    }
}

/// Which listeners have a notification waiting, and whether the wake-up interval passed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Woke {
    /// The heartbeat's interval: every input is read then, so that a
    /// publisher that never notifies is still heard.
    pub(super) tick: bool,
    pub(super) encoders: bool,
    pub(super) pose: bool,
    pub(super) imu: bool,
    pub(super) reset: bool,
    pub(super) ros_status: bool,
}

impl Woke {
    /// Every listener.
    pub(super) const ALL: Woke = Woke {
        tick: true,
        encoders: true,
        pose: true,
        imu: true,
        reset: true,
        ros_status: true,
    };

    /// The inputs to read after this wake-up: those whose listener woke it, or all at the
    /// interval.
    pub(super) fn inputs_to_read(self) -> Woke {
        if self.tick {
            Woke::ALL
        } else {
            self
        }
    }
}

/// The WaitSet's attachments of the input listeners, to tell which one woke it.
pub(super) struct Wakers {
    pub(super) encoders: WaitSetAttachmentId<ipc::Service>,
    pub(super) pose: WaitSetAttachmentId<ipc::Service>,
    pub(super) imu: Option<WaitSetAttachmentId<ipc::Service>>,
    pub(super) reset: WaitSetAttachmentId<ipc::Service>,
    pub(super) tick: WaitSetAttachmentId<ipc::Service>,
}

impl Wakers {
    /// Notes in `woke` the listener `id` names (an interval names none).
    pub(super) fn note(&self, id: &WaitSetAttachmentId<ipc::Service>, woke: &mut Woke) {
        woke.encoders |= *id == self.encoders;
        woke.pose |= *id == self.pose;
        woke.imu |= self.imu.as_ref().is_some_and(|i| id == i);
        woke.reset |= *id == self.reset;
        woke.tick |= *id == self.tick;
    }
}

pub(super) fn open_ports(node: &Node<ipc::Service>, cfg: &Config) -> Result<Ports, IpcError> {
    let d = &cfg.daemon;
    // The safety service first: a second daemon fails here, before touching anything else.
    let safety = Sender::open(
        node,
        &d.domain.safety_service(),
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let status = Sender::open(
        node,
        &d.domain.status_service(),
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let telemetry = Sender::open(
        node,
        &d.domain.telemetry_service(),
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let recorder = Sender::open(
        node,
        &d.domain.recorder_service(),
        Some(SINGLE_NEED),
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let heading = Sender::open(
        node,
        &d.domain.heading_service(),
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
    let reset = Receiver::open(node, &d.domain.reset_service(), None, RESET_LIMITS)?;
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
