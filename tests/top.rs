//! `faultmon-top`: the drawing from a synthetic dashboard (ratatui's test backend, asserting on
//! the cells a person reads), and the real dashboard end to end under tmux — the real daemon, the
//! simulated robot with a wheel fault, keys sent, the pane captured.

use crate::util::{top_bin, wait_for, Domain, HangGuard, OutputWithin, Proc};
use faultmon_contract::{cause, state, SafetyState, Status, Telemetry, STATUS_COUNTERS};
use faultmon_top::model::Dashboard;
use faultmon_top::view::{self, BAR_FULL, BAR_WIDTH};
use ratatui::backend::TestBackend;
use ratatui::buffer::Buffer;
use ratatui::style::Color;
use ratatui::Terminal;
use std::process::Command;
use std::time::Duration;

const MS: u64 = 1_000_000;

fn names() -> Vec<String> {
    ["front_left", "front_right", "back_left", "back_right"]
        .map(String::from)
        .to_vec()
}

fn status(now: u64) -> Status {
    let mut wheel_scale_error = [f64::NAN; 8];
    wheel_scale_error[..4].copy_from_slice(&[0.004, -0.3, 0.01, -0.002]);
    Status {
        stamp_ns: now - 20 * MS,
        seq: 41,
        state: state::FAULT,
        cause: cause::FAULT_WHEEL | cause::FAULT_X,
        n: 1234,
        mean: [2e-4, -1e-5, 3e-5],
        p_paper: [0.5, 0.9, 0.8],
        p_window: [1e-7, 0.3, 0.2],
        cusum: [0.5, 0.05, 2.0],
        wheel_scale_error,
        wheel_z: [f64::NAN; 8],
        isolated_wheel: 1,
        wheel_count: 4,
        encoder_rate_hz: 100.0,
        pose_rate_hz: 10.0,
        last_reset_stamp_ns: 0,
        counters: [0; STATUS_COUNTERS],
        last_observation_ns: now - 30 * MS,
        no_evidence_reason: 0,
        _reserved: 0,
    }
}

fn telemetry(now: u64) -> Telemetry {
    let mut low = [f64::NAN; 8];
    let mut high = [f64::NAN; 8];
    low[..4].copy_from_slice(&[-0.02, -0.33, -0.01, -0.03]);
    high[..4].copy_from_slice(&[0.03, -0.27, 0.03, 0.02]);
    Telemetry {
        stamp_ns: now - 20 * MS,
        status_seq: 41,
        latency_count: 1000,
        latency_p50_ns: 20_000,
        latency_p99_ns: 60_000,
        latency_max_ns: 900_000,
        interval_latency_count: 110,
        interval_latency_p50_ns: 21_000,
        interval_latency_p99_ns: 55_000,
        interval_latency_max_ns: 70_000,
        input_age_p50_ns: 40_000,
        input_age_p99_ns: 120_000,
        input_age_max_ns: 1_000_000,
        interval_input_age_p50_ns: 41_000,
        interval_input_age_p99_ns: 110_000,
        interval_input_age_max_ns: 130_000,
        batched_inputs: 12,
        wakeups_per_s: 100.0,
        active_detectors: 0b11100,
        _reserved: 0,
        mu_minus: [-0.001; 3],
        mu_plus: [0.001; 3],
        p_thresh: [0.01; 3],
        window_p_thresh: [4.6e-6; 3],
        // x at half its threshold, y at a tenth, θ beyond it.
        cusum_threshold: [1.0, 0.5, 1.0],
        wheel_margin: 0.05,
        wheel_z: 4.83,
        wheel_ci_low: low,
        wheel_ci_high: high,
        wheel_seq: [0.5, 20.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0],
        wheel_seq_threshold: 15.0,
        wheel_seq_margin: 0.03,
    }
}

fn render(d: &Dashboard, now: u64, w: u16, h: u16) -> Buffer {
    let mut t = Terminal::new(TestBackend::new(w, h)).unwrap();
    t.draw(|f| view::draw(f, d, now)).unwrap();
    t.backend().buffer().clone()
}

fn row(b: &Buffer, y: u16) -> String {
    (0..b.area.width).map(|x| b[(x, y)].symbol()).collect()
}

fn find_row(b: &Buffer, needle: &str) -> Option<u16> {
    (0..b.area.height).find(|y| row(b, *y).contains(needle))
}

#[test]
fn the_dashboard_shows_the_state_each_bar_and_each_wheel() {
    let now = 100_000 * MS;
    let mut d = Dashboard::new(names(), 100 * MS, now - 10_000 * MS);
    let s = SafetyState {
        stamp_ns: now - 5 * MS,
        seq: 99,
        input_stamp_ns: now - 6 * MS,
        state: state::FAULT,
        cause: cause::FAULT_WHEEL | cause::FAULT_X,
        min_probability: 1e-7,
    };
    d.on_safety(Some(s), true, now);
    d.on_status(status(now), now - 20 * MS);
    d.on_telemetry(telemetry(now));
    d.on_recorder(faultmon_contract::RecorderStatus {
        enabled: 1,
        files_written: 3,
        recordings_lost: 1,
        ..Default::default()
    });
    let b = render(&d, now, 80, 24);
    let text: Vec<String> = (0..24).map(|y| row(&b, y)).collect();
    let all = text.join("\n");
    // The flight recorder's counters.
    assert!(
        all.contains("black box 3 files · 1 lost · 0 failed"),
        "{all}"
    );
    // The state, big and red, with its cause and the isolated wheel.
    let y = find_row(&b, " FAULT ").unwrap_or_else(|| panic!("no FAULT in\n{all}"));
    let x = row(&b, y).find(" FAULT ").unwrap();
    let x = row(&b, y)[..x].chars().count() as u16;
    assert_eq!(b[(x + 2, y)].bg, Color::Red, "{all}");
    assert!(all.contains("cause: x, wheel"), "{all}");
    assert!(
        all.contains("isolated wheel: front_right ε̂ -0.300 [-0.330, -0.270]"),
        "{all}"
    );
    // The CUSUM bars: x half full, y a tenth, θ full (and red).
    let bar_of = |dim: &str| -> usize {
        let y = find_row(&b, &format!("  {dim}  ")).unwrap_or_else(|| panic!("{dim}\n{all}"));
        row(&b, y).chars().filter(|c| *c == BAR_FULL).count()
    };
    assert_eq!(bar_of("x"), BAR_WIDTH / 2, "{all}");
    assert_eq!(
        bar_of("y"),
        (BAR_WIDTH as f64 * 0.1).round() as usize,
        "{all}"
    );
    assert_eq!(bar_of("θ"), BAR_WIDTH, "{all}");
    // The wheels: front_right's interval lies beyond the margin, its ε̂ off the axis (<).
    let y = find_row(&b, "  front_right ").unwrap();
    let r = row(&b, y);
    assert!(r.contains('<') && r.contains("ε̂ -0.300"), "{r}");
    // Its sequential statistic, over the threshold, is shown as a ratio.
    assert!(r.contains("seq 1.33"), "{r}");
    let y = find_row(&b, "  front_left ").unwrap();
    let r = row(&b, y);
    assert!(r.contains('●') && r.contains('│') && r.contains('═'), "{r}");
    // The daemon's latency and the footer's keys.
    assert!(all.contains("daemon latency p50 21 µs"), "{all}");
    assert!(all.contains("q quit"), "{all}");
    // No IMU, no IMU line.
    assert!(!all.contains("  imu "), "{all}");
    // With an IMU: its rate, the bias, the pairs and the attribution, on one more line that
    // still fits 80×24 with everything else.
    d.on_heading(faultmon_contract::HeadingStatus {
        configured: 1,
        bias_frozen: 1,
        gyro_bias_rad_s: 0.0003,
        imu_rate_hz: 100.0,
        pair_score: [1.25, 0.1, 0.5],
        attribution: cause::SOURCE_ENCODERS,
        ..Default::default()
    });
    let b = render(&d, now, 80, 24);
    let all: String = (0..24).map(|y| row(&b, y) + "\n").collect();
    assert!(
        all.contains("imu 100 Hz · bias +0.0003 rad/s (frozen) · pairs e−g 1.25 l−g 0.10 e−l 0.50"),
        "{all}"
    );
    assert!(
        all.contains("q quit") && all.contains("black box 3 files"),
        "{all}"
    );
    // With the bias service: the bias's standard deviation, "?" until it has settled.
    d.on_gyro_bias(faultmon_contract::GyroBiasStatus {
        configured: 1,
        bias_rad_s: 0.0003,
        bias_std_rad_s: 0.0049,
        settled_after_s: -1.0,
        ..Default::default()
    });
    let b = render(&d, now, 80, 24);
    let all: String = (0..24).map(|y| row(&b, y) + "\n").collect();
    assert!(
        all.contains("bias +0.0003±0.0049? (frozen) · pairs"),
        "{all}"
    );
}

#[test]
fn no_daemon_is_said_plainly() {
    let now = 100_000 * MS;
    let mut d = Dashboard::new(names(), 100 * MS, now - 10_000 * MS);
    d.on_safety(None, false, now);
    let all: Vec<String> = {
        let b = render(&d, now, 80, 24);
        (0..24).map(|y| row(&b, y)).collect()
    };
    let all = all.join("\n");
    assert!(all.contains("NO MONITOR"), "{all}");
    assert!(all.contains("no daemon / no status received"), "{all}");
    // A status that stopped coming is named with its age.
    d.on_status(status(now), now - 2_000 * MS);
    let b = render(&d, now, 80, 24);
    let all: String = (0..24).map(|y| row(&b, y) + "\n").collect();
    assert!(
        all.contains("no daemon / status stale for 2000 ms"),
        "{all}"
    );
}

#[test]
fn the_ros_adapter_line_shows_the_stop_path_the_last_stop_and_its_problem() {
    use faultmon_contract::{ros_flag, ros_reset, RosStatus};
    let now = 100_000 * MS;
    let mut d = Dashboard::new(names(), 100 * MS, now - 10_000 * MS);
    d.on_safety(None, false, now);
    d.on_status(status(now), now);
    let text = |d: &Dashboard| -> String {
        let b = render(d, now, 80, 30);
        (0..30).map(|y| row(&b, y) + "\n").collect()
    };
    assert!(!text(&d).contains("ros:"), "no adapter, no line");
    let mut r = RosStatus {
        flags: ros_flag::ARM_REQUIRED | ros_flag::ARMED,
        last_stop_time_s: 0.213,
        last_stop_distance_m: 0.034,
        stops: 3,
        resets_requested: 2,
        last_reset_outcome: ros_reset::REFUSED,
        ..RosStatus::default()
    };
    d.on_ros(r, now);
    let all = text(&d);
    assert!(
        all.contains(
            "ros: armed · last stop 0.213 s 0.034 m · 3 stops (0 late) · 2 resets (refused)"
        ),
        "{all}"
    );
    r.flags = ros_flag::ARM_REQUIRED;
    r.set_problem("stop path not armed: the lock's timeout is 0 s");
    d.on_ros(r, now);
    let all = text(&d);
    assert!(all.contains("ros: NOT ARMED"), "{all}");
    assert!(
        all.contains("ros: stop path not armed: the lock's timeout is 0 s"),
        "{all}"
    );
    // An adapter that stopped publishing is said, with its last word.
    d.on_ros(r, now - 5_000 * MS);
    let all = text(&d);
    assert!(
        all.contains("ROS 2 adapter silent for 5 s (its last word: stop path not armed"),
        "{all}"
    );
}

/// tmux on server `name` of this test process's own (never the user's).
fn tmux_on(name: &str) -> Command {
    let mut c = Command::new("tmux");
    c.args(["-L", &format!("{name}-{}", std::process::id())]);
    c
}

/// tmux on the dashboard test's server.
fn tmux() -> Command {
    tmux_on("faultmon-test")
}

/// The pane of a tmux session.
fn capture(session: &str) -> String {
    capture_on(tmux(), session)
}

/// The pane of a session on the server `tmux` talks to.
fn capture_on(mut tmux: Command, session: &str) -> String {
    tmux.args(["capture-pane", "-p", "-t", session])
        .output_within(Duration::from_secs(10))
        .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
        .unwrap_or_default()
}

/// Stops this test's tmux server when dropped.
struct Tmux;

impl Drop for Tmux {
    fn drop(&mut self) {
        let _ = tmux()
            .args(["kill-server"])
            .output_within(Duration::from_secs(10));
    }
}

/// The real dashboard in a real terminal: OK while the robot drives, FAULT with the right wheel
/// after a scale fault on `front_right`, "stale" within its timeout when the daemon is killed,
/// and `q` exits 0.
#[test]
fn top_under_tmux_shows_ok_then_the_fault_then_a_dead_daemon() {
    if Command::new("tmux").arg("-V").output().is_err() {
        crate::util::skip("tmux is not installed (.ci/run installs it)");
        return;
    }
    let _g = HangGuard::new("top_under_tmux", 120);
    let d = Domain::new("top", "", "");
    let cfg = d.config_path.to_str().unwrap().to_string();
    let mut daemon = Proc::faultmon("daemon", &["run", "--config", &cfg]);
    let _sim = Proc::faultmon(
        "sim",
        &[
            "sim",
            "--config",
            &cfg,
            "--seed",
            "3",
            "--fault",
            "scale:1:-0.3@8",
        ],
    );
    let session = format!("faultmon-top-{}", std::process::id());
    let _tmux = Tmux;
    let exit_file = d.dir().join("top-exit");
    let script = format!(
        "FAULTMON_DIE_WITH_PARENT=0 {} --config {cfg} --timeout-ms 200; echo $? > {}; sleep 30",
        top_bin().display(),
        exit_file.display()
    );
    let out = tmux()
        .args([
            "new-session",
            "-d",
            "-s",
            &session,
            "-x",
            "100",
            "-y",
            "32",
            &script,
        ])
        .output_within(Duration::from_secs(10))
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let seen = |what: &str, secs: u64| {
        wait_for(Duration::from_secs(secs), || {
            let p = capture(&session);
            p.contains(what).then_some(p)
        })
    };
    seen("  OK  ", 15).unwrap_or_else(|| panic!("no OK:\n{}", capture(&session)));
    let pane = seen("  FAULT  ", 40).unwrap_or_else(|| panic!("no FAULT:\n{}", capture(&session)));
    let pane = if pane.contains("isolated wheel: front_right") {
        pane
    } else {
        seen("isolated wheel: front_right", 10)
            .unwrap_or_else(|| panic!("wheel not named:\n{}", capture(&session)))
    };
    assert!(pane.contains("wheel"), "{pane}");
    // r asks first; y sends the reset and waits for the daemon's confirmation.
    let keys = |k: &str| {
        let _ = tmux()
            .args(["send-keys", "-t", &session, k])
            .output_within(Duration::from_secs(10));
    };
    keys("r");
    seen("send a reset to the daemon? y / n", 5)
        .unwrap_or_else(|| panic!("no confirmation asked:\n{}", capture(&session)));
    keys("y");
    seen("reset confirmed by the daemon", 10)
        .unwrap_or_else(|| panic!("reset not confirmed:\n{}", capture(&session)));
    // The daemon dies: within its timeout the pane says there is no monitor.
    let _ = daemon.child.0.kill();
    let _ = daemon.child.0.wait();
    let pane = seen("NO MONITOR", 5)
        .unwrap_or_else(|| panic!("dead daemon not shown:\n{}", capture(&session)));
    assert!(seen("no daemon / status stale", 5).is_some(), "{pane}");
    // q quits with 0.
    keys("q");
    let code = wait_for(Duration::from_secs(10), || {
        std::fs::read_to_string(&exit_file)
            .ok()
            .filter(|s| !s.trim().is_empty())
    })
    .unwrap_or_else(|| panic!("top did not exit on q:\n{}", capture(&session)));
    assert_eq!(code.trim(), "0");
}

/// A dashboard whose terminal goes away exits within a second: its tmux session killed (the
/// pty hangs up), SIGHUP alone (an ssh connection dropped), its tmux server killed. Found
/// before: still spinning 85 minutes later, and at 82–97 % of a core after a killed server.
#[test]
fn top_exits_when_its_terminal_goes_away() {
    let _g = HangGuard::new("top_hangup", 60);
    let d = Domain::new("tophup", "", "");
    let cfg = d.config_path.to_str().unwrap().to_string();
    let _daemon = Proc::faultmon("daemon", &["run", "--config", &cfg]);
    for (i, how) in ["kill-session", "SIGHUP", "kill-server"].iter().enumerate() {
        let session = format!("faultmon-tophup-{}-{i}", std::process::id());
        let pid_file = d.dir().join(format!("top-{i}.pid"));
        let script = format!(
            "echo $$ > {}; FAULTMON_DIE_WITH_PARENT=0 exec {} --config {cfg} --timeout-ms 200",
            pid_file.display(),
            top_bin().display(),
        );
        let out = hup_tmux()
            .args([
                "new-session",
                "-d",
                "-s",
                &session,
                "-x",
                "100",
                "-y",
                "32",
                &script,
            ])
            .output_within(Duration::from_secs(10))
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let pid: i32 = wait_for(Duration::from_secs(10), || {
            std::fs::read_to_string(&pid_file).ok()?.trim().parse().ok()
        })
        .expect("top's pid");
        // Drawing: the dashboard is up.
        wait_for(Duration::from_secs(10), || {
            hup_capture(&session).contains("faultmon").then_some(())
        })
        .unwrap_or_else(|| panic!("top did not draw:\n{}", hup_capture(&session)));
        let alive = || {
            std::path::Path::new(&format!("/proc/{pid}")).exists()
                && !std::fs::read_to_string(format!("/proc/{pid}/stat"))
                    .unwrap_or_default()
                    .contains(") Z ")
        };
        let gone_at = std::time::Instant::now();
        match *how {
            "kill-session" => {
                let _ = hup_tmux()
                    .args(["kill-session", "-t", &session])
                    .output_within(Duration::from_secs(10));
            }
            "kill-server" => {
                let _ = hup_tmux()
                    .args(["kill-server"])
                    .output_within(Duration::from_secs(10));
            }
            _ => {
                let _ = rustix::process::kill_process(
                    rustix::process::Pid::from_raw(pid).unwrap(),
                    rustix::process::Signal::HUP,
                );
            }
        }
        let exited = wait_for(Duration::from_secs(5), || (!alive()).then_some(())).is_some();
        let took = gone_at.elapsed();
        eprintln!("top exited {took:?} after {how}");
        assert!(exited, "top still running 5 s after {how}");
        assert!(
            took <= Duration::from_secs(1),
            "top ran on for {took:?} after {how}"
        );
        let _ = hup_tmux()
            .args(["kill-session", "-t", &session])
            .output_within(Duration::from_secs(10));
    }
}

/// tmux on a server of its own for the hang-up test (the other test kills its server when done).
fn hup_tmux() -> Command {
    tmux_on("faultmon-test-hup")
}

fn hup_capture(session: &str) -> String {
    capture_on(hup_tmux(), session)
}
