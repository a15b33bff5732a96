//! `faultmon-ros`: the ROS 2 adapter. It feeds the faultmon daemon from a ROS 2 robot's own
//! topics and stops the robot through the field's own conventions, with no code of the robot's
//! owner and no ROS installation on the build machine.
//!
//! ```text
//!  ROS 2 graph (DDS)                      faultmon-ros                       daemon (iceoryx2)
//!  /joint_states  JointState   ─┐   inputs: joints by name, stamps     ┌─► robot/encoders
//!  /amcl_pose | /tf (+static)  ─┼─► mapped to CLOCK_MONOTONIC, seq +1 ─┼─► robot/pose
//!  /imu/data      Imu          ─┘   (dropped with a reason, counted)   └─► robot/imu
//!
//!  /faultmon/lock  Bool (twist_mux)  ◄─┐  verdict: SafetyClient::       ◄── faultmon/safety
//!  /diagnostics    DiagnosticArray   ◄─┤  motion_allowed, the state,    ◄── faultmon/status
//!  /faultmon/reset Trigger (service) ──┘  reset requests (confirmed)    ──► faultmon/reset
//!  /faultmon/cmd_vel_stop  zero Twist ◄──  while locked                 ──► faultmon/status/ros
//!                                          (stop path, stops, resets)       (recorder, top)
//! ```
//!
//! - [`clock`]: the system clock (ROS header stamps) onto the monotonic clock, with steps found.
//! - [`inputs`]: messages onto the contract's samples; what cannot be forwarded exactly is dropped
//!   and counted. The messages and the joint and transform mapping are `faultmon-ros-map`'s,
//!   shared with the lab's bag reader.
//! - [`verdict`]: the lock and the diagnostics from the daemon's state.
//! - [`graph`]: who may speak: one writer per quantity (each wheel joint, the pose, each
//!   transform, the IMU), nobody but the adapter on its lock and its reset replies.
//! - [`reset_gate`]: whether a ROS 2 reset may go to the daemon (off unless the owner turns it
//!   on, and only while the robot stands still).
//! - [`stop_path`]: the chain behind the lock, checked (twist_mux's parameters, one writer of
//!   the base's commands), the re-arm after a reset, and every stop measured.
//! - [`report`]: what the adapter knows of the ROS 2 side (armed, stops, resets over ROS 2 and
//!   their callers) as a `faultmon.RosStatus.v1`, for the black box and `faultmon-top`.
//! - [`security`]: DDS Security (SROS2): the adapter's enclave checked before DDS reads it.
//! - [`connection`]: the node, its endpoints, discovery (DDS I/O, no decisions).
//! - [`watch`]: each read topic's silence, wrong type and drop lines, said once (or once per
//!   interval), never per message.
//! - [`adapter`]: the loop (a state and its phases: wake, hear itself, forward the inputs,
//!   check the stop path, the daemon's state, the problems, publish, answer resets, discovery),
//!   the reset worker, the deafness check and the watchdog.
//!
//! It depends on the daemon's config format, the contract and the client, never on the daemon's
//! internals: it is a motor controller and a publisher like any other, so a dead adapter is a
//! silent lock (twist_mux locks on its timeout) and a dead daemon is a stale state (locked).
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod adapter;
pub mod clock;
pub mod connection;
pub mod error;
pub mod graph;
pub mod inputs;
pub mod report;
pub mod reset_gate;
pub mod security;
pub mod stop_path;
pub mod verdict;
pub mod watch;
