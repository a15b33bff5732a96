//! The regression suite of the safety promise — "the state is OK only while fresh, valid evidence
//! says the motion adds up" — against the real daemon, by hostile or unlucky peers written from
//! the README's contract alone (plain iceoryx2 and `#[repr(C)]` structs, in this test process),
//! and long-running clients (the Rust client here, `faultmon watch` as a child process).
//!
//! Every scenario ends with "never OK": blind inputs (frozen or alternating seq, a discontinuity
//! on every pose, encoders that never cover the poses), a forged future-stamped OK, a restart
//! after a latched FAULT, a consumer that could block the loop, replayed resets, deleted
//! services; and the counters add up.

use crate::util::{
    bin, now_ns, wait_for, Domain, HangGuard, Proc, RawEncoder, RawPose, RawReset, RawSafety,
};
use faultmon_client::{SafetyClient, StatusClient};
use faultmon_contract::{cause, counter, evidence, state, SafetyState, Status};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use std::io::BufRead;
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

pub(crate) fn daemon(d: &Domain) -> Proc {
    Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    )
}

pub(crate) fn client(d: &Domain) -> SafetyClient {
    wait_for(5 * SECOND, || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .expect("safety client")
}

/// How a publisher misbehaves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Mode {
    Clean,
    FrozenEncoderSeq,
    AlternatingEncoderSeq,
    FrozenPoseSeq,
    DiscontinuityOnEveryPose,
    /// Every pose flagged as a discontinuity, and one clean pose 20 ms after a flagged one
    /// every 0.9 s: one 20 ms observation per 0.9 s meets the evidence deadline.
    SparseClean,
    /// Encoder stamps 5 s behind the poses' (longer than the pose queue holds).
    LaggingEncoders,
}

/// A robot's two publishers, written from the contract: the CoBot omni4 of the test config
/// driving straight ahead at 0.3 m/s, encoders at 100 Hz, poses at 10 Hz, each sample notified.
pub(crate) struct Robot {
    _node: Node<ipc::Service>,
    enc: Publisher<ipc::Service, RawEncoder, ()>,
    enc_note: Notifier<ipc::Service>,
    pose: Publisher<ipc::Service, RawPose, ()>,
    pose_note: Notifier<ipc::Service>,
    t0: u64,
    k: u64,
    pose_seq: u64,
    /// Wheel 1's reported travel, scaled by (1 + ε) from when a fault is on.
    angles: [f64; 8],
}

impl Robot {
    pub(crate) fn open(d: &Domain) -> Robot {
        let node = d.raw_node();
        let svc = |name: &str| ServiceName::new(name).unwrap();
        // The daemon creates the input services: wait for all of them.
        let (enc_ps, pose_ps, enc_ev, pose_ev) = wait_for(5 * SECOND, || {
            let ps = |name| node.service_builder(&svc(name));
            Some((
                ps("robot/encoders")
                    .publish_subscribe::<RawEncoder>()
                    .open()
                    .ok()?,
                ps("robot/pose")
                    .publish_subscribe::<RawPose>()
                    .open()
                    .ok()?,
                ps("robot/encoders").event().open().ok()?,
                ps("robot/pose").event().open().ok()?,
            ))
        })
        .expect("the daemon's input services");
        Robot {
            enc: enc_ps.publisher_builder().create().unwrap(),
            enc_note: enc_ev.notifier_builder().create().unwrap(),
            pose: pose_ps.publisher_builder().create().unwrap(),
            pose_note: pose_ev.notifier_builder().create().unwrap(),
            _node: node,
            t0: now_ns(),
            k: 0,
            pose_seq: 0,
            angles: [0.0; 8],
        }
    }

    /// Drives for `secs` in real time; `each` sees every step (for polling clients).
    pub(crate) fn drive(&mut self, secs: f64, mode: Mode, eps: f64, each: &mut dyn FnMut()) {
        let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1 * 0.01;
        let signs = [-1.0, 1.0, -1.0, 1.0];
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            self.k += 1;
            let k = self.k;
            let stamp = self.t0 + k * 10_000_000;
            while now_ns() < stamp {
                std::thread::sleep(Duration::from_micros(200));
            }
            for i in 0..4 {
                let scale = if i == 1 { 1.0 + eps } else { 1.0 };
                self.angles[i] += signs[i] * rate * scale;
            }
            let seq = match mode {
                Mode::FrozenEncoderSeq => 42,
                Mode::AlternatingEncoderSeq => 100 - (k % 2),
                _ => k,
            };
            let enc_stamp = if mode == Mode::LaggingEncoders {
                stamp - 5_000_000_000
            } else {
                stamp
            };
            self.enc
                .send_copy(RawEncoder {
                    stamp_ns: enc_stamp,
                    seq,
                    wheel_count: 4,
                    reserved: 0,
                    position_rad: self.angles,
                })
                .unwrap();
            self.enc_note.notify().unwrap();
            let sparse_clean = mode == Mode::SparseClean && k % 90 == 2;
            if k % 10 == 0 || sparse_clean {
                self.pose_seq += 1;
                self.pose
                    .send_copy(RawPose {
                        stamp_ns: stamp,
                        seq: if mode == Mode::FrozenPoseSeq {
                            7
                        } else {
                            self.pose_seq
                        },
                        x_m: 0.3 * k as f64 * 0.01,
                        y_m: 0.0,
                        theta_rad: 0.0,
                        flags: u32::from(
                            matches!(mode, Mode::DiscontinuityOnEveryPose | Mode::SparseClean)
                                && !sparse_clean,
                        ),
                        reserved: 0,
                    })
                    .unwrap();
                self.pose_note.notify().unwrap();
            }
            each();
        }
    }
}

/// Clean driving until motion is allowed, then `mode` with one wheel at ε = −0.5 (which a clean
/// stream reports as FAULT within about a second): motion must never be allowed again once the
/// evidence deadline has passed, and the state must say why.
fn blind(tag: &str, mode: Mode, clean_first: bool) -> (SafetyState, Status) {
    let _g = HangGuard::new("hostile::blind", 60);
    let d = Domain::new(tag, "", "");
    let _daemon = daemon(&d);
    let mut c = client(&d);
    let mut status = StatusClient::open(&d.config()).unwrap();
    let mut robot = Robot::open(&d);
    if clean_first {
        let mut allowed = false;
        robot.drive(2.0, Mode::Clean, 0.0, &mut || {
            allowed |= c.motion_allowed(now_ns())
        });
        assert!(allowed, "{tag}: clean driving never allowed motion");
    }
    let start = Instant::now();
    let deadline = Duration::from_millis(1000 + 300);
    let mut allowed_after_deadline = 0u32;
    robot.drive(4.0, mode, -0.5, &mut || {
        if c.motion_allowed(now_ns()) && start.elapsed() > deadline {
            allowed_after_deadline += 1;
        }
    });
    assert_eq!(
        allowed_after_deadline, 0,
        "{tag}: motion allowed past the evidence deadline with {mode:?}"
    );
    let s = c.poll().unwrap().expect("a state");
    assert_ne!(s.state, state::OK, "{tag}: {s:?}");
    let st = wait_for(SECOND, || status.latest().ok().flatten()).expect("status");
    (s, st)
}

#[test]
fn frozen_encoder_seq_is_never_ok() {
    let (s, st) = blind("frozen-enc", Mode::FrozenEncoderSeq, true);
    assert!(
        s.cause & cause::ENCODERS_STALE != 0 && s.cause & cause::INVALID_INPUT != 0,
        "{s:?}"
    );
    assert!(
        st.counters[counter::SEQ_REJECTED] > 300,
        "{:?}",
        st.counters
    );
}

#[test]
fn alternating_encoder_seq_is_never_ok() {
    let (s, st) = blind("alt-enc", Mode::AlternatingEncoderSeq, true);
    assert_eq!(s.state, state::STALE, "{s:?}");
    // Restarts are accepted at most twice a second; the rest is rejected.
    assert!(st.counters[counter::RESTARTS] <= 12, "{:?}", st.counters);
    assert!(
        st.counters[counter::SEQ_REJECTED] > 300,
        "{:?}",
        st.counters
    );
}

#[test]
fn frozen_pose_seq_is_never_ok() {
    let (s, _) = blind("frozen-pose", Mode::FrozenPoseSeq, true);
    assert!(
        s.cause & cause::POSE_STALE != 0 && s.cause & cause::INVALID_INPUT != 0,
        "{s:?}"
    );
}

#[test]
fn a_discontinuity_on_every_pose_is_no_evidence() {
    let (s, st) = blind("discont", Mode::DiscontinuityOnEveryPose, true);
    assert_eq!(
        (s.state, s.cause),
        (state::STALE, cause::NO_EVIDENCE),
        "{s:?}"
    );
    assert_eq!(
        st.no_evidence_reason,
        evidence::POSE_DISCONTINUITIES,
        "{}",
        evidence::name(st.no_evidence_reason)
    );
}

#[test]
fn one_short_clean_interval_now_and_then_is_no_evidence() {
    // The deadline is met (one observation every 0.9 s) by 20 ms of observed motion: a wheel at
    // half its travel must not keep the state OK.
    let (s, st) = blind("sparse", Mode::SparseClean, true);
    assert!(
        s.state == state::FAULT
            || (s.cause & cause::NO_EVIDENCE != 0 && st.no_evidence_reason == evidence::THIN),
        "{s:?} reason {}",
        evidence::name(st.no_evidence_reason)
    );
    assert!(st.counters[counter::OBSERVATIONS] > 0, "{:?}", st.counters);
}

#[test]
fn encoders_that_never_cover_the_poses_are_no_evidence() {
    // From the start: the encoders' stamps always 5 s behind the poses'.
    let (s, st) = blind("lagging", Mode::LaggingEncoders, false);
    assert_eq!(
        (s.state, s.cause),
        (state::STALE, cause::NO_EVIDENCE),
        "{s:?}"
    );
    assert_eq!(st.counters[counter::OBSERVATIONS], 0);
    assert_eq!(
        st.no_evidence_reason,
        evidence::NO_ENCODER_COVERAGE,
        "{}",
        evidence::name(st.no_evidence_reason)
    );
}

/// Lines a child prints, collected by a thread.
fn lines_of(p: &mut Proc) -> std::sync::mpsc::Receiver<(Instant, String)> {
    let (tx, rx) = std::sync::mpsc::channel();
    let out = p.child.0.stdout.take().expect("piped stdout");
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send((Instant::now(), l)).is_err() {
                break;
            }
        }
    });
    rx
}

fn watch(d: &Domain) -> Proc {
    Proc::spawn(
        "watch",
        std::process::Command::new(bin())
            .args(["watch", "--config", d.config_path.to_str().unwrap()])
            .args(["--timeout-ms", "100", "--duration", "40"])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::null()),
    )
}

/// An operator tool's reset publisher, written from the contract; kept open, as `faultmon
/// reset` keeps its own until the daemon confirms.
pub(crate) struct Resetter {
    publisher: Publisher<ipc::Service, RawReset, ()>,
    notifier: Notifier<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl Resetter {
    pub(crate) fn open(d: &Domain) -> Resetter {
        let node = d.raw_node();
        let svc = ServiceName::new("faultmon/reset").unwrap();
        let ps = wait_for(5 * SECOND, || {
            node.service_builder(&svc)
                .publish_subscribe::<RawReset>()
                .open()
                .ok()
        })
        .expect("the daemon's reset service");
        let ev = node.service_builder(&svc).event().open().unwrap();
        Resetter {
            publisher: ps.publisher_builder().create().unwrap(),
            notifier: ev.notifier_builder().create().unwrap(),
            _node: node,
        }
    }

    /// As `faultmon reset` does: while the client still reads a latched FAULT, a fresh request
    /// every 20 steps of the drive (a request can be lost while a new publisher connects).
    pub(crate) fn until_released(&self, step: &mut u64, c: &SafetyClient) {
        let latched = c.latest().is_some_and(|s| s.state == state::FAULT);
        if latched && *step % 20 == 0 {
            self.send(now_ns(), *step);
        }
        *step += 1;
    }

    pub(crate) fn send(&self, stamp_ns: u64, seq: u64) {
        self.publisher
            .send_copy(RawReset { stamp_ns, seq })
            .unwrap();
        self.notifier.notify().unwrap();
    }
}

#[test]
fn a_forged_future_ok_and_a_kill_never_release_a_latched_fault() {
    let _g = HangGuard::new("hostile::forge", 90);
    let d0 = Domain::new("forge", "", "");
    let latch = d0.dir().join("state/latch");
    std::fs::create_dir_all(latch.parent().unwrap()).unwrap();
    d0.write_config(&format!("state_file = \"{}\"", latch.display()), "");
    let d = d0;
    let mut daemon1 = daemon(&d);
    let mut c = client(&d);
    let mut w = watch(&d);
    let watched = lines_of(&mut w);
    let mut robot = Robot::open(&d);
    let mut allowed = false;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed |= c.motion_allowed(now_ns())
    });
    assert!(allowed, "clean driving never allowed motion");
    // One wheel at ε = −0.5: FAULT, latched and persisted.
    let mut faulted = false;
    robot.drive(6.0, Mode::Clean, -0.5, &mut || {
        faulted |= c
            .poll()
            .ok()
            .flatten()
            .is_some_and(|s| s.state == state::FAULT)
    });
    assert!(faulted, "ε = −0.5 not detected");
    assert!(
        wait_for(SECOND, || latch.exists().then_some(())).is_some(),
        "the latched FAULT was not persisted in {}",
        latch.display()
    );
    // kill -9, what Restart=on-failure recovers from.
    let _ = daemon1.child.0.kill();
    let _ = daemon1.child.0.wait();
    // A forger publishes one OK stamped u64::MAX, and goes.
    {
        let node = d.raw_node();
        let svc = ServiceName::new("faultmon/safety").unwrap();
        let ps = node
            .service_builder(&svc)
            .publish_subscribe::<RawSafety>()
            .open()
            .unwrap();
        let p = wait_for(2 * SECOND, || ps.publisher_builder().create().ok())
            .expect("the dead daemon's publisher slot is freed");
        let ev = node.service_builder(&svc).event().open().unwrap();
        let n = ev.notifier_builder().create().unwrap();
        // Repeated until it reaches the subscribers (the new publisher connects to them on send).
        let mut reached = 0;
        for seq in (u64::MAX - 50)..=u64::MAX {
            reached += p
                .send_copy(RawSafety {
                    stamp_ns: u64::MAX,
                    seq,
                    input_stamp_ns: u64::MAX,
                    state: state::OK,
                    cause: 0,
                    min_probability: 1.0,
                })
                .unwrap();
            n.notify().unwrap();
            std::thread::sleep(Duration::from_millis(2));
            // The long-running client reads all the while.
            let _ = c.motion_allowed(now_ns());
        }
        eprintln!("forgery reached {reached}");
        assert!(reached > 0, "the forgery reached no subscriber");
        // Delivered, then the forger exits.
        std::thread::sleep(Duration::from_millis(100));
    }
    let forged_at = Instant::now();
    let mut allowed_since_kill = 0;
    robot.drive(0.5, Mode::Clean, 0.0, &mut || {
        allowed_since_kill += u32::from(c.motion_allowed(now_ns()))
    });
    assert!(
        c.latest().is_some_and(|s| s.stamp_ns == u64::MAX),
        "the forged state arrived: {:?}",
        c.latest()
    );
    // The restarted daemon starts in FAULT: the latch survived it.
    let _daemon2 = daemon(&d);
    let mut latched = None;
    robot.drive(4.0, Mode::Clean, 0.0, &mut || {
        allowed_since_kill += u32::from(c.motion_allowed(now_ns()));
        if let Ok(Some(s)) = c.poll() {
            if s.state == state::FAULT && s.cause & cause::LATCHED_BEFORE_RESTART != 0 {
                latched.get_or_insert(s);
            }
        }
    });
    assert_eq!(allowed_since_kill, 0, "motion allowed after the kill");
    let s = latched.expect("the restarted daemon did not start in FAULT (latched-before-restart)");
    assert!(
        s.cause & cause::FAULT_WHEEL != 0 || s.cause & 0b111 != 0,
        "{s:?}"
    );
    // The long-running `faultmon watch` never showed OK after the forgery, and shows the FAULT.
    let seen: Vec<(Instant, String)> = watched.try_iter().collect();
    let after: Vec<&String> = seen
        .iter()
        .filter(|(t, _)| *t > forged_at)
        .map(|(_, l)| l)
        .collect();
    assert!(
        !after.iter().any(|l| l.contains(" OK ")),
        "watch showed OK after the forgery: {after:?}"
    );
    assert!(
        after
            .iter()
            .any(|l| l.contains("FAULT") && l.contains("latched-before-restart")),
        "watch did not show the restarted daemon's FAULT: {seen:?}"
    );
    // A reset releases it; the file goes with it; clean driving is OK again.
    // Kept open while the daemon reads it: a publisher's unread samples go with it.
    let resetter = Resetter::open(&d);
    let mut ok_again = false;
    let mut k = 0u64;
    robot.drive(3.0, Mode::Clean, 0.0, &mut || {
        ok_again |= c.motion_allowed(now_ns());
        resetter.until_released(&mut k, &c);
    });
    assert!(ok_again, "not OK after the reset: {:?}", c.latest());
    assert!(!latch.exists(), "the reset did not remove the state file");
}

#[test]
fn restart_interlock_and_a_corrupt_state_file_start_in_fault() {
    let _g = HangGuard::new("hostile::interlock", 90);
    let d = Domain::new("interlock", "restart_interlock = true", "");
    let dm = daemon(&d);
    let mut c = client(&d);
    let mut robot = Robot::open(&d);
    let mut allowed = 0;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed += u32::from(c.motion_allowed(now_ns()))
    });
    assert_eq!(allowed, 0, "the restart interlock allowed motion");
    let s = c.poll().unwrap().unwrap();
    assert_eq!(
        (s.state, s.cause),
        (state::FAULT, cause::RESTART_INTERLOCK),
        "{s:?}"
    );
    let resetter = Resetter::open(&d);
    let mut ok = false;
    let mut k = 0u64;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        ok |= c.motion_allowed(now_ns());
        resetter.until_released(&mut k, &c);
    });
    assert!(ok, "not OK after the reset: {:?}", c.latest());
    // `systemctl restart`: SIGTERM, start again: FAULT again.
    dm.signal(rustix::process::Signal::TERM);
    let (code, _) = dm.wait(5 * SECOND);
    assert_eq!(code, Some(0));
    let _dm = daemon(&d);
    let mut allowed = 0;
    let mut interlocked = false;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed += u32::from(c.motion_allowed(now_ns()));
        interlocked |=
            c.poll().ok().flatten().is_some_and(|s| {
                s.state == state::FAULT && s.cause & cause::RESTART_INTERLOCK != 0
            });
    });
    assert!(interlocked && allowed == 0, "{:?}", c.latest());
    drop(_dm);

    // A state file that cannot be understood: FAULT, never OK, said in the log.
    let latch = d.dir().join("latch");
    std::fs::write(&latch, b"\x7fELF\x00\x01 not a latch").unwrap();
    d.write_config(&format!("state_file = \"{}\"", latch.display()), "");
    let dm = daemon(&d);
    let mut allowed = 0;
    let mut latched = false;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed += u32::from(c.motion_allowed(now_ns()));
        latched |= c.poll().ok().flatten().is_some_and(|s| {
            s.state == state::FAULT && s.cause & cause::LATCHED_BEFORE_RESTART != 0
        });
    });
    assert!(latched && allowed == 0, "{:?}", c.latest());
    dm.signal(rustix::process::Signal::TERM);
    let (_, err) = dm.wait(5 * SECOND);
    assert!(err.contains("the state file cannot be read"), "{err}");
}

#[test]
fn a_safety_service_without_safe_overflow_is_refused() {
    let _g = HangGuard::new("hostile::overflow", 60);
    let d = Domain::new("overflow", "", "");
    // Another process creates faultmon/safety without safe overflow and subscribes, never reading.
    let node = d.raw_node();
    let ps = node
        .service_builder(&ServiceName::new("faultmon/safety").unwrap())
        .publish_subscribe::<RawSafety>()
        .max_publishers(1)
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(false)
        .create()
        .unwrap();
    let _sub = ps.subscriber_builder().create().unwrap();
    let (code, err) = daemon(&d).wait(10 * SECOND);
    assert_eq!(code, Some(69), "{err}");
    assert!(err.contains("without safe overflow"), "{err}");
}

#[test]
fn resets_act_once_in_order_never_from_the_future_or_before_the_start() {
    let _g = HangGuard::new("hostile::resets", 60);
    let d = Domain::new("resets", "restart_interlock = true", "");
    let before_start = now_ns();
    std::thread::sleep(Duration::from_millis(20));
    let _dm = daemon(&d);
    let mut c = client(&d);
    let mut status = StatusClient::open(&d.config()).unwrap();
    wait_for(5 * SECOND, || c.poll().ok().flatten()).expect("daemon up");
    let r = Resetter::open(&d);
    std::thread::sleep(Duration::from_millis(100));
    let counts = |status: &mut StatusClient| {
        std::thread::sleep(Duration::from_millis(250));
        let st = wait_for(SECOND, || status.latest().ok().flatten()).unwrap();
        (
            st.counters[counter::RESETS],
            st.counters[counter::RESETS_IGNORED],
        )
    };
    // Stamped before the daemon started (within reset_max_age_ms): a replay from before.
    r.send(before_start, 1);
    assert_eq!(counts(&mut status), (0, 1));
    assert_eq!(c.poll().unwrap().unwrap().state, state::FAULT);
    // Stamped 40 ms in the daemon's future (inside max_future_ms): never.
    r.send(now_ns() + 40_000_000, 2);
    assert_eq!(counts(&mut status), (0, 2));
    assert_eq!(c.poll().unwrap().unwrap().state, state::FAULT);
    let r1 = now_ns();
    r.send(r1, 3);
    assert_eq!(counts(&mut status), (1, 2));
    let s = c.poll().unwrap().unwrap();
    assert!(
        s.state != state::FAULT && s.cause & cause::RESTART_INTERLOCK == 0,
        "{s:?}"
    );
    let r2 = now_ns();
    r.send(r2, 4);
    assert_eq!(counts(&mut status), (2, 2));
    // R1 again, and R2 again: older than or equal to the newest that acted.
    r.send(r1, 3);
    r.send(r2, 4);
    assert_eq!(counts(&mut status), (2, 4));
}

#[test]
fn every_sample_is_accepted_rejected_or_lost_under_overflow_and_garbage() {
    let _g = HangGuard::new("hostile::counters", 60);
    let d = Domain::new("counters", "input_buffer = 4", "");
    let _dm = daemon(&d);
    let mut c = client(&d);
    let mut status = StatusClient::open(&d.config()).unwrap();
    wait_for(5 * SECOND, || c.poll().ok().flatten()).expect("daemon up");
    let robot = Robot::open(&d);
    let mut last = 0u64;
    let sent = 3000u64;
    // The first sample alone, so that the daemon has seen where the seq starts (samples before
    // the first one it receives are nobody's to count).
    last = now_ns().max(last + 1);
    robot
        .enc
        .send_copy(RawEncoder {
            stamp_ns: last,
            seq: 1,
            wheel_count: 4,
            reserved: 0,
            position_rad: [0.0; 8],
        })
        .unwrap();
    robot.enc_note.notify().unwrap();
    std::thread::sleep(Duration::from_millis(100));
    // Bursts of 100 without pause (a 4-sample buffer overflows), every 5th sample garbage.
    for k in 2..=sent {
        last = now_ns().max(last + 1);
        let mut s = RawEncoder {
            stamp_ns: last,
            seq: k,
            wheel_count: 4,
            reserved: 0,
            position_rad: [0.0; 8],
        };
        match k % 15 {
            0 => s.position_rad[2] = f64::NAN,
            5 => s.reserved = 1,
            10 => s.wheel_count = 11,
            _ => {}
        }
        robot.enc.send_copy(s).unwrap();
        robot.enc_note.notify().unwrap();
        if k % 100 == 0 {
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    std::thread::sleep(Duration::from_millis(300));
    let st = wait_for(SECOND, || status.latest().ok().flatten()).unwrap();
    let (a, r, l) = (
        st.counters[counter::ENCODER_ACCEPTED],
        st.counters[counter::ENCODER_REJECTED],
        st.counters[counter::ENCODER_LOST],
    );
    eprintln!("accepted {a}, rejected {r}, lost {l} of {sent}");
    assert!(r > 0, "no garbage arrived");
    assert_eq!(a + r + l, sent, "accepted {a} + rejected {r} + lost {l}");
}

#[test]
fn deleting_the_domain_s_files_stops_the_daemon_and_says_so() {
    use std::os::unix::net::UnixDatagram;
    let _g = HangGuard::new("hostile::emptied", 60);
    let d = Domain::new("emptied", "", "");
    let sock_path = d.dir().join("notify.sock");
    let sock = UnixDatagram::bind(&sock_path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(50)))
        .unwrap();
    let dm = Proc::spawn(
        "daemon",
        std::process::Command::new(bin())
            .args(["run", "--config", d.config_path.to_str().unwrap()])
            .env("NOTIFY_SOCKET", &sock_path)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped()),
    );
    let mut c = client(&d);
    wait_for(5 * SECOND, || c.poll().ok().flatten()).expect("daemon up");
    // The contents of the root path go, not the directory itself.
    for e in std::fs::read_dir(&d.root).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            std::fs::remove_dir_all(&p).unwrap();
        } else {
            std::fs::remove_file(&p).unwrap();
        }
    }
    assert!(d.root.exists());
    let (code, err) = dm.wait(10 * SECOND);
    assert_eq!(code, Some(69), "{err}");
    assert!(err.contains("disappeared"), "{err}");
    assert!(err.contains("published the shutdown state"), "{err}");
    let mut msgs = String::new();
    let mut buf = [0u8; 4096];
    while let Ok(n) = sock.recv(&mut buf) {
        msgs.push_str(&String::from_utf8_lossy(&buf[..n]));
        msgs.push('\n');
    }
    assert!(msgs.contains("STOPPING=1"), "systemd not told: {msgs}");
    assert!(!c.motion_allowed(now_ns()));
}
