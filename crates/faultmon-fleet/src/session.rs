//! The zenoh session of every `faultmon-fleet` command, from `[fleet]` (or the command line).
//!
//! The keys of `[fleet]` say what a robot owner needs to say (mode, endpoints, scouting, the
//! lease); `fleet.zenoh_config` names a zenoh JSON5 file for the rest (TLS certificates,
//! user and password, access control), which the keys then override. A sidecar keeps trying
//! its router forever: a robot that boots before the operations host, or loses its network,
//! joins when it can (`connect/exit_on_failure = false`).

use crate::FleetError;
use faultmon_config::raw::RawFleet;
use std::path::PathBuf;

/// What a session needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// "client", "peer" or "router".
    pub mode: String,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// UDP multicast scouting.
    pub multicast_scouting: bool,
    /// A zenoh JSON5 file read first.
    pub zenoh_config: Option<PathBuf>,
    /// The lease (ms).
    pub lease_ms: u64,
}

impl Link {
    /// A robot's or a view's link, from `[fleet]`.
    pub fn of(f: &RawFleet) -> Link {
        Link {
            mode: f.mode.clone(),
            connect: f.connect.clone(),
            listen: f.listen.clone(),
            multicast_scouting: f.multicast_scouting,
            zenoh_config: (!f.zenoh_config.is_empty()).then(|| PathBuf::from(&f.zenoh_config)),
            lease_ms: f.lease_ms,
        }
    }

    /// A client that reaches `connect` (the view's and the tests' way in).
    pub fn client(connect: Vec<String>) -> Link {
        Link {
            mode: "client".into(),
            connect,
            listen: Vec::new(),
            multicast_scouting: false,
            zenoh_config: None,
            lease_ms: 10_000,
        }
    }

    /// The zenoh config.
    pub fn config(&self) -> Result<zenoh::Config, FleetError> {
        if self.mode == "client" && self.connect.is_empty() && !self.multicast_scouting {
            return Err(FleetError::Config(
                "fleet.connect is empty and fleet.multicast_scouting is false: a client has no way to find the fleet's router (name it, e.g. connect = [\"tcp/ops-host:7447\"], or turn scouting on)".into(),
            ));
        }
        let mut c = match &self.zenoh_config {
            Some(p) => {
                let text = faultmon_client::files::read_text_bounded(
                    p,
                    faultmon_client::files::cap::CONFIG,
                )
                .map_err(|e| FleetError::Config(format!("fleet.zenoh_config: {e}")))?;
                zenoh::Config::from_json5(&text).map_err(|e| {
                    FleetError::Config(format!("fleet.zenoh_config: {}: {e}", p.display()))
                })?
            }
            None => zenoh::Config::default(),
        };
        let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
        let mut set = |key: &str, value: String| {
            c.insert_json5(key, &value)
                .map_err(|e| FleetError::Config(format!("zenoh config {key} = {value}: {e}")))
        };
        set("mode", format!("\"{}\"", self.mode))?;
        set("connect/endpoints", json(&self.connect))?;
        if !self.listen.is_empty() || self.mode != "router" {
            set("listen/endpoints", json(&self.listen))?;
        }
        // A client must reach a router to open: within a second, or the caller tries again
        // ([`Link::open_retrying`]); once open, zenoh reconnects by itself.
        if self.mode == "client" {
            set("connect/timeout_ms", "1000".into())?;
        }
        set(
            "scouting/multicast/enabled",
            self.multicast_scouting.to_string(),
        )?;
        set("transport/link/tx/lease", self.lease_ms.to_string())?;
        Ok(c)
    }

    /// Opens the session, trying again every second while no router answers (said once), until
    /// it opens or a stop is requested (`None`). A config zenoh refuses is an error at once.
    pub fn open_retrying(
        &self,
        signals: &faultmon_config::signals::Signals,
    ) -> Result<Option<zenoh::Session>, FleetError> {
        let config = self.config()?;
        let mut said = false;
        while !signals.stop_requested() {
            match self.open_with(config.clone()) {
                Ok(s) => {
                    if said {
                        tracing::info!("joined the fleet's zenoh network");
                    }
                    return Ok(Some(s));
                }
                Err(e) if !said => {
                    tracing::warn!("{e}; trying again every second");
                    said = true;
                }
                Err(_) => {}
            }
            std::thread::sleep(std::time::Duration::from_secs(1));
        }
        Ok(None)
    }

    fn open_with(&self, config: zenoh::Config) -> Result<zenoh::Session, FleetError> {
        use zenoh::Wait;
        zenoh::open(config)
            .wait()
            .map_err(|e| FleetError::Zenoh(format!("open the zenoh session: {e}")))
    }

    /// Opens the session (once).
    pub fn open(&self) -> Result<zenoh::Session, FleetError> {
        use zenoh::Wait;
        zenoh::open(self.config()?)
            .wait()
            .map_err(|e| FleetError::Zenoh(format!("open the zenoh session: {e}")))
    }
}
