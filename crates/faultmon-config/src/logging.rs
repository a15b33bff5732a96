//! Logging through `tracing`: human-readable on a terminal, one line per event without colours
//! or timestamps under systemd (journald stamps each line). iceoryx2's own logs arrive through
//! the same subscriber (its `tracing` feature), at warning level unless `IOX2_LOG_LEVEL` says
//! otherwise. The filter is `FAULTMON_LOG`: a level (`debug`) or per-target levels
//! (`info,iceoryx2_bb_loggers=debug`), default `info`; an unparsable one is said on stderr and
//! `info` is used. (A `Targets` filter, not `EnvFilter`: it needs no regex engine in the daemon.)

use tracing_subscriber::filter::{LevelFilter, Targets};
use tracing_subscriber::prelude::*;

/// Installs the subscriber once; later calls do nothing.
pub fn init() {
    let default = || Targets::new().with_default(LevelFilter::INFO);
    let filter = match std::env::var("FAULTMON_LOG") {
        Ok(v) => v.parse::<Targets>().unwrap_or_else(|e| {
            eprintln!("faultmon: FAULTMON_LOG={v:?} is not a log filter ({e}); using info");
            default()
        }),
        Err(_) => default(),
    };
    let under_systemd =
        std::env::var_os("JOURNAL_STREAM").is_some() || std::env::var_os("INVOCATION_ID").is_some();
    let layer = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_target(false);
    // `set_global_default`, not `try_init`: where a crate in the build turns on
    // tracing-subscriber's `tracing-log` feature (zenoh does, for `faultmon-fleet`), `try_init`
    // would also route every `log` record into this subscriber — the ROS 2 adapter's DDS stack
    // logs through `log`, and under DDS Security its flood filled the adapter's stderr. The
    // binaries log through `tracing`; what a library says through `log` stays out, as it did
    // before a workspace build unified that feature in.
    let _ = if under_systemd {
        tracing::subscriber::set_global_default(
            tracing_subscriber::registry().with(
                layer
                    .without_time()
                    .with_ansi(false)
                    .compact()
                    .with_filter(filter),
            ),
        )
    } else {
        tracing::subscriber::set_global_default(
            tracing_subscriber::registry().with(layer.with_filter(filter)),
        )
    };
    if std::env::var_os("IOX2_LOG_LEVEL").is_none() {
        iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Warn);
    }
}
