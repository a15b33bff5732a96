//! `faultmon run`: the long-running monitor on iceoryx2 shared memory.
//!
//! One node; subscribers on the encoder and pose services and their listeners, a listener on
//! the reset service, all attached to one WaitSet together with the heartbeat's deadline (the
//! only timer: the loop wakes on the inputs' notifications and on it) — or, with
//! `daemon.busy_poll`, no WaitSet wait at all: the loop spins on the inputs. Each wake-up (or pass) drains every input into the
//! [`Engine`], publishes a SafetyState when an input was processed, when the state changed, or
//! when the heartbeat is due, and publishes the status service on its own interval.

pub mod domain_guard;
pub mod latch;
pub mod latency;
pub mod notify;
pub mod persist;
mod ports;
pub mod realtime;
pub mod recorder;
mod serve;

use ports::{cleanup_dead_nodes, open_ports, Wakers};
use serve::Running;

use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self as shm, IpcError};
use faultmon_config::exit::Exit;
use faultmon_config::signals::Signals;
use faultmon_config::{Config, ConfigError};
use faultmon_contract::SafetyState;
use faultmon_engine::Engine;
use iceoryx2::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Duration;
use thiserror::Error;

/// Why the daemon stopped with an error.
#[derive(Debug, Error)]
pub enum DaemonError {
    /// The config file is invalid.
    #[error("invalid config: {0}")]
    Config(#[from] ConfigError),
    /// The shared-memory ports could not be set up or failed.
    #[error("{0}")]
    Ipc(#[from] IpcError),
    /// The WaitSet could not be built or failed.
    #[error("{what}: {source}")]
    WaitSet {
        /// Which step.
        what: &'static str,
        /// iceoryx2's error.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// `realtime.required = true` and an option could not be obtained.
    #[error("realtime.required = true and {} option(s) could not be obtained: {}", .0.len(), join(.0))]
    Realtime(Vec<crate::daemon::realtime::RealtimeError>),
    /// The daemon's own service disappeared from the domain (its files were deleted).
    #[error("the service {0} disappeared from the iceoryx2 domain under the running daemon (its files were deleted): new peers could no longer meet it; stopping (consumers fail safe; a restart recreates the domain)")]
    ServiceGone(String),
    /// The domain's root path disappeared under the running daemon.
    #[error("the iceoryx2 root path {0} was removed under the running daemon: new peers could no longer meet it; stopping (consumers fail safe; a restart recreates the domain)")]
    RootPathGone(String),
}

impl DaemonError {
    /// The process exit code for this error.
    pub fn exit(&self) -> Exit {
        match self {
            DaemonError::Config(_) | DaemonError::Ipc(IpcError::Domain { .. }) => Exit::Usage,
            DaemonError::Ipc(_) | DaemonError::RootPathGone(_) | DaemonError::ServiceGone(_) => {
                Exit::Unavailable
            }
            DaemonError::WaitSet { .. } | DaemonError::Realtime(_) => Exit::Software,
        }
    }
}

/// The failures' messages on one line.
fn join(failures: &[crate::daemon::realtime::RealtimeError]) -> String {
    failures
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}

/// Hooks for the service manager (systemd notify): called from the loop itself.
pub trait Hooks {
    /// Every port exists and the config is valid.
    fn ready(&mut self, _state: &SafetyState) {}
    /// The loop completed a wake-up and published what was due.
    fn progress(&mut self, _state: &SafetyState, _now_ns: u64) {}
    /// The daemon is stopping.
    fn stopping(&mut self) {}
}

/// What the daemon needs to start.
pub struct RunOptions {
    /// The config file (re-read on SIGHUP).
    pub config_path: PathBuf,
}

fn internal(what: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> DaemonError {
    DaemonError::WaitSet {
        what,
        source: Box::new(e),
    }
}

/// Runs the daemon until SIGTERM/SIGINT (or `signals.request_stop()`).
pub fn run(opts: &RunOptions, signals: &Signals, hooks: &mut dyn Hooks) -> Result<(), DaemonError> {
    let cfg = Config::from_file(&opts.config_path)?;
    let state_file = checked_state_file(&cfg)?;
    let domain = faultmon_config::ipc::domain_config(&cfg.daemon)?;
    let dead = cleanup_dead_nodes(&domain);
    let node = shm::node(&domain, &cfg.daemon.domain.node_name)?;
    let ports = open_ports(&node, &cfg)?;
    log_started(opts, &cfg, &domain, dead);
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| internal("create WaitSet", e))?;
    let attached = Attached::new(
        &waitset,
        &ports,
        Duration::from_nanos(cfg.daemon.heartbeat_ns),
    )?;
    apply_realtime(&cfg.realtime)?;
    let start_ns = monotonic_ns();
    let recorder = start_recorder(&cfg, start_ns)?;
    let daemon = cfg.daemon.clone();
    let mut engine = Engine::new(cfg, start_ns);
    restore_latch(state_file.as_deref(), &mut engine);
    let persister = state_file
        .map(crate::daemon::persist::Persister::start)
        .transpose()
        .map_err(|e| internal("start the state file's thread", e))?;
    let guard = start_domain_guard(&domain, &daemon)?;
    let mut run = Running {
        ports: &ports,
        node: &node,
        waitset: &waitset,
        wakers: attached.wakers(),
        persister,
        guard,
        recorder,
    };
    let result = run.serve(opts, signals, hooks, &mut engine);
    // Every exit of the loop, error or not, ends here: tell systemd, publish the last state.
    hooks.stopping();
    shut_down(&mut run, &mut engine);
    // Ports, WaitSet and node are dropped on return: every shared-memory resource is released.
    result
}

/// The latch's file (`daemon.state_file`, else `$STATE_DIRECTORY/latch`, else none), its
/// directory checked before anything starts.
fn checked_state_file(cfg: &Config) -> Result<Option<PathBuf>, DaemonError> {
    let state_file = crate::daemon::latch::resolve(
        cfg.daemon.state_file.as_deref(),
        std::env::var("STATE_DIRECTORY").ok().as_deref(),
    );
    if let Some(p) = &state_file {
        let key = if cfg.daemon.state_file.is_some() {
            "daemon.state_file"
        } else {
            "daemon.state_file ($STATE_DIRECTORY/latch)"
        };
        crate::daemon::latch::check_location(p, key)?;
    }
    Ok(state_file)
}

fn log_started(opts: &RunOptions, cfg: &Config, domain: &iceoryx2::config::Config, dead: usize) {
    let d = &cfg.daemon;
    tracing::info!(
        config = %opts.config_path.display(),
        root_path = %domain.global.root_path(),
        prefix = %domain.global.prefix,
        encoders = %d.domain.encoder_service,
        pose = %d.domain.pose_service,
        imu = cfg.imu.as_ref().map_or("none", |i| i.service.as_str()),
        safety = %d.domain.safety_service(),
        wheels = cfg.kinematics.wheel_count(),
        busy_poll = d.busy_poll,
        dead_nodes_cleaned = dead,
        "faultmon started"
    );
}

/// The WaitSet's attachments: each input's listener, the reset's, and the heartbeat's deadline.
/// Held for the loop's life (dropping one detaches it).
struct Attached<'w, 'p> {
    encoders: WaitSetGuard<'w, 'p, ipc::Service>,
    pose: WaitSetGuard<'w, 'p, ipc::Service>,
    imu: Option<WaitSetGuard<'w, 'p, ipc::Service>>,
    reset: WaitSetGuard<'w, 'p, ipc::Service>,
    tick: WaitSetGuard<'w, 'static, ipc::Service>,
}

impl<'w, 'p> Attached<'w, 'p> {
    fn new(
        waitset: &'w WaitSet<ipc::Service>,
        ports: &'p ports::Ports,
        tick: Duration,
    ) -> Result<Self, DaemonError> {
        let imu = match &ports.imu {
            Some(imu) => Some(
                waitset
                    .attach_notification(&imu.listener)
                    .map_err(|e| internal("attach imu", e))?,
            ),
            None => None,
        };
        Ok(Attached {
            encoders: waitset
                .attach_notification(&ports.encoders.listener)
                .map_err(|e| internal("attach encoders", e))?,
            pose: waitset
                .attach_notification(&ports.pose.listener)
                .map_err(|e| internal("attach pose", e))?,
            imu,
            reset: waitset
                .attach_notification(&ports.reset.listener)
                .map_err(|e| internal("attach reset", e))?,
            tick: waitset
                .attach_interval(tick)
                .map_err(|e| internal("attach interval", e))?,
        })
    }

    fn wakers(&self) -> Wakers {
        Wakers {
            encoders: WaitSetAttachmentId::from_guard(&self.encoders),
            pose: WaitSetAttachmentId::from_guard(&self.pose),
            imu: self.imu.as_ref().map(WaitSetAttachmentId::from_guard),
            reset: WaitSetAttachmentId::from_guard(&self.reset),
            tick: WaitSetAttachmentId::from_guard(&self.tick),
        }
    }
}

/// `[realtime]` as far as the system grants it: each option not obtained is a warning, or (with
/// `realtime.required`) the reason not to start.
fn apply_realtime(rt: &faultmon_config::raw::RawRealtime) -> Result<(), DaemonError> {
    let failures = crate::daemon::realtime::apply(rt);
    for f in &failures {
        tracing::warn!("real-time option not obtained: {f}");
    }
    if rt.required && !failures.is_empty() {
        return Err(DaemonError::Realtime(failures));
    }
    Ok(())
}

/// The thread that stops the daemon when its own services' files or the domain's root vanish.
fn start_domain_guard(
    domain: &iceoryx2::config::Config,
    d: &faultmon_config::DaemonConfig,
) -> Result<crate::daemon::domain_guard::DomainGuard, DaemonError> {
    crate::daemon::domain_guard::DomainGuard::start(
        domain.clone(),
        PathBuf::from(domain.global.root_path().to_string()),
        PathBuf::from(domain.global.service_dir().to_string()),
        [
            d.domain.safety_service(),
            d.domain.status_service(),
            d.domain.telemetry_service(),
            d.domain.recorder_service(),
            d.domain.heading_service(),
            d.domain.gyro_bias_service(),
        ]
        .to_vec(),
        Duration::from_nanos(d.status_ns),
    )
    .map_err(|e| internal("start the domain's guard thread", e))
}

/// The loop's end, whatever ended it: the shutdown state published, the latch verified once more
/// (a deleted file is rewritten now), open recording windows closed and written, each within the
/// stop budget systemd gives.
fn shut_down(run: &mut Running<'_>, engine: &mut Engine) {
    let now = monotonic_ns();
    let last = engine.shutdown_state(now);
    let sent = run.ports.safety.send(last);
    tracing::info!(
        state = faultmon_contract::state::name(last.state),
        cause = %faultmon_contract::cause::names(last.cause, "|"),
        published = sent.is_ok(),
        "faultmon stopping: published the shutdown state, releasing shared memory"
    );
    if let Some(p) = run.persister.take() {
        p.finish(
            engine.persisted_cause(),
            engine.latch_record(),
            Duration::from_secs(2),
        );
    }
    if let Some(rec) = run.recorder.take() {
        rec.finish(now, &engine.counters(), Duration::from_secs(2));
    }
}

/// The flight recorder, when `[recorder]` enables it and it has a directory: the configured
/// one, else `recordings` in systemd's `$STATE_DIRECTORY`.
fn start_recorder(
    cfg: &Config,
    start_ns: u64,
) -> Result<Option<crate::daemon::recorder::Recorder>, DaemonError> {
    let r = &cfg.recorder;
    if !r.enabled {
        return Ok(None);
    }
    let Some(dir) = r.resolved_directory() else {
        tracing::warn!("recorder.enabled = true but recorder.directory is empty and $STATE_DIRECTORY is unset: the flight recorder is off");
        return Ok(None);
    };
    tracing::info!(
        directory = %dir.display(),
        pre_s = r.pre_ns as f64 * 1e-9,
        post_s = r.post_ns as f64 * 1e-9,
        "flight recorder on"
    );
    crate::daemon::recorder::Recorder::start(cfg, dir, start_ns)
        .map(Some)
        .map_err(|e| internal("start the flight recorder", e))
}

/// Reads the persisted latch at start.
fn restore_latch(path: Option<&Path>, engine: &mut Engine) {
    use crate::daemon::latch::Loaded;
    let Some(path) = path else {
        tracing::warn!("no daemon.state_file and no $STATE_DIRECTORY: a latched FAULT will not survive a restart of the daemon");
        return;
    };
    match crate::daemon::latch::load(path) {
        Loaded::Absent => {}
        Loaded::Latched { cause, detail } => {
            tracing::error!(state_file = %path.display(), "a FAULT was latched before this start ({detail}); starting in FAULT until a reset");
            engine.restore_latch(Some(cause));
        }
        Loaded::Unreadable(why) => {
            tracing::error!(state_file = %path.display(), "the state file cannot be read ({why}); starting in FAULT until a reset");
            engine.restore_latch(None);
        }
    }
}
