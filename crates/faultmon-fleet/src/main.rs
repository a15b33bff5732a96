//! `faultmon-fleet`: the command line (see the library's docs).
#![forbid(unsafe_code)]

use clap::{Parser, Subcommand};
use faultmon_config::exit::Exit;
use faultmon_fleet::session::Link;
use faultmon_fleet::FleetError;
use std::path::PathBuf;
use std::process::ExitCode;

/// faultmon-fleet: the robot's safety state, its stops and their black boxes to the fleet over
/// zenoh (run), the fleet as a live table (view), and an embedded zenoh router (router).
#[derive(Debug, Parser)]
#[command(name = "faultmon-fleet", version)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The sidecar on a robot: publishes faultmon/<robot>/{state,alive,stops} ([fleet]).
    Run {
        /// The daemon's config file (robot.name, [fleet], the services, the recorder).
        #[arg(long, short, default_value = "/etc/faultmon/faultmon.toml")]
        config: PathBuf,
    },
    /// The fleet as a live table, stopped robots first.
    View {
        /// Join as the config's [fleet] says.
        #[arg(long, short, conflicts_with = "connect")]
        config: Option<PathBuf>,
        /// Or as a client of these routers (tcp/HOST:PORT).
        #[arg(long, num_args = 1..)]
        connect: Vec<String>,
        /// One JSON line per change of a row, instead of the table.
        #[arg(long)]
        json: bool,
        /// A robot silent this long is UNKNOWN (ms).
        #[arg(long, default_value_t = 3000)]
        silent_ms: u64,
    },
    /// The fleet's table as a web page, live (server-sent events), black boxes a click away.
    Serve {
        /// The address to serve on (e.g. 127.0.0.1:8080).
        #[arg(long)]
        listen: std::net::SocketAddr,
        /// Join as the config's [fleet] says.
        #[arg(long, short, conflicts_with = "connect")]
        config: Option<PathBuf>,
        /// Or as a client of these routers (tcp/HOST:PORT).
        #[arg(long, num_args = 1..)]
        connect: Vec<String>,
        /// A robot silent this long is UNKNOWN (ms).
        #[arg(long, default_value_t = 3000)]
        silent_ms: u64,
    },
    /// zenoh's router, embedded: where the robots and the views meet.
    Router {
        /// Endpoints to listen on (default tcp/[::]:7447).
        #[arg(long, num_args = 1..)]
        listen: Vec<String>,
        /// A zenoh JSON5 config: access control, TLS, credentials.
        #[arg(long)]
        zenoh_config: Option<PathBuf>,
    },
}

/// The default log filter: faultmon's info, zenoh's warnings.
const QUIET_ZENOH: &str = "info,zenoh=warn,zenoh_transport=warn,zenoh_link_tcp=warn,zenoh_link_commons=warn,zenoh_config=warn,zenoh_runtime=warn,zenoh_util=warn,zenoh_plugin_trait=warn";

/// How a view joins: as the config's `[fleet]` says, or as a client of `connect`.
fn link_of(config: Option<PathBuf>, connect: Vec<String>) -> Result<Link, FleetError> {
    Ok(match config {
        Some(p) => Link::of(&faultmon_config::Config::from_file(&p)?.fleet),
        None => Link::client(connect),
    })
}

fn main() -> ExitCode {
    let args = match faultmon_config::cli::parse_or_exit::<Args>() {
        Ok(a) => a,
        Err(code) => return code,
    };
    if std::env::var_os("FAULTMON_LOG").is_none() {
        // zenoh says at info what a robot owner does not need (its id, each link).
        std::env::set_var("FAULTMON_LOG", QUIET_ZENOH);
    }
    faultmon_config::logging::init();
    let run = || -> Result<Exit, FleetError> {
        let signals = faultmon_config::signals::Signals::install().map_err(FleetError::Signals)?;
        match args.command {
            Command::Run { config } => {
                let text = faultmon_client::files::read_bounded(
                    &config,
                    faultmon_client::files::cap::CONFIG,
                )
                .map_err(|source| faultmon_config::ConfigError::Read {
                    path: config.clone(),
                    source,
                })?;
                let cfg = faultmon_config::Config::from_toml(
                    &String::from_utf8_lossy(&text),
                    &config.display().to_string(),
                )?;
                faultmon_fleet::sidecar::run(&cfg, &text, &signals)?;
            }
            Command::View {
                config,
                connect,
                json,
                silent_ms,
            } => {
                if let Some(session) = link_of(config, connect)?.open_retrying(&signals)? {
                    faultmon_fleet::view::run(&session, json, silent_ms, &signals)?;
                }
            }
            Command::Serve {
                listen,
                config,
                connect,
                silent_ms,
            } => {
                if let Some(session) = link_of(config, connect)?.open_retrying(&signals)? {
                    faultmon_fleet::serve::run(session, listen, silent_ms, &signals)?;
                }
            }
            Command::Router {
                listen,
                zenoh_config,
            } => faultmon_fleet::router::run(listen, zenoh_config, &signals)?,
        }
        Ok(Exit::Success)
    };
    faultmon_config::cli::report("faultmon-fleet", run())
}
