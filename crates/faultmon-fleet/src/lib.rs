//! # faultmon-fleet — which robots stopped, why, since when, and their black boxes
//!
//! A robot owner with one robot has `faultmon-top`; an owner with thirty needs to learn, from
//! one place, that robot 17 stopped on a wheel fault twenty minutes ago, and to fetch what its
//! flight recorder saw. This crate carries faultmon's stop receipt to the fleet over zenoh, the
//! distributed engine robot fleets already use (rmw_zenoh), with three commands:
//!
//! - **`run`**, the sidecar on each robot ([`sidecar`]): reads the daemon's services through
//!   `faultmon-client` and publishes under `faultmon/<robot>/` the state ([`report`], JSON
//!   with a published schema), a liveliness token and a queryable of the black boxes
//!   ([`stops`]);
//! - **`view`**, the fleet as a live table ([`view`], over the pure [`board`]);
//! - **`serve`**, the same table as a web page, live over server-sent events, with each
//!   robot's newest black box a click away ([`serve`]);
//! - **`router`**, zenoh's router embedded ([`router`]) for a small site and the tests.
//!
//! [`session`] builds every command's zenoh session from `[fleet]`.
//!
//! ## Never in the safety path
//! The daemon does not link zenoh and does not know the sidecar exists: the sidecar is one
//! more reader of the shared-memory services. Its death, a lost network, a dead router change
//! nothing on the robot. What the fleet sees follows the same promise as the robot: a robot
//! that cannot be heard is UNKNOWN, never OK; a sidecar that cannot believe its daemon says
//! NO_MONITOR.
#![forbid(unsafe_code)]

pub mod board;
pub mod report;
pub mod router;
pub mod serve;
pub mod session;
pub mod sidecar;
pub mod stops;
pub mod view;

use faultmon_config::exit::Exit;

/// Why a command of `faultmon-fleet` stopped.
#[derive(Debug, thiserror::Error)]
pub enum FleetError {
    /// The config file is invalid.
    #[error("invalid config: {0}")]
    ConfigFile(#[from] faultmon_config::ConfigError),
    /// The config cannot make a zenoh session (names the key).
    #[error("{0}")]
    Config(String),
    /// zenoh refused (a session, a declaration).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The daemon's services could not be opened or read.
    #[error(transparent)]
    Ipc(#[from] faultmon_client::IpcError),
    /// The signal handlers could not be installed.
    #[error("signal handlers: {0}")]
    Signals(#[source] std::io::Error),
}

impl From<&FleetError> for Exit {
    fn from(e: &FleetError) -> Exit {
        match e {
            FleetError::ConfigFile(_) | FleetError::Config(_) => Exit::Usage,
            FleetError::Zenoh(_) => Exit::Unavailable,
            FleetError::Ipc(e) => faultmon_config::ipc::exit_of(e),
            FleetError::Signals(_) => Exit::Software,
        }
    }
}

/// The wall clock (UNIX ms): what a fleet's people read. Only the fleet's documents carry it;
/// nothing on the robot decides by it.
pub fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as u64)
}
