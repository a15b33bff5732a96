//! `faultmon-lab replay --recording FILE.mcap`: a flight recording fed back through the daemon's own
//! engine, with the config it was recorded with, at the arrival times it was recorded with; every
//! safety state the daemon published is compared with the one the replay publishes at the same
//! instant, and the recorded transition must come out the same — same state, same cause, at the
//! same input stamp. A recording that does not start at the daemon's start or a reset lacks the
//! statistics before it: then the replay is reported, but cannot promise the same states.

use crate::error::LabError;
use faultmon_config::exit::Exit;
use faultmon_config::Config;
use faultmon_contract::{cause, state, SafetyState};
use faultmon_engine::Engine;
use faultmon_flight_file::{self as file, Input};
use std::path::Path;

/// What a replay of a recording found.
#[derive(Clone, Debug, PartialEq)]
pub struct Reproduction {
    /// States compared.
    pub states: usize,
    /// Of those, identical in state, cause and input stamp.
    pub identical: usize,
    /// The first that differed: (recorded, replayed).
    pub first_difference: Option<(SafetyState, SafetyState)>,
    /// The recorded transition came out the same.
    pub transition_reproduced: bool,
    /// The recording holds every input since the statistics were last cleared.
    pub complete_history: bool,
}

fn same(a: &SafetyState, b: &SafetyState) -> bool {
    a.state == b.state && a.cause == b.cause && a.input_stamp_ns == b.input_stamp_ns
}

/// Replays recording `rec` (read by [`file::read`]) through a fresh engine.
pub fn reproduce(rec: &file::Recorded, origin: &str) -> Result<Reproduction, LabError> {
    let cfg = Config::from_toml(&rec.config_toml, origin)?;
    let start = if rec.complete_history && rec.daemon_start_ns >= rec.from_ns {
        rec.daemon_start_ns
    } else {
        rec.from_ns
    };
    let mut engine = Engine::new(cfg, start);
    if let Some(first) = rec.states.first() {
        if first.cause & cause::LATCHED_BEFORE_RESTART != 0 {
            engine.restore_latch(Some(first.cause));
        }
    }
    let mut out = Reproduction {
        states: 0,
        identical: 0,
        first_difference: None,
        transition_reproduced: false,
        complete_history: rec.complete_history,
    };
    let mut k = 0;
    let feed = |engine: &mut Engine, k: &mut usize, until: u64| {
        while let Some((at, input)) = rec.inputs.get(*k).filter(|(at, _)| *at <= until) {
            match input {
                Input::Encoder(s) => engine.on_encoder(s, *at),
                Input::Pose(p) => engine.on_pose(p, *at),
                Input::Imu(s) => engine.on_imu(s, *at),
                Input::Reset(r) => {
                    // The recording keeps when a request was read, not when it arrived: read
                    // as if the daemon had been prompt (its verdict on it is recorded beside).
                    engine.on_reset(&r.request, r.publisher, *at, *at);
                }
            }
            *k += 1;
        }
    };
    for recorded in &rec.states {
        feed(&mut engine, &mut k, recorded.stamp_ns);
        let replayed = engine.safety_state(recorded.stamp_ns);
        out.states += 1;
        if same(recorded, &replayed) {
            out.identical += 1;
        } else if out.first_difference.is_none() {
            out.first_difference = Some((*recorded, replayed));
        }
        let is_trigger = match file::trigger_of(&rec.trigger) {
            Some(faultmon_flight_file::Trigger::Reset) => {
                recorded.stamp_ns >= rec.event_at_ns && !out.transition_reproduced
            }
            _ => recorded.stamp_ns == rec.event_at_ns,
        };
        if is_trigger && same(recorded, &replayed) {
            out.transition_reproduced = true;
        }
    }
    Ok(out)
}

/// `faultmon-lab replay --recording FILE`: prints what the recording holds and whether the replay
/// reproduces it; exit 0 when the transition is reproduced, 1 when not.
pub fn replay_recording(path: &Path) -> Result<Exit, LabError> {
    let rec = file::read(path).map_err(|e| match e {
        file::FileError::Io(source) => {
            LabError::Recording(crate::recording::RecordingError::Read {
                path: path.to_path_buf(),
                source,
            })
        }
        e => LabError::BlackBox {
            path: path.to_path_buf(),
            msg: e.to_string(),
        },
    })?;
    let r = reproduce(&rec, &path.display().to_string())?;
    let secs = |t: u64| t.saturating_sub(rec.from_ns) as f64 * 1e-9;
    println!(
        "recording {}: {} at {:.3} s into the window ({} -> {}, cause {}, input stamp {} ns); {} inputs, {} states",
        path.display(),
        rec.trigger,
        secs(rec.event_at_ns),
        rec.states
            .iter()
            .rev()
            .find(|s| s.stamp_ns < rec.event_at_ns)
            .map_or("START", |s| state::name(s.state)),
        rec.event_state,
        cause::names(rec.event_cause, "|"),
        rec.event_input_stamp_ns,
        rec.inputs.len(),
        rec.states.len()
    );
    match rec.stop {
        Some(file::StopSeen {
            started_ns,
            stopped_ns: Some(stopped),
            distance_m,
            ..
        }) => println!(
            "  stop (measured by faultmon-ros): every wheel still {:.3} s after motion was disallowed ({:+.3} s from the event), {:.3} m rolled meanwhile",
            stopped.saturating_sub(started_ns) as f64 * 1e-9,
            (stopped as f64 - rec.event_at_ns as f64) * 1e-9,
            distance_m.unwrap_or(f64::NAN)
        ),
        Some(s) => println!(
            "  stop (measured by faultmon-ros): NOT complete at the window's end, {:.3} s after motion was disallowed{}",
            rec.states.last().map_or(0, |l| l.stamp_ns).saturating_sub(s.started_ns) as f64 * 1e-9,
            if s.overdue { " (past ros.adapter.stop_timeout_s)" } else { "" }
        ),
        None => {}
    }
    for (at, caller, outcome) in &rec.ros_resets {
        println!(
            "  reset over ROS 2 at {:.3} s from {}: {outcome}",
            secs(*at),
            if caller.is_empty() {
                "(unknown)"
            } else {
                caller
            }
        );
    }
    if !r.complete_history {
        println!("  the window starts after the daemon's start and after the last reset: the statistics before it are not in the file, so the replay may differ");
    }
    println!(
        "  replayed with the recorded config: {} of {} published states identical (state, cause, input stamp)",
        r.identical, r.states
    );
    if let Some((a, b)) = r.first_difference {
        println!(
            "  first difference at {:.3} s: recorded {} {} input {} / replayed {} {} input {}",
            secs(a.stamp_ns),
            state::name(a.state),
            cause::names(a.cause, "|"),
            a.input_stamp_ns,
            state::name(b.state),
            cause::names(b.cause, "|"),
            b.input_stamp_ns
        );
    }
    if r.transition_reproduced {
        println!(
            "  the recorded transition is reproduced: same state, same cause, same input stamp"
        );
        Ok(Exit::Success)
    } else {
        println!("  the recorded transition is NOT reproduced");
        Ok(Exit::NotOk)
    }
}
