//! The examples a motor controller's author starts from, run as they ship against the real
//! daemon and a simulated robot (iceoryx2's habit: examples are end-to-end tests).

use crate::daemon_e2e::sim;
use crate::util::{Domain, HangGuard, Proc};
use std::path::PathBuf;
use std::time::Duration;

/// The example binary cargo built beside the tests' binaries.
fn example(name: &str) -> PathBuf {
    let mut p = PathBuf::from(env!("CARGO_BIN_EXE_faultmon"));
    p.pop();
    p.join("examples").join(name)
}

/// `crates/faultmon-client/examples/motor_controller.rs`: no state yet → STOP; the robot driving
/// normally → MOVE; a wheel's scale fault → STOP, and it stays stopped (the latch).
#[test]
fn the_rust_motor_controller_stops_on_a_fault() {
    let _g = HangGuard::new("example motor_controller", 90);
    let exe = example("motor_controller");
    assert!(
        exe.exists(),
        "{} is not built (cargo test builds the workspace's examples)",
        exe.display()
    );
    let d = Domain::new("example", "", "");
    let _daemon = Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let _sim = sim(&d, &["--seed", "3", "--fault", "scale:1:-0.3@6"]);
    let root = format!("{}/", d.root.display());
    let mc = Proc::spawn(
        "motor_controller",
        std::process::Command::new(&exe)
            .args([root.as_str(), d.prefix.as_str(), "20"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped()),
    );
    let (code, _err, out) = mc.wait_output(Duration::from_secs(40));
    assert_eq!(code, Some(0), "{out}");
    let lines: Vec<&str> = out
        .lines()
        .map(|l| l.split_whitespace().nth(1).unwrap_or(""))
        .collect();
    assert_eq!(
        lines.first(),
        Some(&"STOP"),
        "no state yet is a stop: {out}"
    );
    let moved = lines
        .iter()
        .position(|l| *l == "MOVE")
        .unwrap_or_else(|| panic!("never allowed to move: {out}"));
    assert_eq!(lines.last(), Some(&"STOP"), "the fault stops it: {out}");
    assert!(lines.len() > moved + 1, "{out}");
    // Once stopped by the fault it stays stopped: the latch, until a reset.
    let stop_at: f64 = out
        .lines()
        .last()
        .and_then(|l| l.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap_or(0.0);
    assert!(
        stop_at > 3.0 && stop_at < 19.0,
        "stopped at {stop_at} s: {out}"
    );
}
