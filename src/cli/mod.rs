//! Command-line interface: parses arguments and dispatches to the library. Errors become one
//! clear line on stderr and a distinct exit code: 64 for a bad config or usage (systemd's
//! `RestartPreventExitStatus=64`), 69 when the shared-memory ports cannot be set up, 70 for an
//! internal failure, 1 for "not OK" answers of `watch --once` and `reset`.

use crate::client::{request_reset, ResetOutcome};
use crate::daemon::signals::Signals;
use crate::daemon::{self, RunOptions};
use crate::exit::{fail, load, Exit};
use crate::lab::mock::{self, SimOptions, Streams};
use crate::sim::SimParams;
use clap::Parser;
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

mod args;

use crate::lab::fault_spec::FaultSpec;
use crate::lab::{demo::demo, soak::soak, study::experiment};
use crate::watch::{describe, watch};

pub use args::{Cli, Command, StreamArg};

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
                    f.parse::<FaultSpec>()
                        .and_then(|f| f.for_sim(cfg.kinematics.names()))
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
                        spec.parse::<FaultSpec>()
                            .and_then(|f| f.for_recording(rec, cfg.kinematics.names()))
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
                        r.median_travel.path_m,
                        r.median_travel.turn_rad,
                        r.slowest_travel.path_m,
                        r.slowest_travel.turn_rad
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
                let rows = crate::lab::tune::holdout(&cfg, &recs, false_alarms_per_hour)
                    .map_err(|e| fail(Exit::DataErr, e))?;
                for h in &rows {
                    match h.first_fault_s {
                        None => println!("#   {:<16} no false alarm", h.session),
                        Some(t) => println!(
                            "#   {:<16} {} faulty verdicts (first at {t:.1} s)",
                            h.session, h.faulty_verdicts
                        ),
                    }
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
