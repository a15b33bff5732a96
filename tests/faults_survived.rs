//! What the world can do to the daemon, with real processes: publishers killed and restarted in
//! every order, the daemon killed and restarted, a consumer that dies, a publisher flooding at
//! 100× its rate, the root path removed, an imposter. Throughout, a motor-controller client polls
//! "motion allowed?" every 2 ms; it must never read yes while an input is stale or the monitor is
//! dead.

use crate::util::{Domain, HangGuard, Proc};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::SafetyClient;
use faultmon_contract::SafetyState;
use rustix::process::Signal;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

fn daemon(d: &Domain) -> Proc {
    Proc::faultmon(
        "daemon",
        &["run", "--config", d.config_path.to_str().unwrap()],
    )
}

fn sim(d: &Domain, streams: &str, epoch: &str, extra: &[&str]) -> Proc {
    let mut a = vec![
        "sim",
        "--config",
        d.config_path.to_str().unwrap(),
        "--streams",
        streams,
        "--epoch-ns",
        epoch,
    ];
    a.extend_from_slice(extra);
    Proc::faultmon(streams, &a)
}

/// (time, motion allowed, age of the newest state in ns)
type Reads = Arc<Mutex<Vec<(Instant, bool, u64)>>>;

fn motor_controller(d: &Domain, stop: Arc<AtomicBool>) -> (Reads, std::thread::JoinHandle<()>) {
    let reads: Reads = Arc::new(Mutex::new(Vec::new()));
    let r = Arc::clone(&reads);
    let cfg = d.config();
    let h = std::thread::spawn(move || {
        let mut c = loop {
            if let Ok(c) = SafetyClient::open(&cfg, Duration::from_millis(100)) {
                break c;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        while !stop.load(Ordering::Relaxed) {
            let now = monotonic_ns();
            let allowed = c.motion_allowed(now);
            let age = c
                .latest()
                .map_or(u64::MAX, |s: SafetyState| now.saturating_sub(s.stamp_ns));
            r.lock().unwrap().push((Instant::now(), allowed, age));
            std::thread::sleep(Duration::from_millis(2));
        }
    });
    (reads, h)
}

fn wait_allowed(reads: &Reads, timeout: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if reads.lock().unwrap().last().is_some_and(|r| r.1) {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[test]
fn kills_restarts_floods_and_a_dying_consumer_never_let_the_robot_move_unsafely() {
    let _g = HangGuard::new("faults_survived", 150);
    let d = Domain::new("chaos", "", "");
    let epoch = monotonic_ns().to_string();
    let mut dm = daemon(&d);
    let mut enc = sim(&d, "encoders", &epoch, &[]);
    let mut pose = sim(&d, "pose", &epoch, &[]);
    let stop = Arc::new(AtomicBool::new(false));
    let (reads, h) = motor_controller(&d, Arc::clone(&stop));
    assert!(wait_allowed(&reads, Duration::from_secs(8)), "OK at start");
    // (from, to): windows in which "allowed" must never be read.
    let mut forbidden: Vec<(Instant, Instant, &str)> = Vec::new();
    let enc_deadline = Duration::from_millis(100 + 150);
    let pose_deadline = Duration::from_millis(500 + 150);

    // Encoders killed, then restarted.
    let k = Instant::now();
    enc.signal(Signal::KILL);
    std::thread::sleep(Duration::from_secs(1));
    drop(enc);
    forbidden.push((k + enc_deadline, Instant::now(), "encoders dead"));
    enc = sim(&d, "encoders", &epoch, &[]);
    assert!(
        wait_allowed(&reads, Duration::from_secs(5)),
        "OK after the encoders' restart"
    );

    // Pose killed, then restarted.
    let k = Instant::now();
    pose.signal(Signal::KILL);
    std::thread::sleep(Duration::from_millis(1200));
    drop(pose);
    forbidden.push((k + pose_deadline, Instant::now(), "pose dead"));
    pose = sim(&d, "pose", &epoch, &[]);
    assert!(
        wait_allowed(&reads, Duration::from_secs(5)),
        "OK after the pose's restart"
    );

    // Both killed (pose first), restarted in the other order.
    let k = Instant::now();
    pose.signal(Signal::KILL);
    enc.signal(Signal::KILL);
    std::thread::sleep(Duration::from_millis(800));
    drop(enc);
    enc = sim(&d, "encoders", &epoch, &[]);
    std::thread::sleep(Duration::from_millis(500));
    drop(pose);
    forbidden.push((
        k + enc_deadline,
        Instant::now(),
        "pose dead, encoders restarting",
    ));
    pose = sim(&d, "pose", &epoch, &[]);
    assert!(
        wait_allowed(&reads, Duration::from_secs(5)),
        "OK after both restarts"
    );

    // The daemon killed at random moments (seeded by the pid, printed), each time restarted.
    let mut rng = faultmon_lab::sim::Rng::new(u64::from(std::process::id()));
    for round in 0..3 {
        let wait_ms = 50 + (rng.uniform() * 900.0) as u64;
        eprintln!("daemon kill {round} after {wait_ms} ms of OK");
        std::thread::sleep(Duration::from_millis(wait_ms));
        let k = Instant::now();
        dm.signal(Signal::KILL);
        std::thread::sleep(Duration::from_millis(300 + (rng.uniform() * 500.0) as u64));
        drop(dm);
        forbidden.push((
            k + Duration::from_millis(100 + 50),
            Instant::now(),
            "daemon dead",
        ));
        dm = daemon(&d);
        assert!(
            wait_allowed(&reads, Duration::from_secs(5)),
            "OK after the daemon's restart {round}"
        );
    }

    // A consumer process that dies: the daemon serves on.
    let watcher = Proc::faultmon(
        "watch",
        &["watch", "--config", d.config_path.to_str().unwrap()],
    );
    std::thread::sleep(Duration::from_millis(500));
    watcher.signal(Signal::KILL);
    drop(watcher);
    std::thread::sleep(Duration::from_millis(500));
    assert!(
        wait_allowed(&reads, Duration::from_secs(2)),
        "OK after a consumer died"
    );

    // The encoder publisher floods at 100× its rate (10 kHz, interpolated): still consistent, still fresh.
    drop(enc);
    let flood_start = Instant::now();
    enc = sim(&d, "encoders", &epoch, &["--oversample", "100"]);
    std::thread::sleep(Duration::from_secs(3));
    let flood_end = Instant::now();
    assert!(
        wait_allowed(&reads, Duration::from_secs(2)),
        "OK while flooded"
    );
    let status = faultmon_client::StatusClient::open(&d.config())
        .unwrap()
        .latest()
        .unwrap();
    drop(enc);
    drop(pose);
    stop.store(true, Ordering::Relaxed);
    h.join().unwrap();
    let reads = reads.lock().unwrap();
    for (from, to, what) in &forbidden {
        let bad = reads
            .iter()
            .filter(|r| r.0 > *from && r.0 < *to && r.1)
            .count();
        assert_eq!(bad, 0, "motion allowed {bad} times while {what}");
    }
    // During the flood (after its first second) the newest state stayed fresh: bounded latency.
    let worst = reads
        .iter()
        .filter(|r| r.0 > flood_start + Duration::from_secs(1) && r.0 < flood_end)
        .map(|r| r.2)
        .max()
        .unwrap_or(0);
    assert!(
        worst < 200_000_000, // a bound with room for a CI machine running other tests beside this one
        "state age up to {} ms while flooded",
        worst / 1_000_000
    );
    if let Some(st) = status {
        assert!(
            st.encoder_rate_hz > 2000.0,
            "the flood reached the daemon: {} Hz",
            st.encoder_rate_hz
        );
    }
    drop(dm);
}

#[test]
fn removing_the_root_path_stops_the_daemon_with_a_clear_error() {
    let _g = HangGuard::new("root_path", 60);
    let d = Domain::new("rootgone", "", "");
    let dm = daemon(&d);
    let epoch = monotonic_ns().to_string();
    let _s = sim(&d, "both", &epoch, &[]);
    let mut c = crate::util::wait_for(Duration::from_secs(5), || {
        SafetyClient::open(&d.config(), Duration::from_millis(100)).ok()
    })
    .unwrap();
    assert!(crate::util::wait_for(Duration::from_secs(8), || c
        .motion_allowed(monotonic_ns())
        .then_some(()))
    .is_some());
    std::fs::remove_dir_all(&d.root).unwrap();
    let (code, err) = dm.wait(Duration::from_secs(5));
    assert_eq!(code, Some(69), "{err}");
    assert!(
        err.contains("root path") && err.contains("was removed"),
        "{err}"
    );
    std::thread::sleep(Duration::from_millis(150));
    assert!(
        !c.motion_allowed(monotonic_ns()),
        "a stopped daemon stops the robot"
    );
}

#[test]
fn an_imposter_cannot_publish_ok_and_cannot_preempt_the_service() {
    let _g = HangGuard::new("imposter", 60);
    // 1. With the daemon up, a second publisher on the safety service is refused by iceoryx2.
    let d = Domain::new("imposter", "", "");
    let _dm = daemon(&d);
    let cfg = d.config();
    let domain = faultmon_config::ipc::domain_config(&cfg.daemon).unwrap();
    let node = faultmon_client::ports::node(&domain, "imposter").unwrap();
    let svc = crate::util::wait_for(Duration::from_secs(5), || {
        node.service_builder(&"faultmon/safety".try_into().unwrap())
            .publish_subscribe::<SafetyState>()
            .open()
            .ok()
    })
    .expect("the daemon's safety service");
    let attempt = svc.publisher_builder().create();
    assert!(
        attempt.is_err(),
        "a second publisher of SafetyState was admitted"
    );
    drop(svc);
    drop(node);
    // 2. An imposter that creates the safety service first, admitting several publishers, makes
    //    the daemon refuse to start rather than share it.
    let d2 = Domain::new("imposter2", "", "");
    let cfg2 = d2.config();
    let domain2 = faultmon_config::ipc::domain_config(&cfg2.daemon).unwrap();
    let node2 = faultmon_client::ports::node(&domain2, "imposter").unwrap();
    let _svc2 = node2
        .service_builder(&"faultmon/safety".try_into().unwrap())
        .publish_subscribe::<SafetyState>()
        .max_publishers(4)
        .history_size(1)
        .create()
        .unwrap();
    let (code, err) = daemon(&d2).wait(Duration::from_secs(10));
    assert_eq!(code, Some(69), "{err}");
    assert!(err.contains("must admit exactly one"), "{err}");
}
