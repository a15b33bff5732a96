//! What the adapter has seen of each topic it reads: when it last spoke, whether its silence and
//! a wrong type were said, and when a drop was last logged — so that each is said once, or at
//! most once per interval, never per message. Pure: every time is passed in.

/// A configured topic silent this long is reported (once, until it speaks).
pub const SILENCE_NS: u64 = 2_000_000_000;
/// Drop reports per stream: at most one line per this interval, with the counts since.
pub const DROP_LOG_NS: u64 = 5_000_000_000;

/// A topic the adapter reads: its name, the type it expects, and what it has seen of it.
#[derive(Clone, Debug)]
pub struct Watched {
    /// The topic.
    pub topic: String,
    /// The DDS type it expects ("a pose": any of the pose types).
    pub expects: &'static str,
    last_message_ns: u64,
    silent_reported: bool,
    wrong_type_reported: Option<String>,
    last_drop_log_ns: Option<u64>,
    drops_at_last_log: u64,
}

/// A change of a topic's silence.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Silence {
    /// It has been silent for [`SILENCE_NS`]: say so (once).
    Began,
    /// It speaks again after a reported silence.
    Ended,
}

impl Watched {
    /// Watching `topic` from `now` (its silence counts from here).
    pub fn new(topic: &str, expects: &'static str, now: u64) -> Watched {
        Watched {
            topic: topic.to_string(),
            expects,
            last_message_ns: now,
            silent_reported: false,
            wrong_type_reported: None,
            last_drop_log_ns: None,
            drops_at_last_log: 0,
        }
    }

    /// A message arrived at `now`.
    pub fn heard(&mut self, now: u64) {
        self.last_message_ns = now;
    }

    /// Whether its silence began or ended at `now` (each said once).
    pub fn silence(&mut self, now: u64) -> Option<Silence> {
        let silent = now.saturating_sub(self.last_message_ns) > SILENCE_NS;
        match (silent, self.silent_reported) {
            (true, false) => {
                self.silent_reported = true;
                Some(Silence::Began)
            }
            (false, true) => {
                self.silent_reported = false;
                Some(Silence::Ended)
            }
            _ => None,
        }
    }

    /// A writer of type `t` that cannot be read: true the first time for that type.
    pub fn wrong_type(&mut self, t: &str) -> bool {
        if self.wrong_type_reported.as_deref() == Some(t) {
            return false;
        }
        self.wrong_type_reported = Some(t.to_string());
        true
    }

    /// A message was dropped at `now`, `dropped` in all: `Some(dropped since the last line)`
    /// when a line is due (the first drop, then at most one per [`DROP_LOG_NS`]).
    pub fn drop_line(&mut self, now: u64, dropped: u64) -> Option<u64> {
        let due = self
            .last_drop_log_ns
            .is_none_or(|t| now.saturating_sub(t) >= DROP_LOG_NS);
        if !due {
            return None;
        }
        let since = dropped.saturating_sub(self.drops_at_last_log);
        self.last_drop_log_ns = Some(now);
        self.drops_at_last_log = dropped;
        Some(since)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn silence_is_said_once_and_its_end_once() {
        let mut w = Watched::new("/joint_states", "JointState", 0);
        assert_eq!(w.silence(2 * S), None, "not yet beyond 2 s");
        assert_eq!(w.silence(2 * S + 1), Some(Silence::Began));
        assert_eq!(w.silence(10 * S), None, "said once");
        w.heard(11 * S);
        assert_eq!(w.silence(11 * S), Some(Silence::Ended));
        assert_eq!(w.silence(12 * S), None);
    }

    #[test]
    fn a_flood_of_drops_is_one_line_per_interval_with_the_count() {
        let mut w = Watched::new("/amcl_pose", "a pose", 0);
        assert_eq!(w.drop_line(S, 1), Some(1), "the first drop is said at once");
        for k in 2..1000 {
            assert_eq!(w.drop_line(S + k * 1000, k), None);
        }
        assert_eq!(w.drop_line(6 * S, 1000), Some(999), "then the count since");
    }

    #[test]
    fn a_wrong_type_is_said_once_per_type() {
        let mut w = Watched::new("/imu/data", "Imu", 0);
        assert!(w.wrong_type("std_msgs::msg::dds_::String_"));
        assert!(!w.wrong_type("std_msgs::msg::dds_::String_"));
        assert!(w.wrong_type("std_msgs::msg::dds_::Bool_"));
    }
}
