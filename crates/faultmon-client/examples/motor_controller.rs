//! A motor controller, as small as one can be: every control cycle it asks faultmon whether
//! motion is allowed and commands the wheels, or stops them. It prints one line per change
//! (`MOVE` / `STOP`), so the integration test `examples::the_rust_motor_controller_stops_on_a_fault`
//! runs it beside the real daemon and a simulated robot.
//!
//! `cargo run --release -p faultmon-client --example motor_controller -- [ROOT_PATH PREFIX [SECONDS]]`:
//! the iceoryx2 root path and prefix of the daemon's domain (the defaults when omitted), and how
//! long to run (until stopped when omitted).

use faultmon_client::{clock::monotonic_ns, Domain, SafetyClient};
use std::time::{Duration, Instant};

fn command_wheels(_v_m_s: f64, _w_rad_s: f64) {
    // A real controller writes the wheel velocities to its drives here.
}

fn stop_wheels() {
    // ... and a zero command (or its brake) here.
}

fn main() -> Result<(), faultmon_client::IpcError> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let domain = Domain {
        root_path: args.first().cloned(),
        prefix: args.get(1).cloned(),
        ..Domain::default()
    };
    let run_for = args
        .get(2)
        .and_then(|s| s.parse::<f64>().ok())
        .map(Duration::from_secs_f64);
    // A state older than 100 ms means the monitor is dead or hung: stop.
    let mut safety = SafetyClient::open(domain, Duration::from_millis(100))?;
    let start = Instant::now();
    let mut moving = None;
    while run_for.is_none_or(|d| start.elapsed() < d) {
        let allowed = safety.motion_allowed(monotonic_ns());
        if allowed {
            command_wheels(0.3, 0.0);
        } else {
            // No state, FAULT, STALE, a dead monitor, a forged or old state: stop.
            stop_wheels();
        }
        if moving != Some(allowed) {
            println!(
                "{:.3} {}",
                start.elapsed().as_secs_f64(),
                if allowed { "MOVE" } else { "STOP" }
            );
            moving = Some(allowed);
        }
        std::thread::sleep(Duration::from_millis(10)); // the control cycle
    }
    Ok(())
}
