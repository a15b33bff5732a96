//! # faultmon — a safety monitor for mobile robots
//!
//! faultmon watches two redundant sources of the same quantity — the displacement the wheel
//! encoders report and the displacement the localization reports — and declares a fault when
//! they stop agreeing, so that the motor controller can stop the robot. The method is Mendoza,
//! Veloso and Simmons, *Mobile Robot Fault Detection based on Redundant Information
//! Statistics*: a model of normal execution only, no model of the faults.
//!
//! ## Architecture
//! ```text
//!  encoder samples ─┐                                   ┌─ paper   (global, the reference)
//!  (cumulative rad) │   align::Aligner                  ├─ window  (sliding, window-sum variance)
//!                   ├─► one Observation per pose ─► monitor::Monitor ─┼─ cusum   (two-sided, allowance μ±)
//!  pose samples ────┘   interval: x = enc − loc         └─ wheel   (per-wheel scale error, isolation)
//!  (map frame)                                                 │
//!                                                              ▼
//!                                                       monitor::Verdict
//! ```
//! ## The layers, and what may depend on what
//! ```text
//!  faultmon-contract  wire types · state/cause names · C header      (iceoryx2 derive: optional)
//!  faultmon-core      pure core (above) · safety · tuning · sim      (contract without iceoryx2)
//!  faultmon-client    SafetyClient · ports · Domain                  (contract + iceoryx2)
//!  faultmon (here)    config/ · daemon/ · flight_file/ · cli/        (all three; the daemon)
//!  faultmon-lab, faultmon-top: the lab and the dashboard, on this library
//! ```
//! The core — `se2`, `kinematics`, `align`, `detect`, `monitor`, `safety`, `normal`,
//! `tuning`, `sim`, taking `params` — is its own crate (`faultmon_core`) with no IPC, config,
//! CLI, file or clock dependency, so the compiler keeps it pure: no I/O, no clock, no allocation
//! after construction, fixed-size state. Every timestamp arrives with a sample, so a replay of a
//! recording, a simulation at 100× real time and the live daemon run the same code and get the
//! same verdicts. The core's modules are used from `faultmon_core` itself (no re-exports here).
//!
//! [`config`] reads the TOML file in two stages (raw serde struct → validated [`config::Config`])
//! and computes the least-squares inverse of the wheel Jacobian once.
//!
//! ## The daemon around the core
//! ```text
//!  robot/encoders ─┐   shm::Receiver    daemon::engine::Engine (pure)    shm::Sender
//!  robot/pose ─────┼─► (iceoryx2, ──►  wire checks → Monitor ──►  ──► faultmon/safety (SafetyState)
//!  faultmon/reset ─┘    WaitSet)        safety::SafetyMachine            faultmon/status (Status)
//! ```
//! [`daemon`] is the only place that waits, reads the clock (`faultmon_client::clock`), writes the persisted
//! latch and talks to iceoryx2 ([`shm`], over `faultmon_client::ports`); [`daemon::engine`] and
//! `faultmon_core::safety` hold its logic with the time passed in, so the property tests and the fuzzer drive
//! exactly what the daemon runs. `faultmon_contract` is the wire format, `faultmon_client` the motor
//! controller's side, [`daemon::notify`] systemd's, [`process`] the only code that sees a
//! signal. Around them, in their own crates: `faultmon-lab` (the simulated robot's publishers,
//! recordings, replay, experiments, tuning, calibration, demo and soak) and `faultmon-top`. [`watch`] is the reference consumer,
//! [`install`] the unit installer, [`exit`] every exit code, and [`cli`] (argument types and
//! dispatch) sits under a three-line `main`.
//!
//! ## Using the core
//! ```
//! use faultmon::config::Config;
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
pub mod config;
pub mod daemon;
pub mod exit;
pub mod flight_file;
pub mod install;
pub mod logging;
pub mod mcap_read;
pub mod process;
pub mod shm;
pub mod watch;
