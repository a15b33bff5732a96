//! `faultmon install-unit`: puts the binary, the systemd unit, the sysusers and tmpfiles files
//! and the configs where systemd expects them, under a root (`/` on a robot, a staging directory
//! for packaging and tests); `--uninstall` removes them again. Every file is embedded in the
//! binary, so the install needs nothing but the binary itself.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// The unit, as shipped in `systemd/faultmon.service`.
pub const UNIT: &str = include_str!("../systemd/faultmon.service");
/// The ROS 2 adapter's unit, as shipped in `systemd/faultmon-ros.service`.
pub const ROS_UNIT: &str = include_str!("../systemd/faultmon-ros.service");
/// The fleet sidecar's unit, as shipped in `systemd/faultmon-fleet.service`.
pub const FLEET_UNIT: &str = include_str!("../systemd/faultmon-fleet.service");
/// The sysusers.d file.
pub const SYSUSERS: &str = include_str!("../systemd/faultmon.sysusers");
/// The tmpfiles.d file.
pub const TMPFILES: &str = include_str!("../systemd/faultmon.tmpfiles");
/// The shipped faultmon config.
pub const CONFIG: &str = include_str!("../config/faultmon.toml");
/// The iceoryx2 config every robot process shares.
pub const ICEORYX2_CONFIG: &str = include_str!("../config/iceoryx2-robot.toml");

/// Where each file goes, relative to the root.
pub const BINARY_PATH: &str = "usr/local/bin/faultmon";
/// See [`BINARY_PATH`].
pub const UNIT_PATH: &str = "etc/systemd/system/faultmon.service";
/// See [`BINARY_PATH`].
pub const ROS_BINARY_PATH: &str = "usr/local/bin/faultmon-ros";
/// See [`BINARY_PATH`].
pub const ROS_UNIT_PATH: &str = "etc/systemd/system/faultmon-ros.service";
/// See [`BINARY_PATH`].
pub const FLEET_BINARY_PATH: &str = "usr/local/bin/faultmon-fleet";
/// See [`BINARY_PATH`].
pub const FLEET_UNIT_PATH: &str = "etc/systemd/system/faultmon-fleet.service";
/// See [`BINARY_PATH`].
pub const SYSUSERS_PATH: &str = "etc/sysusers.d/faultmon.conf";
/// See [`BINARY_PATH`].
pub const TMPFILES_PATH: &str = "etc/tmpfiles.d/faultmon.conf";
/// See [`BINARY_PATH`].
pub const CONFIG_PATH: &str = "etc/faultmon/faultmon.toml";
/// See [`BINARY_PATH`].
pub const ICEORYX2_CONFIG_PATH: &str = "etc/iceoryx2/iceoryx2.toml";

/// A failed install step.
#[derive(Debug, Error)]
#[error("{path}: {source}")]
pub struct InstallError {
    /// The file.
    pub path: PathBuf,
    /// What went wrong.
    pub source: std::io::Error,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> InstallError + '_ {
    move |source| InstallError {
        path: path.to_path_buf(),
        source,
    }
}

fn write(path: &Path, content: &[u8], mode: u32) -> Result<(), InstallError> {
    use std::os::unix::fs::PermissionsExt;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
    }
    // Write beside, then rename: a running service never sees half a file.
    let tmp = path.with_extension("faultmon-new");
    std::fs::write(&tmp, content).map_err(io(&tmp))?;
    std::fs::set_permissions(&tmp, std::fs::Permissions::from_mode(mode)).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// The config as installed: the shipped one, reading the shared iceoryx2 config explicitly (a
/// malformed file is then an error, not iceoryx2's silent fallback to defaults), with the
/// flight recorder and the restart interlock on. Each is set by its key (the prose around it
/// is the shipped file's).
pub fn installed_config() -> Result<String, faultmon_config::annotated::SetError> {
    use faultmon_config::annotated::set;
    let text = set(
        CONFIG,
        "daemon.iceoryx2_config",
        "\"/etc/iceoryx2/iceoryx2.toml\"",
    )?;
    // On a robot every start is FAULT until a reset: deleting the state file (which the
    // daemon's user can) then cannot release a latched FAULT across a kill.
    let text = set(&text, "daemon.restart_interlock", "true")?;
    // On a robot the flight recorder is on, writing to the unit's StateDirectory.
    set(&text, "recorder.enabled", "true")
}

/// A companion of the daemon that `install-unit` can install beside it: a binary built beside
/// this one, and its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Companion {
    /// Its binary's name (beside this one).
    pub binary: &'static str,
    /// Where the binary goes.
    pub binary_path: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Where the unit goes.
    pub unit_path: &'static str,
    /// The flag that asks for it.
    pub flag: &'static str,
}

/// The ROS 2 adapter (`--ros`).
pub const ROS: Companion = Companion {
    binary: "faultmon-ros",
    binary_path: ROS_BINARY_PATH,
    unit: ROS_UNIT,
    unit_path: ROS_UNIT_PATH,
    flag: "--ros",
};

/// The fleet sidecar (`--fleet`).
pub const FLEET: Companion = Companion {
    binary: "faultmon-fleet",
    binary_path: FLEET_BINARY_PATH,
    unit: FLEET_UNIT,
    unit_path: FLEET_UNIT_PATH,
    flag: "--fleet",
};

/// Installs under `root`, copying the binary from `exe` (and each companion's binary from
/// beside it, with its unit); configs already present are kept. Returns one line per action.
pub fn install(
    root: &Path,
    exe: &Path,
    companions: &[Companion],
) -> Result<Vec<String>, InstallError> {
    let mut done = Vec::new();
    for c in companions {
        let from = exe.with_file_name(c.binary);
        let bin = std::fs::read(&from).map_err(|e| InstallError {
            path: from.clone(),
            source: std::io::Error::new(
                e.kind(),
                format!(
                    "{e}: {} installs {} from beside this binary; build it first (cargo build --release -p {})",
                    c.flag, c.binary, c.binary
                ),
            ),
        })?;
        for (rel, content, mode) in [
            (c.binary_path, bin.as_slice(), 0o755),
            (c.unit_path, c.unit.as_bytes(), 0o644),
        ] {
            let p = root.join(rel);
            write(&p, content, mode)?;
            done.push(format!("installed {}", p.display()));
        }
    }
    let bin = std::fs::read(exe).map_err(io(exe))?;
    for (rel, content, mode) in [
        (BINARY_PATH, bin.as_slice(), 0o755),
        (UNIT_PATH, UNIT.as_bytes(), 0o644),
        (SYSUSERS_PATH, SYSUSERS.as_bytes(), 0o644),
        (TMPFILES_PATH, TMPFILES.as_bytes(), 0o644),
    ] {
        let p = root.join(rel);
        write(&p, content, mode)?;
        done.push(format!("installed {}", p.display()));
    }
    let config = installed_config().map_err(|e| InstallError {
        path: PathBuf::from(CONFIG_PATH),
        source: std::io::Error::other(format!("the shipped config: {e}")),
    })?;
    for (rel, content, mode) in [
        (CONFIG_PATH, config.as_str(), 0o644),
        (ICEORYX2_CONFIG_PATH, ICEORYX2_CONFIG, 0o644),
    ] {
        let p = root.join(rel);
        if p.exists() {
            done.push(format!("kept existing {}", p.display()));
        } else {
            write(&p, content.as_bytes(), mode)?;
            done.push(format!("installed {}", p.display()));
        }
    }
    Ok(done)
}

/// What `uninstall` does with the configs (an administrator's edits).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Configs {
    /// Leave them.
    Keep,
    /// Remove them too.
    Purge,
}

/// What `install-unit` does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    /// Install (configs already present are kept); `ros`: the ROS 2 adapter too; `fleet`: the
    /// fleet sidecar too.
    Install {
        /// The ROS 2 adapter and its unit too.
        ros: bool,
        /// The fleet sidecar and its unit too.
        fleet: bool,
    },
    /// Remove what was installed.
    Uninstall(Configs),
}

/// Removes what [`install`] put under `root`; the configs only with [`Configs::Purge`].
pub fn uninstall(root: &Path, configs: Configs) -> Result<Vec<String>, InstallError> {
    let purge = configs == Configs::Purge;
    let mut done = Vec::new();
    let mut paths = vec![
        BINARY_PATH,
        UNIT_PATH,
        ROS_BINARY_PATH,
        ROS_UNIT_PATH,
        FLEET_BINARY_PATH,
        FLEET_UNIT_PATH,
        SYSUSERS_PATH,
        TMPFILES_PATH,
    ];
    if purge {
        paths.extend([CONFIG_PATH, ICEORYX2_CONFIG_PATH]);
    }
    for rel in paths {
        let p = root.join(rel);
        match std::fs::remove_file(&p) {
            Ok(()) => done.push(format!("removed {}", p.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(&p)(e)),
        }
    }
    if purge {
        let _ = std::fs::remove_dir(root.join("etc/faultmon"));
    } else {
        done.push(format!(
            "kept {} and {} (--purge removes them)",
            root.join(CONFIG_PATH).display(),
            root.join(ICEORYX2_CONFIG_PATH).display()
        ));
    }
    Ok(done)
}

/// `faultmon install-unit`: installs this binary's files under `root` (or removes them) and
/// prints what was done and what the administrator does next.
pub fn install_unit(root: &Path, action: Action) -> Result<(), InstallError> {
    let lines = match action {
        Action::Uninstall(configs) => uninstall(root, configs)?,
        Action::Install { ros, fleet } => {
            let exe = std::env::current_exe().map_err(io(Path::new("/proc/self/exe")))?;
            let companions: Vec<Companion> = [(ros, ROS), (fleet, FLEET)]
                .into_iter()
                .filter_map(|(on, c)| on.then_some(c))
                .collect();
            install(root, &exe, &companions)?
        }
    };
    let remove = matches!(action, Action::Uninstall(_));
    for l in &lines {
        println!("{l}");
    }
    if root == Path::new("/") {
        if remove {
            println!(
                "next: systemctl disable --now faultmon faultmon-ros faultmon-fleet (before), systemctl daemon-reload (after)"
            );
        } else {
            println!("next: systemd-sysusers && systemd-tmpfiles --create && systemctl daemon-reload && systemctl enable --now faultmon");
            if let Action::Install { ros, fleet } = action {
                if ros {
                    println!("      and for ROS 2: systemctl enable --now faultmon-ros (docs/ros2.md: the [ros] mapping and the twist_mux lock)");
                }
                if fleet {
                    println!("      and for the fleet: set robot.name and [fleet] connect, then systemctl enable --now faultmon-fleet (docs/fleet.md)");
                }
            }
            println!("      edit /etc/faultmon/faultmon.toml for this robot first (geometry, thresholds): see README, \"Run it on a robot\"");
        }
    }
    Ok(())
}
