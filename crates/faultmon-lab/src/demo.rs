//! `faultmon-lab demo`: the daemon and the simulated robot together on a private domain, watched.
use crate::error::{load, signals, LabError};
use crate::fault_spec::FaultSpec;
use crate::supervise::{private_domain, spawn_self};
use faultmon_config::exit::Exit;
use std::path::Path;
use std::time::Duration;

/// Runs the daemon and the simulated robot with `fault` for `duration` s on a private domain,
/// printing what a motor controller reads.
pub fn demo(config: &Path, fault: &FaultSpec, duration: f64) -> Result<Exit, LabError> {
    let cfg = load(config)?;
    // Checked here, so that a bad spec is this command's error, not its child's.
    fault.for_sim(cfg.kinematics.names())?;
    let fault = fault.to_string();
    // A private domain, so the demo never meets a real robot's services.
    let (dir, path, cfg) = private_domain(config, "demo")?;
    let p = path.to_string_lossy().to_string();
    println!("faultmon-lab demo: daemon + simulated CoBot on a private shared-memory domain; fault {fault}; {duration} s");
    println!("(the lines below are what a motor controller would read; the daemon's log: FAULTMON_LOG=info on its stderr)");
    let _daemon = spawn_self(&["run", "--config", &p])?;
    let _sim = spawn_self(&[
        "sim",
        "--config",
        &p,
        "--fault",
        &fault,
        "--duration",
        &format!("{duration}"),
    ])?;
    let signals = signals()?;
    let r = faultmon::watch::watch(
        &cfg,
        Duration::from_millis(100),
        faultmon::watch::Watch::Follow(Some(duration)),
        &signals,
    );
    println!("faultmon-lab demo: done (a latched FAULT stays until `faultmon reset`; the simulated fault never heals, so the monitor would find it again)");
    let _ = std::fs::remove_dir_all(&dir);
    Ok(r?)
}
