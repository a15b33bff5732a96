//! The persisted latch and the files a config names, against the real daemon: a deleted state
//! file does not release a latched FAULT (not while running, not at SIGTERM, not after a
//! restart); a link planted beside it is never followed; a state directory others can write is
//! refused; FIFOs and devices named as files neither hang nor bloat `run` or `check-config`; a
//! stalled disk does not hold up the heartbeat.

use crate::hostile::{client, daemon, Mode, Resetter, Robot};
use crate::util::{bin, now_ns, wait_for, Domain, HangGuard, Proc};
use faultmon_client::{SafetyClient, StatusClient};
use faultmon_contract::{cause, counter, state};
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const SECOND: Duration = Duration::from_secs(1);

/// A domain whose state file is `state/latch` in a directory only its owner can write.
fn with_state_file(tag: &str) -> (Domain, PathBuf) {
    let d = Domain::new(tag, "", "");
    let dir = d.dir().join("state");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700)).unwrap();
    let latch = dir.join("latch");
    d.write_config(&format!("state_file = \"{}\"", latch.display()), "");
    (d, latch)
}

/// Clean driving until motion is allowed, then one wheel at ε = −0.5 until the client reads
/// FAULT.
fn drive_to_fault(robot: &mut Robot, c: &mut SafetyClient) {
    let mut allowed = false;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed |= c.motion_allowed(now_ns())
    });
    assert!(allowed, "clean driving never allowed motion");
    let mut faulted = false;
    robot.drive(6.0, Mode::Clean, -0.5, &mut || {
        faulted |= c
            .poll()
            .ok()
            .flatten()
            .is_some_and(|s| s.state == state::FAULT)
    });
    assert!(faulted, "ε = −0.5 not detected");
}

fn exists_within(p: &Path, t: Duration) -> bool {
    wait_for(t, || p.exists().then_some(())).is_some()
}

#[test]
fn a_deleted_state_file_is_rewritten_and_a_restart_stays_in_fault() {
    let _g = HangGuard::new("latch_and_files::deleted", 90);
    let (d, latch) = with_state_file("deleted");
    let dm = daemon(&d);
    let mut c = client(&d);
    let mut status = StatusClient::open(&d.config()).unwrap();
    let mut robot = Robot::open(&d);
    drive_to_fault(&mut robot, &mut c);
    assert!(exists_within(&latch, SECOND), "the FAULT was not persisted");
    // Deleted while latched: back within a few status intervals, counted.
    std::fs::remove_file(&latch).unwrap();
    let mut back = false;
    robot.drive(1.0, Mode::Clean, 0.0, &mut || back |= latch.exists());
    assert!(back, "the deleted state file was not rewritten");
    let st = wait_for(SECOND, || {
        status
            .latest()
            .ok()
            .flatten()
            .filter(|s| s.counters[counter::LATCH_WRITE_FAILURES] >= 1)
    })
    .expect("the repair is counted on the status service");
    assert_eq!(st.state, state::FAULT);
    // Edited while latched (someone writes "latched = false"): rewritten too.
    std::fs::write(&latch, "latched = false\n").unwrap();
    let mut restored = false;
    robot.drive(1.0, Mode::Clean, 0.0, &mut || {
        restored |= std::fs::read_to_string(&latch).is_ok_and(|t| t.contains("latched = true"))
    });
    assert!(restored, "the altered state file was not rewritten");
    // Deleted just before an orderly stop: the exit writes it again.
    std::fs::remove_file(&latch).unwrap();
    dm.signal(rustix::process::Signal::TERM);
    let (code, err) = dm.wait(5 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    assert!(latch.exists(), "SIGTERM left the latch deleted: {err}");
    // The restarted daemon is in FAULT, never OK.
    let _dm = daemon(&d);
    let mut allowed = 0;
    let mut latched = false;
    robot.drive(2.0, Mode::Clean, 0.0, &mut || {
        allowed += u32::from(c.motion_allowed(now_ns()));
        latched |= c.poll().ok().flatten().is_some_and(|s| {
            s.state == state::FAULT && s.cause & cause::LATCHED_BEFORE_RESTART != 0
        });
    });
    assert!(
        latched && allowed == 0,
        "restart after a deleted state file: {:?}",
        c.latest()
    );
}

#[test]
fn a_link_planted_beside_the_state_file_is_never_followed() {
    let _g = HangGuard::new("latch_and_files::link", 60);
    let (d, latch) = with_state_file("link");
    let victim = d.dir().join("victim");
    std::fs::write(&victim, "precious").unwrap();
    // The temporary name the daemon used to write to.
    std::os::unix::fs::symlink(&victim, latch.with_file_name("latch.tmp")).unwrap();
    let _dm = daemon(&d);
    let mut c = client(&d);
    let mut robot = Robot::open(&d);
    drive_to_fault(&mut robot, &mut c);
    assert!(exists_within(&latch, SECOND), "the FAULT was not persisted");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    let meta = std::fs::symlink_metadata(&latch).unwrap();
    assert!(meta.file_type().is_file(), "{meta:?}");
    assert!(std::fs::read_to_string(&latch)
        .unwrap()
        .contains("latched = true"));
}

/// `faultmon ARGS` must exit within 10 s (never hang); returns its code and stderr.
fn exits(args: &[&str]) -> (Option<i32>, String) {
    let p = Proc::faultmon("faultmon", args);
    p.wait(10 * SECOND)
}

#[test]
fn a_state_directory_others_can_write_is_refused() {
    let _g = HangGuard::new("latch_and_files::strict", 60);
    let (d, latch) = with_state_file("strict");
    let dir = latch.parent().unwrap();
    let cfg = d.config_path.to_str().unwrap();
    for mode in [0o777, 0o770, 0o1777] {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(mode)).unwrap();
        for cmd in [&["run", "--config", cfg][..], &["check-config", cfg][..]] {
            let (code, err) = exits(cmd);
            assert_eq!(code, Some(64), "{cmd:?} with mode {mode:o}: {err}");
            assert!(
                err.contains("daemon.state_file") && err.contains("writable"),
                "{cmd:?}: {err}"
            );
        }
    }
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    let (code, err) = exits(&["check-config", cfg]);
    assert_eq!(code, Some(0), "{err}");
}

#[test]
fn fifos_and_devices_named_as_files_neither_hang_nor_bloat() {
    let _g = HangGuard::new("latch_and_files::fifo", 120);
    let d = Domain::new("fifo", "", "");
    let fifo = d.dir().join("fifo");
    rustix::fs::mkfifoat(
        rustix::fs::CWD,
        &fifo,
        rustix::fs::Mode::from_raw_mode(0o600),
    )
    .unwrap();
    let f = fifo.display().to_string();
    let cfg = d.config_path.to_str().unwrap();
    for (key, path, says) in [
        ("state_file", f.as_str(), "FIFO"),
        ("state_file", "/dev/zero", "character device"),
        ("iceoryx2_config", f.as_str(), "FIFO"),
        ("iceoryx2_config", "/dev/zero", "character device"),
    ] {
        d.write_config(&format!("{key} = \"{path}\""), "");
        for cmd in [&["check-config", cfg][..], &["run", "--config", cfg][..]] {
            let (code, err) = exits(cmd);
            assert_eq!(code, Some(64), "{key} = {path}, {cmd:?}: {err}");
            assert!(
                err.contains(&format!("daemon.{key}")) && err.contains(says),
                "{key} = {path}, {cmd:?}: {err}"
            );
        }
    }
    // The config file itself.
    for path in [f.as_str(), "/dev/zero"] {
        for cmd in [&["check-config", path][..], &["run", "--config", path][..]] {
            let (code, err) = exits(cmd);
            assert_eq!(code, Some(64), "{cmd:?}: {err}");
            assert!(err.contains("not a regular file"), "{cmd:?}: {err}");
        }
    }
}

#[test]
fn a_stalled_disk_does_not_hold_up_the_heartbeat() {
    let _g = HangGuard::new("latch_and_files::stall", 90);
    let (d, latch) = with_state_file("stall");
    // Every write of the state file waits 1 s first (the test hook of a stalled disk).
    let _dm = Proc::spawn(
        "daemon",
        std::process::Command::new(bin())
            .args(["run", "--config", d.config_path.to_str().unwrap()])
            .env("FAULTMON_LOG", "info")
            .env("FAULTMON_TEST_STALL_PERSIST_MS", "1000")
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null()),
    );
    let mut c = client(&d);
    let mut robot = Robot::open(&d);
    drive_to_fault(&mut robot, &mut c);
    // The write is stalled now; the states keep coming at the inputs' rate.
    let mut last_seq = c.latest().map_or(0, |s| s.seq);
    let mut last_at = Instant::now();
    let mut worst = Duration::ZERO;
    let mut states = 0;
    robot.drive(2.5, Mode::Clean, 0.0, &mut || {
        if let Ok(Some(s)) = c.poll() {
            if s.seq != last_seq {
                assert_eq!(s.state, state::FAULT, "{s:?}");
                worst = worst.max(last_at.elapsed());
                last_at = Instant::now();
                last_seq = s.seq;
                states += 1;
            }
        }
    });
    assert!(states > 50, "{states} states in 2.5 s");
    assert!(
        worst < Duration::from_millis(400),
        "a 1 s stall of the state file's write held the loop: no state for {worst:?}"
    );
    assert!(
        exists_within(&latch, 2 * SECOND),
        "the stalled write never landed"
    );
}

#[test]
fn a_flood_of_valid_resets_does_not_flood_the_log() {
    let _g = HangGuard::new("latch_and_files::reset_flood", 60);
    let d = Domain::new("resetflood", "", "");
    let dm = daemon(&d);
    let mut c = client(&d);
    let mut robot = Robot::open(&d);
    let resetter = Resetter::open(&d);
    let mut sent = 0u64;
    // Ten valid requests per 10 ms step, each newer than the last: about 1 kHz of resets
    // while the robot drives and the state goes STALE → OK.
    robot.drive(3.0, Mode::Clean, 0.0, &mut || {
        for _ in 0..10 {
            sent += 1;
            resetter.send(now_ns(), sent);
        }
        let _ = c.motion_allowed(now_ns());
    });
    dm.signal(rustix::process::Signal::TERM);
    let (code, err) = dm.wait(5 * SECOND);
    assert_eq!(code, Some(0), "{err}");
    let accepted = err.matches("reset accepted").count();
    assert!(
        accepted > 0 && accepted <= 20,
        "{accepted} log lines for {sent} resets"
    );
    // The transitions are all there.
    assert!(err.contains("OK: motion allowed"), "{err}");
}

/// The latch holds across a kill by the daemon's own user: with the installed configuration
/// (`faultmon install-unit` turns the restart interlock on), a latched FAULT, `kill -9`, the
/// state file deleted, a restart: FAULT, never OK. With every temporary name the old scheme
/// would have used already taken, the FAULT is still persisted.
#[test]
fn with_the_installed_config_a_kill_and_a_deleted_state_file_restart_in_fault() {
    let _g = HangGuard::new("latch_and_files::installed", 90);
    let installed: faultmon_config::raw::RawConfig =
        toml::from_str(&faultmon::install::installed_config().unwrap()).unwrap();
    assert!(
        installed.daemon.restart_interlock,
        "install-unit installs the restart interlock"
    );
    let (d, latch) = with_state_file("installed");
    d.write_config(
        &format!(
            "state_file = \"{}\"\nrestart_interlock = {}",
            latch.display(),
            installed.daemon.restart_interlock
        ),
        "",
    );
    let dm = daemon(&d);
    // The names a predictable scheme would pick next for this daemon, taken in advance.
    let pid = dm.child.0.id();
    for n in 0..500 {
        std::fs::write(latch.with_file_name(format!(".latch.{pid}.{n}.tmp")), "x").unwrap();
    }
    let mut c = client(&d);
    let mut robot = Robot::open(&d);
    // The interlock: FAULT at start until a reset.
    let resetter = Resetter::open(&d);
    let mut step = 0;
    robot.drive(1.5, Mode::Clean, 0.0, &mut || {
        c.poll().ok();
        resetter.until_released(&mut step, &c)
    });
    drive_to_fault(&mut robot, &mut c);
    assert!(
        exists_within(&latch, SECOND),
        "the FAULT was not persisted with the temporary names taken"
    );
    dm.signal(rustix::process::Signal::KILL);
    let _ = dm.wait(5 * SECOND);
    std::fs::remove_file(&latch).unwrap();
    let _dm = daemon(&d);
    let mut allowed = 0;
    let mut interlocked = false;
    robot.drive(2.5, Mode::Clean, 0.0, &mut || {
        allowed += u32::from(c.motion_allowed(now_ns()));
        interlocked |=
            c.poll().ok().flatten().is_some_and(|s| {
                s.state == state::FAULT && s.cause & cause::RESTART_INTERLOCK != 0
            });
    });
    assert!(
        interlocked && allowed == 0,
        "kill -9, state file deleted, restart: {:?}",
        c.latest()
    );
}

/// A state directory the daemon cannot write (an immutable directory: even root cannot create
/// a file there) is refused by `run` and `check-config`, naming the key.
#[test]
fn a_state_directory_the_daemon_cannot_write_is_refused() {
    let _g = HangGuard::new("latch_and_files::readonly", 60);
    let (d, latch) = with_state_file("readonly");
    let dir = latch.parent().unwrap();
    let cfg = d.config_path.to_str().unwrap();
    let chattr = |flag: &str| {
        std::process::Command::new("chattr")
            .args([flag, dir.to_str().unwrap()])
            .status()
            .is_ok_and(|s| s.success())
    };
    // As a non-root user a 0500 directory is read-only; as root only the immutable flag is.
    let root = rustix::process::geteuid().is_root();
    let made_readonly = if root {
        chattr("+i")
    } else {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o500)).is_ok()
    };
    if !made_readonly {
        crate::util::skip("cannot make a directory read-only here (chattr +i failed)");
        return;
    }
    for cmd in [&["run", "--config", cfg][..], &["check-config", cfg][..]] {
        let (code, err) = exits(cmd);
        assert_eq!(code, Some(64), "{cmd:?}: {err}");
        assert!(
            err.contains("daemon.state_file") && err.contains("cannot write"),
            "{cmd:?}: {err}"
        );
    }
    if root {
        chattr("-i");
    } else {
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    let (code, err) = exits(&["check-config", cfg]);
    assert_eq!(code, Some(0), "{err}");
}
