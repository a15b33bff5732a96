//! Cost of the core per observation: alignment plus every detector, on a generated drive
//! (100 Hz encoders, 10 Hz poses, CoBot omni4, all four detectors running).
//!
//! `cargo bench --bench core` prints criterion's figures and a summary line with the ns per
//! input sample and per pose interval (one observation through every detector).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use faultmon_config::Config;
use faultmon_core::align::{EncoderSample, PoseSample};
use faultmon_core::kinematics::MAX_WHEELS;
use faultmon_core::monitor::Monitor;
use faultmon_core::testing::{drive_with, Drive};
use std::hint::black_box;
use std::time::Instant;

/// A continuously curving drive (x, y and θ all moving), every wheel reporting 1 % more than
/// it turned so that the statistics move: the core's own test generator.
fn stream(cfg: &Config, seconds: u32) -> Drive {
    let twist = |i: u32| {
        let phase = f64::from(i) * 0.002;
        [
            0.5 * phase.cos(),
            0.2 * phase.sin(),
            0.4 * (phase * 0.7).sin(),
        ]
    };
    drive_with(
        &cfg.kinematics,
        seconds * 100,
        100,
        10,
        twist,
        [1.01; MAX_WHEELS],
    )
}

fn run(cfg: &Config, s: &Drive) -> u64 {
    let mut m = Monitor::new(cfg);
    let mut faults = 0u64;
    let mut sink = |v: &faultmon_core::monitor::Verdict| faults += v.fault as u64;
    let mut pi = 0;
    for (k, e) in s.encoders.iter().enumerate() {
        let _ = m.push_encoder(
            &EncoderSample {
                stamp_ns: e.stamp_ns,
                seq: k as u64,
                position_rad: &e.angles_rad[..4],
            },
            &mut sink,
        );
        // Poses arrive 50 ms after their stamp.
        while pi < s.poses.len() && s.poses[pi].stamp_ns + 50_000_000 <= e.stamp_ns {
            let (pt, p) = (s.poses[pi].stamp_ns, s.poses[pi].pose);
            let _ = m.push_pose(
                &PoseSample {
                    stamp_ns: pt,
                    seq: pi as u64,
                    x_m: p.x,
                    y_m: p.y,
                    theta_rad: p.theta,
                    discontinuity: false,
                },
                &mut sink,
            );
            pi += 1;
        }
    }
    black_box(faults) + m.counters().observations
}

fn bench(c: &mut Criterion) {
    let cfg = Config::from_toml(
        "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[detectors]\nactive = [\"paper\", \"window\", \"cusum\", \"wheel\"]\n",
        "bench",
    )
    .expect("bench config");
    let s = stream(&cfg, 600);
    let inputs = (s.encoders.len() + s.poses.len()) as u64;
    let mut g = c.benchmark_group("core");
    g.throughput(Throughput::Elements(inputs));
    g.bench_function("10 min drive, 100 Hz enc + 10 Hz pose", |b| {
        b.iter(|| run(&cfg, black_box(&s)))
    });
    g.finish();

    // A plain summary line, median of 15 runs, for the notes and the README.
    let mut times: Vec<f64> = (0..15)
        .map(|_| {
            let t = Instant::now();
            let obs = run(&cfg, &s);
            black_box(obs);
            t.elapsed().as_nanos() as f64
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let med = times[times.len() / 2];
    let obs = s.poses.len() as f64 - 1.0;
    println!(
        "SUMMARY core: {:.0} ns per input sample, {:.0} ns per pose interval (10 encoder samples + 1 pose + all 4 detectors), {} inputs",
        med / inputs as f64,
        med / obs,
        inputs
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
