//! End-to-end performance of faultmon, against a baseline measured in the same run:
//! `cargo bench --bench e2e` (or `-- --quick` for a smoke run). Prints one table.
//!
//! 1. baseline: the raw iceoryx2 hop between two processes with the daemon's wake-up mechanism
//!    (publisher → notify → subscriber blocked in a WaitSet), 64-byte payload, at the product
//!    path's input rate;
//! 2. product: this process publishes encoder and pose samples at that rate → `faultmon run` →
//!    a consumer process; latency from a sample's publication to the receipt of the SafetyState
//!    that takes it into account — every sample sent, each credited to the first state whose
//!    `input_stamp_ns` (the newest stamp its evaluation processed) reaches it, so samples that
//!    arrived in one wake-up are all measured (and counted as batched); the daemon's own
//!    published figures (telemetry) are checked against the bench's leg 1;
//!    then the same two rows in the daemon's busy-poll mode (`daemon.busy_poll = true`: the
//!    daemon spins, the raw hop's receiver spins; the consumer stays in a WaitSet);
//! 3. core cost per sample, in process;
//! 4. idle cost of the daemon at 100 Hz encoders / 20 Hz poses: CPU share from /proc, resident memory;
//! 5. the highest encoder rate sustained without loss (seq gaps counted by the daemon; the
//!    daemon's `input_buffer` is 65536 here, `FAULTMON_BENCH_BUFFER` overrides it), and the
//!    core's resident memory after 10 thousand and 10 million observations.

#[path = "support/peer.rs"]
mod peer;
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self as shm, input_limits, Publishers, Sender};
use faultmon_config::Config;
use faultmon_contract::{counter, EncoderSample, PoseSample};
use peer::{Hop64, HOP_LIMITS};
use std::io::BufRead;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

struct Opts {
    samples: usize,
    rate: f64,
    idle_s: f64,
    scale_s: f64,
    big_obs: u64,
}

/// The library's kill-on-drop child (SIGTERM, then SIGKILL).
use faultmon_lab::supervise::Child as Kill;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_faultmon")
}

/// Starts a `bench-peer` collecting `count` latencies of samples sent at `rate` per second.
fn peer(
    cfg: &str,
    mode: &str,
    service: &str,
    count: usize,
    rate: f64,
    states: Option<&std::path::Path>,
) -> (
    Kill,
    std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
) {
    let mut cmd = Command::new(std::env::current_exe().expect("the bench's own path"));
    if let Some(p) = states {
        cmd.arg("--states").arg(p);
    }
    let mut c = cmd
        .args([
            "--peer",
            "--config",
            cfg,
            "--mode",
            mode,
            "--service",
            service,
            "--count",
            &count.to_string(),
            // Samples that never arrive must not hold the run: the expected time and a margin.
            "--timeout-s",
            &(count as f64 / rate * 1.5 + 20.0).to_string(),
        ])
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stdout(Stdio::piped())
        .spawn()
        .expect("start bench-peer");
    let out = c.stdout.take().expect("stdout");
    let mut lines = std::io::BufReader::new(out).lines();
    let first = lines.next().and_then(Result::ok).unwrap_or_default();
    assert_eq!(first, "READY", "bench-peer did not start");
    (Kill(c), lines)
}

/// The peer's `LATENCY` figures, and its `LEG1`/`LEG2` figures when it printed them (all zero
/// otherwise).
fn latency_line(
    lines: &mut std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
) -> [[u64; 5]; 3] {
    let mut out = [[0; 5]; 3];
    for l in lines.map_while(Result::ok) {
        let (slot, rest) = if let Some(r) = l.strip_prefix("LEG1 ") {
            (1, r)
        } else if let Some(r) = l.strip_prefix("LEG2 ") {
            (2, r)
        } else if let Some(r) = l.strip_prefix("LATENCY ") {
            (0, r)
        } else {
            continue;
        };
        let v: Vec<u64> = rest
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if v.len() == 5 {
            out[slot] = [v[0], v[1], v[2], v[3], v[4]];
        }
        if slot == 0 {
            break;
        }
    }
    out
}

/// Waits for the k-th period by sleeping only: on a 2-core machine a publisher that spins
/// competes for a core with the daemon and the consumer it is measuring. The publish stamp is
/// taken after the wait, so the sleep's overshoot is no part of any latency.
fn pace(t0: u64, k: u64, period_ns: u64) {
    let target = t0 + k * period_ns;
    let now = monotonic_ns();
    if target > now {
        std::thread::sleep(Duration::from_nanos(target - now));
    }
}

/// Waits for the k-th period, spinning for the last 200 µs: the throughput runs need the rate
/// more than a quiet core.
fn pace_spin(t0: u64, k: u64, period_ns: u64) {
    let target = t0 + k * period_ns;
    loop {
        let now = monotonic_ns();
        if now >= target {
            return;
        }
        let left = target - now;
        if left > 200_000 {
            std::thread::sleep(Duration::from_nanos(left - 100_000));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// A robot driving straight ahead at 0.3 m/s: wheel angles and pose at time t (s).
fn straight(t: f64) -> ([f64; 8], f64) {
    let rate = 0.3 * std::f64::consts::FRAC_1_SQRT_2 / 0.1;
    let s = [-1.0, 1.0, -1.0, 1.0];
    let mut a = [0.0; 8];
    for i in 0..4 {
        a[i] = s[i] * rate * t;
    }
    (a, 0.3 * t)
}

struct Inputs {
    enc: Sender<EncoderSample>,
    pose: Sender<PoseSample>,
    t_start: u64,
    k: u64,
    kp: u64,
    /// The stamp of every sample sent (encoders and poses), when recording.
    sent: Vec<u64>,
}

impl Inputs {
    fn new(
        node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
        cfg: &Config,
    ) -> Inputs {
        let limits = input_limits(cfg.daemon.input_buffer);
        Inputs {
            enc: Sender::open(
                node,
                &cfg.daemon.domain.encoder_service,
                None,
                limits,
                Publishers::Shared,
            )
            .expect("encoder sender"),
            pose: Sender::open(
                node,
                &cfg.daemon.domain.pose_service,
                None,
                limits,
                Publishers::Shared,
            )
            .expect("pose sender"),
            t_start: monotonic_ns(),
            k: 0,
            kp: 0,
            sent: Vec::new(),
        }
    }

    /// One encoder sample stamped now; every `pose_every`-th also a pose stamped now.
    fn send(&mut self, pose_every: u64) {
        let now = monotonic_ns();
        let t = (now - self.t_start) as f64 * 1e-9;
        let (a, x) = straight(t);
        self.k += 1;
        if self.sent.capacity() > self.sent.len() {
            self.sent.push(now);
        }
        let _ = self.enc.send(EncoderSample {
            stamp_ns: now,
            seq: self.k,
            wheel_count: 4,
            _reserved: 0,
            position_rad: a,
        });
        if self.k % pose_every == 0 {
            self.kp += 1;
            if self.sent.capacity() > self.sent.len() {
                self.sent.push(now);
            }
            let _ = self.pose.send(PoseSample {
                stamp_ns: now,
                seq: self.kp,
                x_m: x,
                y_m: 0.0,
                theta_rad: 0.0,
                flags: 0,
                _reserved: 0,
            });
        }
    }
}

fn proc_cpu_ticks(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    let after = s.rsplit_once(')').map_or("", |x| x.1);
    let f: Vec<&str> = after.split_whitespace().collect();
    // Fields after the command: state is index 0; utime is field 14 overall → index 11 here.
    f.get(11).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
        + f.get(12).and_then(|v| v.parse::<u64>().ok()).unwrap_or(0)
}

fn rss_kib(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0)
}

fn start_daemon(cfg_path: &str) -> Kill {
    let c = Command::new(bin())
        .args(["run", "--config", cfg_path])
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .env("FAULTMON_LOG", "warn")
        .stderr(Stdio::null())
        .spawn()
        .expect("start daemon");
    std::thread::sleep(Duration::from_millis(300));
    Kill(c)
}

fn us(ns: u64) -> f64 {
    ns as f64 / 1000.0
}

/// The raw hop: this process publishes 64-byte samples at `period`, a `bench-peer` in `mode`
/// (`hop`: blocked in a WaitSet; `hop-busy`: spinning) stamps their arrival.
fn measure_hop(
    cfg_s: &str,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    mode: &str,
    service: &str,
    o: &Opts,
    period: u64,
) -> [u64; 5] {
    let (_p, mut lines) = peer(cfg_s, mode, service, o.samples, o.rate, None);
    let hop: Sender<Hop64> =
        Sender::open(node, service, None, HOP_LIMITS, Publishers::Shared).expect("hop sender");
    for _ in 0..200 {
        let _ = hop.send(Hop64 {
            stamp_ns: 0,
            seq: 0,
            pad: [0; 6],
        });
        std::thread::sleep(Duration::from_millis(1));
    }
    let t0 = monotonic_ns();
    for k in 0..o.samples as u64 + 100 {
        pace(t0, k, period);
        let _ = hop.send(Hop64 {
            stamp_ns: monotonic_ns(),
            seq: k,
            pad: [0; 6],
        });
    }
    latency_line(&mut lines)[0]
}

/// What the product path measured, every sample credited to the first SafetyState covering it.
struct Product {
    /// Publication → receipt of that state: n, p50, p99, p99.9, max (ns).
    total: [u64; 5],
    /// Publication → the daemon's wake-up (the state's own stamp).
    leg1: [u64; 5],
    /// The daemon's wake-up → receipt.
    leg2: [u64; 5],
    /// Samples that shared their state with another sample.
    batched: usize,
    /// Samples sent after the consumer stopped (no state covers them).
    uncredited: usize,
    /// The per-state measure of the earlier benches (only the input a state names).
    per_state: [u64; 5],
    /// What the daemon published about itself at the end.
    telemetry: Option<faultmon_contract::Telemetry>,
}

fn five(v: Vec<u64>) -> [u64; 5] {
    let (n, a, b, c, d) = peer::percentiles(v);
    [n as u64, a, b, c, d]
}

/// Credits each sent stamp (ascending) to the first received state (in receipt order) whose
/// `input_stamp_ns`, or an earlier state's, reaches it: the state whose evaluation included it.
fn credit(sent: &[u64], states: &[(u64, u64, u64)]) -> ([Vec<u64>; 3], usize, usize) {
    let mut out = [Vec::new(), Vec::new(), Vec::new()];
    let (mut batched, mut uncredited) = (0, 0);
    let mut j = 0;
    let mut covered = 0u64;
    let mut per_state = 0usize;
    for &t in sent {
        while j < states.len() && covered.max(states[j].0) < t {
            covered = covered.max(states[j].0);
            j += 1;
            per_state = 0;
        }
        let Some(&(input, stamp, received)) = states.get(j) else {
            uncredited += 1;
            continue;
        };
        covered = covered.max(input);
        per_state += 1;
        if per_state == 2 {
            batched += 2;
        } else if per_state > 2 {
            batched += 1;
        }
        out[0].push(received.saturating_sub(t));
        out[1].push(stamp.saturating_sub(t));
        out[2].push(received.saturating_sub(stamp));
    }
    (out, batched, uncredited)
}

/// The product path: this process publishes encoders at `period` (a pose every tenth) → a
/// `faultmon run` with the config at `cfg_s` → a `bench-peer` consumer in a WaitSet.
/// The recorder's A/B: on, off, on after the first (off) product run.
struct RecorderAb {
    on: [Product; 2],
    off2: Product,
    files: usize,
}

#[allow(clippy::too_many_arguments)]
fn recorder_ab(
    cfg_s: &str,
    cfg_rec_s: &str,
    cfg: &Config,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    o: &Opts,
    period: u64,
    _off1: [u64; 5],
) -> RecorderAb {
    let on1 = measure_product(cfg_rec_s, cfg, node, o, period);
    let off2 = measure_product(cfg_s, cfg, node, o, period);
    let on2 = measure_product(cfg_rec_s, cfg, node, o, period);
    let dir = std::path::Path::new(cfg_rec_s)
        .parent()
        .map(|d| d.join("recordings"));
    let files = dir
        .and_then(|d| std::fs::read_dir(d).ok())
        .map_or(0, |rd| rd.count());
    RecorderAb {
        on: [on1, on2],
        off2,
        files,
    }
}

/// The recorder's cost: the product path's ratios to the hop, off against on, each the mean of
/// two interleaved runs.
fn recorder_line(ab: &RecorderAb, off1: [u64; 5], base: &[u64; 5], base2: &[u64; 5]) -> String {
    let hop = |i: usize| (base[i] + base2[i]) as f64 / 2.0;
    let mean = |a: u64, b: u64| (a + b) as f64 / 2.0;
    let off = |i: usize| mean(off1[i], ab.off2.total[i]) / hop(i).max(1.0);
    let on = |i: usize| mean(ab.on[0].total[i], ab.on[1].total[i]) / hop(i).max(1.0);
    format!(
        "flight recorder (mean of two interleaved runs each, over the mean hop): product / hop p50 {:.2} off, {:.2} on ({:+.1} %); p99 {:.2} off, {:.2} on ({:+.1} %) (target: no worse than +5 %); runs p99 off {:.1}, {:.1} / on {:.1}, {:.1} µs; {} recordings written (the STALE at each run's end)",
        off(1),
        on(1),
        100.0 * (on(1) / off(1) - 1.0),
        off(2),
        on(2),
        100.0 * (on(2) / off(2) - 1.0),
        us(off1[2]),
        us(ab.off2.total[2]),
        us(ab.on[0].total[2]),
        us(ab.on[1].total[2]),
        ab.files
    )
}

fn measure_product(
    cfg_s: &str,
    cfg: &Config,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    o: &Opts,
    period: u64,
) -> Product {
    measure_path(cfg_s, cfg, node, o, period, start_daemon(cfg_s))
}

/// The pass-through relay in the daemon's place (`peer::relay`).
fn start_relay(cfg_path: &str, secs: f64) -> Kill {
    let c = Command::new(std::env::current_exe().expect("the bench's own path"))
        .args([
            "--peer",
            "--config",
            cfg_path,
            "--mode",
            "relay",
            "--service",
            "-",
        ])
        .args(["--count", "0", "--timeout-s", &format!("{secs}")])
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stderr(Stdio::null())
        .spawn()
        .expect("start relay");
    std::thread::sleep(Duration::from_millis(300));
    Kill(c)
}

/// Inputs → the process `_far` runs (the daemon or the relay) → a consumer.
fn measure_path(
    cfg_s: &str,
    cfg: &Config,
    node: &iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    o: &Opts,
    period: u64,
    _far: Kill,
) -> Product {
    let states_path = std::env::temp_dir().join(format!(
        "faultmon-bench-states-{}-{}",
        std::process::id(),
        monotonic_ns()
    ));
    let (_q, mut lines) = peer(
        cfg_s,
        "safety",
        &cfg.daemon.domain.safety_service(),
        // Batches make fewer states than samples: the peer stops when they stop coming.
        o.samples * 3,
        o.rate,
        Some(&states_path),
    );
    let mut inputs = Inputs::new(node, cfg);
    let n = (o.samples as u64 * 11 / 10) + 200;
    inputs.sent = Vec::with_capacity(n as usize * 2);
    let t0 = monotonic_ns();
    for k in 0..n {
        pace(t0, k, period);
        inputs.send(10);
    }
    // The daemon's own figures once every sample is in (a status interval later).
    std::thread::sleep(Duration::from_millis(300));
    let telemetry = faultmon_client::TelemetryClient::open(cfg)
        .ok()
        .and_then(|mut t| {
            std::thread::sleep(Duration::from_millis(250));
            t.latest().ok().flatten()
        });
    let per_state = latency_line(&mut lines)[0];
    let states: Vec<(u64, u64, u64)> = std::fs::read_to_string(&states_path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let v: Vec<u64> = l
                .split_whitespace()
                .filter_map(|x| x.parse().ok())
                .collect();
            (v.len() == 3).then(|| (v[0], v[1], v[2]))
        })
        .collect();
    let _ = std::fs::remove_file(&states_path);
    let ([total, leg1, leg2], batched, uncredited) = credit(&inputs.sent, &states);
    Product {
        total: five(total),
        leg1: five(leg1),
        leg2: five(leg2),
        batched,
        uncredited,
        per_state,
        telemetry,
    }
}

/// What every measurement shares: the options, the three configs (WaitSet, busy-poll, with the
/// flight recorder) and a node on their domain.
struct Bench {
    o: Opts,
    dir: std::path::PathBuf,
    cfg_s: String,
    cfg_busy_s: String,
    cfg_rec_s: String,
    cfg: Config,
    node: iceoryx2::node::Node<iceoryx2::service::ipc::Service>,
    period: u64,
}

impl Bench {
    fn new(quick: bool) -> Bench {
        let mut o = if quick {
            Opts {
                samples: 2_000,
                rate: 1000.0,
                idle_s: 5.0,
                scale_s: 2.0,
                big_obs: 200_000,
            }
        } else {
            Opts {
                samples: 100_000,
                rate: 1000.0,
                idle_s: 60.0,
                scale_s: 30.0,
                big_obs: 10_000_000,
            }
        };
        if let Some(n) = std::env::var("FAULTMON_BENCH_SAMPLES")
            .ok()
            .and_then(|v| v.parse().ok())
        {
            o.samples = n;
        }
        let dir = std::env::temp_dir().join(format!("faultmon-bench-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let cfg_path = dir.join("faultmon.toml");
        let cfg_busy_path = dir.join("faultmon-busy.toml");
        let cfg_rec_path = dir.join("faultmon-recorder.toml");
        let recorder = format!(
            "[recorder]\nenabled = true\ndirectory = \"{}/recordings\"\n",
            dir.display()
        );
        let buffer = std::env::var("FAULTMON_BENCH_BUFFER")
            .ok()
            .and_then(|v| v.parse::<usize>().ok())
            .unwrap_or(65536);
        for (path, busy, extra) in [
            (&cfg_path, false, ""),
            (&cfg_busy_path, true, ""),
            (&cfg_rec_path, false, recorder.as_str()),
        ] {
            std::fs::write(
                path,
                format!(
                    "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n[daemon]\niceoryx2_root_path = \"{}/iox2/\"\niceoryx2_prefix = \"fmbench{}_\"\ninput_buffer = {buffer}\nbusy_poll = {busy}\n{extra}",
                    dir.display(),
                    std::process::id(),
                ),
            )
            .expect("write config");
        }
        let path = |p: &std::path::Path| p.to_str().expect("utf-8 path").to_string();
        let cfg = Config::from_file(&cfg_path).expect("bench config");
        let domain = faultmon_config::ipc::domain_config(&cfg.daemon).expect("domain");
        let node = shm::node(&domain, "faultmon-bench").expect("node");
        let period = (1e9 / o.rate) as u64;
        Bench {
            o,
            cfg_s: path(&cfg_path),
            cfg_busy_s: path(&cfg_busy_path),
            cfg_rec_s: path(&cfg_rec_path),
            dir,
            cfg,
            node,
            period,
        }
    }
}

impl Drop for Bench {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--peer") {
        if let Err(e) = peer::main_from_args(&args) {
            eprintln!("{e}");
            std::process::exit(1);
        }
        return;
    }
    let flag = |f: &str| args.iter().any(|a| a == f);
    let quick = flag("--quick");
    let b = Bench::new(quick);
    if flag("--relay-vs-daemon") {
        relay_vs_daemon(&b);
        return;
    }
    if flag("--recorder-only") {
        recorder_only(&b);
        return;
    }
    let mut rows: Vec<String> = Vec::new();
    if !flag("--throughput-only") {
        latency_rows(&b, &mut rows);
        rows.push(core_cost_row(&b.cfg));
        rows.push(idle_row(&b));
    }
    throughput_rows(&b, &mut rows);
    rows.push(core_memory_row(&b.cfg, b.o.big_obs));
    println!(
        "\n## faultmon e2e benchmark{}\n",
        if quick { " (quick)" } else { "" }
    );
    for r in rows {
        println!("{r}");
    }
}

/// The daemon's own cost: the same path through a pass-through relay and through the daemon,
/// interleaved twice (relay, daemon, relay, daemon), every sample credited.
fn relay_vs_daemon(b: &Bench) {
    let (o, cfg_s, cfg, node, period) = (&b.o, &b.cfg_s, &b.cfg, &b.node, b.period);
    let secs = o.samples as f64 / o.rate * 1.3 + 30.0;
    let mut rows = Vec::new();
    for round in 0..2 {
        let r = measure_path(cfg_s, cfg, node, o, period, start_relay(cfg_s, secs));
        let d = measure_product(cfg_s, cfg, node, o, period);
        rows.push((round, r.total, d.total, d.telemetry));
    }
    println!("| round | relay p50 / p99 / p99.9 (µs) | daemon p50 / p99 / p99.9 (µs) | daemon / relay p50 | p99 | daemon's processing p50 / p99 (µs) |");
    println!("|---|---|---|---|---|---|");
    for (round, r, d, t) in rows {
        let proc = t.map_or("-".to_string(), |t| {
            format!("{:.1} / {:.1}", us(t.latency_p50_ns), us(t.latency_p99_ns))
        });
        println!(
            "| {} | {:.1} / {:.1} / {:.1} | {:.1} / {:.1} / {:.1} | {:.2} | {:.2} | {proc} |",
            round + 1,
            us(r[1]),
            us(r[2]),
            us(r[3]),
            us(d[1]),
            us(d[2]),
            us(d[3]),
            d[1] as f64 / r[1].max(1) as f64,
            d[2] as f64 / r[2].max(1) as f64,
        );
    }
}

/// The flight recorder's cost alone: the product path with it off and on, between two baseline
/// hops.
fn recorder_only(b: &Bench) {
    let (o, cfg_s, cfg_rec_s, cfg, node, period) =
        (&b.o, &b.cfg_s, &b.cfg_rec_s, &b.cfg, &b.node, b.period);
    let base = measure_hop(cfg_s, node, "hop", "bench/hop", o, period);
    let off1 = measure_product(cfg_s, cfg, node, o, period);
    let ab = recorder_ab(cfg_s, cfg_rec_s, cfg, node, o, period, off1.total);
    let base2 = measure_hop(cfg_s, node, "hop", "bench/hop2", o, period);
    println!("{}", recorder_line(&ab, off1.total, &base, &base2));
}

/// The baseline hop (1) and the product path (2) — WaitSet wake-ups, the flight recorder on
/// and off, then the busy-poll mode — with the ratios against the baselines.
fn latency_rows(b: &Bench, rows: &mut Vec<String>) {
    let (o, cfg_s, cfg_busy_s, cfg_rec_s, cfg, node, period) = (
        &b.o,
        &b.cfg_s,
        &b.cfg_busy_s,
        &b.cfg_rec_s,
        &b.cfg,
        &b.node,
        b.period,
    );
    let base = measure_hop(cfg_s, node, "hop", "bench/hop", o, period);
    let product = measure_product(cfg_s, cfg, node, o, period);
    let (prod, leg1, leg2) = (product.total, product.leg1, product.leg2);
    // The same path with the flight recorder on (rings, verdict tap, the recorder service),
    // interleaved with a second run with it off (p99 moves by tens of percent from run to
    // run on a shared machine), then the baseline hop again.
    let ab = recorder_ab(cfg_s, cfg_rec_s, cfg, node, o, period, product.total);
    let recorded = &ab.on[0];
    let base_again = measure_hop(cfg_s, node, "hop", "bench/hop2", o, period);
    let base_busy = measure_hop(cfg_s, node, "hop-busy", "bench/hop-busy", o, period);
    let busy = measure_product(cfg_busy_s, cfg, node, o, period);
    let (prod_busy, leg1_busy, leg2_busy) = (busy.total, busy.leg1, busy.leg2);

    let fmt = |name: &str, v: &[u64; 5]| {
        format!(
            "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} |",
            v[0],
            us(v[1]),
            us(v[2]),
            us(v[3]),
            us(v[4])
        )
    };
    rows.push(format!("latency, one way, µs, {:.0} Hz inputs:\n\n| path | samples | p50 | p99 | p99.9 | max |\n|---|---|---|---|---|---|", o.rate));
    rows.push(fmt(
        "baseline: raw iceoryx2 hop + notify → WaitSet, 64 B",
        &base,
    ));
    rows.push(fmt("product: publisher → faultmon run → consumer", &prod));
    rows.push(fmt(
        "  leg 1: publisher → the daemon's publication (its own stamp)",
        &leg1,
    ));
    rows.push(fmt("  leg 2: the daemon's publication → consumer", &leg2));
    rows.push(fmt(
        "product with the flight recorder on ([recorder] enabled)",
        &recorded.total,
    ));
    rows.push(fmt("product, recorder off, second run", &ab.off2.total));
    rows.push(fmt("product, recorder on, second run", &ab.on[1].total));
    rows.push(fmt("baseline again, after it", &base_again));
    rows.push(fmt(
        "busy-poll baseline: raw iceoryx2 hop, receiver spinning, 64 B",
        &base_busy,
    ));
    rows.push(fmt(
        "busy-poll product: publisher → faultmon run (busy_poll) → consumer in a WaitSet",
        &prod_busy,
    ));
    rows.push(fmt("  leg 1 (busy-poll)", &leg1_busy));
    rows.push(fmt("  leg 2 (busy-poll)", &leg2_busy));
    rows.push(fmt(
        "  earlier measure: only the input a state names (WaitSet)",
        &product.per_state,
    ));
    for (name, p) in [("WaitSet", &product), ("busy-poll", &busy)] {
        rows.push(format!(
            "\n{name}: every sample credited to the first state covering it; {} of {} shared their state with another sample (batched), {} sent after the consumer stopped",
            p.batched, p.total[0] as usize + p.uncredited, p.uncredited
        ));
        match &p.telemetry {
            Some(t) => {
                // The daemon's input age is leg 1 (to its wake-up) plus its processing.
                let want50 = p.leg1[1] + t.latency_p50_ns;
                let want99 = p.leg1[2] + t.latency_p99_ns;
                rows.push(format!(
                    "{name}: the daemon's published figures over {} inputs: processing p50 {:.1} / p99 {:.1} / max {:.1} µs; input age p50 {:.1} / p99 {:.1} µs against the bench's leg 1 + processing {:.1} / {:.1} µs (ratio {:.2} / {:.2}; the histogram's resolution is 12.5 %); {} batched, {:.0} wake-ups/s at the end",
                    t.latency_count,
                    us(t.latency_p50_ns),
                    us(t.latency_p99_ns),
                    us(t.latency_max_ns),
                    us(t.input_age_p50_ns),
                    us(t.input_age_p99_ns),
                    us(want50),
                    us(want99),
                    t.input_age_p50_ns as f64 / (want50 as f64).max(1.0),
                    t.input_age_p99_ns as f64 / (want99 as f64).max(1.0),
                    t.batched_inputs,
                    t.wakeups_per_s
                ));
            }
            None => rows.push(format!("{name}: no telemetry from the daemon")),
        }
    }
    let ratio = |a: u64, b: u64| a as f64 / (b as f64).max(1.0);
    rows.push(format!(
        "\nproduct / (2 × baseline): p50 {:.2} (target ≤ 1.5), p99 {:.2} (target ≤ 2.0)",
        ratio(prod[1], 2 * base[1]),
        ratio(prod[2], 2 * base[2])
    ));
    rows.push(recorder_line(&ab, prod, &base, &base_again));
    rows.push(format!(
        "busy-poll product / (busy hop + WaitSet hop), its ideal: p50 {:.2}, p99 {:.2}; busy-poll product / product: p50 {:.2}, p99 {:.2}",
        ratio(prod_busy[1], base_busy[1] + base[1]),
        ratio(prod_busy[2], base_busy[2] + base[2]),
        ratio(prod_busy[1], prod[1]),
        ratio(prod_busy[2], prod[2])
    ));
}

/// Encoder sample `k` of a straight drive at 100 Hz into `m`, and a pose with every
/// `pose_every`-th (the verdicts are dropped).
fn drive_straight(m: &mut faultmon_core::monitor::Monitor, k: u64, pose_every: u64) {
    let mut sink = |_: &faultmon_core::monitor::Verdict| {};
    let (a, x) = straight(k as f64 * 0.01);
    let _ = m.push_encoder(
        &faultmon_core::align::EncoderSample {
            stamp_ns: k * 10_000_000,
            seq: k,
            position_rad: &a[..4],
        },
        &mut sink,
    );
    if k % pose_every == 0 {
        let p = faultmon_core::align::PoseSample {
            stamp_ns: k * 10_000_000,
            seq: k / pose_every,
            x_m: x,
            y_m: 0.0,
            theta_rad: 0.0,
            discontinuity: false,
        };
        let _ = m.push_pose(&p, &mut sink);
    }
}

/// 3. The core's cost per input sample, in process, on the same drive shape.
fn core_cost_row(cfg: &Config) -> String {
    let mut m = faultmon_core::monitor::Monitor::new(cfg);
    let n_core = 200_000u64;
    let t = Instant::now();
    for k in 1..=n_core {
        drive_straight(&mut m, k, 10);
    }
    let ns = t.elapsed().as_nanos() as f64 / (n_core + n_core / 10) as f64;
    format!(
        "\ncore cost: {ns:.0} ns per input sample (alignment + all four detectors; target ≤ 200)"
    )
}

/// 4. The daemon's cost at 100 Hz encoders / 20 Hz poses: CPU share and resident memory.
fn idle_row(b: &Bench) -> String {
    let (o, cfg_s, cfg, node) = (&b.o, &b.cfg_s, &b.cfg, &b.node);
    let daemon = start_daemon(cfg_s);
    let pid = daemon.0.id();
    let mut inputs = Inputs::new(node, cfg);
    let ticks0 = proc_cpu_ticks(pid);
    let rss0 = rss_kib(pid);
    let t0 = monotonic_ns();
    let steps = (o.idle_s * 100.0) as u64;
    for k in 0..steps {
        pace(t0, k, 10_000_000);
        inputs.send(5);
    }
    let cpu = (proc_cpu_ticks(pid) - ticks0) as f64
        / rustix::param::clock_ticks_per_second() as f64
        / o.idle_s;
    let rss1 = rss_kib(pid);
    let row = format!(
    "idle: daemon CPU {:.2} % of one core at 100 Hz encoders / 20 Hz poses over {:.0} s (target ≤ 1 %); resident {} KiB at start, {} KiB after (target ≤ 16 MiB)",
    cpu * 100.0,
    o.idle_s,
    rss0,
    rss1
);
    drop(inputs);
    drop(daemon);
    row
}

/// 5. Sustained throughput: the highest of these rates without loss.
fn throughput_rows(b: &Bench, rows: &mut Vec<String>) {
    let (o, cfg_s, cfg, node) = (&b.o, &b.cfg_s, &b.cfg, &b.node);
    let mut best = 0.0;
    for rate in [10_000.0, 50_000.0, 100_000.0, 200_000.0] {
        let daemon = start_daemon(cfg_s);
        let pid = daemon.0.id();
        let mut status = faultmon_client::StatusClient::open(cfg).expect("status");
        let mut inputs = Inputs::new(node, cfg);
        let per = (1e9 / rate) as u64;
        let ticks0 = proc_cpu_ticks(pid);
        let t0 = monotonic_ns();
        let total = (rate * o.scale_s) as u64;
        let poses_every = (rate / 100.0) as u64;
        for k in 0..total {
            // Pace in batches of 100 µs so that sleeping does not dominate at high rates.
            if k % 16 == 0 {
                pace_spin(t0, k, per);
            }
            inputs.send(poses_every);
        }
        let sent = inputs.k;
        let elapsed = (monotonic_ns() - t0) as f64 * 1e-9;
        let behind = elapsed > o.scale_s * 1.1;
        let cpu = (proc_cpu_ticks(pid) - ticks0) as f64
            / rustix::param::clock_ticks_per_second() as f64
            / elapsed;
        std::thread::sleep(Duration::from_millis(300));
        let st = std::iter::from_fn(|| status.latest().ok().flatten())
            .take(1)
            .next();
        std::thread::sleep(Duration::from_millis(200));
        let st = status.latest().ok().flatten().or(st);
        let (acc, lost) = st.map_or((0, u64::MAX), |s| {
            (
                s.counters[counter::ENCODER_ACCEPTED],
                s.counters[counter::ENCODER_LOST],
            )
        });
        let rss = rss_kib(pid);
        rows.push(format!(
            "throughput {rate:>7.0}/s for {:.0} s: sent {sent}, accepted {acc}, lost {lost}{}; daemon CPU {:.0} % of a core, resident {rss} KiB",
            o.scale_s,
            if behind { " (publisher could not keep the rate)" } else { "" },
            cpu * 100.0
        ));
        drop(inputs);
        drop(daemon);
        if lost == 0 && acc == sent && !behind {
            best = rate;
        } else {
            break;
        }
    }
    rows.push(format!(
        "sustained without loss: {best:.0} encoder samples/s (target ≥ 100000)"
    ));
}

/// The core's memory does not grow (6): resident size of this process after 10 thousand and
/// after `big_obs` observations through one monitor (one pose per encoder sample).
fn core_memory_row(cfg: &Config, big_obs: u64) -> String {
    let mut m = faultmon_core::monitor::Monitor::new(cfg);
    let me = std::process::id();
    let mut rss_small = 0;
    for k in 1..=big_obs {
        drive_straight(&mut m, k, 1);
        if k == 10_000 {
            rss_small = rss_kib(me);
        }
    }
    format!(
        "core memory: resident {rss_small} KiB after 10000 observations, {} KiB after {} ({} observations counted)",
        rss_kib(me),
        big_obs,
        m.counters().observations
    )
}
