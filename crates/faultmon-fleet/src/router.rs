//! `faultmon-fleet router`: zenoh's own router, embedded, for a small site or the tests (a
//! larger one runs `zenohd` with the same config; docs/fleet.md).

use crate::session::Link;
use crate::FleetError;
use faultmon_config::signals::Signals;
use std::path::PathBuf;
use std::time::Duration;

/// Routes on `listen` (zenoh's default, `tcp/[::]:7447`, when empty) until SIGTERM/SIGINT.
/// `zenoh_config` may add access control, TLS and credentials.
pub fn run(
    listen: Vec<String>,
    zenoh_config: Option<PathBuf>,
    signals: &Signals,
) -> Result<(), FleetError> {
    let link = Link {
        mode: "router".into(),
        connect: Vec::new(),
        listen: listen.clone(),
        multicast_scouting: false,
        zenoh_config,
        lease_ms: 10_000,
    };
    let session = link.open()?;
    tracing::info!(
        "faultmon-fleet router on {listen:?} (zenoh id {})",
        session.zid()
    );
    eprintln!("faultmon-fleet router: listening on {listen:?}");
    while !signals.stop_requested() {
        std::thread::sleep(Duration::from_millis(100));
    }
    Ok(())
}
