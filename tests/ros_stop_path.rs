//! The stop path that checks itself, in a closed loop: the real daemon and the real adapter,
//! and an independent peer (`tests/python/ros_base_peer.py`: a twist_mux stand-in written from
//! its documented semantics, serving its parameters over the ROS 2 parameter services; a
//! differential base that integrates the command it receives into wheel motion and a pose, with
//! diff_drive_controller's 0.5 s command timeout; a command source at 10 Hz like nav2's).

use crate::ros_adapter::{python_ok, start_adapter, start_daemon, Event};
use crate::util::{root, Domain, HangGuard, Proc};
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

static NEXT: AtomicU32 = AtomicU32::new(0);

/// The daemon, the adapter and the closed loop of one scenario, run to the end.
struct Loop {
    events: Vec<Event>,
    adapter_log: String,
    /// The daemon's black-box recordings of the run, oldest first.
    recordings: Vec<faultmon_flight_file::Recorded>,
    /// What `faultmon-lab replay --recording` printed for each.
    replays: Vec<String>,
}

/// A process of the loop to `kill -9` at a session time.
#[derive(Clone, Copy, PartialEq)]
enum Kill {
    Daemon,
    Adapter,
}

impl Loop {
    fn run(tag: &str, ros_extra: &str, peer_args: &[&str]) -> Loop {
        Loop::run_killing(tag, ros_extra, peer_args, None)
    }

    fn run_killing(
        tag: &str,
        ros_extra: &str,
        peer_args: &[&str],
        kill: Option<(f64, Kill)>,
    ) -> Loop {
        let d = Domain::new(tag, "", "");
        let dds = 180 + NEXT.fetch_add(1, Ordering::Relaxed) + 10 * (std::process::id() % 4);
        let base =
            std::fs::read_to_string(root().join("config/examples/differential.toml")).unwrap();
        std::fs::write(
            &d.config_path,
            format!(
                "{base}\n[daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\n\n[recorder]\nenabled = true\ndirectory = \"{}\"\npre_s = 5.0\npost_s = 3.0\n\n[ros.adapter]\ndomain_id = {dds}\nservice_mapping = \"cyclone\"\n{ros_extra}\n",
                d.root.display(),
                d.prefix,
                d.root.join("recordings").display()
            ),
        )
        .unwrap();
        let mut daemon = Some(start_daemon(&d));
        let mut adapter = Some(start_adapter(&d, &[]));
        let mut cmd = Command::new("python3");
        cmd.arg(root().join("tests/python/ros_base_peer.py"))
            .args(["--domain", &dds.to_string()])
            .args(peer_args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut peer = Proc::spawn("ros_base_peer.py", &mut cmd);
        let out = peer.child.0.stdout.take().expect("the peer's stdout");
        let mut events = Vec::new();
        for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            let json: serde_json::Value =
                serde_json::from_str(&line).unwrap_or_else(|_| panic!("the peer printed {line:?}"));
            let t = json.get("t").and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
            let done = json.get("done").is_some();
            if let Some((at, which)) = kill {
                if t >= at {
                    let p = if which == Kill::Daemon {
                        daemon.take()
                    } else {
                        adapter.take()
                    };
                    if let Some(p) = p {
                        p.signal(rustix::process::Signal::KILL);
                        events.push(Event {
                            t,
                            json: serde_json::json!({ "t": t, "killed": true }),
                        });
                    }
                }
            }
            events.push(Event { t, json });
            if done {
                break;
            }
        }
        let _ = peer.wait(Duration::from_secs(10));
        drop(daemon);
        let adapter_log = adapter.map_or_else(String::new, |a| {
            a.signal(rustix::process::Signal::TERM);
            a.wait(Duration::from_secs(10)).1
        });
        let mut files: Vec<_> = std::fs::read_dir(d.root.join("recordings"))
            .map(|r| r.filter_map(Result::ok).map(|e| e.path()).collect())
            .unwrap_or_default();
        files.retain(|p| p.extension().is_some_and(|x| x == "mcap"));
        files.sort();
        let recordings = files
            .iter()
            .map(|p| {
                faultmon_flight_file::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
            })
            .collect();
        let replays = files
            .iter()
            .map(|p| {
                let out = Command::new(crate::util::lab_bin())
                    .args(["replay", "--recording"])
                    .arg(p)
                    .output()
                    .expect("faultmon-lab runs");
                String::from_utf8_lossy(&out.stdout).into_owned()
            })
            .collect();
        Loop {
            events,
            adapter_log,
            recordings,
            replays,
        }
    }

    fn first(&self, after: f64, f: impl Fn(&Event) -> bool) -> Option<&Event> {
        self.events.iter().find(|e| e.t >= after && f(e))
    }

    fn summary(&self) -> String {
        let mut s = String::new();
        for e in &self.events {
            if e.json.get("tick").is_some() {
                continue;
            }
            if e.json.get("diag").is_some() {
                s.push_str(&format!(
                    "  {:.3} diag {} {}\n",
                    e.t, e.json["diag"], e.json["message"]
                ));
            } else {
                s.push_str(&format!("  {:.3} {}\n", e.t, e.json));
            }
        }
        s
    }
}

fn is(key: &str) -> impl Fn(&Event) -> bool + '_ {
    move |e| e.json.get(key).and_then(|v| v.as_bool()) == Some(true)
}

/// The base's own measurements of one stop: the lock engaging (as the peer read it), the base's
/// first zero command (or its own timeout), the wheels still.
fn stop_after(l: &Loop, from: f64) -> (f64, f64, f64, bool) {
    let s = l.summary();
    let lock = l
        .first(from, |e| {
            e.json.get("lock").and_then(|v| v.as_bool()) == Some(true)
        })
        .unwrap_or_else(|| panic!("never locked after {from}:\n{s}"))
        .t;
    let zero = l.first(lock - 0.05, |e| {
        is("base_cmd_zero")(e) || is("base_timeout")(e)
    });
    let zero = zero.unwrap_or_else(|| panic!("the base never stopped being commanded:\n{s}"));
    let by_timeout = is("base_timeout")(zero);
    let still = l
        .first(lock, is("still"))
        .unwrap_or_else(|| panic!("the wheels never stood still:\n{s}"));
    (
        lock,
        zero.t,
        still.json["stamp"].as_f64().unwrap(),
        by_timeout,
    )
}

/// A wheel fault with the documented wiring: armed; the base's command is zero within one lock
/// period of the lock engaging (the stop topic, not the base's 0.5 s timeout), the wheels still
/// within its deceleration, and the stop time on /diagnostics agrees with the peer's own within
/// 50 ms. The same run with the lock alone (no stop input, `require_armed = false`) waits for the
/// base's timeout: both are printed.
#[test]
fn a_wheel_fault_stops_the_base_at_once_and_the_stop_is_measured() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros stop path", 120);
    // A reset over ROS 2 at 8 s (refused: off by default) lands in the FAULT's black box.
    let args = ["--duration", "11", "--scale=-0.5@6", "--reset-at", "8"];
    let (with, lock_only) = std::thread::scope(|scope| {
        let a = scope.spawn(|| Loop::run("stop-armed", "", &args));
        let b = scope.spawn(|| {
            let mut a2 = args.to_vec();
            a2.push("--no-stop-input");
            Loop::run("stop-lockonly", "require_armed = false", &a2)
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    let s = with.summary();
    // Armed: unlocked before the fault, no ERROR before it.
    assert!(
        with.first(0.0, |e| e.json.get("lock").and_then(|v| v.as_bool())
            == Some(false))
            .is_some_and(|e| e.t < 6.0),
        "never unlocked before the fault:\n{s}\n{}",
        with.adapter_log
    );
    assert!(
        with.adapter_log.contains("stop path armed"),
        "{}",
        with.adapter_log
    );
    let (lock, zero, still, by_timeout) = stop_after(&with, 6.0);
    assert!(!by_timeout, "the base stopped on its own timeout:\n{s}");
    assert!(
        zero - lock <= 0.02 + 0.03,
        "zero command {:.3} s after the lock (one lock period is 0.02 s):\n{s}",
        zero - lock
    );
    // 0.4 m/s and 0.3 rad/s at 2 m/s²: the wheels stop within ~0.25 s of the zero command.
    assert!(
        still - zero <= 0.35,
        "still {:.3} s after zero:\n{s}",
        still - zero
    );
    let measured = with
        .events
        .iter()
        .filter(|e| e.t > lock)
        .find_map(|e| e.json.get("values")?.get("last_stop")?.as_str())
        .unwrap_or_else(|| panic!("no last_stop on /diagnostics:\n{s}"));
    let stop_s: f64 = measured.split(' ').next().unwrap().parse().unwrap();
    let peer_s = still - lock;
    assert!(
        (stop_s - peer_s).abs() <= 0.05,
        "the adapter measured {stop_s:.3} s, the peer {peer_s:.3} s ({measured})\n{s}"
    );
    // The black box: the FAULT's recording holds the adapter's statuses, the stop as it
    // measured it (the same stop as on /diagnostics) and the refused reset with its caller.
    let fault = with
        .recordings
        .iter()
        .find(|r| r.trigger == "fault")
        .unwrap_or_else(|| panic!("no FAULT recording:\n{s}\n{}", with.adapter_log));
    let stop = fault
        .stop
        .unwrap_or_else(|| panic!("the FAULT's recording has no stop"));
    let recorded_s = stop.stopped_ns.expect("a complete stop") - stop.started_ns;
    assert!(
        (recorded_s as f64 * 1e-9 - stop_s).abs() < 0.002,
        "black box {recorded_s} ns, /diagnostics {stop_s} s"
    );
    assert!(
        stop.distance_m.is_some_and(|m| m > 0.0 && m < 0.5),
        "{stop:?}"
    );
    let refused = fault
        .ros_resets
        .iter()
        .find(|(_, _, outcome)| outcome == "refused")
        .unwrap_or_else(|| {
            panic!(
                "no refused ROS reset in the black box: {:?}",
                fault.ros_resets
            )
        });
    assert!(
        !refused.1.is_empty()
            && with
                .adapter_log
                .lines()
                .any(|l| l.contains("reset over ROS 2 refused") && l.contains(&refused.1)),
        "the black box names caller {:?}, the adapter's log does not:\n{}",
        refused.1,
        with.adapter_log
    );
    // replay --recording says it too.
    let replay = with
        .replays
        .iter()
        .find(|r| r.contains(": fault at"))
        .unwrap_or_else(|| panic!("no replay of the FAULT's recording: {:?}", with.replays));
    assert!(
        replay.contains(&format!(
            "stop (measured by faultmon-ros): every wheel still {:.3} s after motion was disallowed",
            recorded_s as f64 * 1e-9
        )) && replay.contains(&format!("from {}: refused", refused.1)),
        "{replay}"
    );
    let (l2, z2, st2, t2) = stop_after(&lock_only, 6.0);
    assert!(
        t2,
        "without the stop topic the base stops on its own timeout"
    );
    eprintln!(
        "stop topic: zero command {:.0} ms after the lock, wheels still {:.0} ms; lock alone: {:.0} ms and {:.0} ms",
        (zero - lock) * 1e3,
        (still - lock) * 1e3,
        (z2 - l2) * 1e3,
        (st2 - l2) * 1e3
    );
}

/// The stand-in misconfigured, one mistake at a time: not armed within 5 s, motion never
/// allowed, the rule named on /diagnostics.
#[test]
fn a_misconfigured_stop_path_is_not_armed_and_names_the_rule() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros stop path misconfigured", 120);
    let cases: [(&str, &[&str], &str); 4] = [
        ("prio", &["--lock-priority", "5"], "not below the lock's"),
        ("timeout0", &["--lock-timeout", "0"], "0 never expires"),
        (
            "nostop",
            &["--no-stop-input"],
            "not among twist_mux's inputs",
        ),
        ("bypass", &["--second-base-writer"], "goes around twist_mux"),
    ];
    std::thread::scope(|scope| {
        let hs: Vec<_> = cases
            .iter()
            .map(|(tag, extra, rule)| {
                scope.spawn(move || {
                    let mut args = vec!["--duration", "7"];
                    args.extend_from_slice(extra);
                    let l = Loop::run(&format!("stop-mis-{tag}"), "", &args);
                    let s = l.summary();
                    assert!(
                        l.events
                            .iter()
                            .all(|e| e.json.get("lock").and_then(|v| v.as_bool()) != Some(false)),
                        "{tag}: unlocked while not armed:\n{s}"
                    );
                    let named = l.first(0.0, |e| {
                        e.json.get("diag").and_then(|v| v.as_u64()) == Some(2)
                            && e.json["message"].as_str().is_some_and(|m| {
                                m.contains("stop path not armed") && m.contains(rule)
                            })
                    });
                    assert!(
                        named.is_some_and(|e| e.t <= 5.0),
                        "{tag}: not armed with {rule:?} within 5 s:\n{s}\n{}",
                        l.adapter_log
                    );
                })
            })
            .collect();
        for h in hs {
            h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}

/// The re-arm scenario: a wheel fault at 5 s, repaired at 8, a reset over ROS 2 at 10 while the
/// command source keeps commanding, zeros from it from 14 s for 3 s.
const REARM_SCENARIO: [&str; 9] = [
    "--duration",
    "20",
    "--scale=-0.5@5",
    "--repair",
    "8",
    "--reset-at",
    "10",
    "--nav-zero",
    "14:3",
];

/// The reset of [`REARM_SCENARIO`], which must be accepted (the robot stands still): when it
/// was requested, and the first unlock after it.
fn reset_then_unlocked(l: &Loop) -> (f64, Option<f64>) {
    let s = l.summary();
    let reset = l
        .first(10.0, |e| e.json.get("reset").is_some())
        .unwrap_or_else(|| panic!("no reply to the reset:\n{s}"));
    assert_eq!(
        reset.json["reset"].as_bool(),
        Some(true),
        "the reset at standstill was refused:\n{s}\n{}",
        l.adapter_log
    );
    let requested = l
        .first(9.9, |e| e.json.get("reset_requested").is_some())
        .unwrap()
        .t;
    let unlocked = l
        .first(requested, |e| {
            e.json.get("lock").and_then(|v| v.as_bool()) == Some(false)
        })
        .map(|e| e.t);
    (requested, unlocked)
}

/// Re-arm, never restart: a FAULT stops the base; the wheel is repaired and reset over ROS 2
/// at standstill while the command source keeps commanding: the robot does not move, locked,
/// until the commands have been zero for `rearm_ms` (1 s); then it drives again.
#[test]
fn a_reset_while_commands_flow_does_not_restart_the_robot() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros rearm", 120);
    let l = Loop::run("stop-rearm", "reset = \"unauthenticated\"", &REARM_SCENARIO);
    let s = l.summary();
    // From the reset until the commands have been zero for 1 s (the last non-zero at 13.9,
    // so 14.9): locked throughout, not one unlocked message, no motion until the source
    // commands again at 17 s.
    let (requested, unlocked) = reset_then_unlocked(&l);
    assert!(
        unlocked.is_some_and(|t| t >= 14.85),
        "unlocked at {unlocked:?}, before the commands were quiet for rearm_ms:\n{s}"
    );
    let moved = l.first(requested, is("moving")).map(|e| e.t);
    assert!(
        moved.is_some_and(|t| t >= 16.9),
        "the robot moved at {moved:?}:\n{s}"
    );
    assert!(l.adapter_log.contains("a reset acted"), "{}", l.adapter_log);
    // The reset's black box names the ROS 2 request that caused it, confirmed.
    let rec = l
        .recordings
        .iter()
        .find(|r| r.trigger == "reset")
        .unwrap_or_else(|| panic!("no reset recording:\n{}", l.adapter_log));
    assert!(
        rec.ros_resets
            .iter()
            .any(|(_, caller, outcome)| outcome == "confirmed" && !caller.is_empty()),
        "{:?}",
        rec.ros_resets
    );
}

/// Re-arm from a configured list: with `require_armed = false` twist_mux's parameters are not
/// read, so the command sources are named in `rearm_inputs`; the reset then holds exactly as
/// above (locked until nav2's stand-in has been zero for 1 s). Without the list — the control —
/// nothing is watched, and the lock releases `rearm_ms` after the reset while the source still
/// commands: the list is what holds it.
#[test]
fn a_configured_rearm_list_holds_the_reset_without_twist_mux_parameters() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros rearm list", 120);
    let args = REARM_SCENARIO;
    let (listed, control) = std::thread::scope(|scope| {
        let a = scope.spawn(|| {
            Loop::run(
                "stop-rearm-list",
                "reset = \"unauthenticated\"\nrequire_armed = false\nrearm_inputs = [\"/cmd_vel_nav\"]",
                &args,
            )
        });
        let b = scope.spawn(|| {
            Loop::run(
                "stop-rearm-none",
                "reset = \"unauthenticated\"\nrequire_armed = false",
                &args,
            )
        });
        (a.join().unwrap(), b.join().unwrap())
    });
    let with_list = reset_then_unlocked(&listed).1;
    assert!(
        with_list.is_some_and(|t| t >= 14.85),
        "with rearm_inputs: unlocked at {with_list:?}, before the commands were quiet for rearm_ms:\n{}",
        listed.summary()
    );
    let without = reset_then_unlocked(&control).1;
    assert!(
        without.is_some_and(|t| t < 14.5),
        "without a list nothing is watched, so the lock releases rearm_ms after the reset: {without:?}\n{}",
        control.summary()
    );
}

/// The daemon killed, the adapter killed (`kill -9`, while the robot drives): the base stops. A
/// dead daemon's state goes stale (the adapter locks and sends zeros); a dead adapter sends
/// nothing, and twist_mux locks on the lock's 0.2 s timeout, the base then on its own 0.5 s.
#[test]
fn a_killed_daemon_or_adapter_stops_the_base() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros stop path kills", 120);
    std::thread::scope(|scope| {
        let hs: Vec<_> = [(Kill::Daemon, 1.0), (Kill::Adapter, 1.5)]
            .into_iter()
            .map(|(which, within)| {
                scope.spawn(move || {
                    let tag = if which == Kill::Daemon {
                        "daemon"
                    } else {
                        "adapter"
                    };
                    let l = Loop::run_killing(
                        &format!("stop-kill-{tag}"),
                        "",
                        &["--duration", "9"],
                        Some((5.0, which)),
                    );
                    let s = l.summary();
                    let killed = l
                        .first(0.0, is("killed"))
                        .unwrap_or_else(|| panic!("{tag}: not killed:\n{s}"))
                        .t;
                    assert!(
                        l.first(0.0, is("moving")).is_some_and(|e| e.t < killed),
                        "{tag}: the robot never drove before the kill:\n{s}"
                    );
                    let still = l
                        .first(killed, is("still"))
                        .unwrap_or_else(|| panic!("{tag}: the base never stopped:\n{s}"));
                    let took = still.json["stamp"].as_f64().unwrap() - killed;
                    assert!(
                        took <= within,
                        "{tag}: the base stood still {took:.2} s after the kill:\n{s}"
                    );
                    eprintln!(
                        "kill -9 of the {tag}: wheels still {:.0} ms later",
                        took * 1e3
                    );
                })
            })
            .collect();
        for h in hs {
            h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}
