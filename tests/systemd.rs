//! The systemd integration: the shipped unit verifies and is hardened, `install-unit` installs
//! and removes, and the daemon speaks the notify protocol from its loop (READY=1 once the ports
//! exist, WATCHDOG=1 while it makes progress and not when it hangs, STOPPING=1 at SIGTERM).

use crate::util::{
    bin, have, root, succeeds, wait_for, Domain, HangGuard, OutputWithin, Proc, CHILD_TIMEOUT,
};
use faultmon_client::SafetyClient;
use std::os::unix::net::UnixDatagram;
use std::process::Command;
use std::time::{Duration, Instant};

/// The unit with only the binary's path pointing at the binary under test (verify checks that
/// ExecStart exists).
fn unit_for_verify(dir: &std::path::Path) -> std::path::PathBuf {
    unit_file_for_verify(dir, "faultmon.service")
}

/// `name` from systemd/, its binaries' paths pointing at the binaries under test.
fn unit_file_for_verify(dir: &std::path::Path, name: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join("systemd").join(name)).unwrap();
    let p = dir.join(name);
    std::fs::write(
        &p,
        text.replace(
            "/usr/local/bin/faultmon-ros",
            crate::util::ros_bin().to_str().unwrap(),
        )
        .replace(
            "/usr/local/bin/faultmon-fleet",
            crate::util::fleet_bin().to_str().unwrap(),
        )
        .replace("/usr/local/bin/faultmon ", &format!("{} ", bin().display())),
    )
    .unwrap();
    p
}

/// `systemd-analyze verify` passes on `unit` (named `name`), and its offline security exposure.
fn verify_and_score(unit: &std::path::Path, name: &str) -> f64 {
    let out = Command::new("systemd-analyze")
        .arg("verify")
        .arg(unit)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(
        out.status.success(),
        "verify {name}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::new("systemd-analyze")
        .args(["security", "--offline=yes"])
        .arg(unit)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let needle = format!("Overall exposure level for {name}:");
    let score: f64 = text
        .lines()
        .find_map(|l| l.split(needle.as_str()).nth(1))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no exposure score in: {text}"));
    eprintln!("systemd-analyze security exposure of {name}: {score}");
    score
}

#[test]
fn the_fleet_unit_verifies_is_hardened_and_not_bound_to_the_daemon() {
    if !have("systemd-analyze") {
        crate::util::skip("systemd-analyze not installed (.ci/run installs it)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("faultmon-fleet-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    unit_for_verify(&dir);
    let unit = unit_file_for_verify(&dir, "faultmon-fleet.service");
    let score = verify_and_score(&unit, "faultmon-fleet.service");
    // The network (zenoh) is the only exposure beyond the daemon's.
    assert!(score <= 3.0, "exposure {score}");
    let unit_text = std::fs::read_to_string(&unit).unwrap();
    for must in [
        "After=faultmon.service",
        "User=robot",
        "RestartPreventExitStatus=64",
        "RemoveIPC=no",
        "PrivateTmp=no",
        "MemoryMax=",
        "ProtectSystem=strict",
    ] {
        assert!(unit_text.contains(must), "{must}");
    }
    // A dead daemon is what the fleet must hear about: the sidecar outlives it.
    assert!(
        !unit_text.contains("BindsTo="),
        "the sidecar is bound to the daemon"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_ros_adapter_unit_verifies_is_hardened_and_bound_to_the_daemon() {
    if !have("systemd-analyze") {
        crate::util::skip("systemd-analyze not installed (.ci/run installs it)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("faultmon-ros-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // verify resolves BindsTo/After: the daemon's unit beside it.
    unit_for_verify(&dir);
    let unit = unit_file_for_verify(&dir, "faultmon-ros.service");
    let score = verify_and_score(&unit, "faultmon-ros.service");
    // The network (DDS) is the only exposure beyond the daemon's.
    assert!(score <= 3.0, "exposure {score}");
    let unit_text = std::fs::read_to_string(&unit).unwrap();
    for must in [
        "BindsTo=faultmon.service",
        "After=faultmon.service",
        "WantedBy=faultmon.service",
        "User=robot",
        "RestartPreventExitStatus=64",
        "RemoveIPC=no",
        "PrivateTmp=no",
        "MemoryMax=",
        "ExecStartPre=",
    ] {
        assert!(unit_text.contains(must), "{must}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn shipped_unit_verifies_and_is_hardened() {
    if !have("systemd-analyze") {
        crate::util::skip("systemd-analyze not installed (.ci/run installs it)");
        return;
    }
    let dir = std::env::temp_dir().join(format!("faultmon-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let unit = unit_for_verify(&dir);
    let score = verify_and_score(&unit, "faultmon.service");
    assert!(score <= 2.0, "exposure {score}");
    let unit_text = std::fs::read_to_string(&unit).unwrap();
    for must in [
        "Type=notify",
        "WatchdogSec=",
        "RestartPreventExitStatus=64",
        "RemoveIPC=no",
        "PrivateTmp=no",
        "ExecStartPre=",
        "ExecReload=",
        "StateDirectory=faultmon",
        "StateDirectoryMode=0700",
        "MemoryMax=",
    ] {
        assert!(unit_text.contains(must), "{must}");
    }
    assert!(!unit_text.contains("DynamicUser=yes") && !unit_text.contains("PrivateTmp=yes"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn install_unit_installs_and_uninstalls_under_a_root() {
    let stage = std::env::temp_dir().join(format!("faultmon-stage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    succeeds(
        Command::new(bin())
            .args(["install-unit", "--ros", "--fleet", "--root"])
            .arg(&stage),
    );
    assert_eq!(
        std::fs::read(stage.join("usr/local/bin/faultmon-ros")).unwrap(),
        std::fs::read(crate::util::ros_bin()).unwrap()
    );
    assert_eq!(
        std::fs::read(stage.join("usr/local/bin/faultmon-fleet")).unwrap(),
        std::fs::read(crate::util::fleet_bin()).unwrap()
    );
    for (rel, src) in [
        (
            "etc/systemd/system/faultmon-fleet.service",
            "systemd/faultmon-fleet.service",
        ),
        (
            "etc/systemd/system/faultmon-ros.service",
            "systemd/faultmon-ros.service",
        ),
        (
            "etc/systemd/system/faultmon.service",
            "systemd/faultmon.service",
        ),
        ("etc/sysusers.d/faultmon.conf", "systemd/faultmon.sysusers"),
        ("etc/tmpfiles.d/faultmon.conf", "systemd/faultmon.tmpfiles"),
        ("etc/iceoryx2/iceoryx2.toml", "config/iceoryx2-robot.toml"),
    ] {
        assert_eq!(
            std::fs::read_to_string(stage.join(rel)).unwrap(),
            std::fs::read_to_string(root().join(src)).unwrap(),
            "{rel}"
        );
    }
    assert_eq!(
        std::fs::read(stage.join("usr/local/bin/faultmon")).unwrap(),
        std::fs::read(bin()).unwrap()
    );
    // The installed config is valid, reads the shared iceoryx2 config explicitly, and that file
    // puts the root path where tmpfiles.d creates it.
    let cfg =
        faultmon_config::Config::from_file(&stage.join("etc/faultmon/faultmon.toml")).unwrap();
    assert_eq!(
        cfg.daemon.domain.iceoryx2_config.as_deref(),
        Some(std::path::Path::new("/etc/iceoryx2/iceoryx2.toml"))
    );
    // On a robot the flight recorder is on, into the unit's StateDirectory (the library's
    // default, and the shipped file's, is off).
    assert!(cfg.recorder.enabled && cfg.recorder.directory.is_none());
    // And every start is FAULT until a reset: a deleted state file cannot release a FAULT
    // across a kill (the library's default, and the shipped file's, is off).
    assert!(cfg.daemon.restart_interlock);
    assert!(!faultmon_config::raw::RawDaemon::default().restart_interlock);
    assert!(!faultmon_config::raw::RawRecorder::default().enabled);
    assert!(!shipped_config_text_enables_the_recorder());
    let iox = std::fs::read_to_string(stage.join("etc/iceoryx2/iceoryx2.toml")).unwrap();
    let tmpfiles = std::fs::read_to_string(stage.join("etc/tmpfiles.d/faultmon.conf")).unwrap();
    assert!(
        iox.contains("root-path = \"/run/iceoryx2/\"")
            && tmpfiles.contains("d /run/iceoryx2 0750 robot robot")
    );
    use iceoryx2::prelude::SemanticString;
    let ic = iceoryx2::config::Config::from_file(
        &iceoryx2::prelude::FilePath::new(
            stage
                .join("etc/iceoryx2/iceoryx2.toml")
                .to_str()
                .unwrap()
                .as_bytes(),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(ic.global.root_path().to_string(), "/run/iceoryx2/");
    // A second install keeps an edited config.
    std::fs::write(stage.join("etc/faultmon/faultmon.toml"), "# edited\n").unwrap();
    let out = Command::new(bin())
        .args(["install-unit", "--root"])
        .arg(&stage)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("kept existing"));
    assert_eq!(
        std::fs::read_to_string(stage.join("etc/faultmon/faultmon.toml")).unwrap(),
        "# edited\n"
    );
    let out = Command::new(bin())
        .args(["install-unit", "--uninstall", "--root"])
        .arg(&stage)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(out.status.success());
    assert!(
        !stage.join("etc/systemd/system/faultmon.service").exists()
            && !stage.join("usr/local/bin/faultmon").exists()
            && !stage
                .join("etc/systemd/system/faultmon-ros.service")
                .exists()
            && !stage.join("usr/local/bin/faultmon-ros").exists()
    );
    assert!(
        stage.join("etc/faultmon/faultmon.toml").exists(),
        "configs kept without --purge"
    );
    Command::new(bin())
        .args(["install-unit", "--uninstall", "--purge", "--root"])
        .arg(&stage)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(!stage.join("etc/faultmon/faultmon.toml").exists());
    std::fs::remove_dir_all(&stage).ok();
}

/// Messages received on a notify socket, with their arrival time.
fn collect(sock: &UnixDatagram, until: Instant, out: &mut Vec<(Instant, String)>) {
    let mut buf = [0u8; 4096];
    while Instant::now() < until {
        if let Ok(n) = sock.recv(&mut buf) {
            for line in String::from_utf8_lossy(&buf[..n]).lines() {
                out.push((Instant::now(), line.to_string()));
            }
        }
    }
}

fn notify_daemon(d: &Domain, sock_path: &std::path::Path, stall_ms: Option<u64>) -> Proc {
    let mut cmd = Command::new(bin());
    cmd.args(["run", "--config", d.config_path.to_str().unwrap()])
        .env("NOTIFY_SOCKET", sock_path)
        .env("WATCHDOG_USEC", "200000")
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    if let Some(ms) = stall_ms {
        cmd.env("FAULTMON_TEST_STALL_AFTER_MS", ms.to_string());
    }
    Proc::spawn("daemon (notify)", &mut cmd)
}

#[test]
fn notify_ready_watchdog_from_the_loop_and_stopping() {
    let _g = HangGuard::new("notify", 60);
    let d = Domain::new("notify", "", "");
    let sock_path = d.config_path.with_file_name("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let dm = notify_daemon(&d, &sock_path, None);
    let mut msgs = Vec::new();
    let start = Instant::now();
    while !msgs.iter().any(|(_, m): &(Instant, String)| m == "READY=1")
        && start.elapsed() < Duration::from_secs(10)
    {
        collect(&sock, Instant::now() + Duration::from_millis(20), &mut msgs);
    }
    let ready_at = msgs
        .iter()
        .find(|(_, m)| m == "READY=1")
        .map(|(t, _)| *t)
        .expect("READY=1");
    // READY=1 means the ports exist: the safety service is there and delivers (its newest state
    // from the history, or the next heartbeat).
    let domain = faultmon_config::ipc::domain_config(&d.config().daemon).unwrap();
    let node = faultmon_client::ports::node(&domain, "probe").unwrap();
    let existing = node
        .service_builder(&"faultmon/safety".try_into().unwrap())
        .publish_subscribe::<faultmon_contract::SafetyState>()
        .open();
    assert!(
        existing.is_ok(),
        "the safety service exists (opened, not created) when READY=1 arrives"
    );
    let mut c = SafetyClient::open(&d.config(), Duration::from_millis(100)).unwrap();
    let got = wait_for(Duration::from_millis(500), || c.poll().ok().flatten());
    assert!(
        got.is_some(),
        "the safety state is there when READY=1 arrives"
    );
    collect(&sock, ready_at + Duration::from_millis(1500), &mut msgs);
    assert!(
        msgs.iter().any(|(_, m)| m.starts_with("STATUS=STALE")),
        "the state before any input: {msgs:?}"
    );
    let pings = msgs
        .iter()
        .filter(|(t, m)| m == "WATCHDOG=1" && *t > ready_at + Duration::from_millis(250))
        .count();
    // Every 100 ms (half of WATCHDOG_USEC) over 1.25 s.
    assert!((8..=16).contains(&pings), "{pings} pings: {msgs:?}");
    dm.signal(rustix::process::Signal::TERM);
    collect(
        &sock,
        Instant::now() + Duration::from_millis(500),
        &mut msgs,
    );
    assert!(msgs.iter().any(|(_, m)| m == "STOPPING=1"), "{msgs:?}");
    let (code, _) = dm.wait(Duration::from_secs(5));
    assert_eq!(code, Some(0));
}

#[test]
fn a_hung_loop_stops_the_watchdog_pings() {
    let _g = HangGuard::new("stall", 60);
    let d = Domain::new("stall", "", "");
    let sock_path = d.config_path.with_file_name("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(20)))
        .unwrap();
    let _dm = notify_daemon(&d, &sock_path, Some(500));
    let mut msgs = Vec::new();
    let ready_at = wait_for(Duration::from_secs(10), || {
        collect(&sock, Instant::now() + Duration::from_millis(20), &mut msgs);
        msgs.iter().find(|(_, m)| m == "READY=1").map(|(t, _)| *t)
    })
    .expect("READY=1");
    collect(&sock, ready_at + Duration::from_millis(2000), &mut msgs);
    let before = msgs
        .iter()
        .filter(|(t, m)| m == "WATCHDOG=1" && *t < ready_at + Duration::from_millis(450))
        .count();
    let after = msgs
        .iter()
        .filter(|(t, m)| m == "WATCHDOG=1" && *t > ready_at + Duration::from_millis(700))
        .count();
    assert!(before >= 3, "pings while the loop runs: {msgs:?}");
    assert_eq!(after, 0, "no ping from a hung loop: {msgs:?}");
}

fn shipped_config_text_enables_the_recorder() -> bool {
    let text = std::fs::read_to_string(root().join("config/faultmon.toml")).unwrap();
    toml::from_str::<faultmon_config::raw::RawConfig>(&text)
        .unwrap()
        .recorder
        .enabled
}
