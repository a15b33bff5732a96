//! The localization as a transform chain (`/tf`, `/tf_static`): the pose of the base frame in the
//! map frame, composed from every edge between them (map → odom → base_link in nav2).
//!
//! A pose is produced at every stamp of the chain's first edge — the one from the map frame,
//! which is the localization's own output (amcl's map → odom) — with the other edges taken at that
//! same stamp: exactly when an edge has a sample there, else interpolated between its two
//! neighbours (linearly in x, y and the wrapped angle), constant for a static edge. A stamp
//! outside a dynamic edge's samples yields no pose (counted): an extrapolated pose would be
//! evidence the robot never gave.

use crate::msgs::TransformStamped;
use faultmon_core::se2::Se2;
use std::collections::BTreeMap;

/// A pose of the chain: `(stamp, arrival, pose)`.
pub type ChainPose = (u64, u64, Se2);

/// One sample of an edge.
#[derive(Clone, Copy, Debug, PartialEq)]
struct EdgeSample {
    stamp_ns: u64,
    log_time_ns: u64,
    pose: Se2,
}

/// An edge parent → child, its samples in stamp order.
#[derive(Clone, Debug, Default)]
struct Edge {
    parent: String,
    is_static: bool,
    samples: Vec<EdgeSample>,
}

/// Why the chain could not be composed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ChainError {
    /// A frame was given two parents.
    TwoParents {
        /// The frame.
        frame: String,
        /// Its first parent.
        first: String,
        /// The other.
        second: String,
    },
    /// The base frame's ancestors never reach the map frame.
    NotConnected {
        /// The frames from the base up as far as they go.
        reached: Vec<String>,
        /// Every frame the bag names.
        frames: Vec<String>,
    },
}

impl std::fmt::Display for ChainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChainError::TwoParents {
                frame,
                first,
                second,
            } => write!(
                f,
                "frame {frame:?} has two parents, {first:?} and {second:?}"
            ),
            ChainError::NotConnected { reached, frames } => write!(
                f,
                "the chain from the base goes {} and stops; the frames seen are {:?}",
                reached.join(" <- "),
                frames
            ),
        }
    }
}

/// The transforms of a bag, by child frame.
#[derive(Clone, Debug, Default)]
pub struct TfBuffer {
    edges: BTreeMap<String, Edge>,
}

/// A frame id as TF compares it: without a leading slash.
fn frame(id: &str) -> &str {
    id.trim_start_matches('/')
}

impl TfBuffer {
    /// Adds one transform, seen at `log_time_ns`; `is_static` for `/tf_static`.
    pub fn add(
        &mut self,
        t: &TransformStamped,
        stamp_ns: u64,
        log_time_ns: u64,
        is_static: bool,
    ) -> Result<(), ChainError> {
        let parent = frame(&t.header.frame_id).to_string();
        let child = frame(&t.child_frame_id).to_string();
        let edge = self.edges.entry(child.clone()).or_insert_with(|| Edge {
            parent: parent.clone(),
            is_static,
            samples: Vec::new(),
        });
        if edge.parent != parent {
            return Err(ChainError::TwoParents {
                frame: child,
                first: edge.parent.clone(),
                second: parent,
            });
        }
        edge.is_static &= is_static;
        let tr = &t.transform;
        edge.samples.push(EdgeSample {
            stamp_ns,
            log_time_ns,
            pose: Se2::new(tr.translation.x, tr.translation.y, tr.rotation.yaw()),
        });
        Ok(())
    }

    /// The chain map → … → base, as child frames from the map side.
    fn chain(&self, map: &str, base: &str) -> Result<Vec<&Edge>, ChainError> {
        let (map, base) = (frame(map), frame(base));
        let mut edges = Vec::new();
        let mut reached = vec![base.to_string()];
        let mut at = base;
        while at != map {
            match self.edges.get(at) {
                Some(e) if edges.len() < self.edges.len() => {
                    edges.push(e);
                    at = &e.parent;
                    reached.push(at.to_string());
                }
                _ => {
                    let mut frames: Vec<String> = self.edges.keys().cloned().collect();
                    frames.extend(self.edges.values().map(|e| e.parent.clone()));
                    frames.sort();
                    frames.dedup();
                    return Err(ChainError::NotConnected { reached, frames });
                }
            }
        }
        if edges.is_empty() {
            return Err(ChainError::NotConnected {
                reached,
                frames: self.edges.keys().cloned().collect(),
            });
        }
        edges.reverse();
        Ok(edges)
    }

    /// The poses of `base` in `map`: `(stamp, arrival, pose)` at every stamp of the first edge,
    /// and how many of those stamps fell outside another edge's samples.
    pub fn poses(&mut self, map: &str, base: &str) -> Result<(Vec<ChainPose>, usize), ChainError> {
        for e in self.edges.values_mut() {
            e.samples.sort_by_key(|s| s.stamp_ns);
        }
        let chain = self.chain(map, base)?;
        let mut out = Vec::with_capacity(chain[0].samples.len());
        let mut skipped = 0;
        // The first edge's samples in the order they were logged: the order they arrived.
        let mut first = chain[0].samples.clone();
        first.sort_by_key(|s| (s.log_time_ns, s.stamp_ns));
        'samples: for s in &first {
            let mut pose = s.pose;
            for e in &chain[1..] {
                match at(e, s.stamp_ns) {
                    Some(p) => pose = pose.compose(&p),
                    None => {
                        skipped += 1;
                        continue 'samples;
                    }
                }
            }
            out.push((s.stamp_ns, s.log_time_ns, pose));
        }
        Ok((out, skipped))
    }
}

/// A live chain's pose at one stamp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PoseAt {
    /// The composed pose.
    Pose(Se2),
    /// An edge has no sample at or after the stamp yet: it may still come.
    Wait,
    /// The stamp is before an edge's first sample: it never will.
    Gap,
}

/// The most samples a live edge keeps (about 20 s of a 500 Hz odometry transform).
pub const LIVE_EDGE_SAMPLES: usize = 10_000;

impl TfBuffer {
    /// Adds one transform received live. Samples of an edge are kept in stamp order (a late
    /// one is inserted where it belongs), at most [`LIVE_EDGE_SAMPLES`] per edge. Returns
    /// whether the transform is the first edge of the chain `map → … → base` (a localization
    /// output, at whose stamps the chain is composed) when that chain connects.
    pub fn add_live(
        &mut self,
        t: &TransformStamped,
        stamp_ns: u64,
        is_static: bool,
        map: &str,
        base: &str,
    ) -> Result<bool, ChainError> {
        self.add(t, stamp_ns, stamp_ns, is_static)?;
        let child = frame(&t.child_frame_id);
        if let Some(e) = self.edges.get_mut(child) {
            let n = e.samples.len();
            if n >= 2 && e.samples[n - 2].stamp_ns > e.samples[n - 1].stamp_ns {
                e.samples.sort_by_key(|s| s.stamp_ns);
            }
            if e.samples.len() > LIVE_EDGE_SAMPLES {
                let extra = e.samples.len() - LIVE_EDGE_SAMPLES;
                e.samples.drain(..extra);
            }
        }
        Ok(self.first_child(map, base) == Some(child))
    }

    /// The child frame of the chain's first edge (the one from `map`), when the chain connects.
    fn first_child(&self, map: &str, base: &str) -> Option<&str> {
        let chain = self.chain(map, base).ok()?;
        let first = chain.first()?;
        self.edges
            .iter()
            .find(|(_, e)| std::ptr::eq(*e, *first))
            .map(|(k, _)| k.as_str())
    }

    /// The pose of `base` in `map` at `stamp_ns`, composed the way [`TfBuffer::poses`] does.
    pub fn pose_at(&self, map: &str, base: &str, stamp_ns: u64) -> Result<PoseAt, ChainError> {
        let chain = self.chain(map, base)?;
        let mut pose = match at(chain[0], stamp_ns) {
            Some(p) => p,
            None => return Ok(edge_miss(chain[0], stamp_ns)),
        };
        for e in &chain[1..] {
            match at(e, stamp_ns) {
                Some(p) => pose = pose.compose(&p),
                None => return Ok(edge_miss(e, stamp_ns)),
            }
        }
        Ok(PoseAt::Pose(pose))
    }

    /// Forgets what no pose at or after `stamp_ns` needs: each dynamic edge keeps its last
    /// sample before it.
    pub fn forget_before(&mut self, stamp_ns: u64) {
        for e in self.edges.values_mut() {
            if e.is_static {
                continue;
            }
            let k = e.samples.partition_point(|x| x.stamp_ns < stamp_ns);
            if k > 1 {
                e.samples.drain(..k - 1);
            }
        }
    }
}

fn edge_miss(e: &Edge, t: u64) -> PoseAt {
    match e.samples.first() {
        Some(first) if t < first.stamp_ns => PoseAt::Gap,
        _ => PoseAt::Wait,
    }
}

/// Edge `e` at `t`: its sample there, interpolated between neighbours, or its static value.
fn at(e: &Edge, t: u64) -> Option<Se2> {
    let s = &e.samples;
    if e.is_static {
        return s.last().map(|x| x.pose);
    }
    let k = s.partition_point(|x| x.stamp_ns < t);
    if let Some(x) = s.get(k).filter(|x| x.stamp_ns == t) {
        return Some(x.pose);
    }
    if k == 0 || k >= s.len() {
        return None;
    }
    let (a, b) = (&s[k - 1], &s[k]);
    let f = (t - a.stamp_ns) as f64 / (b.stamp_ns - a.stamp_ns) as f64;
    let dth = faultmon_core::se2::wrap_angle(b.pose.theta - a.pose.theta);
    Some(Se2::new(
        a.pose.x + f * (b.pose.x - a.pose.x),
        a.pose.y + f * (b.pose.y - a.pose.y),
        a.pose.theta + f * dth,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{Header, Quaternion, Time, Transform, TransformStamped, Vector3};

    fn tf(parent: &str, child: &str, x: f64, yaw: f64) -> TransformStamped {
        TransformStamped {
            header: Header {
                stamp: Time::default(),
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3 { x, y: 0.0, z: 0.0 },
                rotation: Quaternion::from_yaw(yaw),
            },
        }
    }

    #[test]
    fn composes_map_odom_base_at_the_localization_s_stamps() {
        let mut b = TfBuffer::default();
        b.add(
            &tf("/map", "odom", 1.0, std::f64::consts::FRAC_PI_2),
            100,
            100,
            false,
        )
        .unwrap();
        b.add(&tf("odom", "base_link", 0.0, 0.0), 50, 50, false)
            .unwrap();
        b.add(&tf("odom", "base_link", 2.0, 0.0), 150, 150, false)
            .unwrap();
        b.add(&tf("base_link", "laser", 0.3, 0.0), 0, 0, true)
            .unwrap();
        let (poses, skipped) = b.poses("map", "base_link").unwrap();
        assert_eq!(skipped, 0);
        assert_eq!(poses.len(), 1);
        let (stamp, _, p) = poses[0];
        assert_eq!(stamp, 100);
        // odom→base at 100 is x = 1 (halfway); rotated by 90° it is +y.
        assert!(
            (p.x - 1.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12,
            "{p:?}"
        );
        // Through the static edge too.
        let (poses, _) = b.poses("map", "laser").unwrap();
        assert!((poses[0].2.y - 1.3).abs() < 1e-12);
    }

    #[test]
    fn a_stamp_outside_a_dynamic_edge_yields_no_pose() {
        let mut b = TfBuffer::default();
        b.add(&tf("map", "odom", 0.0, 0.0), 10, 10, false).unwrap();
        b.add(&tf("map", "odom", 0.0, 0.0), 100, 100, false)
            .unwrap();
        b.add(&tf("odom", "base_link", 0.0, 0.0), 50, 50, false)
            .unwrap();
        b.add(&tf("odom", "base_link", 0.0, 0.0), 90, 90, false)
            .unwrap();
        let (poses, skipped) = b.poses("map", "base_link").unwrap();
        assert_eq!((poses.len(), skipped), (0, 2));
    }

    #[test]
    fn live_composition_waits_for_the_later_edge_and_agrees_with_the_batch() {
        let mut b = TfBuffer::default();
        let first = b
            .add_live(
                &tf("map", "odom", 1.0, std::f64::consts::FRAC_PI_2),
                100,
                false,
                "map",
                "base_link",
            )
            .unwrap();
        // Not connected yet: base_link is unknown.
        assert!(!first);
        b.add_live(
            &tf("odom", "base_link", 0.0, 0.0),
            50,
            false,
            "map",
            "base_link",
        )
        .unwrap();
        assert_eq!(b.pose_at("map", "base_link", 100).unwrap(), PoseAt::Wait);
        assert_eq!(b.pose_at("map", "base_link", 40).unwrap(), PoseAt::Gap);
        b.add_live(
            &tf("odom", "base_link", 2.0, 0.0),
            150,
            false,
            "map",
            "base_link",
        )
        .unwrap();
        assert!(b
            .add_live(
                &tf("map", "odom", 1.0, std::f64::consts::FRAC_PI_2),
                120,
                false,
                "map",
                "base_link"
            )
            .unwrap());
        let PoseAt::Pose(p) = b.pose_at("map", "base_link", 100).unwrap() else {
            panic!("no pose");
        };
        let (batch, _) = b.clone().poses("map", "base_link").unwrap();
        assert_eq!(batch[0].2, p);
        b.forget_before(120);
        assert!(matches!(
            b.pose_at("map", "base_link", 120).unwrap(),
            PoseAt::Pose(_)
        ));
    }

    #[test]
    fn a_chain_that_never_connects_names_the_frames() {
        let mut b = TfBuffer::default();
        b.add(&tf("odom", "base_link", 0.0, 0.0), 1, 1, false)
            .unwrap();
        let e = b.poses("map", "base_link").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("base_link <- odom") && msg.contains("\"odom\""),
            "{msg}"
        );
        assert!(matches!(
            b.add(&tf("world", "base_link", 0.0, 0.0), 2, 2, false),
            Err(ChainError::TwoParents { .. })
        ));
    }
}
