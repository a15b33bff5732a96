//! The adapter's loop: the ROS 2 node ([`crate::connection`], over DDS with `ros2-client`), the
//! daemon's services (over iceoryx2, with `faultmon-client`), and between them the pure mapping
//! of [`crate::inputs`], [`crate::graph`], [`crate::reset_gate`] and [`crate::verdict`].
//!
//! The loop is a state (`Loop`) and its phases, run in order at each wake-up (`Loop::step`); its
//! threads (the waiter, the state watcher, the reset worker) and how it cannot die silently:
//! `docs/ros2.md`, "Inside the adapter".

use crate::connection::{
    self as conn, dds_topic, drain, ros_type, CommandSub, Connection, PoseKind, PoseSub,
    TriggerResponse,
};
use crate::error::{ros, AdapterError};
use crate::graph::{Change, Guid, OwnTopic};
use crate::inputs::{Dropped, Inputs, Stream};
use crate::report::{self, Report};
use crate::reset_gate::{self, Authorization, Standstill};
use crate::stop_path::{self, MuxParams, Rearm, StopMeter, Value};
use crate::verdict;
use crate::watch::{Silence, Watched, DROP_LOG_NS, SILENCE_NS};
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self, input_limits, Publishers, Sender};
use faultmon_client::{request_reset, ResetOutcome, SafetyClient, StatusClient};
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use faultmon_contract::{
    ros_reset, state, EncoderSample, ImuSample, PoseSample, RosStatus, SafetyState,
};
use faultmon_ros_map::msgs::{self, Bool, DiagnosticArray, Header, Time};
use ros2_client::dds::rustdds::mio1::{Events, Waker};
use ros2_client::RmwRequestId;
use std::sync::mpsc;
use std::time::Duration;

/// How long a reset waits for the daemon's confirmation.
const RESET_TIMEOUT: Duration = Duration::from_secs(2);
/// Discovery is read this often (a foreign writer on the lock is reported within a second).
const DISCOVERY_NS: u64 = 250_000_000;
/// The adapter's own lock (50 Hz by default) unheard this long: its DDS is deaf, the adapter
/// exits (systemd restarts it). Counted from the later of the last echo and the loop's own
/// resumption, so that a process stopped for a while (SIGSTOP, a debugger) gets this long to
/// hear itself again.
const DEAF_NS: u64 = 750_000_000;
/// A loop that did not run for this long was stopped (or starved): its deafness is counted
/// from when it runs again.
const RESUMED_NS: u64 = 200_000_000;
/// At start, the first echo may take this long (discovery of its own reader).
const FIRST_ECHO_NS: u64 = 10_000_000_000;
/// Reset requests logged per second at most (each beyond is counted in the next line).
const RESET_LOG_PER_S: u32 = 10;

fn realtime_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

/// `FAULTMON_TEST_CLOCK_STEP=SECONDS@EPOCH_S` (with the `test-hooks` feature): from the system
/// time `EPOCH_S` on, the adapter reads the system clock `SECONDS` later, as if it had stepped —
/// the tests' stand-in for an NTP step they cannot make on a shared machine.
#[cfg(feature = "test-hooks")]
fn clock_step_hook() -> Option<(i64, u64)> {
    let v = std::env::var("FAULTMON_TEST_CLOCK_STEP").ok()?;
    let (s, at) = v.split_once('@')?;
    Some((
        (s.parse::<f64>().ok()? * 1e9) as i64,
        (at.parse::<f64>().ok()? * 1e9) as u64,
    ))
}

#[cfg(not(feature = "test-hooks"))]
fn clock_step_hook() -> Option<(i64, u64)> {
    None
}

struct Shm {
    encoders: Sender<EncoderSample>,
    pose: Sender<PoseSample>,
    imu: Option<Sender<ImuSample>>,
    /// What the adapter knows of the ROS 2 side, for the black box and `faultmon-top`.
    ros_status: Sender<RosStatus>,
    ros_status_failures: u64,
}

impl Shm {
    fn open(cfg: &Config) -> Result<Shm, AdapterError> {
        let domain = &cfg.daemon.domain;
        let iox = domain.iceoryx2()?;
        let node = ports::node(&iox, &format!("{}-ros", domain.node_name))?;
        let limits = input_limits(cfg.daemon.input_buffer);
        let shared = Publishers::Shared;
        Ok(Shm {
            encoders: Sender::open(&node, &domain.encoder_service, None, limits, shared)?,
            pose: Sender::open(&node, &domain.pose_service, None, limits, shared)?,
            imu: match &cfg.imu {
                Some(i) => Some(Sender::open(&node, &i.service, None, limits, shared)?),
                None => None,
            },
            ros_status: Sender::open(
                &node,
                &domain.ros_status_service(),
                None,
                ports::ROS_STATUS_LIMITS,
                shared,
            )?,
            ros_status_failures: 0,
        })
    }

    /// Publishes the report when it changed or is due; a failure is logged (at powers of two:
    /// the status is for people, never on the safety path).
    fn report(&mut self, report: &mut Report, now: u64) {
        if let Some(s) = report.due(now) {
            if let Err(e) = self.ros_status.send(s) {
                self.ros_status_failures += 1;
                if self.ros_status_failures.is_power_of_two() {
                    tracing::error!(
                        failures = self.ros_status_failures,
                        "cannot publish the adapter's status on shared memory: {e}"
                    );
                }
            }
        }
    }
}

/// Requests to the daemon waiting for the worker's answer.
struct Resets {
    auth: Authorization,
    still: Standstill,
    waiting: Vec<RmwRequestId>,
    running: bool,
    tx: mpsc::Sender<TriggerResponse>,
    rx: mpsc::Receiver<TriggerResponse>,
    log_second: u64,
    logged_this_second: u32,
    unlogged: u64,
}

impl Resets {
    /// One line per request, at most [`RESET_LOG_PER_S`] a second (a flood is counted).
    fn log(&mut self, now: u64, line: impl FnOnce(u64)) {
        let second = now / 1_000_000_000;
        if second != self.log_second {
            self.log_second = second;
            self.logged_this_second = 0;
        }
        if self.logged_this_second < RESET_LOG_PER_S {
            self.logged_this_second += 1;
            line(std::mem::take(&mut self.unlogged));
        } else {
            self.unlogged += 1;
        }
    }
}

/// What the adapter knows of the stop path behind its lock ([`crate::stop_path`]).
struct Armed {
    /// The rules broken at the last check (`None`: twist_mux has not answered yet).
    failures: Option<Vec<String>>,
    next_check: u64,
    /// A `list_parameters` request in flight, since when.
    listing: Option<u64>,
    /// A `get_parameters` request in flight: since when, and the names asked for.
    getting: Option<(u64, Vec<String>)>,
    mux: Option<MuxParams>,
    use_stamped: bool,
    base_writers: Vec<Guid>,
    reported: Option<Vec<String>>,
}

impl Armed {
    fn evaluate(&mut self, a: &faultmon_config::raw::RawRosAdapter) {
        if let Some(m) = &self.mux {
            self.failures = Some(stop_path::check(
                m,
                &a.lock_topic,
                &a.stop_topic,
                &a.base_command_topic,
                &self.base_writers,
            ));
        }
    }
}

fn param_value(v: &ros2_client::parameters::raw::ParameterValue) -> Value {
    match v.ptype {
        2 => Value::Int(v.int_value),
        3 => Value::Double(v.double_value),
        4 => Value::Text(v.string_value.clone()),
        _ => Value::Other,
    }
}

/// Everything the loop keeps between wake-ups: the connections on both sides, the pure parts'
/// state ([`Inputs`], [`Resets`], [`Armed`], [`Rearm`], [`StopMeter`], [`Report`]) and the timers.
/// Each wake-up runs its phases in order ([`Loop::step`]).
struct Loop<'a> {
    a: &'a faultmon_config::raw::RawRosAdapter,
    ros_cfg: &'a faultmon_config::raw::RawRos,
    domain: faultmon_client::Domain,
    c: Connection,
    shm: Shm,
    safety: SafetyClient,
    status: StatusClient,
    inputs: Inputs,
    watched: Vec<Watched>,
    resets: Resets,
    armed: Armed,
    rearm: Rearm,
    meter: StopMeter,
    report: Report,
    own_topics: [OwnTopic; 3],
    own_dds: [String; 3],
    events: Events,
    use_tf: bool,
    wheel_names: Vec<String>,
    auth: Authorization,
    lock_period_ns: u64,
    diag_period_ns: u64,
    arm_period: u64,
    hardware_id: String,
    step_hook: Option<(i64, u64)>,
    watchdog_ns: Option<u64>,
    start: u64,
    last_echo_ns: Option<u64>,
    last_iteration_ns: u64,
    resumed_ns: u64,
    next_lock: u64,
    next_diag: u64,
    next_discovery: u64,
    last_ping: u64,
    last_locked: Option<bool>,
    last_state: Option<(u32, u32, bool, usize)>,
    pose_kind: Option<PoseKind>,
    pose_problem: Option<String>,
    changes: Vec<Change>,
    tf_out: Vec<PoseSample>,
    tf_chain_reported: u64,
    send_failures: u64,
    resets_seen: Option<u64>,
    ack_seen: bool,
    st: Option<faultmon_contract::Status>,
}

impl Loop<'_> {
    /// One wake-up: every phase, in order.
    fn step(&mut self) -> Result<(), AdapterError> {
        let now = self.wake()?;
        self.hear_itself(now)?;
        self.forward_inputs(now);
        self.check_stop_path(now);
        self.watch_commands(now);
        let daemon_allows = self.daemon_allows(now);
        let (problems, blocking, is_armed) = self.problems(now);
        self.publish(now, daemon_allows, &problems, blocking, is_armed);
        self.answer_resets(now);
        self.shm.report(&mut self.report, now);
        self.discover(now)
    }

    /// Waits for a subscription, the reset service, the state watcher or the lock's period; a
    /// loop that did not run for a while (stopped, starved) counts its deafness from now.
    fn wake(&mut self) -> Result<u64, AdapterError> {
        let now = monotonic_ns();
        let wait = self
            .next_lock
            .saturating_sub(now)
            .clamp(100_000, self.lock_period_ns);
        if let Err(e) = self
            .c
            .poll
            .poll(&mut self.events, Some(Duration::from_nanos(wait)))
        {
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(ros("waiting on the subscriptions", e));
            }
        }
        let now = monotonic_ns();
        if now.saturating_sub(self.last_iteration_ns) > RESUMED_NS {
            self.resumed_ns = now;
            tracing::warn!(
            stopped_s = now.saturating_sub(self.last_iteration_ns) as f64 * 1e-9,
            "the adapter's loop did not run for a while (stopped, or starved of CPU): locked until its DDS is heard again"
        );
        }
        self.last_iteration_ns = now;
        let mut real = realtime_ns();
        if let Some((by, from)) = self.step_hook {
            if real >= from {
                real = real.saturating_add_signed(by);
            }
        }
        if let crate::clock::ClockEvent::Step(by) = self.inputs.clocks(real, now) {
            tracing::warn!(
            step_s = by as f64 * 1e-9,
            steps = self.inputs.clock_steps(),
            "the system clock stepped: header stamps are re-based on the new offset; messages stamped before the step fall outside the daemon's tolerances and are dropped (counted)"
        );
        }
        Ok(now)
    }

    /// The adapter's own lock, heard back: its DDS works (else it exits, for a restart); the
    /// watchdog is fed only then.
    fn hear_itself(&mut self, now: u64) -> Result<(), AdapterError> {
        // The adapter's own lock, heard back: its DDS works.
        drain(&mut self.c.lock_echo, |r| {
            if r.is_ok() {
                self.last_echo_ns = Some(now);
            }
        });
        let deaf_for =
            now.saturating_sub(self.last_echo_ns.unwrap_or(self.start).max(self.resumed_ns));
        let deaf_limit = if self.last_echo_ns.is_some() {
            DEAF_NS
        } else {
            FIRST_ECHO_NS
        };
        if deaf_for > deaf_limit {
            let _ = self.c.lock.publish(Bool { data: true });
            self.report.set_state(
                0,
                Some("faultmon-ros does not hear its own lock: exiting (69) for a restart"),
            );
            self.shm.report(&mut self.report, now);
            return Err(AdapterError::Deaf {
                silent_s: deaf_for as f64 * 1e-9,
            });
        }
        if let Some(period) = self.watchdog_ns {
            if self.last_echo_ns.is_some() && deaf_for < DEAF_NS && now - self.last_ping >= period {
                let _ = sd_notify::notify(&[sd_notify::NotifyState::Watchdog]);
                self.last_ping = now;
            }
        }
        Ok(())
    }

    /// Inputs: every subscription drained on every wake-up (the poll is edge-triggered); each
    /// sample from its quantity's one writer forwarded to the daemon at once.
    fn forward_inputs(&mut self, now: u64) {
        // Inputs: every subscription drained on every wake-up (the poll is edge-triggered).
        self.forward_wheels(now);
        self.forward_poses(now);
        self.forward_transforms(now);
        self.forward_imu(now);
        for (quantity, writers) in self.inputs.new_conflicts.drain(..) {
            let list: Vec<String> = writers.iter().map(|w| w.to_string()).collect();
            tracing::error!(
                quantity = %quantity,
                writers = %list.join(", "),
                "{quantity} has more than one writer ({}): none of its samples is forwarded (the input goes STALE, locked) until one writer remains; a second publisher of the robot's own data is a forgery, a replay or a misconfiguration",
                list.join(", ")
            );
        }
    }

    /// The joint states: each wheel sample forwarded, watched for standing still (the reset's
    /// condition) and for the stop's end.
    fn forward_wheels(&mut self, now: u64) {
        drain(&mut self.c.wheels, |r| match r {
            Ok((js, writer)) => {
                self.watched[0].heard(now);
                match self.inputs.joint_state(&js, writer, now) {
                    Ok(s) => {
                        let angles = &s.position_rad[..s.wheel_count as usize];
                        self.resets.still.observe(s.stamp_ns, angles);
                        if let Some(stop) = self.meter.observe(s.stamp_ns, angles) {
                            tracing::info!(
                            stop_s = stop.time_s,
                            distance_m = stop.distance_m,
                            "stopped: every wheel below {} rad/s {:.3} s after motion was disallowed, {:.3} m rolled meanwhile",
                            self.a.stop_speed_rad_s,
                            stop.time_s,
                            stop.distance_m
                        );
                        }
                        sent(
                            &mut self.send_failures,
                            self.shm.encoders.send(s).map(|_| ()),
                        )
                    }
                    // Another part's joints (an arm): counted, nothing wrong.
                    Err(Dropped::OtherJoints) => {}
                    Err(d) => {
                        report_drop(&mut self.watched[0], Stream::Wheels, &d, &self.inputs, now)
                    }
                }
            }
            Err(why) => undecodable(
                &mut self.watched[0],
                Stream::Wheels,
                why,
                &mut self.inputs,
                now,
            ),
        });
        if self.inputs.wheels_in_conflict() {
            self.resets.still.clear();
        }
    }

    /// The pose topic, of whichever of its three types it was found with.
    fn forward_poses(&mut self, now: u64) {
        let w = &mut self.watched[1];
        let mut to = PoseOut {
            sender: &self.shm.pose,
            failures: &mut self.send_failures,
            now,
        };
        match &mut self.c.pose {
            Some(PoseSub::Covariance(s)) => drain(s, |r| match r {
                Ok((m, g)) => to.pose(
                    w,
                    &m.header,
                    &m.pose.pose,
                    Some(&m.pose.covariance),
                    g,
                    &mut self.inputs,
                ),
                Err(why) => undecodable(w, Stream::Pose, why, &mut self.inputs, now),
            }),
            Some(PoseSub::Stamped(s)) => drain(s, |r| match r {
                Ok((m, g)) => to.pose(w, &m.header, &m.pose, None, g, &mut self.inputs),
                Err(why) => undecodable(w, Stream::Pose, why, &mut self.inputs, now),
            }),
            Some(PoseSub::Odometry(s)) => drain(s, |r| match r {
                Ok((m, g)) => to.pose(
                    w,
                    &m.header,
                    &m.pose.pose,
                    Some(&m.pose.covariance),
                    g,
                    &mut self.inputs,
                ),
                Err(why) => undecodable(w, Stream::Pose, why, &mut self.inputs, now),
            }),
            None => {}
        }
    }

    /// `/tf` and `/tf_static` (with `ros.pose_topic = "/tf"`): the chain's poses forwarded.
    fn forward_transforms(&mut self, now: u64) {
        let Some((dynamic, fixed)) = &mut self.c.tf else {
            return;
        };
        let w = &mut self.watched[1];
        for (sub, is_static) in [(&mut *fixed, true), (&mut *dynamic, false)] {
            drain(sub, |r| {
                let (m, writer) = match r {
                    Ok(m) => m,
                    Err(why) => return undecodable(w, Stream::Pose, why, &mut self.inputs, now),
                };
                if !is_static {
                    w.heard(now);
                }
                self.tf_out.clear();
                let before = self.inputs.counters[Stream::Pose as usize];
                match self.inputs.tf(&m, is_static, writer, now, &mut self.tf_out) {
                    Ok(()) => {
                        for s in &self.tf_out {
                            sent(&mut self.send_failures, self.shm.pose.send(*s).map(|_| ()));
                        }
                    }
                    Err(e) => {
                        if now.saturating_sub(self.tf_chain_reported) > DROP_LOG_NS {
                            self.tf_chain_reported = now;
                            tracing::error!(
                                topic = "/tf",
                                "the transforms cannot give the pose: {e}"
                            );
                        }
                    }
                }
                let after = self.inputs.counters[Stream::Pose as usize];
                if after.invalid > before.invalid || after.writers > before.writers {
                    let d = Dropped::Invalid(
                        "a transform that is not a rotation, or of an edge with more than one writer".into(),
                    );
                    report_drop(w, Stream::Pose, &d, &self.inputs, now);
                }
            });
        }
    }

    /// The IMU topic, when the config has one.
    fn forward_imu(&mut self, now: u64) {
        let Some(s) = &mut self.c.imu else {
            return;
        };
        drain(s, |r| match r {
            Ok((m, writer)) => {
                self.watched[2].heard(now);
                match self.inputs.imu(&m, writer, now) {
                    Ok(x) => {
                        if let Some(sender) = &self.shm.imu {
                            sent(&mut self.send_failures, sender.send(x).map(|_| ()));
                        }
                    }
                    Err(d) => report_drop(&mut self.watched[2], Stream::Imu, &d, &self.inputs, now),
                }
            }
            Err(why) => undecodable(
                &mut self.watched[2],
                Stream::Imu,
                why,
                &mut self.inputs,
                now,
            ),
        });
    }

    /// The stop path: twist_mux's parameters, asked for every `arm_check_s`.
    fn check_stop_path(&mut self, now: u64) {
        // The stop path: twist_mux's parameters, asked for every arm_check_s.
        if self.a.require_armed {
            if now >= self.armed.next_check
                && self.armed.listing.is_none()
                && self.armed.getting.is_none()
            {
                self.armed.next_check = now + self.arm_period;
                let req = ros2_client::rcl_interfaces::ListParametersRequest {
                    prefixes: vec!["topics".into(), "locks".into()],
                    depth: 0,
                };
                if self.c.list_params.send_request(req).is_ok() {
                    self.armed.listing = Some(now);
                }
            }
            while let Ok(Some((_, r))) = self.c.list_params.receive_response() {
                if self.armed.listing.take().is_some() {
                    let mut names = r.result.names;
                    names.push("use_stamped".into());
                    let req = ros2_client::rcl_interfaces::GetParametersRequest {
                        names: names.clone(),
                    };
                    if self.c.get_params.send_request(req).is_ok() {
                        self.armed.getting = Some((now, names));
                    }
                }
            }
            while let Ok(Some((_, r))) = self.c.get_params.receive_response() {
                if let Some((_, names)) = self.armed.getting.take() {
                    let params: Vec<(String, Value)> = names
                        .into_iter()
                        .zip(r.values.iter().map(param_value))
                        .collect();
                    self.armed.use_stamped = r
                        .values
                        .last()
                        .is_some_and(|v| v.ptype == 1 && v.boolean_value);
                    let mux = MuxParams::from_parameters(&params);
                    for i in &mux.inputs {
                        if i.topic != self.a.stop_topic {
                            // A name ROS 2 refuses is twist_mux's problem, not a reason to stop
                            // the adapter: said, and that input is not watched for the re-arm.
                            if let Err(e) = self.c.watch_command(
                                "twist_mux topics.*.topic",
                                &i.topic,
                                self.armed.use_stamped,
                            ) {
                                tracing::error!(input = %i.name, "cannot watch twist_mux input {} for the re-arm: {e}", i.topic);
                            }
                        }
                    }
                    self.armed.mux = Some(mux);
                    self.armed.evaluate(self.a);
                }
            }
            let asked = self
                .armed
                .listing
                .or(self.armed.getting.as_ref().map(|g| g.0));
            if asked.is_some_and(|t| now.saturating_sub(t) > self.arm_period) {
                self.armed.listing = None;
                self.armed.getting = None;
                self.armed.mux = None;
                self.armed.failures = Some(vec![format!(
                "twist_mux's parameters cannot be read: {} does not answer on its parameter services",
                self.a.twist_mux_node
            )]);
            }
            if self.armed.failures != self.armed.reported && self.armed.failures.is_some() {
                match self.armed.failures.as_deref() {
                    Some([]) => {
                        tracing::info!(twist_mux = %self.a.twist_mux_node, "stop path armed: the lock masks every input but the stop topic, the stop topic is the highest input, the base has one command writer")
                    }
                    Some(f) => {
                        tracing::error!(twist_mux = %self.a.twist_mux_node, "stop path not armed: {}", f.join("; "))
                    }
                    None => {}
                }
                self.armed.reported = self.armed.failures.clone();
            }
        }
    }

    /// The commands twist_mux forwards (and `rearm_inputs`): quiet since when, for the re-arm.
    fn watch_commands(&mut self, now: u64) {
        // The commands twist_mux forwards: quiet since when (for the re-arm after a reset).
        for (_, sub) in &mut self.c.commands {
            match sub {
                CommandSub::Plain(s) => drain(s, |r| {
                    if let Ok((t, _)) = r {
                        self.rearm.command(now, t != msgs::Twist::default());
                    }
                }),
                CommandSub::Stamped(s) => drain(s, |r| {
                    if let Ok((t, _)) = r {
                        self.rearm.command(now, t.twist != msgs::Twist::default());
                    }
                }),
            }
        }
    }

    /// The daemon's newest state, judged as every motor controller must; a reset that acted
    /// starts the re-arm.
    fn daemon_allows(&mut self, now: u64) -> bool {
        // The daemon's newest state, judged as every motor controller must (this also reads
        // what arrived since the last iteration).
        let daemon_allows = self.safety.motion_allowed(now);
        // A reset acted (over ROS 2 or shared memory): the state says so at once (reset-ack,
        // for reset_ack_ms), the status counts it; either holds the stop until re-armed.
        let mut reset_acted = false;
        if let Ok(Some(s)) = self.status.latest() {
            let n = s.counters[faultmon_contract::counter::RESETS];
            reset_acted |= self.resets_seen.is_some_and(|k| n > k);
            self.resets_seen = Some(n);
            self.st = Some(s);
        }
        let ack = self
            .safety
            .latest()
            .is_some_and(|s| s.cause & faultmon_contract::cause::RESET_ACK != 0);
        reset_acted |= ack && !self.ack_seen;
        self.ack_seen = ack;
        if ack || reset_acted {
            self.rearm.reset(now);
        }
        if reset_acted {
            tracing::info!(
            rearm_ms = self.a.rearm_ms,
            "a reset acted: motion stays not allowed until the monitor is OK and every command input has been zero or silent for rearm_ms"
        );
        }
        daemon_allows
    }

    /// The graph's and the stop path's problems, each a line of the diagnostics; the first
    /// `blocking` hold the stop. And whether the stop path is armed (or not checked).
    fn problems(&mut self, now: u64) -> (Vec<String>, usize, bool) {
        // The graph's problems, each a line of the diagnostics.
        let mut problems: Vec<String> = self
            .inputs
            .graph
            .conflicts()
            .map(|(q, w)| {
                let l: Vec<String> = w.iter().map(|g| g.to_string()).collect();
                format!("{q}: {} writers ({})", w.len(), l.join(", "))
            })
            .collect();
        for t in &self.own_topics {
            if !t.foreign.is_empty() {
                let l: Vec<String> = t.foreign.iter().map(|g| g.to_string()).collect();
                problems.push(format!(
                    "{}: written by another participant ({}), only faultmon-ros may",
                    t.topic,
                    l.join(", ")
                ));
            }
        }
        if let Some(p) = &self.pose_problem {
            problems.push(p.clone());
        }
        let is_armed = !self.a.require_armed || self.armed.failures.as_deref() == Some(&[]);
        if !is_armed {
            problems.push(format!(
                "stop path not armed: {}",
                self.armed.failures.as_ref().map_or_else(
                    || format!("{}'s parameters not read yet", self.a.twist_mux_node),
                    |f| f.join("; ")
                )
            ));
        }
        // Everything above holds the stop; an overdue stop below is said, not held on (motion
        // is already not allowed while a stop runs).
        let blocking = problems.len();
        if let Some(age) = self.meter.overdue(now) {
            problems.push(format!(
                "stop not complete after {age:.1} s: a wheel still turns faster than {} rad/s",
                self.a.stop_speed_rad_s
            ));
        }
        (problems, blocking, is_armed)
    }

    /// The lock and the stop topic, the report and the diagnostics.
    fn publish(
        &mut self,
        now: u64,
        daemon_allows: bool,
        problems: &[String],
        blocking: usize,
        is_armed: bool,
    ) {
        // The stop: judged as every motor controller must judge the state; a problem of the
        // graph (an input with more than one writer, a forger on the lock) or an adapter that
        // does not hear its own lock holds the lock whatever the daemon still says.
        let hears_itself = self
            .last_echo_ns
            .is_some_and(|t| now.saturating_sub(t) < DEAF_NS);
        let ready = daemon_allows && hears_itself && blocking == 0;
        let held = self.rearm.holding(now, ready);
        let allowed = ready && !held;
        let latest: Option<SafetyState> = self.safety.latest();
        let live = self.safety.is_live(now);
        self.publish_lock(now, allowed, latest.as_ref());
        self.report.set_state(
            report::flags(
                allowed,
                is_armed && self.a.require_armed,
                self.a.require_armed,
                held,
                self.meter.running(),
                problems.len() > blocking,
                self.inputs.graph.conflicts().next().is_some(),
                self.own_topics.iter().any(|t| !t.foreign.is_empty()),
                self.auth == Authorization::Unauthenticated,
                hears_itself,
            ),
            problems
                .first()
                .map(String::as_str)
                .or((self.auth == Authorization::Unauthenticated)
                    .then_some("resets over ROS 2 are on without authentication")),
        );
        self.report.set_stops(
            self.meter.started_ns,
            self.meter.last.map(|s| (s.time_s, s.distance_m)),
            self.meter.counts,
        );
        let key = latest.map(|s| {
            (
                s.state,
                s.cause & !faultmon_contract::cause::RESET_ACK,
                live,
                problems.len() * 2 + usize::from(held),
            )
        });
        if key != self.last_state || now >= self.next_diag {
            let stop_values = self.stop_values(now, held, is_armed);
            self.publish_diagnostics(allowed, live, latest.as_ref(), problems, &stop_values);
            self.last_state = key;
            self.next_diag = now + self.diag_period_ns;
        }
    }

    /// The lock, when it changes and every lock period; zeros on the stop topic beside it.
    fn publish_lock(&mut self, now: u64, allowed: bool, latest: Option<&SafetyState>) {
        let locked = verdict::locked(allowed);
        if self.last_locked != Some(locked) || now >= self.next_lock {
            if let Err(e) = self.c.lock.publish(Bool { data: locked }) {
                tracing::error!("cannot publish the lock on {}: {e:?}", self.a.lock_topic);
            }
            // Zeros on the stop topic beside the lock: the base stops on its next cycle
            // instead of at its own command timeout. Nothing while motion is allowed.
            if locked {
                if let Err(e) = self.c.publish_stop(realtime_ns()) {
                    tracing::error!(
                        "cannot publish the stop command on {}: {e}",
                        self.a.stop_topic
                    );
                }
            }
            match (self.last_locked, locked) {
                (Some(false), true) => self.meter.disallowed(now),
                (Some(true), false) => self.meter.allowed(),
                _ => {}
            }
            if self.last_locked.is_some() && self.last_locked != Some(locked) {
                tracing::info!(locked, state = %latest.map_or("none", |s| state::name(s.state)), "lock changed");
            }
            self.last_locked = Some(locked);
            self.next_lock = now + self.lock_period_ns;
        }
    }

    /// The stop path's lines of the diagnostics: armed or not, the last stop, the counts, the
    /// re-arm's wait.
    fn stop_values(&self, now: u64, held: bool, is_armed: bool) -> Vec<(String, String)> {
        let mut stop_values = vec![(
            "stop_path".to_string(),
            if !self.a.require_armed {
                "not checked (ros.adapter.require_armed = false)".to_string()
            } else if is_armed {
                format!("armed ({})", self.a.twist_mux_node)
            } else {
                "not armed".to_string()
            },
        )];
        if let Some(s) = self.meter.last {
            stop_values.push((
                "last_stop".into(),
                format!("{:.3} s, {:.3} m", s.time_s, s.distance_m),
            ));
        }
        stop_values.push((
            "stops".into(),
            format!(
                "{} complete, {} not complete within {} s",
                self.meter.counts.0, self.meter.counts.1, self.a.stop_timeout_s
            ),
        ));
        if let Some(q) = self.rearm.quiet_for(now).filter(|_| held) {
            stop_values.push((
                "rearm".into(),
                format!(
                    "held after a reset: commands quiet for {:.0} of {:.0} ms",
                    q as f64 * 1e-6,
                    self.a.rearm_ms
                ),
            ));
        }
        stop_values
    }

    /// The adapter's `/diagnostics` line.
    fn publish_diagnostics(
        &mut self,
        allowed: bool,
        live: bool,
        latest: Option<&SafetyState>,
        problems: &[String],
        stop_values: &[(String, String)],
    ) {
        let d = verdict::diagnostics(
            &self.hardware_id,
            latest,
            self.st.as_ref(),
            allowed,
            live,
            &verdict::Graph {
                problems,
                resets: self.auth,
                values: stop_values,
            },
            &self.inputs.counters,
            self.inputs.clock_steps(),
        );
        let header = Header {
            stamp: Time::from_ns(realtime_ns()),
            frame_id: String::new(),
        };
        if let Err(e) = self.c.diagnostics.publish(DiagnosticArray {
            header,
            status: vec![d],
        }) {
            tracing::error!(
                "cannot publish the diagnostics on {}: {e:?}",
                self.a.diagnostics_topic
            );
        }
    }

    /// Resets: judged at arrival; those that may go are handed to a worker, answered when it
    /// reports.
    fn answer_resets(&mut self, now: u64) {
        // Resets: judged at arrival; those that may go are handed to a worker, answered when
        // it reports.
        while let Ok(Some((id, _))) = self.c.reset.receive_request() {
            let caller = Guid(id.writer_gid.to_bytes16());
            match reset_gate::decide(
                self.resets.auth,
                &self.resets.still,
                self.inputs.wheels_in_conflict(),
                now,
                &self.wheel_names,
            ) {
                Err(message) => {
                    self.report.reset_requested(now, caller, ros_reset::REFUSED);
                    self.shm.report(&mut self.report, now);
                    self.resets.log(now, |unlogged| {
                    tracing::warn!(caller = %caller, request = id.sequence_number, unlogged_before = unlogged, "reset over ROS 2 refused: {message}")
                });
                    let answer = TriggerResponse {
                        success: false,
                        message,
                    };
                    if let Err(e) = self.c.reset.send_response(id, answer) {
                        tracing::error!("cannot answer a reset request: {e:?}");
                    }
                }
                Ok(()) => {
                    self.report.reset_requested(now, caller, ros_reset::ASKED);
                    self.shm.report(&mut self.report, now);
                    let policy = self.resets.auth.name();
                    self.resets.log(now, |unlogged| {
                    tracing::warn!(caller = %caller, request = id.sequence_number, unlogged_before = unlogged, resets_over_ros = policy, "reset over ROS 2 accepted (the robot stands still): asking the daemon")
                });
                    self.resets.waiting.push(id);
                    if !self.resets.running {
                        self.resets.running = true;
                        let tx = self.resets.tx.clone();
                        let d = self.domain.clone();
                        std::thread::spawn(move || {
                            let _ = tx.send(reset_answer(request_reset(d, RESET_TIMEOUT)));
                        });
                    }
                }
            }
        }
        if let Ok(answer) = self.resets.rx.try_recv() {
            self.resets.running = false;
            self.report.reset_answered(answer.success);
            tracing::info!(
                success = answer.success,
                requests = self.resets.waiting.len(),
                "reset requested over ROS 2: {}",
                answer.message
            );
            for id in self.resets.waiting.drain(..) {
                if let Err(e) = self.c.reset.send_response(id, answer.clone()) {
                    tracing::error!("cannot answer a reset request: {e:?}");
                }
            }
        }
    }

    /// Discovery, every [`DISCOVERY_NS`]: the writers of each quantity, of the adapter's own
    /// topics, and of the pose topic's types; silent topics.
    fn discover(&mut self, now: u64) -> Result<(), AdapterError> {
        if now < self.next_discovery {
            return Ok(());
        }
        self.next_discovery = now + DISCOVERY_NS;
        let writers = self.c.writers();
        self.changes.clear();
        self.inputs.graph.prune(
            |g| writers.iter().any(|(_, _, w)| w == g),
            &mut self.changes,
        );
        for ch in &self.changes {
            match ch {
                Change::Resolved { quantity, writer } => tracing::info!(
                    quantity = %quantity,
                    writer = %writer,
                    "{quantity} has one writer again ({writer}): forwarded"
                ),
                Change::Released { quantity, writer } => tracing::info!(
                    quantity = %quantity,
                    writer = %writer,
                    "the writer of {quantity} left the graph ({writer}): the next one to send is bound"
                ),
            }
        }
        let base = dds_topic(&self.a.base_command_topic);
        self.armed.base_writers = writers
            .iter()
            .filter(|(topic, _, _)| *topic == base)
            .map(|(_, _, g)| *g)
            .collect();
        self.armed.evaluate(self.a);
        self.check_own_topics(&writers);
        self.check_inputs(&writers, now)?;
        for w in &mut self.watched {
            match w.silence(now) {
                Some(Silence::Began) => {
                    tracing::warn!(topic = %w.topic, "no message on {} for {:.0} s (expected: {}); the daemon goes STALE without it", w.topic, SILENCE_NS as f64 * 1e-9, if w.expects == "a pose" { "a pose".to_string() } else { ros_type(w.expects) })
                }
                Some(Silence::Ended) => {
                    tracing::info!(topic = %w.topic, "messages on {} again", w.topic)
                }
                None => {}
            }
        }
        if self.use_tf && now.saturating_sub(self.start) > SILENCE_NS {
            if let Err(e) = self.inputs.tf_chain() {
                if now.saturating_sub(self.tf_chain_reported) > DROP_LOG_NS {
                    self.tf_chain_reported = now;
                    tracing::error!(topic = "/tf", "no pose from the transforms: the chain ros.map_frame {:?} -> ros.base_frame {:?} does not connect: {e}", self.ros_cfg.map_frame, self.ros_cfg.base_frame);
                }
            }
        }
        Ok(())
    }

    /// The adapter's own topics: another writer on any of them is a forger.
    fn check_own_topics(&mut self, writers: &[(String, String, Guid)]) {
        for (t, dds) in self.own_topics.iter_mut().zip(&self.own_dds) {
            let on: Vec<Guid> = writers
                .iter()
                .filter(|(topic, _, _)| topic == dds)
                .map(|(_, _, g)| *g)
                .collect();
            for g in t.update(&on, &[]) {
                tracing::error!(topic = %t.topic, writer = %g, "another participant writes {} ({g}): only faultmon-ros may; a twist_mux hears both, so a forged lock can unlock the robot — find and stop that writer (ERROR on /diagnostics while it exists)", t.topic);
            }
        }
    }

    /// The input topics' writers: the pose topic's type found (and subscribed) once announced,
    /// writers of another type named, a wrong type on any input said.
    fn check_inputs(
        &mut self,
        writers: &[(String, String, Guid)],
        now: u64,
    ) -> Result<(), AdapterError> {
        for (i, w) in self.watched.iter_mut().enumerate() {
            let dds = dds_topic(&w.topic);
            let on: Vec<(&str, Guid)> = writers
                .iter()
                .filter(|(topic, _, _)| *topic == dds)
                .map(|(_, ty, g)| (ty.as_str(), *g))
                .collect();
            let is_pose = i == 1 && !self.use_tf;
            if is_pose && self.c.pose.is_none() {
                if let Some(kind) = on.iter().find_map(|(t, _)| PoseKind::from_dds(t)) {
                    self.c.subscribe_pose(&w.topic, kind)?;
                    tracing::info!(topic = %w.topic, r#type = %ros_type(&kind.dds()), "pose topic found");
                    self.pose_kind = Some(kind);
                    w.heard(now);
                }
            }
            if is_pose {
                // Writers of another pose type are not read: say so, naming them (a squatter
                // announcing a type first would otherwise blind the monitor silently).
                let others: Vec<String> = on
                    .iter()
                    .filter(|(t, _)| Some(*t) != self.pose_kind.map(|k| k.dds()).as_deref())
                    .map(|(t, g)| format!("{} from {g}", ros_type(t)))
                    .collect();
                let problem = (!others.is_empty() && self.pose_kind.is_some()).then(|| {
            format!(
                "{}: writers of another type are not read ({}); faultmon-ros reads {} there, the type first announced",
                w.topic,
                others.join(", "),
                self.pose_kind.map_or(String::new(), |k| ros_type(&k.dds()))
            )
        });
                if problem != self.pose_problem {
                    if let Some(p) = &problem {
                        tracing::error!(topic = %w.topic, "{p}: a restart of faultmon-ros re-reads the type once only the robot's own localization announces it");
                    }
                    self.pose_problem = problem;
                }
            }
            let wrong = on.iter().map(|(t, _)| *t).find(|t| {
                if is_pose {
                    PoseKind::from_dds(t).is_none()
                } else {
                    *t != w.expects
                }
            });
            if let Some(t) = wrong {
                if w.wrong_type(t) {
                    tracing::error!(
                        topic = %w.topic,
                        "a publisher on {} sends {}, but faultmon-ros reads {} there: its messages cannot be used (locked while the daemon has no evidence)",
                        w.topic,
                        ros_type(t),
                        if is_pose { "geometry_msgs/msg/PoseWithCovarianceStamped, geometry_msgs/msg/PoseStamped or nav_msgs/msg/Odometry (or set ros.pose_topic = \"/tf\")".to_string() } else { ros_type(w.expects) }
                    );
                }
            }
        }
        Ok(())
    }
}

/// Runs the adapter until SIGTERM/SIGINT, or until its DDS has gone deaf (an error: systemd
/// restarts it).
pub fn run(cfg: &Config, signals: &Signals) -> Result<(), AdapterError> {
    let a = &cfg.ros.adapter;
    let start = monotonic_ns();
    // DDS Security's enclave, before anything is opened: a config that would not protect is
    // refused without side effects.
    if crate::security::preflight(a)? == Some(crate::security::Governance::Unreadable) {
        tracing::warn!(enclave = %a.security_enclave, "the governance is not clear-signed text: its rules (unauthenticated participants refused, writes controlled) could not be checked here");
    }
    // The daemon's side first: without the domain there is nothing to adapt.
    let domain = cfg.daemon.domain.clone();
    let shm = Shm::open(cfg)?;
    let state_timeout = Duration::from_nanos((a.state_timeout_ms * 1e6) as u64);
    let safety = SafetyClient::open(domain.clone(), state_timeout)?;
    let status = StatusClient::open(domain.clone())?;

    // The ROS 2 side.
    let mut c = Connection::open(cfg)?;
    let ros_cfg = &cfg.ros;
    let use_tf = ros_cfg.pose_topic == "/tf";

    // The daemon's state changes wake the loop at once (a thread of its own waits on the safety
    // service: iceoryx2 ports stay on the thread that opened them); silence is found by the
    // loop's own timeout, the lock's period.
    let waker = std::sync::Arc::new(
        Waker::new(c.poll.registry(), conn::STATE_CHANGED)
            .map_err(|e| ros("creating the waker", e))?,
    );
    let watching = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let watcher = {
        let (waker, watching, domain) = (waker.clone(), watching.clone(), domain.clone());
        std::thread::Builder::new()
            .name("state-watch".into())
            .spawn(move || watch_state(domain, state_timeout, &waker, &watching))
            .map_err(|e| ros("starting the state watcher", e))?
    };

    let inputs = Inputs::new(cfg);
    let auth = Authorization::from_config(&a.reset);
    announce(cfg, &c, &inputs, auth);
    // The configured command sources, watched for the re-arm from the start.
    for t in &a.rearm_inputs {
        c.watch_command("ros.adapter.rearm_inputs", t, a.stop_stamped)?;
    }
    let (own_topics, own_dds) = own_topics(a);
    let mut l = Loop {
        a,
        ros_cfg,
        domain,
        c,
        shm,
        safety,
        status,
        inputs,
        watched: watched_inputs(cfg, use_tf, start),
        resets: Resets::new(a, auth, cfg.daemon.encoder_deadline_ns),
        armed: Armed::unchecked(),
        rearm: Rearm::new((a.rearm_ms * 1e6) as u64),
        meter: StopMeter::new(
            a.stop_speed_rad_s,
            cfg.wheels.iter().map(|w| w.radius_m).collect(),
            (a.stop_timeout_s * 1e9) as u64,
        ),
        report: Report::new((1e9 / a.diagnostics_rate_hz) as u64),
        own_topics,
        own_dds,
        events: Events::with_capacity(64),
        use_tf,
        wheel_names: cfg.wheels.iter().map(|w| w.name.clone()).collect(),
        auth,
        lock_period_ns: (1e9 / a.lock_rate_hz) as u64,
        diag_period_ns: (1e9 / a.diagnostics_rate_hz) as u64,
        arm_period: (a.arm_check_s * 1e9) as u64,
        // The robot's name, as its fleet keys and flight recordings carry it: Foxglove's
        // diagnostics panel and the diagnostic aggregator group a fleet's statuses by it.
        hardware_id: cfg.robot_name(),
        step_hook: clock_step_hook(),
        watchdog_ns: sd_notify::watchdog_enabled().map(|d| d.as_nanos() as u64 / 2),
        start,
        last_echo_ns: None,
        last_iteration_ns: start,
        resumed_ns: start,
        next_lock: 0,
        next_diag: 0,
        next_discovery: 0,
        last_ping: 0,
        last_locked: None,
        last_state: None,
        pose_kind: None,
        pose_problem: None,
        changes: Vec::new(),
        tf_out: Vec::with_capacity(16),
        tf_chain_reported: 0,
        send_failures: 0,
        resets_seen: None,
        ack_seen: false,
        st: None,
    };
    let _ = sd_notify::notify(&[sd_notify::NotifyState::Ready]);
    while !signals.stop_requested() {
        l.step()?;
    }
    // Locked on the way out: a stopping adapter must not leave an "unlocked" as its last word.
    let _ = l.c.lock.publish(Bool { data: true });
    l.report
        .set_state(0, Some("faultmon-ros stopped (SIGTERM/SIGINT): locked"));
    l.shm.report(&mut l.report, monotonic_ns());
    let _ = sd_notify::notify(&[sd_notify::NotifyState::Stopping]);
    watching.store(false, std::sync::atomic::Ordering::Relaxed);
    let _ = watcher.join();
    tracing::info!("faultmon-ros stopping (lock published true)");
    Ok(())
}

/// The start's log lines: what is mapped to what, and how resets over ROS 2 are guarded.
fn announce(cfg: &Config, c: &Connection, inputs: &Inputs, auth: Authorization) {
    let (a, ros_cfg) = (&cfg.ros.adapter, &cfg.ros);
    tracing::info!(
        dds_domain = c.domain_id,
        node = %format!("{}/{}", a.namespace.trim_end_matches('/'), a.node_name),
        wheels = %ros_cfg.joint_states_topic,
        joints = ?inputs.joint_names(),
        pose = %ros_cfg.pose_topic,
        imu = %if cfg.imu.is_some() { ros_cfg.imu_topic.as_str() } else { "(no [imu])" },
        lock = %a.lock_topic,
        diagnostics = %a.diagnostics_topic,
        reset = %a.reset_service,
        resets_over_ros = auth.name(),
        "faultmon-ros started: locked until the daemon's fresh state allows motion"
    );
    if auth == Authorization::Unauthenticated {
        tracing::warn!(
            "resets over ROS 2 are on without authentication (ros.adapter.reset = \"unauthenticated\"): any participant of DDS domain {} can release a latched FAULT while the robot stands still",
            c.domain_id
        );
    }
}

/// The inputs watched for silence and the wrong type, from the start.
fn watched_inputs(cfg: &Config, use_tf: bool, start: u64) -> Vec<Watched> {
    let ros_cfg = &cfg.ros;
    let mut watched = vec![
        Watched::new(
            &ros_cfg.joint_states_topic,
            "sensor_msgs::msg::dds_::JointState_",
            start,
        ),
        Watched::new(
            &ros_cfg.pose_topic,
            if use_tf {
                "tf2_msgs::msg::dds_::TFMessage_"
            } else {
                "a pose"
            },
            start,
        ),
    ];
    if cfg.imu.is_some() {
        watched.push(Watched::new(
            &ros_cfg.imu_topic,
            "sensor_msgs::msg::dds_::Imu_",
            start,
        ));
    }
    watched
}

/// The adapter's own topics, as the graph check names them and as DDS does. The stop topic is
/// twist_mux's highest input, above the lock: a foreign writer there could drive the robot past
/// every lock, so it is watched like the lock.
fn own_topics(a: &faultmon_config::raw::RawRosAdapter) -> ([OwnTopic; 3], [String; 3]) {
    (
        [
            OwnTopic::new(&a.lock_topic),
            OwnTopic::new(&a.stop_topic),
            OwnTopic::new(&format!("{} (its replies)", a.reset_service)),
        ],
        [
            dds_topic(&a.lock_topic),
            dds_topic(&a.stop_topic),
            format!("rr{}Reply", a.reset_service),
        ],
    )
}

impl Resets {
    fn new(
        a: &faultmon_config::raw::RawRosAdapter,
        auth: Authorization,
        encoder_deadline: u64,
    ) -> Resets {
        let (tx, rx) = mpsc::channel::<TriggerResponse>();
        Resets {
            auth,
            still: Standstill::new(
                a.reset_standstill_rad_s,
                (a.reset_standstill_s * 1e9) as u64,
                encoder_deadline,
            ),
            waiting: Vec::new(),
            running: false,
            tx,
            rx,
            log_second: 0,
            logged_this_second: 0,
            unlogged: 0,
        }
    }
}

impl Armed {
    /// Nothing checked yet: not armed.
    fn unchecked() -> Armed {
        Armed {
            failures: None,
            next_check: 0,
            listing: None,
            getting: None,
            mux: None,
            use_stamped: false,
            base_writers: Vec::new(),
            reported: None,
        }
    }
}

/// Wakes the loop whenever the daemon's state value or cause changes.
fn watch_state(
    domain: faultmon_client::Domain,
    timeout: Duration,
    waker: &Waker,
    watching: &std::sync::atomic::AtomicBool,
) {
    let mut client = match SafetyClient::open(domain, timeout) {
        Ok(c) => c,
        Err(e) => {
            tracing::error!("the state watcher cannot open the safety service ({e}); changes are seen at the lock's period");
            return;
        }
    };
    let mut last = None;
    while watching.load(std::sync::atomic::Ordering::Relaxed) {
        if let Ok(Some(s)) = client.wait(Duration::from_millis(50)) {
            let key = (s.state, s.cause);
            if last != Some(key) {
                last = Some(key);
                let _ = waker.wake();
            }
        }
    }
}

/// A message that could not be decoded: received, counted as invalid on its stream, and
/// reported.
fn undecodable(w: &mut Watched, s: Stream, why: String, inputs: &mut Inputs, now: u64) {
    let c = &mut inputs.counters[s as usize];
    c.received += 1;
    c.invalid += 1;
    report_drop(w, s, &Dropped::Invalid(why), inputs, now);
}

/// One line per stream and reason interval: the reason, and how many were dropped since.
fn report_drop(w: &mut Watched, s: Stream, d: &Dropped, inputs: &Inputs, now: u64) {
    let dropped = inputs.counters[s as usize].dropped();
    if let Some(since) = w.drop_line(now, dropped) {
        tracing::error!(
            topic = %w.topic,
            dropped,
            since_last_line = since,
            "a message on {} was not forwarded: {d}",
            w.topic
        );
    }
}

fn reset_answer(r: Result<ResetOutcome, faultmon_client::IpcError>) -> TriggerResponse {
    match r {
        Ok(ResetOutcome::Confirmed(s)) => TriggerResponse {
            success: true,
            message: format!(
                "reset confirmed by the daemon; state now {} ({})",
                state::name(s.state),
                faultmon_contract::cause::names(s.cause, ", ")
            ),
        },
        Ok(ResetOutcome::Unconfirmed) => TriggerResponse {
            success: false,
            message: format!(
                "no confirmation within {} s: no daemon on this domain, or it ignored the request",
                RESET_TIMEOUT.as_secs()
            ),
        },
        Err(e) => TriggerResponse {
            success: false,
            message: format!("cannot send the reset request: {e}"),
        },
    }
}

/// Counts a failed send to the daemon's input services, said at 1, 2, 4, 8… failures.
fn sent(failures: &mut u64, r: Result<(), faultmon_client::IpcError>) {
    if let Err(e) = r {
        *failures += 1;
        if failures.is_power_of_two() {
            tracing::error!(
                failures = *failures,
                "cannot send to the daemon's input service: {e}"
            );
        }
    }
}

/// Where a pose message's sample goes: the daemon's pose service.
struct PoseOut<'a> {
    sender: &'a Sender<PoseSample>,
    failures: &'a mut u64,
    now: u64,
}

impl PoseOut<'_> {
    fn pose(
        &mut self,
        w: &mut Watched,
        h: &Header,
        p: &msgs::Pose,
        cov: Option<&msgs::Covariance>,
        writer: Guid,
        inputs: &mut Inputs,
    ) {
        w.heard(self.now);
        match inputs.pose(h, p, cov, writer, self.now) {
            Ok(s) => sent(self.failures, self.sender.send(s).map(|_| ())),
            Err(d) => report_drop(w, Stream::Pose, &d, inputs, self.now),
        }
    }
}
