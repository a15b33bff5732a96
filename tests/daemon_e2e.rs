//! End to end across processes: the real `faultmon run`, mock publishers in their own
//! processes (`faultmon-lab sim`, or a raw publisher written here without the project's types), and
//! a consumer (this test process through `faultmon_client`, and the `faultmon reset` binary).
//! Each test has its own iceoryx2 root path and prefix; children die with the test.

use crate::util::{bin, wait_for, Domain, HangGuard, OutputWithin, Proc, CHILD_TIMEOUT};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::SafetyClient;
use faultmon_contract::{cause, state, SafetyState};
use rustix::process::Signal;
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

pub(crate) fn daemon(d: &Domain) -> Proc {
    Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    )
}

pub(crate) fn sim(d: &Domain, extra: &[&str]) -> Proc {
    let mut args = vec!["sim", "--config", d.config_path.to_str().unwrap()];
    args.extend_from_slice(extra);
    Proc::faultmon("sim", &args)
}

pub(crate) fn client(d: &Domain) -> SafetyClient {
    wait_for(5 * SECOND, || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .expect("open the safety service")
}

/// Waits until the newest fresh state satisfies `pred`.
pub(crate) fn wait_state(
    c: &mut SafetyClient,
    timeout: Duration,
    pred: impl Fn(&SafetyState) -> bool,
) -> Option<SafetyState> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Ok(Some(s)) = c.wait(Duration::from_millis(10)) {
            if monotonic_ns().saturating_sub(s.stamp_ns) < 200_000_000 && pred(&s) {
                return Some(s);
            }
        }
    }
    None
}

#[test]
fn fault_reaches_the_consumer_and_stays_until_reset() {
    let _g = HangGuard::new("fault_reaches_the_consumer_and_stays_until_reset", 120);
    let d = Domain::new("fault", "", "");
    let _daemon = daemon(&d);
    let _sim = sim(&d, &["--seed", "3", "--fault", "scale:1:-0.3@8"]);
    let mut c = client(&d);
    let ok = wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK)
        .expect("normal driving reaches OK");
    assert_eq!(ok.cause, 0);
    // Normal driving until the onset at 8 s: no fault, motion allowed.
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(6) {
        let s = c.wait(Duration::from_millis(10)).unwrap().unwrap();
        assert_ne!(s.state, state::FAULT, "false alarm before the onset: {s:?}");
    }
    let fault =
        wait_state(&mut c, 25 * SECOND, |s| s.state == state::FAULT).expect("ε = −0.3 detected");
    assert!(
        fault.cause & (cause::FAULT_X | cause::FAULT_Y | cause::FAULT_THETA | cause::FAULT_WHEEL)
            != 0
    );
    assert!(!c.motion_allowed(monotonic_ns()));
    // Latched: FAULT for the next two seconds whatever the statistics do.
    let t = Instant::now();
    while t.elapsed() < 2 * SECOND {
        let s = c.wait(Duration::from_millis(10)).unwrap().unwrap();
        assert_eq!(s.state, state::FAULT);
    }
    let out = std::process::Command::new(bin())
        .args(["reset", "--config", d.config_path.to_str().unwrap()])
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(
        out.status.success(),
        "reset: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("reset confirmed"));
    // Statistics cleared: not FAULT right after the reset; the fault persists, so it is found again.
    let after = wait_state(&mut c, 2 * SECOND, |s| s.cause & cause::RESET_ACK != 0)
        .expect("reset acknowledged");
    assert_ne!(after.state, state::FAULT);
    wait_state(&mut c, 30 * SECOND, |s| s.state == state::FAULT)
        .expect("the persisting fault is detected again");
}

/// A localization that publishes at 100 Hz (ten times the rate the shipped thresholds were tuned
/// at) with 1 kHz encoders: the body-space CUSUM still finds ε = −0.2 in under a second or two,
/// because its allowance is per unit of time. With an allowance per observation (what
/// `reference_interval_s = 0.01` reproduces at 100 Hz) each residual sat below it and only the
/// wheel tests fired, 3–7 s after the onset in the rate study.
#[test]
fn a_fault_is_found_as_fast_with_poses_at_100_hz() {
    let _g = HangGuard::new("a_fault_is_found_as_fast_with_poses_at_100_hz", 120);
    let d = Domain::new("rate100", "", "");
    let _daemon = daemon(&d);
    let started = Instant::now();
    let _sim = sim(
        &d,
        &[
            "--seed",
            "3",
            "--pose-hz",
            "100",
            "--encoder-hz",
            "1000",
            "--fault",
            "scale:1:-0.2@8",
        ],
    );
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("normal driving reaches OK");
    let fault =
        wait_state(&mut c, 25 * SECOND, |s| s.state == state::FAULT).expect("ε = −0.2 detected");
    let after_onset = started.elapsed().as_secs_f64() - 8.0;
    assert!(after_onset > -0.5, "a FAULT before the onset: {fault:?}");
    assert!(
        fault.cause & (cause::FAULT_X | cause::FAULT_Y | cause::FAULT_THETA) != 0,
        "the body-space CUSUM did not fire at 100 Hz poses: {}",
        cause::names(fault.cause, ", ")
    );
    assert!(
        after_onset < 2.5,
        "found {after_onset:.2} s after the onset at 100 Hz poses"
    );
}

#[test]
fn killed_pose_publisher_goes_stale_within_deadline_and_recovers() {
    let _g = HangGuard::new("killed_pose_publisher", 90);
    let d = Domain::new("stale", "", "");
    let _daemon = daemon(&d);
    let epoch = monotonic_ns().to_string();
    let _enc = sim(&d, &["--streams", "encoders", "--epoch-ns", &epoch]);
    let pose = sim(&d, &["--streams", "pose", "--epoch-ns", &epoch]);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("OK with both publishers");
    // Hold OK for a second, then kill the pose publisher.
    std::thread::sleep(SECOND);
    let killed = Instant::now();
    pose.signal(Signal::KILL);
    let stale =
        wait_state(&mut c, 3 * SECOND, |s| s.state == state::STALE).expect("STALE after the kill");
    let took = killed.elapsed();
    assert!(
        stale.cause & cause::POSE_STALE != 0 && stale.cause & cause::ENCODERS_STALE == 0,
        "{stale:?}"
    );
    // Deadline 500 ms; the last pose may have been 100 ms before the kill; margin for a loaded CI.
    assert!(
        took < Duration::from_millis(500 + 400),
        "STALE after {took:?}"
    );
    assert!(!c.motion_allowed(monotonic_ns()));
    drop(pose);
    let _pose = sim(&d, &["--streams", "pose", "--epoch-ns", &epoch]);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("OK again after the restart");
}

#[test]
fn dead_daemon_stops_the_robot_and_a_restarted_one_serves() {
    let _g = HangGuard::new("dead_daemon", 90);
    let d = Domain::new("dead", "", "");
    let first = daemon(&d);
    let _sim = sim(&d, &[]);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("OK");
    assert!(c.motion_allowed(monotonic_ns()));
    let killed = Instant::now();
    first.signal(Signal::KILL);
    let stopped = wait_for(2 * SECOND, || {
        (!c.motion_allowed(monotonic_ns())).then(|| killed.elapsed())
    })
    .expect("motion refused");
    // Client timeout 100 ms after the last state (published every ≤ 20 ms).
    assert!(stopped < Duration::from_millis(100 + 150), "{stopped:?}");
    // Stays refused while no monitor runs.
    std::thread::sleep(Duration::from_millis(300));
    assert!(!c.motion_allowed(monotonic_ns()));
    drop(first);
    let _second = daemon(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK)
        .expect("a restarted daemon serves again");
    assert!(c.motion_allowed(monotonic_ns()));
}

#[test]
fn second_daemon_on_the_same_services_is_refused() {
    let _g = HangGuard::new("second_daemon", 60);
    let d = Domain::new("second", "", "");
    let _first = daemon(&d);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |_| true).expect("first daemon publishing");
    let (code, err) = daemon(&d).wait(10 * SECOND);
    assert_eq!(code, Some(69), "{err}");
    assert!(err.contains("another faultmon is running"), "{err}");
}

#[test]
fn a_second_daemon_under_its_own_service_prefix_is_heard_only_by_its_own_clients() {
    let _g = HangGuard::new("service_prefix", 60);
    let d = Domain::new("prefix", "", "");
    let first = daemon(&d);
    let _sim = sim(&d, &["--seed", "3"]);
    // One robot, one domain, a second monitor with its own names and no inputs of its own.
    let d2 = d.sibling(
        "second.toml",
        "node_name = \"faultmon2\"\nservice_prefix = \"arm/faultmon\"\n\
         encoder_service = \"arm/encoders\"\npose_service = \"arm/pose\"",
        "",
    );
    let cfg2 = d2.config();
    assert_eq!(cfg2.daemon.domain.safety_service(), "arm/faultmon/safety");
    let second = daemon(&d2);
    let mut c1 = client(&d);
    let mut c2 = client(&d2);
    wait_state(&mut c1, 5 * SECOND, |s| s.state == state::OK).expect("the first is OK");
    // The second hears no inputs: STALE, never the first's OK.
    let s2 = wait_state(&mut c2, 5 * SECOND, |_| true).expect("the second publishes");
    assert_eq!(s2.state, state::STALE, "{s2:?}");
    let start = Instant::now();
    while start.elapsed() < SECOND {
        assert!(
            !c2.motion_allowed(monotonic_ns()),
            "the second's client saw OK"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(c1.motion_allowed(monotonic_ns()));
    // Its own safety service is its own: killing the first stops the first's client only.
    first.signal(Signal::KILL);
    wait_for(2 * SECOND, || {
        (!c1.motion_allowed(monotonic_ns())).then_some(())
    })
    .expect("the first's client stops");
    assert!(wait_state(&mut c2, SECOND, |s| s.state == state::STALE).is_some());
    drop(second);
}

#[test]
fn bad_config_exits_64_naming_the_key() {
    let d = Domain::new("badcfg", "heartbeat_ms = 0.0", "");
    let (code, err) = daemon(&d).wait(10 * SECOND);
    assert_eq!(code, Some(64));
    assert!(
        err.contains("daemon.heartbeat_ms") && err.contains("≥ 1"),
        "{err}"
    );
}

#[test]
fn sighup_reloads_thresholds_and_keeps_the_old_config_when_invalid() {
    let _g = HangGuard::new("sighup", 90);
    let d = Domain::new("hup", "", "");
    let dm = daemon(&d);
    let _sim = sim(&d, &["--seed", "5"]);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("OK");
    // An invalid file: refused, the old config stays, still OK.
    std::fs::write(&d.config_path, "[robot]\ngeometry = \"hexapod\"\n").unwrap();
    dm.signal(Signal::HUP);
    std::thread::sleep(Duration::from_millis(500));
    assert!(wait_state(&mut c, SECOND, |s| s.state == state::OK).is_some());
    // A restart-only key changed: refused too.
    d.write_config("heartbeat_ms = 10.0", "");
    dm.signal(Signal::HUP);
    std::thread::sleep(Duration::from_millis(500));
    assert!(wait_state(&mut c, SECOND, |s| s.state == state::OK).is_some());
    // A CUSUM threshold far below normal noise: the same driving now faults.
    d.write_config("", "[detectors.cusum]\nthreshold = [0.001, 0.001, 0.001]\n");
    dm.signal(Signal::HUP);
    wait_state(&mut c, 10 * SECOND, |s| s.state == state::FAULT)
        .expect("the reloaded threshold takes effect");
    dm.signal(Signal::TERM);
    let (code, err) = dm.wait(10 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("config reload refused") && err.contains("robot.geometry"),
        "{err}"
    );
    assert!(
        err.contains("daemon.heartbeat_ms changed; it needs a restart"),
        "{err}"
    );
    assert!(err.contains("config reloaded"), "{err}");
}

#[test]
fn sigterm_stops_cleanly_and_leaves_no_files() {
    let _g = HangGuard::new("sigterm", 60);
    let d = Domain::new("term", "", "");
    let dm = daemon(&d);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |_| true).expect("publishing");
    drop(c);
    assert!(
        !d.leftovers().is_empty(),
        "the running daemon has its resources"
    );
    dm.signal(Signal::TERM);
    let (code, err) = dm.wait(10 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("faultmon stopping"), "{err}");
    let left = d.leftovers();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn realtime_options_are_applied_or_refused_clearly() {
    let _g = HangGuard::new("realtime", 60);
    // Obtainable here (the tests run as root; elsewhere a warning is logged and the daemon runs).
    let d = Domain::new(
        "rt",
        "",
        "[realtime]\nlock_memory = true\npriority = 5\ncpu_affinity = [0]\n",
    );
    let dm = daemon(&d);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |_| true).expect("daemon up with real-time options");
    dm.signal(Signal::TERM);
    let (code, err) = dm.wait(10 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("monitor thread pinned"), "{err}");
    assert!(
        err.contains("memory locked") || err.contains("real-time option not obtained"),
        "{err}"
    );
    assert!(
        err.contains("runs SCHED_FIFO") || err.contains("realtime.priority 5: SCHED_FIFO refused"),
        "{err}"
    );
    // A CPU that does not exist, required: the daemon refuses to run (exit 70), naming the option.
    let d = Domain::new(
        "rt2",
        "",
        "[realtime]\ncpu_affinity = [1000]\nrequired = true\n",
    );
    let (code, err) = daemon(&d).wait(10 * SECOND);
    assert_eq!(code, Some(70), "{err}");
    assert!(
        err.contains("realtime.cpu_affinity") && err.contains("realtime.required"),
        "{err}"
    );
    // Not required: a warning, and the daemon serves.
    let d = Domain::new("rt3", "", "[realtime]\ncpu_affinity = [1000]\n");
    let dm = daemon(&d);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |_| true).expect("daemon up despite the option");
    dm.signal(Signal::TERM);
    let (_, err) = dm.wait(10 * SECOND);
    assert!(err.contains("real-time option not obtained"), "{err}");
}

#[test]
fn busy_poll_mode_detects_goes_stale_and_stops_on_sigterm() {
    let _g = HangGuard::new("busy_poll", 90);
    let d = Domain::new("busy", "busy_poll = true", "");
    let dm = daemon(&d);
    let epoch = monotonic_ns().to_string();
    let _enc = sim(
        &d,
        &[
            "--streams",
            "encoders",
            "--epoch-ns",
            &epoch,
            "--fault",
            "scale:1:-0.3@4",
        ],
    );
    let pose = sim(&d, &["--streams", "pose", "--epoch-ns", &epoch]);
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("OK while spinning");
    wait_state(&mut c, 25 * SECOND, |s| s.state == state::FAULT).expect("ε = −0.3 detected");
    // Staleness is checked on every pass: the pose publisher's death adds its cause bit to the
    // latched FAULT.
    pose.signal(Signal::KILL);
    let stale = wait_state(&mut c, 3 * SECOND, |s| s.cause & cause::POSE_STALE != 0)
        .expect("pose staleness seen in busy-poll mode");
    assert_eq!(stale.state, state::FAULT, "the fault stays latched");
    drop(c);
    dm.signal(Signal::TERM);
    let (code, err) = dm.wait(10 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    // The log may be coloured on a terminal: compare without the escape sequences.
    let mut plain = String::new();
    let mut esc = false;
    for ch in err.chars() {
        match (esc, ch) {
            (false, '\u{1b}') => esc = true,
            (true, 'm') => esc = false,
            (false, _) => plain.push(ch),
            _ => {}
        }
    }
    assert!(plain.contains("busy_poll=true"), "{plain}");
    assert!(plain.contains("faultmon stopping"), "{plain}");
}

/// The telemetry service, next to each status: the thresholds in force, the wheels' intervals
/// and the daemon's own latency, consistent with each other and with the config.
#[test]
fn telemetry_carries_the_thresholds_and_the_daemon_s_latency() {
    let _g = HangGuard::new(
        "telemetry_carries_the_thresholds_and_the_daemon_s_latency",
        60,
    );
    let d = Domain::new("telemetry", "", "");
    let _daemon = daemon(&d);
    let _sim = sim(&d, &["--seed", "4"]);
    let cfg = d.config();
    let mut c = client(&d);
    wait_state(&mut c, 5 * SECOND, |s| s.state == state::OK).expect("normal driving reaches OK");
    let mut tel = faultmon_client::TelemetryClient::open(&cfg).unwrap();
    let mut status = faultmon_client::StatusClient::open(&cfg).unwrap();
    // Drive long enough for the wheel test's window (10 chunks of 1 s and 0.3 m of travel).
    let mut paired = None;
    let mut last_status = None;
    let start = Instant::now();
    while start.elapsed() < 20 * SECOND {
        let _ = c.wait(Duration::from_millis(20));
        if let Some(s) = status.latest().unwrap() {
            last_status = Some(s);
        }
        if let Some(t) = tel.latest().unwrap() {
            if last_status.is_some_and(|s| s.seq == t.status_seq && s.stamp_ns == t.stamp_ns)
                && t.wheel_ci_low[..4].iter().all(|v| v.is_finite())
            {
                paired = Some(t);
                break;
            }
        }
    }
    let t = paired.expect("a telemetry sample paired with its status, wheels evaluated");
    let det = &cfg.detectors;
    assert_eq!(t.cusum_threshold, det.cusum_threshold);
    assert_eq!(t.mu_minus, det.mu_minus);
    assert_eq!(t.mu_plus, det.mu_plus);
    assert_eq!(t.wheel_margin, det.wheel_margin);
    assert_eq!(t.active_detectors, u32::from(det.active));
    for w in 0..4 {
        assert!(t.wheel_ci_low[w] <= t.wheel_ci_high[w], "wheel {w}: {t:?}");
    }
    assert!(t.wheel_ci_low[4..].iter().all(|v| v.is_nan()));
    assert_eq!(t.wheel_seq_threshold, det.wheel_seq_threshold);
    assert_eq!(t.wheel_seq_margin, det.wheel_seq_margin);
    assert!(
        t.wheel_seq.iter().all(|v| v.is_finite() && *v >= 0.0),
        "{t:?}"
    );
    // Latency: every input of ~10 s at 110 inputs/s was measured, the figures are ordered and
    // plausible for a daemon on this machine (well under the heartbeat).
    assert!(t.latency_count > 500, "{t:?}");
    assert!(t.latency_p50_ns <= t.latency_p99_ns && t.latency_p99_ns <= t.latency_max_ns);
    assert!(
        t.latency_p50_ns > 0 && t.latency_p50_ns < 50_000_000,
        "{t:?}"
    );
    assert!(t.interval_latency_count > 0 && t.interval_latency_count <= t.latency_count);
    assert!(t.interval_latency_max_ns <= t.latency_max_ns);
    assert!(t.wakeups_per_s > 10.0, "{t:?}");
    // The sim stamps when it sends: the input age is the hop plus the processing, so at least
    // the processing, and ordered like it.
    assert!(t.input_age_p50_ns <= t.input_age_p99_ns && t.input_age_p99_ns <= t.input_age_max_ns);
    assert!(t.input_age_max_ns >= t.latency_max_ns / 2, "{t:?}");
    assert!(t.input_age_p50_ns < 50_000_000, "{t:?}");
}
