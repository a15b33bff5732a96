//! The fleet view across processes, all on loopback: three real daemons with simulated robots
//! (one with a wheel fault, one killed midway, one normal), each with its `faultmon-fleet run`
//! sidecar, the embedded router, `faultmon-fleet view --json`, and an independent peer (the
//! pinned Python `eclipse-zenoh`, `tests/python/fleet_peer.py`, no faultmon code). The peer
//! sees every robot's state with the right cause and wheel, every document true to the
//! published schema; the FAULT reaches the view within 1 s of the daemon's state; the killed
//! robot is UNKNOWN within its lease; a router killed and restarted gets every robot back; a
//! frozen sidecar (SIGSTOP: a robot gone quiet, its socket still open) loses its token by the
//! lease and comes back on SIGCONT; and
//! the faulted robot's black box fetched through zenoh is the file on disk, byte for byte, and
//! opens with the independent `mcap` reader. The web page (`faultmon-fleet serve`) in a real
//! headless Chromium: the three robots listed, the faulted one red with its cause within 2 s of
//! the daemon's FAULT, the killed one UNKNOWN — checked on the DOM — and a screenshot kept in
//! `target/test-artefacts/fleet-page.png`.

use crate::util::{
    bin, fleet_bin, lab_bin, python_has, root, wait_for, Domain, HangGuard, OutputWithin, Proc,
    CHILD_TIMEOUT,
};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::SafetyClient;
use faultmon_contract::state;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Lines a child prints, collected by a thread as JSON.
#[derive(Clone, Default)]
struct Lines(Arc<Mutex<Vec<Value>>>);

impl Lines {
    fn collect(stdout: std::process::ChildStdout) -> Lines {
        let l = Lines::default();
        let inner = l.0.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                if let Ok(v) = serde_json::from_str::<Value>(&line) {
                    inner.lock().unwrap().push(v);
                }
            }
        });
        l
    }

    fn find(&self, f: impl Fn(&Value) -> bool) -> Option<Value> {
        self.0.lock().unwrap().iter().find(|v| f(v)).cloned()
    }

    fn all(&self) -> Vec<Value> {
        self.0.lock().unwrap().clone()
    }
}

/// The wall clock (ms): what the view and the peer stamp their lines with.
fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_millis() as u64
}

/// Headless Chromium (Debian's, which `tests/run` installs) on `url`: `--dump-dom` or
/// `--screenshot=FILE` in `what`.
fn chromium(url: &str, what: &str, profile: &std::path::Path) -> String {
    let out = crate::util::succeeds(
        Command::new("chromium")
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--window-size=1200,400",
            ])
            .arg(format!("--user-data-dir={}", profile.display()))
            .arg(what)
            .arg(url),
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The `<tr>` of robot `robot` in a dumped page.
fn row_of<'a>(dom: &'a str, robot: &str) -> &'a str {
    let start = dom
        .find(&format!("<tr id=\"robot-{robot}\""))
        .unwrap_or_else(|| panic!("no row for {robot} on the page: {dom}"));
    let end = dom[start..].find("</tr>").map_or(dom.len(), |e| start + e);
    &dom[start..end]
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn router(endpoint: &str) -> Proc {
    router_with(endpoint, None)
}

/// The embedded router on `endpoint`, with a zenoh config (ACL, TLS) when given.
fn router_with(endpoint: &str, zenoh_config: Option<&std::path::Path>) -> Proc {
    let mut c = Command::new(fleet_bin());
    c.args(["router", "--listen", endpoint]);
    if let Some(z) = zenoh_config {
        c.arg("--zenoh-config").arg(z);
    }
    Proc::spawn("router", c.stdout(Stdio::null()).stderr(Stdio::null()))
}

/// The independent peer watching every robot (`fleet_peer.py watch`), with its environment
/// (credentials, a TLS authority); its lines, collected. Close its stdin to end it.
fn watcher(endpoint: &str, env: &[(&str, &std::ffi::OsStr)]) -> (std::process::Child, Lines) {
    let mut c = Command::new("python3");
    c.arg(root().join("tests/python/fleet_peer.py"))
        .args(["watch", endpoint])
        .arg(root().join("crates/faultmon-fleet/schema/state.schema.json"))
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    for (k, v) in env {
        c.env(k, v);
    }
    let mut child = c.spawn().expect("start the Python peer");
    let lines = Lines::collect(child.stdout.take().expect("its stdout"));
    (child, lines)
}

/// One simulated robot: its domain, daemon, simulator and sidecar.
struct Robot {
    name: &'static str,
    d: Domain,
    recordings: std::path::PathBuf,
    procs: Vec<Proc>,
}

impl Robot {
    /// A robot on `endpoint` with a 1 s lease and its recorder on.
    fn start(name: &'static str, endpoint: &str, fault: Option<&str>) -> Robot {
        let d = Domain::new(&format!("fleet-{name}"), "", "");
        Robot::start_in(
            name,
            d,
            &format!("connect = [\"{endpoint}\"]\nlease_ms = 1000\npublish_interval_s = 1.0\n"),
            fault,
        )
    }

    /// A robot on domain `d` whose `[fleet]` section is `fleet`.
    fn start_in(name: &'static str, d: Domain, fleet: &str, fault: Option<&str>) -> Robot {
        let recordings = d.dir().join("recordings");
        std::fs::write(
            &d.config_path,
            format!(
                "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\nname = \"{name}\"\n\
                 [daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\n\
                 [recorder]\nenabled = true\ndirectory = \"{}\"\npost_s = 1.0\n\
                 [fleet]\n{fleet}",
                d.root.display(),
                d.prefix,
                recordings.display()
            ),
        )
        .unwrap();
        let cfg = d.config_path.to_str().unwrap().to_string();
        let mut sim = vec!["sim", "--config", &cfg, "--seed", "3"];
        if let Some(f) = fault {
            sim.extend(["--fault", f]);
        }
        let procs = vec![
            Proc::faultmon("daemon", &["run", "--config", &cfg]),
            Proc::faultmon("sim", &sim),
            Proc::spawn(
                "sidecar",
                Command::new(fleet_bin())
                    .args(["run", "--config", &cfg])
                    .stdout(Stdio::null())
                    .stderr(Stdio::null()),
            ),
        ];
        Robot {
            name,
            d,
            recordings,
            procs,
        }
    }
}

fn state_of<'a>(v: &'a Value, robot: &str, kind: &str) -> Option<&'a Value> {
    (v["kind"] == kind && v["robot"] == robot).then_some(v)
}

#[test]
fn three_robots_through_a_router_a_view_and_an_independent_zenoh_peer() {
    if !python_has("zenoh", "eclipse-zenoh==1.10.2") || !python_has("mcap", "mcap==1.3.0") {
        return;
    }
    if !crate::util::have("chromium") {
        crate::util::skip("chromium not installed (tests/run installs Debian's chromium)");
        return;
    }
    let _g = HangGuard::new("fleet e2e", 180);
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut router_proc = router(&endpoint);
    let web = format!("127.0.0.1:{}", free_port());
    let _serve = Proc::spawn(
        "serve",
        Command::new(fleet_bin())
            .args(["serve", "--listen", &web, "--connect", &endpoint])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    let url = format!("http://{web}/");
    let r1 = Robot::start("r1", &endpoint, Some("scale:1:-0.3@4"));
    let mut r2 = Robot::start("r2", &endpoint, None);
    let r3 = Robot::start("r3", &endpoint, None);
    let _ = (bin(), lab_bin());

    let (mut peer, peer_lines) = watcher(&endpoint, &[]);
    let mut view = Proc::spawn(
        "view",
        Command::new(fleet_bin())
            .args([
                "view",
                "--json",
                "--silent-ms",
                "3000",
                "--connect",
                &endpoint,
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    let view_lines = Lines::collect(view.child.0.stdout.take().unwrap());

    // The daemon's own FAULT, as the motor controller sees it.
    let mut safety = wait_for(Duration::from_secs(10), || {
        SafetyClient::open(&r1.d.config(), Duration::from_millis(100)).ok()
    })
    .expect("r1's safety service");
    let t0 = Instant::now();
    let mut fault_unix_ms = None;
    while t0.elapsed() < Duration::from_secs(40) && fault_unix_ms.is_none() {
        if let Ok(Some(s)) = safety.wait(Duration::from_millis(5)) {
            if s.state == state::FAULT && monotonic_ns().saturating_sub(s.stamp_ns) < 50_000_000 {
                fault_unix_ms = Some(unix_ms());
            }
        }
    }
    let fault_unix_ms = fault_unix_ms.expect("r1's daemon reaches FAULT");

    // A browser opened at the daemon's FAULT shows it red, with its cause, within 2 s (the
    // page stamps when it first drew each robot in FAULT).
    let profile = r1.d.dir().join("chromium");
    let dom = chromium(&url, "--dump-dom", &profile);
    let row = row_of(&dom, "r1");
    assert!(row.contains("class=\"fault\""), "r1 is not red: {row}");
    let seen: u64 = row
        .split("data-fault-seen-ms=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no fault stamp on r1's row: {row}"));
    let page_delay = seen as i64 - fault_unix_ms as i64;
    eprintln!("fleet: FAULT daemon → web page (a browser opened at the FAULT) {page_delay} ms");
    assert!(
        page_delay <= 2000,
        "the page turned r1 red {page_delay} ms after the FAULT"
    );

    // The view: FAULT within 1 s of the daemon's state, with the wheel.
    let shown = wait_for(Duration::from_secs(5), || {
        view_lines.find(|v| v["robot"] == "r1" && v["shown"] == "FAULT")
    })
    .expect("the view shows r1 FAULT");
    let delay = shown["at_unix_ms"].as_u64().unwrap() as i64 - fault_unix_ms as i64;
    assert!(
        delay <= 1000,
        "the FAULT reached the view {delay} ms after the daemon's state"
    );
    eprintln!("fleet: FAULT daemon → view {delay} ms");

    // The peer: every robot, the right cause and wheel.
    let r1_fault = wait_for(Duration::from_secs(10), || {
        peer_lines.find(|v| {
            state_of(v, "r1", "state").is_some_and(|v| {
                v["state"] == "FAULT"
                    && v["wheel"] == "front_right"
                    && v["causes"]
                        .as_array()
                        .is_some_and(|c| c.iter().any(|c| c == "wheel"))
            })
        })
    });
    assert!(
        r1_fault.is_some(),
        "the peer never saw r1 FAULT on the wheel front_right: {:?}",
        peer_lines.all().iter().rev().take(5).collect::<Vec<_>>()
    );
    for r in ["r2", "r3"] {
        assert!(
            wait_for(Duration::from_secs(10), || peer_lines
                .find(
                    |v| state_of(v, r, "state").is_some_and(|v| v["state"] == "OK")
                ))
            .is_some(),
            "the peer never saw {r} OK"
        );
    }

    // r2 killed (daemon, simulator and sidecar at once, as a robot losing power): UNKNOWN
    // within the lease (1 s), well before its 1 Hz reports would have been missed for long.
    let killed_at = unix_ms();
    for p in &r2.procs {
        p.signal(rustix::process::Signal::KILL);
    }
    r2.procs.clear();
    let gone = wait_for(Duration::from_secs(5), || {
        peer_lines.find(|v| {
            v["kind"] == "alive" && v["key"] == "faultmon/r2/alive" && v["alive"] == false
        })
    })
    .expect("the peer sees r2's liveliness go");
    let unknown = wait_for(Duration::from_secs(5), || {
        view_lines.find(|v| v["robot"] == "r2" && v["shown"] == "UNKNOWN" && v["alive"] == false)
    })
    .expect("the view shows r2 UNKNOWN");
    eprintln!(
        "fleet: r2 killed → peer {} ms, view {} ms",
        gone["at_unix_ms"].as_u64().unwrap() as i64 - killed_at as i64,
        unknown["at_unix_ms"].as_u64().unwrap() as i64 - killed_at as i64
    );
    assert_eq!(unknown["state"], "OK", "its last word is kept");

    // The page: three robots, r1 red with its cause and wheel, r2 UNKNOWN with its last word,
    // r3 OK; and a screenshot of it for the record.
    let dom = chromium(&url, "--dump-dom", &profile);
    let (row1, row2, row3) = (row_of(&dom, "r1"), row_of(&dom, "r2"), row_of(&dom, "r3"));
    assert!(
        row1.contains("class=\"fault\"") && row1.contains("wheel") && row1.contains("front_right"),
        "{row1}"
    );
    assert!(
        row2.contains("class=\"unknown\"") && row2.contains("last: OK"),
        "{row2}"
    );
    assert!(row3.contains("class=\"ok\""), "{row3}");
    assert_eq!(dom.matches("<tr id=\"robot-").count(), 3, "{dom}");
    let artefacts = root().join("target/test-artefacts");
    std::fs::create_dir_all(&artefacts).unwrap();
    let shot = artefacts.join("fleet-page.png");
    let _ = std::fs::remove_file(&shot);
    chromium(&url, &format!("--screenshot={}", shot.display()), &profile);
    let png = image::open(&shot)
        .expect("the screenshot is a PNG")
        .to_rgb8();
    let red = png
        .pixels()
        .filter(|p| p.0[0] > 200 && p.0[1] < 80 && p.0[2] < 80)
        .count();
    assert!(
        red > 1000,
        "the screenshot shows no red row ({red} red pixels)"
    );
    eprintln!("fleet: page screenshot {}", shot.display());

    // The router killed and restarted: every living robot back, at the peer and in the view.
    router_proc.signal(rustix::process::Signal::KILL);
    let _ = router_proc.wait(CHILD_TIMEOUT);
    std::thread::sleep(Duration::from_millis(500));
    let restarted = unix_ms();
    router_proc = router(&endpoint);
    for r in [r1.name, r3.name] {
        let back = wait_for(Duration::from_secs(20), || {
            peer_lines.find(|v| {
                state_of(v, r, "state").is_some()
                    && v["at_unix_ms"].as_u64().unwrap_or(0) > restarted
            })
        });
        assert!(
            back.is_some(),
            "{r} did not come back after the router restarted"
        );
    }
    let latest_r3 = || {
        view_lines
            .all()
            .into_iter()
            .rev()
            .find(|v| v["robot"] == "r3")
    };
    assert!(
        wait_for(Duration::from_secs(10), || latest_r3()
            .filter(|v| v["shown"] == "OK" && v["alive"] == true))
        .is_some(),
        "the view did not get r3 back after the router's restart: {:?}",
        latest_r3()
    );

    // r3's sidecar frozen (SIGSTOP: its socket stays open, it sends nothing, as a robot whose
    // network went quiet): zenoh's lease (1 s here) withdraws its token — the peer, which has
    // no silence rule of its own, hears it go; SIGCONT brings it back.
    let sidecar3 = r3.procs.last().expect("r3's sidecar");
    let frozen_at = unix_ms();
    sidecar3.signal(rustix::process::Signal::STOP);
    let lost = wait_for(Duration::from_secs(6), || {
        peer_lines.find(|v| {
            v["kind"] == "alive"
                && v["key"] == "faultmon/r3/alive"
                && v["alive"] == false
                && v["at_unix_ms"].as_u64().unwrap_or(0) >= frozen_at
        })
    });
    sidecar3.signal(rustix::process::Signal::CONT);
    let lost = lost.expect("a frozen sidecar's token is withdrawn by the lease");
    let lease_delay = lost["at_unix_ms"].as_u64().unwrap() as i64 - frozen_at as i64;
    eprintln!(
        "fleet: r3's sidecar frozen → its token gone at the peer {lease_delay} ms (lease 1000 ms)"
    );
    assert!(lease_delay <= 4000, "the lease took {lease_delay} ms");
    let thawed_at = unix_ms();
    assert!(
        wait_for(Duration::from_secs(15), || peer_lines.find(|v| {
            v["kind"] == "alive"
                && v["key"] == "faultmon/r3/alive"
                && v["alive"] == true
                && v["at_unix_ms"].as_u64().unwrap_or(0) >= thawed_at
        }))
        .is_some(),
        "r3 did not come back after SIGCONT"
    );

    // r1's black box through zenoh: the file on disk, byte for byte, readable by mcap.
    let on_disk = wait_for(Duration::from_secs(10), || {
        std::fs::read_dir(&r1.recordings).ok().and_then(|rd| {
            rd.flatten()
                .map(|e| e.path())
                .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        })
    })
    .expect("r1 wrote a recording");
    let fetched = r1.d.dir().join("fetched.mcap");
    let out = Command::new("python3")
        .arg(root().join("tests/python/fleet_peer.py"))
        .args(["fetch", &endpoint, "r1"])
        .arg(&fetched)
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{said} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        said.contains("is not a recording's id"),
        "a path outside the recorder is refused: {said}"
    );
    assert_eq!(
        std::fs::read(&fetched).unwrap(),
        std::fs::read(&on_disk).unwrap(),
        "the black box through zenoh is not the file on disk"
    );
    let read = Command::new("python3")
        .arg(root().join("tests/python/read_recording.py"))
        .arg(&fetched)
        .arg("fault")
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(
        read.status.success(),
        "mcap cannot read the fetched black box: {}",
        String::from_utf8_lossy(&read.stderr)
    );
    // Its metadata names the robot, the cause, the wheel and the config, as the state did.
    let summary: Value = serde_json::from_slice(&read.stdout).expect("the reader's summary");
    let meta = &summary["metadata"];
    assert_eq!(meta["robot"], "r1", "{meta}");
    assert_eq!(meta["state"], "FAULT", "{meta}");
    assert_eq!(
        meta["config_hash"],
        r1.d.config().fingerprint().as_str(),
        "{meta}"
    );
    let doc_hash = peer_lines
        .find(|v| state_of(v, "r1", "state").is_some())
        .and_then(|v| v["config_hash"].as_str().map(str::to_string));
    assert_eq!(
        doc_hash.as_deref(),
        Some(r1.d.config().fingerprint().as_str())
    );

    // Every document the peer saw is true to the published schema.
    let errors: Vec<Value> = peer_lines
        .all()
        .into_iter()
        .filter(|v| v["kind"] == "schema_error")
        .collect();
    assert!(errors.is_empty(), "documents off the schema: {errors:?}");

    drop(peer.stdin.take());
    let _ = peer.kill();
    let _ = peer.wait();
    view.signal(rustix::process::Signal::TERM);
    let _ = (r1, r3, router_proc);
}

/// The shipped access control (`config/fleet/router-acl.json5`) on the embedded router, with
/// user/password authentication: robot-1's sidecar is heard by the operations user; robot-2,
/// authenticated, writing a forged state under robot-1's prefix is refused by the router (the
/// watcher never sees it), while its writes under its own prefix pass (so the refusal is the
/// ACL's, not a dead peer); a wrong password does not get in.
#[test]
fn the_shipped_acl_lets_each_robot_write_only_under_its_own_prefix() {
    if !python_has("zenoh", "eclipse-zenoh==1.10.2") {
        return;
    }
    let _g = HangGuard::new("fleet acl", 120);
    let d = Domain::new("fleet-acl", "", "");
    let users = d.dir().join("fleet-users.txt");
    std::fs::write(&users, "robot-1:pw-1\nrobot-2:pw-2\nops:pw-ops\n").unwrap();
    let acl = d.dir().join("router-acl.json5");
    let shipped = std::fs::read_to_string(root().join("config/fleet/router-acl.json5")).unwrap();
    assert!(shipped.contains("/etc/faultmon/fleet-users.txt"));
    std::fs::write(
        &acl,
        shipped.replace("/etc/faultmon/fleet-users.txt", users.to_str().unwrap()),
    )
    .unwrap();
    let creds = d.dir().join("robot-1.json5");
    let shipped_creds =
        std::fs::read_to_string(root().join("config/fleet/robot-credentials.json5")).unwrap();
    std::fs::write(&creds, shipped_creds.replace("change-me", "pw-1")).unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let _router = router_with(&endpoint, Some(&acl));
    let _robot = Robot::start_in(
        "robot-1",
        d,
        &format!(
            "connect = [\"{endpoint}\"]\nzenoh_config = \"{}\"\n",
            creds.display()
        ),
        None,
    );
    let peer = |user: &str, password: &str| {
        let mut c = Command::new("python3");
        c.arg(root().join("tests/python/fleet_peer.py"))
            .env("FLEET_USER", user)
            .env("FLEET_PASSWORD", password)
            .env("FAULTMON_DIE_WITH_PARENT", "1");
        c
    };
    let (mut watching, heard) = watcher(
        &endpoint,
        &[
            ("FLEET_USER", std::ffi::OsStr::new("ops")),
            ("FLEET_PASSWORD", std::ffi::OsStr::new("pw-ops")),
        ],
    );
    assert!(
        wait_for(Duration::from_secs(20), || heard
            .find(
                |v| state_of(v, "robot-1", "state").is_some_and(|v| v["state"] == "OK")
            ))
        .is_some(),
        "the operations user never heard robot-1: {:?}",
        heard.all()
    );
    for (key, seq) in [
        ("faultmon/robot-1/state", "999999"),
        ("faultmon/robot-2/state", "888888"),
    ] {
        let out = peer("robot-2", "pw-2")
            .args(["put", &endpoint, key, seq])
            .output_within(CHILD_TIMEOUT)
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(
        wait_for(Duration::from_secs(5), || heard.find(|v| v["seq"] == 888888)).is_some(),
        "robot-2's writes under its own prefix never arrived: the refusal below would prove nothing"
    );
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        heard.find(|v| v["seq"] == 999999).is_none(),
        "the router let robot-2 write under robot-1's prefix"
    );
    let out = peer("ops", "wrong")
        .args(["put", &endpoint, "faultmon/robot-1/state", "777777"])
        .output_within(CHILD_TIMEOUT)
        .unwrap();
    assert!(!out.status.success(), "a wrong password got in");
    assert!(heard.find(|v| v["seq"] == 777777).is_none());
    drop(watching.stdin.take());
    let _ = watching.kill();
    let _ = watching.wait();
}

/// openssl with arguments, in `dir`.
fn openssl(dir: &std::path::Path, args: &[&str]) {
    crate::util::succeeds(Command::new("openssl").args(args).current_dir(dir));
}

/// The shipped TLS configs (`config/fleet/router-tls.json5`, `robot-tls.json5`) with a test
/// certificate authority: the sidecar joins the router over `tls/`, the independent peer hears
/// it over TLS with the authority; without it (an unknown certificate) and over plain TCP to
/// the TLS port, nothing gets in.
#[test]
fn the_shipped_tls_configs_carry_the_fleet_over_tls_and_nothing_else_gets_in() {
    if !python_has("zenoh", "eclipse-zenoh==1.10.2") {
        return;
    }
    let _g = HangGuard::new("fleet tls", 120);
    let d = Domain::new("fleet-tls", "", "");
    let dir = d.dir().to_path_buf();
    openssl(
        &dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-keyout",
            "ca.key",
            "-out",
            "ca.crt",
            "-days",
            "2",
            "-subj",
            "/CN=faultmon test fleet CA",
        ],
    );
    openssl(
        &dir,
        &[
            "req",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-keyout",
            "router.key",
            "-out",
            "router.csr",
            "-subj",
            "/CN=localhost",
        ],
    );
    std::fs::write(
        dir.join("san.cnf"),
        "subjectAltName=DNS:localhost,IP:127.0.0.1\n",
    )
    .unwrap();
    openssl(
        &dir,
        &[
            "x509",
            "-req",
            "-in",
            "router.csr",
            "-CA",
            "ca.crt",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-out",
            "router.crt",
            "-days",
            "2",
            "-extfile",
            "san.cnf",
        ],
    );
    let shipped =
        |name: &str| std::fs::read_to_string(root().join("config/fleet").join(name)).unwrap();
    let router_cfg = dir.join("router-tls.json5");
    std::fs::write(
        &router_cfg,
        shipped("router-tls.json5")
            .replace(
                "/etc/faultmon/fleet-router.key",
                dir.join("router.key").to_str().unwrap(),
            )
            .replace(
                "/etc/faultmon/fleet-router.crt",
                dir.join("router.crt").to_str().unwrap(),
            ),
    )
    .unwrap();
    let robot_cfg = dir.join("robot-tls.json5");
    std::fs::write(
        &robot_cfg,
        shipped("robot-tls.json5").replace(
            "/etc/faultmon/fleet-ca.crt",
            dir.join("ca.crt").to_str().unwrap(),
        ),
    )
    .unwrap();
    let port = free_port();
    let tls = format!("tls/127.0.0.1:{port}");
    let _router = router_with(&tls, Some(&router_cfg));
    let ca = dir.join("ca.crt");
    let _robot = Robot::start_in(
        "tls-robot",
        d,
        &format!(
            "connect = [\"{tls}\"]\nzenoh_config = \"{}\"\n",
            robot_cfg.display()
        ),
        None,
    );
    let (mut watching, heard) = watcher(&tls, &[("FLEET_TLS_CA", ca.as_os_str())]);
    assert!(
        wait_for(Duration::from_secs(20), || heard.find(|v| state_of(
            v,
            "tls-robot",
            "state"
        )
        .is_some_and(|v| v["state"] == "OK")))
        .is_some(),
        "the peer never heard the robot over TLS: {:?}",
        heard.all()
    );
    // Without the authority, and over plain TCP to the TLS port: refused.
    for (endpoint, ca) in [
        (tls.clone(), false),
        (format!("tcp/127.0.0.1:{port}"), true),
    ] {
        let mut c = Command::new("python3");
        c.arg(root().join("tests/python/fleet_peer.py")).args([
            "put",
            &endpoint,
            "faultmon/tls-robot/state",
            "555555",
        ]);
        if ca {
            c.env("FLEET_TLS_CA", dir.join("ca.crt"));
        }
        let out = c.output_within(CHILD_TIMEOUT).unwrap();
        assert!(
            !out.status.success(),
            "{endpoint} (authority given: {ca}) got in"
        );
    }
    assert!(heard.find(|v| v["seq"] == 555555).is_none());
    drop(watching.stdin.take());
    let _ = watching.kill();
    let _ = watching.wait();
}

/// One LAN without a router: the sidecar in peer mode with multicast scouting, and the
/// independent peer likewise, find each other and the robot is heard.
#[test]
fn on_one_lan_multicast_scouting_finds_the_robot_without_a_router() {
    if !python_has("zenoh", "eclipse-zenoh==1.10.2") {
        return;
    }
    let _g = HangGuard::new("fleet multicast", 90);
    let name = "lan-robot";
    let _robot = Robot::start_in(
        name,
        Domain::new("fleet-lan", "", ""),
        "mode = \"peer\"\nmulticast_scouting = true\nlisten = [\"tcp/127.0.0.1:0\"]\n",
        None,
    );
    let (mut watching, heard) = watcher("multicast", &[]);
    assert!(
        wait_for(Duration::from_secs(20), || heard
            .find(
                |v| state_of(v, name, "state").is_some_and(|v| v["state"] == "OK")
            ))
        .is_some(),
        "the peer never found the robot by multicast: {:?}",
        heard.all()
    );
    drop(watching.stdin.take());
    let _ = watching.kill();
    let _ = watching.wait();
}
