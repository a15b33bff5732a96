//! The daemon's decoding and state logic under arbitrary wire input (proptest): never panics,
//! never OK on an input it rejected beyond its deadline, every sample counted as accepted or
//! rejected, and a burst of garbage that stops leaves the monitor working; and whatever arrives,
//! never OK at a time when no observation completed within the evidence deadline, nor while the
//! intervals observed within it cover less than the evidence floor.

use faultmon_config::Config;
use faultmon_contract::{counter, state, EncoderSample, PoseSample};
use faultmon_engine::events::Event;
use faultmon_engine::Engine;
use proptest::prelude::*;

const MS: u64 = 1_000_000;

fn cfg() -> Config {
    Config::from_toml("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n", "t").unwrap()
}

#[derive(Clone, Debug)]
enum Wire {
    Enc(EncoderSample),
    Pose(PoseSample),
}

fn f() -> impl Strategy<Value = f64> {
    prop_oneof![4 => -5.0..5.0f64, 1 => proptest::num::f64::ANY, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY), 1 => Just(1e300), 1 => Just(4.9e-324)]
}

/// Garbage relative to the current time: stamps around now, far past and future, seq anywhere.
fn wire() -> impl Strategy<Value = (i64, Wire)> {
    let stamp = prop_oneof![3 => -200i64..100, 1 => Just(i64::MIN / 2), 1 => Just(i64::MAX / 2)];
    let seq = prop_oneof![3 => 0u64..10, 1 => any::<u64>()];
    prop_oneof![
        (
            stamp.clone(),
            seq.clone(),
            prop_oneof![3 => Just(4u32), 1 => any::<u32>(), 1 => Just(0u32), 1 => Just(9u32)],
            prop_oneof![4 => Just(0u32), 1 => any::<u32>()],
            prop::array::uniform8(f())
        )
            .prop_map(|(d, seq, wheel_count, r, a)| (
                d,
                Wire::Enc(EncoderSample {
                    stamp_ns: 0,
                    seq,
                    wheel_count,
                    _reserved: r,
                    position_rad: a
                })
            )),
        (
            stamp,
            seq,
            f(),
            f(),
            f(),
            prop_oneof![3 => Just(0u32), 1 => Just(1u32), 1 => any::<u32>()],
            prop_oneof![4 => Just(0u32), 1 => any::<u32>()]
        )
            .prop_map(|(d, seq, x, y, t, flags, r)| (
                d,
                Wire::Pose(PoseSample {
                    stamp_ns: 0,
                    seq,
                    x_m: x,
                    y_m: y,
                    theta_rad: t,
                    flags,
                    _reserved: r
                })
            )),
    ]
}

/// Clean driving straight ahead at 0.3 m/s, 100 Hz encoders, 10 Hz poses, one step.
fn clean(e: &mut Engine, k: &mut u64, now: u64, t0: u64) {
    *k += 1;
    let t = (now - t0) as f64 * 1e-9;
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let mut a = [0.0; 8];
    for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
        a[i] = s * rate * t;
    }
    e.on_encoder(
        &EncoderSample {
            stamp_ns: now,
            seq: *k,
            wheel_count: 4,
            _reserved: 0,
            position_rad: a,
        },
        now,
    );
    if *k % 10 == 0 {
        e.on_pose(
            &PoseSample {
                stamp_ns: now,
                seq: *k / 10,
                x_m: 0.3 * t,
                y_m: 0.0,
                theta_rad: 0.0,
                flags: 0,
                _reserved: 0,
            },
            now,
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn garbage_is_counted_never_ok_when_only_rejected_and_the_monitor_recovers(
        burst in prop::collection::vec(wire(), 1..400),
    ) {
        let c = cfg();
        let deadline = c.daemon.encoder_deadline_ns.max(c.daemon.pose_deadline_ns);
        let mut e = Engine::new(c, 0);
        let t0 = 10_000 * MS;
        let mut now = t0;
        let mut k = 0;
        for _ in 0..200 {
            now += 10 * MS;
            clean(&mut e, &mut k, now, t0);
        }
        prop_assert_eq!(e.snapshot(now).state, state::OK);
        let (mut enc_fed, mut pose_fed) = (200u64, 20u64);
        // The burst: 1 ms apart, nothing clean.
        let mut last_enc_ok = now;
        let mut last_pose_ok = now;
        for (delta, w) in &burst {
            now += MS;
            let stamp = (now as i64).saturating_add(delta.saturating_mul(MS as i64)).max(0) as u64;
            let before = e.status(now, MS).counters;
            match w {
                Wire::Enc(s) => { enc_fed += 1; e.on_encoder(&EncoderSample { stamp_ns: stamp, ..*s }, now); }
                Wire::Pose(p) => { pose_fed += 1; e.on_pose(&PoseSample { stamp_ns: stamp, ..*p }, now); }
            }
            let after = e.status(now, MS).counters;
            if after[counter::ENCODER_ACCEPTED] > before[counter::ENCODER_ACCEPTED] { last_enc_ok = now; }
            if after[counter::POSE_ACCEPTED] > before[counter::POSE_ACCEPTED] { last_pose_ok = now; }
            let snap = e.snapshot(now);
            if now - last_enc_ok.min(last_pose_ok) > deadline {
                prop_assert_ne!(snap.state, state::OK, "OK although an input sent only rejected samples past its deadline");
            }
        }
        let st = e.status(now, MS);
        prop_assert_eq!(st.counters[counter::ENCODER_ACCEPTED] + st.counters[counter::ENCODER_REJECTED], enc_fed);
        prop_assert_eq!(st.counters[counter::POSE_ACCEPTED] + st.counters[counter::POSE_REJECTED], pose_fed);
        // The garbage stops. Clean data flows again; what the garbage did (a jump the monitor read as
        // a lost localization is a fault, rightly) is released by a reset, and then it is OK.
        for _ in 0..100 {
            now += 10 * MS;
            clean(&mut e, &mut k, now, t0);
        }
        e.on_reset(&faultmon_contract::ResetRequest { stamp_ns: now, seq: 1 }, 0, now, now);
        for _ in 0..200 {
            now += 10 * MS;
            clean(&mut e, &mut k, now, t0);
        }
        prop_assert_eq!(e.snapshot(now).state, state::OK, "{:?}", e.status(now, MS).counters);
    }
}

/// A hostile or unlucky input pattern, applied for a number of 10 ms steps.
#[derive(Clone, Copy, Debug)]
enum Pattern {
    /// Clean driving.
    Clean,
    /// Clean values, but the encoder seq frozen.
    FrozenEncoderSeq,
    /// Clean values, the encoder seq alternating backwards and forwards.
    AlternatingEncoderSeq,
    /// Clean values, the pose seq frozen.
    FrozenPoseSeq,
    /// Every pose flagged as a discontinuity.
    Discontinuities,
    /// Encoder stamps lagging the poses by a second.
    LaggingEncoders,
    /// Every pose flagged as a discontinuity except one clean pose 20 ms after a flagged one
    /// every 0.9 s: observations keep the deadline met and carry almost nothing.
    SparseClean,
    /// Nothing at all.
    Silence,
    /// One garbage sample per step.
    Garbage,
}

fn pattern() -> impl Strategy<Value = (Pattern, u32)> {
    (
        prop_oneof![
            3 => Just(Pattern::Clean),
            1 => Just(Pattern::FrozenEncoderSeq),
            1 => Just(Pattern::AlternatingEncoderSeq),
            1 => Just(Pattern::FrozenPoseSeq),
            1 => Just(Pattern::Discontinuities),
            1 => Just(Pattern::SparseClean),
            1 => Just(Pattern::LaggingEncoders),
            1 => Just(Pattern::Silence),
            1 => Just(Pattern::Garbage),
        ],
        1u32..300,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn never_ok_without_an_observation_within_the_deadline(
        patterns in prop::collection::vec(pattern(), 1..12),
        garbage in prop::collection::vec(wire(), 300),
    ) {
        let c = cfg();
        let deadline = c.daemon.observation_deadline_ns;
        let floor = (deadline as f64 * c.daemon.evidence_floor) as u64;
        let mut e = Engine::new(c, 0);
        let mut covered: std::collections::VecDeque<(u64, u64)> = Default::default();
        let t0 = 10_000 * MS;
        let mut now = t0;
        let (mut enc_seq, mut pose_seq) = (0u64, 0u64);
        let mut last_obs: Option<u64> = None;
        let mut obs = 0;
        let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
        let mut g = garbage.iter().cycle();
        for &(p, steps) in &patterns {
            for step in 0..steps {
                now += 10 * MS;
                let t = (now - t0) as f64 * 1e-9;
                let mut a = [0.0; 8];
                for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
                    a[i] = s * rate * t;
                }
                enc_seq += 1;
                let seq = match p {
                    Pattern::FrozenEncoderSeq => 42,
                    Pattern::AlternatingEncoderSeq => 100 - u64::from(step % 2),
                    _ => enc_seq,
                };
                let enc_stamp = if matches!(p, Pattern::LaggingEncoders) { now - 1000 * MS } else { now };
                match p {
                    Pattern::Silence => {}
                    Pattern::Garbage => {
                        let (d, w) = g.next().unwrap();
                        let stamp = (now as i64).saturating_add(d.saturating_mul(MS as i64)).max(0) as u64;
                        match w {
                            Wire::Enc(s) => e.on_encoder(&EncoderSample { stamp_ns: stamp, ..*s }, now),
                            Wire::Pose(p) => e.on_pose(&PoseSample { stamp_ns: stamp, ..*p }, now),
                        }
                    }
                    _ => {
                        e.on_encoder(&EncoderSample { stamp_ns: enc_stamp, seq, wheel_count: 4, _reserved: 0, position_rad: a }, now);
                        if enc_seq % 10 == 0 {
                            pose_seq += 1;
                            e.on_pose(&PoseSample {
                                stamp_ns: now,
                                seq: if matches!(p, Pattern::FrozenPoseSeq) { 7 } else { pose_seq },
                                x_m: 0.3 * t,
                                y_m: 0.0,
                                theta_rad: 0.0,
                                flags: u32::from(matches!(p, Pattern::Discontinuities | Pattern::SparseClean)),
                                _reserved: 0,
                            }, now);
                        }
                        if matches!(p, Pattern::SparseClean) && enc_seq % 90 == 2 {
                            pose_seq += 1;
                            e.on_pose(&PoseSample {
                                stamp_ns: now,
                                seq: pose_seq,
                                x_m: 0.3 * t,
                                y_m: 0.0,
                                theta_rad: 0.0,
                                flags: 0,
                                _reserved: 0,
                            }, now);
                        }
                    }
                }
                let n = e.monitor().counters().observations;
                if n > obs {
                    obs = n;
                    last_obs = Some(now);
                }
                // Every verdict, to account for the interval time each observation covered.
                e.take_events(|ev| {
                    if let Event::Verdict(v) = &ev.event {
                        covered.push_back((now, v.observation.t1_ns - v.observation.t0_ns));
                    }
                });
                while covered.front().is_some_and(|(t, _)| now - t > deadline) {
                    covered.pop_front();
                }
                let snap = e.snapshot(now);
                if snap.state == state::OK {
                    prop_assert!(
                        last_obs.is_some_and(|t| now - t <= deadline),
                        "OK at {} ms with the last observation at {:?} ({:?})",
                        (now - t0) / MS, last_obs.map(|t| (t - t0) / MS), p
                    );
                    let sum: u64 = covered.iter().map(|(_, c)| (*c).min(deadline)).sum();
                    prop_assert!(
                        sum >= floor,
                        "OK at {} ms with {} ms of intervals observed within the deadline, below the floor {} ms ({:?})",
                        (now - t0) / MS, sum / MS, floor / MS, p
                    );
                }
            }
        }
    }
}

#[test]
fn every_sample_is_accepted_rejected_or_lost_exactly_once() {
    let mut e = Engine::new(cfg(), 0);
    let t0 = 10_000 * MS;
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let mut sent = 0u64;
    for k in 1..=1000u64 {
        let now = t0 + k * 10 * MS;
        let t = k as f64 * 0.01;
        let mut a = [0.0; 8];
        for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
            a[i] = s * rate * t;
        }
        sent += 1;
        // Every 7th never arrives (a buffer overwrote it); every 5th is garbage of some kind.
        if k % 7 == 0 {
            continue;
        }
        let mut s = EncoderSample {
            stamp_ns: now,
            seq: k,
            wheel_count: 4,
            _reserved: 0,
            position_rad: a,
        };
        match k % 5 {
            0 if k % 3 == 0 => s.position_rad[0] = f64::NAN,
            0 if k % 3 == 1 => s._reserved = 1,
            0 => s.wheel_count = 9,
            _ => {}
        }
        e.on_encoder(&s, now);
    }
    let c = e.status(t0 + 20_000 * MS, MS).counters;
    assert_eq!(
        c[counter::ENCODER_ACCEPTED] + c[counter::ENCODER_REJECTED] + c[counter::ENCODER_LOST],
        sent,
        "accepted {} rejected {} lost {}",
        c[counter::ENCODER_ACCEPTED],
        c[counter::ENCODER_REJECTED],
        c[counter::ENCODER_LOST]
    );
    assert_eq!(c[counter::ENCODER_LOST], 1000 / 7);
}

/// SIGHUP's classification: live keys apply, restart-only keys (every `[realtime]` key among
/// them) are refused naming the key, and the old config stays in force.
#[test]
fn reload_applies_live_keys_and_refuses_restart_only_ones() {
    use faultmon_engine::ReloadError;
    let base = "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n";
    let with = |extra: &str| Config::from_toml(&format!("{base}{extra}"), "t").unwrap();
    let mut e = Engine::new(cfg(), 0);
    assert_eq!(
        e.reload(with("[detectors.cusum]\nthreshold = [0.2, 0.2, 0.1]\n")),
        Ok(())
    );
    assert_eq!(e.config().detectors.cusum_threshold, [0.2, 0.2, 0.1]);
    for (extra, key) in [
        ("[realtime]\nlock_memory = true\n", "realtime.lock_memory"),
        ("[realtime]\npriority = 10\n", "realtime.priority"),
        ("[daemon]\nheartbeat_ms = 30.0\n", "daemon.heartbeat_ms"),
        (
            "[daemon]\nrestart_interlock = true\n",
            "daemon.restart_interlock",
        ),
        (
            "[daemon]\nstate_file = \"/var/lib/x/latch\"\n",
            "daemon.state_file",
        ),
        ("[alignment]\npose_queue = 32\n", "alignment.pose_queue"),
        (
            "[detectors.wheel]\nwindow_chunks = 12\n",
            "detectors.wheel.window_chunks",
        ),
    ] {
        assert_eq!(
            e.reload(with(&format!(
                "[detectors.cusum]\nthreshold = [0.2, 0.2, 0.1]\n{extra}"
            ))),
            Err(ReloadError::NeedsRestart { key }),
            "{extra}"
        );
    }
    assert_eq!(e.config().detectors.cusum_threshold, [0.2, 0.2, 0.1]);
}

/// A SafetyState names the newest stamp among the inputs its evaluation processed — not the
/// last one drained (the daemon drains encoders before poses, and a pose is older than the
/// encoder sample beside it) — keeps it on a heartbeat, and never names a stamp refused as
/// being in the future; so every sample of a stream stamped at or before `input_stamp_ns` is
/// covered by that state.
#[test]
fn input_stamp_is_the_newest_input_of_the_batch() {
    let mut e = Engine::new(cfg(), 0);
    let now = 10_000 * MS;
    let enc = |seq: u64, stamp: u64| EncoderSample {
        stamp_ns: stamp,
        seq,
        wheel_count: 4,
        _reserved: 0,
        position_rad: [0.0; 8],
    };
    let pose = |seq: u64, stamp: u64| PoseSample {
        stamp_ns: stamp,
        seq,
        x_m: 0.0,
        y_m: 0.0,
        theta_rad: 0.0,
        flags: 0,
        _reserved: 0,
    };
    // One wake-up: an encoder sample, then a pose 40 ms older.
    e.on_encoder(&enc(1, now - 10 * MS), now);
    e.on_pose(&pose(1, now - 50 * MS), now);
    assert_eq!(e.safety_state(now).input_stamp_ns, now - 10 * MS);
    // A heartbeat names what the previous publication covered.
    assert_eq!(e.safety_state(now + 50 * MS).input_stamp_ns, now - 10 * MS);
    // A batch of older stamps only (a lagging pose stream) names its own newest.
    e.on_pose(&pose(2, now - 20 * MS), now + 60 * MS);
    assert_eq!(e.safety_state(now + 60 * MS).input_stamp_ns, now - 20 * MS);
    // A forged stamp far in the future is refused and named by no state.
    e.on_encoder(&enc(2, u64::MAX), now + 70 * MS);
    e.on_encoder(&enc(3, now + 65 * MS), now + 70 * MS);
    assert_eq!(e.safety_state(now + 70 * MS).input_stamp_ns, now + 65 * MS);
}

/// The wheel a latched FAULT names is the wheel test's once it fires: the body-space detectors
/// fire first, when the wheel test's window has too little evidence and its best guess may be
/// another wheel; the status (and the latch) must not keep that guess.
#[test]
fn the_named_wheel_follows_the_wheel_test_once_it_fires() {
    use faultmon_contract::cause;
    let mut e = Engine::new(cfg(), 0);
    let d = turning_drive_with_a_short_wheel();
    feed_drive(&mut e, &d, |_, _| {}, |_, _, _| {});
    let now = d.encoders.last().unwrap().stamp_ns;
    let st = e.status(now, 100 * MS);
    assert_eq!(st.state, faultmon_contract::state::FAULT, "{st:?}");
    assert!(
        st.cause & cause::FAULT_WHEEL != 0,
        "the wheel test fired: {st:?}"
    );
    assert_eq!(st.isolated_wheel, 1, "{st:?}");
    assert_eq!(e.latch_record().map(|r| r.isolated_wheel), Some(1));
}

/// A reset stamped after it can have arrived never acts, however far the daemon's clock has
/// moved on by the time it reads the request (a blocked loop, 366 ms behind); its repeat,
/// arriving after the stamp, acts; a prompt loop loses nothing.
#[test]
fn a_reset_is_judged_against_its_arrival_not_its_processing() {
    use faultmon_contract::ResetRequest;
    let mut e = Engine::new(cfg(), 0);
    let last_read = 10_000 * MS;
    // Sent at last_read + 1 ms, stamped 300 ms ahead; read 366 ms later.
    let ahead = ResetRequest {
        stamp_ns: last_read + 301 * MS,
        seq: 1,
    };
    assert!(!e.on_reset(&ahead, 0, last_read + 366 * MS, last_read));
    // The client's repeat of the same request, arriving after its stamp, at a prompt read.
    let read = last_read + 366 * MS;
    assert!(e.on_reset(&ahead, 0, read + 10 * MS, read));
    // A prompt read (10 ms after the last) accepts a request stamped when it was sent.
    let now = read + 1000 * MS;
    let fresh = ResetRequest {
        stamp_ns: now - 5 * MS,
        seq: 2,
    };
    assert!(e.on_reset(&fresh, 0, now, now - 10 * MS));
}

/// A turning drive that exercises every wheel, front_right (1) reporting 30 % short.
fn turning_drive_with_a_short_wheel() -> faultmon_core::testing::Drive {
    faultmon_core::testing::drive(
        &cfg().kinematics,
        &[
            (500, [0.3, 0.0, 0.0]),
            (500, [0.0, 0.3, 0.4]),
            (1500, [0.3, -0.1, -0.3]),
        ],
        100,
        10,
        Some((1, -0.3)),
    )
}

/// Feeds drive `d` to `e` at the samples' stamps: encoder sample `k` as `edit` leaves it, then the
/// poses it covers, then `after(e, k, now)`.
pub(crate) fn feed_drive(
    e: &mut Engine,
    d: &faultmon_core::testing::Drive,
    edit: impl Fn(usize, &mut EncoderSample),
    mut after: impl FnMut(&mut Engine, usize, u64),
) {
    let mut pi = 0;
    for (k, s) in d.encoders.iter().enumerate() {
        let now = s.stamp_ns;
        let mut enc = EncoderSample {
            stamp_ns: now,
            seq: k as u64 + 1,
            wheel_count: 4,
            _reserved: 0,
            position_rad: s.angles_rad,
        };
        edit(k, &mut enc);
        e.on_encoder(&enc, now);
        while pi < d.poses.len() && d.poses[pi].stamp_ns <= now {
            let p = d.poses[pi].pose;
            e.on_pose(
                &PoseSample {
                    stamp_ns: d.poses[pi].stamp_ns,
                    seq: pi as u64 + 1,
                    x_m: p.x,
                    y_m: p.y,
                    theta_rad: p.theta,
                    flags: 0,
                    _reserved: 0,
                },
                now,
            );
            pi += 1;
        }
        after(e, k, now);
    }
}

/// Drives `e` through the faulted turning drive with garbage, a reset and a publication every
/// 10 ms among it, handing the events to `out` after each step.
fn drive_with_events(
    e: &mut Engine,
    out: &mut Vec<faultmon_engine::events::Numbered>,
) -> (Vec<faultmon_contract::SafetyState>, usize, usize) {
    let d = turning_drive_with_a_short_wheel();
    let mut states = Vec::new();
    let reset_stamp = d.encoders[1_200].stamp_ns;
    feed_drive(
        e,
        &d,
        // Refused: it is in the stream all the same.
        |k, enc| {
            if k % 37 == 0 {
                enc.wheel_count = 9;
            }
        },
        |e, k, now| {
            if k == 1_200 || k == 1_201 {
                // The first acts, its duplicate does not.
                let r = faultmon_contract::ResetRequest {
                    stamp_ns: reset_stamp,
                    seq: 1,
                };
                e.on_reset(&r, 42, now, now);
            }
            if k % 10 == 0 {
                states.push(e.safety_state(now));
            }
            e.take_events(|ev| out.push(*ev));
        },
    );
    let poses = d
        .poses
        .iter()
        .filter(|p| p.stamp_ns <= d.encoders.last().map_or(0, |s| s.stamp_ns))
        .count();
    (states, d.encoders.len(), poses)
}

/// The engine's one stream out holds every input it was given (refused ones too), every verdict
/// the core made and every state it handed out, numbered without a gap; and the stream's inputs,
/// fed back in its order at its times into a fresh engine, give the same verdicts and states:
/// what the flight recorder keeps and its reader replays needs nothing else.
#[test]
fn the_event_stream_is_complete_in_order_and_replays_itself() {
    let mut e = Engine::new(cfg(), 0);
    let mut events = Vec::new();
    let (states, encoders, poses) = drive_with_events(&mut e, &mut events);
    assert_eq!(e.events_missed(), 0);
    for (k, ev) in events.iter().enumerate() {
        assert_eq!(ev.order, k as u64 + 1, "numbered without a gap");
    }
    let count = |f: fn(&Event) -> bool| events.iter().filter(|ev| f(&ev.event)).count() as u64;
    assert_eq!(count(|ev| matches!(ev, Event::Encoder(_))), encoders as u64);
    assert_eq!(count(|ev| matches!(ev, Event::Pose(_))), poses as u64);
    let c = *e.monitor().counters();
    assert_eq!(
        count(|ev| matches!(ev, Event::Verdict(_))),
        c.observations,
        "every verdict since the reset… and before it"
    );
    assert!(
        count(|ev| matches!(ev, Event::Verdict(v) if v.fault)) > 0,
        "the wheel fault is found"
    );
    let resets: Vec<bool> = events
        .iter()
        .filter_map(|ev| match ev.event {
            Event::Reset {
                accepted, origin, ..
            } => {
                assert_eq!(origin, 42);
                Some(accepted)
            }
            _ => None,
        })
        .collect();
    assert_eq!(resets, [true, false]);
    let handed: Vec<_> = events
        .iter()
        .filter_map(|ev| match ev.event {
            Event::State { state, .. } => Some(state),
            _ => None,
        })
        .collect();
    assert_eq!(
        handed, states,
        "every state handed out is in the stream, in order"
    );

    // The replay: inputs in the stream's order at its times, a publication where one was.
    let mut r = Engine::new(cfg(), 0);
    let mut replayed = Vec::new();
    for ev in &events {
        match &ev.event {
            Event::Encoder(s) => r.on_encoder(s, ev.at_ns),
            Event::Pose(p) => r.on_pose(p, ev.at_ns),
            Event::Imu(s) => r.on_imu(s, ev.at_ns),
            Event::Reset {
                request, origin, ..
            } => {
                r.on_reset(request, *origin, ev.at_ns, ev.at_ns);
            }
            Event::State { .. } => {
                r.safety_state(ev.at_ns);
            }
            Event::Verdict(_) | Event::Attribution { .. } => {}
        }
        r.take_events(|x| replayed.push(*x));
    }
    assert_eq!(replayed.len(), events.len());
    for (a, b) in events.iter().zip(&replayed) {
        // NaN-bearing verdicts compare by their bits' debug form.
        assert_eq!(
            format!("{a:?}"),
            format!("{b:?}"),
            "the replay's stream is the original's"
        );
    }
}
