//! The hot path allocates nothing: after warm-up, feeding the daemon's engine thousands of
//! encoder and pose samples (accepted and rejected, with observations and verdicts), and
//! building what the loop publishes (SafetyState, status, telemetry with its latency figures),
//! makes no heap allocation on this thread. Counted by the test binary's global allocator (`tests.rs`).

use crate::ALLOCATIONS;
use faultmon::config::Config;
use faultmon::contract::{EncoderSample, PoseSample};
use faultmon::daemon::engine::Engine;
use faultmon::daemon::latency::LoopTiming;

fn allocations() -> u64 {
    ALLOCATIONS.with(|c| c.get())
}

#[test]
fn the_per_sample_path_makes_no_allocation() {
    let cfg = Config::from_toml(
        "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[detectors]\nactive = [\"paper\", \"window\", \"cusum\", \"wheel\"]\n",
        "t",
    )
    .unwrap();
    // The counter counts (a test that could not fail would prove nothing).
    let c0 = allocations();
    let probe = std::hint::black_box(vec![1u8; 10]);
    assert!(allocations() > c0 && probe.len() == 10);
    let mut e = Engine::new(cfg, 0);
    let ms = 1_000_000u64;
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let feed = |e: &mut Engine, timing: &mut LoopTiming, k: u64| {
        let now = 1_000 * ms + k * 10 * ms;
        let t = k as f64 * 0.01;
        let mut a = [0.0; 8];
        for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
            a[i] = s * rate * t;
        }
        e.on_encoder(
            &EncoderSample {
                stamp_ns: now,
                seq: k,
                wheel_count: 4,
                _reserved: 0,
                position_rad: a,
            },
            now,
        );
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
            e.on_pose(
                &PoseSample {
                    stamp_ns: now,
                    seq: k / 10,
                    x_m: 0.3 * t,
                    y_m: 0.0,
                    theta_rad: 0.0,
                    flags: 0,
                    _reserved: 0,
                },
                now,
            );
        }
        // What the loop does with them: the latency figures, the SafetyState, and every 10th
        // pass the status and telemetry publications.
        timing.wake();
        timing.input(now);
        e.snapshot(now);
        std::hint::black_box(e.safety_state(now));
        timing.published(now, now + 20_000);
        if k % 10 == 0 {
            let st = e.status(now, 100 * ms);
            let fig = timing.take_interval(100 * ms);
            std::hint::black_box(e.telemetry(&st, &fig));
        }
    };
    let mut timing = LoopTiming::default();
    // Warm-up: the first transitions (STALE → OK) are logged, which may allocate.
    for k in 1..=500 {
        feed(&mut e, &mut timing, k);
    }
    let before = allocations();
    for k in 501..=20_500 {
        feed(&mut e, &mut timing, k);
    }
    let made = allocations() - before;
    assert!(e.monitor().counters().observations > 1500);
    assert_eq!(made, 0, "{made} allocations on the per-sample path");
}
