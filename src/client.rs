//! The motor controller's side, from the `faultmon-client` crate (which a Rust motor controller
//! depends on directly); here a daemon config also opens it.

pub use faultmon_client::*;

impl From<&crate::config::Config> for Domain {
    fn from(cfg: &crate::config::Config) -> Domain {
        cfg.daemon.domain.clone()
    }
}
