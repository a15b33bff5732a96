//! The robot's ROS 2 messages onto the daemon's input samples, as the contract says: stamps on
//! CLOCK_MONOTONIC ([`crate::clock`]), cumulative wheel angles in the config's wheel order,
//! `seq` +1 per forwarded sample. A message that cannot be forwarded exactly is dropped and
//! counted with its reason — a stamp from the future beyond the daemon's tolerance, one older
//! than the daemon's deadline, a missing joint, a value that is not finite — never guessed at.
//! Pure: the caller reads the clocks and does the I/O.

use crate::clock::{ClockEvent, ClockMap};
use crate::graph::{Admit, Guid, Quantities};
use faultmon_config::Config;
use faultmon_contract::{EncoderSample, ImuSample, PoseSample, MAX_WIRE_WHEELS};
use faultmon_ros_map::joints::{JointError, JointMap};
use faultmon_ros_map::msgs::{self, Header, Imu, JointState, TfMessage};
use faultmon_ros_map::tf::{ChainError, PoseAt, TfBuffer};
use std::collections::VecDeque;

/// The three inputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// The wheels (JointState).
    Wheels = 0,
    /// The localization (a pose topic or the /tf chain).
    Pose = 1,
    /// The gyro (Imu).
    Imu = 2,
}

impl Stream {
    /// Its name in logs and diagnostics.
    pub fn name(self) -> &'static str {
        match self {
            Stream::Wheels => "wheels",
            Stream::Pose => "pose",
            Stream::Imu => "imu",
        }
    }
}

/// Why a message was not forwarded.
#[derive(Clone, Debug, PartialEq)]
pub enum Dropped {
    /// Stamped this far (ns) ahead of the robot computer's clock, beyond `daemon.max_future_ms`.
    Future(u64),
    /// Stamped this long (ns) ago, beyond the input's deadline.
    Old(u64),
    /// A stamp before the epoch, or before the monotonic clock's zero (sim time, a zero stamp).
    BadStamp,
    /// The message does not carry what faultmon needs (a joint, finite values, a unit
    /// quaternion).
    Invalid(String),
    /// Its quantity has more than one writer ([`crate::graph`]): nothing of it is forwarded.
    Writers(String),
    /// A JointState with none of the wheels' joints (an arm's broadcaster on the same topic):
    /// not the wheels, nothing wrong.
    OtherJoints,
}

impl std::fmt::Display for Dropped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Dropped::Future(ns) => write!(f, "stamped {:.3} s in the future", *ns as f64 * 1e-9),
            Dropped::Old(ns) => write!(f, "stamped {:.3} s ago, beyond the deadline", *ns as f64 * 1e-9),
            Dropped::BadStamp => write!(f, "a stamp faultmon cannot place on the robot computer's clock (zero, before the epoch, or simulated time)"),
            Dropped::Invalid(why) => write!(f, "{why}"),
            Dropped::Writers(why) => write!(f, "{why}"),
            Dropped::OtherJoints => write!(f, "none of the wheels' joints (another robot part's joint states)"),
        }
    }
}

/// What became of one stream's messages.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamCounters {
    /// Messages received.
    pub received: u64,
    /// Samples forwarded to the daemon.
    pub forwarded: u64,
    /// Dropped: stamped in the future.
    pub future: u64,
    /// Dropped: older than the deadline.
    pub old: u64,
    /// Dropped: a stamp that cannot be mapped.
    pub bad_stamp: u64,
    /// Dropped: invalid content (undecodable included).
    pub invalid: u64,
    /// Dropped: the quantity has more than one writer.
    pub writers: u64,
    /// Not for faultmon: a JointState of other joints only.
    pub other_joints: u64,
}

impl StreamCounters {
    fn count(&mut self, d: &Dropped) {
        match d {
            Dropped::Future(_) => self.future += 1,
            Dropped::Old(_) => self.old += 1,
            Dropped::BadStamp => self.bad_stamp += 1,
            Dropped::Invalid(_) => self.invalid += 1,
            Dropped::Writers(_) => self.writers += 1,
            Dropped::OtherJoints => self.other_joints += 1,
        }
    }

    /// Messages not forwarded, for any reason: `received = forwarded + dropped()` once
    /// nothing waits (a `/tf` transform may wait up to a second for the rest of its chain).
    pub fn dropped(&self) -> u64 {
        self.future + self.old + self.bad_stamp + self.invalid + self.writers + self.other_joints
    }
}

/// How long a pose stamp of the chain's first edge may wait for the other edges (ns).
const TF_WAIT_NS: u64 = 1_000_000_000;
/// The most first-edge stamps waiting.
const TF_PENDING: usize = 256;
/// A quaternion is a rotation when |‖q‖² − 1| is at most this (tf2's own tolerance).
pub const QUATERNION_TOLERANCE: f64 = 0.01;
/// The most quantities bound to writers (wheels, pose, IMU, the `/tf` edges).
const QUANTITIES: usize = 128;

/// The mapping state of the three inputs.
#[derive(Debug)]
pub struct Inputs {
    clock: ClockMap,
    max_future_ns: u64,
    deadline_ns: [u64; 3],
    wheel_count: usize,
    joints: JointMap,
    seq: [u64; 3],
    tf: TfBuffer,
    pending: VecDeque<u64>,
    map_frame: String,
    base_frame: String,
    /// Per stream, indexed by [`Stream`].
    pub counters: [StreamCounters; 3],
    /// Who writes each quantity ([`crate::graph`]).
    pub graph: Quantities,
    /// The quantity of each wheel (its joint), of the pose and of the IMU in `graph`.
    wheel_q: Vec<usize>,
    pose_q: usize,
    imu_q: usize,
    /// Conflicts that began since the caller last drained them: the quantity and its writers,
    /// to be logged once each.
    pub new_conflicts: Vec<(String, Vec<Guid>)>,
}

impl Inputs {
    /// The mapping of `cfg`'s robot and `[ros]` section.
    pub fn new(cfg: &Config) -> Self {
        let ros = &cfg.ros;
        let wheels: Vec<String> = cfg.wheels.iter().map(|w| w.name.clone()).collect();
        let d = &cfg.daemon;
        let joints = JointMap::new(&wheels, &ros.joints);
        let mut graph = Quantities::with_capacity(QUANTITIES);
        let wheel_q = joints
            .joints()
            .iter()
            .filter_map(|j| graph.index(&format!("joint {j:?} on {}", ros.joint_states_topic)))
            .collect();
        let pose_q = graph
            .index(&format!("the pose on {}", ros.pose_topic))
            .unwrap_or(0);
        let imu_q = graph
            .index(&format!("the IMU on {}", ros.imu_topic))
            .unwrap_or(0);
        Inputs {
            clock: ClockMap::new((ros.adapter.clock_step_ms * 1e6) as u64),
            max_future_ns: d.max_future_ns,
            deadline_ns: [
                d.encoder_deadline_ns,
                d.pose_deadline_ns,
                cfg.imu
                    .as_ref()
                    .map_or(d.encoder_deadline_ns, |i| i.deadline_ns),
            ],
            wheel_count: wheels.len().min(MAX_WIRE_WHEELS),
            joints,
            seq: [0; 3],
            tf: TfBuffer::default(),
            pending: VecDeque::new(),
            map_frame: ros.map_frame.clone(),
            base_frame: ros.base_frame.clone(),
            counters: [StreamCounters::default(); 3],
            graph,
            wheel_q,
            pose_q,
            imu_q,
            new_conflicts: Vec::new(),
        }
    }

    /// Whether any wheel's joint has more than one writer now.
    pub fn wheels_in_conflict(&self) -> bool {
        self.wheel_q.iter().any(|q| self.graph.in_conflict(*q))
    }

    /// A sample of quantity `q` from `writer`: `Err` when the quantity has more than one
    /// writer (a conflict that began with this sample is queued for the log).
    fn admit(&mut self, q: usize, writer: Guid) -> Result<(), Dropped> {
        match self.graph.admit(q, writer) {
            Admit::Forward => Ok(()),
            a => {
                let name = self.graph.name(q).unwrap_or("?").to_string();
                let writers = self.graph.writers(q);
                let list: Vec<String> = writers.iter().map(|w| w.to_string()).collect();
                let why = format!(
                    "{name} has {} writers ({}): none is forwarded until one remains",
                    writers.len(),
                    list.join(", ")
                );
                if a == Admit::NewConflict {
                    self.new_conflicts.push((name, writers));
                }
                Err(Dropped::Writers(why))
            }
        }
    }

    /// Records a reading of the system and monotonic clocks, taken back to back before a
    /// message is mapped.
    pub fn clocks(&mut self, realtime_ns: u64, monotonic_ns: u64) -> ClockEvent {
        self.clock.observe(realtime_ns, monotonic_ns)
    }

    /// Steps of the system clock seen.
    pub fn clock_steps(&self) -> u64 {
        self.clock.steps()
    }

    /// The joint names of the wheels, in the wheels' order.
    pub fn joint_names(&self) -> &[String] {
        self.joints.joints()
    }

    fn stamp(&self, s: Stream, h: &Header, now: u64) -> Result<u64, Dropped> {
        let t = h
            .stamp
            .ns()
            .filter(|t| *t > 0)
            .and_then(|t| self.clock.to_monotonic(t))
            .ok_or(Dropped::BadStamp)?;
        if t > now.saturating_add(self.max_future_ns) {
            return Err(Dropped::Future(t - now));
        }
        let age = now.saturating_sub(t);
        if age > self.deadline_ns[s as usize] {
            return Err(Dropped::Old(age));
        }
        Ok(t)
    }

    fn next_seq(&mut self, s: Stream) -> u64 {
        let k = &mut self.seq[s as usize];
        *k += 1;
        *k
    }

    fn settle<T>(&mut self, s: Stream, r: Result<T, Dropped>) -> Result<T, Dropped> {
        let c = &mut self.counters[s as usize];
        match &r {
            Ok(_) => c.forwarded += 1,
            Err(d) => c.count(d),
        }
        r
    }

    /// A JointState from `writer`, at monotonic time `now`. Each wheel's joint in it must
    /// come from that joint's one writer; a message of other joints only is not the wheels'.
    pub fn joint_state(
        &mut self,
        js: &JointState,
        writer: Guid,
        now: u64,
    ) -> Result<EncoderSample, Dropped> {
        self.counters[Stream::Wheels as usize].received += 1;
        let present: Vec<usize> = self
            .joints
            .joints()
            .iter()
            .zip(&self.wheel_q)
            .filter(|(j, _)| js.name.iter().any(|n| n == *j))
            .map(|(_, q)| *q)
            .collect();
        let admitted = if present.is_empty() {
            Err(Dropped::OtherJoints)
        } else {
            // Every joint is admitted (each conflict is found and logged), then judged.
            let r: Vec<Result<(), Dropped>> =
                present.iter().map(|q| self.admit(*q, writer)).collect();
            r.into_iter().find(|r| r.is_err()).unwrap_or(Ok(()))
        };
        let r = admitted
            .and_then(|()| self.stamp(Stream::Wheels, &js.header, now))
            .and_then(|t| {
                let w = self.joints.map(js, t).map_err(|e| {
                    Dropped::Invalid(match e {
                        JointError::Missing { .. } => format!("{e}; map the wheel in [ros.joints]"),
                        other => other.to_string(),
                    })
                })?;
                let mut position_rad = [0.0; MAX_WIRE_WHEELS];
                position_rad[..self.wheel_count].copy_from_slice(&w.angles_rad[..self.wheel_count]);
                Ok(EncoderSample {
                    stamp_ns: t,
                    seq: 0,
                    wheel_count: self.wheel_count as u32,
                    _reserved: 0,
                    position_rad,
                })
            });
        let mut r = self.settle(Stream::Wheels, r);
        if let Ok(s) = &mut r {
            s.seq = self.next_seq(Stream::Wheels);
        }
        r
    }

    /// A pose message from `writer` (PoseWithCovarianceStamped, PoseStamped or Odometry: its
    /// header, pose and covariance where it has one).
    pub fn pose(
        &mut self,
        h: &Header,
        p: &msgs::Pose,
        covariance: Option<&msgs::Covariance>,
        writer: Guid,
        now: u64,
    ) -> Result<PoseSample, Dropped> {
        self.counters[Stream::Pose as usize].received += 1;
        let q = self.pose_q;
        let r = self
            .admit(q, writer)
            .and_then(|()| self.stamp(Stream::Pose, h, now))
            .and_then(|t| {
                let (x, y) = (p.position.x, p.position.y);
                let o = &p.orientation;
                if !(x.is_finite() && y.is_finite()) {
                    return Err(Dropped::Invalid(format!(
                        "a pose that is not finite: x {x}, y {y}"
                    )));
                }
                unit_quaternion(o)?;
                if covariance.is_some_and(|c| c.iter().flatten().any(|v| !v.is_finite())) {
                    return Err(Dropped::Invalid("a covariance that is not finite".into()));
                }
                Ok(pose_sample(t, x, y, o.yaw()))
            });
        let mut r = self.settle(Stream::Pose, r);
        if let Ok(s) = &mut r {
            s.seq = self.next_seq(Stream::Pose);
        }
        r
    }

    /// A TFMessage (`is_static` for /tf_static): the poses of the chain `map_frame →
    /// base_frame` that it completes go to `out`.
    pub fn tf(
        &mut self,
        m: &TfMessage,
        is_static: bool,
        writer: Guid,
        now: u64,
        out: &mut Vec<PoseSample>,
    ) -> Result<(), ChainError> {
        for t in &m.transforms {
            // Each edge (one parent per child, as in tf2) has one writer; a transform that is
            // not a rotation never enters the buffer.
            let edge = format!(
                "the transform {:?} -> {:?} on {}",
                t.header.frame_id,
                t.child_frame_id,
                if is_static { "/tf_static" } else { "/tf" }
            );
            let admitted = match self.graph.index(&edge) {
                Some(q) => self.admit(q, writer),
                None => Err(Dropped::Writers(
                    "more transforms than faultmon tracks writers for".into(),
                )),
            }
            .and_then(|()| unit_quaternion(&t.transform.rotation));
            if let Err(d) = admitted {
                self.counters[Stream::Pose as usize].received += 1;
                let _ = self.settle::<()>(Stream::Pose, Err(d));
                continue;
            }
            // Static transforms are timeless; dynamic ones are placed on the monotonic clock.
            let stamp = if is_static {
                Some(0)
            } else {
                t.header.stamp.ns().and_then(|s| self.clock.to_monotonic(s))
            };
            let Some(stamp) = stamp else {
                continue;
            };
            let first = self
                .tf
                .add_live(t, stamp, is_static, &self.map_frame, &self.base_frame)?;
            if first {
                self.counters[Stream::Pose as usize].received += 1;
                let h = Header {
                    stamp: t.header.stamp,
                    frame_id: String::new(),
                };
                match self.stamp(Stream::Pose, &h, now) {
                    Ok(s) if self.pending.len() < TF_PENDING => self.pending.push_back(s),
                    Ok(_) => {
                        let _ = self.settle::<()>(Stream::Pose, Err(Dropped::Invalid("more than 256 localization transforms wait for the rest of the chain".into())));
                    }
                    Err(d) => {
                        let _ = self.settle::<()>(Stream::Pose, Err(d));
                    }
                }
            }
        }
        while let Some(&t) = self.pending.front() {
            match self.tf.pose_at(&self.map_frame, &self.base_frame, t)? {
                PoseAt::Pose(p) => {
                    self.pending.pop_front();
                    let r = if p.x.is_finite() && p.y.is_finite() && p.theta.is_finite() {
                        Ok(pose_sample(t, p.x, p.y, p.theta))
                    } else {
                        Err(Dropped::Invalid("a transform that is not finite".into()))
                    };
                    if let Ok(mut s) = self.settle(Stream::Pose, r) {
                        s.seq = self.next_seq(Stream::Pose);
                        out.push(s);
                    }
                }
                PoseAt::Gap => {
                    self.pending.pop_front();
                    let _ = self.settle::<()>(
                        Stream::Pose,
                        Err(Dropped::Invalid(
                            "the chain's other transforms do not reach back to this stamp".into(),
                        )),
                    );
                }
                PoseAt::Wait if now.saturating_sub(t) > TF_WAIT_NS => {
                    self.pending.pop_front();
                    let _ =
                        self.settle::<()>(Stream::Pose, Err(Dropped::Old(now.saturating_sub(t))));
                }
                PoseAt::Wait => break,
            }
        }
        let keep = self
            .pending
            .front()
            .copied()
            .unwrap_or(now)
            .saturating_sub(TF_WAIT_NS);
        self.tf.forget_before(keep);
        Ok(())
    }

    /// Whether the chain `map_frame → base_frame` connects in the transforms seen so far.
    pub fn tf_chain(&self) -> Result<(), ChainError> {
        self.tf
            .pose_at(&self.map_frame, &self.base_frame, 0)
            .map(|_| ())
    }

    /// An Imu message from `writer`.
    pub fn imu(&mut self, m: &Imu, writer: Guid, now: u64) -> Result<ImuSample, Dropped> {
        self.counters[Stream::Imu as usize].received += 1;
        let q = self.imu_q;
        let r = self
            .admit(q, writer)
            .and_then(|()| self.stamp(Stream::Imu, &m.header, now))
            .and_then(|t| {
                let w = &m.angular_velocity;
                let a = &m.linear_acceleration;
                let v = [w.x, w.y, w.z, a.x, a.y, a.z];
                if v.iter().any(|x| !x.is_finite()) {
                    return Err(Dropped::Invalid(format!(
                        "values that are not finite: {v:?}"
                    )));
                }
                Ok(ImuSample {
                    stamp_ns: t,
                    seq: 0,
                    angular_velocity_rad_s: [w.x, w.y, w.z],
                    linear_acceleration_m_s2: [a.x, a.y, a.z],
                    flags: 0,
                    _reserved: 0,
                })
            });
        let mut r = self.settle(Stream::Imu, r);
        if let Ok(s) = &mut r {
            s.seq = self.next_seq(Stream::Imu);
        }
        r
    }
}

/// `Ok` for a rotation: finite, |‖q‖² − 1| ≤ [`QUATERNION_TOLERANCE`]. A zero or scaled
/// quaternion is someone's bug or forgery; its yaw would be a number, but not the robot's.
fn unit_quaternion(q: &msgs::Quaternion) -> Result<(), Dropped> {
    let n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if n2.is_finite() && (n2 - 1.0).abs() <= QUATERNION_TOLERANCE {
        Ok(())
    } else {
        Err(Dropped::Invalid(format!(
            "an orientation that is not a rotation (quaternion x {} y {} z {} w {}, squared norm {n2}, not within {QUATERNION_TOLERANCE} of 1)",
            q.x, q.y, q.z, q.w
        )))
    }
}

fn pose_sample(t: u64, x: f64, y: f64, theta: f64) -> PoseSample {
    PoseSample {
        stamp_ns: t,
        seq: 0,
        x_m: x,
        y_m: y,
        theta_rad: theta,
        flags: 0,
        _reserved: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::{Quaternion, Time, Vector3};

    const S: u64 = 1_000_000_000;

    fn inputs() -> Inputs {
        let cfg = Config::from_toml(
            "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n",
            "t",
        )
        .unwrap();
        let mut i = Inputs::new(&cfg);
        // System clock = monotonic clock + 1000 s.
        i.clocks(1000 * S + 10 * S, 10 * S);
        i
    }

    fn js(names: &[&str], t: u64) -> JointState {
        JointState {
            header: Header {
                stamp: Time::from_ns(1000 * S + t),
                frame_id: String::new(),
            },
            name: names.iter().map(|s| s.to_string()).collect(),
            position: vec![0.5; names.len()],
            velocity: vec![],
            effort: vec![],
        }
    }

    fn guid(n: u8) -> Guid {
        Guid([n; 16])
    }

    #[test]
    fn a_second_writer_of_a_wheel_stops_it_and_an_arm_is_not_the_wheels() {
        let mut i = inputs();
        let wheels = i.joint_names().to_vec();
        let w: Vec<&str> = wheels.iter().map(|s| s.as_str()).collect();
        assert!(i.joint_state(&js(&w, 10 * S), guid(1), 10 * S).is_ok());
        // An arm on the same topic, another writer: not the wheels, nothing wrong.
        let arm = i.joint_state(&js(&["arm_1", "arm_2"], 10 * S), guid(2), 10 * S);
        assert_eq!(arm.unwrap_err(), Dropped::OtherJoints);
        assert!(!i.wheels_in_conflict());
        // A second writer of the wheels: its sample and the bound writer's are dropped.
        let t = 10 * S + 20_000_000;
        let forged = i.joint_state(&js(&w, t), guid(3), t);
        assert!(matches!(forged, Err(Dropped::Writers(_))), "{forged:?}");
        assert!(matches!(
            i.joint_state(&js(&w, t), guid(1), t),
            Err(Dropped::Writers(_))
        ));
        assert!(i.wheels_in_conflict());
        assert_eq!(i.new_conflicts.len(), wheels.len(), "one line per joint");
        let c = i.counters[Stream::Wheels as usize];
        assert_eq!(c.received, 4);
        assert_eq!(c.received, c.forwarded + c.dropped());
        assert_eq!((c.writers, c.other_joints), (2, 1));
    }

    #[test]
    fn a_pose_must_be_a_rotation_with_a_finite_covariance_and_counters_add_up() {
        let mut i = inputs();
        let h = Header {
            stamp: Time::from_ns(1000 * S + 10 * S),
            frame_id: "map".into(),
        };
        let pose = |q: Quaternion| msgs::Pose {
            position: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            orientation: q,
        };
        let unit = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        };
        assert!(i.pose(&h, &pose(unit), None, guid(1), 10 * S).is_ok());
        for q in [
            Quaternion { w: 0.0, ..unit },
            Quaternion { w: 2.0, ..unit },
            Quaternion {
                w: f64::NAN,
                ..unit
            },
        ] {
            let r = i.pose(&h, &pose(q), None, guid(1), 10 * S);
            assert!(
                matches!(&r, Err(Dropped::Invalid(m)) if m.contains("not a rotation")),
                "{r:?}"
            );
        }
        let mut cov = [[0.0; 6]; 6];
        cov[2][3] = f64::INFINITY;
        let r = i.pose(&h, &pose(unit), Some(&cov), guid(1), 10 * S);
        assert!(matches!(&r, Err(Dropped::Invalid(m)) if m.contains("covariance")));
        let c = i.counters[Stream::Pose as usize];
        assert_eq!((c.received, c.forwarded, c.invalid), (5, 1, 4));
        assert_eq!(c.received, c.forwarded + c.dropped());
    }
}
