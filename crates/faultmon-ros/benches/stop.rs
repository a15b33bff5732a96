//! Every stop, timed: from the lock engaging to the base's first zero command, and to its wheels
//! standing still, p50 and p99 over repeated stops, the stop topic (the documented twist_mux
//! wiring) against the lock alone (no stop input: the base waits for its own 0.5 s command
//! timeout), in the same run.
//!
//! `cargo build --release -p faultmon -p faultmon-ros && cargo bench -p faultmon-ros --bench stop`
//! (needs Python 3 with `cyclonedds==11.0.1`, as the tests do).
//!
//! The closed loop is the tests' independent peer, `tests/python/ros_base_peer.py`: a twist_mux
//! stand-in, a differential base with diff_drive_controller's 0.5 s timeout and 2 m/s², a 10 Hz
//! command source. A stop is any state that disallows motion; here the localization pauses for
//! 1 s every 4 s (the daemon goes STALE, then OK again without a reset), so that one run holds
//! many stops. Each wiring runs twice, alternating, so that a noisy neighbour shows as a
//! disagreement between rounds. Figures, not assertions: the machine is shared.
#![allow(missing_docs)]

use std::io::BufRead;
use std::process::{Child, Command, Stdio};

const SECONDS: &str = "62";

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn pct(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// One wiring: (lock → zero command, lock → wheels still) per stop, in ms.
fn round(
    tag: &str,
    domain: u16,
    lock_only: bool,
    bins: &(std::path::PathBuf, std::path::PathBuf),
) -> (Vec<f64>, Vec<f64>) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let dir =
        std::env::temp_dir().join(format!("faultmon-stop-bench-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base =
        std::fs::read_to_string(format!("{root}/config/examples/differential.toml")).unwrap();
    let cfg = dir.join("faultmon.toml");
    std::fs::write(
        &cfg,
        format!(
            "{base}\n[daemon]\niceoryx2_root_path = \"{}/iox2/\"\niceoryx2_prefix = \"stb{}{tag}_\"\n\n[ros.adapter]\ndomain_id = {domain}\nservice_mapping = \"cyclone\"\nrequire_armed = {}\n",
            dir.display(),
            std::process::id(),
            !lock_only
        ),
    )
    .unwrap();
    let quiet = |c: &mut Command| {
        c.env("FAULTMON_LOG", "warn").stderr(Stdio::null());
    };
    let mut d = Command::new(&bins.0);
    d.args(["run", "--config", cfg.to_str().unwrap()]);
    quiet(&mut d);
    let _daemon = Kill(d.spawn().unwrap());
    let mut a = Command::new(&bins.1);
    a.args(["--config", cfg.to_str().unwrap()]);
    quiet(&mut a);
    let _adapter = Kill(a.spawn().unwrap());
    let mut p = Command::new("python3");
    p.arg(format!("{root}/tests/python/ros_base_peer.py"))
        .args(["--domain", &domain.to_string(), "--duration", SECONDS])
        .args(["--pose-gaps", "4:1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit());
    if lock_only {
        p.arg("--no-stop-input");
    }
    let mut peer = Kill(p.spawn().unwrap());
    let out = peer.0.stdout.take().unwrap();
    let (mut zero, mut still) = (Vec::new(), Vec::new());
    let mut lock_at: Option<f64> = None;
    let mut zero_seen = false;
    for line in std::io::BufReader::new(out).lines().map_while(Result::ok) {
        let Ok(j) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        let t = j["t"].as_f64().unwrap_or(f64::NAN);
        if j.get("done").is_some() {
            break;
        }
        match j.get("lock").and_then(|v| v.as_bool()) {
            Some(true) if t > 2.0 => {
                lock_at = Some(t);
                zero_seen = false;
            }
            Some(false) => lock_at = None,
            _ => {}
        }
        let Some(l) = lock_at else { continue };
        if !zero_seen && (j.get("base_cmd_zero").is_some() || j.get("base_timeout").is_some()) {
            zero_seen = true;
            zero.push((t - l) * 1e3);
        }
        if j.get("still").is_some() {
            if let Some(s) = j["stamp"].as_f64() {
                still.push((s - l) * 1e3);
            }
            lock_at = None;
        }
    }
    (zero, still)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--list" || a == "--test") {
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let release = exe.parent().and_then(|p| p.parent()).unwrap().to_path_buf();
    let bins = (release.join("faultmon"), release.join("faultmon-ros"));
    for b in [&bins.0, &bins.1] {
        if !b.exists() {
            eprintln!(
                "{} missing: cargo build --release -p faultmon -p faultmon-ros first",
                b.display()
            );
            std::process::exit(2);
        }
    }
    let py = Command::new("python3")
        .args(["-c", "import cyclonedds.domain"])
        .status();
    if !py.is_ok_and(|s| s.success()) {
        eprintln!("python3 with cyclonedds==11.0.1 is needed (the tests' peer)");
        std::process::exit(2);
    }
    println!("lock engaged → base's first zero command / wheels still (ms), a stop every 4 s for {SECONDS} s per round");
    println!("| round | wiring | stops | zero p50 | zero p99 | still p50 | still p99 |");
    println!("|---|---|---|---|---|---|---|");
    let domain = 200 + (std::process::id() % 20) as u16;
    for r in 1..=2 {
        for (name, lock_only) in [("stop topic + lock", false), ("lock alone", true)] {
            let (mut z, mut s) = round(
                &format!("{r}{}", u8::from(lock_only)),
                domain,
                lock_only,
                &bins,
            );
            println!(
                "| {r} | {name} | {} | {:.0} | {:.0} | {:.0} | {:.0} |",
                z.len(),
                pct(&mut z, 0.5),
                pct(&mut z, 0.99),
                pct(&mut s, 0.5),
                pct(&mut s, 0.99)
            );
        }
    }
}
