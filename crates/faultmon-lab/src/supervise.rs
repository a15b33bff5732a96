//! Child processes: the daemon and the simulated robot of the lab's commands (demo, soak) on a
//! private domain, the benchmark's peers and the test suite's subprocesses — one kill-on-drop
//! handle ([`Child`]: SIGTERM, then SIGKILL) and one bounded run ([`run_ok`]) for all of them,
//! so that no caller can wait forever on a hung child.
use crate::error::{load, LabError};
use faultmon_config::Config;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A child process that is killed when dropped.
pub struct Child(pub std::process::Child);

impl Drop for Child {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let pid = rustix::process::Pid::from_raw(self.0.id() as i32);
            if let Some(pid) = pid {
                let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
            }
            for _ in 0..100 {
                if let Ok(Some(_)) = self.0.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

impl Child {
    /// Sends `sig` to the child (nothing when it has exited).
    pub fn signal(&self, sig: rustix::process::Signal) {
        if let Some(pid) = rustix::process::Pid::from_raw(self.0.id() as i32) {
            let _ = rustix::process::kill_process(pid, sig);
        }
    }

    /// Waits for the child to exit, at most `timeout` (then it is killed and this is an error).
    pub fn wait_within(
        &mut self,
        program: &str,
        timeout: Duration,
    ) -> Result<std::process::ExitStatus, RunError> {
        let start = std::time::Instant::now();
        loop {
            if let Ok(Some(status)) = self.0.try_wait() {
                return Ok(status);
            }
            if start.elapsed() > timeout {
                let _ = self.0.kill();
                let _ = self.0.wait();
                return Err(RunError::TimedOut {
                    program: program.to_string(),
                    after: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

/// A command run to completion that did not complete in time (it was killed).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// It could not be started.
    #[error("cannot start {program}")]
    Start {
        /// The program.
        program: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// It ran longer than allowed and was killed.
    #[error("{program} did not finish within {after:?}; killed")]
    TimedOut {
        /// The program.
        program: String,
        /// The time allowed.
        after: Duration,
    },
}

/// Runs `cmd` to completion with its output captured, at most `timeout` (then it is killed):
/// `Command::output` with a hang guard.
pub fn run_ok(
    cmd: &mut std::process::Command,
    timeout: Duration,
) -> Result<std::process::Output, RunError> {
    use std::io::Read;
    let program = cmd.get_program().to_string_lossy().to_string();
    let mut child = cmd
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .map_err(|source| RunError::Start {
            program: program.clone(),
            source,
        })?;
    // Readers drain both pipes while the child runs, so that a full pipe cannot stall it.
    let pipe = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = pipe(
        child
            .stdout
            .take()
            .map(|o| Box::new(o) as Box<dyn Read + Send>),
    );
    let err = pipe(
        child
            .stderr
            .take()
            .map(|e| Box::new(e) as Box<dyn Read + Send>),
    );
    let start = std::time::Instant::now();
    let status = loop {
        if let Ok(Some(status)) = child.try_wait() {
            break status;
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Err(RunError::TimedOut {
                program,
                after: timeout,
            });
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Ok(std::process::Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    })
}

/// A private shared-memory domain for a tool's own daemon: a copy of the config with a prefix of
/// its own, in a temporary directory.
pub fn private_domain(config: &Path, tag: &str) -> Result<(PathBuf, PathBuf, Config), LabError> {
    let cfg = load(config)?;
    let mut raw = cfg.raw.clone();
    raw.daemon.iceoryx2_prefix = Some(format!("faultmon_{tag}_{}_", std::process::id()));
    let dir = std::env::temp_dir().join(format!("faultmon-{tag}-{}", std::process::id()));
    let scratch = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LabError::Scratch { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(scratch(&dir))?;
    let path = dir.join("faultmon.toml");
    // The config was just parsed from TOML: it serializes back.
    let text = toml::to_string(&raw).map_err(|e| LabError::Scratch {
        path: path.clone(),
        source: std::io::Error::other(e),
    })?;
    std::fs::write(&path, text).map_err(scratch(&path))?;
    let cfg = load(&path)?;
    Ok((dir, path, cfg))
}

/// Starts this binary with `args`, stopped when the handle is dropped.
pub fn spawn_self(args: &[&str]) -> Result<Child, LabError> {
    let exe = std::env::current_exe().map_err(|source| LabError::Spawn {
        program: PathBuf::from("faultmon"),
        source,
    })?;
    std::process::Command::new(&exe)
        .args(args)
        .env("FAULTMON_DIE_WITH_PARENT", "1")
        .stderr(std::process::Stdio::null())
        .spawn()
        .map(Child)
        .map_err(|source| LabError::Spawn {
            program: exe.clone(),
            source,
        })
}

/// Resident memory of a process (KiB), 0 when unknown.
pub fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.split_whitespace().next())
                .and_then(|v| v.parse().ok())
        })
        .unwrap_or(0)
}
