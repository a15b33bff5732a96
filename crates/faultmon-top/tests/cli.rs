//! The dashboard binary's command line (this test also makes cargo build the binary that the
//! workspace's integration tests run as `faultmon-top`).

use std::process::Command;

#[test]
fn help_answers_and_a_missing_config_exits_64() {
    let bin = env!("CARGO_BIN_EXE_faultmon-top");
    let out = Command::new(bin).arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--timeout-ms"));
    let out = Command::new(bin)
        .args(["--config", "/nonexistent/faultmon.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/faultmon.toml"));
}
