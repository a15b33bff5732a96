//! The iceoryx2 port layer: the node, and opening services so that start order does not matter
//! and faultmon never asks an existing service for more than it needs. The daemon and the clients
//! open their services through it, so both create them with the same limits.
//!
//! Each pub-sub service is opened first with the minimum faultmon requires; only if it does not
//! exist is it created, with the limits below (the creator's limits bind every later opener, so
//! every faultmon tool creates a service with the same ones). Races between two creators are
//! retried. Every pub-sub service has an event service of the same name.

use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event as event_factory, publish_subscribe as ps_factory};
use std::fmt::Debug;
use thiserror::Error;

/// A pub-sub service of payload `T` on the IPC transport.
pub type PubSub<T> = ps_factory::PortFactory<ipc::Service, T, ()>;
/// An event service on the IPC transport.
pub type Event = event_factory::PortFactory<ipc::Service>;

/// Failures of the port layer. Each names the service or file involved.
#[derive(Debug, Error)]
pub enum IpcError {
    /// The iceoryx2 config (file, root path or prefix) or a name handed to iceoryx2 is unusable.
    #[error("iceoryx2 domain: {key}: {what}{}", cause_suffix(.source.as_deref()))]
    Domain {
        /// The config key at fault (`daemon.iceoryx2_root_path`, …).
        key: &'static str,
        /// What is wrong with its value.
        what: String,
        /// The underlying error (iceoryx2's or the file system's), when there is one.
        #[source]
        source: Option<Cause>,
    },
    /// The node could not be created.
    #[error("cannot create iceoryx2 node '{name}': {source} (is the root path writable, and do all robot processes run as the same user?)")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2's error.
        #[source]
        source: Cause,
    },
    /// A service could not be opened or created.
    #[error("service '{service}': {what}{}", cause_suffix(.source.as_deref()))]
    Service {
        /// Service name.
        service: String,
        /// What failed, and what it means for faultmon.
        what: String,
        /// iceoryx2's error, when there is one.
        #[source]
        source: Option<Cause>,
    },
    /// Another publisher holds a single-publisher service.
    #[error("service '{service}' already has its one publisher: another faultmon is running on these services (or a process impersonating it); stop it first")]
    AlreadyPublished {
        /// Service name.
        service: String,
    },
    /// A port could not be created, or sending or receiving failed.
    #[error("{what} on '{service}': {source}")]
    Port {
        /// Which port operation.
        what: &'static str,
        /// Service name.
        service: String,
        /// iceoryx2's error.
        #[source]
        source: Cause,
    },
}

/// An underlying error kept as the source of an [`IpcError`].
pub type Cause = Box<dyn std::error::Error + Send + Sync>;

impl IpcError {
    /// A [`IpcError::Service`] failure with iceoryx2's error as its source.
    fn service(service: &str, what: impl Into<String>, source: impl Into<Cause>) -> IpcError {
        IpcError::Service {
            service: service.to_string(),
            what: what.into(),
            source: Some(source.into()),
        }
    }

    /// A [`IpcError::Service`] refusal of faultmon's own (no underlying error).
    fn refused(service: &str, what: impl Into<String>) -> IpcError {
        IpcError::Service {
            service: service.to_string(),
            what: what.into(),
            source: None,
        }
    }
}

/// `": <cause>"`, or nothing: the messages stay one line with the cause at the end.
fn cause_suffix(source: Option<&(dyn std::error::Error + Send + Sync)>) -> String {
    source.map(|e| format!(": {e}")).unwrap_or_default()
}

/// Limits a service is created with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PubSubLimits {
    /// Most publishers.
    pub publishers: usize,
    /// Most subscribers.
    pub subscribers: usize,
    /// Samples a late subscriber receives on connection.
    pub history: usize,
    /// Samples a subscriber buffers (oldest overwritten when full: safe overflow).
    pub buffer: usize,
}

/// `faultmon/safety` and `faultmon/status`: one publisher (the daemon), the newest state
/// delivered to a subscriber that connects late.
pub const SAFETY_LIMITS: PubSubLimits = PubSubLimits {
    publishers: 1,
    subscribers: 16,
    history: 1,
    buffer: 4,
};

/// `faultmon/reset`: a few operator tools; no history, so an old request is never replayed to
/// a restarted daemon.
pub const RESET_LIMITS: PubSubLimits = PubSubLimits {
    publishers: 4,
    subscribers: 4,
    history: 0,
    buffer: 8,
};

/// The ROS 2 adapter's status (`faultmon.RosStatus.v1`): one adapter, with room for a restarted
/// one next to its dead predecessor; the newest delivered to a late subscriber; a buffer that
/// holds a burst of reset requests (one publication each) until the daemon's recorder reads them.
pub const ROS_STATUS_LIMITS: PubSubLimits = PubSubLimits {
    publishers: 2,
    subscribers: 16,
    history: 1,
    buffer: 32,
};

/// Input services when faultmon creates them: room for a restarted publisher next to its dead
/// predecessor until it is cleaned up, and for recorders.
pub fn input_limits(buffer: usize) -> PubSubLimits {
    PubSubLimits {
        publishers: 2,
        subscribers: 8,
        history: 0,
        buffer,
    }
}

/// Notifiers and listeners of every event service faultmon creates.
pub const EVENT_NOTIFIERS: usize = 4;
/// See [`EVENT_NOTIFIERS`].
pub const EVENT_LISTENERS: usize = 16;

/// Whether the pub-sub service `name` still exists in the domain (its files may be deleted
/// under a running daemon).
pub fn service_exists(cfg: &iceoryx2::config::Config, name: &str) -> bool {
    let Ok(sn) = ServiceName::new(name) else {
        return false;
    };
    // An error reading the service's details counts as gone: the daemon then stops, fail-safe.
    matches!(
        ipc::Service::does_exist(&sn, cfg, MessagingPattern::PublishSubscribe),
        Ok(true)
    )
}

/// A node in the domain. Signal handling stays with faultmon (see `signals`), so that every
/// resource is released on SIGTERM.
pub fn node(cfg: &iceoryx2::config::Config, name: &str) -> Result<Node<ipc::Service>, IpcError> {
    let err = |source: Cause| IpcError::Node {
        name: name.to_string(),
        source,
    };
    let node_name = NodeName::new(name).map_err(|e| err(e.into()))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| err(e.into()))
}

fn service_name(name: &str) -> Result<ServiceName, IpcError> {
    ServiceName::new(name).map_err(|e| IpcError::service(name, "invalid service name", e))
}

/// Opens the pub-sub service `name`, requiring `need` of an existing one (nothing when `None`),
/// or creates it with `create`.
pub fn open_pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
    need: Option<PubSubLimits>,
    create: PubSubLimits,
) -> Result<PubSub<T>, IpcError> {
    let sn = service_name(name)?;
    for _ in 0..20 {
        let mut b = node.service_builder(&sn).publish_subscribe::<T>();
        if let Some(n) = need {
            b = b
                .max_publishers(n.publishers)
                .max_subscribers(n.subscribers)
                .history_size(n.history)
                .subscriber_max_buffer_size(n.buffer);
        }
        match b.open() {
            Ok(s) => return Ok(s),
            Err(iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError::DoesNotExist) => {}
            Err(e) => return Err(IpcError::service(name, "cannot open (its creator's limits or payload type differ from faultmon's)", e)),
        }
        let created = node
            .service_builder(&sn)
            .publish_subscribe::<T>()
            .max_publishers(create.publishers)
            .max_subscribers(create.subscribers)
            .history_size(create.history)
            .subscriber_max_buffer_size(create.buffer)
            .enable_safe_overflow(true)
            .create();
        match created {
            Ok(s) => return Ok(s),
            Err(iceoryx2::service::builder::publish_subscribe::PublishSubscribeCreateError::AlreadyExists)
            | Err(iceoryx2::service::builder::publish_subscribe::PublishSubscribeCreateError::IsBeingCreatedByAnotherInstance) => {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            Err(e) => return Err(IpcError::service(name, "cannot create", e)),
        }
    }
    Err(IpcError::refused(
        name,
        "kept changing between open and create; giving up",
    ))
}

/// Opens or creates the event service `name` (same name as its pub-sub service).
pub fn open_event(node: &Node<ipc::Service>, name: &str) -> Result<Event, IpcError> {
    let sn = service_name(name)?;
    for _ in 0..20 {
        match node.service_builder(&sn).event().open() {
            Ok(s) => return Ok(s),
            Err(iceoryx2::service::builder::event::EventOpenError::DoesNotExist) => {}
            Err(e) => return Err(IpcError::service(name, "cannot open the event service", e)),
        }
        match node
            .service_builder(&sn)
            .event()
            .max_notifiers(EVENT_NOTIFIERS)
            .max_listeners(EVENT_LISTENERS)
            .create()
        {
            Ok(s) => return Ok(s),
            Err(iceoryx2::service::builder::event::EventCreateError::AlreadyExists)
            | Err(iceoryx2::service::builder::event::EventCreateError::IsBeingCreatedByAnotherInstance) => {
                std::thread::sleep(std::time::Duration::from_millis(5));
            }
            Err(e) => return Err(IpcError::service(name, "cannot create the event service", e)),
        }
    }
    Err(IpcError::refused(
        name,
        "event service kept changing between open and create; giving up",
    ))
}

/// A publisher with its notifier: sends a copy, then wakes the listeners.
pub struct Sender<T: Debug + ZeroCopySend + 'static> {
    service: String,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    notifier: iceoryx2::port::notifier::Notifier<ipc::Service>,
    _pubsub: PubSub<T>,
    _event: Event,
}

/// Who may publish on a service a [`Sender`] opens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Publishers {
    /// Exactly one publisher, this one, on a service with safe overflow: the daemon's safety and
    /// status services, where a second publisher would be a forger.
    One,
    /// Any number up to the service's limit (inputs, reset requests).
    Shared,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Sender<T> {
    /// Opens (or creates) the service pair `name` and a publisher and notifier on it.
    pub fn open(
        node: &Node<ipc::Service>,
        name: &str,
        need: Option<PubSubLimits>,
        create: PubSubLimits,
        publishers: Publishers,
    ) -> Result<Sender<T>, IpcError> {
        let single = publishers == Publishers::One;
        let pubsub = open_pubsub::<T>(node, name, need, create)?;
        if single && !pubsub.static_config().has_safe_overflow() {
            return Err(IpcError::refused(
                name,
                "was created by another process without safe overflow (enable_safe_overflow = false): a subscriber that stops reading would block the daemon's publication; remove the service and let faultmon or faultmon_client create it",
            ));
        }
        if single && pubsub.static_config().max_publishers() != 1 {
            return Err(IpcError::refused(
                name,
                format!(
                    "was created by another process admitting {} publishers; it must admit exactly one (let faultmon or faultmon_client create it)",
                    pubsub.static_config().max_publishers()
                ),
            ));
        }
        // Never wait for a subscriber: a full buffer loses that subscriber's sample, not the loop.
        let publisher = pubsub
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| {
                if single {
                    IpcError::AlreadyPublished {
                        service: name.to_string(),
                    }
                } else {
                    IpcError::Port {
                        what: "create publisher",
                        service: name.to_string(),
                        source: e.into(),
                    }
                }
            })?;
        let event = open_event(node, name)?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::Port {
                what: "create notifier",
                service: name.to_string(),
                source: e.into(),
            })?;
        Ok(Sender {
            service: name.to_string(),
            publisher,
            notifier,
            _pubsub: pubsub,
            _event: event,
        })
    }

    /// Sends `v` and notifies; returns how many subscribers it reached.
    pub fn send(&self, v: T) -> Result<usize, IpcError> {
        let n = self.send_silently(v)?;
        self.notify()?;
        Ok(n)
    }

    /// Wakes the listeners of the service (after [`Sender::send_silently`]).
    pub fn notify(&self) -> Result<(), IpcError> {
        self.notifier
            .notify()
            .map(|_| ())
            .map_err(|e| IpcError::Port {
                what: "notify",
                service: self.service.clone(),
                source: e.into(),
            })
    }

    /// Sends without notifying: the sample is in shared memory, where a polling subscriber reads
    /// it, but a waiting one is not woken until [`Sender::notify`] (or never: the tests'
    /// publishers that never notify).
    pub fn send_silently(&self, v: T) -> Result<usize, IpcError> {
        self.publisher.send_copy(v).map_err(|e| IpcError::Port {
            what: "send",
            service: self.service.clone(),
            source: e.into(),
        })
    }
}

/// A subscriber with its listener.
pub struct Receiver<T: Debug + ZeroCopySend + 'static> {
    service: String,
    /// The subscriber.
    pub subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    /// The listener of the event service of the same name (attach it to a WaitSet).
    pub listener: iceoryx2::port::listener::Listener<ipc::Service>,
    _pubsub: PubSub<T>,
    _event: Event,
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Receiver<T> {
    /// Opens (or creates) the service pair `name`, a subscriber and a listener.
    pub fn open(
        node: &Node<ipc::Service>,
        name: &str,
        need: Option<PubSubLimits>,
        create: PubSubLimits,
    ) -> Result<Receiver<T>, IpcError> {
        let pubsub = open_pubsub::<T>(node, name, need, create)?;
        let subscriber = pubsub
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::Port {
                what: "create subscriber",
                service: name.to_string(),
                source: e.into(),
            })?;
        let event = open_event(node, name)?;
        let listener = event
            .listener_builder()
            .create()
            .map_err(|e| IpcError::Port {
                what: "create listener",
                service: name.to_string(),
                source: e.into(),
            })?;
        Ok(Receiver {
            service: name.to_string(),
            subscriber,
            listener,
            _pubsub: pubsub,
            _event: event,
        })
    }

    /// The next sample, copied out of shared memory.
    pub fn receive(&self) -> Result<Option<T>, IpcError> {
        Ok(self.receive_with_origin()?.map(|(v, _)| v))
    }

    /// The next sample with the id of the publisher that sent it.
    pub fn receive_with_origin(&self) -> Result<Option<(T, u128)>, IpcError> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some((*s.payload(), s.header().publisher_id().value()))),
            Ok(None) => Ok(None),
            Err(e) => Err(IpcError::Port {
                what: "receive",
                service: self.service.clone(),
                source: e.into(),
            }),
        }
    }

    /// Consumes pending wake-ups (a listener that woke a WaitSet must be drained).
    pub fn drain_events(&self) {
        let _ = self.listener.try_wait(|_| {});
    }
}
