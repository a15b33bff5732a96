//! `faultmon-top`: a live terminal dashboard on the safety, status, telemetry, recorder and heading services
//! (ratatui on its crossterm backend), about 10 frames a second. It reads; the only thing it
//! ever writes is an explicit, confirmed reset request.
//!
//! [`model`] holds what is known (pure, times passed in), [`view`] draws it; this module is the
//! terminal loop: keys `q` quit, `r` reset (asks, then waits for the daemon's confirmation like
//! `faultmon reset`, off the drawing loop), `p` pause. It exits on SIGHUP and when the terminal
//! is gone (a read error, end of file), so that a dropped connection leaves nothing running.

#![forbid(unsafe_code)]

pub mod model;
pub mod view;

use faultmon_client::clock::monotonic_ns;
use faultmon_client::ports::IpcError;
use faultmon_client::{
    request_reset, GyroBiasClient, HeadingClient, RecorderClient, ResetOutcome, RosStatusClient,
    SafetyClient, StatusClient, TelemetryClient,
};
use faultmon_config::signals::Signals;
use faultmon_config::Config;
use model::{Dashboard, Prompt};
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use std::sync::mpsc;
use std::time::Duration;

/// Why the dashboard stopped other than by `q`.
#[derive(Debug, thiserror::Error)]
pub enum TopError {
    /// The services could not be opened or read.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The terminal could not be set up, drawn or read.
    #[error("terminal: {0}")]
    Terminal(#[source] std::io::Error),
    /// The config file is invalid.
    #[error("invalid config: {0}")]
    Config(#[from] faultmon_config::ConfigError),
}

impl From<&TopError> for faultmon_config::exit::Exit {
    fn from(e: &TopError) -> faultmon_config::exit::Exit {
        match e {
            TopError::Ipc(e) => faultmon_config::ipc::exit_of(e),
            TopError::Terminal(_) => faultmon_config::exit::Exit::Software,
            TopError::Config(_) => faultmon_config::exit::Exit::Usage,
        }
    }
}

/// Every service the dashboard reads.
struct Clients {
    safety: SafetyClient,
    status: StatusClient,
    tel: TelemetryClient,
    rec: RecorderClient,
    heading: HeadingClient,
    bias: GyroBiasClient,
    ros: RosStatusClient,
}

impl Clients {
    fn open(cfg: &Config, timeout: Duration) -> Result<Clients, IpcError> {
        Ok(Clients {
            safety: SafetyClient::open(cfg, timeout)?,
            status: StatusClient::open(cfg)?,
            tel: TelemetryClient::open(cfg)?,
            rec: RecorderClient::open(cfg)?,
            heading: HeadingClient::open(cfg)?,
            bias: GyroBiasClient::open(cfg)?,
            ros: RosStatusClient::open(cfg)?,
        })
    }

    /// One frame's worth of reading: the newest of everything.
    fn read(&mut self, d: &mut Dashboard) -> Result<(), IpcError> {
        // Reads every pending state (the newest received is kept).
        self.safety.poll()?;
        let now = monotonic_ns();
        d.on_safety(self.safety.latest(), self.safety.is_live(now), now);
        if let Some(s) = self.status.latest()? {
            d.on_status(s, now);
        }
        if let Some(t) = self.tel.latest()? {
            d.on_telemetry(t);
        }
        if let Some(r) = self.rec.latest()? {
            d.on_recorder(r);
        }
        if let Some(h) = self.heading.latest()? {
            d.on_heading(h);
        }
        if let Some(b) = self.bias.latest()? {
            d.on_gyro_bias(b);
        }
        if let Some(r) = self.ros.latest()? {
            d.on_ros(r, now);
        }
        Ok(())
    }
}

/// Runs the dashboard until `q` (or a stop signal).
pub fn top(cfg: &Config, timeout: Duration, signals: &Signals) -> Result<(), TopError> {
    let mut clients = Clients::open(cfg, timeout)?;
    let mut d = Dashboard::new(
        cfg.kinematics.names().to_vec(),
        timeout.as_nanos() as u64,
        monotonic_ns(),
    );
    let mut terminal = ratatui::try_init().map_err(TopError::Terminal)?;
    let result = (|| -> Result<(), TopError> {
        let (reset_tx, reset_rx) = mpsc::channel::<String>();
        let mut frozen = d.clone();
        let mut spin = SpinGuard::default();
        loop {
            // A terminal at EOF (or one that errs without saying so) makes the event poll
            // return at once, forever: a loop that runs far faster than it draws and reads
            // keys has lost its terminal.
            if spin.tick(monotonic_ns()) {
                return Err(TopError::Terminal(std::io::Error::other(
                    "the terminal reports input that is not there (EOF or a hang-up): it is gone",
                )));
            }
            clients.read(&mut d)?;
            if let Ok(m) = reset_rx.try_recv() {
                d.prompt = Prompt::Message(m);
            }
            if !d.paused {
                frozen = d.clone();
            }
            frozen.paused = d.paused;
            frozen.prompt = d.prompt.clone();
            let now = if d.paused {
                frozen_now(&frozen)
            } else {
                monotonic_ns()
            };
            terminal
                .draw(|f| view::draw(f, &frozen, now))
                .map_err(TopError::Terminal)?;
            // SIGHUP is the terminal going away (an ssh connection dropped, a tmux session
            // killed): a dashboard without a terminal has nothing left to do.
            if signals.stop_requested() || signals.take_reload() {
                return Ok(());
            }
            terminal_alive()?;
            if !event::poll(Duration::from_millis(100)).map_err(TopError::Terminal)? {
                continue;
            }
            let Event::Key(k) = event::read().map_err(TopError::Terminal)? else {
                continue;
            };
            if k.kind != KeyEventKind::Press {
                continue;
            }
            match (&d.prompt, k.code) {
                (_, KeyCode::Char('q')) => return Ok(()),
                (Prompt::ConfirmReset, KeyCode::Char('y')) => {
                    d.prompt = Prompt::ResetSent;
                    let cfg = cfg.clone();
                    let tx = reset_tx.clone();
                    std::thread::spawn(move || {
                        let m = match request_reset(&cfg, Duration::from_secs(2)) {
                            Ok(ResetOutcome::Confirmed(s)) => format!(
                                "reset confirmed by the daemon; state now {}",
                                faultmon_client::describe(&s)
                            ),
                            Ok(ResetOutcome::Unconfirmed) => {
                                "no daemon confirmed the reset within 2 s".to_string()
                            }
                            Err(e) => format!("reset not sent: {e}"),
                        };
                        let _ = tx.send(m);
                    });
                }
                (Prompt::ConfirmReset, _) => d.prompt = Prompt::Message("reset cancelled".into()),
                (_, KeyCode::Char('r')) => d.prompt = Prompt::ConfirmReset,
                (_, KeyCode::Char('p')) => d.paused = !d.paused,
                _ => {}
            }
        }
    })();
    ratatui::restore();
    result
}

/// The terminal must still be there: after a hangup every operation on it fails (EIO), and
/// the event poll may return at once, so a dashboard that did not check would spin on a dead
/// terminal.
fn terminal_alive() -> Result<(), TopError> {
    rustix::termios::tcgetattr(std::io::stdout())
        .map(|_| ())
        .map_err(|e| TopError::Terminal(std::io::Error::from(e)))
}

/// Loop iterations per second beyond which the terminal is taken to be gone (the loop wakes
/// at 10 Hz, plus once per key: even a held key repeats at ~30 Hz).
const SPIN_PER_S: u32 = 500;

/// Counts loop iterations per second of the monotonic clock.
#[derive(Debug, Default)]
struct SpinGuard {
    second: u64,
    count: u32,
}

impl SpinGuard {
    /// One iteration at `now`; true once this second has seen more than [`SPIN_PER_S`].
    fn tick(&mut self, now: u64) -> bool {
        let second = now / 1_000_000_000;
        if second != self.second {
            self.second = second;
            self.count = 0;
        }
        self.count += 1;
        self.count > SPIN_PER_S
    }
}

/// The time a paused dashboard shows: when its newest status arrived (or its start).
fn frozen_now(d: &Dashboard) -> u64 {
    d.status.as_ref().map_or(d.started_ns, |(_, at)| *at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_that_spins_has_lost_its_terminal_and_one_that_waits_has_not() {
        let mut g = SpinGuard::default();
        // 10 Hz plus a held key for a minute: never.
        for k in 0..60 * 40u64 {
            assert!(!g.tick(k * 25_000_000));
        }
        // An event poll that returns at once: within the second.
        let mut g = SpinGuard::default();
        let fired = (0..10_000u64).position(|k| g.tick(5_000_000_000 + k * 10_000));
        assert_eq!(fired, Some(SPIN_PER_S as usize));
    }
}
