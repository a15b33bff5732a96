//! The shipped config, its documentation, and the errors a bad config gets.

use crate::util::{bin, root, shipped_config, OutputWithin, CHILD_TIMEOUT};
use faultmon_config::exit::Exit;
use faultmon_config::raw::{RawAlignment, RawDaemon, RawDetectors};
use faultmon_config::Config;
use std::collections::BTreeSet;
use std::process::Command;

fn keys(prefix: &str, v: &toml::Value, out: &mut BTreeSet<String>) {
    if let toml::Value::Table(t) = v {
        for (k, v) in t {
            let path = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.insert(path.clone());
            keys(&path, v, out);
        }
    }
}

#[test]
fn shipped_config_is_valid_and_spells_out_every_default() {
    let cfg = shipped_config();
    assert_eq!(cfg.kinematics.wheel_count(), 4);
    // The file writes every alignment and detector key with its default value: docs cannot drift.
    let text = std::fs::read_to_string(root().join("config/faultmon.toml")).unwrap();
    let raw: faultmon_config::raw::RawConfig = toml::from_str(&text).unwrap();
    assert_eq!(
        format!("{:?}", raw.alignment),
        format!("{:?}", RawAlignment::default())
    );
    assert_eq!(
        format!("{:?}", raw.detectors),
        format!("{:?}", RawDetectors::default())
    );
    assert_eq!(
        format!("{:?}", raw.daemon),
        format!("{:?}", RawDaemon::default())
    );
    // Every key the effective config has appears in the shipped file, and nothing else.
    let mut shipped = BTreeSet::new();
    keys(
        "",
        &toml::from_str::<toml::Value>(&text).unwrap(),
        &mut shipped,
    );
    let mut effective = BTreeSet::new();
    keys(
        "",
        &toml::Value::try_from(&cfg.raw).unwrap(),
        &mut effective,
    );
    assert_eq!(shipped, effective);
    // Keys of the custom geometry are documented in comments.
    // The [imu] section is documented commented out (the shipped robot has none): uncommented, it
    // is exactly the defaults, key for key.
    let block: String = text
        .lines()
        .skip_while(|l| *l != "# [imu]")
        .take_while(|l| l.starts_with('#'))
        .filter_map(|l| l.strip_prefix("# ").or(l.strip_prefix('#')))
        .map(|l| format!("{l}\n"))
        .collect();
    let imu: faultmon_config::raw::RawConfig = toml::from_str(&format!("{BASE}{block}"))
        .unwrap_or_else(|e| panic!("the commented [imu] block: {e}\n{block}"));
    assert_eq!(imu.imu, Some(faultmon_config::raw::RawImu::default()));
    let mut documented = BTreeSet::new();
    keys(
        "",
        &toml::from_str::<toml::Value>(&block).unwrap(),
        &mut documented,
    );
    let mut all = BTreeSet::new();
    keys("", &toml::Value::try_from(&imu).unwrap(), &mut all);
    all.retain(|k| k.starts_with("imu"));
    assert_eq!(documented, all, "every [imu] key documented");
    for k in [
        "lateral_constrained",
        "[[robot.wheels]]",
        "heading_deg",
        "roller_deg",
        "radius_m",
    ] {
        assert!(text.contains(k), "{k} undocumented");
    }
}

#[test]
fn example_configs_are_valid() {
    let dir = root().join("config/examples");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            Config::from_file(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            n += 1;
        }
    }
    assert!(n >= 3, "one example per preset");
}

const BASE: &str = "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n";

#[test]
fn every_bad_value_names_its_key_and_range() {
    let cases: &[(&str, &str, &str)] = &[
        ("", "[detectors.paper]\nsigma2 = [0.001, 0.0, 0.001]\n", "detectors.paper.sigma2[1] (y)"),
        ("", "[detectors.paper]\np_thresh = [0.01, 0.01, 1.0]\n", "≥ 1e-15 and < 1"),
        ("", "[detectors.paper]\np_thresh = [0.01, 1e-300, 0.01]\n", "detectors.paper.p_thresh[1] (y)"),
        ("", "[detectors.wheel]\nseq_noise_m = 1e-300\n", "detectors.wheel.seq_noise_m = 0.000"),
        ("", "[detectors.wheel]\nseq_noise_m = 1e-300\n", "could never fire"),
        ("", "[detectors.window]\nwindow_s = 0.01\n", "detectors.window.window_s = 0.01 is out of range"),
        ("", "[detectors.cusum]\nthreshold = [0.1, 1e-200, 0.1]\n", "detectors.cusum.threshold[1] (y)"),
        ("", "[daemon]\nevidence_floor = 0.0\n", "daemon.evidence_floor = 0 is out of range: between 0.05 and 0.9"),
        ("", "[daemon]\npose_service = \"robot/encoders\"\n", "daemon.pose_service: \"robot/encoders\" is already the name of daemon.encoder_service"),
        ("", "[imu]\nservice = \"faultmon/safety\"\n", "imu.service: \"faultmon/safety\" is the daemon's own service for the safety state (daemon.service_prefix + \"/safety\")"),
        ("", "[daemon]\nservice_prefix = \"robot\"\nencoder_service = \"robot/heading/bias\"\n", "daemon.encoder_service: \"robot/heading/bias\" is the daemon's own service for the gyro bias"),
        ("", "[daemon]\nservice_prefix = \"faultmon/\"\n", "daemon.service_prefix: \"faultmon/\": must be a service name without a leading or trailing \"/\""),
        ("", "[daemon]\nsafety_service = \"faultmon/safety\"\n", "daemon.safety_service: this key was removed: the daemon's own services are named from one key now, daemon.service_prefix"),
        ("", "[daemon]\nheading_service = \"x/heading\"\n", "set service_prefix = \"…\" if yours are not under faultmon/"),
        ("", "[imu]\nattribution_z = 2.0\n", "imu.attribution_z: this key was removed: moved: write it as z = … under [detectors.attribution]"),
        ("", "[imu]\njump_z = 2.0\n", "imu.jump_z: this key was removed: moved: write it as jump_z = … under [detectors.attribution]"),
        ("", "[detectors.attribution]\npersist = 0\n", "detectors.attribution.persist = 0 is out of range: between 1 and 1000 fault verdicts"),
        ("", "[detectors.attribution]\nconsistency_noise_m = -0.001\n", "detectors.attribution.consistency_noise_m = -0.001 is out of range: 0 (off) or between 1e-6 and 10 m"),
        ("", "[detectors.attribution]\nconsistency_noise_m = 1e-9\n", "detectors.attribution.consistency_noise_m = 0.000000001 is out of range"),
        ("", "[detectors.band]\nmu_minus = [0.002, -0.001, -0.001]\n", "detectors.band.mu_minus[0] (x)"),
        ("", "[detectors]\nactive = [\"paper\", \"bogus\"]\n", "detectors.active[1]"),
        ("", "[detectors]\nactive = []\n", "detectors.active"),
        ("", "[detectors]\nactive = [\"cusum\", \"cusum\"]\n", "listed twice"),
        ("", "[alignment]\nmax_pose_interval_ms = -1.0\n", "alignment.max_pose_interval_ms"),
        ("", "[alignment]\nrepeat_hold_ms = 900.0\n", "≤ alignment.max_pose_interval_ms"),
        ("", "[alignment]\nencoder_history = 2\n", "between 16 and 1000000"),
        ("", "[detectors.wheel]\nmargin = 1.5\n", "detectors.wheel.margin"),
        ("", "[detectors.window]\nwindow_s = nan\n", "detectors.window.window_s"),
        ("", "[detectors.cusum]\nthreshold = [0.1, 0.1]\n", "detectors.cusum.threshold"),
        ("", "[detectors.paper]\nsigma2 = [0.001, 0.001, 0.001, 0.001]\n", "expected exactly 3 numbers (x, y, theta), found 4"),
        ("", "[detectors.paper]\nsigma2 = [0.001, 0.001, 0.001, 0.001]\n", "case:"),
        ("", "[daemon]\nheartbeat_ms = 1e-9\n", "daemon.heartbeat_ms = 0.000000001 is out of range: must be ≥ 1"),
        ("", "[daemon]\npoll_ms = 0.5\n", "daemon.poll_ms: this key was removed: the loop has one wake-up interval now, daemon.heartbeat_ms"),
        ("", "[daemon]\nstatus_ms = 0.01\n", "daemon.status_ms"),
        ("", "[daemon]\nobservation_deadline_ms = 300.0\n", "daemon.observation_deadline_ms = 300 is out of range: must be ≥ alignment.max_pose_interval_ms"),
        ("", "[daemon]\nstate_file = \"relative/latch\"\n", "daemon.state_file"),
        ("", "[daemon]\nrestart_interlock = 1\n", "restart_interlock"),
        ("", "[detectors.paper]\nsigma = 1\n", "unknown field `sigma`"),
        ("[robot]\ngeometry = \"hexapod\"\n", "", "robot.geometry"),
        ("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_width_m = 0.2\n", "", "robot.half_length_m"),
        ("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.0\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n", "", "robot.wheel_radius_m"),
        (
            "[robot]\ngeometry = \"differential\"\nwheel_radius_m = 0.1\nhalf_width_m = 0.2\nhalf_length_m = 0.1\n",
            "",
            "robot.half_length_m",
        ),
        (
            "[robot]\ngeometry = \"custom\"\n[[robot.wheels]]\nname = \"a\"\nx_m = 0.0\ny_m = 0.2\nheading_deg = 0.0\nradius_m = 0.1\n[[robot.wheels]]\nname = \"b\"\nx_m = 0.0\ny_m = -0.2\nheading_deg = 0.0\nradius_m = -0.1\n",
            "",
            "robot.wheels[1].radius_m",
        ),
        (
            "[robot]\ngeometry = \"custom\"\n[[robot.wheels]]\nname = \"a\"\nx_m = 0.0\ny_m = 0.2\nheading_deg = 0.0\nradius_m = 0.1\n[[robot.wheels]]\nname = \"b\"\nx_m = 0.0\ny_m = -0.2\nheading_deg = 0.0\nradius_m = 0.1\n",
            "",
            "determine only 2 of the 3",
        ),
        (
            "[robot]\ngeometry = \"custom\"\nlateral_constrained = true\n[[robot.wheels]]\nname = \"a\"\nx_m = 0.0\ny_m = 0.2\nheading_deg = 0.0\nradius_m = 0.1\n[[robot.wheels]]\nname = \"a\"\nx_m = 0.0\ny_m = -0.2\nheading_deg = 0.0\nradius_m = 0.1\n",
            "",
            "wheel 1 ('a') repeats wheel 0 ('a')",
        ),
        ("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\nwheels = []\n", "", "robot.wheels"),
        ("", "[extra]\nx = 1\n", "unknown field `extra`"),
        ("", "[recorder]\npre_s = 0.0\n", "recorder.pre_s = 0 is out of range: must be > 0 and ≤ 600"),
        ("", "[recorder]\npost_s = 61.0\n", "recorder.post_s = 61 is out of range: must be ≥ 0 and ≤ 60"),
        ("", "[recorder]\nmax_files = 0\n", "recorder.max_files = 0 is out of range"),
        ("", "[recorder]\nmax_bytes = 100\n", "recorder.max_bytes = 100 is out of range: must be ≥ 4096"),
        ("", "[recorder]\nmax_input_hz = 10000.0\npre_s = 600.0\n", "6050000 samples per input, about 14520 MB of rings; at most 200000"),
        ("", "[recorder]\nmax_input_hz = 6000.0\n", "recorder.max_input_hz: (pre_s + post_s) × max_input_hz = 210000 samples"),
        ("", "[recorder]\ndirectory = \"relative\"\n", "recorder.directory"),
        ("", "[recorder]\nbytes = 1\n", "unknown field `bytes`"),
        ("", "[ros]\njoints = { middle = \"j\" }\n", "ros.joints.middle: no wheel is named \"middle\""),
        ("", "[ros]\npose_topic = \"\"\n", "ros.pose_topic"),
        ("", "[daemon]\nservice_prefix = \"\"\n", "daemon.service_prefix"),
        ("", "[detectors]\nwarn_fraction = 0.0\n", "detectors.warn_fraction = 0 is out of range: must be > 0 and ≤ 1"),
        ("", "[detectors]\nactive = [\"cusum\", \"heading\"]\n", "\"heading\" needs an IMU"),
        ("", "[imu]\ndeadline_ms = 0.5\n", "imu.deadline_ms = 0.5 is out of range: must be ≥ 1"),
        ("", "[imu]\nmax_wait_ms = 900.0\n", "imu.max_wait_ms = 900 is out of range: must be > 0 and ≤ alignment.max_pose_interval_ms (500)"),
        ("", "[imu]\nhistory = 3\n", "imu.history = 3 is out of range"),
        ("", "[imu]\ngyro_bias_rad_s = 0.5\n", "imu.gyro_bias_rad_s = 0.5 is out of range: |value| must be ≤ imu.bias_limit_rad_s (0.02)"),
        ("", "[imu]\ngyro_scale = 0.0\n", "imu.gyro_scale"),
        ("", "[imu]\nbias_tau_still_s = -1.0\n", "imu.bias_tau_still_s"),
        ("", "[imu.heading]\nthreshold = [0.05, 0.0, 0.05]\n", "imu.heading.threshold[1] (localization-gyro) = 0 is out of range"),
        ("", "[imu.heading]\nmu_minus = [0.01, -0.001, -0.001]\n", "imu.heading.mu_minus[0] (encoders-gyro)"),
        ("", "[imu]\ngyro = 1\n", "unknown field `gyro`"),
    ];
    for (robot, rest, want) in cases {
        let text = format!("{}{}", if robot.is_empty() { BASE } else { robot }, rest);
        let err = Config::from_toml(&text, "case")
            .expect_err(want)
            .to_string();
        assert!(err.contains(want), "expected {want:?} in: {err}");
    }
    // The custom layout that the failing cases spoil is itself valid when lateral motion is constrained.
    let ok = "[robot]\ngeometry = \"custom\"\nlateral_constrained = true\n[[robot.wheels]]\nname = \"a\"\nx_m = 0.0\ny_m = 0.2\nheading_deg = 0.0\nradius_m = 0.1\n[[robot.wheels]]\nname = \"b\"\nx_m = 0.0\ny_m = -0.2\nheading_deg = 0.0\nradius_m = 0.1\n";
    Config::from_toml(ok, "ok").unwrap();
}

#[test]
fn check_config_exits_64_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("faultmon-cc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        format!("{BASE}[detectors.paper]\np_thresh = [0.01, 2.0, 0.01]\n"),
    )
    .unwrap();
    let out = Command::new(bin())
        .arg("check-config")
        .arg(&bad)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert_eq!(out.status.code(), Some(i32::from(Exit::Usage.code())));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("detectors.paper.p_thresh[1]") && err.contains("and < 1"),
        "{err}"
    );

    let missing = Command::new(bin())
        .arg("check-config")
        .arg(dir.join("nope.toml"))
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert_eq!(missing.status.code(), Some(i32::from(Exit::Usage.code())));

    let good = Command::new(bin())
        .arg("check-config")
        .arg(root().join("config/faultmon.toml"))
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(good.status.success());
    let text = String::from_utf8_lossy(&good.stdout);
    // The effective config is itself a valid config.
    Config::from_toml(&text, "effective").unwrap();
    assert!(text.contains("front_left") && text.contains("p_thresh"));
    std::fs::remove_dir_all(&dir).ok();
}

/// `check-config` refuses what `run` would refuse (exit 64, naming the key), and neither panics:
/// names iceoryx2 rejects, a root path iceoryx2 cannot build paths under, an iceoryx2 config that
/// is not text; a TOML syntax error is one line with file:line:column.
#[test]
fn check_config_and_run_refuse_the_same_domains_without_panicking() {
    let _g = crate::util::HangGuard::new("config_file::domains", 90);
    let dir = std::env::temp_dir().join(format!("faultmon-cc-domain-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, b"\x7fELF\x02\x01\x01\x00\x00\xff\xfe[global]\x00").unwrap();
    let long_root = format!("/tmp/{}/", "r".repeat(165));
    let cases: Vec<(String, &str)> = vec![
        (
            format!("iceoryx2_root_path = \"{long_root}\""),
            "daemon.iceoryx2_root_path",
        ),
        (
            format!(
                "iceoryx2_root_path = \"/tmp/{}/\"\niceoryx2_prefix = \"{}\"",
                "r".repeat(40),
                "p".repeat(30)
            ),
            "at most 70",
        ),
        (
            format!("iceoryx2_config = \"{}\"", binary.display()),
            "daemon.iceoryx2_config",
        ),
        (
            format!(
                "iceoryx2_config = \"{}\"",
                dir.join("absent.toml").display()
            ),
            "daemon.iceoryx2_config",
        ),
        (
            "encoder_service = \"iox2://robot/encoders\"".into(),
            "daemon.encoder_service",
        ),
        (
            format!("node_name = \"{}\"", "n".repeat(200)),
            "daemon.node_name",
        ),
        (
            format!("node_name = \"{}\"", "n".repeat(125)),
            "daemon.node_name",
        ),
        (
            "iceoryx2_root_path = \"/proc/faultmon/\"".into(),
            "is under /proc, a kernel file system",
        ),
        (
            format!("iceoryx2_root_path = \"{}/\"", binary.display()),
            "is a regular file, not a directory",
        ),
        (
            "[imu]\nservice = \"robot/encoders\"".into(),
            "imu.service: \"robot/encoders\" is already the name of daemon.encoder_service",
        ),
        (
            "encoder_service = \"faultmon/status\"".into(),
            "daemon.encoder_service: \"faultmon/status\" is the daemon's own service for diagnostics",
        ),
    ];
    for (i, (daemon, want)) in cases.iter().enumerate() {
        let path = dir.join(format!("case{i}.toml"));
        std::fs::write(&path, format!("{BASE}[daemon]\n{daemon}\n")).unwrap();
        for cmd in [vec!["check-config"], vec!["run", "--config"]] {
            let out = Command::new(bin())
                .args(&cmd)
                .arg(&path)
                .env("FAULTMON_DIE_WITH_PARENT", "1")
                .output_within(CHILD_TIMEOUT)
                .unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(i32::from(Exit::Usage.code())),
                "{cmd:?} {daemon}: {err}"
            );
            assert!(
                err.contains(want),
                "{cmd:?} {daemon}: expected {want:?} in {err}"
            );
            assert!(!err.contains("panicked"), "{err}");
        }
    }
    // A syntax error: one line, file:line:column and the problem.
    let path = dir.join("syntax.toml");
    std::fs::write(&path, format!("{BASE}[daemon]\nheartbeat_ms = = 3\n")).unwrap();
    let out = Command::new(bin())
        .arg("check-config")
        .arg(&path)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert_eq!(out.status.code(), Some(i32::from(Exit::Usage.code())));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    let line = BASE.lines().count() + 2;
    assert!(
        err.contains(&format!("{}:{line}:", path.display())),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig { cases: 200, ..Default::default() })]

    /// Any root path, prefix, service or node name and any iceoryx2 config file content: a
    /// clear error or a usable domain, never a panic.
    #[test]
    fn any_domain_setting_is_refused_or_usable_never_a_panic(
        root in "/[a-z/_.\\-]{0,200}",
        prefix in "[A-Za-z0-9_.\\-]{1,64}",
        service in "\\PC{1,260}",
        node in "[a-z\\-]{1,200}",
        file in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..300),
        use_file in proptest::prelude::any::<bool>(),
    ) {
        let dir = std::env::temp_dir().join(format!("faultmon-pp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("iox2.toml");
        std::fs::write(&f, &file).unwrap();
        let esc = |s: &str| s.replace('\\', "\\\\").replace('"', "\\\"");
        let text = format!(
            "{BASE}[daemon]\niceoryx2_root_path = \"{}\"\niceoryx2_prefix = \"{}\"\nencoder_service = \"{}\"\nnode_name = \"{}\"\n{}",
            esc(&root), esc(&prefix), esc(&service), esc(&node),
            if use_file { format!("iceoryx2_config = \"{}\"\n", f.display()) } else { String::new() }
        );
        if let Ok(cfg) = Config::from_toml(&text, "pp") {
            if let Ok(domain) = faultmon_config::ipc::domain_config(&cfg.daemon) {
                let root = domain.global.root_path().to_string();
                proptest::prop_assert!(root.len() + domain.global.prefix.len() <= 71);
            }
        }
    }
}

/// The core's own test parameters (`faultmon_core::testing`) are the config's defaults: the core
/// cannot read a config, so this keeps the two in step.
#[test]
fn the_core_s_test_parameters_are_the_config_defaults() {
    let cfg = Config::from_toml(BASE, "t").unwrap();
    assert_eq!(cfg.detectors, faultmon_core::testing::detectors());
    assert_eq!(cfg.alignment, faultmon_core::testing::alignment());
    assert!(cfg.imu.is_none(), "no [imu]: no IMU");
    let with = Config::from_toml(&format!("{BASE}[imu]\n"), "t").unwrap();
    let imu = with.imu.as_ref().unwrap();
    assert_eq!(imu.heading, faultmon_core::testing::heading());
    assert_eq!(imu.service, "robot/imu");
    assert_eq!(with.daemon.domain.imu_service, "robot/imu");
    let off = Config::from_toml(&format!("{BASE}[imu]\nservice = \"\"\n"), "t").unwrap();
    assert!(off.imu.is_none(), "an empty service: no IMU");
    assert_eq!(
        cfg.kinematics.jacobian(),
        faultmon_core::testing::omni4().jacobian()
    );
}

/// The manual (docs/contract.md) lists every exit code the program uses (`faultmon_config::exit::Exit`).
#[test]
fn the_manual_lists_every_exit_code() {
    let readme = std::fs::read_to_string(root().join("docs/contract.md")).unwrap();
    let line = readme
        .lines()
        .find(|l| l.starts_with("- Exit codes:"))
        .expect("an exit-code line in docs/contract.md");
    let para: String = readme
        .split(line)
        .nth(1)
        .map(|rest| {
            format!(
                "{line} {}",
                rest.lines()
                    .skip(1)
                    .take_while(|l| l.starts_with("  "))
                    .collect::<Vec<_>>()
                    .join(" ")
            )
        })
        .unwrap();
    for e in Exit::ALL {
        assert!(
            para.contains(&format!(" {} ", e.code())),
            "exit code {} ({e:?}) is not in docs/contract.md: {para}",
            e.code()
        );
    }
}

/// Every way a command line can be wrong exits 64 with one line naming what is wrong — the
/// argument parser's own errors included (its default, 2, is not in the unit's
/// `RestartPreventExitStatus`, so a bad `ExecStart` would restart forever) — and each lab
/// tool's failure carries the code its error type assigns.
#[test]
fn bad_command_lines_exit_64_naming_the_argument() {
    let cfg = root().join("config/faultmon.toml");
    let cfg = cfg.to_str().unwrap();
    let usage = Some(i32::from(Exit::Usage.code()));
    for (args, needle) in [
        (vec!["run", "--no-such-flag"], "--no-such-flag"),
        (vec!["no-such-command"], "no-such-command"),
        (vec!["sim", "--config", cfg, "--fault", "scale:1:-0.1"], "@"),
        (
            vec!["sim", "--config", cfg, "--fault", "scale:nowheel:-0.1@5"],
            "nowheel",
        ),
        (
            vec![
                "sim",
                "--config",
                cfg,
                "--encoder-hz",
                "0",
                "--duration",
                "1",
            ],
            "--encoder-hz 0",
        ),
        (
            vec!["soak", "--config", cfg, "--speed", "1000"],
            "--speed 1000",
        ),
        (
            vec!["tune", "--config", cfg, "--false-alarms-per-hour=-1"],
            "--false-alarms-per-hour",
        ),
        (vec!["replay", "--inject", "collision"], "collision"),
    ] {
        let out = Command::new(crate::util::bin_for(args[0]))
            .args(&args)
            .output_within(CHILD_TIMEOUT)
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), usage, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    // `--help` is an answer, not an error.
    let help = Command::new(bin())
        .arg("--help")
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(help.status.success());
    // A directory without a recording is "no input" (66), naming the directory.
    let empty = std::env::temp_dir().join(format!("faultmon-norec-{}", std::process::id()));
    std::fs::create_dir_all(&empty).unwrap();
    let out = Command::new(crate::util::lab_bin())
        .args(["calibrate", "--data", empty.to_str().unwrap()])
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(i32::from(Exit::NoInput.code())),
        "{err}"
    );
    assert!(err.contains("no recording"), "{err}");
    std::fs::remove_dir_all(&empty).ok();
}
