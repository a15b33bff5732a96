//! `faultmon-lab soak`: the daemon with the simulated robot faster than real time, reporting
//! observations, losses, false alarms, latency and memory.
use crate::error::LabError;
use crate::supervise::{private_domain, rss_kib, spawn_self};
use faultmon_client::describe;
use faultmon_client::{request_reset, SafetyClient};
use faultmon_config::exit::Exit;
use faultmon_contract::state;
use std::path::Path;
use std::time::Duration;

/// Runs the daemon with the simulated robot at `speed`× real time for `minutes` and reports.
pub fn soak(config: &Path, minutes: f64, speed: f64) -> Result<Exit, LabError> {
    if !(minutes.is_finite() && minutes > 0.0) {
        return Err(LabError::Argument {
            flag: "--minutes",
            value: minutes.to_string(),
            allowed: "must be > 0",
        });
    }
    if !(1.0..=100.0).contains(&speed) {
        return Err(LabError::Argument {
            flag: "--speed",
            value: speed.to_string(),
            allowed: "must be between 1 and 100",
        });
    }
    let (dir, path, cfg) = private_domain(config, "soak")?;
    let p = path.to_string_lossy().to_string();
    let daemon = spawn_self(&["run", "--config", &p])?;
    let sim_s = format!("{}", minutes * 60.0 * speed + 5.0);
    let speed_s = format!("{speed}");
    let _sim = spawn_self(&[
        "sim",
        "--config",
        &p,
        "--time-scale",
        &speed_s,
        "--duration",
        &sim_s,
    ])?;
    let mut client = SafetyClient::open(&cfg, Duration::from_millis(100))?;
    let mut status = faultmon_client::StatusClient::open(&cfg)?;
    println!("soak: daemon + simulated robot at {speed}× real time for {minutes} min ({:.1} simulated hours)", minutes * speed / 60.0);
    let start = faultmon_client::clock::monotonic_ns();
    let end = start + (minutes * 60e9) as u64;
    let (mut last_input, mut max_age, mut n_states, mut faults, mut last_state) =
        (0u64, 0u64, 0u64, 0u32, state::STALE);
    let mut rss_start = 0;
    let mut last_status = None;
    while faultmon_client::clock::monotonic_ns() < end {
        if let Some(s) = client.wait(Duration::from_millis(20))? {
            let now = faultmon_client::clock::monotonic_ns();
            if s.input_stamp_ns > last_input && now - start > 3_000_000_000 {
                max_age = max_age.max(now.saturating_sub(s.input_stamp_ns));
                n_states += 1;
            }
            last_input = last_input.max(s.input_stamp_ns);
            if s.state == state::FAULT && last_state != state::FAULT {
                faults += 1;
                println!(
                    "  false alarm at {:.1} s: {}",
                    (now - start) as f64 * 1e-9,
                    describe(&s)
                );
                let _ = request_reset(&cfg, Duration::from_secs(2));
            }
            last_state = s.state;
        }
        if rss_start == 0 && faultmon_client::clock::monotonic_ns() - start > 2_000_000_000 {
            rss_start = rss_kib(daemon.0.id());
        }
        if let Ok(Some(st)) = status.latest() {
            last_status = Some(st);
        }
    }
    let rss_end = rss_kib(daemon.0.id());
    let st = last_status.ok_or(LabError::NoStatus)?;
    use faultmon_contract::counter as k;
    println!("  observations        {}", st.counters[k::OBSERVATIONS]);
    println!(
        "  encoder samples     {} accepted, {} lost, {} rejected",
        st.counters[k::ENCODER_ACCEPTED],
        st.counters[k::ENCODER_LOST],
        st.counters[k::ENCODER_REJECTED]
    );
    println!(
        "  pose samples        {} accepted, {} lost, {} rejected",
        st.counters[k::POSE_ACCEPTED],
        st.counters[k::POSE_LOST],
        st.counters[k::POSE_REJECTED]
    );
    println!("  false alarms        {faults}");
    println!("  safety states       {n_states} taking a newer input into account; max latency from that input's stamp to receipt {:.2} ms", max_age as f64 * 1e-6);
    println!("  daemon memory       {rss_start} KiB after 2 s, {rss_end} KiB at the end");
    drop(daemon);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(if faults == 0 {
        Exit::Success
    } else {
        Exit::NotOk
    })
}
