//! The third source across processes: the real daemon with `[imu]`, the simulated robot's
//! encoders, poses and IMU each published by its own `faultmon-lab sim` process (the same robot: one
//! seed and epoch), and a consumer here. A localization jump must stop the robot attributed to
//! the localization; a silent IMU must make it STALE with its own bit, and never OK until the IMU
//! is back. Standing still, the gyro's bias must settle, and the bias service must say so.

use crate::daemon_e2e::{client, daemon, sim, wait_state};
use crate::util::{wait_for, Domain, HangGuard, Proc};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::{GyroBiasClient, HeadingClient, SafetyClient};
use faultmon_contract::{cause, state, HeadingStatus};
use rustix::process::Signal;
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

/// The `[imu]` of `config/examples/cobot-imu.toml` (the simulated robot's gyro, tuned), with the
/// heading test active.
pub const IMU_CONFIG: &str =
    "[detectors]\nactive = [\"cusum\", \"wheel\", \"wheel-seq\", \"heading\"]\n\
    [detectors.attribution]\npersist = 5\n\
    [imu]\nservice = \"robot/imu\"\ngyro_bias_rad_s = 0.0002\ngyro_noise_density = 0.0005\n\
    [imu.heading]\nthreshold = [0.004, 0.07, 0.07]\nsum_std = [0.0028, 0.0098, 0.0101]\n";

fn heading(d: &Domain, pred: impl Fn(&HeadingStatus) -> bool) -> Option<HeadingStatus> {
    let mut h = wait_for(5 * SECOND, || HeadingClient::open(&d.config()).ok())?;
    wait_for(5 * SECOND, || h.latest().ok().flatten().filter(|s| pred(s)))
}

/// The daemon and three publishers of one simulated robot; `pose_fault` goes to the pose process.
fn robot(d: &Domain, pose_fault: &[&str]) -> (Proc, Proc, Proc, Proc, SafetyClient) {
    robot_standing(d, pose_fault, "0")
}

/// [`robot`], standing still for `still_s` seconds before it drives.
fn robot_standing(
    d: &Domain,
    pose_fault: &[&str],
    still_s: &str,
) -> (Proc, Proc, Proc, Proc, SafetyClient) {
    let daemon = daemon(d);
    let epoch = monotonic_ns().to_string();
    let common = ["--seed", "5", "--epoch-ns", &epoch, "--still-s", still_s];
    let mut enc_args = vec!["--streams", "encoders"];
    enc_args.extend_from_slice(&common);
    let mut pose_args = vec!["--streams", "pose"];
    pose_args.extend_from_slice(&common);
    pose_args.extend_from_slice(pose_fault);
    let mut imu_args = vec!["--streams", "imu"];
    imu_args.extend_from_slice(&common);
    let enc = sim(d, &enc_args);
    let pose = sim(d, &pose_args);
    let imu = sim(d, &imu_args);
    (daemon, enc, pose, imu, client(d))
}

#[test]
fn a_localization_jump_stops_the_robot_attributed_to_the_localization() {
    let _g = HangGuard::new("imu_jump", 90);
    let d = Domain::new("imu-jump", "", IMU_CONFIG);
    let (_daemon, _enc, _pose, _imu, mut c) = robot(&d, &["--fault", "jump:0.3@8"]);
    wait_state(&mut c, 8 * SECOND, |s| s.state == state::OK)
        .expect("three consistent sources reach OK");
    let configured = heading(&d, |h| h.configured == 1 && h.imu_accepted > 0)
        .expect("the heading service reports the IMU");
    assert_eq!(configured.attribution, 0, "no fault, no attribution");
    let fault = wait_state(&mut c, 20 * SECOND, |s| s.state == state::FAULT)
        .expect("a 0.3 m jump of the localization is detected");
    assert!(
        fault.cause & cause::SOURCE_LOCALIZATION != 0
            && fault.cause & (cause::SOURCE_ENCODERS | cause::SOURCE_IMU) == 0,
        "attributed to the localization: {}",
        cause::names(fault.cause, "|")
    );
    assert!(!c.motion_allowed(monotonic_ns()));
    let h = heading(&d, |h| h.attribution != 0).expect("the heading service has it too");
    assert_eq!(h.attribution, cause::SOURCE_LOCALIZATION, "{h:?}");
}

#[test]
fn standing_still_the_gyro_bias_settles_and_the_bias_service_says_so() {
    let _g = HangGuard::new("imu_bias", 90);
    let d = Domain::new("imu-bias", "", IMU_CONFIG);
    let (_daemon, _enc, _pose, _imu, _c) = robot_standing(&d, &[], "12");
    let mut b = wait_for(5 * SECOND, || GyroBiasClient::open(&d.config()).ok())
        .expect("the gyro-bias service exists beside the heading service");
    let first = wait_for(5 * SECOND, || {
        b.latest().ok().flatten().filter(|s| s.configured == 1)
    })
    .expect("the bias is published with the IMU configured");
    // At the start the bias is only known to the configured spread (0.005 rad/s).
    assert!(first.bias_std_rad_s > 0.001, "{first:?}");
    let settled = wait_for(20 * SECOND, || {
        b.latest().ok().flatten().filter(|s| s.settled == 1)
    })
    .expect("standing still, the bias settles");
    // 3σ over the 5 s window within the encoders–gyro pair's 0.0028 rad: σ ≤ 1.9·10⁻⁴ rad/s,
    // reached with the simulated gyro's 5·10⁻⁴ rad/s/√Hz after about 7 s of standing still.
    assert!(
        settled.bias_std_rad_s <= 0.0028 / 15.0 + 1e-12,
        "{settled:?}"
    );
    assert!(
        (1.0..12.0).contains(&settled.settled_after_s),
        "{settled:?}"
    );
    // The simulated gyro's bias is 0.0003 rad/s at the start (it random-walks slowly).
    assert!(
        (settled.bias_rad_s - 0.0003).abs() < 3.0 * settled.bias_std_rad_s + 2e-4,
        "{settled:?}"
    );
    let h = heading(&d, |h| h.status_seq >= settled.status_seq)
        .expect("the heading service runs beside it");
    assert!(
        (h.gyro_bias_rad_s - settled.bias_rad_s).abs() < 1e-3,
        "{h:?}"
    );
}

#[test]
fn a_silent_imu_is_stale_with_its_own_bit_and_never_ok() {
    let _g = HangGuard::new("imu_silent", 90);
    let d = Domain::new("imu-silent", "", IMU_CONFIG);
    let (_daemon, _enc, _pose, imu, mut c) = robot(&d, &[]);
    wait_state(&mut c, 8 * SECOND, |s| s.state == state::OK).expect("OK with the three sources");
    std::thread::sleep(SECOND);
    imu.signal(Signal::KILL);
    let stale = wait_state(&mut c, 3 * SECOND, |s| s.state == state::STALE)
        .expect("STALE after the IMU is killed");
    assert!(
        stale.cause & cause::IMU_STALE != 0
            && stale.cause & (cause::ENCODERS_STALE | cause::POSE_STALE) == 0,
        "the IMU's own bit, not the others': {}",
        cause::names(stale.cause, "|")
    );
    // Encoders and poses flow on, but without the configured IMU motion is never allowed.
    let t = Instant::now();
    while t.elapsed() < 2 * SECOND {
        if let Ok(Some(s)) = c.wait(Duration::from_millis(10)) {
            assert_ne!(s.state, state::OK, "OK without the IMU: {s:?}");
        }
        assert!(!c.motion_allowed(monotonic_ns()));
    }
}

#[test]
fn without_imu_in_the_config_the_daemon_runs_as_before() {
    let _g = HangGuard::new("imu_unconfigured", 60);
    let d = Domain::new("imu-none", "", "");
    let daemon = daemon(&d);
    let _sim = sim(&d, &["--seed", "5"]);
    let mut c = client(&d);
    let ok = wait_state(&mut c, 8 * SECOND, |s| s.state == state::OK).expect("OK without [imu]");
    assert_eq!(ok.cause & cause::IMU_STALE, 0);
    let h = heading(&d, |_| true).expect("the heading service exists");
    assert_eq!(h.configured, 0, "{h:?}");
    drop(daemon);
}

/// The daemon's engine with `[imu]`: an IMU whose samples are valid but stamped on another clock
/// (10 s behind) never covers an interval, so it is no evidence: STALE with `imu-stale` and
/// `invalid-input` once the observation deadline passes, and OK again when its stamps are right.
#[test]
fn an_imu_on_another_clock_is_stale_not_silently_unused() {
    use faultmon_contract::{EncoderSample, ImuSample, PoseSample};
    use faultmon_engine::Engine;
    let cfg = faultmon_config::Config::from_toml(
        &format!("[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n{IMU_CONFIG}"),
        "t",
    )
    .unwrap();
    let ms = 1_000_000u64;
    let mut e = Engine::new(cfg, 0);
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let step = |e: &mut Engine, k: u64, imu_offset: u64| {
        let now = 20_000 * ms + k * 10 * ms;
        let t = k as f64 * 0.01;
        let mut a = [0.0; 8];
        for (i, s) in [-1.0, 1.0, -1.0, 1.0].iter().enumerate() {
            a[i] = s * rate * t;
        }
        e.on_imu(
            &ImuSample {
                stamp_ns: now - imu_offset,
                seq: k,
                angular_velocity_rad_s: [0.0; 3],
                linear_acceleration_m_s2: [0.0, 0.0, 9.81],
                flags: 0,
                _reserved: 0,
            },
            now,
        );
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
        e.snapshot(now)
    };
    let mut last = None;
    for k in 1..=300 {
        last = Some(step(&mut e, k, 0));
    }
    assert_eq!(last.unwrap().state, state::OK, "{last:?}");
    for k in 301..=600 {
        last = Some(step(&mut e, k, 10_000 * ms));
    }
    let s = last.unwrap();
    assert_eq!(s.state, state::STALE, "{s:?}");
    assert_eq!(
        s.cause
            & (cause::IMU_STALE | cause::INVALID_INPUT | cause::ENCODERS_STALE | cause::POSE_STALE),
        cause::IMU_STALE | cause::INVALID_INPUT,
        "{}",
        cause::names(s.cause, "|")
    );
    // The IMU's stamps right again: its samples cover the intervals, OK.
    for k in 1..=300 {
        last = Some(step(&mut e, 600 + k, 0));
    }
    assert_eq!(last.unwrap().state, state::OK, "{last:?}");
}
