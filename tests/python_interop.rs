//! The contract from another language: `tests/python/contract_peer.py` publishes encoders,
//! poses (and IMU samples) and reads the safety state with the iceoryx2 Python package (`iceoryx2==0.10.0`) and
//! ctypes structures written from the README alone, beside the real daemon. Skipped, saying so,
//! when the package is not installed — unless `FAULTMON_REQUIRE_PYTHON=1` (CI sets it, after
//! installing the package), where its absence is a failure.

use crate::util::{root, wait_for, Domain, HangGuard};
use faultmon::client::SafetyClient;
use faultmon::contract::state;
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn python_has_iceoryx2() -> bool {
    crate::util::python_has("iceoryx2", "iceoryx2==0.10.0")
}

/// Kills the Python peer however the test ends.
use faultmon::lab::supervise::Child as Peer;

#[test]
fn python_publishers_and_reader_meet_the_daemon() {
    if !python_has_iceoryx2() {
        return;
    }
    let _g = HangGuard::new("python_interop", 90);
    let d = Domain::new("py", "", "");
    let cfg = d.config();
    let _daemon = crate::util::Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let mut c = wait_for(Duration::from_secs(5), || {
        SafetyClient::open(&cfg, Duration::from_millis(100)).ok()
    })
    .expect("daemon up");
    // Wheel angle per metre driven straight ahead, from the config's own geometry.
    let mut per_m = [0.0; 8];
    cfg.kinematics.wheels_from_body([1.0, 0.0, 0.0], &mut per_m);
    let n = cfg.kinematics.wheel_count();
    let rates: Vec<String> = per_m[..n].iter().map(|r| format!("{r}")).collect();
    let mut child = Command::new("python3")
        .arg(root().join("tests/python/contract_peer.py"))
        .args([
            "--root-path",
            &format!("{}/", d.root.display()),
            "--prefix",
            &d.prefix,
            // `=`: the list may start with a minus sign.
            &format!("--wheel-rates={}", rates.join(",")),
            "--seconds",
            "30",
            "--fault-at",
            "6",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start python3");
    let out = child.stdout.take().expect("stdout");
    let peer = Peer(child);
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    let mut wait_line = |pred: &dyn Fn(&str) -> bool, timeout: Duration| -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Ok(l) = rx.recv_timeout(Duration::from_millis(50)) {
                let hit = pred(&l);
                lines.push(l);
                if hit {
                    return true;
                }
            }
        }
        false
    };
    assert!(
        wait_line(&|l| l == "READY", Duration::from_secs(10)),
        "python peer not ready"
    );
    let mut reaches = |want: u32, timeout: Duration| {
        wait_for(timeout, || {
            c.poll().ok().flatten().filter(|s| s.state == want)
        })
        .is_some()
    };
    // The daemon understands the Python samples: OK at the Rust consumer and at the Python one.
    assert!(
        reaches(state::OK, Duration::from_secs(5)),
        "no OK from the Python publishers"
    );
    assert!(
        wait_line(
            &|l| l.starts_with("STATE 0 0 allowed=1"),
            Duration::from_secs(5)
        ),
        "the Python reader did not judge OK as motion allowed: {lines:?}"
    );
    // The wheel fault from 6 s: FAULT at both consumers.
    assert!(
        reaches(state::FAULT, Duration::from_secs(20)),
        "ε = −0.3 from Python not detected"
    );
    assert!(
        wait_line(
            &|l| l.starts_with("STATE 1 ") && l.contains("allowed=0"),
            Duration::from_secs(5)
        ),
        "the Python reader did not read FAULT: {lines:?}"
    );
    drop(peer);
}

/// The Python peer publishes the IMU too; a localization jump stops the robot, attributed to the
/// localization at the Rust consumer and at the Python reader alike.
#[test]
fn python_imu_publisher_and_reader_see_the_attribution() {
    if !python_has_iceoryx2() {
        return;
    }
    let _g = HangGuard::new("python_interop_imu", 90);
    let d = Domain::new("pyimu", "", crate::imu::IMU_CONFIG);
    let cfg = d.config();
    let _daemon = crate::util::Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let mut c = wait_for(Duration::from_secs(5), || {
        SafetyClient::open(&cfg, Duration::from_millis(100)).ok()
    })
    .expect("daemon up");
    let mut per_m = [0.0; 8];
    cfg.kinematics.wheels_from_body([1.0, 0.0, 0.0], &mut per_m);
    let n = cfg.kinematics.wheel_count();
    let rates: Vec<String> = per_m[..n].iter().map(|r| format!("{r}")).collect();
    let mut child = Command::new("python3")
        .arg(root().join("tests/python/contract_peer.py"))
        .args([
            "--root-path",
            &format!("{}/", d.root.display()),
            "--prefix",
            &d.prefix,
            &format!("--wheel-rates={}", rates.join(",")),
            "--seconds",
            "30",
            "--imu",
            "--jump-at",
            "6",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("start python3");
    let out = child.stdout.take().expect("stdout");
    let peer = Peer(child);
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    let mut wait_line = |pred: &dyn Fn(&str) -> bool, timeout: Duration| -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Ok(l) = rx.recv_timeout(Duration::from_millis(50)) {
                let hit = pred(&l);
                lines.push(l);
                if hit {
                    return true;
                }
            }
        }
        false
    };
    assert!(
        wait_line(&|l| l == "READY", Duration::from_secs(10)),
        "python peer not ready"
    );
    let ok = wait_for(Duration::from_secs(5), || {
        c.poll().ok().flatten().filter(|s| s.state == state::OK)
    });
    assert!(
        ok.is_some(),
        "no OK from the Python publishers with the IMU"
    );
    let fault = wait_for(Duration::from_secs(20), || {
        c.poll().ok().flatten().filter(|s| s.state == state::FAULT)
    })
    .expect("the jump from Python is detected");
    use faultmon::contract::cause;
    assert!(
        fault.cause & cause::SOURCE_LOCALIZATION != 0,
        "{}",
        cause::names(fault.cause, "|")
    );
    let bit = cause::SOURCE_LOCALIZATION;
    assert!(
        wait_line(
            &|l| {
                l.starts_with("STATE 1 ")
                    && l.contains("allowed=0")
                    && l.split_whitespace()
                        .nth(2)
                        .and_then(|c| c.parse::<u32>().ok())
                        .is_some_and(|c| c & bit != 0)
            },
            Duration::from_secs(5)
        ),
        "the Python reader did not read FAULT attributed to the localization: {lines:?}"
    );
    drop(peer);
}
