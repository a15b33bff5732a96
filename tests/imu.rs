//! The third source across processes: the real daemon with `[imu]`, the simulated robot's
//! encoders, poses and IMU each published by its own `faultmon sim` process (the same robot: one
//! seed and epoch), and a consumer here. A localization jump must stop the robot attributed to
//! the localization; a silent IMU must make it STALE with its own bit, and never OK until the IMU
//! is back.

use crate::daemon_e2e::{client, daemon, sim, wait_state};
use crate::util::{wait_for, Domain, HangGuard, Proc};
use faultmon::client::{HeadingClient, SafetyClient};
use faultmon::clock::monotonic_ns;
use faultmon::contract::{cause, state, HeadingStatus};
use rustix::process::Signal;
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

/// The `[imu]` of `config/examples/cobot-imu.toml` (the simulated robot's gyro, tuned), with the
/// heading test active.
pub const IMU_CONFIG: &str =
    "[detectors]\nactive = [\"cusum\", \"wheel\", \"wheel-seq\", \"heading\"]\n\
    [imu]\nservice = \"robot/imu\"\ngyro_bias_rad_s = 0.0002\n\
    [imu.heading]\nthreshold = [0.004, 0.07, 0.07]\nsum_std = [0.0028, 0.0098, 0.0101]\n";

fn heading(d: &Domain, pred: impl Fn(&HeadingStatus) -> bool) -> Option<HeadingStatus> {
    let mut h = wait_for(5 * SECOND, || HeadingClient::open(&d.config()).ok())?;
    wait_for(5 * SECOND, || h.latest().ok().flatten().filter(|s| pred(s)))
}

/// The daemon and three publishers of one simulated robot; `pose_fault` goes to the pose process.
fn robot(d: &Domain, pose_fault: &[&str]) -> (Proc, Proc, Proc, Proc, SafetyClient) {
    let daemon = daemon(d);
    let epoch = monotonic_ns().to_string();
    let common = ["--seed", "5", "--epoch-ns", &epoch];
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
