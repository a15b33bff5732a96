//! The flight recorder across processes: the real daemon with the simulated robot writes a
//! recording within `post_s` + 1 s of a FAULT, and one at a reset; an independent reader (the
//! Python `mcap` package, `tests/python/read_recording.py`) finds every channel with its schema,
//! message counts that match the daemon's status counters, and the transition; and
//! `faultmon-lab replay --recording` reproduces it. A recorder that cannot write — its directory
//! impossible to create, or every file beyond `max_bytes` — leaves the loop unaffected: the
//! states keep flowing at the heartbeat, and the losses are counted on the recorder service.

use crate::util::{
    bin, lab_bin, root, wait_for, Domain, HangGuard, OutputWithin, Proc, CHILD_TIMEOUT,
};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::{RecorderClient, SafetyClient};
use faultmon_contract::{state, RecorderStatus};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

fn start(d: &Domain, fault_at_s: u32) -> (Proc, Proc) {
    let cfg = d.config_path.to_str().unwrap();
    let daemon = Proc::faultmon("daemon", &["run", "--config", cfg]);
    let fault = format!("scale:1:-0.3@{fault_at_s}");
    let sim = Proc::faultmon(
        "sim",
        &["sim", "--config", cfg, "--seed", "3", "--fault", &fault],
    );
    (daemon, sim)
}

fn recordings(dir: &Path, trigger: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    let n = p.file_name().unwrap().to_string_lossy().into_owned();
                    n.starts_with("faultmon-")
                        && n.contains(&format!("-{trigger}-"))
                        && n.ends_with(".mcap")
                })
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn wait_fault(c: &mut SafetyClient, timeout: Duration) -> Instant {
    let t = Instant::now();
    while t.elapsed() < timeout {
        if let Ok(Some(s)) = c.wait(Duration::from_millis(10)) {
            if s.state == state::FAULT && monotonic_ns().saturating_sub(s.stamp_ns) < 100_000_000 {
                return Instant::now();
            }
        }
    }
    panic!("no FAULT within {timeout:?}");
}

fn python_has_mcap() -> bool {
    crate::util::python_has("mcap", "mcap==1.3.0")
}

/// The independent reader's verdict on `file`.
fn check_with_python(file: &Path, trigger: &str) {
    if !python_has_mcap() {
        return;
    }
    let out = Command::new("python3")
        .arg(root().join("tests/python/read_recording.py"))
        .arg(file)
        .arg(trigger)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(
        out.status.success(),
        "{}: {}",
        file.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = String::from_utf8_lossy(&out.stdout);
    assert!(summary.contains("\"channels\": 11"), "{summary}");
}

fn recorder_status(d: &Domain, pred: impl Fn(&RecorderStatus) -> bool) -> Option<RecorderStatus> {
    let mut c = wait_for(5 * SECOND, || RecorderClient::open(&d.config()).ok())?;
    wait_for(10 * SECOND, || {
        c.latest().ok().flatten().filter(|s| pred(s))
    })
}

#[test]
fn a_fault_and_a_reset_each_leave_a_recording_that_replays_to_the_same_transition() {
    let _g = HangGuard::new("flight recorder e2e", 120);
    let d = Domain::new("rec", "", "");
    let dir = d.dir().join("recordings");
    d.write_config(
        "",
        &format!(
            "[recorder]\nenabled = true\ndirectory = \"{}\"\npost_s = 2.0\n",
            dir.display()
        ),
    );
    let (daemon, _sim) = start(&d, 5);
    let mut c = wait_for(5 * SECOND, || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .expect("safety service");
    let fault_seen = wait_fault(&mut c, 30 * SECOND);
    // Within post_s + 1 s of the FAULT, the file is there (complete: written aside, renamed).
    let file = wait_for(Duration::from_secs(3), || recordings(&dir, "fault").pop())
        .unwrap_or_else(|| panic!("no recording {:?} after the FAULT", fault_seen.elapsed()));
    check_with_python(&file, "fault");
    let out = Command::new(lab_bin())
        .args(["replay", "--recording"])
        .arg(&file)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("the recorded transition is reproduced"),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A reset writes one too, with the reset request's publisher.
    let out = Command::new(bin())
        .args(["reset", "--config", d.config_path.to_str().unwrap()])
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reset_file = wait_for(Duration::from_secs(3), || recordings(&dir, "reset").pop())
        .expect("a recording of the reset");
    check_with_python(&reset_file, "reset");
    let st = recorder_status(&d, |s| s.files_written >= 2).expect("two files counted");
    assert_eq!(
        (st.enabled, st.recordings_lost, st.write_failures),
        (1, 0, 0),
        "{st:?}"
    );
    assert!(st.bytes_on_disk > 0);
    daemon.signal(rustix::process::Signal::TERM);
    let (code, err) = daemon.wait(10 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    let _ = std::fs::remove_dir_all(d.dir());
}

#[test]
fn a_recorder_that_cannot_write_leaves_the_loop_unaffected_and_counts_the_losses() {
    let _g = HangGuard::new("flight recorder losses", 120);
    for case in ["unwritable", "max_bytes"] {
        let d = Domain::new("recloss", "", "");
        let blocker = d.dir().join("a-file");
        std::fs::write(&blocker, b"not a directory").unwrap();
        let (dir, extra) = match case {
            // A directory below a regular file cannot be created, even by root.
            "unwritable" => (blocker.join("recordings"), ""),
            _ => (d.dir().join("recordings"), "max_bytes = 4096\n"),
        };
        d.write_config(
            "",
            &format!(
                "[recorder]\nenabled = true\ndirectory = \"{}\"\npost_s = 1.0\n{extra}",
                dir.display()
            ),
        );
        let (daemon, _sim) = start(&d, 3);
        let mut c = wait_for(5 * SECOND, || {
            SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
        })
        .expect("safety service");
        wait_fault(&mut c, 30 * SECOND);
        // Across the write attempt (post_s after the FAULT) the states keep their heartbeat.
        let t = Instant::now();
        let mut last: Option<u64> = None;
        let (mut n, mut worst) = (0u32, 0u64);
        while t.elapsed() < Duration::from_millis(2500) {
            if let Ok(Some(s)) = c.wait(Duration::from_millis(10)) {
                if let Some(p) = last {
                    worst = worst.max(s.stamp_ns - p);
                }
                last = Some(s.stamp_ns);
                n += 1;
                assert_eq!(s.state, state::FAULT, "{case}");
            }
        }
        assert!(
            n >= 60 && worst < 250_000_000,
            "{case}: {n} states, largest gap {worst} ns"
        );
        let st = recorder_status(&d, |s| s.recordings_lost >= 1)
            .unwrap_or_else(|| panic!("{case}: the loss is counted"));
        assert_eq!(st.files_written, 0, "{case}: {st:?}");
        if case == "unwritable" {
            assert!(st.write_failures >= 1, "{st:?}");
        } else {
            assert!(recordings(&dir, "fault").is_empty());
        }
        daemon.signal(rustix::process::Signal::TERM);
        let (code, err) = daemon.wait(10 * SECOND);
        assert_eq!(code, Some(0), "{case}: {err}");
        let said = err
            .matches("flight recorder: cannot create the directory")
            .count()
            + err.matches("exceeds recorder.max_bytes").count();
        assert_eq!(said, 1, "{case}: logged once: {err}");
        let _ = std::fs::remove_dir_all(d.dir());
    }
}
