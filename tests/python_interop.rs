//! The contract from another language: `tests/python/contract_peer.py` publishes encoders,
//! poses (and IMU samples) and reads the safety state with the iceoryx2 Python package (`iceoryx2==0.10.0`) and
//! ctypes structures written from the README alone, beside the real daemon. Skipped, saying so,
//! when the package is not installed — unless `FAULTMON_REQUIRE_PYTHON=1` (CI sets it, after
//! installing the package), where its absence is a failure.

use crate::util::{root, wait_for, Domain, HangGuard};
use faultmon_client::SafetyClient;
use faultmon_contract::{cause, state, SafetyState};
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn python_has_iceoryx2() -> bool {
    crate::util::python_has("iceoryx2", "iceoryx2==0.10.0")
}

/// Kills the Python peer however the test ends.
use faultmon_lab::supervise::Child as Peer;

/// The Python peer started beside a daemon on `d`, its stdout read line by line.
struct PythonPeer {
    _peer: Peer,
    rx: std::sync::mpsc::Receiver<String>,
    lines: Vec<String>,
}

impl PythonPeer {
    /// Starts `contract_peer.py` for the config's robot driving straight ahead, with `extra`
    /// arguments, and waits for its READY.
    fn start(d: &Domain, extra: &[&str]) -> PythonPeer {
        let cfg = d.config();
        // Wheel angle per metre driven straight ahead, from the config's own geometry.
        let mut per_m = [0.0; 8];
        cfg.kinematics.wheels_from_body([1.0, 0.0, 0.0], &mut per_m);
        let n = cfg.kinematics.wheel_count();
        let rates: Vec<String> = per_m[..n].iter().map(|r| format!("{r}")).collect();
        // The service names as the config derives them: the peer hard-codes none.
        let names = &cfg.daemon.domain;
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
                "--encoder-service",
                &names.encoder_service,
                "--pose-service",
                &names.pose_service,
                "--imu-service",
                &names.imu_service,
                "--safety-service",
                &names.safety_service(),
            ])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("start python3");
        let out = child.stdout.take().expect("stdout");
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        std::thread::spawn(move || {
            for l in std::io::BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let mut p = PythonPeer {
            _peer: Peer(child),
            rx,
            lines: Vec::new(),
        };
        assert!(
            p.wait_line(|l| l == "READY", Duration::from_secs(10)),
            "python peer not ready"
        );
        p
    }

    /// Whether a line satisfying `pred` comes within `timeout` (every line is kept).
    fn wait_line(&mut self, pred: impl Fn(&str) -> bool, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Ok(l) = self.rx.recv_timeout(Duration::from_millis(50)) {
                let hit = pred(&l);
                self.lines.push(l);
                if hit {
                    return true;
                }
            }
        }
        false
    }
}

fn daemon_and_client(d: &Domain) -> (crate::util::Proc, SafetyClient) {
    let daemon = crate::util::Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    );
    let c = wait_for(Duration::from_secs(5), || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .expect("daemon up");
    (daemon, c)
}

fn reaches(c: &mut SafetyClient, want: u32, timeout: Duration) -> Option<SafetyState> {
    wait_for(timeout, || {
        c.poll().ok().flatten().filter(|s| s.state == want)
    })
}

#[test]
fn python_publishers_and_reader_meet_the_daemon() {
    if !python_has_iceoryx2() {
        return;
    }
    let _g = HangGuard::new("python_interop", 90);
    let d = Domain::new("py", "", "");
    let (_daemon, mut c) = daemon_and_client(&d);
    let mut peer = PythonPeer::start(&d, &["--fault-at", "6"]);
    // The daemon understands the Python samples: OK at the Rust consumer and at the Python one.
    assert!(
        reaches(&mut c, state::OK, Duration::from_secs(5)).is_some(),
        "no OK from the Python publishers"
    );
    assert!(
        peer.wait_line(
            |l| l.starts_with("STATE 0 0 allowed=1"),
            Duration::from_secs(5)
        ),
        "the Python reader did not judge OK as motion allowed: {:?}",
        peer.lines
    );
    // The wheel fault from 6 s: FAULT at both consumers.
    assert!(
        reaches(&mut c, state::FAULT, Duration::from_secs(20)).is_some(),
        "ε = −0.3 from Python not detected"
    );
    assert!(
        peer.wait_line(
            |l| l.starts_with("STATE 1 ") && l.contains("allowed=0"),
            Duration::from_secs(5)
        ),
        "the Python reader did not read FAULT: {:?}",
        peer.lines
    );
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
    let (_daemon, mut c) = daemon_and_client(&d);
    let mut peer = PythonPeer::start(&d, &["--imu", "--jump-at", "6"]);
    assert!(
        reaches(&mut c, state::OK, Duration::from_secs(5)).is_some(),
        "no OK from the Python publishers with the IMU"
    );
    let fault = reaches(&mut c, state::FAULT, Duration::from_secs(20))
        .expect("the jump from Python is detected");
    let bit = cause::SOURCE_LOCALIZATION;
    assert!(fault.cause & bit != 0, "{}", cause::names(fault.cause, "|"));
    assert!(
        peer.wait_line(
            |l| {
                l.starts_with("STATE 1 ")
                    && l.contains("allowed=0")
                    && l.split_whitespace()
                        .nth(2)
                        .and_then(|c| c.parse::<u32>().ok())
                        .is_some_and(|c| c & bit != 0)
            },
            Duration::from_secs(5)
        ),
        "the Python reader did not read FAULT attributed to the localization: {:?}",
        peer.lines
    );
}

/// The Python peer's ctypes structures are the contract's, field by field: the same fields in
/// the same order, at the same offsets, of the same sizes (`faultmon_contract::layout`).
#[test]
fn the_python_peer_s_structures_are_the_contract_s() {
    if !python_has_iceoryx2() {
        return;
    }
    let script = r#"
import ctypes, sys
sys.path.insert(0, sys.argv[1])
import contract_peer as p
for name, cls in sorted(vars(p).items()):
    if isinstance(cls, type) and issubclass(cls, ctypes.Structure) and cls.__module__ == p.__name__:
        print(name, ctypes.sizeof(cls))
        for f in cls._fields_:
            d = getattr(cls, f[0])
            print(f"{name}.{f[0]} {d.offset} {d.size}")
"#;
    let out = Command::new("python3")
        .args(["-c", script])
        .arg(root().join("tests/python"))
        .output()
        .expect("python3");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let got = String::from_utf8_lossy(&out.stdout).to_string();
    let layouts = faultmon_contract::layout::layouts();
    let mut structs = 0;
    let mut lines = got.lines().peekable();
    while let Some(head) = lines.next() {
        let (name, size) = head.split_once(' ').expect("NAME SIZE");
        let l = layouts.iter().find(|l| l.name == name).unwrap_or_else(|| {
            panic!("contract_peer.py defines {name}, which the contract does not")
        });
        assert_eq!(size, l.size.to_string(), "{name}: size");
        for f in &l.fields {
            let line = lines.next().unwrap_or_default();
            assert_eq!(
                line,
                format!("{name}.{} {} {}", f.name, f.offset, f.size),
                "{name}: Python (left) and Rust (right) disagree"
            );
        }
        assert!(
            lines
                .peek()
                .is_none_or(|n| !n.starts_with(&format!("{name}."))),
            "{name}: Python has fields the contract does not"
        );
        structs += 1;
    }
    assert!(structs >= 4, "the peer's structures: {got}");
}
