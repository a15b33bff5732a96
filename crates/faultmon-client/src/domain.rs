//! Where faultmon lives: the iceoryx2 domain (config file, root path, prefix) and the service
//! and node names. A motor controller describes it with this small struct, not with a robot
//! config; the daemon builds it from its `[daemon]` section.

use crate::ports::IpcError;
use iceoryx2::prelude::*;
use std::path::PathBuf;

/// The domain and names (the keys of the daemon config's `[daemon]` section, which the error
/// messages name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Domain {
    /// An iceoryx2 config file (`None`: iceoryx2's own lookup).
    pub iceoryx2_config: Option<PathBuf>,
    /// Overrides the config's `global.root-path`.
    pub root_path: Option<String>,
    /// Overrides the config's `global.prefix`.
    pub prefix: Option<String>,
    /// The daemon's node name; the client's nodes append `-client`, `-status`, `-reset`.
    pub node_name: String,
    /// The daemon's own services are named under this: `<prefix>/safety`, `/reset`, `/status`,
    /// `/telemetry`, `/recorder`, `/heading` (and `/heading/bias`, `/status/ros`). One key instead
    /// of one per service, so that a robot with two daemons renames all of them at once and two
    /// of them can never meet under one name.
    pub service_prefix: String,
    /// Encoder samples (the robot's publisher names it).
    pub encoder_service: String,
    /// Pose samples (the robot's publisher names it).
    pub pose_service: String,
    /// IMU samples (the optional third source; `[imu].service` of the daemon's config).
    pub imu_service: String,
}

impl Default for Domain {
    /// faultmon's defaults: iceoryx2's own config lookup, the default services.
    fn default() -> Domain {
        Domain {
            iceoryx2_config: None,
            root_path: None,
            prefix: None,
            node_name: "faultmon".into(),
            service_prefix: DEFAULT_SERVICE_PREFIX.into(),
            encoder_service: "robot/encoders".into(),
            pose_service: "robot/pose".into(),
            imu_service: "robot/imu".into(),
        }
    }
}

/// The default of `daemon.service_prefix`.
pub const DEFAULT_SERVICE_PREFIX: &str = "faultmon";

/// The daemon's own services: each one's name under `daemon.service_prefix`, and what it
/// carries (for error messages and docs). The payload types are in `faultmon-contract`.
pub const OWN_SERVICES: [(&str, &str); 8] = [
    ("safety", "the safety state"),
    ("reset", "reset requests"),
    ("status", "diagnostics"),
    ("telemetry", "thresholds and latency"),
    ("recorder", "the flight recorder's counters"),
    ("heading", "the heading test's diagnostics"),
    ("heading/bias", "the gyro bias"),
    ("status/ros", "the ROS 2 adapter's status"),
];

/// Why `prefix` cannot be `daemon.service_prefix` (`None`: it can): the daemon appends
/// `/safety`, `/status`, …, so a leading or trailing `/` or an empty prefix would make names
/// other tools do not expect. Each full name is checked by iceoryx2 too.
pub fn service_prefix_problem(prefix: &str) -> Option<String> {
    (prefix.is_empty() || prefix.starts_with('/') || prefix.ends_with('/')).then(|| {
        format!("{prefix:?}: must be a service name without a leading or trailing \"/\" (the daemon appends \"/safety\", \"/status\", …)")
    })
}

/// Longest root path plus prefix accepted (characters, the root path with its trailing `/`).
/// iceoryx2 puts each event listener's Unix socket under the root path, named with the prefix
/// and a 37-character hash, and a Unix socket path holds at most 107 bytes: beyond that the
/// listener cannot be created (measured here: 71 works, 73 fails); far beyond, iceoryx2 panics
/// on its fixed-capacity path strings (171 characters of root path). This bound keeps every
/// path inside both limits.
pub const MAX_DOMAIN_PATH_LEN: usize = 70;

/// The node names faultmon's own tools derive from `daemon.node_name` (the client, the status
/// reader, the reset tool): each must be a valid iceoryx2 node name too.
pub const NODE_NAME_SUFFIXES: [&str; 4] = ["", "-client", "-status", "-reset"];

fn domain_err(key: &'static str, what: impl Into<String>) -> IpcError {
    IpcError::Domain {
        key,
        what: what.into(),
        source: None,
    }
}

/// A domain error with the underlying error (iceoryx2's or the file system's) as its source.
fn domain_cause(
    key: &'static str,
    what: impl Into<String>,
    source: impl Into<crate::ports::Cause>,
) -> IpcError {
    IpcError::Domain {
        key,
        what: what.into(),
        source: Some(source.into()),
    }
}

/// Reads an iceoryx2 config file as iceoryx2 would (`Config::from_file` is a TOML parse of the
/// whole file), but through [`read_bounded`](crate::files::read_bounded): iceoryx2's own reader
/// blocks on a FIFO and reads `/dev/zero` until memory runs out.
fn iceoryx2_config_file(path: &std::path::Path) -> Result<iceoryx2::config::Config, IpcError> {
    const KEY: &str = "daemon.iceoryx2_config";
    let text = crate::files::read_text_bounded(path, crate::files::cap::CONFIG)
        .map_err(|e| domain_err(KEY, e.to_string()))?;
    toml::from_str::<iceoryx2::config::Config>(&text).map_err(|e| {
        domain_err(
            KEY,
            format!(
                "{}: not a valid iceoryx2 config: {}",
                path.display(),
                e.message().trim().replace('\n', " ")
            ),
        )
    })
}

/// Where a domain's files must not go: kernel file systems, where iceoryx2 cannot create them.
const FORBIDDEN_ROOTS: [&str; 3] = ["/proc", "/sys", "/dev"];

/// The root path must be a place for iceoryx2's files: not under a kernel file system, and not
/// something other than a directory (iceoryx2 creates it when it is missing).
fn check_root_path(root: &str, key: &'static str) -> Result<(), IpcError> {
    let trimmed = root.trim_end_matches('/');
    let p = std::path::Path::new(if trimmed.is_empty() { "/" } else { trimmed });
    if let Some(bad) = FORBIDDEN_ROOTS
        .iter()
        .find(|f| p.starts_with(std::path::Path::new(f)))
    {
        return Err(domain_err(
            key,
            format!("{root:?} is under {bad}, a kernel file system: iceoryx2 cannot create its files there (use a directory under /run or /tmp)"),
        ));
    }
    match std::fs::metadata(p) {
        Ok(m) if !m.is_dir() => Err(domain_err(
            key,
            format!(
                "{root:?} is {}, not a directory",
                crate::files::kind_of(m.file_type())
            ),
        )),
        _ => Ok(()),
    }
}

impl Domain {
    /// The daemon's service `leaf` (one of [`OWN_SERVICES`]) under `service_prefix`.
    pub fn own_service(&self, leaf: &str) -> String {
        format!("{}/{leaf}", self.service_prefix)
    }

    /// The safety state.
    pub fn safety_service(&self) -> String {
        self.own_service("safety")
    }

    /// Reset requests.
    pub fn reset_service(&self) -> String {
        self.own_service("reset")
    }

    /// Diagnostics.
    pub fn status_service(&self) -> String {
        self.own_service("status")
    }

    /// Thresholds and the daemon's latency, next to each status.
    pub fn telemetry_service(&self) -> String {
        self.own_service("telemetry")
    }

    /// The flight recorder's counters, next to each status.
    pub fn recorder_service(&self) -> String {
        self.own_service("recorder")
    }

    /// The heading test's diagnostics, next to each status.
    pub fn heading_service(&self) -> String {
        self.own_service("heading")
    }

    /// The gyro bias, next to the heading test's diagnostics.
    pub fn gyro_bias_service(&self) -> String {
        self.own_service("heading/bias")
    }

    /// The ROS 2 adapter's status (`faultmon-ros` publishes it, the daemon's recorder and
    /// `faultmon-top` read it).
    pub fn ros_status_service(&self) -> String {
        self.own_service("status/ros")
    }

    /// Every service name of the domain with the config key that names it: the daemon's own
    /// (all from `daemon.service_prefix`), then the inputs, the IMU's last (its name is there
    /// whether or not an IMU is configured).
    pub fn services(&self) -> Vec<(&'static str, String)> {
        let mut all: Vec<(&'static str, String)> = OWN_SERVICES
            .iter()
            .map(|(leaf, _)| ("daemon.service_prefix", self.own_service(leaf)))
            .collect();
        all.push(("daemon.encoder_service", self.encoder_service.clone()));
        all.push(("daemon.pose_service", self.pose_service.clone()));
        all.push(("imu.service", self.imu_service.clone()));
        all
    }

    /// The iceoryx2 config of this domain: the file of `iceoryx2_config` or iceoryx2's own
    /// lookup, then the root-path and prefix overrides. Every name faultmon and its tools will
    /// hand to iceoryx2 (services, nodes) is checked here too, so that a bad name is refused up
    /// front, naming its config key, instead of failing (or panicking) later inside iceoryx2.
    pub fn iceoryx2(&self) -> Result<iceoryx2::config::Config, IpcError> {
        let d = self;
        let mut c = match &d.iceoryx2_config {
            Some(path) => iceoryx2_config_file(path)?,
            None => iceoryx2::config::Config::global_config().clone(),
        };
        if let Some(root) = &d.root_path {
            if root.len() > MAX_DOMAIN_PATH_LEN {
                return Err(domain_err(
                "daemon.iceoryx2_root_path",
                format!("{} characters; at most {MAX_DOMAIN_PATH_LEN} together with the prefix (iceoryx2 puts Unix sockets under it)", root.len()),
            ));
            }
            let p = Path::new(root.as_bytes())
                .map_err(|e| domain_cause("daemon.iceoryx2_root_path", root.clone(), e))?;
            c.global.set_root_path(&p);
        }
        if let Some(prefix) = &d.prefix {
            c.global.prefix = FileName::new(prefix.as_bytes())
                .map_err(|e| domain_cause("daemon.iceoryx2_prefix", prefix.clone(), e))?;
        }
        let root = c.global.root_path().to_string();
        check_root_path(
            &root,
            if d.root_path.is_some() || d.iceoryx2_config.is_none() {
                "daemon.iceoryx2_root_path"
            } else {
                "daemon.iceoryx2_config"
            },
        )?;
        let len = root.len() + usize::from(!root.ends_with('/')) + c.global.prefix.len();
        if len > MAX_DOMAIN_PATH_LEN {
            let key = if d.root_path.is_some() || d.iceoryx2_config.is_none() {
                "daemon.iceoryx2_root_path"
            } else {
                "daemon.iceoryx2_config"
            };
            return Err(domain_err(
            key,
            format!(
                "the root path {root:?} and the prefix {:?} are {len} characters together; at most {MAX_DOMAIN_PATH_LEN} (iceoryx2 puts Unix sockets, of at most 107 bytes, under them)",
                c.global.prefix.to_string()
            ),
        ));
        }
        if let Some(problem) = service_prefix_problem(&d.service_prefix) {
            return Err(domain_err("daemon.service_prefix", problem));
        }
        for (key, name) in d.services() {
            ServiceName::new(&name).map_err(|e| {
                domain_cause(
                    key,
                    format!("{name:?} is not a valid iceoryx2 service name"),
                    e,
                )
            })?;
        }
        for suffix in NODE_NAME_SUFFIXES {
            let n = format!("{}{suffix}", d.node_name);
            NodeName::new(&n).map_err(|e| {
            domain_cause(
                "daemon.node_name",
                format!("{n:?} is not a valid iceoryx2 node name (faultmon's tools append \"-client\", \"-status\", \"-reset\")"),
                e,
            )
        })?;
        }
        Ok(c)
    }
}
