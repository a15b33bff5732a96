//! Invariants of the core, checked on generated streams (proptest):
//! totality (never panics, rejected input yields no verdict), soundness (consistent streams never
//! fault), completeness (a scaled wheel is found, and named).

use crate::util::drive;
use faultmon_config::Config;
use faultmon_core::align::{EncoderSample, PoseSample};
use faultmon_core::kinematics::MAX_WHEELS;
use faultmon_core::monitor::{Monitor, Verdict};
use proptest::prelude::*;

fn config(robot: &str, extra: &str) -> Config {
    Config::from_toml(&format!("{robot}{extra}"), "test").unwrap()
}

const OMNI: &str = "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n";
const MECANUM: &str = "[robot]\ngeometry = \"mecanum4\"\nwheel_radius_m = 0.125\nhalf_length_m = 0.25\nhalf_width_m = 0.21\n";
const DIFF: &str =
    "[robot]\ngeometry = \"differential\"\nwheel_radius_m = 0.08\nhalf_width_m = 0.2\n";
const ALL_ACTIVE: &str = "[detectors]\nactive = [\"paper\", \"window\", \"cusum\", \"wheel\"]\n";

#[derive(Clone, Debug)]
enum Input {
    Encoder {
        stamp: u64,
        seq: u64,
        angles: Vec<f64>,
    },
    Pose {
        stamp: u64,
        seq: u64,
        x: f64,
        y: f64,
        theta: f64,
        flags: bool,
    },
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        1 => proptest::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => prop_oneof![Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(1e308), Just(-1e308), Just(5e-324)],
    ]
}

fn any_stamp() -> impl Strategy<Value = u64> {
    prop_oneof![4 => 0u64..2_000_000_000, 1 => any::<u64>(), 1 => Just(u64::MAX), 1 => Just(0u64)]
}

fn any_input() -> impl Strategy<Value = Input> {
    prop_oneof![
        (
            any_stamp(),
            any::<u64>(),
            prop::collection::vec(any_f64(), 0..10)
        )
            .prop_map(|(stamp, seq, angles)| Input::Encoder { stamp, seq, angles }),
        (
            any_stamp(),
            any::<u64>(),
            any_f64(),
            any_f64(),
            any_f64(),
            any::<bool>()
        )
            .prop_map(|(stamp, seq, x, y, theta, flags)| Input::Pose {
                stamp,
                seq,
                x,
                y,
                theta,
                flags
            }),
    ]
}

fn check_verdict(v: &Verdict) {
    let o = &v.observation;
    assert!(o.t1_ns > o.t0_ns);
    assert!(o.residual.iter().all(|x| x.is_finite()));
    assert!(
        (0.0..=1.0).contains(&v.min_probability),
        "{}",
        v.min_probability
    );
    assert_eq!(v.fault, v.cause != 0);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Totality: any sequence of samples, however absurd, neither panics nor turns rejected input
    /// into a verdict; every rejection is counted.
    #[test]
    fn never_panics_and_rejected_input_yields_nothing(
        inputs in prop::collection::vec(any_input(), 0..200),
        robot in prop::sample::select(vec![OMNI, MECANUM, DIFF]),
    ) {
        let cfg = config(robot, ALL_ACTIVE);
        let mut m = Monitor::new(&cfg);
        let mut rejected = 0u64;
        for input in &inputs {
            let mut verdicts = 0;
            let r = match input {
                Input::Encoder { stamp, seq, angles } => m.push_encoder(
                    &EncoderSample { stamp_ns: *stamp, seq: *seq, position_rad: angles },
                    &mut |v| { check_verdict(v); verdicts += 1 },
                ),
                Input::Pose { stamp, seq, x, y, theta, flags } => m.push_pose(
                    &PoseSample { stamp_ns: *stamp, seq: *seq, x_m: *x, y_m: *y, theta_rad: *theta, discontinuity: *flags },
                    &mut |v| { check_verdict(v); verdicts += 1 },
                ),
            };
            if r.is_err() {
                rejected += 1;
                prop_assert_eq!(verdicts, 0);
            }
        }
        let c = m.counters();
        let sample_rejections = c.encoder_rejected() + c.pose_rejected();
        prop_assert_eq!(sample_rejections, rejected);
        prop_assert_eq!(c.encoder_accepted + c.pose_accepted + rejected, inputs.len() as u64);
    }
}

/// Random driving: segments of constant twist at indoor speeds.
fn segments() -> impl Strategy<Value = Vec<(u32, [f64; 3])>> {
    prop::collection::vec(
        (5u32..150, -0.75..0.75f64, -0.5..0.5f64, -1.5..1.5f64)
            .prop_map(|(n, vx, vy, w)| (n, [vx, vy, w])),
        1..40,
    )
}

/// Delivers a drive to the monitor as a robot would: poses `latency` encoder steps late, some
/// samples lost (never two encoder samples in a row), returns every verdict.
fn replay(
    m: &mut Monitor,
    d: &crate::util::Drive,
    latency: usize,
    lose: &[bool],
    n: usize,
) -> Vec<Verdict> {
    let mut out = Vec::new();
    let mut pi = 0;
    for (k, e) in d.encoders.iter().enumerate() {
        let (t, a) = (&e.stamp_ns, &e.angles_rad);
        let lost = lose[k % lose.len()] && k > 0 && !lose[(k - 1) % lose.len()];
        if !lost {
            m.push_encoder(
                &EncoderSample {
                    stamp_ns: *t,
                    seq: k as u64,
                    position_rad: &a[..n],
                },
                &mut |v| out.push(*v),
            )
            .unwrap();
        }
        // Deliver every pose whose stamp is `latency` samples old by now.
        let horizon = d.encoders[k.saturating_sub(latency)].stamp_ns;
        while pi < d.poses.len() && (d.poses[pi].stamp_ns <= horizon || k + 1 == d.encoders.len()) {
            let (pt, p) = (d.poses[pi].stamp_ns, d.poses[pi].pose);
            if !(lose[(pi * 7) % lose.len()] && pi % 3 == 1) {
                m.push_pose(
                    &PoseSample {
                        stamp_ns: pt,
                        seq: pi as u64,
                        x_m: p.x,
                        y_m: p.y,
                        theta_rad: p.theta,
                        discontinuity: false,
                    },
                    &mut |v| out.push(*v),
                )
                .unwrap();
            }
            pi += 1;
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Soundness: two streams describing the same motion never fault, on any detector, whatever
    /// the rates, latency and losses.
    #[test]
    fn consistent_streams_never_fault(
        segs in segments(),
        robot in prop::sample::select(vec![OMNI, MECANUM, DIFF]),
        enc_hz in prop::sample::select(vec![50u32, 100, 500]),
        pose_every_s in 0.05..0.45f64,
        latency_s in 0.0..0.2f64,
        lose in prop::collection::vec(prop::bool::weighted(0.1), 1..50),
    ) {
        let cfg = config(robot, ALL_ACTIVE);
        let pose_every = ((pose_every_s * enc_hz as f64) as u32).max(1);
        let d = drive(&cfg.kinematics, &segs, enc_hz, pose_every, None);
        let mut m = Monitor::new(&cfg);
        let n = cfg.kinematics.wheel_count();
        let verdicts = replay(&mut m, &d, (latency_s * enc_hz as f64) as usize, &lose, n);
        for v in &verdicts {
            prop_assert!(!v.fault && v.fired == 0, "fault on consistent data: {:?}", v);
        }
        // Not vacuous: it observed, or the counters say why not (a lost pose made an interval
        // too long, a repeated pose was merged and never held long enough, too few poses).
        let c = m.counters();
        prop_assert!(
            c.observations > 0
                || d.poses.len() < 3
                || c.intervals_rejected() > 0
                || c.pose_repeats_merged > 0,
            "no observation and no reason: {c:?}"
        );
    }

    /// Completeness: a constant scale error on one wheel is eventually detected, and the
    /// wheel-space detector names that wheel with ε̂ close to ε.
    #[test]
    fn scaled_wheel_is_detected_and_named(
        robot in prop::sample::select(vec![OMNI, MECANUM, DIFF]),
        wheel in 0usize..4,
        eps in prop_oneof![-0.5..-0.1f64, 0.1..0.5f64],
        segs in segments(),
    ) {
        let cfg = config(robot, "");
        let n = cfg.kinematics.wheel_count();
        let wheel = wheel % n;
        // Make sure the drive moves every wheel: back and forth along x, sideways and turning, then the random part.
        let mut all = vec![(200, [0.5, 0.0, 0.0]), (200, [-0.5, 0.0, 0.0]), (100, [0.0, 0.3, 0.8])];
        all.extend(segs);
        all.push((1500, [0.4, 0.0, 0.3]));
        let d = drive(&cfg.kinematics, &all, 100, 10, Some((wheel, eps)));
        let mut m = Monitor::new(&cfg);
        let verdicts = replay(&mut m, &d, 5, &[false], n);
        let first = verdicts.iter().find(|v| v.fault);
        prop_assert!(first.is_some(), "ε = {} on wheel {} never detected", eps, wheel);
        let named = verdicts.iter().find(|v| v.isolation.is_some_and(|i| i.confident));
        prop_assert!(named.is_some());
        let iso = named.and_then(|v| v.isolation);
        let iso = iso.as_ref();
        prop_assert_eq!(iso.map(|i| i.wheel), Some(wheel));
        let est = iso.map(|i| i.scale_error).unwrap_or(f64::NAN);
        prop_assert!((est - eps).abs() < 0.01, "ε̂ {} vs ε {}", est, eps);
        prop_assert_eq!(iso.map(|i| i.wheels_beyond_margin), Some(1u8 << wheel));
    }
}

#[test]
fn lost_samples_lose_no_displacement() {
    // The same drive with and without lost samples: the summed encoder motion over the whole
    // run agrees, because cumulative angles and consecutive poses telescope.
    let cfg = config(OMNI, "");
    let segs = [(300, [0.5, 0.1, 0.0]), (300, [0.2, -0.1, 0.5])];
    let d = drive(&cfg.kinematics, &segs, 100, 10, None);
    let sum = |verdicts: &[Verdict]| {
        verdicts
            .iter()
            .map(|v| v.observation.localization.x)
            .sum::<f64>()
    };
    let mut a = Monitor::new(&cfg);
    let all = replay(&mut a, &d, 3, &[false], 4);
    let mut b = Monitor::new(&cfg);
    let lossy = replay(&mut b, &d, 3, &[false, true, false, false, true], 4);
    assert!(
        b.counters().encoder_lost > 50 && b.counters().pose_lost > 0,
        "{:?}",
        b.counters()
    );
    assert!(lossy.len() < all.len());
    let (t0a, t0b) = (all[0].observation.t0_ns, lossy[0].observation.t0_ns);
    let (t1a, t1b) = (
        all.last().unwrap().observation.t1_ns,
        lossy.last().unwrap().observation.t1_ns,
    );
    assert_eq!((t0a, t1a), (t0b, t1b));
    // Path length along x in local frames differs only through the composition of frames; the
    // total encoder-minus-localization residual is zero in both.
    for v in all.iter().chain(&lossy) {
        assert!(
            v.observation.residual.iter().all(|r| r.abs() < 1e-9),
            "{:?}",
            v.observation.residual
        );
    }
    assert!((sum(&all) - sum(&lossy)).abs() < 0.05);
}

#[test]
fn repeated_poses_merge_until_held_and_frozen_localization_is_seen() {
    let cfg = config(OMNI, "");
    let d = drive(&cfg.kinematics, &[(400, [0.5, 0.0, 0.0])], 100, 10, None);
    let mut m = Monitor::new(&cfg);
    let mut verdicts: Vec<Verdict> = Vec::new();
    // Every second pose repeats its predecessor: merged, no spurious residual.
    let mut last = d.poses[0].pose;
    let mut pi = 0;
    for (k, e) in d.encoders.iter().enumerate() {
        let (t, a) = (&e.stamp_ns, &e.angles_rad);
        m.push_encoder(
            &EncoderSample {
                stamp_ns: *t,
                seq: k as u64,
                position_rad: &a[..4],
            },
            &mut |v| verdicts.push(*v),
        )
        .unwrap();
        while pi < d.poses.len() && d.poses[pi].stamp_ns <= *t {
            let (pt, mut p) = (d.poses[pi].stamp_ns, d.poses[pi].pose);
            if pi % 2 == 1 && pi < 20 {
                p = last; // repeat
            }
            // From pose 20 on the localization freezes entirely while the wheels keep turning.
            if pi >= 20 {
                p = d.poses[20].pose;
            }
            last = p;
            m.push_pose(
                &PoseSample {
                    stamp_ns: pt,
                    seq: pi as u64,
                    x_m: p.x,
                    y_m: p.y,
                    theta_rad: p.theta,
                    discontinuity: false,
                },
                &mut |v| verdicts.push(*v),
            )
            .unwrap();
            pi += 1;
        }
    }
    let c = m.counters();
    assert!(c.pose_repeats_merged >= 9, "{c:?}");
    let before: Vec<_> = verdicts
        .iter()
        .filter(|v| v.observation.t1_ns <= d.poses[20].stamp_ns)
        .collect();
    assert!(before
        .iter()
        .all(|v| !v.fault && v.observation.residual.iter().all(|r| r.abs() < 1e-9)));
    // The frozen pose is believed after repeat_hold (300 ms) and the robot "stuck" is a fault
    // within about a second and a half of the freeze.
    let freeze = d.poses[20].stamp_ns;
    let first = verdicts
        .iter()
        .find(|v| v.fault)
        .expect("frozen localization detected");
    let delay_s = (first.observation.t1_ns - freeze) as f64 * 1e-9;
    assert!(delay_s < 1.5, "delay {delay_s}");
}

#[test]
fn discontinuity_and_gaps_are_not_differenced_across() {
    let cfg = config(OMNI, "");
    let mut m = Monitor::new(&cfg);
    let mut faults = 0;
    let mut sink = |v: &Verdict| faults += v.fault as u32;
    let a = [0.0; MAX_WHEELS];
    for k in 0..100u64 {
        m.push_encoder(
            &EncoderSample {
                stamp_ns: k * 10_000_000,
                seq: k,
                position_rad: &a[..4],
            },
            &mut sink,
        )
        .unwrap();
    }
    let pose = |k: u64, x: f64, flag: bool| PoseSample {
        stamp_ns: k * 100_000_000,
        seq: k,
        x_m: x,
        y_m: 0.0,
        theta_rad: 0.0,
        discontinuity: flag,
    };
    m.push_pose(&pose(1, 0.0, false), &mut sink).unwrap();
    // Relocalized 5 m away, flagged: no observation across it.
    m.push_pose(&pose(2, 5.0, true), &mut sink).unwrap();
    m.push_pose(&pose(3, 5.0, false), &mut sink).unwrap();
    // A pose after a 0.6 s gap (> max_pose_interval_ms 500): rejected, counted.
    m.push_pose(&pose(9, 5.0, false), &mut sink).unwrap();
    let c = *m.counters();
    assert_eq!(
        (c.pose_discontinuities, c.interval_too_long, c.pose_lost),
        (1, 1, 5)
    );
    assert_eq!(faults, 0);
    // A repeat of pose 3 at 9 merged: 3→9 is one interval, too long.
    assert_eq!(c.observations, 0, "{c:?}");
}

/// The `[imu]` the IMU properties run with: the defaults, the heading test active.
/// Every detector that can use the gyro, the wheel test's heading channel on.
const WITH_IMU: &str = "[detectors]\nactive = [\"paper\", \"window\", \"cusum\", \"wheel\", \"wheel-seq\", \"heading\"]\n\
    [imu]\nwheel_heading_noise_rad = 0.003\n";

/// The gyro of a drive: the twist of each encoder step as a piecewise-constant yaw rate, sampled
/// at both ends of the step (1 ns after its start and at its end), so that the trapezoid the
/// core integrates with is exact.
fn gyro_of(segs: &[(u32, [f64; 3])], d: &crate::util::Drive) -> Vec<(u64, f64)> {
    let mut rates = Vec::new();
    for &(n, v) in segs {
        rates.extend(std::iter::repeat_n(v[2], n as usize));
    }
    let mut out = vec![(
        d.encoders[0].stamp_ns,
        rates.first().copied().unwrap_or(0.0),
    )];
    for (i, w) in d.encoders.windows(2).enumerate() {
        let r = rates.get(i).copied().unwrap_or(0.0);
        out.push((w[0].stamp_ns + 1, r));
        out.push((w[1].stamp_ns, r));
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Totality with the third source: any mix of encoder, pose and IMU samples, however absurd,
    /// never panics, every IMU sample is accepted or counted as rejected, and every verdict holds
    /// its invariants (an attribution only with a fault).
    #[test]
    fn imu_input_never_panics_and_every_sample_is_accounted(
        inputs in prop::collection::vec(
            prop_oneof![
                3 => any_input().prop_map(Ok),
                2 => (any_stamp(), any::<u64>(), prop::array::uniform3(any_f64()), prop::array::uniform3(any_f64()))
                    .prop_map(Err),
            ],
            0..200,
        ),
        robot in prop::sample::select(vec![OMNI, MECANUM, DIFF]),
    ) {
        let cfg = config(robot, WITH_IMU);
        let mut m = Monitor::new(&cfg);
        let mut imu_rejected = 0u64;
        let mut imu_total = 0u64;
        let mut check = |v: &Verdict| {
            check_verdict(v);
            assert!(v.attribution.is_none() || v.fault, "attribution without a fault: {v:?}");
            assert!(!(v.warning && v.fault));
        };
        for input in &inputs {
            match input {
                Ok(Input::Encoder { stamp, seq, angles }) => {
                    let _ = m.push_encoder(&EncoderSample { stamp_ns: *stamp, seq: *seq, position_rad: angles }, &mut check);
                }
                Ok(Input::Pose { stamp, seq, x, y, theta, flags }) => {
                    let _ = m.push_pose(&PoseSample { stamp_ns: *stamp, seq: *seq, x_m: *x, y_m: *y, theta_rad: *theta, discontinuity: *flags }, &mut check);
                }
                Err((stamp, seq, w, a)) => {
                    imu_total += 1;
                    let s = faultmon_core::align::ImuSample { stamp_ns: *stamp, seq: *seq, angular_velocity_rad_s: *w, linear_acceleration_m_s2: *a };
                    if m.push_imu(&s, &mut check).is_err() {
                        imu_rejected += 1;
                    }
                }
            }
        }
        let g = m.gyro_counters().copied().unwrap_or_default();
        prop_assert_eq!(g.rejected(), imu_rejected);
        prop_assert_eq!(g.accepted + g.rejected(), imu_total);
        prop_assert!(m.waiting_for_gyro() <= faultmon_core::monitor::GYRO_WAIT_CAPACITY);
    }

    /// Soundness with the third source: encoders, localization and a gyro describing the same
    /// motion never fault, on any detector, and the gyro is used (not merely waited for).
    #[test]
    fn three_consistent_sources_never_fault(
        segs in segments(),
        robot in prop::sample::select(vec![OMNI, MECANUM, DIFF]),
        pose_every_s in 0.05..0.45f64,
    ) {
        let cfg = config(robot, WITH_IMU);
        let enc_hz = 100;
        let pose_every = ((pose_every_s * enc_hz as f64) as u32).max(1);
        let d = drive(&cfg.kinematics, &segs, enc_hz, pose_every, None);
        let gyro = gyro_of(&segs, &d);
        let mut m = Monitor::new(&cfg);
        let n = cfg.kinematics.wheel_count();
        let mut verdicts = Vec::new();
        let (mut gi, mut pi) = (0, 0);
        for (k, e) in d.encoders.iter().enumerate() {
            while gi < gyro.len() && gyro[gi].0 <= e.stamp_ns {
                let s = faultmon_core::align::ImuSample {
                    stamp_ns: gyro[gi].0,
                    seq: gi as u64 + 1,
                    angular_velocity_rad_s: [0.0, 0.0, gyro[gi].1],
                    linear_acceleration_m_s2: [0.0, 0.0, 9.81],
                };
                m.push_imu(&s, &mut |v| verdicts.push(*v)).unwrap();
                gi += 1;
            }
            m.push_encoder(&EncoderSample { stamp_ns: e.stamp_ns, seq: k as u64, position_rad: &e.angles_rad[..n] }, &mut |v| verdicts.push(*v)).unwrap();
            while pi < d.poses.len() && d.poses[pi].stamp_ns <= e.stamp_ns {
                let p = d.poses[pi].pose;
                m.push_pose(&PoseSample { stamp_ns: d.poses[pi].stamp_ns, seq: pi as u64, x_m: p.x, y_m: p.y, theta_rad: p.theta, discontinuity: false }, &mut |v| verdicts.push(*v)).unwrap();
                pi += 1;
            }
        }
        for v in &verdicts {
            prop_assert!(!v.fault && v.fired == 0, "fault on consistent data: {:?}", v);
            // Warnings are advisory (the paper's P starts near its threshold by construction):
            // the heading pairs themselves must stay quiet.
            prop_assert!(v.heading.is_some_and(|h| h.score.iter().all(|s| *s < 0.1)), "{:?}", v.heading);
        }
        let with_gyro = verdicts.iter().filter(|v| v.heading.is_some_and(|h| h.with_gyro)).count();
        prop_assert_eq!(with_gyro, verdicts.len(), "every interval evaluated with the gyro");
        prop_assert!(m.heading().is_some_and(|h| h.bias().abs() < 1e-6));
    }
}

/// A gyro that lags by more than `imu.max_wait_ms` of the caller's arrival clock (or is
/// silent) delays the other detectors' verdicts by at most that, and each interval it missed is
/// counted.
#[test]
fn a_lagging_gyro_delays_verdicts_by_a_bounded_time() {
    let cfg = config(OMNI, WITH_IMU);
    let segs = [(300u32, [0.4, 0.0, 0.2])];
    let d = drive(&cfg.kinematics, &segs, 100, 10, None);
    let mut m = Monitor::new(&cfg);
    let mut verdicts: Vec<(u64, Verdict)> = Vec::new();
    for (k, e) in d.encoders.iter().enumerate() {
        let now = e.stamp_ns;
        m.advance_to(now, &mut |v| verdicts.push((now, *v)));
        m.push_encoder(
            &EncoderSample {
                stamp_ns: e.stamp_ns,
                seq: k as u64,
                position_rad: &e.angles_rad[..4],
            },
            &mut |v| verdicts.push((now, *v)),
        )
        .unwrap();
        if let Some(p) = d.poses.iter().find(|p| p.stamp_ns == e.stamp_ns) {
            let seq = (e.stamp_ns - d.poses[0].stamp_ns) / 100_000_000;
            m.push_pose(
                &PoseSample {
                    stamp_ns: p.stamp_ns,
                    seq,
                    x_m: p.pose.x,
                    y_m: p.pose.y,
                    theta_rad: p.pose.theta,
                    discontinuity: false,
                },
                &mut |v| verdicts.push((now, *v)),
            )
            .unwrap();
        }
    }
    assert!(
        verdicts.len() > 20,
        "the other detectors go on without the gyro"
    );
    let max_wait = cfg.imu.as_ref().unwrap().heading.max_wait_ns;
    for (at, v) in &verdicts {
        assert!(
            at - v.observation.t1_ns <= max_wait + 10_000_000,
            "a verdict {} ns late",
            at - v.observation.t1_ns
        );
        assert!(v.heading.is_some_and(|h| !h.with_gyro));
    }
    let g = m.gyro_counters().unwrap();
    assert_eq!(g.intervals_without_gyro as usize, verdicts.len());
}

/// A detector kind with its parameters at their floors (`true`) or at the shipped defaults.
fn floor_config(kind: &str, at_floor: &[bool]) -> String {
    let f = |i: usize, floor: &str, default: &str| {
        if at_floor.get(i).copied().unwrap_or(false) {
            floor.to_string()
        } else {
            default.to_string()
        }
    };
    let params = match kind {
        "paper" => format!(
            "[detectors.paper]\nsigma2 = [{0}, {0}, {0}]\np_thresh = [{1}, {1}, {1}]\n",
            f(0, "1e-12", "0.001"),
            f(1, "1e-15", "0.01")
        ),
        "cusum" => format!(
            "[detectors.cusum]\nthreshold = [{0}, {0}, {0}]\n",
            f(0, "1e-12", "0.173")
        ),
        _ => format!(
            "[detectors.wheel]\nseq_noise_m = {}\nseq_threshold = {}\n",
            f(0, "1e-6", "0.0266"),
            f(1, "1e-6", "14.9")
        ),
    };
    format!("[detectors]\nactive = [\"{kind}\"]\n{params}")
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Every floor the config accepts keeps its detector able to fire: with the spreads and
    /// thresholds of the detector at their floors (or the defaults), alone in `active`, a wheel
    /// at half its travel is detected. (A seq_noise_m of 1e-300 was accepted and squared to 0:
    /// the test skipped every chunk.)
    #[test]
    fn every_accepted_floor_keeps_its_detector_able_to_fire(
        kind in prop::sample::select(vec!["paper", "cusum", "wheel-seq"]),
        at_floor in prop::collection::vec(any::<bool>(), 2),
        wheel in 0usize..4,
    ) {
        let cfg = config(OMNI, &floor_config(kind, &at_floor));
        let n = cfg.kinematics.wheel_count();
        let all = vec![(200, [0.5, 0.0, 0.0]), (200, [-0.5, 0.0, 0.0]), (100, [0.0, 0.3, 0.8]), (12000, [0.4, 0.0, 0.3])];
        let d = drive(&cfg.kinematics, &all, 100, 10, Some((wheel, -0.5)));
        let mut m = Monitor::new(&cfg);
        let verdicts = replay(&mut m, &d, 5, &[false], n);
        prop_assert!(
            verdicts.iter().any(|v| v.fault),
            "{} with {:?} at the floor never fired on ε = −0.5 (wheel {})", kind, at_floor, wheel
        );
    }
}
