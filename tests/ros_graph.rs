//! The ROS 2 graph is not trusted: each attack of issue 30 by a second, foreign DDS participant
//! (its own `DomainParticipant` in `tests/python/ros_peer.py`, so its own GUID prefix, as a
//! laptop on the robot's network would be) next to the independent peer that replays a real
//! RB-Kairos session. No participant may release the latch, unlock the robot or blind the
//! monitor; the adapter itself must not die silently.

use crate::ros_adapter::{python_ok, start_adapter, Rig};
use crate::util::HangGuard;
use std::time::Duration;

/// The GUIDs the peer announced for its foreign writers, by what they write.
fn foreign_guid(r: &Rig, what: &str) -> String {
    r.events
        .iter()
        .find(|e| e.json.get("what").and_then(|v| v.as_str()) == Some(what))
        .and_then(|e| e.json["foreign_guid"].as_str())
        .map(|g| g.replace('-', ""))
        .unwrap_or_else(|| panic!("the peer announced no foreign {what} writer"))
}

/// A GUID as the adapter prints it: four words of 8 hex digits, dotted.
fn dotted(guid: &str) -> String {
    let g: Vec<char> = guid.chars().collect();
    g.chunks(8)
        .map(|c| c.iter().collect::<String>())
        .collect::<Vec<_>>()
        .join(".")
}

/// Resets over ROS 2 are off by default: a foreign participant's requests (and the robot's own
/// peer's) are answered `success: false`, saying how to reset on the robot, each logged with
/// its caller; with the wheel still broken the latched FAULT holds, locked to the end.
#[test]
fn resets_over_ros_are_refused_by_default_and_never_release_a_fault() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros foreign resets", 150);
    let mut r = Rig::start(
        "ros-foreign-reset",
        "",
        "",
        &[],
        &[
            "--session",
            "normal_plan",
            "--scale",
            "front_left:-0.4@6",
            "--duration",
            "30",
            "--foreign-reset-at",
            "20",
            "--foreign-reset-at",
            "21",
            "--foreign-reset-at",
            "22",
            "--foreign-reset-at",
            "23",
            "--reset-at",
            "24",
        ],
    );
    r.finish();
    let log = r.adapter_log();
    let s = r.summary();
    let fault = r
        .diags()
        .into_iter()
        .find(|e| e.diag() == Some(2))
        .map(|e| e.t)
        .unwrap_or_else(|| panic!("no FAULT:\n{s}"));
    assert!(fault < 20.0, "the FAULT came after the resets began:\n{s}");
    let replies: Vec<(bool, String)> = r
        .events
        .iter()
        .filter_map(|e| {
            let ok = e
                .json
                .get("foreign_reset")
                .or(e.json.get("reset"))?
                .as_bool()?;
            Some((ok, e.json["message"].as_str().unwrap_or("").to_string()))
        })
        .collect();
    assert_eq!(replies.len(), 5, "every request answered:\n{s}");
    for (ok, m) in &replies {
        assert!(!ok, "a reset over ROS 2 succeeded by default: {m}\n{s}");
        assert!(
            m.contains("disabled") && m.contains("faultmon reset"),
            "the refusal says how to reset: {m}"
        );
    }
    let unlocked_after = r
        .locks()
        .iter()
        .filter(|l| l.0 > fault + 0.1)
        .find(|l| !l.1)
        .map(|l| l.0);
    assert_eq!(unlocked_after, None, "unlocked after the FAULT:\n{s}");
    let guid = foreign_guid(&r, "reset");
    let refusals = log
        .lines()
        .filter(|l| l.contains("reset over ROS 2 refused"))
        .count();
    assert_eq!(refusals, 5, "each request logged once:\n{log}");
    assert!(
        // rmw_cyclonedds carries the client's GUID in halves: the first 8 bytes are the
        // request writer's own (from DDS), the rest the client's choice.
        log.lines()
            .any(|l| l.contains("reset over ROS 2 refused") && l.contains(&dotted(&guid)[..17])),
        "no refusal names the foreign caller {guid}:\n{log}"
    );
}

/// A second writer on a topic only the adapter may write (`flag` of the peer, from 4 s):
/// ERROR on /diagnostics naming the topic within a second, logged with the writer's GUID; the
/// adapter keeps publishing its own lock, locked (in doubt, stop).
fn a_foreign_writer_is_an_error_within_a_second(tag: &str, flag: &str, topic: &str, what: &str) {
    let mut r = Rig::start(
        tag,
        "",
        "",
        &[],
        &["--session", "normal_plan_1", "--duration", "10", flag, "4"],
    );
    r.finish();
    let log = r.adapter_log();
    let s = r.summary();
    let before: Vec<_> = r.diags().into_iter().filter(|e| e.t < 3.9).collect();
    assert!(
        before.iter().all(|e| e.diag() != Some(2)),
        "an ERROR before the forger came:\n{s}"
    );
    let reported = r
        .diags()
        .into_iter()
        .find(|e| {
            e.t >= 4.0
                && e.diag() == Some(2)
                && e.json["message"]
                    .as_str()
                    .is_some_and(|m| m.contains(topic))
        })
        .map(|e| e.t)
        .unwrap_or_else(|| panic!("the second writer of {topic} was never reported:\n{s}"));
    assert!(
        reported - 4.0 <= 1.0,
        "reported {:.2} s after the forger began:\n{s}",
        reported - 4.0
    );
    let guid = foreign_guid(&r, what);
    assert!(
        log.lines()
            .any(|l| l.contains(topic) && l.contains(&dotted(&guid))),
        "the log does not name the forger {guid} of {topic}:\n{log}"
    );
    // The adapter's own lock goes on, locked: true ones keep coming after the forger began.
    assert!(
        r.locks().iter().filter(|l| l.0 > 5.0 && l.1).count() > 50,
        "{s}"
    );
    if what == "stop" {
        // Only the adapter writes the lock here: from the report on, it is locked.
        assert!(
            r.locks().iter().all(|l| l.0 < reported + 0.05 || l.1),
            "unlocked while a forger wrote {topic}:\n{s}"
        );
    }
}

/// A second writer of `false` on the lock, at 200 Hz.
#[test]
fn a_second_lock_writer_is_an_error_within_a_second() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros foreign lock", 120);
    a_foreign_writer_is_an_error_within_a_second(
        "ros-foreign-lock",
        "--foreign-lock-false",
        "/faultmon/lock",
        "lock",
    );
}

/// A second writer on the stop topic (twist_mux's highest input, above the lock: it could
/// drive the robot past every lock), sending a non-zero Twist at 50 Hz.
#[test]
fn a_foreign_writer_on_the_stop_topic_is_an_error_within_a_second() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros foreign stop", 120);
    a_foreign_writer_is_an_error_within_a_second(
        "ros-foreign-stop",
        "--foreign-stop-cmd",
        "/faultmon/cmd_vel_stop",
        "stop",
    );
}

/// A second writer of the wheels' joints: the input goes STALE (locked, never OK), ERROR on
/// /diagnostics names the topic, the joint and both writers; an arm's joints from a third
/// writer on the same topic are fine. And a healthy replay beside a faulty robot never masks
/// the FAULT: locked from the start to the end.
#[test]
fn a_second_writer_of_the_wheels_is_stale_and_never_masks_a_fault() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros foreign wheels", 150);
    std::thread::scope(|scope| {
        let arm = scope.spawn(|| {
            let mut r = Rig::start(
                "ros-foreign-arm",
                "",
                "",
                &[],
                &[
                    "--session",
                    "normal_plan_1",
                    "--duration",
                    "14",
                    "--arm-joints",
                    "--foreign-joints",
                    "7",
                ],
            );
            r.finish();
            let log = r.adapter_log();
            let s = r.summary();
            // Before the second writer: the arm's joints beside the wheels change nothing.
            assert!(
                r.locks().iter().any(|l| l.0 < 7.0 && !l.1),
                "never unlocked with an arm on /joint_states:\n{s}\n{log}"
            );
            assert!(
                r.diags().iter().any(|e| e.t < 7.0 && e.diag() == Some(0)),
                "{s}"
            );
            // After it: locked, never OK, ERROR naming the joint and the writers.
            assert!(
                r.locks().iter().filter(|l| l.0 > 7.3).all(|l| l.1),
                "unlocked with two writers of the wheels:\n{s}"
            );
            let err = r
                .diags()
                .into_iter()
                .find(|e| {
                    e.t > 7.0
                        && e.diag() == Some(2)
                        && e.json["message"]
                            .as_str()
                            .is_some_and(|m| m.contains("/joint_states") && m.contains("2 writers"))
                })
                .unwrap_or_else(|| panic!("no ERROR naming the wheels' writers:\n{s}"))
                .clone();
            let guid = foreign_guid(&r, "joints");
            let m = err.json["message"].as_str().unwrap();
            assert!(m.contains(&dotted(&guid)), "{m} does not name {guid}");
            assert!(
                r.diags()
                    .iter()
                    .filter(|e| e.t > 7.3)
                    .all(|e| e.diag() != Some(0)),
                "OK with two writers of the wheels:\n{s}"
            );
            // Once per joint: the writers' GUIDs from the samples are the ones discovery holds
            // (else the conflict would be pruned and found again at every discovery pass).
            let lines = log
                .lines()
                .filter(|l| l.contains("has more than one writer"))
                .count();
            assert!((1..=4).contains(&lines), "{lines} conflict lines:\n{log}");
            assert!(
                !log.contains("left the graph") && !log.contains("one writer again"),
                "{log}"
            );
            assert!(
                !log.contains("arm_joint_1"),
                "the arm's joints were reported as a problem:\n{log}"
            );
        });
        let masked = scope.spawn(|| {
            let mut r = Rig::start(
                "ros-foreign-mask",
                "",
                "",
                &[],
                &[
                    "--session",
                    "normal_plan",
                    "--scale",
                    "front_left:-0.4@0",
                    "--duration",
                    "14",
                    "--foreign-joints",
                    "0",
                ],
            );
            r.finish();
            let s = r.summary();
            assert!(
                r.locks().len() > 300,
                "the lock is published: {}\n{s}",
                r.locks().len()
            );
            assert!(
                r.locks().iter().all(|l| l.1),
                "a healthy replay beside a faulty robot unlocked it:\n{s}"
            );
            assert!(r.diags().iter().all(|e| e.diag() != Some(0)), "{s}");
        });
        for h in [arm, masked] {
            h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}

/// SIGSTOP and SIGCONT of the adapter (a debugger, job control, a freezer) for 0.1, 0.5 and
/// 2 s: within 2 s of each SIGCONT the lock is published again, by the same adapter or by one
/// restarted after it exited (here the test restarts it, as `Restart=on-failure` does), and it
/// unlocks again once the daemon has evidence.
#[test]
fn a_stopped_and_continued_adapter_works_again_within_two_seconds() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros sigstop", 150);
    let mut r = Rig::start(
        "ros-sigstop",
        "",
        "",
        &[],
        &["--session", "normal_plan", "--duration", "30"],
    );
    let mut logs = String::new();
    let mut restarts = 0;
    for (at, stopped) in [(5.0, 0.1), (11.0, 0.5), (18.0, 2.0)] {
        r.until(at);
        let pid = r.adapter.as_ref().unwrap().child.0.id();
        let sig = |s: &str| {
            std::process::Command::new("kill")
                .args([s, &pid.to_string()])
                .status()
                .expect("kill");
        };
        sig("-STOP");
        std::thread::sleep(Duration::from_secs_f64(stopped));
        sig("-CONT");
        let cont = r.now();
        // Supervise as systemd would: an adapter that exits is started again 200 ms later.
        let until = cont + 2.0;
        while r.now() < until {
            r.read_until(Duration::from_millis(50), |_| false);
            let exited = r
                .adapter
                .as_mut()
                .map(|a| matches!(a.child.0.try_wait(), Ok(Some(_))))
                .unwrap_or(false);
            if exited {
                let (code, log) = r.adapter.take().unwrap().wait(Duration::from_secs(5));
                logs.push_str(&format!("--- exited {code:?}\n{log}"));
                assert_ne!(code, Some(0), "a deaf adapter must exit non-zero:\n{log}");
                std::thread::sleep(Duration::from_millis(200));
                r.adapter = Some(start_adapter(&r.d, &[]));
                restarts += 1;
            }
        }
        r.read_until(Duration::from_millis(300), |_| false);
        let s = r.summary();
        let again = r.locks().iter().find(|l| l.0 > cont).map(|l| l.0);
        assert!(
            again.is_some_and(|t| t - cont <= 2.0),
            "stopped {stopped} s: no lock within 2 s of SIGCONT at {cont:.2} (first {again:?}):\n{s}\n{logs}"
        );
        eprintln!(
            "stopped {stopped} s: lock again {:.2} s after SIGCONT ({restarts} restarts so far)",
            again.unwrap() - cont
        );
    }
    r.finish();
    let s = r.summary();
    for l in logs.lines().filter(|l| {
        l.starts_with("---")
            || l.contains("heard back")
            || l.contains("did not run")
            || l.contains("panic")
    }) {
        eprintln!("  {l}");
    }
    assert!(
        r.locks().iter().any(|l| l.0 > 21.0 && !l.1),
        "never unlocked again after the last stop:\n{s}\n{logs}"
    );
}
