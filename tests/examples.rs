//! The examples a motor controller's author starts from, run as they ship against the real
//! daemon and a simulated robot (iceoryx2's habit: examples are end-to-end tests).

use crate::daemon_e2e::sim;
use crate::util::{succeeds, Domain, HangGuard, Proc};
use std::path::PathBuf;
use std::time::Duration;

/// The example binary cargo built beside the tests' binaries.
fn example(name: &str) -> PathBuf {
    let mut p = PathBuf::from(env!("CARGO_BIN_EXE_faultmon"));
    p.pop();
    p.join("examples").join(name)
}

/// Runs a motor-controller example (`exe ROOT PREFIX 20`) beside the real daemon and a simulated
/// robot whose wheel 1 loses 30 % of its scale at 6 s, and checks what it printed: no state yet
/// → STOP; the robot driving normally → MOVE; the fault → STOP, and it stays stopped (the latch).
fn stops_on_a_fault(tag: &str, exe: &std::path::Path) -> String {
    let d = Domain::new(tag, "", "");
    let _daemon = Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let _sim = sim(&d, &["--seed", "3", "--fault", "scale:1:-0.3@6"]);
    let root = format!("{}/", d.root.display());
    let mc = Proc::spawn(
        "motor_controller",
        std::process::Command::new(exe)
            .args([root.as_str(), d.prefix.as_str(), "20"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped()),
    );
    let (code, err, out) = mc.wait_output(Duration::from_secs(40));
    assert_eq!(code, Some(0), "{out}{err}");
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
    out
}

/// `crates/faultmon-client/examples/motor_controller.rs`.
#[test]
fn the_rust_motor_controller_stops_on_a_fault() {
    let _g = HangGuard::new("example motor_controller", 90);
    let exe = example("motor_controller");
    assert!(
        exe.exists(),
        "{} is not built (cargo test builds the workspace's examples)",
        exe.display()
    );
    stops_on_a_fault("example", &exe);
}

/// `libfaultmon_client_c.a`: the one `cargo test` built as the tests' dependency (under `deps/`,
/// with its hash), or the one beside the binaries when the crate itself was built (`cargo build
/// -p faultmon-client-c`); the newest, when several builds left one.
fn client_c_archive() -> PathBuf {
    let mut dir = PathBuf::from(env!("CARGO_BIN_EXE_faultmon"));
    dir.pop();
    let is_archive = |n: &str| {
        n == "libfaultmon_client_c.a"
            || (n.starts_with("libfaultmon_client_c-") && n.ends_with(".a"))
    };
    [dir.clone(), dir.join("deps")]
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .flatten()
        .filter(|e| is_archive(&e.file_name().to_string_lossy()))
        .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
        .max()
        .map(|(_, p)| p)
        .unwrap_or_else(|| {
            panic!(
                "libfaultmon_client_c.a is not built in {} (the workspace's tests depend on faultmon-client-c)",
                dir.display()
            )
        })
}

/// `crates/faultmon-client-c/examples/motor_controller.c`, compiled here with the system's C
/// compiler (warnings are errors) against `libfaultmon_client_c.a` as its comment says; the C
/// controller prints the causes of the state it stopped on, which must be the wheel's FAULT.
#[test]
fn the_c_motor_controller_stops_on_a_fault() {
    let _g = HangGuard::new("example motor_controller.c", 120);
    assert!(
        crate::util::have("cc"),
        "no C compiler (cc): tests/run installs gcc; install it and run again"
    );
    let lib = client_c_archive();
    let root = crate::util::root();
    let dir = std::env::temp_dir().join(format!("faultmon-c-example-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = dir.join("motor_controller");
    succeeds(
        std::process::Command::new("cc")
            .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
            .arg(root.join("crates/faultmon-contract/include"))
            .arg("-I")
            .arg(root.join("crates/faultmon-client-c/include"))
            .arg(root.join("crates/faultmon-client-c/examples/motor_controller.c"))
            .arg(&lib)
            .args(["-lpthread", "-ldl", "-lm", "-o"])
            .arg(&exe),
    );
    let out = stops_on_a_fault("example-c", &exe);
    // The last STOP is the FAULT, with a detector's cause bit (the wheel's scale error turns the
    // body: the θ CUSUM is usually first).
    let last = out.lines().last().unwrap_or("");
    let cause = last
        .split("cause=0x")
        .nth(1)
        .and_then(|c| u32::from_str_radix(c.trim(), 16).ok())
        .unwrap_or_else(|| panic!("no cause on the stop line: {out}"));
    assert!(last.contains("state=1"), "{out}");
    use faultmon_contract::cause::{FAULT_THETA, FAULT_WHEEL, FAULT_X, FAULT_Y};
    assert_ne!(
        cause & (FAULT_X | FAULT_Y | FAULT_THETA | FAULT_WHEEL),
        0,
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
