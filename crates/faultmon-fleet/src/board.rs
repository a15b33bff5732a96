//! What the fleet's view knows: every robot heard from, its last word and whether it is still
//! there. Pure: the reports, the liveliness changes and the times are passed in, so the
//! terminal table and the web page show the same rows, and a test can build any board.
//!
//! A robot is shown UNKNOWN — with its last word and that word's age — when its liveliness
//! token is gone (the sidecar died, or its link was silent for the lease), or when it has not
//! published for `silent_ms` (a sidecar that is alive but stuck). A view never shows OK for a
//! robot it cannot hear.

use crate::report::Report;
use serde::Serialize;
use std::collections::BTreeMap;

/// What the view shows for a robot it cannot hear.
pub const UNKNOWN: &str = "UNKNOWN";

/// One robot's row.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The robot's name.
    pub robot: String,
    /// What the view shows: the report's state, or [`UNKNOWN`].
    pub shown: String,
    /// Its last report, if any came.
    pub last: Option<Report>,
    /// Age of the last report at the board's time (ms), if any came.
    pub age_ms: Option<u64>,
    /// Whether its liveliness token is present.
    pub alive: bool,
}

impl Row {
    /// Stopped robots first: FAULT, STALE, NO_MONITOR, UNKNOWN, then OK.
    fn rank(&self) -> u8 {
        match self.shown.as_str() {
            "FAULT" => 0,
            "STALE" => 1,
            "NO_MONITOR" => 2,
            UNKNOWN => 3,
            _ => 4,
        }
    }

    /// The cause column: the causes, with the attribution.
    pub fn cause(&self) -> String {
        let Some(r) = &self.last else {
            return String::new();
        };
        let mut s = r.causes.join(",");
        if let Some(a) = &r.attribution {
            if !s.is_empty() {
                s.push(' ');
            }
            s.push_str(&format!("(source: {a})"));
        }
        s
    }

    /// The wheel column: name and ε̂.
    pub fn wheel(&self) -> String {
        match self
            .last
            .as_ref()
            .and_then(|r| r.wheel.clone().map(|w| (w, r.epsilon)))
        {
            Some((w, Some(e))) => format!("{w} ε̂={e:+.3}"),
            Some((w, None)) => w,
            None => String::new(),
        }
    }
}

#[derive(Debug, Clone, Default)]
struct Robot {
    last: Option<(Report, u64)>,
    alive: bool,
}

/// Every robot heard from.
#[derive(Debug, Clone)]
pub struct Board {
    robots: BTreeMap<String, Robot>,
    silent_ms: u64,
}

impl Board {
    /// A board that shows a robot UNKNOWN after `silent_ms` without a report.
    pub fn new(silent_ms: u64) -> Board {
        Board {
            robots: BTreeMap::new(),
            silent_ms,
        }
    }

    /// A report arrived at `now_ms` (the view's wall clock). A report whose name is not the
    /// robot of its key is the caller's to refuse; here the report's own name is used.
    pub fn on_report(&mut self, r: Report, now_ms: u64) {
        let e = self.robots.entry(r.robot.clone()).or_default();
        e.last = Some((r, now_ms));
    }

    /// A robot's liveliness token appeared (`true`) or went (`false`).
    pub fn on_alive(&mut self, robot: &str, alive: bool) {
        self.robots.entry(robot.to_string()).or_default().alive = alive;
    }

    /// The rows at `now_ms`, stopped robots first, then by name.
    pub fn rows(&self, now_ms: u64) -> Vec<Row> {
        let mut v: Vec<Row> = self
            .robots
            .iter()
            .map(|(name, r)| self.row_of(name, r, now_ms))
            .collect();
        v.sort_by(|a, b| a.rank().cmp(&b.rank()).then(a.robot.cmp(&b.robot)));
        v
    }

    /// One robot's row at `now_ms` (what a view redraws when only that robot was heard).
    pub fn row(&self, robot: &str, now_ms: u64) -> Option<Row> {
        self.robots
            .get(robot)
            .map(|r| self.row_of(robot, r, now_ms))
    }

    fn row_of(&self, name: &str, r: &Robot, now_ms: u64) -> Row {
        let age = r.last.as_ref().map(|(_, at)| now_ms.saturating_sub(*at));
        let heard = r.alive && age.is_some_and(|a| a <= self.silent_ms);
        Row {
            robot: name.to_string(),
            shown: match (&r.last, heard) {
                (Some((rep, _)), true) => rep.state.clone(),
                _ => UNKNOWN.to_string(),
            },
            last: r.last.as_ref().map(|(rep, _)| rep.clone()),
            age_ms: age,
            alive: r.alive,
        }
    }
}

/// The robot named by a key `faultmon/<robot>/<what>`.
pub fn robot_of_key<'a>(key: &'a str, what: &str) -> Option<&'a str> {
    let rest = key.strip_prefix("faultmon/")?;
    let (robot, tail) = rest.split_once('/')?;
    (tail == what && !robot.is_empty()).then_some(robot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::SCHEMA_ID;

    fn report(robot: &str, state: &str) -> Report {
        Report {
            schema: SCHEMA_ID.into(),
            robot: robot.into(),
            seq: 1,
            state: state.into(),
            causes: vec![],
            attribution: None,
            wheel: None,
            epsilon: None,
            min_probability: None,
            since_unix_ms: 0,
            latched: state == "FAULT",
            resets: 0,
            last_stop_time_s: None,
            config_hash: String::new(),
            tuning: None,
            published_unix_ms: 0,
        }
    }

    #[test]
    fn stopped_first_and_a_robot_not_heard_is_unknown_never_ok() {
        let mut b = Board::new(3000);
        for (n, s) in [
            ("a", "OK"),
            ("b", "FAULT"),
            ("c", "OK"),
            ("d", "NO_MONITOR"),
        ] {
            b.on_report(report(n, s), 1000);
            b.on_alive(n, true);
        }
        let order: Vec<String> = b.rows(1500).into_iter().map(|r| r.robot).collect();
        assert_eq!(order, ["b", "d", "a", "c"]);
        // c's token goes: UNKNOWN at once, its last word kept.
        b.on_alive("c", false);
        let rows = b.rows(1600);
        let c = rows.iter().find(|r| r.robot == "c").unwrap();
        assert_eq!(c.shown, UNKNOWN);
        assert_eq!(c.last.as_ref().unwrap().state, "OK");
        assert_eq!(c.age_ms, Some(600));
        // a alive but silent beyond silent_ms: UNKNOWN too.
        b.on_report(report("b", "FAULT"), 4500);
        let rows = b.rows(4500);
        assert_eq!(rows.iter().find(|r| r.robot == "a").unwrap().shown, UNKNOWN);
        assert_eq!(rows[0].robot, "b");
        // A token without a report yet: UNKNOWN.
        b.on_alive("e", true);
        assert_eq!(
            b.rows(4500).iter().find(|r| r.robot == "e").unwrap().shown,
            UNKNOWN
        );
    }

    #[test]
    fn keys_name_their_robot() {
        assert_eq!(robot_of_key("faultmon/r1/state", "state"), Some("r1"));
        assert_eq!(robot_of_key("faultmon/r1/alive", "state"), None);
        assert_eq!(robot_of_key("faultmon//state", "state"), None);
        assert_eq!(robot_of_key("other/r1/state", "state"), None);
    }
}
