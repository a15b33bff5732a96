//! The same verdicts whatever the delivery: the core concludes from the stamped data, so when a
//! sample arrives changes how late the monitor concludes, never what. Checked in the core on the
//! real RB-Kairos sessions (with and without an injected wheel fault) under random latency,
//! jitter and batching, and across processes: the real normal sessions published live, their
//! poses late, through the real daemon, and real wheel faults named the encoders by it.

use crate::util::{
    bin_for, kairos_data, kairos_sessions, root, Domain, HangGuard, Proc, CHILD_TIMEOUT,
};
use faultmon_config::Config;
use faultmon_lab::replay::{inject, replay_delivered, Delivery};
use faultmon_lab::replay_case::Injection;
use proptest::prelude::*;
use std::sync::OnceLock;

fn imu_config() -> &'static Config {
    static CFG: OnceLock<Config> = OnceLock::new();
    CFG.get_or_init(|| {
        Config::from_file(&root().join("config/examples/rb-kairos-imu.toml")).unwrap()
    })
}

fn sessions() -> &'static [faultmon_lab::recording::Recording] {
    static RECS: OnceLock<Vec<faultmon_lab::recording::Recording>> = OnceLock::new();
    RECS.get_or_init(|| match kairos_data() {
        Some(dir) => kairos_sessions(imu_config(), dir),
        None => Vec::new(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// Any pose latency up to 200 ms with ±20 ms of jitter, encoders and IMU up to 50 ms late,
    /// samples handed over in bursts of up to 4, the streams in any order when they arrive
    /// together (every input within its deadline and the gyro's within `imu.max_wait_ms`): the
    /// very same verdicts, bit for bit, in the same order,
    /// as the recording's own timing, and so the same first FAULT.
    #[test]
    fn the_verdicts_are_the_same_whatever_the_delivery(
        session in 0usize..4,
        wheel_fault in proptest::bool::ANY,
        pose_ms in 0.0f64..200.0,
        jitter_ms in 0.0f64..20.0,
        encoder_ms in 0u64..50,
        imu_ms in 0u64..50,
        batch in 1usize..=4,
        seed in any::<u64>(),
        ties in 0usize..6,
    ) {
        let recs = sessions();
        prop_assume!(!recs.is_empty());
        let cfg = imu_config();
        let clean = &recs[session % recs.len()];
        let rec = if wheel_fault {
            let (first, last) = clean.span_ns();
            inject(clean, &Injection::Scale { wheel: 1, eps: -0.2, onset_ns: first + (last - first) / 3 })
        } else {
            clean.clone()
        };
        use faultmon_lab::replay::Stream::{Encoders, Imu, Pose};
        let orders = [
            [Pose, Imu, Encoders],
            [Pose, Encoders, Imu],
            [Imu, Pose, Encoders],
            [Imu, Encoders, Pose],
            [Encoders, Pose, Imu],
            [Encoders, Imu, Pose],
        ];
        let delivery = Delivery {
            encoder_latency_ns: encoder_ms * 1_000_000,
            imu_latency_ns: imu_ms * 1_000_000,
            batch,
            ties: orders[ties],
            ..Delivery::pose_latency(pose_ms, jitter_ms, seed)
        };
        let base = replay_delivered(cfg, &rec, &Delivery::RECORDED);
        let late = replay_delivered(cfg, &rec, &delivery);
        prop_assert!(base.verdicts.len() > 100);
        prop_assert_eq!(base.verdicts.len(), late.verdicts.len());
        for (a, b) in base.verdicts.iter().zip(&late.verdicts) {
            // Bit for bit, NaN included (a verdict without the gyro carries gyro_rad = NaN).
            prop_assert!(format!("{a:?}") == format!("{b:?}"), "{}: at t1 = {}: {:?} vs {:?} under {:?}", rec.name, a.observation.t1_ns, a, b, delivery);
        }
        let first = |r: &faultmon_lab::replay_case::ReplayResult| r.verdicts.iter().find(|v| v.fault).map(|v| v.observation.t1_ns);
        prop_assert_eq!(first(&base), first(&late));
        prop_assert_eq!(first(&base).is_some(), wheel_fault, "a −20 % wheel is found, normal driving is not");
    }
}

/// `faultmon ARGS` (or `faultmon-lab ARGS`) with its stdout and stderr piped.
fn piped(name: &str, args: &[&str]) -> Proc {
    Proc::spawn(
        name,
        std::process::Command::new(bin_for(args[0]))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped()),
    )
}

/// A daemon with `base` (the RB-Kairos IMU config) on a domain of its own: the domain, the
/// config's path and the daemon.
fn kairos_daemon(tag: &str, base: &str) -> (Domain, String, Proc) {
    let d = Domain::new(tag, "", "");
    let text = format!(
        "{base}\n[daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\nstate_file = \"{}\"\n",
        d.root.display(),
        d.prefix,
        d.dir().join("latch").display()
    );
    std::fs::write(&d.config_path, text).unwrap();
    let cfg = d.config_path.to_str().unwrap().to_string();
    let daemon = Proc::faultmon("daemon", &["run", "-c", &cfg]);
    (d, cfg, daemon)
}

/// Waits for a play to end (it must succeed), then stops the daemon and the watcher: the play's
/// output and the states the watcher printed.
fn finish(name: &str, play: Proc, daemon: Proc, watch: Proc) -> (String, String) {
    let (code, err, out) = play.wait_output(CHILD_TIMEOUT);
    assert_eq!(code, Some(0), "play {name}: {err}");
    daemon.signal(rustix::process::Signal::TERM);
    let (_, _) = daemon.wait(CHILD_TIMEOUT);
    watch.signal(rustix::process::Signal::TERM);
    let (_, _, states) = watch.wait_output(CHILD_TIMEOUT);
    (out, states)
}

/// Real wheel faults through the real daemon, published live with the poses late, in the two
/// sessions whose gyro bias has not settled at the onset (where the heading alone left the
/// source ambiguous at the 2 s mark): the state names the encoders after the FAULT and never
/// another source. The wait is printed, and bounded loosely (4 s of wall time, on a shared
/// machine): the 2 s of issue 33 is the latency table's, in the data's own time.
#[test]
fn real_wheel_faults_through_the_daemon_name_the_encoders() {
    if kairos_data().is_none() {
        return;
    }
    let _guard = HangGuard::new("real wheel faults through the daemon", 240);
    let base = std::fs::read_to_string(root().join("config/examples/rb-kairos-imu.toml")).unwrap();
    let plans = [
        ("window_plan_1", "scale:back_left:-0.1@0.5", "50"),
        ("normal_plan", "scale:front_right:-0.2@0.25", "150"),
    ];
    let mut runs = Vec::new();
    for (name, fault, latency) in plans {
        let (d, cfg, daemon) = kairos_daemon("named", &base);
        runs.push((name, fault, latency, d, cfg, daemon));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let mut live = Vec::new();
    for (name, fault, latency, d, cfg, daemon) in runs {
        let watch = piped("watch", &["watch", "-c", &cfg, "--duration", "120"]);
        let play = piped(
            "play",
            &[
                "play",
                "-c",
                &cfg,
                "--session",
                name,
                "--inject",
                fault,
                "--pose-latency-ms",
                latency,
                "--lead-ms",
                "1500",
            ],
        );
        live.push((name, fault, d, daemon, watch, play));
    }
    for (name, fault, d, daemon, watch, play) in live {
        let (out, states) = finish(name, play, daemon, watch);
        let at = |word: &str| {
            states.lines().find(|l| l.contains(word)).and_then(|l| {
                l.split_whitespace()
                    .next()
                    .and_then(|t| t.parse::<f64>().ok())
            })
        };
        let (Some(fault_s), Some(named_s)) = (at("FAULT"), at("source-encoders")) else {
            panic!("{name} {fault}: no FAULT naming the encoders\n{states}\n{out}");
        };
        for wrong in ["source-localization", "source-imu"] {
            assert!(!states.contains(wrong), "{name} {fault}: {wrong}\n{states}");
        }
        let wait = named_s - fault_s;
        println!("{name} {fault}: FAULT at {fault_s:.3} s, the encoders named {wait:.3} s later");
        assert!(
            (0.0..=4.0).contains(&wait),
            "{name} {fault}: {wait} s\n{states}"
        );
        drop(d);
    }
}

/// The four real normal sessions through the real daemon, published live with their poses 0,
/// 50 and 150 ms after their stamps (amcl on a real robot is 50–150 ms late): never a FAULT and
/// never the warning bit, once the monitor is OK — and it is OK, on real evidence.
#[test]
fn real_normal_sessions_through_the_daemon_never_warn_at_any_pose_latency() {
    if kairos_data().is_none() {
        return;
    }
    let _guard = HangGuard::new("real sessions through the daemon", 240);
    let base = std::fs::read_to_string(root().join("config/examples/rb-kairos-imu.toml")).unwrap();
    let names = [
        "normal_plan",
        "normal_plan_1",
        "window_plan",
        "window_plan_1",
    ];
    // Every run at once, each on a domain of its own: 13 daemons, 13 players, 13 watchers.
    let mut runs = Vec::new();
    // (pose latency, the extra flags of `play`): 0, 50 and 150 ms, and 50 ms with every stream
    // in bursts of three and the IMU 30 ms late (the encoders then run 60–100 ms ahead of the
    // gyro: with the gyro's wait counted in encoder time, window_plan warned and once faulted).
    let plans: [(u32, &[&str]); 4] = [
        (0, &[]),
        (50, &[]),
        (150, &[]),
        (50, &["--batch", "3", "--imu-latency-ms", "30"]),
    ];
    for (latency, extra) in plans {
        for name in names {
            if !extra.is_empty() && name != "window_plan" {
                continue;
            }
            let (d, cfg, daemon) = kairos_daemon(&format!("lat{latency}"), &base);
            runs.push((latency, extra, name, d, cfg, daemon));
        }
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    let mut live = Vec::new();
    for (latency, extra, name, d, cfg, daemon) in runs {
        let watch = piped("watch", &["watch", "-c", &cfg, "--duration", "120"]);
        let lat = latency.to_string();
        let mut args = vec![
            "play",
            "-c",
            &cfg,
            "--session",
            name,
            "--pose-latency-ms",
            &lat,
            "--lead-ms",
            "1500",
        ];
        args.extend_from_slice(extra);
        let play = piped("play", &args);
        live.push((latency, extra, name, d, daemon, watch, play));
    }
    let mut failures = Vec::new();
    for (latency, extra, name, d, daemon, watch, play) in live {
        let (out, states) = finish(name, play, daemon, watch);
        let lines: Vec<&str> = states.lines().collect();
        let ok = lines.iter().filter(|l| l.contains(" OK ")).count();
        let bad: Vec<&&str> = lines
            .iter()
            .filter(|l| l.contains("FAULT") || l.contains("warning"))
            .collect();
        if ok == 0 || !bad.is_empty() {
            failures.push(format!(
                "{name} at {latency} ms {extra:?}: {ok} OK transitions, {} FAULT/warning: {bad:?}\n{out}",
                bad.len()
            ));
        }
        drop(d);
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// `docs/results/latency.md` is `experiment --latency` rerun: at every pose latency the real
/// and the simulated sessions give the verdicts of the recorded timing, no FAULT or warning on normal driving, the
/// faults found as often and never blamed on a wrong source, and the source of ≥ 95 % of those
/// found named within 2 s of the first FAULT (the wheel faults that keep the readings consistent
/// excepted: the table reports them beside).
#[test]
fn the_committed_latency_table_is_a_rerun_and_latency_changes_no_verdict() {
    let recs = sessions();
    if recs.is_empty() {
        return;
    }
    let sim = Config::from_file(&root().join("config/examples/cobot-imu.toml")).unwrap();
    let rerun = faultmon_lab::experiment::latency::latency_markdown(
        imu_config(),
        "config/examples/rb-kairos-imu.toml",
        recs,
        &sim,
        "config/examples/cobot-imu.toml",
    );
    // The section a row is in: the wheel faults that keep the readings consistent are beyond the
    // 95 % target (only the heading can name them; docs/third-source.md).
    let mut section = "";
    for row in rerun.lines() {
        if row.starts_with("### ") {
            section = row;
        }
        if !(row.starts_with("| ") && row.contains(" ms")) {
            continue;
        }
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let identical = cells.iter().find(|c| c.contains(" of ")).unwrap();
        let (same, of) = identical.split_once(" of ").unwrap();
        assert_eq!(same, of, "a delivery changed verdicts: {row}");
        if cells.len() == 6 {
            assert_eq!((cells[3], cells[4]), ("0", "0"), "normal driving: {row}");
        } else {
            assert_eq!(cells[7], "0", "a wrong source: {row}");
            let (found, named): (u32, u32) = (cells[3].parse().unwrap(), cells[5].parse().unwrap());
            assert!(
                section.contains("kept consistent") || 100 * named >= 95 * found,
                "named within 2 s in {named} of {found}: {section} {row}"
            );
        }
    }
    crate::util::assert_results_page("latency.md", "--latency", &rerun);
}
