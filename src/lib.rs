//! # faultmon — a safety monitor for mobile robots
//!
//! faultmon watches two redundant sources of the same quantity — the displacement the wheel
//! encoders report and the displacement the localization reports — and declares a fault when
//! they stop agreeing, so that the motor controller can stop the robot. The method is Mendoza,
//! Veloso and Simmons, *Mobile Robot Fault Detection based on Redundant Information
//! Statistics*: a model of normal execution only, no model of the faults.
//!
//! ## What is here, and what is not
//! This package is the daemon's I/O only: the WaitSet loop and its ports ([`daemon`]), the
//! persisted latch, the domain guard, systemd's notifications, the flight recorder's rings and
//! writer thread, the reference consumer ([`watch`]), the unit installer ([`install`]) and the
//! daemon's commands ([`cli`], under a three-line `main`). Everything it decides is elsewhere:
//! ```text
//!  faultmon-contract   wire types · state/cause names · C header
//!  faultmon-core       the pure core: align · detect · monitor · safety (no IPC, no clock)
//!  faultmon-client     SafetyClient · diagnostics readers · reset · ports · Domain
//!  faultmon-config     the TOML file · exit codes · signals · logging · cli helpers · ipc domain
//!  faultmon-engine     pure: wire checks → core → safety machine → status (time passed in)
//!  faultmon-flight-file the recordings' MCAP format, writer and reader
//!  faultmon (here)     the daemon's I/O          faultmon-ros · faultmon-top · faultmon-lab
//! ```
//! Every arrow points down (`tests/layers.rs` checks it); the adapter and the dashboard never
//! depend on this package. [`daemon`] is the only place that waits, reads the clock
//! (`faultmon_client::clock`), writes the persisted latch and talks to iceoryx2; the engine and
//! the core hold its logic with the time passed in, so the property tests, the fuzzer, the replay
//! tool and the daemon run the same code. The page-long tour is `docs/architecture.md`.
//!
//! ## Using the core
//! ```
//! use faultmon_config::Config;
//! use faultmon_core::{align::{EncoderSample, PoseSample}, monitor::Monitor};
//! let cfg = Config::from_toml(r#"
//!     [robot]
//!     geometry = "differential"
//!     wheel_radius_m = 0.1
//!     half_width_m = 0.25
//! "#, "example").unwrap();
//! let mut monitor = Monitor::new(&cfg);
//! let mut faults = 0;
//! for k in 0..=100u64 {
//!     // 1 m/s straight ahead: both wheels turn 10 rad/s; encoders at 100 Hz, poses at 10 Hz.
//!     let t = k * 10_000_000;
//!     let a = 0.1 * k as f64;
//!     monitor.push_encoder(&EncoderSample { stamp_ns: t, seq: k, position_rad: &[a, a] },
//!                          &mut |v| faults += v.fault as u32).unwrap();
//!     if k % 10 == 0 {
//!         let p = PoseSample { stamp_ns: t, seq: k / 10, x_m: 0.01 * k as f64, y_m: 0.0,
//!                              theta_rad: 0.0, discontinuity: false };
//!         monitor.push_pose(&p, &mut |v| faults += v.fault as u32).unwrap();
//!     }
//! }
//! assert_eq!(faults, 0);
//! assert_eq!(monitor.counters().observations, 10);
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cli;
pub mod daemon;
pub mod install;
pub mod watch;
