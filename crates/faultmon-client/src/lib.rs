//! # faultmon-client — the motor controller's side of faultmon
//!
//! A motor controller asks one question every control cycle: *is motion allowed now?* This
//! crate answers it from faultmon's safety state over iceoryx2 shared memory, judged the way the
//! contract says (the newest state received, OK, from an established publisher, stamped neither
//! in the future nor beyond the timeout), and sends reset requests. It needs only the domain
//! ([`Domain`]: iceoryx2 config, root path, prefix, service names), not a robot config, and
//! builds neither the monitor core nor a config parser.
//!
//! A complete motor-controller loop:
//! ```no_run
//! use faultmon_client::{clock::monotonic_ns, Domain, SafetyClient};
//! use std::time::Duration;
//! # fn command_wheels(_v: f64, _w: f64) {}
//! # fn stop_wheels() {}
//! # fn main() -> Result<(), faultmon_client::IpcError> {
//! let domain = Domain {
//!     iceoryx2_config: Some("/etc/iceoryx2/iceoryx2.toml".into()),
//!     ..Domain::default()
//! };
//! // A state older than 100 ms means the monitor is dead or hung: stop.
//! let mut safety = SafetyClient::open(domain, Duration::from_millis(100))?;
//! loop {
//!     if safety.motion_allowed(monotonic_ns()) {
//!         command_wheels(0.3, 0.0);
//!     } else {
//!         // No state, FAULT, STALE, a dead monitor, a forged or old state: stop.
//!         stop_wheels();
//!     }
//!     std::thread::sleep(Duration::from_millis(10)); // the control cycle
//! }
//! # }
//! ```
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod clock;
mod domain;
pub mod files;
mod latest;
pub mod ports;
mod reset;
mod safety;

pub use domain::{service_prefix_problem, Domain, DEFAULT_SERVICE_PREFIX, OWN_SERVICES};
pub use faultmon_contract as contract;
pub use latest::{
    GyroBiasClient, HeadingClient, Latest, RecorderClient, RosStatusClient, StatusClient,
    TelemetryClient,
};
pub use ports::IpcError;
pub use reset::{request_reset, ResetOutcome};
pub use safety::{describe, judge, SafetyClient, ESTABLISHED_AFTER, FUTURE_TOLERANCE_NS};
