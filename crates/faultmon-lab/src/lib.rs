//! # faultmon-lab — everything around the daemon that a robot does not run
//!
//! The tools that drive the core offline — recordings in and out, rosbag2 bags, replay with
//! fault injection, calibration of a base's geometry, tuning of the thresholds, the detection
//! study (experiment), the figures — and the simulated robot's publishers (mock) for the demo,
//! the soak and the tests. Same core, same verdicts as the daemon: this crate depends on the
//! daemon's library (`faultmon`), never the other way, so the daemon's binary links none of the
//! plotting, font, bag-codec or CDR code that lives here.
//!
//! The `faultmon-lab` binary ([`cli`]) also carries the daemon's own commands (`run`,
//! `check-config`, `watch`, `reset`): `faultmon-lab demo` starts `faultmon-lab run` and
//! `faultmon-lab sim` as its children, the daemon's exact code from one build.
#![forbid(unsafe_code)]

pub mod bag;
pub mod black_box;
pub mod calibrate;
pub mod cli;
mod cli_args;
pub mod demo;
pub mod error;
pub mod experiment;
pub mod fault_spec;
pub mod parallel;
pub mod play;
pub mod plot;
pub mod publishers;
pub mod recording;
pub mod replay;
pub mod replay_case;
pub mod sim;
pub mod soak;
pub mod supervise;
pub mod through_engine;
pub mod tune;
pub mod tuning;
