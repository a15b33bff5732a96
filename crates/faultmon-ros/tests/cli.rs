//! The adapter's command line and config refusals (this test also makes cargo build the binary
//! that the workspace's integration tests run as `faultmon-ros`).

use std::process::Command;

fn run_with(config_text: &str) -> std::process::Output {
    let dir = std::env::temp_dir().join(format!("faultmon-ros-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("c{}.toml", config_text.len()));
    std::fs::write(&path, config_text).unwrap();
    Command::new(env!("CARGO_BIN_EXE_faultmon-ros"))
        .args(["--config", path.to_str().unwrap()])
        .output()
        .unwrap()
}

const ROBOT: &str =
    "[robot]\ngeometry = \"differential\"\nwheel_radius_m = 0.1\nhalf_width_m = 0.2\n";

#[test]
fn help_answers_and_a_missing_config_exits_64() {
    let bin = env!("CARGO_BIN_EXE_faultmon-ros");
    let out = Command::new(bin).arg("--help").output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("--config"));
    let out = Command::new(bin)
        .args(["--config", "/nonexistent/faultmon.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(64));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/faultmon.toml"));
}

#[test]
fn bad_adapter_keys_and_the_old_section_name_are_refused_naming_the_key() {
    for (extra, needle) in [
        (
            "[ros.adapter]\nlock_rate_hz = 5.0\n",
            "ros.adapter.lock_rate_hz",
        ),
        (
            "[ros.adapter]\nuse_sim_time = true\n",
            "ros.adapter.use_sim_time",
        ),
        (
            "[ros.adapter]\nlock_topic = \"no/leading/slash\"\n",
            "ros.adapter.lock_topic",
        ),
        (
            "[ros.adapter]\nservice_mapping = \"fast\"\n",
            "ros.adapter.service_mapping",
        ),
        ("[ros.adapter]\ndomain_id = 300\n", "ros.adapter.domain_id"),
        (
            "[recording.ros]\npose_topic = \"/tf\"\n",
            "rename [recording.ros] to [ros]",
        ),
        (
            "[ros.joints]\nnot_a_wheel = \"j\"\n",
            "ros.joints.not_a_wheel",
        ),
    ] {
        let out = run_with(&format!("{ROBOT}{extra}"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(64), "{extra}: {err}");
        assert!(err.contains(needle), "{extra}: {err}");
    }
}

/// DDS Security's config: `reset = "sros2"` without an enclave, a relative enclave, a missing
/// enclave file, and a governance that lets unauthenticated participants in are refused at
/// start (exit 64), naming the key or the file, before the adapter joins any DDS domain.
#[test]
fn a_dds_security_config_that_would_not_protect_is_refused() {
    let dir = std::env::temp_dir().join(format!("faultmon-ros-enclave-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in faultmon_ros::security::ENCLAVE_FILES {
        std::fs::write(dir.join(f), "x").unwrap();
    }
    std::fs::write(
        dir.join("governance.p7s"),
        "Content-Type: text/plain\n\n<dds><domain_access_rules><allow_unauthenticated_participants>true</allow_unauthenticated_participants><enable_write_access_control>true</enable_write_access_control>",
    )
    .unwrap();
    let d = dir.display();
    let missing = dir.join("nothing-here");
    for (extra, needle) in [
        (
            "reset = \"sros2\"\n".to_string(),
            "set ros.adapter.security_enclave".to_string(),
        ),
        (
            "security_enclave = \"relative/dir\"\n".to_string(),
            "not an absolute path".to_string(),
        ),
        (
            format!("security_enclave = \"{}\"\n", missing.display()),
            "identity_ca.cert.pem".to_string(),
        ),
        (
            format!("reset = \"sros2\"\nsecurity_enclave = \"{d}\"\n"),
            "allows unauthenticated participants".to_string(),
        ),
    ] {
        let out = run_with(&format!("{ROBOT}[ros.adapter]\ndomain_id = 199\n{extra}"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(64), "{extra}: {err}");
        assert!(err.contains(&needle), "{extra}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}
