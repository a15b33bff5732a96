//! The one integration-test binary (fast to link on 2 cores): every module below is a suite.

#![allow(clippy::needless_range_loop)]

mod config_file;
mod core_properties;
mod daemon_e2e;
mod engine_properties;
mod faults_survived;
mod raw_publisher;
mod recordings;
mod simulated;
mod systemd;
mod util;
