//! The lab: the tools that drive the core offline — recordings in and out, replay with fault
//! injection, calibration of a base's geometry, tuning of the thresholds, the detection study
//! (experiment), and the simulated robot's publishers (mock) for the daemon's demo, soak and
//! tests. Same core, same verdicts as the daemon.

pub mod bag;
pub mod black_box;
pub mod calibrate;
pub mod demo;
pub mod error;
pub mod experiment;
pub mod fault_spec;
pub mod mock;
pub mod plot;
pub mod recording;
pub mod replay;
pub mod soak;
pub mod study;
pub mod suite;
pub mod supervise;
pub mod tune;
