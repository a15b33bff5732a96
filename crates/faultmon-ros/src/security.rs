//! DDS Security (SROS2) for the adapter's participant: the enclave checked before DDS reads it,
//! so that a missing file or a governance that would let anyone in is a clear error at start
//! instead of a participant that silently talks to nobody (or to everybody).
//!
//! With an enclave, RustDDS's OMG DDS Security 1.1 plugins (the `sros2` feature, OpenSSL in this
//! binary only) authenticate every remote participant against the identity CA and check its
//! signed permissions for each endpoint it announces: a writer the permissions do not grant (a
//! reset request from an enclave without the grant, a lock or a stop command from anyone but
//! the adapter, the wheels from anyone but the robot's driver) is never matched, so the adapter
//! never hears it — the one defence against a lone fake robot, which no consistency check sees.

use std::path::{Path, PathBuf};

/// The files of an SROS2 enclave, as `ros2 security create_enclave` names them (and RustDDS's
/// `with_ros_default_names` reads them).
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// Why an enclave cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum EnclaveError {
    /// A file is missing or unreadable.
    #[error("ros.adapter.security_enclave: {path}: {source} (an SROS2 enclave holds {})", ENCLAVE_FILES.join(", "))]
    File {
        /// The file.
        path: PathBuf,
        /// The file system's error.
        #[source]
        source: std::io::Error,
    },
    /// The governance lets in what the adapter must keep out.
    #[error("ros.adapter.security_enclave: {path}: {what}")]
    Governance {
        /// The governance document.
        path: PathBuf,
        /// What it allows.
        what: String,
    },
    /// This build has no DDS Security.
    #[error("ros.adapter.security_enclave is set, but this faultmon-ros was built without DDS Security (cargo feature `sros2`)")]
    NotBuilt,
}

/// What the governance says, where it can be read (a clear-signed S/MIME document carries its
/// XML as text; an opaque one cannot be checked here and is left to DDS).
#[derive(Debug, PartialEq, Eq)]
pub enum Governance {
    /// Unauthenticated participants are refused and writes are access-controlled.
    Closed,
    /// The document could not be read as text.
    Unreadable,
}

/// What `[ros.adapter]` asks for, checked before anything is opened (shared memory, DDS): `None`
/// without an enclave.
pub fn preflight(
    a: &faultmon_config::raw::RawRosAdapter,
) -> Result<Option<Governance>, EnclaveError> {
    if a.security_enclave.is_empty() {
        return Ok(None);
    }
    if !cfg!(feature = "sros2") {
        return Err(EnclaveError::NotBuilt);
    }
    check_enclave(Path::new(&a.security_enclave)).map(Some)
}

/// Checks the enclave directory: every file there and readable, and a readable governance that
/// refuses unauthenticated participants and controls writes.
pub fn check_enclave(dir: &Path) -> Result<Governance, EnclaveError> {
    for f in ENCLAVE_FILES {
        let path = dir.join(f);
        std::fs::File::open(&path).map_err(|source| EnclaveError::File { path, source })?;
    }
    let path = dir.join("governance.p7s");
    let text =
        faultmon_client::files::read_bounded(&path, 1 << 20).map_err(|e| EnclaveError::File {
            path: path.clone(),
            source: std::io::Error::from(e),
        })?;
    judge_governance(&String::from_utf8_lossy(&text)).map_err(|what| EnclaveError::Governance {
        path,
        what: what.to_string(),
    })
}

/// The rules of a governance document's text that matter here.
pub fn judge_governance(text: &str) -> Result<Governance, &'static str> {
    let squeezed: String = text.split_whitespace().collect();
    if !squeezed.contains("<domain_access_rules>") {
        return Ok(Governance::Unreadable);
    }
    if squeezed.contains("<allow_unauthenticated_participants>true") {
        return Err("the governance allows unauthenticated participants (allow_unauthenticated_participants = true): anyone on the network could still write the inputs and the lock");
    }
    if !squeezed.contains("<enable_write_access_control>true") {
        return Err("the governance controls no writes (no enable_write_access_control = true): any authenticated participant could write the lock, the stop topic, the inputs and the reset's requests");
    }
    Ok(Governance::Closed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_governance_that_lets_anyone_in_is_refused() {
        let closed = "<dds><domain_access_rules><domain_rule>\n<allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n<enable_write_access_control> true </enable_write_access_control>";
        assert_eq!(judge_governance(closed), Ok(Governance::Closed));
        let open = closed.replace("participants>false", "participants>true");
        assert!(judge_governance(&open)
            .unwrap_err()
            .contains("unauthenticated"));
        let no_write = closed.replace("control> true", "control>false");
        assert!(judge_governance(&no_write)
            .unwrap_err()
            .contains("no writes"));
        assert_eq!(
            judge_governance("MIIGxQYJKoZIhvcNAQcCoIIGtjCCBrICAQExDzANBglghkgBZQMEAgEFADCC"),
            Ok(Governance::Unreadable)
        );
    }

    #[test]
    fn a_missing_file_is_named() {
        let dir = std::env::temp_dir().join(format!("faultmon-enclave-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in &ENCLAVE_FILES[..5] {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        let e = check_enclave(&dir).unwrap_err().to_string();
        assert!(e.contains("permissions.p7s"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
