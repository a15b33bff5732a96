//! `faultmon watch`: the reference consumer — a line per transition, judged exactly as a motor
//! controller judges the safety state (`faultmon_client`).
use faultmon_client::ports::IpcError;
use faultmon_client::{describe, SafetyClient};
use faultmon_config::exit::Exit;
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use faultmon_contract::{cause, state};
use std::time::Duration;

/// How long `watch` watches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Watch {
    /// The state now, once: [`Exit::Success`] only when motion is allowed.
    Once,
    /// Every transition, for this many seconds (`None`: until stopped).
    Follow(Option<f64>),
}

/// Prints every transition of the safety state (or, with [`Watch::Once`], the state now),
/// judged as [`SafetyClient::motion_allowed`] judges it.
pub fn watch(
    cfg: &Config,
    timeout: Duration,
    mode: Watch,
    signals: &Signals,
) -> Result<Exit, IpcError> {
    let (once, duration) = match mode {
        Watch::Once => (true, None),
        Watch::Follow(d) => (false, d),
    };
    let mut client = SafetyClient::open(cfg, timeout)?;
    let start = faultmon_client::clock::monotonic_ns();
    let end = duration.map(|d| start + (d * 1e9) as u64);
    let mut last: Option<(u32, u32)> = None;
    let mut dead_reported = false;
    loop {
        let s = client.wait(Duration::from_millis(20))?;
        let now = faultmon_client::clock::monotonic_ns();
        // Judged as a motor controller judges it: the newest state received, stamped neither in
        // the future nor beyond the timeout, from an established publisher.
        let alive = client.is_live(now);
        if once {
            if alive || now - start > timeout.as_nanos() as u64 * 3 {
                return match s {
                    Some(s) if alive => {
                        println!("{}", describe(&s));
                        Ok(if s.state == state::OK {
                            Exit::Success
                        } else {
                            Exit::NotOk
                        })
                    }
                    _ => {
                        println!("NO MONITOR: no believable safety state (none, older than the timeout, stamped in the future, or from a publisher just changed; motion not allowed)");
                        Ok(Exit::NotOk)
                    }
                };
            }
            continue;
        }
        match s {
            Some(s) if alive => {
                let essence = (s.state, s.cause & !cause::RESET_ACK);
                if last != Some(essence) || dead_reported {
                    println!("{:>9.3} s  {}", (now - start) as f64 * 1e-9, describe(&s));
                    last = Some(essence);
                    dead_reported = false;
                }
            }
            _ => {
                if !dead_reported && now - start > timeout.as_nanos() as u64 {
                    println!(
                        "{:>9.3} s  NO MONITOR: no believable safety state within {} ms (motion not allowed)",
                        (now - start) as f64 * 1e-9,
                        timeout.as_millis()
                    );
                    dead_reported = true;
                }
            }
        }
        if signals.stop_requested() || end.is_some_and(|e| now >= e) {
            return Ok(Exit::Success);
        }
    }
}

/// `faultmon reset`: asks the daemon to release a latched fault and waits for its
/// confirmation; [`Exit::NotOk`] when none came within `timeout`.
pub fn reset(cfg: &Config, timeout: Duration) -> Result<Exit, IpcError> {
    use faultmon_client::{request_reset, ResetOutcome};
    Ok(match request_reset(cfg, timeout)? {
        ResetOutcome::Confirmed(s) => {
            println!("reset confirmed by the daemon; state now {}", describe(&s));
            Exit::Success
        }
        ResetOutcome::Unconfirmed => {
            eprintln!(
                "faultmon: no daemon confirmed the reset within {} ms (is faultmon running on this domain? old or repeated requests are ignored)",
                timeout.as_millis()
            );
            Exit::NotOk
        }
    })
}
