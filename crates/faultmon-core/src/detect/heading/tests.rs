//! The heading test's unit tests: the pairs, the bias and the attribution together.

use super::*;
use crate::detect::wheel::ChannelChunk;
use crate::kinematics::MAX_WHEELS;
use crate::se2::Se2;
use faultmon_contract::ambiguous;

fn obs(k: u64, enc: f64, loc: f64, travel: f64) -> Observation {
    Observation {
        t0_ns: k * 100_000_000,
        t1_ns: (k + 1) * 100_000_000,
        encoder: Se2::new(0.05, 0.0, enc),
        localization: Se2::new(0.05, 0.0, loc),
        residual: [0.0, 0.0, enc - loc],
        wheel_count: 2,
        wheel_travel_m: [travel, travel, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        wheel_implied_m: [travel; 8],
    }
}

fn body() -> BodyEvidence<'static> {
    BodyEvidence {
        translation_z: 0.0,
        single_wheel: false,
        in_heading: false,
        channels: [None; MAX_WHEELS],
        consistency: None,
    }
}

/// Drives intervals turning at 0.3 rad/s, with the gyro, encoders and localization reading
/// `(1+ge)`, `(1+ee)` and `(1+le)` of the truth; returns the attribution settled over the
/// 20 intervals from the first firing on (None: it never fired).
fn run(ee: f64, le: f64, ge: f64, gyro_bias: f64) -> Option<Attribution> {
    run_with(&settled_params(), ee, le, ge, gyro_bias)
}

/// The test's parameters with a bias known from the start (its std far below the band).
fn settled_params() -> HeadingParams {
    HeadingParams {
        initial_bias_std_rad_s: 0.0001,
        ..crate::testing::heading()
    }
}

fn run_with(p: &HeadingParams, ee: f64, le: f64, ge: f64, gyro_bias: f64) -> Option<Attribution> {
    let mut t = HeadingTest::new(p);
    let mut fired_at = None;
    let mut settled = None;
    for k in 0..600 {
        let truth = 0.03 * if (k / 50) % 2 == 0 { 1.0 } else { -1.0 };
        let o = obs(k, truth * (1.0 + ee), truth * (1.0 + le), 0.05);
        let e = t.update(&o, Some(truth * (1.0 + ge) + gyro_bias * 0.1));
        if e.fired {
            fired_at.get_or_insert(k);
            settled = Some(t.settle(&body()));
        }
        if fired_at.is_some_and(|f| k >= f + 20) {
            break;
        }
        t.adapt(&o, e.fired, !e.fired);
    }
    settled
}

#[test]
fn consistent_sources_never_fire_and_the_odd_one_out_is_named() {
    assert_eq!(run(0.0, 0.0, 0.0, 0.0), None);
    assert_eq!(run(0.3, 0.0, 0.0, 0.0), Some(Attribution::Encoders));
    assert_eq!(run(0.0, 0.3, 0.0, 0.0), Some(Attribution::Localization));
    assert_eq!(run(0.0, 0.0, 0.3, 0.0), Some(Attribution::Imu));
    assert_eq!(run(0.0, 0.0, 0.0, 0.03), Some(Attribution::Imu));
}

#[test]
fn a_bias_not_yet_known_makes_the_attribution_ambiguous_never_wrong() {
    // The true bias is off the configured one by up to 0.008 rad/s; the test is told it may
    // be off by 0.005 (one standard deviation), and the robot never stands still to learn it.
    // A fault of the encoders is weighed with the localization's word on the bias (the
    // localization–gyro residual), a fault of the localization with the encoders' word: here the
    // localization's fault is there from the first interval, so its own word on the bias is the
    // fault's. Either is named or left ambiguous, never blamed on another source.
    let fresh = crate::testing::heading();
    let (mut ambiguous_loc, mut named_enc) = (0, 0);
    for (ee, le) in [(0.3, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1)] {
        let right = if ee != 0.0 {
            Attribution::Encoders
        } else {
            Attribution::Localization
        };
        for b in [-0.008, -0.004, 0.004, 0.008] {
            match run_with(&fresh, ee, le, 0.0, b) {
                Some(Attribution::Ambiguous(_)) => ambiguous_loc += usize::from(ee == 0.0),
                Some(a) => {
                    assert_eq!(a, right, "ε = ({ee}, {le}), bias {b}");
                    named_enc += usize::from(ee != 0.0);
                }
                None => panic!("ε = ({ee}, {le}), bias {b}: not found"),
            }
        }
    }
    assert!(named_enc >= 6, "{named_enc}");
    assert!(ambiguous_loc >= 4, "{ambiguous_loc}");
    // Strong evidence is named whatever the bias in the band: a 30 % wheel error is the
    // encoders' at once.
    for b in [-0.008, 0.008] {
        assert_eq!(
            run_with(&fresh, 0.3, 0.0, 0.0, b),
            Some(Attribution::Encoders)
        );
    }
    // A gyro error far beyond the band is still the gyro's.
    assert_eq!(
        run_with(&fresh, 0.0, 0.0, 0.0, 0.05),
        Some(Attribution::Imu)
    );
}

#[test]
fn the_bias_uncertainty_shrinks_standing_still_and_the_settling_time_is_reported() {
    let p = crate::testing::heading();
    let mut t = HeadingTest::new(&p);
    assert!(!t.bias_settled());
    assert_eq!(t.bias_settled_after_s(), None);
    let mut settled_at = None;
    for k in 0..600 {
        let o = obs(k, 0.0, 0.0, 0.0);
        t.update(&o, Some(0.004 * 0.1));
        t.adapt(&o, false, true);
        if settled_at.is_none() && t.bias_settled() {
            settled_at = Some(k);
        }
    }
    // The band is 3σ_b·5 s against the pairs' 0.01 rad: σ_b ≤ 0.00067 rad/s. With a noise
    // density of 0.001 rad/s/√Hz the Kalman filter reaches it after about 2.3 s.
    let after = t.bias_settled_after_s().expect("settled standing still");
    assert!((1.5..4.0).contains(&after), "{after}");
    assert!(settled_at.is_some());
    assert!(
        (t.bias() - 0.004).abs() < 3.0 * t.bias_std(),
        "{} ± {}",
        t.bias(),
        t.bias_std()
    );
    // The variance never goes below what the memory floor allows (density²/(2τ)).
    let floor = p.noise_density / (2.0 * p.bias_tau_still_ns as f64 * 1e-9).sqrt();
    assert!(t.bias_std() >= 0.9 * floor, "{} vs {floor}", t.bias_std());
    // Driving without standing still, the estimate's uncertainty shrinks only slowly.
    let mut d = HeadingTest::new(&p);
    for k in 0..100 {
        let o = obs(k, 0.01, 0.01, 0.05);
        d.update(&o, Some(0.01));
        d.adapt(&o, false, true);
    }
    assert!(
        d.bias_std() > 0.9 * 0.005 * (-10.0f64 / 120.0).exp(),
        "{}",
        d.bias_std()
    );
    assert!(!d.bias_settled());
}

#[test]
fn the_bias_is_learnt_standing_still_bounded_and_frozen_by_a_fault() {
    let p = crate::testing::heading();
    let mut t = HeadingTest::new(&p);
    for k in 0..200 {
        let o = obs(k, 0.0, 0.0, 0.0);
        t.update(&o, Some(0.005 * 0.1));
        t.adapt(&o, false, true);
    }
    assert!((t.bias() - 0.005).abs() < 1e-4, "{}", t.bias());
    for k in 200..400 {
        let o = obs(k, 0.0, 0.0, 0.0);
        t.update(&o, Some(1.0 * 0.1));
        t.adapt(&o, false, true);
    }
    assert_eq!(t.bias(), p.bias_limit_rad_s);
    let o = obs(400, 0.0, 0.0, 0.0);
    t.update(&o, Some(0.0));
    t.adapt(&o, true, false);
    let frozen = t.bias();
    for k in 401..500 {
        let o = obs(k, 0.0, 0.0, 0.0);
        t.update(&o, Some(0.0));
        t.adapt(&o, false, true);
    }
    assert_eq!(t.bias(), frozen);
    t.reset();
    assert!(!t.frozen());
    assert_eq!(t.bias(), frozen, "a reset keeps the calibration");
}

#[test]
fn translation_only_goes_by_the_body_evidence() {
    let mut t = HeadingTest::new(&crate::testing::heading());
    assert_eq!(
        t.attribute(&body()),
        Attribution::Ambiguous(ambiguous::NO_GYRO)
    );
    t.update(&obs(0, 0.0, 0.0, 0.05), Some(0.0));
    assert_eq!(t.attribute(&body()), Attribution::Localization);
    let one = BodyEvidence {
        translation_z: 1.0,
        single_wheel: true,
        in_heading: false,
        channels: [None; MAX_WHEELS],
        consistency: None,
    };
    assert_eq!(t.attribute(&one), Attribution::Encoders);
    let jump = BodyEvidence {
        translation_z: 10.0,
        single_wheel: true,
        in_heading: false,
        channels: [None; MAX_WHEELS],
        consistency: None,
    };
    assert_eq!(t.attribute(&jump), Attribution::Localization);
    let early = BodyEvidence {
        in_heading: true,
        ..one
    };
    assert_eq!(
        t.attribute(&early),
        Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT),
        "heading evidence too weak to name a source yet is no translation fault"
    );
    assert_eq!(t.attribute(&jump), Attribution::Localization);
}

/// Nine 1 s chunks of a mecanum wheel's channel: its share of the heading changes sign with
/// the direction of travel (forward, sideways, back), the body turns a little; `r` gives the
/// encoders–gyro residual (rad) and the scale error the wheel's translation residual shows
/// (its travel 0.2 m per chunk, the translation's noise 0.0168 m). The localization–gyro residual
/// is 0: the localization agrees with the gyro (see [`gyro_chunks`]).
fn chunks(r: impl Fn(usize, f64, f64) -> (f64, f64)) -> Vec<ChannelChunk> {
    let h = [0.1, -0.12, 0.08, 0.11, -0.09, -0.1, 0.12, 0.1, -0.11];
    let g = [0.05, 0.0, -0.04, 0.1, 0.02, -0.06, 0.0, 0.03, 0.08];
    (0..9)
        .map(|k| {
            let (rh, s_t) = r(k, h[k], g[k]);
            let e = 0.2 * h[k].signum() / 0.0168;
            ChannelChunk {
                r: rh / 0.003,
                h: h[k] / 0.003,
                g: g[k],
                t: 1.0,
                rt: s_t * e,
                et: e,
                l: 0.0,
            }
        })
        .collect()
}

/// [`chunks`] of a gyro error: `r` gives the encoders–gyro residual it makes, and the
/// localization–gyro residual moves by as many radians (the encoders' yaw ratio is 1 here).
fn gyro_chunks(r: impl Fn(usize, f64, f64) -> (f64, f64)) -> Vec<ChannelChunk> {
    let mut c = chunks(r);
    for k in &mut c {
        k.l = k.r * 0.003;
    }
    c
}

/// A test with a settled bias and the heading channel's noise of the chunks above.
fn channel_test() -> HeadingTest {
    HeadingTest::new(&HeadingParams {
        wheel_heading_noise_rad: 0.003,
        ..settled_params()
    })
}

#[test]
fn the_wheel_channel_names_the_encoders_only_when_no_gyro_error_fits() {
    let t = channel_test();
    let names = |c: &[ChannelChunk]| t.channel_names_encoders(c.iter().copied(), 1);
    let from = |k0: usize, s: f64, s_t: f64| {
        chunks(move |k, h, _| if k >= k0 { (s * h, s_t) } else { (0.0, 0.0) })
    };
    // A wheel reading 0.8 of its travel from the fourth chunk on (s = −0.25 of its share and
    // of its travel), or seen in the heading only (the translation too noisy to say).
    assert!(names(&from(3, -0.25, -0.25)));
    assert!(names(&from(3, -0.25, 0.0)));
    // Seen in one chunk only: both models fit it, nothing is named.
    assert!(!names(&from(8, -0.25, 0.0)));
    // The gyro's scale off by 0.2, or its bias stepping by 0.03 rad/s in the window.
    assert!(!names(&gyro_chunks(|_, _, g| (-0.2 * g, 0.0))));
    assert!(!names(&gyro_chunks(|k, _, _| {
        (if k >= 5 { -0.03 } else { 0.0 }, 0.0)
    })));
    // The same heading residual with the localization agreeing with the gyro is no gyro error:
    // the encoders are named.
    assert!(names(&chunks(|_, h, g| (-0.2 * g - 0.25 * h, 0.0))));
    // The encoders' own yaw ratio off by 5 % (their slip while turning) hides neither a wheel's
    // error nor makes a gyro's scale error one.
    assert!(names(&chunks(|k, h, g| (
        0.05 * g + if k >= 3 { -0.25 * h } else { 0.0 },
        if k >= 3 { -0.25 } else { 0.0 }
    ))));
    let mut slipping = gyro_chunks(|_, _, g| (-0.2 * g, 0.0));
    for c in &mut slipping {
        c.r += 0.05 * c.g / 0.003;
    }
    assert!(!names(&slipping));
    // The localization's heading drifting alone (the encoders agree with the gyro) names no
    // wheel.
    let mut drift = chunks(|_, _, _| (0.0, 0.0));
    for (k, c) in drift.iter_mut().enumerate() {
        c.l = if k >= 3 { 0.02 } else { 0.0 };
    }
    assert!(!names(&drift));
    // No fault; a translation residual alone (the localization's drift) names no wheel.
    assert!(!names(&chunks(|_, _, _| (0.0, 0.0))));
    assert!(!names(&from(3, 0.0, 0.3)));
    // Driving straight ahead (the share follows time), the bias not yet known: a wheel's error
    // and a bias error look alike.
    let fresh = HeadingTest::new(&HeadingParams {
        wheel_heading_noise_rad: 0.003,
        ..crate::testing::heading()
    });
    let straight: Vec<ChannelChunk> = (0..9)
        .map(|k| ChannelChunk {
            r: if k >= 3 { -0.25 * 0.1 / 0.003 } else { 0.0 },
            h: 0.1 / 0.003,
            g: 0.0,
            t: 1.0,
            rt: 0.0,
            et: 0.0,
            l: 0.0,
        })
        .collect();
    assert!(!fresh.channel_names_encoders(straight.iter().copied(), 1));
    // NaN anywhere names nothing.
    let mut bad = from(3, -0.25, -0.25);
    bad[4].r = f64::NAN;
    assert!(!names(&bad));
}

/// A fixed stream of normal deviates (SplitMix64, Box–Muller): the same runs every time.
fn normals(seed: u64) -> impl FnMut() -> f64 {
    let mut z = seed;
    let mut uniform = move || {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut x = z;
        x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        x ^= x >> 31;
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    move || {
        let (u, v) = (uniform(), uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

#[test]
fn no_gyro_error_and_no_noise_ever_names_a_wheel_from_the_channel() {
    // 12,000 windows of a mecanum wheel driving at random (its share, the body's turn), each
    // chunk with the gyro's and the translation's noise, and a gyro error of its own: a
    // scale error up to 30 %, a bias step up to 0.05 rad/s from a random chunk, a bias error
    // within the band, or none; the localization's heading error is bounded (each chunk's
    // residual the difference of two errors of 0.02 rad), and the gyro error moves its residual
    // as it moves the encoders'; the encoders' own yaw ratio off by up to 5 %. The wheel is
    // always sound, so the encoders are never named
    // (without the look-elsewhere correction of the onset, 7 in 40,000 were).
    let t = channel_test();
    let band = t.bias_band_rad_s();
    let mut n = normals(7);
    for run in 0..12_000 {
        let kind = run % 4;
        let scale = 0.3 * n().clamp(-1.0, 1.0);
        let step = 0.05 * n().clamp(-1.0, 1.0);
        let from = (run / 4) % 9;
        let bias = band * n().clamp(-1.0, 1.0);
        let mut loc_error = 0.02 * n();
        // The encoders' yaw ratio off by up to 5 %: it moves `r` and not `l`.
        let slip = 0.05 * n().clamp(-1.0, 1.0);
        let chunks: Vec<ChannelChunk> = (0..9)
            .map(|k| {
                let h = 0.12 * n();
                let g = 0.5 * h + 0.05 * n();
                let gyro_error = match kind {
                    0 => scale * g,
                    1 if k >= from => step,
                    2 => bias,
                    _ => 0.0,
                };
                let e = 0.2 * h.signum() / 0.0168;
                let next_error = 0.02 * n();
                let l = next_error - loc_error - gyro_error;
                loc_error = next_error;
                ChannelChunk {
                    r: (slip * g - gyro_error) / 0.003 + n(),
                    h: h / 0.003,
                    g,
                    t: 1.0,
                    rt: n(),
                    et: e,
                    l,
                }
            })
            .collect();
        assert!(
            !t.channel_names_encoders(chunks.iter().copied(), 1),
            "run {run}: kind {kind}, scale {scale:+.3}, step {step:+.3} from {from}, bias {bias:+.4}, slip {slip:+.3}"
        );
    }
}

#[test]
fn nan_fires_never_passes() {
    let mut t = HeadingTest::new(&crate::testing::heading());
    let e = t.update(&obs(0, 0.0, 0.0, 0.05), Some(f64::NAN));
    assert!(e.fired);
}
