//! Why the adapter stopped, each with the exit code an operator (or systemd) sees.

use faultmon_config::exit::Exit;
use thiserror::Error;

/// Why `faultmon-ros` could not start or had to stop.
#[derive(Debug, Error)]
pub enum AdapterError {
    /// The config file.
    #[error("invalid config: {0}")]
    Config(#[from] faultmon_config::ConfigError),
    /// The daemon's shared-memory domain.
    #[error(transparent)]
    Ipc(#[from] faultmon_client::IpcError),
    /// Joining the ROS 2 graph, or creating a topic, publisher, subscription or service on it.
    #[error("ROS 2: {what}: {message}")]
    Ros {
        /// What was being done.
        what: String,
        /// What the ROS 2 client said.
        message: String,
    },
    /// A name of `[ros]` that ROS 2 refuses.
    #[error("{key}: {name:?} is not a valid ROS 2 name: {message}")]
    Name {
        /// The config key.
        key: &'static str,
        /// The name.
        name: String,
        /// Why.
        message: String,
    },
    /// The adapter no longer hears its own lock: its DDS participant has stopped working (seen
    /// after a SIGSTOP/SIGCONT). Exiting lets systemd start a working one.
    #[error("the adapter's own lock has not been heard back for {silent_s:.1} s: its DDS participant no longer works; exiting so that it is restarted (twist_mux locks on the lock's silence meanwhile)")]
    Deaf {
        /// How long it has not been heard.
        silent_s: f64,
    },
    /// The SROS2 enclave is unusable (or this build has no DDS Security).
    #[error(transparent)]
    Enclave(#[from] crate::security::EnclaveError),
    /// Signals could not be installed.
    #[error("installing signal handlers: {0}")]
    Signals(std::io::Error),
}

impl AdapterError {
    /// The exit code.
    pub fn exit(&self) -> Exit {
        match self {
            AdapterError::Config(_) | AdapterError::Name { .. } | AdapterError::Enclave(_) => {
                Exit::Usage
            }
            AdapterError::Ipc(e) => faultmon_config::ipc::exit_of(e),
            AdapterError::Ros { .. } | AdapterError::Deaf { .. } => Exit::Unavailable,
            AdapterError::Signals(_) => Exit::Software,
        }
    }
}

/// A ROS 2 client error as an [`AdapterError::Ros`].
pub fn ros(what: impl Into<String>, e: impl std::fmt::Debug) -> AdapterError {
    AdapterError::Ros {
        what: what.into(),
        message: format!("{e:?}"),
    }
}
