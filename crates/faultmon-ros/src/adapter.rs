//! The adapter's loop: the ROS 2 node (over DDS, with `ros2-client`), the daemon's services
//! (over iceoryx2, with `faultmon-client`), and between them the pure mapping of
//! [`crate::inputs`] and [`crate::verdict`].
//!
//! One thread waits on the subscriptions and the reset service (a mio poll) with a timeout of
//! the lock's period; a watcher thread wakes it the moment the daemon's state or cause changes
//! (so a FAULT reaches the lock without waiting for the next message or the period). Each wake-up drains every subscription (each sample is forwarded and
//! notified at once), judges the newest safety state as a motor controller does, and publishes
//! the lock when it changed or is due, and the diagnostics when the state changed or they are
//! due. A reset request is handed to a worker thread (it waits for the daemon's confirmation)
//! and answered when the worker reports: the loop never waits on it.

use crate::error::{ros, AdapterError};
use crate::inputs::{Dropped, Inputs, Stream};
use crate::verdict;
use faultmon::config::Config;
use faultmon::process::Signals;
use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::{self, input_limits, Publishers, Sender};
use faultmon_client::{request_reset, ResetOutcome, SafetyClient, StatusClient};
use faultmon_contract::{state, EncoderSample, ImuSample, PoseSample, SafetyState};
use faultmon_ros_map::msgs::{
    self, Bool, DiagnosticArray, Header, Imu, JointState, Odometry, PoseStamped,
    PoseWithCovarianceStamped, TfMessage, Time,
};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use ros2_client::{
    Context, ContextOptions, Message, MessageTypeName, Name, Node, NodeName, NodeOptions,
    Publisher, QosProfile, RmwRequestId, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use serde::{Deserialize, Serialize};
use std::sync::mpsc;
use std::time::Duration;

/// `std_srvs/srv/Trigger` request (rosidl pads an empty message with one byte).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct TriggerRequest {
    /// `structure_needs_at_least_one_member`.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the daemon confirmed the reset.
    pub success: bool,
    /// What happened.
    pub message: String,
}
impl Message for TriggerResponse {}

const WHEELS: Token = Token(1);
const POSE: Token = Token(2);
const TF: Token = Token(3);
const TF_STATIC: Token = Token(4);
const IMU: Token = Token(5);
const RESET: Token = Token(6);
const STATE_CHANGED: Token = Token(7);

/// How long a reset waits for the daemon's confirmation.
const RESET_TIMEOUT: Duration = Duration::from_secs(2);
/// A configured topic silent this long is reported (once, until it speaks).
const SILENCE_NS: u64 = 2_000_000_000;
/// Drop reports per stream: at most one line per this interval, with the counts since.
const DROP_LOG_NS: u64 = 5_000_000_000;

/// The pose topic's message, as its publishers announce it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PoseKind {
    Covariance,
    Stamped,
    Odometry,
}

impl PoseKind {
    fn from_dds(type_name: &str) -> Option<PoseKind> {
        match type_name {
            "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_" => Some(PoseKind::Covariance),
            "geometry_msgs::msg::dds_::PoseStamped_" => Some(PoseKind::Stamped),
            "nav_msgs::msg::dds_::Odometry_" => Some(PoseKind::Odometry),
            _ => None,
        }
    }

    fn type_name(self) -> MessageTypeName {
        match self {
            PoseKind::Covariance => {
                MessageTypeName::new("geometry_msgs", "PoseWithCovarianceStamped")
            }
            PoseKind::Stamped => MessageTypeName::new("geometry_msgs", "PoseStamped"),
            PoseKind::Odometry => MessageTypeName::new("nav_msgs", "Odometry"),
        }
    }
}

enum PoseSub {
    Covariance(Subscription<PoseWithCovarianceStamped>),
    Stamped(Subscription<PoseStamped>),
    Odometry(Subscription<Odometry>),
}

/// A topic the adapter reads: its name, the type it expects, and what it has seen of it.
struct Watched {
    topic: String,
    expects: &'static str,
    last_message_ns: u64,
    silent_reported: bool,
    wrong_type_reported: Option<String>,
    last_drop_log_ns: u64,
    drops_at_last_log: u64,
}

impl Watched {
    fn new(topic: &str, expects: &'static str, now: u64) -> Watched {
        Watched {
            topic: topic.to_string(),
            expects,
            last_message_ns: now,
            silent_reported: false,
            wrong_type_reported: None,
            last_drop_log_ns: 0,
            drops_at_last_log: 0,
        }
    }
}

/// The DDS form of a ROS 2 topic name.
fn dds_topic(topic: &str) -> String {
    format!("rt{topic}")
}

/// The ROS 2 form of a DDS type name (`pkg::msg::dds_::T_` → `pkg/msg/T`).
fn ros_type(dds: &str) -> String {
    dds.replace("::dds_::", "::")
        .trim_end_matches('_')
        .replace("::", "/")
}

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

fn name(key: &'static str, full: &str) -> Result<Name, AdapterError> {
    Name::parse(full).map_err(|e| AdapterError::Name {
        key,
        name: full.to_string(),
        message: format!("{e:?}"),
    })
}

fn input_qos() -> QosProfile {
    // Best effort matches both reliable and best-effort publishers (sensor data is often the
    // latter); volatile matches volatile and transient-local ones.
    QosProfile::subscription_default().history(ros2_client::qos::History::KeepLast { depth: 100 })
}

fn output_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
        .history(ros2_client::qos::History::KeepLast { depth: 10 })
}

struct Shm {
    encoders: Sender<EncoderSample>,
    pose: Sender<PoseSample>,
    imu: Option<Sender<ImuSample>>,
}

/// Runs the adapter until SIGTERM/SIGINT.
pub fn run(cfg: &Config, signals: &Signals) -> Result<(), AdapterError> {
    let a = &cfg.ros.adapter;
    let start = monotonic_ns();
    // The daemon's side first: without the domain there is nothing to adapt.
    let domain = cfg.daemon.domain.clone();
    let iox = domain.iceoryx2()?;
    let node_shm = ports::node(&iox, &format!("{}-ros", domain.node_name))?;
    let limits = input_limits(cfg.daemon.input_buffer);
    let shm = Shm {
        encoders: Sender::open(
            &node_shm,
            &domain.encoder_service,
            None,
            limits,
            Publishers::Shared,
        )?,
        pose: Sender::open(
            &node_shm,
            &domain.pose_service,
            None,
            limits,
            Publishers::Shared,
        )?,
        imu: match &cfg.imu {
            Some(i) => Some(Sender::open(
                &node_shm,
                &i.service,
                None,
                limits,
                Publishers::Shared,
            )?),
            None => None,
        },
    };
    let state_timeout = Duration::from_nanos((a.state_timeout_ms * 1e6) as u64);
    let mut safety = SafetyClient::open(domain.clone(), state_timeout)?;
    let mut status = StatusClient::open(domain.clone())?;

    // The ROS 2 side.
    let domain_id = match a.domain_id {
        -1 => std::env::var("ROS_DOMAIN_ID")
            .ok()
            .and_then(|v| v.parse::<u16>().ok())
            .unwrap_or(0),
        d => d as u16,
    };
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain_id))
        .map_err(|e| ros("joining the DDS domain", e))?;
    let node_name = NodeName::new(&a.namespace, &a.node_name).map_err(|e| AdapterError::Name {
        key: "ros.adapter.node_name",
        name: a.node_name.clone(),
        message: format!("{e:?}"),
    })?;
    let mut node: Node = ctx
        .new_node(node_name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| ros("creating the node", e))?;
    let mut poll = Poll::new().map_err(|e| ros("creating the poll", e))?;
    let ros_cfg = &cfg.ros;

    let topic = |node: &Node, key: &'static str, t: &str, ty: MessageTypeName, q: &QosProfile| {
        node.create_topic(&name(key, t)?, ty, q)
            .map_err(|e| ros(format!("topic {t}"), e))
    };
    let qin = input_qos();
    let t = topic(
        &node,
        "ros.joint_states_topic",
        &ros_cfg.joint_states_topic,
        MessageTypeName::new("sensor_msgs", "JointState"),
        &qin,
    )?;
    let mut wheels_sub: Subscription<JointState> = node
        .create_subscription(&t, Some(qin.clone()))
        .map_err(|e| ros("subscribing to the wheels", e))?;
    poll.registry()
        .register(&mut wheels_sub, WHEELS, Interest::READABLE)
        .map_err(|e| ros("registering the wheels", e))?;
    let use_tf = ros_cfg.pose_topic == "/tf";
    let mut tf_subs: Option<(Subscription<TfMessage>, Subscription<TfMessage>)> = None;
    if use_tf {
        let tf_type = || MessageTypeName::new("tf2_msgs", "TFMessage");
        let t = topic(&node, "ros.pose_topic", "/tf", tf_type(), &qin)?;
        let mut dynamic: Subscription<TfMessage> = node
            .create_subscription(&t, Some(qin.clone()))
            .map_err(|e| ros("subscribing to /tf", e))?;
        // tf_static is latched: a late joiner gets it only as reliable and transient-local.
        let qs = QosProfile::subscription_default()
            .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
            .durability(ros2_client::qos::Durability::TransientLocal)
            .history(ros2_client::qos::History::KeepLast { depth: 100 });
        let t = topic(
            &node,
            "ros.tf_static_topic",
            &ros_cfg.tf_static_topic,
            tf_type(),
            &qs,
        )?;
        let mut fixed: Subscription<TfMessage> = node
            .create_subscription(&t, Some(qs.clone()))
            .map_err(|e| ros("subscribing to the static transforms", e))?;
        poll.registry()
            .register(&mut dynamic, TF, Interest::READABLE)
            .map_err(|e| ros("registering /tf", e))?;
        poll.registry()
            .register(&mut fixed, TF_STATIC, Interest::READABLE)
            .map_err(|e| ros("registering the static transforms", e))?;
        tf_subs = Some((dynamic, fixed));
    }
    let mut pose_sub: Option<PoseSub> = None;
    let mut imu_sub: Option<Subscription<Imu>> = None;
    if cfg.imu.is_some() {
        if ros_cfg.imu_topic.is_empty() {
            return Err(AdapterError::Config(faultmon::config::ConfigError::Invalid {
                key: "ros.imu_topic".into(),
                message: "[imu] is configured but ros.imu_topic is empty: name the robot's sensor_msgs/msg/Imu topic".into(),
            }));
        }
        let t = topic(
            &node,
            "ros.imu_topic",
            &ros_cfg.imu_topic,
            MessageTypeName::new("sensor_msgs", "Imu"),
            &qin,
        )?;
        let mut s: Subscription<Imu> = node
            .create_subscription(&t, Some(qin.clone()))
            .map_err(|e| ros("subscribing to the IMU", e))?;
        poll.registry()
            .register(&mut s, IMU, Interest::READABLE)
            .map_err(|e| ros("registering the IMU", e))?;
        imu_sub = Some(s);
    }
    let qout = output_qos();
    let t = topic(
        &node,
        "ros.adapter.lock_topic",
        &a.lock_topic,
        MessageTypeName::new("std_msgs", "Bool"),
        &qout,
    )?;
    let lock_pub: Publisher<Bool> = node
        .create_publisher(&t, Some(qout.clone()))
        .map_err(|e| ros("publishing the lock", e))?;
    let t = topic(
        &node,
        "ros.adapter.diagnostics_topic",
        &a.diagnostics_topic,
        MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
        &qout,
    )?;
    let diag_pub: Publisher<DiagnosticArray> = node
        .create_publisher(&t, Some(qout.clone()))
        .map_err(|e| ros("publishing the diagnostics", e))?;
    let mapping = match a.service_mapping.as_str() {
        "cyclone" => ServiceMapping::Cyclone,
        "basic" => ServiceMapping::Basic,
        _ => ServiceMapping::Enhanced,
    };
    let sq = QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
        .history(ros2_client::qos::History::KeepLast { depth: 10 });
    let mut server: Server<TriggerRequest, TriggerResponse> = node
        .create_server(
            mapping,
            &name("ros.adapter.reset_service", &a.reset_service)?,
            &ServiceTypeName::new("std_srvs", "Trigger"),
            sq.clone(),
            sq,
        )
        .map_err(|e| ros("offering the reset service", e))?;
    poll.registry()
        .register(&mut server, RESET, Interest::READABLE)
        .map_err(|e| ros("registering the reset service", e))?;

    // The daemon's state changes wake the loop at once (a thread of its own waits on the safety
    // service: iceoryx2 ports stay on the thread that opened them); silence is found by the
    // loop's own timeout, the lock's period.
    let waker = std::sync::Arc::new(
        Waker::new(poll.registry(), STATE_CHANGED).map_err(|e| ros("creating the waker", e))?,
    );
    let watching = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(true));
    let watcher = {
        let (waker, watching, domain) = (waker.clone(), watching.clone(), domain.clone());
        std::thread::Builder::new()
            .name("state-watch".into())
            .spawn(move || watch_state(domain, state_timeout, &waker, &watching))
            .map_err(|e| ros("starting the state watcher", e))?
    };

    let mut inputs = Inputs::new(cfg);
    tracing::info!(
        dds_domain = domain_id,
        node = %format!("{}/{}", a.namespace.trim_end_matches('/'), a.node_name),
        wheels = %ros_cfg.joint_states_topic,
        joints = ?inputs.joint_names(),
        pose = %ros_cfg.pose_topic,
        imu = %if cfg.imu.is_some() { ros_cfg.imu_topic.as_str() } else { "(no [imu])" },
        lock = %a.lock_topic,
        diagnostics = %a.diagnostics_topic,
        reset = %a.reset_service,
        "faultmon-ros started: locked until the daemon's fresh state allows motion"
    );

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
    let lock_period_ns = (1e9 / a.lock_rate_hz) as u64;
    let diag_period_ns = (1e9 / a.diagnostics_rate_hz) as u64;
    let hardware_id = format!(
        "faultmon {} (shared memory {})",
        domain.node_name,
        domain.root_path.as_deref().unwrap_or("default")
    );
    let step_hook = clock_step_hook();

    let mut events = Events::with_capacity(64);
    let mut last_locked: Option<bool> = None;
    let mut next_lock = 0u64;
    let mut next_diag = 0u64;
    let mut last_state: Option<(u32, u32, bool)> = None;
    let mut next_discovery = 0u64;
    let mut tf_out: Vec<PoseSample> = Vec::with_capacity(16);
    let mut tf_chain_reported = 0u64;
    let (reset_tx, reset_rx) = mpsc::channel::<TriggerResponse>();
    let mut resets_waiting: Vec<RmwRequestId> = Vec::new();
    let mut reset_running = false;
    let mut send_failures = 0u64;

    while !signals.stop_requested() {
        let now = monotonic_ns();
        let wait = next_lock.saturating_sub(now).clamp(100_000, lock_period_ns);
        if let Err(e) = poll.poll(&mut events, Some(Duration::from_nanos(wait))) {
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(ros("waiting on the subscriptions", e));
            }
        }
        let now = monotonic_ns();
        let mut real = realtime_ns();
        if let Some((by, from)) = step_hook {
            if real >= from {
                real = real.saturating_add_signed(by);
            }
        }
        if let crate::clock::ClockEvent::Step(by) = inputs.clocks(real, now) {
            tracing::warn!(
                step_s = by as f64 * 1e-9,
                steps = inputs.clock_steps(),
                "the system clock stepped: header stamps are re-based on the new offset; messages stamped before the step fall outside the daemon's tolerances and are dropped (counted)"
            );
        }

        // Inputs: every subscription drained on every wake-up (the poll is edge-triggered).
        let mut send = |r: Result<(), faultmon_client::IpcError>| {
            if let Err(e) = r {
                send_failures += 1;
                if send_failures.is_power_of_two() {
                    tracing::error!(
                        failures = send_failures,
                        "cannot send to the daemon's input service: {e}"
                    );
                }
            }
        };
        drain(&mut wheels_sub, |r| match r {
            Ok(js) => {
                watched[0].last_message_ns = now;
                match inputs.joint_state(&js, now) {
                    Ok(s) => send(shm.encoders.send(s).map(|_| ())),
                    Err(d) => report_drop(&mut watched[0], Stream::Wheels, &d, &inputs, now),
                }
            }
            Err(why) => undecodable(&mut watched[0], Stream::Wheels, why, &mut inputs, now),
        });
        let mut pose_msg = |w: &mut Watched, h: &Header, p: &msgs::Pose, inputs: &mut Inputs| {
            w.last_message_ns = now;
            match inputs.pose(h, p, now) {
                Ok(s) => send(shm.pose.send(s).map(|_| ())),
                Err(d) => report_drop(w, Stream::Pose, &d, inputs, now),
            }
        };
        let w = &mut watched[1];
        match &mut pose_sub {
            Some(PoseSub::Covariance(s)) => drain(s, |r| match r {
                Ok(m) => pose_msg(w, &m.header, &m.pose.pose, &mut inputs),
                Err(why) => undecodable(w, Stream::Pose, why, &mut inputs, now),
            }),
            Some(PoseSub::Stamped(s)) => drain(s, |r| match r {
                Ok(m) => pose_msg(w, &m.header, &m.pose, &mut inputs),
                Err(why) => undecodable(w, Stream::Pose, why, &mut inputs, now),
            }),
            Some(PoseSub::Odometry(s)) => drain(s, |r| match r {
                Ok(m) => pose_msg(w, &m.header, &m.pose.pose, &mut inputs),
                Err(why) => undecodable(w, Stream::Pose, why, &mut inputs, now),
            }),
            None => {}
        }
        if let Some((dynamic, fixed)) = &mut tf_subs {
            for (sub, is_static) in [(&mut *fixed, true), (&mut *dynamic, false)] {
                drain(sub, |r| {
                    let m = match r {
                        Ok(m) => m,
                        Err(why) => return undecodable(w, Stream::Pose, why, &mut inputs, now),
                    };
                    if !is_static {
                        w.last_message_ns = now;
                    }
                    tf_out.clear();
                    match inputs.tf(&m, is_static, now, &mut tf_out) {
                        Ok(()) => {
                            for s in &tf_out {
                                send(shm.pose.send(*s).map(|_| ()));
                            }
                        }
                        Err(e) => {
                            if now.saturating_sub(tf_chain_reported) > DROP_LOG_NS {
                                tf_chain_reported = now;
                                tracing::error!(
                                    topic = "/tf",
                                    "the transforms cannot give the pose: {e}"
                                );
                            }
                        }
                    }
                });
            }
        }
        if let Some(s) = &mut imu_sub {
            drain(s, |r| match r {
                Ok(m) => {
                    watched[2].last_message_ns = now;
                    match inputs.imu(&m, now) {
                        Ok(x) => {
                            if let Some(sender) = &shm.imu {
                                send(sender.send(x).map(|_| ()));
                            }
                        }
                        Err(d) => report_drop(&mut watched[2], Stream::Imu, &d, &inputs, now),
                    }
                }
                Err(why) => undecodable(&mut watched[2], Stream::Imu, why, &mut inputs, now),
            });
        }

        // The stop: judged as every motor controller must judge the state.
        let allowed = safety.motion_allowed(now);
        let latest: Option<SafetyState> = safety.latest();
        let live = safety.is_live(now);
        let locked = verdict::locked(allowed);
        if last_locked != Some(locked) || now >= next_lock {
            if let Err(e) = lock_pub.publish(Bool { data: locked }) {
                tracing::error!("cannot publish the lock on {}: {e:?}", a.lock_topic);
            }
            if last_locked.is_some() && last_locked != Some(locked) {
                tracing::info!(locked, state = %latest.map_or("none", |s| state::name(s.state)), "lock changed");
            }
            last_locked = Some(locked);
            next_lock = now + lock_period_ns;
        }
        let key = latest.map(|s| {
            (
                s.state,
                s.cause & !faultmon_contract::cause::RESET_ACK,
                live,
            )
        });
        if key != last_state || now >= next_diag {
            let st = status.latest().ok().flatten();
            let d = verdict::diagnostics(
                &hardware_id,
                latest.as_ref(),
                st.as_ref(),
                allowed,
                live,
                &inputs.counters,
                inputs.clock_steps(),
            );
            let header = Header {
                stamp: Time::from_ns(realtime_ns()),
                frame_id: String::new(),
            };
            if let Err(e) = diag_pub.publish(DiagnosticArray {
                header,
                status: vec![d],
            }) {
                tracing::error!(
                    "cannot publish the diagnostics on {}: {e:?}",
                    a.diagnostics_topic
                );
            }
            last_state = key;
            next_diag = now + diag_period_ns;
        }

        // Resets: handed to a worker, answered when it reports.
        while let Ok(Some((id, _))) = server.receive_request() {
            resets_waiting.push(id);
            if !reset_running {
                reset_running = true;
                let tx = reset_tx.clone();
                let d = domain.clone();
                std::thread::spawn(move || {
                    let _ = tx.send(reset_answer(request_reset(d, RESET_TIMEOUT)));
                });
            }
        }
        if let Ok(answer) = reset_rx.try_recv() {
            reset_running = false;
            tracing::info!(
                success = answer.success,
                "reset requested over ROS 2: {}",
                answer.message
            );
            for id in resets_waiting.drain(..) {
                if let Err(e) = server.send_response(id, answer.clone()) {
                    tracing::error!("cannot answer a reset request: {e:?}");
                }
            }
        }

        // Discovery: the pose topic's type, and topics whose publishers use another type.
        if now >= next_discovery {
            next_discovery = now + 500_000_000;
            let writers = ctx.domain_participant().discovered_writers();
            for (i, w) in watched.iter_mut().enumerate() {
                let dds = dds_topic(&w.topic);
                let types: Vec<String> = writers
                    .iter()
                    .filter(|x| *x.publication_topic_data.topic_name() == dds)
                    .map(|x| x.publication_topic_data.type_name.clone())
                    .collect();
                let is_pose = i == 1 && !use_tf;
                if is_pose && pose_sub.is_none() {
                    if let Some(kind) = types.iter().find_map(|t| PoseKind::from_dds(t)) {
                        let t = topic(&node, "ros.pose_topic", &w.topic, kind.type_name(), &qin)?;
                        let mut sub = match kind {
                            PoseKind::Covariance => PoseSub::Covariance(
                                node.create_subscription(&t, Some(qin.clone()))
                                    .map_err(|e| ros("subscribing to the pose", e))?,
                            ),
                            PoseKind::Stamped => PoseSub::Stamped(
                                node.create_subscription(&t, Some(qin.clone()))
                                    .map_err(|e| ros("subscribing to the pose", e))?,
                            ),
                            PoseKind::Odometry => PoseSub::Odometry(
                                node.create_subscription(&t, Some(qin.clone()))
                                    .map_err(|e| ros("subscribing to the pose", e))?,
                            ),
                        };
                        let r = match &mut sub {
                            PoseSub::Covariance(s) => {
                                poll.registry().register(s, POSE, Interest::READABLE)
                            }
                            PoseSub::Stamped(s) => {
                                poll.registry().register(s, POSE, Interest::READABLE)
                            }
                            PoseSub::Odometry(s) => {
                                poll.registry().register(s, POSE, Interest::READABLE)
                            }
                        };
                        r.map_err(|e| ros("registering the pose", e))?;
                        tracing::info!(topic = %w.topic, r#type = %ros_type(&kind_dds(kind)), "pose topic found");
                        pose_sub = Some(sub);
                        w.last_message_ns = now;
                    }
                }
                let wrong = types.iter().find(|t| {
                    if is_pose {
                        PoseKind::from_dds(t).is_none()
                    } else {
                        t.as_str() != w.expects
                    }
                });
                if let Some(t) = wrong {
                    if w.wrong_type_reported.as_ref() != Some(t) {
                        tracing::error!(
                            topic = %w.topic,
                            "a publisher on {} sends {}, but faultmon-ros reads {} there: its messages cannot be used (locked while the daemon has no evidence)",
                            w.topic,
                            ros_type(t),
                            if is_pose { "geometry_msgs/msg/PoseWithCovarianceStamped, geometry_msgs/msg/PoseStamped or nav_msgs/msg/Odometry (or set ros.pose_topic = \"/tf\")".to_string() } else { ros_type(w.expects) }
                        );
                        w.wrong_type_reported = Some(t.clone());
                    }
                }
            }
            for w in &mut watched {
                let silent = now.saturating_sub(w.last_message_ns) > SILENCE_NS;
                if silent && !w.silent_reported {
                    tracing::warn!(topic = %w.topic, "no message on {} for {:.0} s (expected: {}); the daemon goes STALE without it", w.topic, SILENCE_NS as f64 * 1e-9, if w.expects == "a pose" { "a pose".to_string() } else { ros_type(w.expects) });
                    w.silent_reported = true;
                } else if !silent && w.silent_reported {
                    tracing::info!(topic = %w.topic, "messages on {} again", w.topic);
                    w.silent_reported = false;
                }
            }
            if use_tf && now.saturating_sub(start) > SILENCE_NS {
                if let Err(e) = inputs.tf_chain() {
                    if now.saturating_sub(tf_chain_reported) > DROP_LOG_NS {
                        tf_chain_reported = now;
                        tracing::error!(topic = "/tf", "no pose from the transforms: the chain ros.map_frame {:?} -> ros.base_frame {:?} does not connect: {e}", ros_cfg.map_frame, ros_cfg.base_frame);
                    }
                }
            }
        }
    }
    // Locked on the way out: a stopping adapter must not leave an "unlocked" as its last word.
    let _ = lock_pub.publish(Bool { data: true });
    watching.store(false, std::sync::atomic::Ordering::Relaxed);
    let _ = watcher.join();
    tracing::info!("faultmon-ros stopping (lock published true)");
    Ok(())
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

fn kind_dds(k: PoseKind) -> String {
    k.type_name().dds_msg_type()
}

/// Takes every message waiting on `sub` (the poll is edge-triggered): each to `f`, and an
/// undecodable one as its reason, which ends the drain.
fn drain<M: 'static + serde::de::DeserializeOwned>(
    sub: &mut Subscription<M>,
    mut f: impl FnMut(Result<M, String>),
) {
    loop {
        match sub.take() {
            Ok(Some((m, _))) => f(Ok(m)),
            Ok(None) => break,
            Err(e) => {
                f(Err(format!("undecodable: {e:?}")));
                break;
            }
        }
    }
}

/// A message that could not be decoded: counted as invalid on its stream, and reported.
fn undecodable(w: &mut Watched, s: Stream, why: String, inputs: &mut Inputs, now: u64) {
    inputs.counters[s as usize].invalid += 1;
    report_drop(w, s, &Dropped::Invalid(why), inputs, now);
}

/// One line per stream and reason interval: the reason, and how many were dropped since.
fn report_drop(w: &mut Watched, s: Stream, d: &Dropped, inputs: &Inputs, now: u64) {
    let c = &inputs.counters[s as usize];
    if now.saturating_sub(w.last_drop_log_ns) >= DROP_LOG_NS || w.last_drop_log_ns == 0 {
        tracing::error!(
            topic = %w.topic,
            dropped = c.dropped(),
            since_last_line = c.dropped() - w.drops_at_last_log,
            "a message on {} was not forwarded: {d}",
            w.topic
        );
        w.last_drop_log_ns = now;
        w.drops_at_last_log = c.dropped();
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
