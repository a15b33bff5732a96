//! The lab binary's command line (this test also makes cargo build the binary that the
//! workspace's integration tests run as `faultmon-lab`).

use std::process::Command;

#[test]
fn help_lists_the_lab_s_commands_and_the_daemon_s() {
    let out = Command::new(env!("CARGO_BIN_EXE_faultmon-lab"))
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for cmd in [
        "sim",
        "demo",
        "replay",
        "tune",
        "calibrate",
        "experiment",
        "soak",
        "run",
        "check-config",
        "watch",
        "reset",
    ] {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(cmd)),
            "{cmd} missing from:\n{text}"
        );
    }
    let sim = Command::new(env!("CARGO_BIN_EXE_faultmon-lab"))
        .args(["sim", "--help"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&sim.stdout);
    for spec in [
        "jump-yaw:",
        "gyro-bias:",
        "gyro-scale:",
        "collision@",
        "freeze@",
    ] {
        assert!(
            text.contains(spec),
            "sim --fault help lacks {spec}:\n{text}"
        );
    }
}

#[test]
fn a_bad_argument_exits_64() {
    let out = Command::new(env!("CARGO_BIN_EXE_faultmon-lab"))
        .args(["sim", "--encoder-hz", "x"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
}
