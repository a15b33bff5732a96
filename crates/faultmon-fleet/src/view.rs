//! `faultmon-fleet view`: the fleet as a live table in the terminal (robot, state, cause,
//! wheel, since, last stop, alive), stopped robots first; or, with `--json`, one line per
//! change of a row, for scripts and the tests.

use crate::board::{robot_of_key, Board, Row};
use crate::report::Report;
use crate::{unix_ms, FleetError};
use faultmon_config::signals::Signals;
use std::io::Write;
use std::sync::mpsc;
use std::time::Duration;
use zenoh::Wait;

/// What the subscribers hand to the view's loop.
#[derive(Debug)]
pub enum Heard {
    /// A state document on `faultmon/<robot>/state`.
    Report(String, Vec<u8>),
    /// A robot's liveliness token appeared or went.
    Alive(String, bool),
}

/// The subscriptions every view holds: the states and the liveliness tokens of every robot,
/// the tokens already present included. Dropping the pair ends them.
pub struct Listening {
    _states: zenoh::pubsub::Subscriber<()>,
    _alive: zenoh::pubsub::Subscriber<()>,
}

/// Subscribes `session` to every robot; what is heard goes to `tx`.
pub fn listen(session: &zenoh::Session, tx: mpsc::Sender<Heard>) -> Result<Listening, FleetError> {
    let z = |what: &str, e: zenoh::Error| FleetError::Zenoh(format!("{what}: {e}"));
    let t = tx.clone();
    let states = session
        .declare_subscriber("faultmon/*/state")
        .callback(move |s| {
            let _ = t.send(Heard::Report(
                s.key_expr().as_str().to_string(),
                s.payload().to_bytes().into_owned(),
            ));
        })
        .wait()
        .map_err(|e| z("subscribe to faultmon/*/state", e))?;
    let alive = session
        .liveliness()
        .declare_subscriber("faultmon/*/alive")
        .history(true)
        .callback(move |s| {
            if let Some(robot) = robot_of_key(s.key_expr().as_str(), "alive") {
                let _ = tx.send(Heard::Alive(
                    robot.to_string(),
                    s.kind() == zenoh::sample::SampleKind::Put,
                ));
            }
        })
        .wait()
        .map_err(|e| z("subscribe to faultmon/*/alive", e))?;
    Ok(Listening {
        _states: states,
        _alive: alive,
    })
}

/// Applies one thing heard to the board; returns the robot it changed. A document that is
/// not a report, or that names another robot than its key, is refused (`None`).
pub fn apply(board: &mut Board, heard: Heard, now_ms: u64) -> Option<String> {
    match heard {
        Heard::Alive(robot, alive) => {
            board.on_alive(&robot, alive);
            Some(robot)
        }
        Heard::Report(key, bytes) => {
            let robot = robot_of_key(&key, "state")?.to_string();
            match serde_json::from_slice::<Report>(&bytes) {
                Ok(r) if r.robot == robot => {
                    board.on_report(r, now_ms);
                    Some(robot)
                }
                _ => None,
            }
        }
    }
}

/// What a `--json` line says of a row (the parts whose change is printed).
fn line_of(r: &Row) -> serde_json::Value {
    serde_json::json!({
        "robot": r.robot, "shown": r.shown, "alive": r.alive,
        "causes": r.last.as_ref().map(|l| l.causes.clone()),
        "attribution": r.last.as_ref().and_then(|l| l.attribution.clone()),
        "wheel": r.last.as_ref().and_then(|l| l.wheel.clone()),
        "state": r.last.as_ref().map(|l| l.state.clone()),
    })
}

/// The table as text, `now_ms` the view's clock.
pub fn table(rows: &[Row], now_ms: u64) -> String {
    let mut out = format!(
        "{:<20} {:<11} {:<40} {:<22} {:>9} {:>9} {:<6}\n",
        "ROBOT", "STATE", "CAUSE", "WHEEL", "SINCE", "LAST STOP", "ALIVE"
    );
    for r in rows {
        let since = r.last.as_ref().map_or(String::new(), |l| {
            age_text(now_ms.saturating_sub(l.since_unix_ms))
        });
        let stop = r
            .last
            .as_ref()
            .and_then(|l| l.last_stop_time_s)
            .map_or(String::new(), |t| format!("{t:.2} s"));
        let alive = match (r.alive, r.age_ms) {
            (true, _) => "yes".to_string(),
            (false, Some(a)) => format!("no ({} ago)", age_text(a)),
            (false, None) => "no".to_string(),
        };
        out.push_str(&format!(
            "{:<20} {:<11} {:<40} {:<22} {:>9} {:>9} {:<6}\n",
            r.robot,
            r.shown,
            r.cause(),
            r.wheel(),
            since,
            stop,
            alive
        ));
    }
    out
}

/// 42 s, 17 min, 3 h.
fn age_text(ms: u64) -> String {
    let s = ms / 1000;
    if s < 120 {
        format!("{s} s")
    } else if s < 7200 {
        format!("{} min", s / 60)
    } else {
        format!("{} h", s / 3600)
    }
}

/// Runs the view until SIGTERM/SIGINT (or the terminal's end).
pub fn run(
    session: &zenoh::Session,
    json: bool,
    silent_ms: u64,
    signals: &Signals,
) -> Result<(), FleetError> {
    let (tx, rx) = mpsc::channel();
    let _listening = listen(session, tx)?;
    let mut board = Board::new(silent_ms);
    let mut printed: std::collections::BTreeMap<String, serde_json::Value> = Default::default();
    let mut out = std::io::stdout();
    let (mut last_sweep, mut last_draw) = (0u64, 0u64);
    while !signals.stop_requested() {
        let heard = rx.recv_timeout(Duration::from_millis(100));
        let now = unix_ms();
        let mut touched = std::collections::BTreeSet::new();
        for h in heard
            .into_iter()
            .chain(std::iter::from_fn(|| rx.try_recv().ok()))
        {
            if let Some(robot) = apply(&mut board, h, now) {
                touched.insert(robot);
            }
        }
        // Every robot heard from is looked at at once; every row, for what time alone changes
        // (a robot falling silent), a few times a second: the cost per message is one row,
        // not the fleet.
        let written = if json {
            let sweep = now.saturating_sub(last_sweep) >= 250;
            if sweep {
                last_sweep = now;
            }
            let rows: Vec<Row> = if sweep {
                board.rows(now)
            } else {
                touched.iter().filter_map(|r| board.row(r, now)).collect()
            };
            let mut w = Ok(());
            for r in &rows {
                let l = line_of(r);
                if printed.get(&r.robot) != Some(&l) {
                    let mut v = l.clone();
                    v["at_unix_ms"] = now.into();
                    w = w.and(writeln!(out, "{v}"));
                    printed.insert(r.robot.clone(), l);
                }
            }
            w.and(out.flush())
        } else if now.saturating_sub(last_draw) >= 500 {
            last_draw = now;
            write!(out, "\x1b[H\x1b[2J{}", table(&board.rows(now), now)).and(out.flush())
        } else {
            Ok(())
        };
        if written.is_err() {
            // The terminal or the pipe is gone: nobody is looking.
            return Ok(());
        }
    }
    Ok(())
}
