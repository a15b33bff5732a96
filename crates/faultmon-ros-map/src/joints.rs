//! A `sensor_msgs/JointState` onto the configured wheels. Joints are matched by name, never by
//! position in the message (a JointState's order is not stable: robot_state_publisher, a
//! ros2_control broadcaster and a bag can each order them differently). `position` is used when
//! the messages carry it, else `velocity` integrated into cumulative angles; which of the two is
//! fixed by the first message, so a stream cannot switch silently.

use crate::msgs::JointState;
use faultmon_core::kinematics::MAX_WHEELS;
use std::collections::BTreeMap;
use thiserror::Error;

/// Why a JointState could not be mapped onto the wheels.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum JointError {
    /// A configured wheel's joint is not in the message.
    #[error("no joint {joint:?} (wheel {wheel}); its joints are {present:?}")]
    Missing {
        /// The joint looked for.
        joint: String,
        /// The wheel it is mapped to.
        wheel: String,
        /// The joints the message names.
        present: Vec<String>,
    },
    /// The arrays do not carry what the stream needs.
    #[error("{names} names, {positions} positions, {velocities} velocities: faultmon needs {needs} for every joint")]
    Lengths {
        /// Names in the message.
        names: usize,
        /// Positions in it.
        positions: usize,
        /// Velocities in it.
        velocities: usize,
        /// What the stream has used so far.
        needs: &'static str,
    },
    /// A value that is not a finite number.
    #[error("joint {joint:?} carries {value}")]
    NotFinite {
        /// The joint.
        joint: String,
        /// Its value.
        value: f64,
    },
}

/// One JointState mapped onto the wheels, in the wheels' order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelReading {
    /// Cumulative wheel angles (rad): the positions, or the integrated velocities.
    pub angles_rad: [f64; MAX_WHEELS],
    /// The wheel rates (rad/s) when the message carries velocities.
    pub rates: Option<[f64; MAX_WHEELS]>,
}

/// Maps the JointStates of one stream onto the wheels.
#[derive(Clone, Debug)]
pub struct JointMap {
    wheels: Vec<String>,
    joints: Vec<String>,
    use_position: Option<bool>,
    angles: [f64; MAX_WHEELS],
    prev: Option<(u64, [f64; MAX_WHEELS])>,
}

impl JointMap {
    /// The map of `wheels` (the config's wheel names, in its order; at most
    /// [`MAX_WHEELS`]); a wheel's joint is its own name unless `joints` maps it.
    pub fn new(wheels: &[String], joints: &BTreeMap<String, String>) -> Self {
        let wheels: Vec<String> = wheels.iter().take(MAX_WHEELS).cloned().collect();
        let joints = wheels
            .iter()
            .map(|w| joints.get(w).cloned().unwrap_or_else(|| w.clone()))
            .collect();
        JointMap {
            wheels,
            joints,
            use_position: None,
            angles: [0.0; MAX_WHEELS],
            prev: None,
        }
    }

    /// The joint name of each wheel, in the wheels' order.
    pub fn joints(&self) -> &[String] {
        &self.joints
    }

    /// Maps one message stamped `stamp_ns`. A message that cannot be mapped changes nothing
    /// (the integration goes on from the last good one).
    pub fn map(&mut self, js: &JointState, stamp_ns: u64) -> Result<WheelReading, JointError> {
        let k = js.name.len();
        let has_pos = k > 0 && js.position.len() == k;
        let has_vel = k > 0 && js.velocity.len() == k;
        let pos = self.use_position.unwrap_or(has_pos);
        if (pos && !has_pos) || (!pos && !has_vel) {
            return Err(JointError::Lengths {
                names: k,
                positions: js.position.len(),
                velocities: js.velocity.len(),
                needs: if pos {
                    "positions"
                } else {
                    "positions or velocities"
                },
            });
        }
        let mut value = [0.0; MAX_WHEELS];
        let mut rate = [0.0; MAX_WHEELS];
        for (w, joint) in self.joints.iter().enumerate() {
            let j = js
                .name
                .iter()
                .position(|x| x == joint)
                .ok_or_else(|| JointError::Missing {
                    joint: joint.clone(),
                    wheel: self.wheels[w].clone(),
                    present: js.name.clone(),
                })?;
            let finite = |v: f64| {
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(JointError::NotFinite {
                        joint: joint.clone(),
                        value: v,
                    })
                }
            };
            if pos {
                value[w] = finite(js.position[j])?;
            }
            if has_vel {
                rate[w] = finite(js.velocity[j])?;
            }
        }
        self.use_position = Some(pos);
        if !pos {
            integrate_rates(&mut self.angles, &mut self.prev, stamp_ns, &rate);
            value = self.angles;
        }
        Ok(WheelReading {
            angles_rad: value,
            rates: has_vel.then_some(rate),
        })
    }
}

/// Integrates wheel rates into cumulative angles (trapezoid over the stamps, in ns so that every
/// reader of the same rates gets the same angles); `prev` carries the last sample. A stamp that
/// does not advance adds nothing: the core rejects it.
pub fn integrate_rates(
    angles: &mut [f64; MAX_WHEELS],
    prev: &mut Option<(u64, [f64; MAX_WHEELS])>,
    t_ns: u64,
    rates: &[f64; MAX_WHEELS],
) {
    if let Some((pt, pr)) = *prev {
        if t_ns > pt {
            let dt = (t_ns - pt) as f64 * 1e-9;
            for i in 0..MAX_WHEELS {
                angles[i] += 0.5 * (rates[i] + pr[i]) * dt;
            }
        }
    }
    *prev = Some((t_ns, *rates));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn js(names: &[&str], pos: &[f64], vel: &[f64]) -> JointState {
        JointState {
            name: names.iter().map(|s| s.to_string()).collect(),
            position: pos.to_vec(),
            velocity: vel.to_vec(),
            ..Default::default()
        }
    }

    #[test]
    fn joints_are_matched_by_name_in_any_order() {
        let wheels = ["left".to_string(), "right".to_string()];
        let map: BTreeMap<String, String> = [("right".into(), "r_joint".into())].into();
        let mut m = JointMap::new(&wheels, &map);
        let r = m
            .map(&js(&["r_joint", "left"], &[2.0, 1.0], &[]), 10)
            .unwrap();
        assert_eq!(&r.angles_rad[..2], &[1.0, 2.0]);
        let e = m.map(&js(&["left"], &[1.0], &[]), 20).unwrap_err();
        assert!(e.to_string().contains("r_joint"), "{e}");
    }

    #[test]
    fn velocities_are_integrated_and_a_stream_cannot_switch() {
        let wheels = ["a".to_string()];
        let mut m = JointMap::new(&wheels, &BTreeMap::new());
        m.map(&js(&["a"], &[], &[1.0]), 0).unwrap();
        let r = m.map(&js(&["a"], &[], &[1.0]), 500_000_000).unwrap();
        assert!((r.angles_rad[0] - 0.5).abs() < 1e-12);
        // It started on velocities: positions alone are not enough now… but velocities are.
        assert!(m.map(&js(&["a"], &[3.0], &[]), 600_000_000).is_err());
        assert!(m
            .map(&js(&["a"], &[f64::NAN], &[f64::NAN]), 700_000_000)
            .is_err());
    }
}
