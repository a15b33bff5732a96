//! The adapter's side of the DDS graph: the node, its subscriptions, publishers and reset
//! service, and what discovery says about who else writes where. No decisions are made here
//! ([`crate::adapter`] makes them); every sample taken comes with its writer's GUID.

use crate::error::{ros, AdapterError};
use crate::graph::Guid;
use faultmon_config::Config;
use faultmon_ros_map::msgs::{
    Bool, DiagnosticArray, Header, Imu, JointState, Odometry, PoseStamped,
    PoseWithCovarianceStamped, TfMessage, Twist,
};
use ros2_client::dds::rustdds::mio1::{Interest, Poll, Token};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse,
};
use ros2_client::Client;
use ros2_client::{
    Context, ContextOptions, Message, MessageTypeName, Name, Node, NodeName, NodeOptions,
    Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName, Subscription,
};
use serde::{Deserialize, Serialize};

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

/// `geometry_msgs/msg/TwistStamped` (twist_mux's `use_stamped`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Header.
    pub header: Header,
    /// Twist.
    pub twist: Twist,
}
impl Message for TwistStamped {}

/// The stop command's publisher, of the type twist_mux expects.
pub enum StopPub {
    /// `geometry_msgs/msg/Twist`.
    Plain(Publisher<Twist>),
    /// `geometry_msgs/msg/TwistStamped`.
    Stamped(Publisher<TwistStamped>),
}

/// A velocity command input of twist_mux, read to know when the commands have gone quiet.
pub enum CommandSub {
    /// `geometry_msgs/msg/Twist`.
    Plain(Subscription<Twist>),
    /// `geometry_msgs/msg/TwistStamped`.
    Stamped(Subscription<TwistStamped>),
}

/// Poll tokens.
pub const WHEELS: Token = Token(1);
/// The pose topic.
pub const POSE: Token = Token(2);
/// `/tf`.
pub const TF: Token = Token(3);
/// `/tf_static`.
pub const TF_STATIC: Token = Token(4);
/// The IMU.
pub const IMU: Token = Token(5);
/// The reset service.
pub const RESET: Token = Token(6);
/// The state watcher's waker.
pub const STATE_CHANGED: Token = Token(7);
/// The adapter's own lock, heard back.
pub const LOCK_ECHO: Token = Token(8);

/// The pose topic's message, as its publishers announce it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseKind {
    /// `geometry_msgs/msg/PoseWithCovarianceStamped` (amcl).
    Covariance,
    /// `geometry_msgs/msg/PoseStamped`.
    Stamped,
    /// `nav_msgs/msg/Odometry`.
    Odometry,
}

impl PoseKind {
    /// From a DDS type name.
    pub fn from_dds(type_name: &str) -> Option<PoseKind> {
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

    /// Its DDS type name.
    pub fn dds(self) -> String {
        self.type_name().dds_msg_type()
    }
}

/// The pose subscription, of the kind found on the topic.
pub enum PoseSub {
    /// PoseWithCovarianceStamped.
    Covariance(Subscription<PoseWithCovarianceStamped>),
    /// PoseStamped.
    Stamped(Subscription<PoseStamped>),
    /// Odometry.
    Odometry(Subscription<Odometry>),
}

/// The DDS form of a ROS 2 topic name.
pub fn dds_topic(topic: &str) -> String {
    format!("rt{topic}")
}

/// The ROS 2 form of a DDS type name (`pkg::msg::dds_::T_` → `pkg/msg/T`).
pub fn ros_type(dds: &str) -> String {
    dds.replace("::dds_::", "::")
        .trim_end_matches('_')
        .replace("::", "/")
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

/// The node and everything it holds on the graph.
pub struct Connection {
    /// The DDS context (discovery is read from its participant).
    pub ctx: Context,
    node: Node,
    /// What the loop waits on.
    pub poll: Poll,
    qin: QosProfile,
    /// `/joint_states`.
    pub wheels: Subscription<JointState>,
    /// `/tf` and the static transforms, with `pose_topic = "/tf"`.
    pub tf: Option<(Subscription<TfMessage>, Subscription<TfMessage>)>,
    /// The pose topic, once its type is known from discovery.
    pub pose: Option<PoseSub>,
    /// The IMU, with `[imu]`.
    pub imu: Option<Subscription<Imu>>,
    /// The twist_mux lock.
    pub lock: Publisher<Bool>,
    /// The lock heard back: the proof that this participant's DDS still works.
    pub lock_echo: Subscription<Bool>,
    /// `/diagnostics`.
    pub diagnostics: Publisher<DiagnosticArray>,
    /// The reset service.
    pub reset: Server<TriggerRequest, TriggerResponse>,
    /// The zero command while motion is not allowed.
    pub stop: StopPub,
    /// twist_mux's `list_parameters` service.
    pub list_params: Client<ListParametersRequest, ListParametersResponse>,
    /// twist_mux's `get_parameters` service.
    pub get_params: Client<GetParametersRequest, GetParametersResponse>,
    /// twist_mux's command inputs (topic, subscription), as its parameters list them.
    pub commands: Vec<(String, CommandSub)>,
    /// The DDS domain joined.
    pub domain_id: u16,
}

/// The DDS participant's options: the domain, and DDS Security with the adapter's enclave
/// (checked before, by [`crate::security::preflight`]).
fn context_options(
    a: &faultmon_config::raw::RawRosAdapter,
    domain_id: u16,
) -> Result<ContextOptions, AdapterError> {
    let opts = ContextOptions::new().domain_id(domain_id);
    if a.security_enclave.is_empty() {
        return Ok(opts);
    }
    let dir = std::path::Path::new(&a.security_enclave);
    #[cfg(feature = "sros2")]
    {
        tracing::info!(enclave = %dir.display(), "DDS Security on: only participants the identity CA authenticates, with the permissions the permissions CA signed, are heard");
        // SROS2 keys are not encrypted (`ros2 security create_enclave`): no password.
        Ok(opts.enable_security(dir, String::new()))
    }
    #[cfg(not(feature = "sros2"))]
    {
        let _ = opts;
        Err(crate::security::EnclaveError::NotBuilt.into())
    }
}

impl Connection {
    /// Joins the graph as `cfg`'s `[ros.adapter]` says and creates every endpoint but the
    /// pose's (its type is learnt from discovery, [`Connection::subscribe_pose`]). An enclave
    /// must have passed [`crate::security::preflight`] first.
    pub fn open(cfg: &Config) -> Result<Connection, AdapterError> {
        let a = &cfg.ros.adapter;
        let domain_id = match a.domain_id {
            -1 => std::env::var("ROS_DOMAIN_ID")
                .ok()
                .and_then(|v| v.parse::<u16>().ok())
                .unwrap_or(0),
            d => d as u16,
        };
        let ctx = Context::with_options(context_options(a, domain_id)?)
            .map_err(|e| ros("joining the DDS domain", e))?;
        let node_name =
            NodeName::new(&a.namespace, &a.node_name).map_err(|e| AdapterError::Name {
                key: "ros.adapter.node_name",
                name: a.node_name.clone(),
                message: format!("{e:?}"),
            })?;
        let mut node: Node = ctx
            .new_node(node_name, NodeOptions::new().enable_rosout(false))
            .map_err(|e| ros("creating the node", e))?;
        let poll = Poll::new().map_err(|e| ros("creating the poll", e))?;
        let qin = input_qos();
        let (wheels, tf, imu) = subscribe_inputs(&mut node, &poll, cfg, &qin)?;
        let (lock, lock_echo, diagnostics, stop) = outputs(&mut node, &poll, a)?;
        let mapping = match a.service_mapping.as_str() {
            "cyclone" => ServiceMapping::Cyclone,
            "basic" => ServiceMapping::Basic,
            _ => ServiceMapping::Enhanced,
        };
        let sq = QosProfile::publisher_default()
            .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
            .history(ros2_client::qos::History::KeepLast { depth: 10 });
        let mut reset: Server<TriggerRequest, TriggerResponse> = node
            .create_server(
                mapping,
                &name("ros.adapter.reset_service", &a.reset_service)?,
                &ServiceTypeName::new("std_srvs", "Trigger"),
                sq.clone(),
                sq,
            )
            .map_err(|e| ros("offering the reset service", e))?;
        poll.registry()
            .register(&mut reset, RESET, Interest::READABLE)
            .map_err(|e| ros("registering the reset service", e))?;
        let (list_params, get_params) = mux_clients(&mut node, a, mapping)?;
        Ok(Connection {
            ctx,
            node,
            poll,
            qin,
            wheels,
            tf,
            pose: None,
            imu,
            lock,
            lock_echo,
            diagnostics,
            reset,
            stop,
            list_params,
            get_params,
            commands: Vec::new(),
            domain_id,
        })
    }

    /// Publishes one zero command on the stop topic.
    pub fn publish_stop(&self, realtime_ns: u64) -> Result<(), String> {
        match &self.stop {
            StopPub::Plain(p) => p.publish(Twist::default()).map_err(|e| format!("{e:?}")),
            StopPub::Stamped(p) => p
                .publish(TwistStamped {
                    header: Header {
                        stamp: faultmon_ros_map::msgs::Time::from_ns(realtime_ns),
                        frame_id: String::new(),
                    },
                    twist: Twist::default(),
                })
                .map_err(|e| format!("{e:?}")),
        }
    }

    /// Reads twist_mux's command input `topic` (as `TwistStamped` with `stamped`), once.
    pub fn watch_command(
        &mut self,
        key: &'static str,
        topic: &str,
        stamped: bool,
    ) -> Result<(), AdapterError> {
        if self.commands.iter().any(|(t, _)| t == topic) {
            return Ok(());
        }
        let ty = if stamped {
            MessageTypeName::new("geometry_msgs", "TwistStamped")
        } else {
            MessageTypeName::new("geometry_msgs", "Twist")
        };
        let t = self
            .node
            .create_topic(&name(key, topic)?, ty, &self.qin)
            .map_err(|e| ros(format!("topic {topic}"), e))?;
        let q = Some(self.qin.clone());
        let e = |e| ros("subscribing to a twist_mux input", e);
        let sub = if stamped {
            CommandSub::Stamped(self.node.create_subscription(&t, q).map_err(e)?)
        } else {
            CommandSub::Plain(self.node.create_subscription(&t, q).map_err(e)?)
        };
        self.commands.push((topic.to_string(), sub));
        Ok(())
    }

    /// Subscribes to the pose topic as `kind`.
    pub fn subscribe_pose(&mut self, topic: &str, kind: PoseKind) -> Result<(), AdapterError> {
        let t = self
            .node
            .create_topic(&name("ros.pose_topic", topic)?, kind.type_name(), &self.qin)
            .map_err(|e| ros(format!("topic {topic}"), e))?;
        let q = Some(self.qin.clone());
        let e = |e| ros("subscribing to the pose", e);
        let mut sub = match kind {
            PoseKind::Covariance => {
                PoseSub::Covariance(self.node.create_subscription(&t, q).map_err(e)?)
            }
            PoseKind::Stamped => PoseSub::Stamped(self.node.create_subscription(&t, q).map_err(e)?),
            PoseKind::Odometry => {
                PoseSub::Odometry(self.node.create_subscription(&t, q).map_err(e)?)
            }
        };
        let reg = self.poll.registry();
        match &mut sub {
            PoseSub::Covariance(s) => reg.register(s, POSE, Interest::READABLE),
            PoseSub::Stamped(s) => reg.register(s, POSE, Interest::READABLE),
            PoseSub::Odometry(s) => reg.register(s, POSE, Interest::READABLE),
        }
        .map_err(|e| ros("registering the pose", e))?;
        self.pose = Some(sub);
        Ok(())
    }

    /// The writers of other participants on each DDS topic, with their type: one read of
    /// discovery for a whole pass (this participant's own writers left out by their prefix).
    pub fn writers(&self) -> Vec<(String, String, Guid)> {
        use ros2_client::dds::rustdds::RTPSEntity;
        let dp = self.ctx.domain_participant();
        let own = dp.guid().to_bytes();
        dp.discovered_writers()
            .into_iter()
            .filter(|w| w.writer_proxy.remote_writer_guid.to_bytes()[..12] != own[..12])
            .map(|w| {
                (
                    w.publication_topic_data.topic_name().to_string(),
                    w.publication_topic_data.type_name.clone(),
                    Guid(w.writer_proxy.remote_writer_guid.to_bytes()),
                )
            })
            .collect()
    }
}

/// The GUID of a sample's writer.
pub fn writer_of(mi: &ros2_client::MessageInfo) -> Guid {
    Guid(mi.publisher_gid().to_bytes16())
}

/// Takes every message waiting on `sub` (the poll is edge-triggered): each to `f` with its
/// writer, an undecodable one as its reason.
pub fn drain<M: 'static + serde::de::DeserializeOwned>(
    sub: &mut Subscription<M>,
    mut f: impl FnMut(Result<(M, Guid), String>),
) {
    // A bound per wake-up, so that a flood on one topic cannot starve the lock.
    for _ in 0..10_000 {
        match sub.take() {
            Ok(Some((m, mi))) => f(Ok((m, writer_of(&mi)))),
            Ok(None) => break,
            Err(e) => f(Err(format!("undecodable: {e:?}"))),
        }
    }
}

/// Topic `t` (named by config key `key`) of type `ty`.
fn make_topic(
    node: &Node,
    key: &'static str,
    t: &str,
    ty: MessageTypeName,
    q: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, AdapterError> {
    node.create_topic(&name(key, t)?, ty, q)
        .map_err(|e| ros(format!("topic {t}"), e))
}

/// A subscription to `topic`, registered with `poll` under `token`; `what` names it in errors.
fn subscribe<D: for<'de> Deserialize<'de> + 'static>(
    node: &mut Node,
    poll: &Poll,
    topic: &ros2_client::dds::rustdds::Topic,
    q: &QosProfile,
    token: Token,
    what: &str,
) -> Result<Subscription<D>, AdapterError> {
    let mut s: Subscription<D> = node
        .create_subscription(topic, Some(q.clone()))
        .map_err(|e| ros(format!("subscribing to {what}"), e))?;
    poll.registry()
        .register(&mut s, token, Interest::READABLE)
        .map_err(|e| ros(format!("registering {what}"), e))?;
    Ok(s)
}

/// The inputs' subscriptions.
type InputSubscriptions = (
    Subscription<JointState>,
    Option<(Subscription<TfMessage>, Subscription<TfMessage>)>,
    Option<Subscription<Imu>>,
);

/// The wheels, the transforms when the pose comes from `/tf` (the pose topic itself is
/// subscribed once its publishers say its type), and the IMU when `[imu]` is configured.
fn subscribe_inputs(
    node: &mut Node,
    poll: &Poll,
    cfg: &Config,
    qin: &QosProfile,
) -> Result<InputSubscriptions, AdapterError> {
    let r = &cfg.ros;
    let t = make_topic(
        node,
        "ros.joint_states_topic",
        &r.joint_states_topic,
        MessageTypeName::new("sensor_msgs", "JointState"),
        qin,
    )?;
    let wheels = subscribe(node, poll, &t, qin, WHEELS, "the wheels")?;
    let mut tf = None;
    if r.pose_topic == "/tf" {
        let tf_type = || MessageTypeName::new("tf2_msgs", "TFMessage");
        let t = make_topic(node, "ros.pose_topic", "/tf", tf_type(), qin)?;
        let dynamic = subscribe(node, poll, &t, qin, TF, "/tf")?;
        // tf_static is latched: a late joiner gets it only as reliable and transient-local.
        let qs = QosProfile::subscription_default()
            .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
            .durability(ros2_client::qos::Durability::TransientLocal)
            .history(ros2_client::qos::History::KeepLast { depth: 100 });
        let t = make_topic(
            node,
            "ros.tf_static_topic",
            &r.tf_static_topic,
            tf_type(),
            &qs,
        )?;
        let fixed = subscribe(node, poll, &t, &qs, TF_STATIC, "the static transforms")?;
        tf = Some((dynamic, fixed));
    }
    let mut imu = None;
    if cfg.imu.is_some() {
        if r.imu_topic.is_empty() {
            return Err(AdapterError::Config(faultmon_config::ConfigError::Invalid {
                key: "ros.imu_topic".into(),
                message: "[imu] is configured but ros.imu_topic is empty: name the robot's sensor_msgs/msg/Imu topic".into(),
            }));
        }
        let t = make_topic(
            node,
            "ros.imu_topic",
            &r.imu_topic,
            MessageTypeName::new("sensor_msgs", "Imu"),
            qin,
        )?;
        imu = Some(subscribe(node, poll, &t, qin, IMU, "the IMU")?);
    }
    Ok((wheels, tf, imu))
}

/// What the adapter publishes.
type Outputs = (
    Publisher<Bool>,
    Subscription<Bool>,
    Publisher<DiagnosticArray>,
    StopPub,
);

/// The lock with the reader that hears it back, the diagnostics, and the stop topic (stamped or
/// not, as twist_mux is configured).
fn outputs(
    node: &mut Node,
    poll: &Poll,
    a: &faultmon_config::raw::RawRosAdapter,
) -> Result<Outputs, AdapterError> {
    let qout = output_qos();
    let t = make_topic(
        node,
        "ros.adapter.lock_topic",
        &a.lock_topic,
        MessageTypeName::new("std_msgs", "Bool"),
        &qout,
    )?;
    let lock: Publisher<Bool> = node
        .create_publisher(&t, Some(qout.clone()))
        .map_err(|e| ros("publishing the lock", e))?;
    let lock_echo = subscribe(node, poll, &t, &qout, LOCK_ECHO, "the lock's echo")?;
    let t = make_topic(
        node,
        "ros.adapter.diagnostics_topic",
        &a.diagnostics_topic,
        MessageTypeName::new("diagnostic_msgs", "DiagnosticArray"),
        &qout,
    )?;
    let diagnostics: Publisher<DiagnosticArray> = node
        .create_publisher(&t, Some(qout.clone()))
        .map_err(|e| ros("publishing the diagnostics", e))?;
    let ty = if a.stop_stamped {
        "TwistStamped"
    } else {
        "Twist"
    };
    let t = make_topic(
        node,
        "ros.adapter.stop_topic",
        &a.stop_topic,
        MessageTypeName::new("geometry_msgs", ty),
        &qout,
    )?;
    let stop_err = |e| ros("publishing the stop command", e);
    let stop = if a.stop_stamped {
        StopPub::Stamped(
            node.create_publisher(&t, Some(qout.clone()))
                .map_err(stop_err)?,
        )
    } else {
        StopPub::Plain(
            node.create_publisher(&t, Some(qout.clone()))
                .map_err(stop_err)?,
        )
    };
    Ok((lock, lock_echo, diagnostics, stop))
}

/// twist_mux's parameter services' clients: list and get.
type MuxClients = (
    Client<ListParametersRequest, ListParametersResponse>,
    Client<GetParametersRequest, GetParametersResponse>,
);

/// Clients of twist_mux's parameter services, to check how it is wired.
fn mux_clients(
    node: &mut Node,
    a: &faultmon_config::raw::RawRosAdapter,
    mapping: ServiceMapping,
) -> Result<MuxClients, AdapterError> {
    let pq = QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::DEFAULT)
        .history(ros2_client::qos::History::KeepLast { depth: 10 });
    let service = |s: &str| {
        name(
            "ros.adapter.twist_mux_node",
            &format!("{}/{s}", a.twist_mux_node),
        )
    };
    let list_params = node
        .create_client(
            mapping,
            &service("list_parameters")?,
            &ServiceTypeName::new("rcl_interfaces", "ListParameters"),
            pq.clone(),
            pq.clone(),
        )
        .map_err(|e| ros("a client of twist_mux's list_parameters", e))?;
    let get_params = node
        .create_client(
            mapping,
            &service("get_parameters")?,
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            pq.clone(),
            pq,
        )
        .map_err(|e| ros("a client of twist_mux's get_parameters", e))?;
    Ok((list_params, get_params))
}
