//! `faultmon-fleet run`: the sidecar on each robot.
//!
//! It reads the daemon's safety, status and ROS 2 adapter services through `faultmon-client`
//! (a reader like any other: the daemon neither knows nor waits for it) and offers, under
//! `faultmon/<robot>/`:
//! - `state`: the [`Report`], on every change of its headline and at
//!   least every `fleet.publish_interval_s`;
//! - `alive`: a liveliness token, which zenoh withdraws when the sidecar dies or its link is
//!   silent for `fleet.lease_ms` (no heartbeat of ours to judge);
//! - `stops` and `stops/<id>`: a queryable with the flight recorder's files ([`crate::stops`]).
//!
//! Never in the safety path: the robot stops through the daemon and the motor controller
//! whatever happens here, and a dead router, a lost network or a dead sidecar change nothing
//! on the robot.

use crate::report::{Provenance, Report, Reporter, Seen};
use crate::session::Link;
use crate::stops::{self, RateLimit, StopRefused};
use crate::{unix_ms, FleetError};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::{RosStatusClient, SafetyClient, StatusClient};
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use zenoh::Wait;

/// The key prefix of robot `robot`.
pub fn prefix(robot: &str) -> String {
    format!("faultmon/{robot}")
}

/// Runs the sidecar until SIGTERM/SIGINT. `config_text` is the config file's bytes (its hash
/// and tuning line go into every report).
pub fn run(cfg: &Config, config_text: &[u8], signals: &Signals) -> Result<(), FleetError> {
    let robot = cfg.robot_name();
    let f = &cfg.fleet;
    let prefix = prefix(&robot);
    let Some(session) = Link::of(f).open_retrying(signals)? else {
        return Ok(());
    };
    let z = |what: &str, e: zenoh::Error| FleetError::Zenoh(format!("{what}: {e}"));
    let publisher = session
        .declare_publisher(format!("{prefix}/state"))
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .wait()
        .map_err(|e| z("declare the state publisher", e))?;
    let _token = session
        .liveliness()
        .declare_token(format!("{prefix}/alive"))
        .wait()
        .map_err(|e| z("declare the liveliness token", e))?;
    let stops = Arc::new(Stops {
        list_key: format!("{prefix}/stops"),
        dir: cfg.recorder.resolved_directory(),
        max_bytes: f.max_stop_bytes,
        limit: Mutex::new(RateLimit::new(f.stop_queries_per_min)),
    });
    let answering = Arc::clone(&stops);
    let _queryable = session
        .declare_queryable(format!("{prefix}/stops/**"))
        .callback(move |q| answering.answer(&q))
        .wait()
        .map_err(|e| z("declare the stops queryable", e))?;

    let timeout = Duration::from_secs_f64(f.state_timeout_ms / 1000.0);
    let mut safety = SafetyClient::open(cfg, timeout)?;
    let mut status_c = StatusClient::open(cfg)?;
    let mut ros_c = RosStatusClient::open(cfg)?;
    let wheels: Vec<String> = cfg.wheels.iter().map(|w| w.name.clone()).collect();
    let mut reporter = Reporter::new(
        robot.clone(),
        Provenance::of(cfg.fingerprint(), config_text),
    );
    let interval_ns = (f.publish_interval_s * 1e9) as u64;
    let (mut status, mut ros) = (None, None);
    let mut seq = 0u64;
    let mut last_sent_ns = 0u64;
    tracing::info!(
        "faultmon-fleet: robot {robot} on {prefix}/{{state,alive,stops}} ({} mode, connect {:?})",
        f.mode,
        f.connect
    );
    while !signals.stop_requested() {
        // Wakes on each new state, or after 50 ms: a change is out within a cycle.
        safety.wait(Duration::from_millis(50))?;
        if let Some(s) = status_c.latest()? {
            status = Some(s);
        }
        if let Some(r) = ros_c.latest()? {
            ros = Some(r);
        }
        let now = monotonic_ns();
        let seen = Seen {
            safety: safety.latest().filter(|_| safety.is_live(now)),
            status,
            ros,
            wheels: &wheels,
        };
        let (mut report, changed) = reporter.report(&seen, unix_ms());
        if changed {
            tracing::info!(
                "robot {robot}: {} [{}]",
                report.state,
                report.causes.join(",")
            );
        }
        if changed || now.saturating_sub(last_sent_ns) >= interval_ns {
            seq += 1;
            report.seq = seq;
            put(&publisher, &report);
            last_sent_ns = now;
        }
    }
    Ok(())
}

/// Publishes one report; a failure is logged, not fatal (the next interval tries again, and
/// the fleet's view shows the silence).
fn put(publisher: &zenoh::pubsub::Publisher<'_>, report: &Report) {
    match serde_json::to_vec(report) {
        Ok(bytes) => {
            if let Err(e) = publisher.put(bytes).wait() {
                tracing::warn!("the state could not be published: {e}");
            }
        }
        Err(e) => tracing::warn!("the state could not be written as JSON: {e}"),
    }
}

/// The stops queryable's state.
struct Stops {
    list_key: String,
    dir: Option<PathBuf>,
    max_bytes: u64,
    limit: Mutex<RateLimit>,
}

impl Stops {
    /// Answers one query: the list for `…/stops` (or a query that covers it), one file for
    /// exactly `…/stops/<id>`, an error saying why for anything else.
    fn answer(&self, q: &zenoh::query::Query) {
        let key = q.key_expr().as_str().to_string();
        let list_ke = match zenoh::key_expr::KeyExpr::new(self.list_key.as_str()) {
            Ok(k) => k,
            Err(_) => return,
        };
        if q.key_expr().intersects(&list_ke) {
            let list = match &self.dir {
                Some(d) => stops::list(d, self.max_bytes),
                None => Vec::new(),
            };
            let body = serde_json::to_vec(&list).unwrap_or_else(|_| b"[]".to_vec());
            let _ = q
                .reply(list_ke, body)
                .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
                .wait();
        }
        let Some(id) = key.strip_prefix(&format!("{}/", self.list_key)) else {
            return;
        };
        if id.contains('*') || id.contains('$') {
            // A wildcard over the files: answered by the list above, never by every file.
            return;
        }
        let granted = self
            .limit
            .lock()
            .map(|mut l| l.allow(monotonic_ns()))
            .unwrap_or(false);
        let result = if granted {
            stops::fetch(self.dir.as_deref(), id, self.max_bytes)
        } else {
            Err(StopRefused::RateLimited(
                self.limit.lock().map_or(0, |l| l.per_min()),
            ))
        };
        match result {
            Ok(bytes) => {
                tracing::info!("recording {id} sent ({} bytes)", bytes.len());
                let _ = q.reply(key.clone(), bytes).wait();
            }
            Err(e) => {
                tracing::info!("recording {id} refused: {e}");
                let _ = q.reply_err(e.to_string()).wait();
            }
        }
    }
}
