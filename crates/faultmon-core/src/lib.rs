//! # faultmon-core — the pure monitor
//!
//! Everything that decides, and nothing that touches the world: [`se2`] (planar motion),
//! [`kinematics`] (wheel geometry and its least-squares inverse), [`align`] (two sample streams
//! into one observation per pose interval), [`detect`] (the paper's test, the sliding window,
//! CUSUM, the wheel-space test), [`monitor`] (all of them behind one interface), [`safety`] (OK /
//! FAULT / STALE with deadlines and the latch) and [`gaussian`] (the normal distribution's tails,
//! computed to keep their precision). The simulated robot and the threshold tuning, which only the
//! lab and the tests use, are `faultmon_lab::{sim, tuning}`. It takes plain parameters ([`params`]) and every timestamp with
//! its sample: no file, no clock, no shared memory, no allocation after construction on the
//! per-sample path. That purity is kept by the compiler: this crate depends on no IPC, config or
//! CLI crate (`cargo tree -p faultmon-core -e normal`), so the daemon, the replay tools, the
//! experiments and the tests all drive the same code and get the same verdicts.
//!
//! ```
//! use faultmon_core::{align::{EncoderSample, PoseSample}, kinematics::{presets, Kinematics, Lateral}, monitor::Monitor};
//! use faultmon_core::params::MonitorParams;
//! let params = MonitorParams {
//!     kinematics: Kinematics::new(&presets::differential(0.1, 0.25), Lateral::Constrained).unwrap(),
//!     alignment: faultmon_core::testing::alignment(),
//!     detectors: faultmon_core::testing::detectors(),
//!     heading: None,
//! };
//! let mut monitor = Monitor::new(&params);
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
// The workspace's lints (Cargo.toml) allow `!(x <= limit)`: NaN must fail every check.

pub mod align;
pub mod detect;
pub mod gaussian;
pub mod kinematics;
pub mod monitor;
pub mod params;
pub mod ring;
pub mod safety;
pub mod se2;
/// Fixtures for tests and benchmarks (the `testing` feature; never in a daemon build).
#[cfg(any(test, feature = "testing"))]
pub mod testing;
