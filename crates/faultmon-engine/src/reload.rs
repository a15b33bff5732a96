//! SIGHUP: a reloaded config applies when every key that differs is live; which keys are is
//! `faultmon_config::keys::KEYS`' to say, once.

use super::{safety_limits, Engine};
use faultmon_config::Config;

/// Why a reloaded config was not applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReloadError {
    /// A key that takes effect only at start changed.
    #[error("{key} changed; it needs a restart (the old config stays in force)")]
    NeedsRestart {
        /// The first such key, as the config file names it.
        key: &'static str,
    },
}

impl Engine {
    /// Applies a reloaded config when only keys that take effect live differ; otherwise names
    /// the first key that needs a restart and keeps the old config.
    pub fn reload(&mut self, new: Config) -> Result<(), ReloadError> {
        if let Some(key) = faultmon_config::keys::restart_key(&self.cfg.raw, &new.raw) {
            self.wire.reloads_refused += 1;
            return Err(ReloadError::NeedsRestart { key });
        }
        self.monitor.apply(&new);
        self.safety.set_limits(safety_limits(&new));
        self.cfg = new;
        self.wire.reloads += 1;
        Ok(())
    }
}
