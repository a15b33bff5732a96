//! Cost of the core per observation: alignment plus every detector, on a generated drive
//! (100 Hz encoders, 10 Hz poses, CoBot omni4, all four detectors running).
//!
//! `cargo bench --bench core` prints criterion's figures and a summary line with the ns per
//! input sample and per pose interval (one observation through every detector).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use faultmon::align::{EncoderSample, PoseSample};
use faultmon::config::Config;
use faultmon::kinematics::MAX_WHEELS;
use faultmon::monitor::Monitor;
use faultmon::se2::Se2;
use std::hint::black_box;
use std::time::Instant;

struct Stream {
    enc: Vec<(u64, [f64; MAX_WHEELS])>,
    poses: Vec<(u64, Se2)>,
}

fn stream(cfg: &Config, seconds: u64) -> Stream {
    let k = &cfg.kinematics;
    let (mut pose, mut angles) = (Se2::IDENTITY, [0.0; MAX_WHEELS]);
    let mut s = Stream {
        enc: vec![],
        poses: vec![],
    };
    let dt = 0.01;
    for i in 0..seconds * 100 {
        let t = i * 10_000_000;
        let phase = i as f64 * 0.002;
        let m = [
            0.5 * phase.cos() * dt,
            0.2 * phase.sin() * dt,
            0.4 * (phase * 0.7).sin() * dt,
        ];
        let mut w = [0.0; MAX_WHEELS];
        k.wheels_from_body(m, &mut w);
        for (a, d) in angles.iter_mut().zip(w) {
            *a += d * 1.01; // a little mismatch so the statistics move
        }
        pose = pose.compose(&Se2::exp(m[0], m[1], m[2]));
        s.enc.push((t, angles));
        if i % 10 == 0 {
            s.poses.push((t, pose));
        }
    }
    s
}

fn run(cfg: &Config, s: &Stream) -> u64 {
    let mut m = Monitor::new(cfg);
    let mut faults = 0u64;
    let mut sink = |v: &faultmon::monitor::Verdict| faults += v.fault as u64;
    let mut pi = 0;
    for (k, (t, a)) in s.enc.iter().enumerate() {
        let _ = m.push_encoder(
            &EncoderSample {
                stamp_ns: *t,
                seq: k as u64,
                position_rad: &a[..4],
            },
            &mut sink,
        );
        // Poses arrive 50 ms after their stamp.
        while pi < s.poses.len() && s.poses[pi].0 + 50_000_000 <= *t {
            let (pt, p) = s.poses[pi];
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
    let inputs = (s.enc.len() + s.poses.len()) as u64;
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
