//! The iceoryx2 domain of a validated config, with the checks only the config layer can make
//! (the iceoryx2 config file is TOML before iceoryx2's own parser sees it), and the exit code of a
//! port failure. The ports themselves are `faultmon_client::ports`.

use crate::exit::Exit;
use crate::DaemonConfig;
use faultmon_client::ports::IpcError;

/// The iceoryx2 config of the daemon's domain, every name checked (see [`faultmon_client::Domain::iceoryx2`]);
/// `check-config` and `run` both call this, so they refuse the same configs (exit 64).
pub fn domain_config(d: &DaemonConfig) -> Result<iceoryx2::config::Config, IpcError> {
    if let Some(path) = &d.domain.iceoryx2_config {
        iceoryx2_config_is_toml(path)?;
    }
    d.domain.iceoryx2()
}

/// iceoryx2's own parser panics on some malformed files: check the syntax first, with the line.
fn iceoryx2_config_is_toml(path: &std::path::Path) -> Result<(), IpcError> {
    let err = |what: String| IpcError::Domain {
        key: "daemon.iceoryx2_config",
        what,
        source: None,
    };
    let bytes = faultmon_client::files::read_bounded(path, faultmon_client::files::cap::CONFIG)
        .map_err(|e| err(e.to_string()))?;
    let Ok(text) = String::from_utf8(bytes) else {
        return Err(err(format!("{}: not a text file", path.display())));
    };
    text.parse::<toml::Table>().map(|_| ()).map_err(|e| {
        let where_what = crate::toml_error_line(&text, &path.display().to_string(), &e);
        err(format!("not valid TOML: {where_what}"))
    })
}

/// The exit code of a port failure: a bad domain setting is a usage error (64), anything else
/// the service being unavailable (69).
pub fn exit_of(e: &IpcError) -> Exit {
    match e {
        IpcError::Domain { .. } => Exit::Usage,
        _ => Exit::Unavailable,
    }
}
