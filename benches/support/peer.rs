//! The far end of the latency benchmark: `benches/e2e.rs` runs itself again as `e2e --peer ...`
//! (bench code, not in the shipped binary): a
//! process blocked in a WaitSet on one service, stamping each arrival with CLOCK_MONOTONIC and
//! printing latency percentiles when done. It measures either the raw iceoryx2 hop (a 64-byte
//! payload whose first word is its send time; `hop-busy`: spinning instead of the WaitSet) or the
//! product path (SafetyStates, latency from
//! `input_stamp_ns`, each input counted once).

use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self as shm, IpcError, PubSubLimits, Receiver, SAFETY_LIMITS};
use faultmon_config::Config;
use faultmon_contract::SafetyState;
use iceoryx2::prelude::*;
use std::time::Duration;

/// The baseline payload: 64 bytes, the first word the send time.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("faultmon.bench.Hop64")]
#[repr(C)]
pub struct Hop64 {
    /// Send time (CLOCK_MONOTONIC ns).
    pub stamp_ns: u64,
    /// Sequence.
    pub seq: u64,
    /// Padding to 64 bytes.
    pub pad: [u64; 6],
}

/// Limits of the baseline service.
pub const HOP_LIMITS: PubSubLimits = PubSubLimits {
    publishers: 1,
    subscribers: 2,
    history: 0,
    buffer: 256,
};

/// Percentiles of latencies (ns).
pub fn percentiles(mut v: Vec<u64>) -> (usize, u64, u64, u64, u64) {
    if v.is_empty() {
        return (0, 0, 0, 0, 0);
    }
    v.sort_unstable();
    let q = |p: f64| v[((v.len() as f64 - 1.0) * p).round() as usize];
    (v.len(), q(0.5), q(0.99), q(0.999), v[v.len() - 1])
}

/// Receives until `count` latencies are collected or `timeout` passes; prints
/// `LATENCY n p50 p99 p999 max` (ns); on the product path first `LEG1` (input → the daemon's
/// publication, from the SafetyState's own stamp) and `LEG2` (that publication → receipt).
pub fn run(
    cfg: &Config,
    mode: &str,
    service: &str,
    count: usize,
    timeout: Duration,
    states_file: Option<&std::path::Path>,
) -> Result<(), IpcError> {
    let domain = faultmon_config::ipc::domain_config(&cfg.daemon)?;
    let node = shm::node(&domain, "faultmon-bench-peer")?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::Port {
            what: "waitset",
            service: service.into(),
            source: e.into(),
        })?;
    let mut lat: Vec<u64> = Vec::with_capacity(count);
    let mut split: Vec<(u64, u64)> = Vec::with_capacity(count);
    let end = monotonic_ns() + timeout.as_nanos() as u64;
    println!("READY");
    match mode {
        "hop" => {
            let rx: Receiver<Hop64> = Receiver::open(&node, service, None, HOP_LIMITS)?;
            let _g = waitset
                .attach_notification(&rx.listener)
                .map_err(|e| IpcError::Port {
                    what: "attach",
                    service: service.into(),
                    source: e.into(),
                })?;
            while lat.len() < count && monotonic_ns() < end {
                let _ = waitset.wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Continue,
                    Duration::from_millis(100),
                );
                rx.drain_events();
                while let Some(s) = rx.receive()? {
                    // Warm-up samples (stamp 0) establish the connection and are not counted.
                    if s.stamp_ns != 0 {
                        lat.push(monotonic_ns().saturating_sub(s.stamp_ns));
                    }
                }
            }
        }
        "hop-busy" => {
            // The busy-poll baseline: no WaitSet, the receiver spins on `receive`.
            let rx: Receiver<Hop64> = Receiver::open(&node, service, None, HOP_LIMITS)?;
            let mut spins = 0u32;
            while lat.len() < count && monotonic_ns() < end {
                match rx.receive()? {
                    Some(s) if s.stamp_ns != 0 => {
                        lat.push(monotonic_ns().saturating_sub(s.stamp_ns));
                    }
                    Some(_) => {}
                    None => std::hint::spin_loop(),
                }
                spins = spins.wrapping_add(1);
                if spins % 65_536 == 0 {
                    rx.drain_events();
                }
            }
        }
        _ => {
            let rx: Receiver<SafetyState> = Receiver::open(&node, service, None, SAFETY_LIMITS)?;
            let _g = waitset
                .attach_notification(&rx.listener)
                .map_err(|e| IpcError::Port {
                    what: "attach",
                    service: service.into(),
                    source: e.into(),
                })?;
            let mut last_input = 0;
            // Every state that covers a newer input: (input_stamp_ns, stamp_ns, received),
            // for the bench to credit each sample it sent to the first state covering it.
            let mut states: Vec<(u64, u64, u64)> = Vec::with_capacity(count + 16);
            let mut last_new = monotonic_ns();
            // Batches make fewer states than samples: stop after 1 s without a new one.
            while lat.len() < count
                && monotonic_ns() < end
                && (states.is_empty() || monotonic_ns() - last_new < 1_000_000_000)
            {
                let _ = waitset.wait_and_process_once_with_timeout(
                    |_| CallbackProgression::Continue,
                    Duration::from_millis(100),
                );
                rx.drain_events();
                while let Some(s) = rx.receive()? {
                    // Heartbeats repeat the last input's stamp: count each input once.
                    if s.input_stamp_ns > last_input {
                        last_input = s.input_stamp_ns;
                        let now = monotonic_ns();
                        lat.push(now.saturating_sub(s.input_stamp_ns));
                        states.push((s.input_stamp_ns, s.stamp_ns, now));
                        last_new = now;
                        // Where the time went: input → daemon's publication → this receipt.
                        split.push((
                            s.stamp_ns.saturating_sub(s.input_stamp_ns),
                            now.saturating_sub(s.stamp_ns),
                        ));
                    }
                }
            }
            if let Some(path) = states_file {
                let text: String = states
                    .iter()
                    .map(|(i, s, r)| format!("{i} {s} {r}\n"))
                    .collect();
                let _ = std::fs::write(path, text);
            }
        }
    }
    if let Some(path) = std::env::var_os("FAULTMON_BENCH_DUMP") {
        // Every latency in arrival order, for looking at when the slow ones happen.
        // One line per sample: total, and for the product path its two legs.
        let text: String = lat
            .iter()
            .enumerate()
            .map(|(i, l)| match split.get(i) {
                Some((a, b)) => format!("{l} {a} {b}\n"),
                None => format!("{l}\n"),
            })
            .collect();
        let _ = std::fs::write(
            format!("{}.{mode}.{}", path.to_string_lossy(), std::process::id()),
            text,
        );
    }
    if !split.is_empty() {
        // The product path's two legs, to see which wake-up the time goes to.
        let (n, p50, p99, p999, max) = percentiles(split.iter().map(|x| x.0).collect());
        println!("LEG1 {n} {p50} {p99} {p999} {max}");
        let (n, p50, p99, p999, max) = percentiles(split.iter().map(|x| x.1).collect());
        println!("LEG2 {n} {p50} {p99} {p999} {max}");
    }
    let (n, p50, p99, p999, max) = percentiles(lat);
    println!("LATENCY {n} {p50} {p99} {p999} {max}");
    Ok(())
}

/// The pass-through relay: what the daemon's path costs with no work in it. It opens the inputs
/// and the safety service as the daemon does (same limits, same WaitSet wake-up), and for every
/// wake-up that brought inputs publishes one SafetyState whose `input_stamp_ns` is the newest
/// input stamp, then notifies — the daemon's loop without the engine, the status interval or
/// anything periodic. Runs until `timeout`.
pub fn relay(cfg: &Config, timeout: Duration) -> Result<(), IpcError> {
    use faultmon_client::ports::{input_limits, Publishers, Sender};
    use faultmon_contract::{EncoderSample, PoseSample};
    let d = &cfg.daemon;
    let domain = faultmon_config::ipc::domain_config(d)?;
    let node = shm::node(&domain, "faultmon-bench-relay")?;
    let safety: Sender<SafetyState> = Sender::open(
        &node,
        &d.domain.safety_service(),
        None,
        SAFETY_LIMITS,
        Publishers::One,
    )?;
    let enc: Receiver<EncoderSample> = Receiver::open(
        &node,
        &d.domain.encoder_service,
        None,
        input_limits(d.input_buffer),
    )?;
    let pose: Receiver<PoseSample> = Receiver::open(
        &node,
        &d.domain.pose_service,
        None,
        input_limits(d.input_buffer),
    )?;
    let port = |what: &'static str, e: Box<dyn std::error::Error + Send + Sync>| IpcError::Port {
        what,
        service: "relay".into(),
        source: e,
    };
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| port("waitset", e.into()))?;
    let _e = waitset
        .attach_notification(&enc.listener)
        .map_err(|e| port("attach", e.into()))?;
    let _p = waitset
        .attach_notification(&pose.listener)
        .map_err(|e| port("attach", e.into()))?;
    let end = monotonic_ns() + timeout.as_nanos() as u64;
    let mut seq = 0u64;
    while monotonic_ns() < end {
        let _ = waitset.wait_and_process_once_with_timeout(
            |_| CallbackProgression::Continue,
            Duration::from_millis(20),
        );
        enc.drain_events();
        pose.drain_events();
        let mut newest = None::<u64>;
        while let Some(s) = enc.receive()? {
            newest = Some(newest.map_or(s.stamp_ns, |t| t.max(s.stamp_ns)));
        }
        while let Some(s) = pose.receive()? {
            newest = Some(newest.map_or(s.stamp_ns, |t| t.max(s.stamp_ns)));
        }
        let Some(input_stamp_ns) = newest else {
            continue;
        };
        seq += 1;
        safety.send(SafetyState {
            stamp_ns: monotonic_ns(),
            seq,
            input_stamp_ns,
            state: faultmon_contract::state::OK,
            cause: 0,
            min_probability: 1.0,
        })?;
    }
    Ok(())
}

/// `--peer --config FILE --mode MODE --service NAME --count N --timeout-s S`: the peer's
/// command line (the bench's own arguments when it runs itself as the peer).
pub fn main_from_args(args: &[String]) -> Result<(), String> {
    let get = |k: &str| {
        args.iter()
            .position(|a| a == k)
            .and_then(|i| args.get(i + 1))
            .cloned()
            .ok_or_else(|| format!("bench peer: missing {k}"))
    };
    let cfg = faultmon_config::Config::from_file(std::path::Path::new(&get("--config")?))
        .map_err(|e| e.to_string())?;
    let count: usize = get("--count")?
        .parse()
        .map_err(|e| format!("--count: {e}"))?;
    let timeout_s: f64 = get("--timeout-s")?
        .parse()
        .map_err(|e| format!("--timeout-s: {e}"))?;
    if get("--mode")? == "relay" {
        return relay(&cfg, Duration::from_secs_f64(timeout_s.clamp(0.1, 3600.0)))
            .map_err(|e| e.to_string());
    }
    run(
        &cfg,
        &get("--mode")?,
        &get("--service")?,
        count,
        Duration::from_secs_f64(timeout_s.clamp(0.1, 3600.0)),
        args.iter()
            .position(|a| a == "--states")
            .and_then(|i| args.get(i + 1))
            .map(std::path::Path::new),
    )
    .map_err(|e| e.to_string())
}
