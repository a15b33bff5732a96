//! The command line's refusals: a config the sidecar cannot join a fleet with exits 64 naming
//! the key, before any network is touched (systemd's RestartPreventExitStatus=64 keys on it).

use std::process::Command;

fn run_with(config: &str) -> (Option<i32>, String) {
    let dir = std::env::temp_dir().join(format!(
        "faultmon-fleet-cli-{}-{}",
        std::process::id(),
        config.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("faultmon.toml");
    std::fs::write(
        &path,
        format!(
            "[robot]\ngeometry = \"differential\"\nwheel_radius_m = 0.1\nhalf_width_m = 0.2\n{config}"
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_faultmon-fleet"))
        .args(["run", "--config"])
        .arg(&path)
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_config_that_cannot_join_a_fleet_exits_64_naming_the_key() {
    for (config, key) in [
        ("[fleet]\nmode = \"router\"\n", "fleet.mode"),
        (
            "[fleet]\nconnect = [\"udp/1.2.3.4:7447\"]\n",
            "fleet.connect",
        ),
        ("[fleet]\nconnect = [\"tcp/host\"]\n", "fleet.connect"),
        ("[fleet]\nlease_ms = 100\n", "fleet.lease_ms"),
        (
            "[fleet]\nzenoh_config = \"relative.json5\"\n",
            "fleet.zenoh_config",
        ),
        // A client with no router to find: said, not retried forever.
        ("", "fleet.connect"),
        ("name = \"robot/17\"\n", "robot.name"),
    ] {
        let (code, err) = run_with(config);
        assert_eq!(code, Some(64), "{config}: {err}");
        assert!(err.contains(key), "{config}: {err}");
    }
}
