//! The fleet at scale: N simulated robots (publishers only: a zenoh session each, a liveliness
//! token, the state document at 1 Hz and on every change) through one embedded router to one
//! `faultmon-fleet view --json`, on this machine.
//!
//! Prints, for N = 200 and then 1000 (`FAULTMON_FLEET_ROBOTS=200,1000` to choose):
//! state → view latency p50/p99 over every change of a robot's state (the robots flip
//! between OK and FAULT at random, about once per 10 s each), and the router's and the view's
//! CPU (share of one core) and peak memory over the measured window. Then one real sidecar
//! (`faultmon-fleet run` beside a real daemon and the simulated robot): its CPU and memory,
//! which is the per-robot cost on the robot computer.
//!
//! `cargo build --release --workspace && cargo bench -p faultmon-fleet --bench fleet`
//! (about 2 minutes). Figures, not assertions: the machine is shared.

use faultmon_fleet::report::{Report, SCHEMA_ID};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn fleet_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_faultmon-fleet"))
}

fn unix_ms() -> u64 {
    faultmon_fleet::unix_ms()
}

fn cpu_ticks(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = s.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = after.split_whitespace().collect();
    f.get(11).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
        + f.get(12).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
}

fn status_kib(pid: u32, field: &str) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix(field))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(17500)
}

fn report(robot: &str, seq: u64, state: &str) -> Vec<u8> {
    let r = Report {
        schema: SCHEMA_ID.into(),
        robot: robot.into(),
        seq,
        state: state.into(),
        causes: if state == "FAULT" {
            vec!["wheel".into()]
        } else {
            vec![]
        },
        attribution: None,
        wheel: (state == "FAULT").then(|| "front_left".into()),
        epsilon: (state == "FAULT").then_some(-0.1),
        min_probability: Some(0.5),
        since_unix_ms: unix_ms(),
        latched: state == "FAULT",
        resets: 0,
        last_stop_time_s: None,
        config_hash: "fnv1a64:0123456789abcdef".into(),
        tuning: None,
        published_unix_ms: unix_ms(),
    };
    serde_json::to_vec(&r).unwrap_or_default()
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// A small deterministic generator (no dependency for a benchmark's coin flips).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn fleet(n: usize, measure_s: u64) {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    // zenoh's router admits 1000 sessions by default: room for the robots and the view.
    let router_cfg = std::env::temp_dir().join(format!(
        "faultmon-fleet-bench-router-{}.json5",
        std::process::id()
    ));
    let _ = std::fs::write(
        &router_cfg,
        format!(
            "{{ transport: {{ unicast: {{ max_sessions: {} }} }} }}",
            n + 100
        ),
    );
    let router = Kill(
        Command::new(fleet_bin())
            .args(["router", "--listen", &endpoint, "--zenoh-config"])
            .arg(&router_cfg)
            .env("FAULTMON_LOG", "warn")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start the router"),
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut view = Kill(
        Command::new(fleet_bin())
            .args([
                "view",
                "--json",
                "--silent-ms",
                "5000",
                "--connect",
                &endpoint,
            ])
            .env("FAULTMON_LOG", "warn")
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("start the view"),
    );
    // When the view printed each robot's state: (robot, state) → the line's time.
    let seen: Arc<Mutex<Vec<(String, String, u64)>>> = Arc::default();
    let out = view.0.stdout.take().expect("the view's stdout");
    let s = Arc::clone(&seen);
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&line) {
                if let (Some(r), Some(st), Some(at)) = (
                    v["robot"].as_str(),
                    v["shown"].as_str(),
                    v["at_unix_ms"].as_u64(),
                ) {
                    if let Ok(mut s) = s.lock() {
                        s.push((r.to_string(), st.to_string(), at));
                    }
                }
            }
        }
    });
    // The robots: a client session each, as many sidecars would have.
    let t_open = Instant::now();
    let mut robots = Vec::with_capacity(n);
    for i in 0..n {
        let mut c = zenoh::Config::default();
        let set = |c: &mut zenoh::Config, k: &str, v: &str| {
            c.insert_json5(k, v)
                .unwrap_or_else(|e| panic!("zenoh config {k}: {e}"))
        };
        set(&mut c, "mode", "\"client\"");
        set(&mut c, "connect/endpoints", &format!("[\"{endpoint}\"]"));
        set(&mut c, "scouting/multicast/enabled", "false");
        let session = zenoh::open(c).wait().expect("a robot's session");
        let name = format!("bench-{i:04}");
        let publisher = session
            .declare_publisher(format!("faultmon/{name}/state"))
            .wait()
            .expect("publisher");
        let token = session
            .liveliness()
            .declare_token(format!("faultmon/{name}/alive"))
            .wait()
            .expect("token");
        robots.push((name, session, publisher, token, "OK", 0u64));
    }
    let opened_s = t_open.elapsed().as_secs_f64();
    // Warm up: every robot OK once.
    for r in &mut robots {
        r.5 += 1;
        let _ = r.2.put(report(&r.0, r.5, r.4)).wait();
    }
    std::thread::sleep(Duration::from_secs(3));
    let (rpid, vpid) = (router.0.id(), view.0.id());
    let (r0, v0, me0) = (
        cpu_ticks(rpid),
        cpu_ticks(vpid),
        cpu_ticks(std::process::id()),
    );
    let t0 = Instant::now();
    let mut rng = Lcg(42);
    let mut changes: HashMap<(String, String), Vec<u64>> = HashMap::new();
    let mut next_tick = Instant::now();
    let mut ticks = 0u64;
    while t0.elapsed() < Duration::from_secs(measure_s) {
        // 10 times a second: each robot flips with probability 1/100 (about once per 10 s),
        // and a tenth of the robots send their 1 Hz report.
        for (k, r) in robots.iter_mut().enumerate() {
            let flip = rng.next() < 0.01;
            if flip {
                r.4 = if r.4 == "OK" { "FAULT" } else { "OK" };
                changes
                    .entry((r.0.clone(), r.4.to_string()))
                    .or_default()
                    .push(unix_ms());
            }
            if flip || (k as u64 + ticks) % 10 == 0 {
                r.5 += 1;
                let _ = r.2.put(report(&r.0, r.5, r.4)).wait();
            }
        }
        ticks += 1;
        next_tick += Duration::from_millis(100);
        if let Some(d) = next_tick.checked_duration_since(Instant::now()) {
            std::thread::sleep(d);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    let tick = 100.0; // USER_HZ
    let share = |a: u64, b: u64| (b.saturating_sub(a)) as f64 / tick / secs * 100.0;
    let (r1, v1, me1) = (
        cpu_ticks(rpid),
        cpu_ticks(vpid),
        cpu_ticks(std::process::id()),
    );
    std::thread::sleep(Duration::from_secs(2));
    // Latency: each change → the view's first line for that robot in that state after it.
    let lines = seen.lock().map(|s| s.clone()).unwrap_or_default();
    let mut lat = Vec::new();
    let mut missed = 0usize;
    for ((robot, state), times) in &changes {
        for &t in times {
            match lines
                .iter()
                .filter(|(r, s, at)| r == robot && s == state && *at + 5 >= t)
                .map(|(_, _, at)| *at)
                .min()
            {
                Some(at) => lat.push(at.saturating_sub(t) as f64),
                None => missed += 1,
            }
        }
    }
    let total: usize = changes.values().map(Vec::len).sum();
    let (p50, p99) = (percentile(&mut lat, 0.5), percentile(&mut lat, 0.99));
    println!(
        "| {n} | {:.0} | {p50:.0} ms | {p99:.0} ms | {total} ({missed} superseded before shown) | {:.1} % | {} MiB | {:.1} % | {} MiB | {:.1} % | {opened_s:.1} s |",
        (n as f64) * 1.0 + total as f64 / secs,
        share(r0, r1),
        status_kib(rpid, "VmHWM:") / 1024,
        share(v0, v1),
        status_kib(vpid, "VmHWM:") / 1024,
        share(me0, me1),
    );
    drop(robots);
    drop(view);
    drop(router);
}

/// One real sidecar beside a real daemon and the simulated robot: the per-robot cost.
fn sidecar(measure_s: u64) {
    let dir = std::env::temp_dir().join(format!("faultmon-fleet-bench-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let release = fleet_bin().parent().map(PathBuf::from).unwrap_or_default();
    let (daemon_bin, lab_bin) = (release.join("faultmon"), release.join("faultmon-lab"));
    if !daemon_bin.exists() || !lab_bin.exists() {
        println!("(the sidecar's own cost needs `cargo build --release --workspace` first)");
        return;
    }
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let cfg = dir.join("faultmon.toml");
    let _ = std::fs::write(
        &cfg,
        format!(
            "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\nname = \"bench\"\n\
             [daemon]\niceoryx2_root_path = \"{}/iox2/\"\niceoryx2_prefix = \"fmbench{}_\"\n\
             [fleet]\nconnect = [\"{endpoint}\"]\n",
            dir.display(),
            std::process::id()
        ),
    );
    let spawn = |bin: &PathBuf, args: &[&str]| {
        Kill(
            Command::new(bin)
                .args(args)
                .env("FAULTMON_LOG", "warn")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .expect("start"),
        )
    };
    let c = cfg.to_string_lossy().to_string();
    let _router = spawn(&fleet_bin(), &["router", "--listen", &endpoint]);
    let _daemon = spawn(&daemon_bin, &["run", "--config", &c]);
    let _sim = spawn(&lab_bin, &["sim", "--config", &c]);
    std::thread::sleep(Duration::from_secs(1));
    let side = spawn(&fleet_bin(), &["run", "--config", &c]);
    std::thread::sleep(Duration::from_secs(3));
    let pid = side.0.id();
    let a = cpu_ticks(pid);
    let t = Instant::now();
    std::thread::sleep(Duration::from_secs(measure_s));
    let cpu = (cpu_ticks(pid) - a) as f64 / 100.0 / t.elapsed().as_secs_f64() * 100.0;
    println!(
        "one sidecar beside its daemon (100 Hz encoders, 10 Hz poses): {cpu:.2} % of a core, resident {} MiB (peak {} MiB), {} threads",
        status_kib(pid, "VmRSS:") / 1024,
        status_kib(pid, "VmHWM:") / 1024,
        std::fs::read_to_string(format!("/proc/{pid}/status"))
            .unwrap_or_default()
            .lines()
            .find_map(|l| l.strip_prefix("Threads:"))
            .map(|v| v.trim().to_string())
            .unwrap_or_default()
    );
    drop(side);
    let _ = std::fs::remove_dir_all(&dir);
}

fn main() {
    // A socket per session, in the robots' process and in the router (which inherits it).
    if let Ok(l) = rustix::process::getrlimit(rustix::process::Resource::Nofile)
        .maximum
        .ok_or(())
    {
        let _ = rustix::process::setrlimit(
            rustix::process::Resource::Nofile,
            rustix::process::Rlimit {
                current: Some(l),
                maximum: Some(l),
            },
        );
    }
    let sizes: Vec<usize> = std::env::var("FAULTMON_FLEET_ROBOTS")
        .unwrap_or_else(|_| "200,1000".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    println!("| robots | messages/s | state → view p50 | p99 | changes | router CPU | router peak memory | view CPU | view peak memory | the robots' process CPU | sessions opened in |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for n in sizes {
        fleet(n, 30);
    }
    sidecar(20);
}
