//! The hot path allocates nothing: after warm-up, feeding the daemon's engine thousands of
//! encoder and pose samples (accepted and rejected, with observations and verdicts), and
//! building what the loop publishes (SafetyState, status, telemetry with its latency figures),
//! makes no heap allocation on this thread — nor does the flight recorder beside it, which
//! keeps every sample, state, status and verdict in its rings (the IMU's too: the engine runs with
//! `[imu]` and the heading test active) and hands a closed window to its
//! writer thread. Counted by the test binary's global allocator (`tests.rs`), per thread: the
//! writer's own allocations are its thread's, off the loop.

use crate::ALLOCATIONS;
use faultmon::daemon::latency::LoopTiming;
use faultmon::daemon::recorder::Recorder;
use faultmon_config::Config;
use faultmon_contract::{EncoderSample, ImuSample, PoseSample, ResetRequest};
use faultmon_engine::Engine;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn the_per_sample_path_makes_no_allocation() {
    let dir = std::env::temp_dir().join(format!("faultmon-hot-rec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = Config::from_toml(
        &format!("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[detectors]\nactive = [\"paper\", \"window\", \"cusum\", \"wheel\", \"heading\"]\n[imu]\n[recorder]\nenabled = true\ndirectory = \"{}\"\npre_s = 2.0\npost_s = 1.0\n", dir.display()),
        "t",
    )
    .unwrap();
    let mut rec = Recorder::start(&cfg, dir.clone(), 0).unwrap();
    // The counter counts (a test that could not fail would prove nothing).
    let c0 = allocations();
    let probe = std::hint::black_box(vec![1u8; 10]);
    assert!(allocations() > c0 && probe.len() == 10);
    let mut e = Engine::new(cfg, 0);
    let ms = 1_000_000u64;
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let feed = |e: &mut Engine, rec: &mut Recorder, timing: &mut LoopTiming, k: u64| {
        let now = 1_000 * ms + k * 10 * ms;
        let t = k as f64 * 0.01;
        let mut a = [0.0; 8];
        for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
            a[i] = s * rate * t;
        }
        let s = EncoderSample {
            stamp_ns: now,
            seq: k,
            wheel_count: 4,
            _reserved: 0,
            position_rad: a,
        };
        // The IMU at the encoders' rate, a little late every third sample (the observation waits).
        let m = ImuSample {
            stamp_ns: now,
            seq: k,
            angular_velocity_rad_s: [0.0; 3],
            linear_acceleration_m_s2: [0.0, 0.0, 9.81],
            flags: u32::from(k % 97 == 0),
            _reserved: 0,
        };
        if k % 3 != 0 {
            e.on_imu(&m, now);
            e.take_events(|ev| rec.event(ev));
        }
        e.on_encoder(&s, now);
        e.take_events(|ev| rec.event(ev));
        if k % 3 == 0 {
            e.on_imu(&m, now);
            e.take_events(|ev| rec.event(ev));
        }
        // Every 50th sample is garbage: rejected and counted, never allocated for.
        if k % 50 == 0 {
            e.on_encoder(
                &EncoderSample {
                    stamp_ns: now,
                    seq: k,
                    wheel_count: 9,
                    _reserved: 0,
                    position_rad: a,
                },
                now,
            );
        }
        if k % 10 == 0 {
            let p = PoseSample {
                stamp_ns: now,
                seq: k / 10,
                x_m: 0.3 * t,
                y_m: 0.0,
                theta_rad: 0.0,
                flags: 0,
                _reserved: 0,
            };
            e.on_pose(&p, now);
            e.take_events(|ev| rec.event(ev));
        }
        // A reset that acted opens a recording; its window closes a second later and goes to
        // the writer from here.
        if k == 5_000 {
            let r = ResetRequest {
                stamp_ns: now,
                seq: 1,
            };
            assert!(e.on_reset(&r, 7, now, now));
            e.take_events(|ev| rec.event(ev));
        }
        // What the loop does with them: the latency figures, the SafetyState, and every 10th
        // pass the status and telemetry publications.
        timing.wake();
        timing.input(now);
        e.snapshot(now);
        std::hint::black_box(e.safety_state(now));
        e.take_events(|ev| rec.event(ev));
        rec.poll(now, || e.counters());
        timing.published(now, now + 20_000);
        if k % 10 == 0 {
            let st = e.status(now, 100 * ms);
            rec.status(&st);
            std::hint::black_box(rec.publication(&st));
            let fig = timing.take_interval(100 * ms);
            std::hint::black_box(e.telemetry(&st, &fig));
            std::hint::black_box(e.heading_status(&st, 100 * ms));
        }
    };
    let mut timing = LoopTiming::default();
    // Warm-up: the first transitions (STALE → OK) are logged, which may allocate.
    for k in 1..=500 {
        feed(&mut e, &mut rec, &mut timing, k);
    }
    let before = allocations();
    for k in 501..=20_500 {
        feed(&mut e, &mut rec, &mut timing, k);
    }
    let made = allocations() - before;
    assert!(e.monitor().counters().observations > 1500);
    let g = e.monitor().gyro_counters().expect("the IMU is configured");
    assert!(g.accepted > 15_000, "{g:?}");
    assert_eq!(made, 0, "{made} allocations on the per-sample path");
    // The window really went to the writer, which wrote it.
    let written = crate::util::wait_for(std::time::Duration::from_secs(10), || {
        let st = rec.publication(&e.status(0, 1));
        (st.files_written == 1).then_some(st)
    })
    .expect("the reset's recording is written");
    assert_eq!((written.recordings_lost, written.write_failures), (0, 0));
    rec.finish(0, &e.counters(), std::time::Duration::from_secs(2));
    let _ = std::fs::remove_dir_all(&dir);
}
