//! rosbag2 recordings (MCAP) as input: the robot's own bags of normal driving, read into the same
//! [`Recording`] the CSV readers give, so that `replay`, `tune`, `calibrate` and `experiment` work
//! on them unchanged.
//!
//! The container is read with the `mcap` crate, the payloads with `cdr-encoding` into the message
//! structs of [`msgs`]; the mapping (topics, joint names, frames) is `[ros]` of the
//! config, overridable on the command line. Wheels come from a `sensor_msgs/msg/JointState` topic,
//! matched by joint name (the order of a JointState is not stable): `position` when the messages
//! carry it, else `velocity` integrated (trapezoid, as for RB-Kairos). Header stamps are the sensor
//! times; a pose's arrival is its log time. Stamps that go backwards are kept: the core rejects
//! and counts them, as it does live.

use crate::recording::{RecordedEncoders, RecordedPose, RecordedTwist, Recording};
use faultmon_config::raw::RawRos;
use faultmon_ros_map::{msgs, tf};
use msgs::names;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why a bag could not be read; each names the bag and what to do.
#[derive(Debug, Error)]
pub enum BagError {
    /// The path cannot be read.
    #[error("{}: {source}", .path.display())]
    Open {
        /// The path.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A directory without a `.mcap` file.
    #[error("{}: not a rosbag2 bag (no .mcap file, no metadata.yaml)", .0.display())]
    NotABag(PathBuf),
    /// A bag stored in sqlite3.
    #[error("{}: a sqlite3 (.db3) bag; faultmon reads MCAP: convert it with `ros2 bag convert -i {} -o out.yaml` (storage_id: mcap)", .0.display(), .0.display())]
    Sqlite(PathBuf),
    /// Not MCAP, truncated or corrupt.
    #[error("{}: not a readable MCAP file ({msg})", .path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// The reader's message.
        msg: String,
    },
    /// A topic the mapping names is not in the bag.
    #[error("{}: no messages on {topic} (the {what}); the bag has: {available}", .path.display())]
    NoTopic {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// What it was to give.
        what: &'static str,
        /// The bag's topics with their types.
        available: String,
    },
    /// A topic of another type.
    #[error("{}: {topic} is {found}, expected {expected}", .path.display())]
    WrongType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its type.
        found: String,
        /// The types allowed there.
        expected: &'static str,
    },
    /// A configured wheel's joint is missing from a JointState.
    #[error("{}: {at} has no joint {joint:?} (wheel {wheel}); its joints are {present:?}; map the wheel with [ros.joints] or --joint WHEEL=JOINT", .path.display())]
    MissingJoint {
        /// The bag.
        path: PathBuf,
        /// The topic and the 0-based index of the message on it.
        at: String,
        /// The joint looked for.
        joint: String,
        /// The wheel it is for.
        wheel: String,
        /// The joints the message names.
        present: Vec<String>,
    },
    /// A message could not be decoded, or lacks what faultmon needs.
    #[error("{}: {topic} message {index}: {msg}", .path.display())]
    Decode {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// 0-based message index on the topic.
        index: usize,
        /// What is wrong.
        msg: String,
    },
    /// The transforms never connect the map frame to the base frame.
    #[error("{}: no transform chain {map} -> {base}: {detail}", .path.display())]
    FrameChain {
        /// The bag.
        path: PathBuf,
        /// The map frame.
        map: String,
        /// The base frame.
        base: String,
        /// What was found.
        detail: String,
    },
    /// A chain whose edges never overlap in time: not one pose.
    #[error("{}: the chain {map} -> {base} gives no pose: none of its {skipped} stamps falls inside the other transforms' samples", .path.display())]
    NoPose {
        /// The bag.
        path: PathBuf,
        /// The map frame.
        map: String,
        /// The base frame.
        base: String,
        /// Stamps without a pose.
        skipped: usize,
    },
}

/// What the recording is read for, which decides which topics must be there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// Replay, tune, experiment: wheels and localization; the base odometry when present.
    Monitor,
    /// Calibrate: wheels and the base odometry; the localization when present.
    Calibrate,
}

/// One message: its log time and payload.
type Raw = (u64, Vec<u8>);

/// The MCAP files of a bag: a directory's (sorted, as rosbag2 splits them) or the file itself.
fn files(path: &Path) -> Result<Vec<PathBuf>, BagError> {
    let meta = std::fs::metadata(path).map_err(|source| BagError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let ext = |p: &Path, e: &str| p.extension().is_some_and(|x| x == e);
    if !meta.is_dir() {
        return if ext(path, "db3") {
            Err(BagError::Sqlite(path.to_path_buf()))
        } else {
            Ok(vec![path.to_path_buf()])
        };
    }
    let rd = std::fs::read_dir(path).map_err(|source| BagError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let all: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
    let mut mcaps: Vec<PathBuf> = all.iter().filter(|p| ext(p, "mcap")).cloned().collect();
    mcaps.sort();
    if mcaps.is_empty() {
        if all.iter().any(|p| ext(p, "db3")) {
            return Err(BagError::Sqlite(path.to_path_buf()));
        }
        return Err(BagError::NotABag(path.to_path_buf()));
    }
    Ok(mcaps)
}

/// The ROS type name as the schema gives it, with the `/msg/` a ROS 1 style name lacks.
fn type_name(schema: &str) -> String {
    match schema {
        "" => "(no schema)".to_string(),
        s if s.matches('/').count() == 1 => s.replacen('/', "/msg/", 1),
        s => s.to_string(),
    }
}

/// Every message of the topics in `wanted`, and every topic's type and count.
struct Contents {
    types: BTreeMap<String, (String, usize)>,
    messages: BTreeMap<String, Vec<Raw>>,
}

impl Contents {
    fn read(path: &Path, wanted: &[&str]) -> Result<Contents, BagError> {
        let mut c = Contents {
            types: BTreeMap::new(),
            messages: BTreeMap::new(),
        };
        for file in files(path)? {
            let buf =
                faultmon_client::files::read_bounded(&file, faultmon_client::files::cap::BAG_FILE)
                    .map_err(|e| BagError::Open {
                        path: file.clone(),
                        source: e.into(),
                    })?;
            let corrupt = |e: mcap::McapError| BagError::Corrupt {
                path: file.clone(),
                msg: e.to_string(),
            };
            faultmon_flight_file::mcap_read::for_each_message(&buf, |m| {
                let entry = c
                    .types
                    .entry(m.topic.to_string())
                    .or_insert_with(|| (type_name(m.schema), 0));
                entry.1 += 1;
                if wanted.contains(&m.topic) {
                    c.messages
                        .entry(m.topic.to_string())
                        .or_default()
                        .push((m.log_time, m.data.to_vec()));
                }
            })
            .map_err(corrupt)?;
        }
        Ok(c)
    }

    fn available(&self) -> String {
        if self.types.is_empty() {
            return "no messages at all".into();
        }
        self.types
            .iter()
            .map(|(t, (ty, n))| format!("{t} [{ty}, {n} messages]"))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The messages of `topic`, checked to be one of `types`; `Ok(None)` when absent and optional.
    fn topic(
        &self,
        path: &Path,
        topic: &str,
        what: &'static str,
        types: &[&str],
        expected: &'static str,
        required: bool,
    ) -> Result<Option<(&str, &[Raw])>, BagError> {
        let Some((ty, _)) = self.types.get(topic) else {
            if !required {
                return Ok(None);
            }
            return Err(BagError::NoTopic {
                path: path.to_path_buf(),
                topic: topic.to_string(),
                what,
                available: self.available(),
            });
        };
        if !types.contains(&ty.as_str()) {
            return Err(BagError::WrongType {
                path: path.to_path_buf(),
                topic: topic.to_string(),
                found: ty.clone(),
                expected,
            });
        }
        let msgs = self.messages.get(topic).map_or(&[][..], Vec::as_slice);
        Ok(Some((ty.as_str(), msgs)))
    }
}

fn decode<T: serde::de::DeserializeOwned>(
    path: &Path,
    topic: &str,
    index: usize,
    data: &[u8],
) -> Result<T, BagError> {
    msgs::decode(data).map_err(|msg| BagError::Decode {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        index,
        msg: format!("cannot decode: {msg}"),
    })
}

fn stamp(path: &Path, topic: &str, index: usize, t: &msgs::Time) -> Result<u64, BagError> {
    t.ns().filter(|&ns| ns > 0).ok_or_else(|| BagError::Decode {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        index,
        msg: format!(
            "header stamp {}.{:09} s: a sensor time is needed (is the driver stamping its messages?)",
            t.sec, t.nanosec
        ),
    })
}

/// Reads bag `path` for a robot with wheels `wheel_names`, mapped by `ros`; `pose_lag_s` is
/// subtracted from the pose stamps (a localization that stamps late).
pub fn read_bag(
    path: &Path,
    ros: &RawRos,
    wheel_names: &[String],
    pose_lag_s: f64,
    purpose: Purpose,
) -> Result<Recording, BagError> {
    let tf_mode = ros.pose_topic == "/tf" || ros.pose_topic == "tf";
    let mut wanted = vec![ros.joint_states_topic.as_str(), ros.pose_topic.as_str()];
    if tf_mode {
        wanted.push(&ros.tf_static_topic);
    }
    if !ros.odom_topic.is_empty() {
        wanted.push(&ros.odom_topic);
    }
    if !ros.imu_topic.is_empty() {
        wanted.push(&ros.imu_topic);
    }
    let c = Contents::read(path, &wanted)?;
    let name = path
        .file_stem()
        .map_or_else(|| "bag".into(), |n| n.to_string_lossy().into_owned());
    let mut rec = Recording {
        name,
        wheel_names: wheel_names.to_vec(),
        ..Recording::default()
    };
    read_wheels(path, &c, ros, wheel_names, &mut rec)?;
    let lag_ns = (pose_lag_s * 1e9).round() as i64;
    let shift = |t: u64| t.saturating_add_signed(-lag_ns);
    let pose_required = purpose == Purpose::Monitor;
    if !pose_required && !c.types.contains_key(&ros.pose_topic) {
        // Calibrate fits the wheels to the odometry alone.
    } else if tf_mode {
        read_tf(path, &c, ros, &mut rec, shift)?;
    } else {
        read_poses(path, &c, ros, &mut rec, shift)?;
    }
    let required = purpose == Purpose::Calibrate;
    if ros.odom_topic.is_empty() && required {
        return Err(BagError::NoTopic {
            path: path.to_path_buf(),
            topic: "(ros.odom_topic is empty)".into(),
            what: "base odometry calibrate fits the geometry to",
            available: c.available(),
        });
    }
    if !ros.odom_topic.is_empty() {
        let topic = ros.odom_topic.as_str();
        if let Some((_, msgs)) = c.topic(
            path,
            topic,
            "base odometry calibrate fits the geometry to",
            &[names::ODOMETRY],
            names::ODOMETRY,
            required,
        )? {
            for (i, (_, data)) in msgs.iter().enumerate() {
                let o: msgs::Odometry = decode(path, topic, i, data)?;
                let t = &o.twist.twist;
                rec.odom_twist.push(RecordedTwist {
                    stamp_ns: stamp(path, topic, i, &o.header.stamp)?,
                    twist: [t.linear.x, t.linear.y, t.angular.z],
                });
            }
        }
    }
    if !ros.imu_topic.is_empty() {
        let topic = ros.imu_topic.as_str();
        if let Some((_, msgs)) = c.topic(path, topic, "IMU", &[names::IMU], names::IMU, false)? {
            for (i, (_, data)) in msgs.iter().enumerate() {
                let m: msgs::Imu = decode(path, topic, i, data)?;
                let (w, a) = (m.angular_velocity, m.linear_acceleration);
                rec.imu.push(crate::recording::RecordedImu {
                    stamp_ns: stamp(path, topic, i, &m.header.stamp)?,
                    angular_velocity_rad_s: [w.x, w.y, w.z],
                    linear_acceleration_m_s2: [a.x, a.y, a.z],
                });
            }
        }
    }
    Ok(rec)
}

fn read_wheels(
    path: &Path,
    c: &Contents,
    ros: &RawRos,
    wheel_names: &[String],
    rec: &mut Recording,
) -> Result<(), BagError> {
    let topic = ros.joint_states_topic.as_str();
    let Some((_, msgs)) = c.topic(
        path,
        topic,
        "wheels",
        &[names::JOINT_STATE],
        names::JOINT_STATE,
        true,
    )?
    else {
        return Ok(());
    };
    let mut map = faultmon_ros_map::joints::JointMap::new(wheel_names, &ros.joints);
    for (i, (_, data)) in msgs.iter().enumerate() {
        let js: msgs::JointState = decode(path, topic, i, data)?;
        let t = stamp(path, topic, i, &js.header.stamp)?;
        use faultmon_ros_map::joints::JointError;
        let r = map.map(&js, t).map_err(|e| match e {
            JointError::Missing {
                joint,
                wheel,
                present,
            } => BagError::MissingJoint {
                path: path.to_path_buf(),
                at: format!("{topic} message {i}"),
                joint,
                wheel,
                present,
            },
            other => BagError::Decode {
                path: path.to_path_buf(),
                topic: topic.to_string(),
                index: i,
                msg: other.to_string(),
            },
        })?;
        rec.encoders.push(RecordedEncoders {
            stamp_ns: t,
            angles_rad: r.angles_rad,
        });
        if let Some(rate) = r.rates {
            rec.wheel_rates.push(rate);
        }
    }
    if rec.wheel_rates.len() != rec.encoders.len() {
        // Rates for only some samples are no rates: calibrate needs one per sample.
        rec.wheel_rates.clear();
    }
    Ok(())
}

fn read_poses(
    path: &Path,
    c: &Contents,
    ros: &RawRos,
    rec: &mut Recording,
    shift: impl Fn(u64) -> u64,
) -> Result<(), BagError> {
    let topic = ros.pose_topic.as_str();
    let Some((ty, msgs)) = c.topic(
        path,
        topic,
        "localization",
        &[names::POSE_COV, names::POSE_STAMPED, names::ODOMETRY, names::TF],
        "geometry_msgs/msg/PoseWithCovarianceStamped, geometry_msgs/msg/PoseStamped, nav_msgs/msg/Odometry, or tf2_msgs/msg/TFMessage with ros.pose_topic = \"/tf\"",
        true,
    )?
    else {
        return Ok(());
    };
    if ty == names::TF {
        return Err(BagError::WrongType {
            path: path.to_path_buf(),
            topic: topic.to_string(),
            found: ty.to_string(),
            expected: "a pose topic; for transforms set ros.pose_topic = \"/tf\" (or --pose-topic /tf) and the frames",
        });
    }
    for (i, (log_time, data)) in msgs.iter().enumerate() {
        let (header, pose) = match ty {
            names::POSE_COV => {
                let m: msgs::PoseWithCovarianceStamped = decode(path, topic, i, data)?;
                (m.header, m.pose.pose)
            }
            names::POSE_STAMPED => {
                let m: msgs::PoseStamped = decode(path, topic, i, data)?;
                (m.header, m.pose)
            }
            _ => {
                let m: msgs::Odometry = decode(path, topic, i, data)?;
                (m.header, m.pose.pose)
            }
        };
        rec.poses.push(RecordedPose {
            stamp_ns: shift(stamp(path, topic, i, &header.stamp)?),
            arrival_ns: *log_time,
            pose: [pose.position.x, pose.position.y, pose.orientation.yaw()],
            flags: 0,
        });
    }
    Ok(())
}

fn read_tf(
    path: &Path,
    c: &Contents,
    ros: &RawRos,
    rec: &mut Recording,
    shift: impl Fn(u64) -> u64,
) -> Result<(), BagError> {
    let chain_err = |detail: String| BagError::FrameChain {
        path: path.to_path_buf(),
        map: ros.map_frame.clone(),
        base: ros.base_frame.clone(),
        detail,
    };
    let mut buf = tf::TfBuffer::default();
    for (topic, is_static, required) in [
        (ros.pose_topic.as_str(), false, true),
        (ros.tf_static_topic.as_str(), true, false),
    ] {
        let Some((_, msgs)) = c.topic(
            path,
            topic,
            "localization transforms",
            &[names::TF],
            names::TF,
            required,
        )?
        else {
            continue;
        };
        for (i, (log_time, data)) in msgs.iter().enumerate() {
            let m: msgs::TfMessage = decode(path, topic, i, data)?;
            for t in &m.transforms {
                let s = stamp(path, topic, i, &t.header.stamp)?;
                buf.add(t, s, *log_time, is_static)
                    .map_err(|e| chain_err(e.to_string()))?;
            }
        }
    }
    let (poses, skipped) = buf
        .poses(&ros.map_frame, &ros.base_frame)
        .map_err(|e| chain_err(e.to_string()))?;
    if poses.is_empty() {
        return Err(BagError::NoPose {
            path: path.to_path_buf(),
            map: ros.map_frame.clone(),
            base: ros.base_frame.clone(),
            skipped,
        });
    }
    rec.poses_dropped += skipped;
    for (stamp_ns, arrival_ns, p) in poses {
        rec.poses.push(RecordedPose {
            stamp_ns: shift(stamp_ns),
            arrival_ns,
            pose: [p.x, p.y, p.theta],
            flags: 0,
        });
    }
    Ok(())
}

/// The command line's overrides of a config's `[ros]` mapping (`--pose-topic`,
/// `--joint WHEEL=JOINT`, …).
#[derive(Debug, Clone, Default)]
pub struct RosOverrides {
    /// Overrides `ros.joint_states_topic`.
    pub joint_states_topic: Option<String>,
    /// Overrides `ros.pose_topic`.
    pub pose_topic: Option<String>,
    /// Overrides `ros.odom_topic`.
    pub odom_topic: Option<String>,
    /// Overrides `ros.imu_topic`.
    pub imu_topic: Option<String>,
    /// Overrides `ros.map_frame`.
    pub map_frame: Option<String>,
    /// Overrides `ros.base_frame`.
    pub base_frame: Option<String>,
    /// `WHEEL=JOINT` pairs, as in `[ros.joints]`.
    pub joints: Vec<String>,
}
