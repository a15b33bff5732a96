//! The handful of ROS 2 messages faultmon reads from a bag, written from their definitions
//! (`common_interfaces`, `geometry2`, `rcl_interfaces`), field for field in declaration order:
//! CDR has no field names, so the order *is* the format.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 10⁹.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch; `None` before it (a stamp faultmon cannot use).
    pub fn ns(&self) -> Option<u64> {
        u64::try_from(self.sec)
            .ok()
            .map(|s| s * 1_000_000_000 + u64::from(self.nanosec))
    }

    /// The stamp of `ns` nanoseconds since the epoch.
    pub fn from_ns(ns: u64) -> Time {
        Time {
            sec: i32::try_from(ns / 1_000_000_000).unwrap_or(i32::MAX),
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Header {
    /// When the data was measured.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

/// `sensor_msgs/msg/JointState`: `position`, `velocity` and `effort` are each either empty or
/// as long as `name`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names; their order may change from message to message.
    pub name: Vec<String>,
    /// Joint positions (rad).
    pub position: Vec<f64>,
    /// Joint velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Efforts.
    pub effort: Vec<f64>,
}

/// `geometry_msgs/msg/Point` and `Vector3` (the same layout).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

impl Quaternion {
    /// The rotation about z (rad) of this rotation, projected on the plane.
    pub fn yaw(&self) -> f64 {
        let Quaternion { x, y, z, w } = *self;
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    }

    /// The rotation by `yaw` about z.
    pub fn from_yaw(yaw: f64) -> Quaternion {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: (0.5 * yaw).sin(),
            w: (0.5 * yaw).cos(),
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A 6×6 covariance, row-major (`float64[36]`: CDR writes a fixed array without a length).
pub type Covariance = [[f64; 6]; 6];

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct PoseWithCovariance {
    /// Pose.
    pub pose: Pose,
    /// Covariance.
    pub covariance: Covariance,
}

/// `geometry_msgs/msg/PoseWithCovarianceStamped` (what amcl publishes on `/amcl_pose`).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct PoseWithCovarianceStamped {
    /// Header.
    pub header: Header,
    /// Pose.
    pub pose: PoseWithCovariance,
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct PoseStamped {
    /// Header.
    pub header: Header,
    /// Pose.
    pub pose: Pose,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Twist {
    /// Linear velocity.
    pub linear: Vector3,
    /// Angular velocity.
    pub angular: Vector3,
}

/// `geometry_msgs/msg/TwistWithCovariance`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct TwistWithCovariance {
    /// Twist.
    pub twist: Twist,
    /// Covariance.
    pub covariance: Covariance,
}

/// `nav_msgs/msg/Odometry`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Odometry {
    /// Header (its frame is the pose's frame).
    pub header: Header,
    /// The twist's frame.
    pub child_frame_id: String,
    /// Pose.
    pub pose: PoseWithCovariance,
    /// Twist, in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Transform {
    /// Translation.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: the pose of `child_frame_id` in `header.frame_id`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct TransformStamped {
    /// Header (the parent frame).
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// Transform.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

/// A 3×3 covariance, row-major (`float64[9]`).
pub type Covariance3 = [[f64; 3]; 3];

/// `sensor_msgs/msg/Imu`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Imu {
    /// Header (the IMU's frame).
    pub header: Header,
    /// Orientation (not used).
    pub orientation: Quaternion,
    /// Its covariance.
    pub orientation_covariance: Covariance3,
    /// Angular velocity (rad/s).
    pub angular_velocity: Vector3,
    /// Its covariance.
    pub angular_velocity_covariance: Covariance3,
    /// Linear acceleration (m/s²).
    pub linear_acceleration: Vector3,
    /// Its covariance.
    pub linear_acceleration_covariance: Covariance3,
}

/// `std_msgs/msg/Bool`: the twist_mux lock.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct Bool {
    /// True: locked.
    pub data: bool,
}

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct KeyValue {
    /// What the value is.
    pub key: String,
    /// The value.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct DiagnosticStatus {
    /// [`diagnostic_level`]: OK 0, WARN 1, ERROR 2, STALE 3.
    pub level: u8,
    /// The component ("faultmon: motion consistency").
    pub name: String,
    /// One line for a human.
    pub message: String,
    /// The hardware it is about.
    pub hardware_id: String,
    /// Details.
    pub values: Vec<KeyValue>,
}

/// `DiagnosticStatus::level` values.
pub mod diagnostic_level {
    /// OK.
    pub const OK: u8 = 0;
    /// Warning.
    pub const WARN: u8 = 1;
    /// Error.
    pub const ERROR: u8 = 2;
    /// Stale: no news.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray`, published on `/diagnostics`.
#[derive(Clone, Debug, Default, PartialEq, Deserialize, Serialize)]
pub struct DiagnosticArray {
    /// Header (stamp: when the statuses were made).
    pub header: Header,
    /// The statuses.
    pub status: Vec<DiagnosticStatus>,
}

/// The ROS type names, as a bag's schemas spell them.
pub mod names {
    /// `sensor_msgs/msg/JointState`.
    pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
    /// `geometry_msgs/msg/PoseWithCovarianceStamped`.
    pub const POSE_COV: &str = "geometry_msgs/msg/PoseWithCovarianceStamped";
    /// `geometry_msgs/msg/PoseStamped`.
    pub const POSE_STAMPED: &str = "geometry_msgs/msg/PoseStamped";
    /// `nav_msgs/msg/Odometry`.
    pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";
    /// `tf2_msgs/msg/TFMessage`.
    pub const TF: &str = "tf2_msgs/msg/TFMessage";
    /// `sensor_msgs/msg/Imu`.
    pub const IMU: &str = "sensor_msgs/msg/Imu";
}

/// Decodes a CDR payload as ROS 2 writes it: a 4-byte encapsulation header (its second byte 1
/// for little-endian, 0 for big-endian), then the message.
pub fn decode<T: serde::de::DeserializeOwned>(data: &[u8]) -> Result<T, String> {
    if data.len() < 4 {
        return Err(format!("{} bytes, shorter than the CDR header", data.len()));
    }
    let body = &data[4..];
    match data[1] {
        1 => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)
            .map(|(m, _)| m)
            .map_err(|e| e.to_string()),
        0 => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body)
            .map(|(m, _)| m)
            .map_err(|e| e.to_string()),
        k => Err(format!(
            "encapsulation {:#04x}{k:02x} is not plain CDR",
            data[0]
        )),
    }
}

/// Encodes a message as ROS 2 does (little-endian CDR with its header), for tests and tools that
/// write bags.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, String> {
    let mut out = vec![0u8, 1, 0, 0];
    out.extend(cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg).map_err(|e| e.to_string())?);
    Ok(out)
}
