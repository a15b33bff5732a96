//! The ROS 2 side of faultmon, without ROS: the messages it reads and writes, declared field for
//! field from their definitions (CDR has no field names: the order is the format), and the
//! mapping from them onto the contract's samples.
//!
//! - [`msgs`]: the message structs (serde), and CDR with its encapsulation header for bags.
//! - [`joints`]: a `sensor_msgs/JointState` to the configured wheels, by joint name.
//! - [`tf`]: the localization as a transform chain `map → … → base`, composed at the stamps of
//!   the chain's first edge.
//!
//! The lab's bag reader (`faultmon-lab`, `--bag`) and the live adapter (`faultmon-ros`) both use
//! these, so a bag and the live topics of the same robot give the same samples.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod joints;
pub mod msgs;
pub mod tf;
