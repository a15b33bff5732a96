//! The daemon's diagnostics services as a reader wants them: the newest sample only, never a
//! queue to drain (status, telemetry, recorder, heading, gyro bias, the ROS 2 adapter's status).

use crate::domain::Domain;
use crate::ports::{self, IpcError, Receiver, SAFETY_LIMITS};
use faultmon_contract::{
    GyroBiasStatus, HeadingStatus, RecorderStatus, RosStatus, Status, Telemetry,
};
use iceoryx2::prelude::*;
use std::fmt::Debug;

/// A subscriber to one of the daemon's diagnostics services, keeping only the newest sample:
/// [`StatusClient`] and [`TelemetryClient`].
pub struct Latest<T: Debug + ZeroCopySend + Copy + 'static> {
    receiver: Receiver<T>,
    _node: Node<ipc::Service>,
}

/// A subscriber to the status (diagnostics) service.
pub type StatusClient = Latest<Status>;
/// A subscriber to the telemetry service (thresholds, wheel intervals, the daemon's latency).
pub type TelemetryClient = Latest<Telemetry>;
/// A subscriber to the flight recorder's counters.
pub type RecorderClient = Latest<RecorderStatus>;
/// A subscriber to the heading test's diagnostics (the gyro bias, the pairs, the attribution).
pub type HeadingClient = Latest<HeadingStatus>;

impl Latest<HeadingStatus> {
    /// Opens the heading service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<HeadingClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.heading_service())
    }
}

/// A subscriber to the gyro bias and its uncertainty (beside the heading service).
pub type GyroBiasClient = Latest<GyroBiasStatus>;

impl Latest<GyroBiasStatus> {
    /// Opens the gyro-bias service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<GyroBiasClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.gyro_bias_service())
    }
}

/// A subscriber to `faultmon-ros`'s status (the stop path, stops, resets over ROS 2).
pub type RosStatusClient = Latest<RosStatus>;

impl Latest<RosStatus> {
    /// Opens the ROS 2 adapter's status service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<RosStatusClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service_with(&d, &d.ros_status_service(), ports::ROS_STATUS_LIMITS)
    }
}

impl Latest<RecorderStatus> {
    /// Opens the recorder service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<RecorderClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.recorder_service())
    }
}

impl Latest<Status> {
    /// Opens the status service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<StatusClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.status_service())
    }
}

impl Latest<Telemetry> {
    /// Opens the telemetry service of the config's domain.
    pub fn open(domain: impl Into<Domain>) -> Result<TelemetryClient, IpcError> {
        let d: Domain = domain.into();
        Latest::open_service(&d, &d.telemetry_service())
    }
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Latest<T> {
    fn open_service(d: &Domain, service: &str) -> Result<Latest<T>, IpcError> {
        Latest::open_service_with(d, service, SAFETY_LIMITS)
    }

    fn open_service_with(
        d: &Domain,
        service: &str,
        create: ports::PubSubLimits,
    ) -> Result<Latest<T>, IpcError> {
        let node = ports::node(&d.iceoryx2()?, &format!("{}-status", d.node_name))?;
        let receiver = Receiver::open(&node, service, None, create)?;
        Ok(Latest {
            receiver,
            _node: node,
        })
    }

    /// The newest pending sample, if any.
    pub fn latest(&mut self) -> Result<Option<T>, IpcError> {
        self.receiver.drain_events();
        let mut last = None;
        while let Some(s) = self.receiver.receive()? {
            last = Some(s);
        }
        Ok(last)
    }
}
