//! Logging through `tracing`: human-readable on a terminal, one line per event without colours
//! or timestamps under systemd (journald stamps each line). iceoryx2's own logs arrive through
//! the same subscriber (its `tracing` feature), at warning level unless `IOX2_LOG_LEVEL` says
//! otherwise. The filter is `FAULTMON_LOG` (e.g. `debug`), default `info`.

use tracing_subscriber::EnvFilter;

/// Installs the subscriber once; later calls do nothing.
pub fn init() {
    let filter = EnvFilter::try_from_env("FAULTMON_LOG").unwrap_or_else(|_| EnvFilter::new("info"));
    let under_systemd =
        std::env::var_os("JOURNAL_STREAM").is_some() || std::env::var_os("INVOCATION_ID").is_some();
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false);
    let _ = if under_systemd {
        builder.without_time().with_ansi(false).compact().try_init()
    } else {
        builder.try_init()
    };
    if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
        iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Warn);
    }
}
