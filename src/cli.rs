//! Command-line interface: parses arguments and dispatches to the library. Errors become one
//! clear line on stderr and a distinct exit code: 64 for a bad config or usage (systemd's
//! `RestartPreventExitStatus=64`), 69 when the shared-memory ports cannot be set up, 70 for an
//! internal failure, 1 for "not OK" answers of `watch --once` and `reset`.

use crate::client::{request_reset, ResetOutcome, SafetyClient};
use crate::config::{Config, EXIT_CONFIG};
use crate::contract::{cause, state, SafetyState};
use crate::daemon::{self, RunOptions, EXIT_IPC};
use crate::engine::state_name;
use crate::mock::{self, SimOptions, Streams};
use crate::signals::Signals;
use crate::sim::SimParams;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// faultmon: stops a mobile robot when its wheel odometry and its localization disagree.
#[derive(Debug, Parser)]
#[command(name = "faultmon", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Streams `faultmon sim` publishes.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StreamArg {
    /// Encoders and pose.
    Both,
    /// Encoders only.
    Encoders,
    /// Pose only.
    Pose,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Validate a config file and print the effective config (exit 64 if invalid).
    CheckConfig {
        /// The TOML config file.
        file: PathBuf,
    },
    /// Run the monitor daemon on the config's shared-memory services.
    Run {
        /// The TOML config file (re-read on SIGHUP).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
    },
    /// Publish a simulated robot's encoders and poses in real time (mock publishers).
    Sim {
        /// The TOML config file (robot geometry, services).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// Simulator seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Inject a fault: scale:WHEEL:EPS@S, stuck:WHEEL@S, collision@S, jump:DX_M@S, drift:RATE@S, freeze@S
        /// (onset S in seconds from the epoch; WHEEL an index or a name). Repeatable.
        #[arg(long)]
        fault: Vec<String>,
        /// Simulated time zero (CLOCK_MONOTONIC ns), shared by cooperating sim processes.
        #[arg(long)]
        epoch_ns: Option<u64>,
        /// Stop after this many seconds from the epoch.
        #[arg(long)]
        duration: Option<f64>,
        /// Which streams to publish.
        #[arg(long, value_enum, default_value = "both")]
        streams: StreamArg,
        /// Never notify after sending (the daemon must poll).
        #[arg(long)]
        no_notify: bool,
        /// Encoder rate (Hz).
        #[arg(long, default_value_t = 100.0)]
        encoder_hz: f64,
        /// Pose rate (Hz).
        #[arg(long, default_value_t = 10.0)]
        pose_hz: f64,
    },
    /// Print every safety-state transition (reference consumer).
    Watch {
        /// The TOML config file (services).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// A state older than this means the monitor is dead (ms).
        #[arg(long, default_value_t = 100)]
        timeout_ms: u64,
        /// Print the current state once and exit: 0 when motion is allowed, 1 otherwise.
        #[arg(long)]
        once: bool,
        /// Stop after this many seconds.
        #[arg(long)]
        duration: Option<f64>,
    },
    /// Ask the daemon to release a latched fault; waits until it confirms.
    Reset {
        /// The TOML config file (services).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// How long to wait for the confirmation (ms).
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Install the binary, the systemd unit, sysusers and tmpfiles files and the configs under a
    /// root (default /), or remove them.
    InstallUnit {
        /// Install under this root instead of / (staging, packaging).
        #[arg(long, default_value = "/")]
        root: PathBuf,
        /// Remove the installed files instead (configs are kept unless --purge).
        #[arg(long)]
        uninstall: bool,
        /// With --uninstall: remove the configs too.
        #[arg(long)]
        purge: bool,
    },
    /// The daemon and a simulated robot together, on a private shared-memory domain: watch the
    /// state change when a fault is injected.
    Demo {
        /// The TOML config file.
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// The fault to inject (see `sim --fault`).
        #[arg(long, default_value = "scale:1:-0.3@15")]
        fault: String,
        /// Seconds to run.
        #[arg(long, default_value_t = 30.0)]
        duration: f64,
    },
}

fn fail(code: u8, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("faultmon: {msg}");
    ExitCode::from(code)
}

fn load(path: &Path) -> Result<Config, ExitCode> {
    Config::from_file(path).map_err(|e| fail(EXIT_CONFIG, format!("invalid config: {e}")))
}

/// Entry point used by the binary.
pub fn main() -> ExitCode {
    crate::signals::die_with_parent_if_asked();
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(code) | Err(code) => code,
    }
}

fn run(cmd: Command) -> Result<ExitCode, ExitCode> {
    match cmd {
        Command::CheckConfig { file } => {
            let cfg = load(&file)?;
            print!("{}", cfg.to_effective_toml());
            Ok(ExitCode::SUCCESS)
        }
        Command::Run { config } => {
            crate::logging::init();
            let signals = Signals::install()
                .map_err(|e| fail(70, format!("cannot install signal handlers: {e}")))?;
            let opts = RunOptions {
                config_path: config,
            };
            let mut hooks = crate::notify::SystemdHooks::from_env();
            match daemon::run(&opts, &signals, &mut hooks) {
                Ok(()) => Ok(ExitCode::SUCCESS),
                Err(e) => {
                    tracing::error!("{e}");
                    Err(fail(e.exit_code(), e))
                }
            }
        }
        Command::Sim {
            config,
            seed,
            fault,
            epoch_ns,
            duration,
            streams,
            no_notify,
            encoder_hz,
            pose_hz,
        } => {
            crate::logging::init();
            let cfg = load(&config)?;
            let mut faults = Vec::new();
            for f in &fault {
                faults.push(
                    mock::parse_fault(f, cfg.kinematics.names())
                        .map_err(|e| fail(EXIT_CONFIG, e))?,
                );
            }
            for (name, v) in [("--encoder-hz", encoder_hz), ("--pose-hz", pose_hz)] {
                if !(v.is_finite() && v > 0.0 && v <= 100_000.0) {
                    return Err(fail(
                        EXIT_CONFIG,
                        format!("{name} {v}: must be > 0 and ≤ 100000"),
                    ));
                }
            }
            let signals = Signals::install()
                .map_err(|e| fail(70, format!("cannot install signal handlers: {e}")))?;
            let opts = SimOptions {
                params: SimParams {
                    seed,
                    encoder_hz,
                    pose_hz,
                    ..SimParams::default()
                },
                faults,
                epoch_ns,
                duration_s: duration,
                streams: match streams {
                    StreamArg::Both => Streams::Both,
                    StreamArg::Encoders => Streams::Encoders,
                    StreamArg::Pose => Streams::Pose,
                },
                notify: !no_notify,
            };
            tracing::info!(seed, faults = ?opts.faults, "simulated robot publishing");
            let r = mock::run(&cfg, &opts, &signals).map_err(|e| fail(EXIT_IPC, e))?;
            tracing::info!(
                encoders = r.encoders,
                poses = r.poses,
                "simulated robot stopped"
            );
            Ok(ExitCode::SUCCESS)
        }
        Command::Watch {
            config,
            timeout_ms,
            once,
            duration,
        } => {
            let cfg = load(&config)?;
            let signals = Signals::install()
                .map_err(|e| fail(70, format!("cannot install signal handlers: {e}")))?;
            watch(
                &cfg,
                Duration::from_millis(timeout_ms),
                once,
                duration,
                &signals,
            )
        }
        Command::Reset { config, timeout_ms } => {
            let cfg = load(&config)?;
            match request_reset(&cfg, Duration::from_millis(timeout_ms)).map_err(|e| fail(EXIT_IPC, e))? {
                ResetOutcome::Confirmed(s) => {
                    println!("reset confirmed by the daemon; state now {}", describe(&s));
                    Ok(ExitCode::SUCCESS)
                }
                ResetOutcome::Unconfirmed => Err(fail(1, format!("no daemon confirmed the reset within {timeout_ms} ms (is faultmon running on this domain? old or repeated requests are ignored)"))),
            }
        }
        Command::Demo {
            config,
            fault,
            duration,
        } => demo(&config, &fault, duration),
        Command::InstallUnit {
            root,
            uninstall,
            purge,
        } => {
            let r = if uninstall {
                crate::install::uninstall(&root, purge)
            } else {
                let exe = std::env::current_exe().map_err(|e| fail(70, e))?;
                crate::install::install(&root, &exe)
            };
            let lines = r.map_err(|e| fail(73, e))?;
            for l in &lines {
                println!("{l}");
            }
            if !uninstall && root == Path::new("/") {
                println!("next: systemd-sysusers && systemd-tmpfiles --create && systemctl daemon-reload && systemctl enable --now faultmon");
                println!("      edit /etc/faultmon/faultmon.toml for this robot first (geometry, thresholds): see README, \"Run it on a robot\"");
            } else if uninstall && root == Path::new("/") {
                println!("next: systemctl disable --now faultmon (before), systemctl daemon-reload (after)");
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// One line for a state.
pub fn describe(s: &SafetyState) -> String {
    let mut bits = Vec::new();
    for (b, n) in [
        (cause::FAULT_X, "x"),
        (cause::FAULT_Y, "y"),
        (cause::FAULT_THETA, "theta"),
        (cause::FAULT_WHEEL, "wheel"),
        (cause::ENCODERS_STALE, "encoders-stale"),
        (cause::POSE_STALE, "pose-stale"),
        (cause::INVALID_INPUT, "invalid-input"),
        (cause::RESET_ACK, "reset-ack"),
        (cause::SHUTDOWN, "shutdown"),
    ] {
        if s.cause & b != 0 {
            bits.push(n);
        }
    }
    format!(
        "{} cause=[{}] min_probability={:.3e} seq={}",
        state_name(s.state),
        bits.join(","),
        s.min_probability,
        s.seq
    )
}

fn watch(
    cfg: &Config,
    timeout: Duration,
    once: bool,
    duration: Option<f64>,
    signals: &Signals,
) -> Result<ExitCode, ExitCode> {
    let mut client = SafetyClient::open(cfg, timeout).map_err(|e| fail(EXIT_IPC, e))?;
    let start = crate::clock::monotonic_ns();
    let end = duration.map(|d| start + (d * 1e9) as u64);
    let mut last: Option<(u32, u32)> = None;
    let mut dead_reported = false;
    loop {
        let s = client
            .wait(Duration::from_millis(20))
            .map_err(|e| fail(EXIT_IPC, e))?;
        let now = crate::clock::monotonic_ns();
        let alive = s.is_some_and(|s| now.saturating_sub(s.stamp_ns) <= timeout.as_nanos() as u64);
        if once {
            if s.is_some() || now - start > timeout.as_nanos() as u64 * 3 {
                return match s {
                    Some(s) if alive => {
                        println!("{}", describe(&s));
                        Ok(if s.state == state::OK {
                            ExitCode::SUCCESS
                        } else {
                            ExitCode::from(1)
                        })
                    }
                    _ => {
                        println!("NO MONITOR: no fresh safety state (motion not allowed)");
                        Ok(ExitCode::from(1))
                    }
                };
            }
            continue;
        }
        match s {
            Some(s) if alive => {
                let essence = (s.state, s.cause & !cause::RESET_ACK);
                if last != Some(essence) || dead_reported {
                    println!("{:>9.3} s  {}", (now - start) as f64 * 1e-9, describe(&s));
                    last = Some(essence);
                    dead_reported = false;
                }
            }
            _ => {
                if !dead_reported && now - start > timeout.as_nanos() as u64 {
                    println!(
                        "{:>9.3} s  NO MONITOR: no safety state for {} ms (motion not allowed)",
                        (now - start) as f64 * 1e-9,
                        timeout.as_millis()
                    );
                    dead_reported = true;
                }
            }
        }
        if signals.stop_requested() || end.is_some_and(|e| now >= e) {
            return Ok(ExitCode::SUCCESS);
        }
    }
}

/// A child process that is killed when dropped.
struct Child(std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let pid = rustix::process::Pid::from_raw(self.0.id() as i32);
            if let Some(pid) = pid {
                let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
            }
            for _ in 0..100 {
                if let Ok(Some(_)) = self.0.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn demo(config: &Path, fault: &str, duration: f64) -> Result<ExitCode, ExitCode> {
    let cfg = load(config)?;
    mock::parse_fault(fault, cfg.kinematics.names()).map_err(|e| fail(EXIT_CONFIG, e))?;
    // A private domain, so the demo never meets a real robot's services.
    let mut raw = cfg.raw.clone();
    raw.daemon.iceoryx2_prefix = Some(format!("faultmon_demo_{}_", std::process::id()));
    let dir = std::env::temp_dir().join(format!("faultmon-demo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| fail(70, format!("{}: {e}", dir.display())))?;
    let demo_cfg = dir.join("faultmon.toml");
    let text = toml::to_string(&raw).map_err(|e| fail(70, e))?;
    std::fs::write(&demo_cfg, text)
        .map_err(|e| fail(70, format!("{}: {e}", demo_cfg.display())))?;
    let cfg = load(&demo_cfg)?;
    let exe = std::env::current_exe().map_err(|e| fail(70, e))?;
    let spawn = |args: &[&str]| -> Result<Child, ExitCode> {
        std::process::Command::new(&exe)
            .args(args)
            .env("FAULTMON_DIE_WITH_PARENT", "1")
            .spawn()
            .map(Child)
            .map_err(|e| fail(70, format!("cannot start {}: {e}", exe.display())))
    };
    let cfg_arg = demo_cfg.to_string_lossy().to_string();
    println!("faultmon demo: daemon + simulated CoBot on a private shared-memory domain; fault {fault}; {duration} s");
    println!("(the daemon logs on stderr; the lines below are what a motor controller would read)");
    let _daemon = spawn(&["run", "--config", &cfg_arg])?;
    let _sim = spawn(&[
        "sim",
        "--config",
        &cfg_arg,
        "--fault",
        fault,
        "--duration",
        &format!("{duration}"),
    ])?;
    let signals =
        Signals::install().map_err(|e| fail(70, format!("cannot install signal handlers: {e}")))?;
    let r = watch(
        &cfg,
        Duration::from_millis(100),
        false,
        Some(duration),
        &signals,
    );
    println!("faultmon demo: done (a latched FAULT stays until `faultmon reset`; the simulated fault never heals, so the monitor would find it again)");
    let _ = std::fs::remove_dir_all(&dir);
    r
}
