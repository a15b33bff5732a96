//! The lab tools' one error type: every way `sim`, `replay`, `tune`, `calibrate`, `experiment`,
//! `demo` and `soak` can fail, each with its cause kept as the source and its exit code decided
//! here, once (the CLI only prints it and exits).

use faultmon_config::exit::Exit;
use std::path::PathBuf;
use thiserror::Error;

/// Why a lab tool could not do its job.
#[derive(Debug, Error)]
pub enum LabError {
    /// The config file is invalid.
    #[error("invalid config: {0}")]
    Config(#[from] faultmon_config::ConfigError),
    /// A command-line value is out of its range.
    #[error("{flag} {value}: {allowed}")]
    Argument {
        /// The option (`--encoder-hz`, …).
        flag: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// A fault specification (`--fault`, `--inject`) is invalid.
    #[error(transparent)]
    FaultSpec(#[from] crate::fault_spec::FaultSpecError),
    /// A recording cannot be read.
    #[error(transparent)]
    Recording(#[from] crate::recording::RecordingError),
    /// A rosbag2 bag cannot be read or lacks what the mapping names.
    #[error(transparent)]
    Bag(Box<crate::bag::BagError>),
    /// A flight recording cannot be read.
    #[error("{}: {msg}", .path.display())]
    BlackBox {
        /// The file.
        path: PathBuf,
        /// Why.
        msg: String,
    },
    /// A directory holds no recording faultmon can read.
    #[error("{}: no recording (neither encoders.csv nor *_wheels.csv)", .0.display())]
    NoRecording(PathBuf),
    /// `tune` could not propose parameters.
    #[error(transparent)]
    Tune(#[from] TuneError),
    /// `calibrate` found nothing to fit.
    #[error("no four-wheel recording with wheel rates and odometry twist to fit")]
    NothingToFit,
    /// The shared-memory ports of a tool could not be set up or were lost.
    #[error(transparent)]
    Ipc(#[from] faultmon_client::ports::IpcError),
    /// The signal handlers could not be installed.
    #[error("cannot install signal handlers: {0}")]
    Signals(#[source] std::io::Error),
    /// A child process (the tool's own daemon or simulated robot) could not be started.
    #[error("cannot start {program}: {source}")]
    Spawn {
        /// The program.
        program: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A scratch file of the tool (its private domain's config) could not be written.
    #[error("{}: {source}", .path.display())]
    Scratch {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An output file could not be written.
    #[error("{}: {source}", .path.display())]
    Write {
        /// The file or directory.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// One run of the experiment panicked: the tables would silently lose a run.
    #[error("experiment: the run of {case} panicked")]
    RunPanicked {
        /// The case and seed.
        case: String,
    },
    /// The daemon a tool started published no status.
    #[error("no status from the daemon")]
    NoStatus,
}

impl From<crate::bag::BagError> for LabError {
    fn from(e: crate::bag::BagError) -> Self {
        LabError::Bag(Box::new(e))
    }
}

impl LabError {
    /// The exit code of this failure.
    pub fn exit(&self) -> Exit {
        match self {
            LabError::Config(_) | LabError::Argument { .. } | LabError::FaultSpec(_) => Exit::Usage,
            LabError::Recording(_) | LabError::NoRecording(_) => Exit::NoInput,
            LabError::BlackBox { .. } => Exit::DataErr,
            LabError::Bag(e) => match **e {
                crate::bag::BagError::Open { .. } | crate::bag::BagError::NotABag(_) => {
                    Exit::NoInput
                }
                _ => Exit::DataErr,
            },
            LabError::Tune(_) | LabError::NothingToFit => Exit::DataErr,
            LabError::Ipc(e) => faultmon_config::ipc::exit_of(e),
            LabError::Signals(_)
            | LabError::Spawn { .. }
            | LabError::Scratch { .. }
            | LabError::RunPanicked { .. } => Exit::Software,
            LabError::Write { .. } => Exit::CantCreate,
            LabError::Plot(crate::plot::PlotError::Format(_)) => Exit::Usage,
            LabError::Plot(_) => Exit::CantCreate,
            LabError::NoStatus => Exit::NotOk,
        }
    }
}

/// Loads a config for a lab tool.
pub fn load(path: &std::path::Path) -> Result<faultmon_config::Config, LabError> {
    Ok(faultmon_config::Config::from_file(path)?)
}

/// The signal handlers, for a tool that runs until stopped.
pub fn signals() -> Result<faultmon_config::signals::Signals, LabError> {
    faultmon_config::signals::Signals::install().map_err(LabError::Signals)
}

/// Why no parameters could be proposed.
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    /// Not enough normal driving.
    #[error("too little normal driving to tune (fewer than 3 chunks)")]
    TooLittleData,
    /// The proposed values make an invalid config (the data are unlike normal driving).
    #[error("the proposed parameters are not a valid config: {0}")]
    Invalid(#[source] faultmon_config::ConfigError),
}
