//! Command-line interface: parses arguments and dispatches to the library. Errors become one
//! clear line on stderr and a distinct exit code: 64 for a bad config or usage (systemd's
//! `RestartPreventExitStatus=64`), 69 when the shared-memory ports cannot be set up, 70 for an
//! internal failure, 1 for "not OK" answers of `watch --once` and `reset`.

use crate::client::{request_reset, ResetOutcome, SafetyClient};
use crate::config::Config;
use crate::contract::{cause, state, SafetyState};
use crate::daemon::signals::Signals;
use crate::daemon::{self, RunOptions};
use crate::exit::Exit;
use crate::lab::mock::{self, SimOptions, Streams};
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
        /// Simulated seconds per wall-clock second (the soak runs at 10).
        #[arg(long, default_value_t = 1.0)]
        time_scale: f64,
        /// Publish this many interpolated encoder samples per simulated one (a consistent flood).
        #[arg(long, default_value_t = 1)]
        oversample: u32,
        /// Instead of publishing, write `--duration` simulated seconds as a faultmon-CSV recording
        /// into this directory (as fast as the machine goes; for `replay` and `tune`).
        #[arg(long)]
        record: Option<PathBuf>,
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
    /// Replay recorded sessions through the monitor core and print the verdicts over time.
    Replay {
        /// The config (geometry, thresholds).
        #[arg(long, short, default_value = "config/examples/rb-kairos.toml")]
        config: PathBuf,
        /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
        #[arg(long, default_value = "../shared/data/rb-kairos")]
        data: PathBuf,
        /// Session name (RB-Kairos); repeatable; default: every session in the directory.
        #[arg(long)]
        session: Vec<String>,
        /// Inject a fault: scale:WHEEL:EPS@FRACTION or freeze@FRACTION (onset as a fraction of the session).
        #[arg(long)]
        inject: Option<String>,
        /// Extra localization lag (s) added to the recording delay when mapping pose times.
        #[arg(long, default_value_t = 0.0)]
        pose_lag_s: f64,
        /// Print a summary line every this many seconds.
        #[arg(long, default_value_t = 5.0)]
        every: f64,
    },
    /// Measure detection on the simulated robot (the paper's Figure 3 and more) and on real
    /// recordings with injected faults; print the tables, write the figure.
    Experiment {
        /// Config of the simulated robot (CoBot omni4 by default).
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// Runs (seeds) per case.
        #[arg(long, default_value_t = 10)]
        runs: u64,
        /// Simulated hours of normal driving for the false-alarm count.
        #[arg(long, default_value_t = 100.0)]
        fa_hours: f64,
        /// Onset of the "long history" cases (s).
        #[arg(long, default_value_t = 3600.0)]
        long_onset_s: f64,
        /// Seconds after the onset before a run counts as a miss.
        #[arg(long, default_value_t = 1800.0)]
        after_s: f64,
        /// Real recordings for the injection study (skipped, with a message, when absent).
        #[arg(long, default_value = "../shared/data/rb-kairos")]
        real: PathBuf,
        /// Config for the real recordings.
        #[arg(long, default_value = "config/examples/rb-kairos.toml")]
        real_config: PathBuf,
        /// Where to write the Figure 3 SVG.
        #[arg(long, default_value = "target/figure3.svg")]
        svg: PathBuf,
    },
    /// Propose detector parameters from recordings of normal driving (prints a config section).
    Tune {
        /// The base config (geometry, alignment; detector values are replaced).
        #[arg(long, short, default_value = "config/examples/rb-kairos.toml")]
        config: PathBuf,
        /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
        #[arg(long, default_value = "../shared/data/rb-kairos")]
        data: PathBuf,
        /// Session names; default: all.
        #[arg(long)]
        session: Vec<String>,
        /// Target false alarms per hour of driving.
        #[arg(long, default_value_t = 0.01)]
        false_alarms_per_hour: f64,
        /// Also check each session with parameters tuned on the others (leave one session out).
        #[arg(long)]
        holdout: bool,
    },
    /// Fit a mecanum base's wheel geometry from recordings with odometry (RB-Kairos layout).
    Calibrate {
        /// A directory of RB-Kairos sessions.
        #[arg(long, default_value = "../shared/data/rb-kairos")]
        data: PathBuf,
    },
    /// The far end of the latency benchmark (benches/e2e.rs); not for robots.
    #[command(hide = true)]
    BenchPeer {
        /// The config (domain).
        #[arg(long, short)]
        config: PathBuf,
        /// `hop` (raw 64-byte payload) or `safety` (SafetyState).
        #[arg(long)]
        mode: String,
        /// Service to subscribe to.
        #[arg(long)]
        service: String,
        /// Latencies to collect.
        #[arg(long)]
        count: usize,
        /// Give up after this many seconds.
        #[arg(long, default_value_t = 600.0)]
        timeout_s: f64,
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
    /// Run the daemon with the simulated robot faster than real time and report observations,
    /// losses, false alarms, latency and memory (not part of the test suite).
    Soak {
        /// The TOML config file.
        #[arg(long, short, default_value = "config/faultmon.toml")]
        config: PathBuf,
        /// Wall-clock minutes.
        #[arg(long, default_value_t = 10.0)]
        minutes: f64,
        /// Simulated seconds per wall-clock second.
        #[arg(long, default_value_t = 10.0)]
        speed: f64,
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

fn fail(code: Exit, msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("faultmon: {msg}");
    code.into()
}

fn load(path: &Path) -> Result<Config, ExitCode> {
    Config::from_file(path).map_err(|e| fail(Exit::Usage, format!("invalid config: {e}")))
}

/// Entry point used by the binary.
pub fn main() -> ExitCode {
    crate::daemon::signals::die_with_parent_if_asked();
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(code) | Err(code) => code,
    }
}

fn run(cmd: Command) -> Result<ExitCode, ExitCode> {
    match cmd {
        Command::CheckConfig { file } => {
            let cfg = load(&file)?;
            // Exactly what `run` checks before it touches shared memory.
            crate::shm::domain_config(&cfg.daemon)
                .map_err(|e| fail(Exit::Usage, format!("invalid config: {e}")))?;
            print!("{}", cfg.to_effective_toml());
            Ok(Exit::Success.into())
        }
        Command::Run { config } => {
            crate::logging::init();
            let signals = Signals::install().map_err(|e| {
                fail(
                    Exit::Software,
                    format!("cannot install signal handlers: {e}"),
                )
            })?;
            let opts = RunOptions {
                config_path: config,
            };
            let mut hooks = crate::daemon::notify::SystemdHooks::from_env();
            match daemon::run(&opts, &signals, &mut hooks) {
                Ok(()) => Ok(Exit::Success.into()),
                Err(e) => {
                    tracing::error!("{e}");
                    Err(fail(e.exit(), e))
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
            time_scale,
            oversample,
            record,
        } => {
            crate::logging::init();
            let cfg = load(&config)?;
            let mut faults = Vec::new();
            for f in &fault {
                faults.push(
                    mock::parse_fault(f, cfg.kinematics.names())
                        .map_err(|e| fail(Exit::Usage, e))?,
                );
            }
            for (name, v) in [("--encoder-hz", encoder_hz), ("--pose-hz", pose_hz)] {
                if !(v.is_finite() && v > 0.0 && v <= 100_000.0) {
                    return Err(fail(
                        Exit::Usage,
                        format!("{name} {v}: must be > 0 and ≤ 100000"),
                    ));
                }
            }
            let signals = Signals::install().map_err(|e| {
                fail(
                    Exit::Software,
                    format!("cannot install signal handlers: {e}"),
                )
            })?;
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
                time_scale,
                oversample,
            };
            if let Some(dir) = record {
                let secs = duration.unwrap_or(3600.0);
                let rec = mock::record(&cfg, &opts.params, &opts.faults, secs);
                crate::lab::recording::write_faultmon(&rec, &dir)
                    .map_err(|e| fail(Exit::CantCreate, format!("{}: {e}", dir.display())))?;
                println!(
                    "recorded {secs} s: {} encoder samples, {} poses in {}",
                    rec.encoders.len(),
                    rec.poses.len(),
                    dir.display()
                );
                return Ok(Exit::Success.into());
            }
            tracing::info!(seed, faults = ?opts.faults, "simulated robot publishing");
            let r = mock::run(&cfg, &opts, &signals).map_err(|e| fail(Exit::Unavailable, e))?;
            tracing::info!(
                encoders = r.encoders,
                poses = r.poses,
                "simulated robot stopped"
            );
            Ok(Exit::Success.into())
        }
        Command::Watch {
            config,
            timeout_ms,
            once,
            duration,
        } => {
            let cfg = load(&config)?;
            let signals = Signals::install().map_err(|e| {
                fail(
                    Exit::Software,
                    format!("cannot install signal handlers: {e}"),
                )
            })?;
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
            match request_reset(&cfg, Duration::from_millis(timeout_ms)).map_err(|e| fail(Exit::Unavailable, e))? {
                ResetOutcome::Confirmed(s) => {
                    println!("reset confirmed by the daemon; state now {}", describe(&s));
                    Ok(Exit::Success.into())
                }
                ResetOutcome::Unconfirmed => Err(fail(Exit::NotOk, format!("no daemon confirmed the reset within {timeout_ms} ms (is faultmon running on this domain? old or repeated requests are ignored)"))),
            }
        }
        Command::Demo {
            config,
            fault,
            duration,
        } => demo(&config, &fault, duration),
        Command::Replay {
            config,
            data,
            session,
            inject,
            pose_lag_s,
            every,
        } => {
            let cfg = load(&config)?;
            let recs = crate::lab::replay::load_recordings(&data, &session, pose_lag_s)
                .map_err(|e| fail(Exit::NoInput, e))?;
            for rec in &recs {
                let inj = match &inject {
                    Some(spec) => Some(
                        crate::lab::replay::parse_injection(spec, rec, cfg.kinematics.names())
                            .map_err(|e| fail(Exit::Usage, e))?,
                    ),
                    None => None,
                };
                let rec = inj
                    .as_ref()
                    .map_or_else(|| rec.clone(), |i| crate::lab::replay::inject(rec, i));
                let result = crate::lab::replay::replay(&cfg, &rec);
                print!(
                    "{}",
                    crate::lab::replay::report(&cfg, &rec, &result, inj.as_ref(), every)
                );
            }
            Ok(Exit::Success.into())
        }
        Command::Experiment {
            config,
            runs,
            fa_hours,
            long_onset_s,
            after_s,
            real,
            real_config,
            svg,
        } => {
            let cfg = load(&config)?;
            experiment(&cfg, runs, fa_hours, long_onset_s, after_s, &svg)?;
            if real.exists() {
                let rcfg = load(&real_config)?;
                let recs = crate::lab::replay::load_recordings(&real, &[], 0.0)
                    .map_err(|e| fail(Exit::NoInput, e))?;
                println!("\n### Real RB-Kairos sessions ({} sessions; onsets at 25 % and 50 %; config {})\n", recs.len(), real_config.display());
                println!("| injected | trials | detected | median delay | slowest | right wheel named | wrong wheel named | wheel travel to detection: median / slowest |");
                println!("|---|---|---|---|---|---|---|---|");
                for r in crate::lab::experiment::real_injection_study(
                    &rcfg,
                    &recs,
                    &[-0.2, -0.4, 0.2],
                    &[0.25, 0.5],
                ) {
                    println!(
                        "| {} | {} | {} ({:.0} %) | {:.1} s | {:.1} s | {} | {} | {:.2} m, {:.2} rad / {:.2} m, {:.2} rad |",
                        r.label,
                        r.trials,
                        r.detected,
                        100.0 * r.detected as f64 / r.trials.max(1) as f64,
                        r.median_s,
                        r.max_s,
                        r.right_wheel,
                        r.wrong_wheel,
                        r.median_travel.0,
                        r.median_travel.1,
                        r.slowest_travel.0,
                        r.slowest_travel.1
                    );
                }
                let quiet = recs
                    .iter()
                    .filter(|r| {
                        crate::lab::replay::replay(&rcfg, r)
                            .verdicts
                            .iter()
                            .all(|v| !v.fault)
                    })
                    .count();
                println!(
                    "\nnormal sessions without a false alarm: {quiet} of {}",
                    recs.len()
                );
            } else {
                println!("\nreal-data study SKIPPED: {} not found", real.display());
            }
            Ok(Exit::Success.into())
        }
        Command::BenchPeer {
            config,
            mode,
            service,
            count,
            timeout_s,
        } => {
            let cfg = load(&config)?;
            crate::benchpeer::run(
                &cfg,
                &mode,
                &service,
                count,
                Duration::from_secs_f64(timeout_s.clamp(0.1, 3600.0)),
            )
            .map_err(|e| fail(Exit::Unavailable, e))?;
            Ok(Exit::Success.into())
        }
        Command::Soak {
            config,
            minutes,
            speed,
        } => soak(&config, minutes, speed),
        Command::Tune {
            config,
            data,
            session,
            false_alarms_per_hour,
            holdout,
        } => {
            let cfg = load(&config)?;
            if !(false_alarms_per_hour.is_finite() && false_alarms_per_hour > 0.0) {
                return Err(fail(Exit::Usage, "--false-alarms-per-hour must be > 0"));
            }
            let recs = crate::lab::replay::load_recordings(&data, &session, 0.0)
                .map_err(|e| fail(Exit::NoInput, e))?;
            let p = crate::lab::tune::propose(&cfg, &recs, false_alarms_per_hour)
                .map_err(|e| fail(Exit::DataErr, e))?;
            println!("# faultmon tune: {} session(s), {:.3} h of normal driving, target {} false alarms/h", recs.len(), p.hours, false_alarms_per_hour);
            println!(
                "# mean x per observation   {:+.3e} {:+.3e} {:+.3e}",
                p.mean[0], p.mean[1], p.mean[2]
            );
            println!(
                "# variance                 {:.3e} {:.3e} {:.3e}",
                p.variance[0], p.variance[1], p.variance[2]
            );
            println!(
                "# long-run variance (10 s) {:.3e} {:.3e} {:.3e}",
                p.long_run_variance[0], p.long_run_variance[1], p.long_run_variance[2]
            );
            println!("# margin to a false alarm (max statistic / threshold; < 1 is quiet):");
            for (name, cu, z) in &p.margins {
                println!("#   {name:<16} CUSUM {cu:.2}   wheel {z:.2}");
            }
            if holdout && recs.len() > 1 {
                println!("# leave one session out (tuned on the others, replayed on it):");
                for (k, held) in recs.iter().enumerate() {
                    let rest: Vec<_> = recs
                        .iter()
                        .enumerate()
                        .filter(|(i, _)| *i != k)
                        .map(|(_, r)| r.clone())
                        .collect();
                    let q = crate::lab::tune::propose(&cfg, &rest, false_alarms_per_hour)
                        .map_err(|e| fail(Exit::DataErr, e))?;
                    let qc = crate::config::Config::validate(q.raw)
                        .map_err(|e| fail(Exit::DataErr, e))?;
                    let r = crate::lab::replay::replay(&qc, held);
                    let faults = r.verdicts.iter().filter(|v| v.fault).count();
                    println!(
                        "#   {:<16} {}",
                        held.name,
                        if faults == 0 {
                            "no false alarm".to_string()
                        } else {
                            format!(
                                "{faults} faulty verdicts (first at {:.1} s)",
                                r.first_fault(0)
                                    .map_or(0.0, |v| (v.observation.t1_ns - r.span_ns.0) as f64
                                        * 1e-9)
                            )
                        }
                    );
                }
            }
            print!("{}", p.detectors_toml());
            Ok(Exit::Success.into())
        }
        Command::Calibrate { data } => {
            let recs = crate::lab::replay::load_recordings(&data, &[], 0.0)
                .map_err(|e| fail(Exit::NoInput, e))?;
            match crate::lab::calibrate::fit_mecanum(&recs) {
                Some(fit) => {
                    print!("{}", fit.config_section());
                    Ok(Exit::Success.into())
                }
                None => Err(fail(
                    Exit::DataErr,
                    "no four-wheel recording with wheel rates and odometry twist to fit",
                )),
            }
        }
        Command::InstallUnit {
            root,
            uninstall,
            purge,
        } => {
            let r = if uninstall {
                crate::install::uninstall(&root, purge)
            } else {
                let exe = std::env::current_exe().map_err(|e| fail(Exit::Software, e))?;
                crate::install::install(&root, &exe)
            };
            let lines = r.map_err(|e| fail(Exit::CantCreate, e))?;
            for l in &lines {
                println!("{l}");
            }
            if !uninstall && root == Path::new("/") {
                println!("next: systemd-sysusers && systemd-tmpfiles --create && systemctl daemon-reload && systemctl enable --now faultmon");
                println!("      edit /etc/faultmon/faultmon.toml for this robot first (geometry, thresholds): see README, \"Run it on a robot\"");
            } else if uninstall && root == Path::new("/") {
                println!("next: systemctl disable --now faultmon (before), systemctl daemon-reload (after)");
            }
            Ok(Exit::Success.into())
        }
    }
}

/// One line for a state.
pub fn describe(s: &SafetyState) -> String {
    format!(
        "{} cause=[{}] min_probability={:.3e} seq={}",
        crate::contract::state::name(s.state),
        if s.cause == 0 {
            String::new()
        } else {
            cause::names(s.cause, ",")
        },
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
    let mut client = SafetyClient::open(cfg, timeout).map_err(|e| fail(Exit::Unavailable, e))?;
    let start = crate::clock::monotonic_ns();
    let end = duration.map(|d| start + (d * 1e9) as u64);
    let mut last: Option<(u32, u32)> = None;
    let mut dead_reported = false;
    loop {
        let s = client
            .wait(Duration::from_millis(20))
            .map_err(|e| fail(Exit::Unavailable, e))?;
        let now = crate::clock::monotonic_ns();
        // Judged as a motor controller judges it: the newest state received, stamped neither in
        // the future nor beyond the timeout, from an established publisher.
        let alive = client.is_live(now);
        if once {
            if alive || now - start > timeout.as_nanos() as u64 * 3 {
                return match s {
                    Some(s) if alive => {
                        println!("{}", describe(&s));
                        Ok(if s.state == state::OK {
                            Exit::Success.into()
                        } else {
                            Exit::NotOk.into()
                        })
                    }
                    _ => {
                        println!("NO MONITOR: no believable safety state (none, older than the timeout, stamped in the future, or from a publisher just changed; motion not allowed)");
                        Ok(Exit::NotOk.into())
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
                        "{:>9.3} s  NO MONITOR: no believable safety state within {} ms (motion not allowed)",
                        (now - start) as f64 * 1e-9,
                        timeout.as_millis()
                    );
                    dead_reported = true;
                }
            }
        }
        if signals.stop_requested() || end.is_some_and(|e| now >= e) {
            return Ok(Exit::Success.into());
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
    mock::parse_fault(fault, cfg.kinematics.names()).map_err(|e| fail(Exit::Usage, e))?;
    // A private domain, so the demo never meets a real robot's services.
    let (dir, path, cfg) = private_domain(config, "demo")?;
    let p = path.to_string_lossy().to_string();
    println!("faultmon demo: daemon + simulated CoBot on a private shared-memory domain; fault {fault}; {duration} s");
    println!("(the lines below are what a motor controller would read; the daemon's log: FAULTMON_LOG=info on its stderr)");
    let _daemon = spawn_self(&["run", "--config", &p])?;
    let _sim = spawn_self(&[
        "sim",
        "--config",
        &p,
        "--fault",
        fault,
        "--duration",
        &format!("{duration}"),
    ])?;
    let signals = Signals::install().map_err(|e| {
        fail(
            Exit::Software,
            format!("cannot install signal handlers: {e}"),
        )
    })?;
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

fn fmt_det(d: &[crate::lab::experiment::Detection]) -> String {
    let (n, mean, sd, med) = crate::lab::experiment::delay_stats(d);
    if n == 0 {
        format!("0/{}", d.len())
    } else {
        format!("{n}/{}: {mean:.1} ± {sd:.1} s (median {med:.1})", d.len())
    }
}

fn experiment(
    cfg: &Config,
    runs: u64,
    fa_hours: f64,
    long_onset_s: f64,
    after_s: f64,
    svg: &Path,
) -> Result<(), ExitCode> {
    use crate::lab::experiment::{false_alarms, sim_fault_run};
    use crate::sim::FaultKind;
    let n = cfg.kinematics.wheel_count();
    let active: Vec<&str> = crate::config::DetectorKind::ALL
        .iter()
        .filter(|k| cfg.detectors.is_active(**k))
        .map(|k| k.name())
        .collect();
    let active = active.join("+");
    println!("### Simulated robot ({} wheels), {runs} runs per case, fault on wheel seed mod {n}, onset 60 s unless said\n", n);
    println!("| fault | paper's test | default ({active}) | wheel named, ε̂ within ±0.03 |");
    println!("|---|---|---|---|");
    let mut fig_paper = Vec::new();
    let mut fig_default = Vec::new();
    let run_case = |kind_of: &(dyn Fn(usize) -> FaultKind + Sync), onset: f64, after: f64| {
        let res: Vec<_> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..runs)
                .map(|seed| {
                    s.spawn(move || {
                        (
                            seed,
                            sim_fault_run(
                                cfg,
                                1000 + seed,
                                kind_of((seed as usize) % n),
                                onset,
                                after,
                            ),
                        )
                    })
                })
                .collect();
            hs.into_iter().filter_map(|h| h.join().ok()).collect()
        });
        res
    };
    for eps in [-0.05, -0.1, -0.2, -0.3, -0.4, -0.01, 0.2] {
        let res = run_case(&|w| FaultKind::Scale { wheel: w, eps }, 60.0, after_s);
        let paper: Vec<_> = res.iter().map(|r| r.1 .0).collect();
        let def: Vec<_> = res.iter().map(|r| r.1 .1).collect();
        let named = res
            .iter()
            .filter(|(seed, (_, d))| {
                d.delay_s.is_some()
                    && d.named_wheel == Some(*seed as usize % n)
                    && (d.eps_hat - eps).abs() <= 0.03
            })
            .count();
        let detected = def.iter().filter(|d| d.delay_s.is_some()).count();
        println!(
            "| ε = {eps:+.2} | {} | {} | {named}/{detected} |",
            fmt_det(&paper),
            fmt_det(&def)
        );
        if eps < -0.04 {
            let (_, pm, psd, _) = crate::lab::experiment::delay_stats(&paper);
            let (_, dm, dsd, _) = crate::lab::experiment::delay_stats(&def);
            fig_paper.push((eps, pm, psd));
            fig_default.push((eps, dm, dsd));
        }
    }
    for eps in [-0.05, -0.1, -0.2] {
        let res = run_case(
            &|w| FaultKind::Scale { wheel: w, eps },
            long_onset_s,
            after_s,
        );
        let paper: Vec<_> = res.iter().map(|r| r.1 .0).collect();
        let def: Vec<_> = res.iter().map(|r| r.1 .1).collect();
        let early = def.iter().map(|d| d.early_alarms).sum::<u32>();
        println!("| ε = {eps:+.2}, onset after {:.0} s | {} | {} | (false alarms before the onset: {early}) |", long_onset_s, fmt_det(&paper), fmt_det(&def));
    }
    let res = run_case(&|_| FaultKind::Collision, 60.0, 60.0);
    let paper: Vec<_> = res.iter().map(|r| r.1 .0).collect();
    let def: Vec<_> = res.iter().map(|r| r.1 .1).collect();
    println!(
        "| collision (paper: 1.98 s; its ref. [4]: 0.65 s) | {} | {} | |",
        fmt_det(&paper),
        fmt_det(&def)
    );
    let run_h = if fa_hours.is_finite() {
        fa_hours.clamp(0.1, 5.0)
    } else {
        5.0
    };
    let (fp, fd) = false_alarms(cfg, fa_hours, run_h, 50_000);
    println!("| false alarms in {fa_hours:.0} simulated hours of normal driving | {fp} | {fd} | |");
    let text = crate::lab::experiment::figure_svg(
        "Time to detection vs. encoder error (simulated CoBot, onset 60 s)",
        &[
            ("paper's test (all data since start)", "#c0392b", fig_paper),
            ("default detectors", "#2471a3", fig_default),
        ],
    );
    if let Some(dir) = svg.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    std::fs::write(svg, text)
        .map_err(|e| fail(Exit::CantCreate, format!("{}: {e}", svg.display())))?;
    println!("\nfigure written to {}", svg.display());
    Ok(())
}

/// A private shared-memory domain for a tool's own daemon: a copy of the config with a prefix of
/// its own, in a temporary directory.
fn private_domain(config: &Path, tag: &str) -> Result<(PathBuf, PathBuf, Config), ExitCode> {
    let cfg = load(config)?;
    let mut raw = cfg.raw.clone();
    raw.daemon.iceoryx2_prefix = Some(format!("faultmon_{tag}_{}_", std::process::id()));
    let dir = std::env::temp_dir().join(format!("faultmon-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir)
        .map_err(|e| fail(Exit::Software, format!("{}: {e}", dir.display())))?;
    let path = dir.join("faultmon.toml");
    let text = toml::to_string(&raw).map_err(|e| fail(Exit::Software, e))?;
    std::fs::write(&path, text)
        .map_err(|e| fail(Exit::Software, format!("{}: {e}", path.display())))?;
    let cfg = load(&path)?;
    Ok((dir, path, cfg))
}

fn spawn_self(args: &[&str]) -> Result<Child, ExitCode> {
    let exe = std::env::current_exe().map_err(|e| fail(Exit::Software, e))?;
    std::process::Command::new(&exe)
        .args(args)
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stderr(std::process::Stdio::null())
        .spawn()
        .map(Child)
        .map_err(|e| {
            fail(
                Exit::Software,
                format!("cannot start {}: {e}", exe.display()),
            )
        })
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.split_whitespace().next())
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}

fn soak(config: &Path, minutes: f64, speed: f64) -> Result<ExitCode, ExitCode> {
    if !(minutes.is_finite() && minutes > 0.0 && (1.0..=100.0).contains(&speed)) {
        return Err(fail(
            Exit::Usage,
            "--minutes must be > 0 and --speed between 1 and 100",
        ));
    }
    let (dir, path, cfg) = private_domain(config, "soak")?;
    let p = path.to_string_lossy().to_string();
    let daemon = spawn_self(&["run", "--config", &p])?;
    let sim_s = format!("{}", minutes * 60.0 * speed + 5.0);
    let speed_s = format!("{speed}");
    let _sim = spawn_self(&[
        "sim",
        "--config",
        &p,
        "--time-scale",
        &speed_s,
        "--duration",
        &sim_s,
    ])?;
    let mut client = SafetyClient::open(&cfg, Duration::from_millis(100))
        .map_err(|e| fail(Exit::Unavailable, e))?;
    let mut status =
        crate::client::StatusClient::open(&cfg).map_err(|e| fail(Exit::Unavailable, e))?;
    println!("soak: daemon + simulated robot at {speed}× real time for {minutes} min ({:.1} simulated hours)", minutes * speed / 60.0);
    let start = crate::clock::monotonic_ns();
    let end = start + (minutes * 60e9) as u64;
    let (mut last_input, mut max_age, mut n_states, mut faults, mut last_state) =
        (0u64, 0u64, 0u64, 0u32, state::STALE);
    let mut rss_start = 0;
    let mut last_status = None;
    while crate::clock::monotonic_ns() < end {
        if let Some(s) = client
            .wait(Duration::from_millis(20))
            .map_err(|e| fail(Exit::Unavailable, e))?
        {
            let now = crate::clock::monotonic_ns();
            if s.input_stamp_ns > last_input && now - start > 3_000_000_000 {
                max_age = max_age.max(now.saturating_sub(s.input_stamp_ns));
                n_states += 1;
            }
            last_input = last_input.max(s.input_stamp_ns);
            if s.state == state::FAULT && last_state != state::FAULT {
                faults += 1;
                println!(
                    "  false alarm at {:.1} s: {}",
                    (now - start) as f64 * 1e-9,
                    describe(&s)
                );
                let _ = request_reset(&cfg, Duration::from_secs(2));
            }
            last_state = s.state;
        }
        if rss_start == 0 && crate::clock::monotonic_ns() - start > 2_000_000_000 {
            rss_start = rss_kib(daemon.0.id());
        }
        if let Ok(Some(st)) = status.latest() {
            last_status = Some(st);
        }
    }
    let rss_end = rss_kib(daemon.0.id());
    let st = last_status.ok_or_else(|| fail(Exit::NotOk, "no status from the daemon"))?;
    use crate::contract::counter as k;
    println!("  observations        {}", st.counters[k::OBSERVATIONS]);
    println!(
        "  encoder samples     {} accepted, {} lost, {} rejected",
        st.counters[k::ENCODER_ACCEPTED],
        st.counters[k::ENCODER_LOST],
        st.counters[k::ENCODER_REJECTED]
    );
    println!(
        "  pose samples        {} accepted, {} lost, {} rejected",
        st.counters[k::POSE_ACCEPTED],
        st.counters[k::POSE_LOST],
        st.counters[k::POSE_REJECTED]
    );
    println!("  false alarms        {faults}");
    println!("  safety states       {n_states} taking a newer input into account; max latency from that input's stamp to receipt {:.2} ms", max_age as f64 * 1e-6);
    println!("  daemon memory       {rss_start} KiB after 2 s, {rss_end} KiB at the end");
    drop(daemon);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(if faults == 0 {
        Exit::Success.into()
    } else {
        Exit::NotOk.into()
    })
}
