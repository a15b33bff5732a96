//! A publisher written from the contract alone — its own `#[repr(C)]` structs with the type
//! names, plain iceoryx2, no faultmon types — and one that never notifies: the daemon must
//! understand the first and poll the second. Garbage from it is rejected, counted on the status
//! service, and never reads as OK.

use crate::util::{now_ns, wait_for, Domain, HangGuard, Proc, RawEncoder, RawPose};
use faultmon_client::{SafetyClient, StatusClient};
use faultmon_contract::{cause, counter, state};
use std::time::{Duration, Instant};

#[test]
fn raw_layout_publisher_that_never_notifies_is_understood_and_garbage_is_rejected() {
    let _g = HangGuard::new("raw_publisher", 90);
    let d = Domain::new("raw", "", "");
    let _daemon = Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let mut safety = wait_for(Duration::from_secs(5), || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .unwrap();
    let mut status = StatusClient::open(&d.config()).unwrap();
    wait_for(Duration::from_secs(5), || safety.poll().ok().flatten()).expect("daemon up");

    let node = d.raw_node();
    let enc_svc = node
        .service_builder(&"robot/encoders".try_into().unwrap())
        .publish_subscribe::<RawEncoder>()
        .open()
        .unwrap();
    let pose_svc = node
        .service_builder(&"robot/pose".try_into().unwrap())
        .publish_subscribe::<RawPose>()
        .open()
        .unwrap();
    let enc = enc_svc.publisher_builder().create().unwrap();
    let pose = pose_svc.publisher_builder().create().unwrap();

    // CoBot omni4 (r 0.1 m, corners at ±0.2 m) driving straight ahead at 0.3 m/s: each wheel
    // turns ±0.3·cos(45°)/0.1 rad/s. Encoders at 100 Hz, poses at 10 Hz published 50 ms late.
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let signs = [-1.0, 1.0, -1.0, 1.0];
    let t0 = now_ns();
    let mut k = 0u64;
    let mut sent_poses = 0u64;
    let run_until = |secs: f64, k: &mut u64, sent_poses: &mut u64, garbage: bool| {
        let end = Instant::now() + Duration::from_secs_f64(secs);
        while Instant::now() < end {
            *k += 1;
            let stamp = t0 + *k * 10_000_000;
            while now_ns() < stamp {
                std::thread::sleep(Duration::from_micros(200));
            }
            let t = (*k as f64) * 0.01;
            let mut p = [0.0; 8];
            for i in 0..4 {
                p[i] = signs[i] * rate * t;
            }
            let sample = if garbage {
                // Alternate the ways a publisher can be wrong.
                match *k % 3 {
                    0 => RawEncoder {
                        stamp_ns: stamp,
                        seq: *k,
                        wheel_count: 9,
                        reserved: 0,
                        position_rad: p,
                    },
                    1 => RawEncoder {
                        stamp_ns: stamp,
                        seq: *k,
                        wheel_count: 4,
                        reserved: 0,
                        position_rad: [f64::NAN; 8],
                    },
                    _ => RawEncoder {
                        stamp_ns: stamp,
                        seq: *k,
                        wheel_count: 3,
                        reserved: 7,
                        position_rad: p,
                    },
                }
            } else {
                RawEncoder {
                    stamp_ns: stamp,
                    seq: *k,
                    wheel_count: 4,
                    reserved: 0,
                    position_rad: p,
                }
            };
            enc.send_copy(sample).unwrap();
            // The pose for the stamp 50 ms ago, every 10th step.
            if *k >= 5 && (*k - 5) % 10 == 0 {
                let pk = *k - 5;
                *sent_poses += 1;
                let x = if garbage {
                    f64::INFINITY
                } else {
                    0.3 * pk as f64 * 0.01
                };
                pose.send_copy(RawPose {
                    stamp_ns: t0 + pk * 10_000_000,
                    seq: *sent_poses,
                    x_m: x,
                    y_m: 0.0,
                    theta_rad: 0.0,
                    flags: 0,
                    reserved: 0,
                })
                .unwrap();
            }
        }
    };
    run_until(3.0, &mut k, &mut sent_poses, false);
    let s = safety.poll().unwrap().unwrap();
    assert_eq!(
        (s.state, s.cause),
        (state::OK, 0),
        "raw, never-notifying publisher understood: {s:?}"
    );
    let st = wait_for(Duration::from_secs(1), || status.latest().ok().flatten()).unwrap();
    assert!(
        st.counters[counter::ENCODER_ACCEPTED] > 250 && st.counters[counter::POSE_ACCEPTED] > 25,
        "{:?}",
        st.counters
    );
    assert!(st.counters[counter::OBSERVATIONS] > 20);
    assert_eq!(
        st.counters[counter::ENCODER_REJECTED] + st.counters[counter::POSE_REJECTED],
        0
    );
    assert!(
        st.encoder_rate_hz > 50.0 && st.encoder_rate_hz < 150.0,
        "{}",
        st.encoder_rate_hz
    );

    // Garbage only: never OK once the deadline passes; every rejection counted.
    let garbage_start = Instant::now();
    let mut ok_after_deadline = 0;
    run_until(1.5, &mut k, &mut sent_poses, true);
    for _ in 0..3 {
        if let Ok(Some(s)) = safety.poll() {
            if s.state == state::OK && garbage_start.elapsed() > Duration::from_millis(650) {
                ok_after_deadline += 1;
            }
        }
    }
    let s = safety.poll().unwrap().unwrap();
    assert_eq!(s.state, state::STALE, "{s:?}");
    assert!(
        s.cause & cause::INVALID_INPUT != 0
            && s.cause & cause::ENCODERS_STALE != 0
            && s.cause & cause::POSE_STALE != 0,
        "{s:?}"
    );
    assert_eq!(ok_after_deadline, 0);
    std::thread::sleep(Duration::from_millis(200));
    let st = status.latest().unwrap().unwrap();
    assert!(
        st.counters[counter::ENCODER_REJECTED] >= 140,
        "{:?}",
        st.counters
    );
    assert!(
        st.counters[counter::POSE_REJECTED] >= 14,
        "{:?}",
        st.counters
    );
    // The garbage stops: the monitor works again.
    run_until(2.0, &mut k, &mut sent_poses, false);
    let s = safety.poll().unwrap().unwrap();
    assert_eq!(s.state, state::OK, "recovered after the garbage: {s:?}");
}
