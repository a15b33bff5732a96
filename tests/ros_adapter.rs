//! The ROS 2 adapter across processes: the real daemon, the real `faultmon-ros`, and an
//! independent ROS 2 peer (`tests/python/ros_peer.py`: Cyclone DDS from Python, the ROS 2
//! messages declared as IDL under their DDS type names, no code shared with the project) that
//! publishes the RB-Kairos sessions in real time and reads the lock and `/diagnostics`.
//!
//! Each rig has its own shared-memory domain and its own DDS domain, so the tests run side by
//! side. Times are the peer's session time (seconds since its first message); the test turns
//! its own actions (a `kill -9`) into that time with the epoch the peer announces.

use crate::util::{kairos_data, root, ros_bin, Domain, HangGuard, Proc};
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// DDS domains for the rigs (ROS_DOMAIN_ID 0 is what a developer's own ROS 2 graph uses).
static NEXT_DDS_DOMAIN: AtomicU32 = AtomicU32::new(0);

pub(crate) fn python_ok() -> bool {
    crate::util::python_has("cyclonedds", "cyclonedds==11.0.1")
}

/// One event the peer printed.
#[derive(Clone, Debug)]
pub(crate) struct Event {
    pub(crate) t: f64,
    pub(crate) json: serde_json::Value,
}

impl Event {
    pub(crate) fn lock(&self) -> Option<bool> {
        self.json.get("lock").and_then(|v| v.as_bool())
    }
    pub(crate) fn diag(&self) -> Option<u64> {
        self.json.get("diag").and_then(|v| v.as_u64())
    }
    pub(crate) fn value(&self, key: &str) -> Option<&str> {
        self.json.get("values")?.get(key)?.as_str()
    }
}

/// The daemon, the adapter and the peer of one scenario.
pub(crate) struct Rig {
    pub(crate) d: Domain,
    pub(crate) daemon: Option<Proc>,
    pub(crate) adapter: Option<Proc>,
    /// Killed when the rig is dropped.
    _peer: crate::util::Proc,
    rx: std::sync::mpsc::Receiver<String>,
    pub(crate) events: Vec<Event>,
    pub(crate) start_epoch: f64,
}

/// The RB-Kairos config with its gyro, on a fresh shared-memory domain, with `extra` TOML. These
/// rigs have no twist_mux (the replayed robot is not driven by commands), so the stop path is
/// not required to be armed unless `ros_extra` says so (`tests/ros_stop_path.rs` has one).
fn kairos_config(d: &Domain, dds: u32, daemon_extra: &str, ros_extra: &str) {
    let base = std::fs::read_to_string(root().join("config/examples/rb-kairos-imu.toml")).unwrap();
    let text = format!(
        "{base}\n[daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\n{daemon_extra}\n\n[ros.adapter]\ndomain_id = {dds}\nservice_mapping = \"cyclone\"\nrequire_armed = false\n{ros_extra}\n",
        d.root.display(),
        d.prefix
    );
    std::fs::write(&d.config_path, text).unwrap();
}

pub(crate) fn start_daemon(d: &Domain) -> Proc {
    Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    )
}

pub(crate) fn start_adapter(d: &Domain, env: &[(&str, String)]) -> Proc {
    let mut cmd = Command::new(ros_bin());
    cmd.args(["--config", d.config_path.to_str().unwrap()])
        .env("FAULTMON_LOG", "info")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    Proc::spawn("faultmon-ros", &mut cmd)
}

impl Rig {
    /// Starts the daemon, the adapter and the peer (`peer_args` after the data, session and
    /// domain), and waits for the peer's first line.
    pub(crate) fn start(
        tag: &str,
        daemon_extra: &str,
        ros_extra: &str,
        adapter_env: &[(&str, String)],
        peer_args: &[&str],
    ) -> Rig {
        let d = Domain::new(tag, "", "");
        let dds =
            100 + NEXT_DDS_DOMAIN.fetch_add(1, Ordering::Relaxed) + 20 * (std::process::id() % 5);
        kairos_config(&d, dds, daemon_extra, ros_extra);
        let daemon = start_daemon(&d);
        let adapter = start_adapter(&d, adapter_env);
        let data = kairos_data().expect("the RB-Kairos data");
        let mut cmd = Command::new("python3");
        cmd.arg(root().join("tests/python/ros_peer.py"))
            .args([
                "--data",
                data.to_str().unwrap(),
                "--domain",
                &dds.to_string(),
            ])
            .args(peer_args)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        let mut peer = Proc::spawn("ros_peer.py", &mut cmd);
        let out = peer.child.0.stdout.take().expect("the peer's stdout");
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        std::thread::spawn(move || {
            for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let mut rig = Rig {
            d,
            daemon: Some(daemon),
            adapter: Some(adapter),
            _peer: peer,
            rx,
            events: Vec::new(),
            start_epoch: 0.0,
        };
        let ready = rig
            .read_until(Duration::from_secs(30), |e| e.json.get("ready").is_some())
            .expect("the peer's ready line");
        rig.start_epoch = ready.json["start_epoch"].as_f64().unwrap();
        rig
    }

    /// Reads events until `f` holds for one (returned) or `timeout` passes.
    pub(crate) fn read_until(
        &mut self,
        timeout: Duration,
        mut f: impl FnMut(&Event) -> bool,
    ) -> Option<Event> {
        let end = std::time::Instant::now() + timeout;
        while let Some(left) = end.checked_duration_since(std::time::Instant::now()) {
            match self.rx.recv_timeout(left) {
                Ok(line) => {
                    let Ok(json) = serde_json::from_str::<serde_json::Value>(&line) else {
                        panic!("the peer printed {line:?}");
                    };
                    let e = Event {
                        t: json.get("t").and_then(|v| v.as_f64()).unwrap_or(f64::NAN),
                        json,
                    };
                    self.events.push(e.clone());
                    if f(&e) {
                        return Some(e);
                    }
                }
                Err(_) => return None,
            }
        }
        None
    }

    /// Reads until the peer's session time reaches `t`.
    pub(crate) fn until(&mut self, t: f64) {
        let wait = Duration::from_secs_f64((t - self.now()).max(0.0) + 5.0);
        self.read_until(wait, |e| e.t >= t);
    }

    /// Reads until the peer is done.
    pub(crate) fn finish(&mut self) {
        self.read_until(Duration::from_secs(150), |e| e.json.get("done").is_some())
            .expect("the peer finishes");
    }

    /// The peer's session time now.
    pub(crate) fn now(&self) -> f64 {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64()
            - self.start_epoch
    }

    pub(crate) fn locks(&self) -> Vec<(f64, bool)> {
        self.events
            .iter()
            .filter_map(|e| e.lock().map(|l| (e.t, l)))
            .collect()
    }

    pub(crate) fn diags(&self) -> Vec<&Event> {
        self.events.iter().filter(|e| e.diag().is_some()).collect()
    }

    /// Stops the adapter (SIGTERM) and returns its log.
    pub(crate) fn adapter_log(&mut self) -> String {
        let a = self.adapter.take().expect("the adapter runs");
        a.signal(rustix::process::Signal::TERM);
        a.wait(Duration::from_secs(10)).1
    }

    pub(crate) fn summary(&self) -> String {
        let mut s = String::new();
        let mut last = None;
        for (t, l) in self.locks() {
            if last != Some(l) {
                s.push_str(&format!("  {t:.2} s lock {l}\n"));
                last = Some(l);
            }
        }
        for e in self.diags() {
            s.push_str(&format!(
                "  {:.2} s diag {} {}\n",
                e.t,
                e.diag().unwrap_or(9),
                e.json["message"]
            ));
        }
        for e in &self.events {
            if e.json.get("reset").is_some() {
                s.push_str(&format!("  {:.2} s reset {}\n", e.t, e.json));
            }
        }
        s
    }
}

/// A normal session: locked until the daemon has evidence, then unlocked, never a FAULT, the
/// diagnostics OK; locked again once the data stops.
fn normal_session(pose: &str) {
    let _g = HangGuard::new("ros normal session", 150);
    let mut r = Rig::start(
        &format!("ros-normal-{pose}"),
        "",
        if pose == "tf" {
            "[ros]\npose_topic = \"/tf\"\n"
        } else {
            ""
        },
        &[],
        &[
            "--session",
            "normal_plan",
            "--pose",
            pose,
            "--duration",
            "20",
            "--listen",
            "1.5",
        ],
    );
    r.finish();
    let log = r.adapter_log();
    let s = r.summary();
    let locks = r.locks();
    assert!(
        locks.len() > 20 * 40,
        "the lock is published at 50 Hz: {} messages\n{s}",
        locks.len()
    );
    // Locked first, unlocked once evidence flows, within the first seconds.
    assert_eq!(locks.first().map(|l| l.1), Some(true), "{s}");
    let unlocked = locks.iter().find(|l| !l.1).map(|l| l.0);
    assert!(
        unlocked.is_some_and(|t| t < 5.0),
        "never unlocked within 5 s:\n{s}\n{log}"
    );
    assert!(
        r.diags().iter().all(|e| e.diag() != Some(2)),
        "a FAULT on a normal session:\n{s}"
    );
    assert!(
        r.diags()
            .iter()
            .any(|e| e.diag() == Some(0) && e.value("locked") == Some("false")),
        "{s}"
    );
    // After the data: locked again (the daemon goes STALE).
    assert_eq!(locks.last().map(|l| l.1), Some(true), "{s}");
    // Nothing was dropped on a clean session.
    let last = r
        .diags()
        .into_iter()
        .rev()
        .find(|e| e.value("wheels_messages").is_some())
        .unwrap()
        .clone();
    for k in ["wheels_messages", "pose_messages", "imu_messages"] {
        let v = last.value(k).unwrap();
        assert!(v.contains(" 0 dropped"), "{k}: {v}\n{s}");
    }
    if pose == "tf" {
        assert!(!log.contains("cannot give the pose"), "{log}");
    }
}

#[test]
fn a_normal_session_unlocks_once_evidence_flows_amcl_pose() {
    if !python_ok() {
        return;
    }
    normal_session("amcl");
}

#[test]
fn a_normal_session_unlocks_once_evidence_flows_tf_chain() {
    if !python_ok() {
        return;
    }
    normal_session("tf");
}

/// A wheel scaled by −0.3 from mid-session: the lock goes true with the FAULT, and the
/// diagnostics say ERROR, naming the wheel.
#[test]
fn a_scaled_wheel_locks_with_the_fault_and_diagnostics_name_it() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros scaled wheel", 150);
    let mut r = Rig::start(
        "ros-scale",
        "",
        "",
        &[],
        &[
            "--session",
            "normal_plan",
            "--scale",
            "front_left:-0.3@12",
            "--duration",
            "40",
        ],
    );
    r.finish();
    let s = r.summary();
    let fault = r
        .diags()
        .into_iter()
        .find(|e| e.diag() == Some(2))
        .unwrap_or_else(|| panic!("no ERROR diagnostics after the onset:\n{s}"))
        .clone();
    assert!(fault.t > 12.0, "a FAULT before the onset:\n{s}");
    assert!(fault.t < 40.0, "{s}");
    // The wheel named: front_left is wheel 2 of the config.
    let named = r
        .diags()
        .into_iter()
        .filter(|e| e.diag() == Some(2))
        .any(|e| e.value("wheel") == Some("2"));
    assert!(
        named,
        "the diagnostics never named wheel 2 (front_left):\n{s}"
    );
    // The robot's name, as its fleet keys and its flight recordings carry it.
    let robot = r.d.config().robot_name();
    assert_eq!(
        fault.json.get("hardware_id").and_then(|v| v.as_str()),
        Some(robot.as_str()),
        "the diagnostics' hardware_id is not the robot's name"
    );
    // The lock went true no later than 100 ms after the FAULT's diagnostics (both are
    // published on the change), and never false again.
    let locks = r.locks();
    let last_false = locks
        .iter()
        .rev()
        .find(|l| !l.1)
        .map(|l| l.0)
        .unwrap_or(0.0);
    assert!(
        last_false <= fault.t + 0.1,
        "unlocked at {last_false} s after the FAULT at {} s:\n{s}",
        fault.t
    );
}

/// The fail-safe paths: `kill -9` of the daemon locks within 200 ms; a restarted daemon stays
/// locked until a reset (restart_interlock); `kill -9` of the adapter stops the lock's messages
/// (what twist_mux locks on); a restarted adapter stays locked until a reset (the daemon's
/// STALE latched while the inputs were gone); the Trigger service resets.
#[test]
fn killed_and_restarted_processes_stay_locked_until_a_reset() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros lifecycle", 170);
    // Resets over ROS 2 are the owner's explicit choice, and act only at standstill: the robot
    // stands still for 2.4 s before each reset that must act, and one reset comes while it
    // drives (7 s: refused).
    let mut r = Rig::start(
        "ros-life",
        "restart_interlock = true\nstale_latches = true\n",
        "reset = \"unauthenticated\"\n",
        &[],
        &[
            "--session",
            "normal_plan",
            "--duration",
            "42",
            "--pause",
            "1.8:2.4",
            "--pause",
            "14.8:2.4",
            "--pause",
            "30.8:2.4",
            "--reset-at",
            "3",
            "--reset-at",
            "7",
            "--reset-at",
            "16",
            "--reset-at",
            "32",
        ],
    );
    // Before the first reset: locked (restart interlock), after it: unlocked.
    r.until(2.9);
    assert!(
        r.locks().iter().all(|l| l.1),
        "unlocked before any reset:\n{}",
        r.summary()
    );
    r.until(9.0);
    assert!(
        r.locks().iter().any(|l| !l.1),
        "not unlocked after the reset at 3 s:\n{}",
        r.summary()
    );
    // kill -9 of the daemon.
    let killed_at = r.now();
    r.daemon
        .take()
        .unwrap()
        .signal(rustix::process::Signal::KILL);
    r.until(killed_at + 1.0);
    let after: Vec<(f64, bool)> = r.locks().into_iter().filter(|l| l.0 > killed_at).collect();
    let first_true = after.iter().find(|l| l.1).map(|l| l.0);
    assert!(
        first_true.is_some_and(|t| t - killed_at <= 0.2),
        "lock after kill -9 of the daemon at {killed_at:.3}: {first_true:?}\n{}",
        r.summary()
    );
    let relocked = first_true.unwrap();
    assert!(
        after.iter().filter(|l| l.0 > relocked).all(|l| l.1),
        "{}",
        r.summary()
    );
    // Restart: locked until the reset at 16 s.
    r.until(12.0);
    r.daemon = Some(start_daemon(&r.d));
    r.until(15.9);
    assert!(
        r.locks().iter().filter(|l| l.0 > relocked).all(|l| l.1),
        "unlocked before the reset:\n{}",
        r.summary()
    );
    r.until(21.0);
    let unlocked_again = r
        .locks()
        .iter()
        .filter(|l| l.0 > 16.0)
        .find(|l| !l.1)
        .map(|l| l.0);
    assert!(
        unlocked_again.is_some(),
        "the reset at 16 s did not unlock:\n{}",
        r.summary()
    );
    // kill -9 of the adapter: its lock messages stop.
    let killed_at = r.now();
    r.adapter
        .take()
        .unwrap()
        .signal(rustix::process::Signal::KILL);
    r.until(killed_at + 3.0);
    let last_before = r
        .locks()
        .iter()
        .rev()
        .find(|l| l.0 <= killed_at + 0.05)
        .map(|l| l.0)
        .unwrap_or(0.0);
    let during: Vec<_> = r
        .locks()
        .into_iter()
        .filter(|l| l.0 > killed_at + 0.05)
        .collect();
    assert!(
        during.is_empty(),
        "lock messages after kill -9 of the adapter: {during:?}"
    );
    assert!(killed_at - last_before < 0.2, "{}", r.summary());
    // Restart of the adapter: the daemon went STALE without inputs (latched): locked until the
    // reset at 32 s.
    let restarted = r.now();
    r.adapter = Some(start_adapter(&r.d, &[]));
    r.until(31.9);
    let after_restart: Vec<_> = r.locks().into_iter().filter(|l| l.0 > restarted).collect();
    assert!(
        !after_restart.is_empty(),
        "the restarted adapter publishes no lock:\n{}",
        r.summary()
    );
    assert!(
        after_restart.iter().all(|l| l.1),
        "unlocked before the reset:\n{}",
        r.summary()
    );
    r.finish();
    let s = r.summary();
    let resets: Vec<bool> = r
        .events
        .iter()
        .filter_map(|e| e.json.get("reset").and_then(|v| v.as_bool()))
        .collect();
    assert_eq!(resets, vec![true, false, true, true], "{s}");
    let moving = r
        .events
        .iter()
        .filter(|e| e.json.get("reset").is_some())
        .nth(1)
        .and_then(|e| e.json["message"].as_str())
        .unwrap_or("");
    assert!(moving.contains("moving"), "the refusal says why: {moving}");
    // Open resets are a WARN on an otherwise OK robot.
    assert!(
        r.diags().iter().any(|e| e.diag() == Some(1)
            && e.json["message"]
                .as_str()
                .is_some_and(|m| m.contains("unauthenticated"))),
        "no WARN for open resets:\n{s}"
    );
    assert!(
        r.locks().iter().filter(|l| l.0 > 32.0).any(|l| !l.1),
        "the reset at 32 s did not unlock:\n{s}"
    );
}

/// Bad input never unlocks: a joint missing, the wrong message type on the wheels' topic, a
/// pose frame that never connects, stamps from the future. Each is said in the adapter's log,
/// naming the topic and the problem, and counted.
#[test]
fn bad_input_is_named_counted_and_never_unlocks() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros bad input", 150);
    let cases: [(&str, &str, Vec<&str>, &[&str]); 4] = [
        (
            "joint",
            "",
            vec!["--drop-joint", "robot_back_right_wheel_joint@0"],
            &[
                "/joint_states",
                "robot_back_right_wheel_joint",
                "back_right",
            ],
        ),
        (
            "type",
            "",
            vec!["--wrong-joint-type"],
            &[
                "/joint_states",
                "std_msgs/msg/String",
                "sensor_msgs/msg/JointState",
            ],
        ),
        (
            "frame",
            "[ros]\npose_topic = \"/tf\"\nmap_frame = \"world\"\n",
            vec!["--pose", "tf"],
            &[
                "/tf",
                "\"world\"",
                "does not connect",
                "base_link <- odom <- map",
            ],
        ),
        (
            "future",
            "",
            vec!["--future", "5@0"],
            &["/joint_states", "in the future"],
        ),
    ];
    std::thread::scope(|scope| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(tag, ros_extra, args, needles)| {
                scope.spawn(move || {
                    // The frame case: the config's map frame is one the robot never publishes.
                    let mut peer_args = vec!["--session", "normal_plan_1", "--duration", "9"];
                    peer_args.extend(args.iter());
                    let mut r =
                        Rig::start(&format!("ros-bad-{tag}"), "", ros_extra, &[], &peer_args);
                    r.finish();
                    let log = r.adapter_log();
                    let s = r.summary();
                    assert!(
                        r.locks().len() > 100,
                        "{tag}: the lock is published: {}\n{s}",
                        r.locks().len()
                    );
                    assert!(
                        r.locks().iter().all(|l| l.1),
                        "{tag}: unlocked on bad input:\n{s}\n{log}"
                    );
                    for n in *needles {
                        assert!(log.contains(n), "{tag}: the log does not say {n:?}:\n{log}");
                    }
                    (tag.to_string(), s)
                })
            })
            .collect();
        for h in handles {
            let (tag, _) = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
            eprintln!("bad input {tag}: locked throughout");
        }
    });
}

/// A step of the system clock by +10 s and by −10 s mid-session (the robot's stamps and the
/// adapter's clock step together, as on one computer; the adapter's step is the test hook
/// FAULTMON_TEST_CLOCK_STEP, the test cannot step the machine's clock): no FAULT, the step
/// logged, and the lock unlocks again once evidence flows on the new offset.
#[test]
fn a_system_clock_step_neither_faults_nor_unlocks_without_evidence() {
    if !python_ok() {
        return;
    }
    let _g = HangGuard::new("ros clock step", 150);
    std::thread::scope(|scope| {
        let hs: Vec<_> = [10.0f64, -10.0]
            .into_iter()
            .map(|step| {
                scope.spawn(move || {
                    let epoch = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .unwrap()
                        .as_secs_f64()
                        + 14.0;
                    let env = [("FAULTMON_TEST_CLOCK_STEP", format!("{step}@{epoch}"))];
                    let peer_step = format!("--stamp-step={step}@{epoch}");
                    let mut r = Rig::start(
                        &format!("ros-clock{}", step as i32),
                        "",
                        "",
                        &env,
                        &["--session", "normal_plan", "--duration", "24", &peer_step],
                    );
                    r.finish();
                    let log = r.adapter_log();
                    let s = r.summary();
                    let step_t = epoch - r.start_epoch;
                    assert!(
                        r.diags().iter().all(|e| e.diag() != Some(2)),
                        "step {step}: a FAULT:\n{s}\n{log}"
                    );
                    assert!(
                        log.contains("the system clock stepped"),
                        "step {step}: not logged:\n{log}"
                    );
                    assert!(
                        r.locks().iter().any(|l| l.0 > step_t + 0.5 && !l.1),
                        "step {step}: never unlocked after the step at {step_t:.1} s:\n{s}\n{log}"
                    );
                })
            })
            .collect();
        for h in hs {
            h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
        }
    });
}
