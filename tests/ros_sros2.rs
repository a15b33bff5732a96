//! DDS Security (SROS2): the adapter joins with its enclave, `reset = "sros2"`, and second
//! `ros2-client` participants (`crates/faultmon-ros/examples/sros2_peer.rs`; the Python Cyclone
//! DDS wheel is built without DDS Security, so the independent peer cannot take part) try the
//! reset and the lock with and without keys. The keystore is made by `openssl`, as `ros2
//! security` lays it out (`tests/python/sros2_keystore.py`).

use crate::ros_adapter::{start_adapter, start_daemon};
use crate::util::{bin, root, skip, Domain, HangGuard, Proc};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn openssl_ok() -> bool {
    let ok = Command::new("openssl")
        .arg("version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var("FAULTMON_REQUIRE_PYTHON").as_deref() != Ok("1"),
            "FAULTMON_REQUIRE_PYTHON=1 but there is no openssl command to make the SROS2 keystore (apt install openssl)"
        );
        skip("no openssl command to make the SROS2 keystore (apt install openssl)");
    }
    ok
}

fn peer_bin() -> PathBuf {
    let p = bin().with_file_name("examples").join("sros2_peer");
    assert!(
        p.exists(),
        "{} is missing: `cargo test --release` at the workspace root builds it",
        p.display()
    );
    p
}

/// Runs the peer to its end; its JSON lines.
fn peer(domain: u16, enclave: Option<&Path>, extra: &[&str]) -> Vec<serde_json::Value> {
    let mut cmd = Command::new(peer_bin());
    cmd.args(["--domain", &domain.to_string(), "--wait", "8"])
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::null());
    if let Some(e) = enclave {
        cmd.arg("--enclave").arg(e);
    }
    let mut p = Proc::spawn("sros2_peer", &mut cmd);
    let mut out = String::new();
    if let Some(mut o) = p.child.0.stdout.take() {
        use std::io::Read;
        let _ = o.read_to_string(&mut out);
    }
    let _ = p.wait(Duration::from_secs(10));
    out.lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// The log without its terminal colours.
fn strip_ansi(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for c in chars.by_ref() {
                if c.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

fn has(lines: &[serde_json::Value], key: &str) -> Option<serde_json::Value> {
    lines.iter().find(|l| l.get(key).is_some()).cloned()
}

/// With DDS Security on, only the enclave granted the reset's requests reaches the adapter (it
/// answers, refusing because the robot is not known to stand still: no wheels here); an
/// enclave whose permissions do not grant it cannot even create the request writer; one whose
/// permissions were signed by a CA the robot does not trust, and a participant without keys,
/// are never heard (no answer, not one line in the adapter's log); and a lock writer from
/// either is never matched (no foreign writer: DDS keeps it off the lock).
#[test]
fn with_dds_security_only_a_granted_enclave_reaches_the_reset() {
    if !openssl_ok() {
        return;
    }
    let _g = HangGuard::new("ros sros2", 150);
    let d = Domain::new("sros2", "", "");
    let dds: u16 = 150 + (std::process::id() % 40) as u16;
    let ks = d.root.join("keystore");
    let made = Command::new("python3")
        .arg(root().join("tests/python/sros2_keystore.py"))
        .arg(&ks)
        .args(["--domain", &dds.to_string()])
        .args([
            "adapter=*;*",
            "operator=rq/faultmon/resetRequest;rr/faultmon/resetReply",
            "intruder=rt/chatter;",
            "--forged",
            "forger=*;*",
        ])
        .output()
        .expect("python3 runs");
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let enclave = |n: &str| ks.join("enclaves").join(n);
    let base = std::fs::read_to_string(root().join("config/examples/differential.toml")).unwrap();
    std::fs::write(
        &d.config_path,
        format!(
            "{base}\n[daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\n\n[ros.adapter]\ndomain_id = {dds}\nrequire_armed = false\nreset = \"sros2\"\nsecurity_enclave = \"{}\"\n",
            d.root.display(),
            d.prefix,
            enclave("adapter").display()
        ),
    )
    .unwrap();
    let _daemon = start_daemon(&d);
    let adapter = start_adapter(&d, &[]);
    std::thread::sleep(Duration::from_secs(1));
    let cfg = d.config();
    let (operator, intruder, forger, none, ros) = std::thread::scope(|s| {
        // The adapter's status over shared memory while the peers run: the newest one.
        let r = s.spawn(|| {
            let mut c =
                faultmon_client::RosStatusClient::open(&cfg).expect("the ROS status service");
            let mut newest = None;
            let mut heard_itself = false;
            let start = std::time::Instant::now();
            while start.elapsed() < Duration::from_secs(11) {
                if let Ok(Some(st)) = c.latest() {
                    heard_itself |= st.flags & faultmon_contract::ros_flag::HEARS_ITSELF != 0;
                    newest = Some(st);
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            (newest, heard_itself)
        });
        let o = s.spawn(|| peer(dds, Some(&enclave("operator")), &[]));
        let i = s.spawn(|| peer(dds, Some(&enclave("intruder")), &[]));
        let f = s.spawn(|| peer(dds, Some(&enclave("forger")), &["--lock-false"]));
        let n = s.spawn(|| peer(dds, None, &["--lock-false"]));
        (
            o.join().unwrap(),
            i.join().unwrap(),
            f.join().unwrap(),
            n.join().unwrap(),
            r.join().unwrap(),
        )
    });
    adapter.signal(rustix::process::Signal::TERM);
    let (_, log) = adapter.wait(Duration::from_secs(10));
    let log = strip_ansi(&log);
    assert!(
        log.contains("DDS Security on"),
        "the adapter did not join with its enclave:\n{log}"
    );
    // Its DDS works under security: it hears its own lock (else it would exit, deaf).
    let (newest, heard_itself) = ros;
    assert!(
        heard_itself,
        "the adapter never heard its own lock: {newest:?}\n{log}"
    );
    // Every peer ran (joined, created its endpoints) but the intruder, whose own DDS refuses it
    // the request writer its permissions do not grant.
    for (who, lines) in [
        ("operator", &operator),
        ("forger", &forger),
        ("no keys", &none),
    ] {
        assert!(
            has(lines, "started").is_some(),
            "{who} did not start: {lines:?}"
        );
    }
    // The granted enclave is heard and answered.
    let reply = has(&operator, "reply").unwrap_or_else(|| {
        panic!("the operator's request was never answered: {operator:?}\n{log}")
    });
    assert_eq!(reply["reply"], false, "{reply}");
    assert!(
        reply["message"]
            .as_str()
            .is_some_and(|m| m.contains("refused")),
        "{reply}"
    );
    // The enclave without the grant: its own DDS refuses the writer (or nobody answers it).
    assert!(
        has(&intruder, "error").is_some() || has(&intruder, "no_reply").is_some(),
        "the intruder was answered: {intruder:?}"
    );
    assert!(has(&intruder, "reply").is_none(), "{intruder:?}");
    // The forged permissions and the participant without keys: never heard.
    for (who, lines) in [("forger", &forger), ("no keys", &none)] {
        assert!(
            has(lines, "reply").is_none(),
            "{who} reached the reset: {lines:?}"
        );
    }
    let callers: std::collections::BTreeSet<&str> = log
        .lines()
        .filter(|l| l.contains("reset over ROS 2 refused"))
        .filter_map(|l| l.split("caller=").nth(1)?.split_whitespace().next())
        .collect();
    assert_eq!(
        callers.len(),
        1,
        "only the operator's requests reach the adapter: {callers:?}\n{log}"
    );
    assert!(
        !log.contains("another participant writes /faultmon/lock"),
        "a lock writer without the grant was matched:\n{log}"
    );
    // The black box's view agrees: the requests counted are the operator's, refused.
    let newest = newest.expect("a ROS status");
    assert!(newest.resets_requested >= 1, "{newest:?}");
    assert_eq!(
        newest.last_reset_outcome,
        faultmon_contract::ros_reset::REFUSED
    );
    assert_eq!(
        callers.iter().next().copied(),
        Some(newest.last_reset_caller_text().as_str())
    );
    eprintln!("sros2: intruder {intruder:?}; forger {forger:?}; no keys {none:?}");
}
