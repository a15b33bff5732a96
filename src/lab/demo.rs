//! `faultmon demo`: the daemon and the simulated robot together on a private domain, watched.
use crate::daemon::signals::Signals;
use crate::exit::{fail, load, Exit};
use crate::lab::supervise::{private_domain, spawn_self};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

/// Runs the daemon and the simulated robot with `fault` for `duration` s on a private domain,
/// printing what a motor controller reads.
pub fn demo(config: &Path, fault: &str, duration: f64) -> Result<ExitCode, ExitCode> {
    let cfg = load(config)?;
    fault
        .parse::<crate::lab::fault_spec::FaultSpec>()
        .and_then(|f| f.for_sim(cfg.kinematics.names()))
        .map_err(|e| fail(Exit::Usage, e))?;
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
    let r = crate::watch::watch(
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
