//! ROS in → state out: the adapter plus the daemon against a pass-through DDS relay, in the same
//! run, and the adapter's CPU and resident memory at 100 Hz JointState, 20 Hz pose, 100 Hz Imu.
//!
//! `cargo build --release -p faultmon && cargo bench -p faultmon-ros --bench relay`
//!
//! The bench is the robot: a ros2-client node publishing a straight drive (consistent streams).
//! - **relay**: this binary again as a separate process (`--relay`), a minimal ros2-client node
//!   echoing `/joint_states` to `/joint_states_echo`; measured: publish → echo received (two DDS
//!   hops and the relay).
//! - **adapter + daemon**: the real `faultmon run` and `faultmon-ros`; measured: publish → the
//!   first SafetyState (read over shared memory) whose input stamp covers the sample (one DDS
//!   hop, the adapter's mapping, an iceoryx2 hop, the daemon, an iceoryx2 hop).
//!
//! Each phase runs twice, alternating, so that a noisy neighbour shows as a disagreement
//! between the two rounds. Figures, not assertions: the machine is shared.
#![allow(missing_docs)]

use faultmon_client::clock::monotonic_ns;
use faultmon_ros_map::msgs::{
    Header, Imu, JointState, Pose, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Time,
    Vector3,
};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::{
    Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions, QosProfile,
};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const SECONDS: f64 = 30.0;
const SPEED: f64 = 0.3;

fn realtime_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

fn node(domain: u16, name: &str) -> Node {
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).expect("DDS");
    ctx.new_node(
        NodeName::new("/", name).expect("name"),
        NodeOptions::new().enable_rosout(false),
    )
    .expect("node")
}

fn qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 100 })
}

/// The relay process: echoes every JointState.
fn relay(domain: u16) {
    let mut n = node(domain, "relay");
    let q = qos();
    let t_in = n
        .create_topic(
            &Name::parse("/joint_states").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &q,
        )
        .unwrap();
    let t_out = n
        .create_topic(
            &Name::parse("/joint_states_echo").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &q,
        )
        .unwrap();
    let mut sub = n
        .create_subscription::<JointState>(&t_in, Some(q.clone()))
        .unwrap();
    let publ = n.create_publisher::<JointState>(&t_out, Some(q)).unwrap();
    let mut poll = Poll::new().unwrap();
    poll.registry()
        .register(&mut sub, Token(1), Interest::READABLE)
        .unwrap();
    let mut events = Events::with_capacity(8);
    loop {
        let _ = poll.poll(&mut events, Some(Duration::from_millis(100)));
        while let Ok(Some((m, _))) = sub.take() {
            let _ = publ.publish(m);
        }
    }
}

fn stamp(ns: u64) -> Time {
    Time::from_ns(ns)
}

/// Publishes the robot for `SECONDS`; records (publish monotonic, header stamp realtime) of
/// every JointState.
fn publish(n: &mut Node, sent: &Mutex<Vec<(u64, u64)>>, wheels: &[String], per_m: &[f64]) {
    let q = qos();
    let tj = n
        .create_topic(
            &Name::parse("/joint_states").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &q,
        )
        .unwrap();
    let tp = n
        .create_topic(
            &Name::parse("/amcl_pose").unwrap(),
            MessageTypeName::new("geometry_msgs", "PoseWithCovarianceStamped"),
            &q,
        )
        .unwrap();
    let ti = n
        .create_topic(
            &Name::parse("/imu/data").unwrap(),
            MessageTypeName::new("sensor_msgs", "Imu"),
            &q,
        )
        .unwrap();
    let pj = n
        .create_publisher::<JointState>(&tj, Some(q.clone()))
        .unwrap();
    let pp = n
        .create_publisher::<PoseWithCovarianceStamped>(&tp, Some(q.clone()))
        .unwrap();
    let pi = n.create_publisher::<Imu>(&ti, Some(q)).unwrap();
    // Discovery first.
    std::thread::sleep(Duration::from_secs(2));
    let t0 = realtime_ns();
    let start = std::time::Instant::now();
    let mut k = 0u64;
    while (k as f64) < SECONDS * 100.0 {
        let due = Duration::from_millis(10 * k);
        if let Some(d) = due.checked_sub(start.elapsed()) {
            std::thread::sleep(d);
        }
        let now = realtime_ns();
        let dist = SPEED * (now - t0) as f64 * 1e-9;
        let h = Header {
            stamp: stamp(now),
            frame_id: String::new(),
        };
        let js = JointState {
            header: h.clone(),
            name: wheels.to_vec(),
            position: per_m.iter().map(|r| r * dist).collect(),
            velocity: vec![],
            effort: vec![],
        };
        let t_pub = monotonic_ns();
        let _ = pj.publish(js);
        sent.lock().unwrap().push((t_pub, now));
        let imu = Imu {
            header: h.clone(),
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            linear_acceleration: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 9.81,
            },
            ..Default::default()
        };
        let _ = pi.publish(imu);
        if k.is_multiple_of(5) {
            let mut p = PoseWithCovarianceStamped {
                header: h,
                pose: PoseWithCovariance::default(),
            };
            p.pose.pose = Pose {
                position: Vector3 {
                    x: dist,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            };
            let _ = pp.publish(p);
        }
        k += 1;
    }
}

fn pct(v: &mut [u64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable();
    v[((v.len() as f64 - 1.0) * p).round() as usize] as f64 * 1e-3
}

fn cpu_ticks(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = s.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    Some(f.get(11)?.parse::<u64>().ok()? + f.get(12)?.parse::<u64>().ok()?)
}

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    s.lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn phase_relay(domain: u16, wheels: &[String], per_m: &[f64]) -> (f64, f64, usize) {
    let _relay = Kill(
        Command::new(std::env::current_exe().unwrap())
            .args(["--relay", &domain.to_string()])
            .stdout(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let mut n = node(domain, "bench_robot");
    let q = qos();
    let te = n
        .create_topic(
            &Name::parse("/joint_states_echo").unwrap(),
            MessageTypeName::new("sensor_msgs", "JointState"),
            &q,
        )
        .unwrap();
    let mut sub = n.create_subscription::<JointState>(&te, Some(q)).unwrap();
    let sent = Arc::new(Mutex::new(Vec::new()));
    let done = Arc::new(AtomicBool::new(false));
    let lat = std::thread::scope(|s| {
        let (sent2, done2) = (Arc::clone(&sent), Arc::clone(&done));
        let rx = s.spawn(move || {
            let mut poll = Poll::new().unwrap();
            poll.registry()
                .register(&mut sub, Token(1), Interest::READABLE)
                .unwrap();
            let mut events = Events::with_capacity(8);
            let mut got: Vec<(u64, u64)> = Vec::new();
            while !done2.load(Ordering::Relaxed) {
                let _ = poll.poll(&mut events, Some(Duration::from_millis(50)));
                while let Ok(Some((m, _))) = sub.take() {
                    got.push((monotonic_ns(), m.header.stamp.ns().unwrap_or(0)));
                }
            }
            let sent = sent2.lock().unwrap();
            let by_stamp: std::collections::HashMap<u64, u64> =
                sent.iter().map(|(t, st)| (*st, *t)).collect();
            got.iter()
                .filter_map(|(t_recv, st)| by_stamp.get(st).map(|t_pub| t_recv - t_pub))
                .collect::<Vec<u64>>()
        });
        publish(&mut n, &sent, wheels, per_m);
        std::thread::sleep(Duration::from_millis(300));
        done.store(true, Ordering::Relaxed);
        rx.join().unwrap()
    });
    let mut l = lat;
    (pct(&mut l, 0.5), pct(&mut l, 0.99), l.len())
}

struct AdapterPhase {
    p50_us: f64,
    p99_us: f64,
    n: usize,
    cpu_percent: f64,
    rss_mib: f64,
}

fn phase_adapter(
    domain: u16,
    cfg_path: &std::path::Path,
    daemon_bin: &std::path::Path,
    adapter_bin: &std::path::Path,
    wheels: &[String],
    per_m: &[f64],
) -> AdapterPhase {
    let cfg = faultmon_config::Config::from_file(cfg_path).unwrap();
    let _daemon = Kill(
        Command::new(daemon_bin)
            .args(["run", "--config", cfg_path.to_str().unwrap()])
            .env("FAULTMON_LOG", "warn")
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    std::thread::sleep(Duration::from_millis(500));
    let adapter = Kill(
        Command::new(adapter_bin)
            .args(["--config", cfg_path.to_str().unwrap()])
            .env("FAULTMON_LOG", "warn")
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let pid = adapter.0.id();
    let domain_shm = cfg.daemon.domain.clone();
    let mut n = node(domain, "bench_robot");
    let sent = Arc::new(Mutex::new(Vec::<(u64, u64)>::new()));
    let done = Arc::new(AtomicBool::new(false));
    let ticks_per_s = 100.0; // USER_HZ
    let (lat, cpu, rss) = std::thread::scope(|s| {
        let (sent2, done2) = (Arc::clone(&sent), Arc::clone(&done));
        let rx = s.spawn(move || {
            // iceoryx2 ports stay on the thread that opened them.
            let mut client =
                faultmon_client::SafetyClient::open(domain_shm, Duration::from_millis(100))
                    .unwrap();
            // (receive time, input stamp) of every state.
            let mut states: Vec<(u64, u64)> = Vec::new();
            while !done2.load(Ordering::Relaxed) {
                if let Ok(Some(st)) = client.wait(Duration::from_millis(50)) {
                    states.push((monotonic_ns(), st.input_stamp_ns));
                }
            }
            let sent = sent2.lock().unwrap();
            // The adapter maps realtime stamps onto the monotonic clock with the offset it
            // measures; the bench measures the same offset once.
            let offset = realtime_ns() as i128 - monotonic_ns() as i128;
            let mut lat = Vec::new();
            let mut j = 0;
            for (t_pub, st_real) in sent.iter() {
                let st_mono = (*st_real as i128 - offset) as u64;
                while j < states.len() && states[j].1 + 200_000 < st_mono {
                    j += 1;
                }
                if let Some((t_recv, _)) = states.get(j) {
                    if *t_recv >= *t_pub {
                        lat.push(t_recv - t_pub);
                    }
                }
            }
            lat
        });
        std::thread::sleep(Duration::from_millis(500));
        let c0 = cpu_ticks(pid);
        let w0 = std::time::Instant::now();
        publish(&mut n, &sent, wheels, per_m);
        let c1 = cpu_ticks(pid);
        let wall = w0.elapsed().as_secs_f64();
        let rss = rss_kib(pid).unwrap_or(0) as f64 / 1024.0;
        std::thread::sleep(Duration::from_millis(300));
        done.store(true, Ordering::Relaxed);
        let cpu = match (c0, c1) {
            (Some(a), Some(b)) => 100.0 * (b - a) as f64 / ticks_per_s / wall,
            _ => f64::NAN,
        };
        (rx.join().unwrap(), cpu, rss)
    });
    drop(adapter);
    let mut l = lat;
    AdapterPhase {
        p50_us: pct(&mut l, 0.5),
        p99_us: pct(&mut l, 0.99),
        n: l.len(),
        cpu_percent: cpu,
        rss_mib: rss,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--relay") {
        relay(args[i + 1].parse().unwrap());
        return;
    }
    if args.iter().any(|a| a == "--list" || a == "--test") {
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let release = exe.parent().and_then(|p| p.parent()).unwrap().to_path_buf();
    let daemon_bin = release.join("faultmon");
    let adapter_bin = release.join("faultmon-ros");
    for b in [&daemon_bin, &adapter_bin] {
        if !b.exists() {
            eprintln!(
                "{} missing: cargo build --release -p faultmon -p faultmon-ros first",
                b.display()
            );
            std::process::exit(2);
        }
    }
    let domain = 150 + (std::process::id() % 50) as u16;
    let dir = std::env::temp_dir().join(format!("faultmon-ros-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let base =
        std::fs::read_to_string(format!("{root}/../../config/examples/cobot-imu.toml")).unwrap();
    let cfg_path = dir.join("faultmon.toml");
    std::fs::write(
        &cfg_path,
        format!("{base}\n[daemon]\niceoryx2_root_path = \"{}/iox2/\"\niceoryx2_prefix = \"rosb{}_\"\n\n[ros.adapter]\ndomain_id = {domain}\nrequire_armed = false\n", dir.display(), std::process::id()),
    )
    .unwrap();
    let cfg = faultmon_config::Config::from_file(&cfg_path).unwrap();
    let wheels: Vec<String> = cfg.wheels.iter().map(|w| w.name.clone()).collect();
    let mut per_m = [0.0; 8];
    cfg.kinematics.wheels_from_body([1.0, 0.0, 0.0], &mut per_m);
    let per_m = per_m[..wheels.len()].to_vec();
    println!(
        "ROS in → state out, {SECONDS} s of 100 Hz JointState, 20 Hz pose, 100 Hz Imu per phase"
    );
    let mut relays = Vec::new();
    let mut adapters = Vec::new();
    for round in 1..=2 {
        let (p50, p99, n) = phase_relay(domain, &wheels, &per_m);
        println!(
            "round {round}: relay            p50 {p50:8.1} µs  p99 {p99:8.1} µs  ({n} samples)"
        );
        relays.push((p50, p99));
        let a = phase_adapter(
            domain,
            &cfg_path,
            &daemon_bin,
            &adapter_bin,
            &wheels,
            &per_m,
        );
        println!(
            "round {round}: adapter + daemon p50 {:8.1} µs  p99 {:8.1} µs  ({} samples); adapter CPU {:.1} %, RSS {:.1} MiB",
            a.p50_us, a.p99_us, a.n, a.cpu_percent, a.rss_mib
        );
        adapters.push(a);
    }
    for (r, a) in relays.iter().zip(&adapters) {
        println!(
            "ratio adapter+daemon / relay: p50 {:.2}×, p99 {:.2}×",
            a.p50_us / r.0,
            a.p99_us / r.1
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
