//! Shared helpers: the binary under test, generated robot streams.
#![allow(dead_code)]

use faultmon_config::Config;
use iceoryx2::prelude::*;
use std::path::PathBuf;

/// The encoder sample as the README's contract gives it: no faultmon types.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("faultmon.EncoderSample.v1")]
#[repr(C)]
pub struct RawEncoder {
    pub stamp_ns: u64,
    pub seq: u64,
    pub wheel_count: u32,
    pub reserved: u32,
    pub position_rad: [f64; 8],
}

/// The pose sample as the contract gives it.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("faultmon.PoseSample.v1")]
#[repr(C)]
pub struct RawPose {
    pub stamp_ns: u64,
    pub seq: u64,
    pub x_m: f64,
    pub y_m: f64,
    pub theta_rad: f64,
    pub flags: u32,
    pub reserved: u32,
}

/// The safety state as the contract gives it (what a forger would publish).
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("faultmon.SafetyState.v1")]
#[repr(C)]
pub struct RawSafety {
    pub stamp_ns: u64,
    pub seq: u64,
    pub input_stamp_ns: u64,
    pub state: u32,
    pub cause: u32,
    pub min_probability: f64,
}

/// The reset request as the contract gives it.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("faultmon.ResetRequest.v1")]
#[repr(C)]
pub struct RawReset {
    pub stamp_ns: u64,
    pub seq: u64,
}

/// CLOCK_MONOTONIC now (ns), as every robot process stamps.
pub fn now_ns() -> u64 {
    faultmon_client::clock::monotonic_ns()
}

/// The `faultmon` binary cargo built for this test run: the daemon and the operator's commands.
pub fn bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_faultmon"))
}

/// A binary of another workspace package, beside the daemon's (cargo builds every package's
/// binaries before it runs any test: each of them has an integration test of its own).
fn sibling(name: &str) -> PathBuf {
    let p = bin().with_file_name(name);
    assert!(
        p.exists(),
        "{} is missing: `cargo test --release` at the workspace root builds it",
        p.display()
    );
    p
}

/// The lab's binary: `sim`, `demo`, `replay`, `tune`, `calibrate`, `experiment`, `soak` (and the
/// daemon's commands too).
pub fn lab_bin() -> PathBuf {
    sibling("faultmon-lab")
}

/// The dashboard's binary.
pub fn top_bin() -> PathBuf {
    sibling("faultmon-top")
}

/// The ROS 2 adapter's binary.
pub fn ros_bin() -> PathBuf {
    sibling("faultmon-ros")
}

/// The fleet sidecar's, view's and router's binary.
pub fn fleet_bin() -> PathBuf {
    sibling("faultmon-fleet")
}

/// The lab's subcommands: run by [`lab_bin`].
pub use faultmon::cli::LAB_COMMANDS;

/// The binary that runs subcommand `cmd`.
pub fn bin_for(cmd: &str) -> PathBuf {
    if LAB_COMMANDS.contains(&cmd) {
        lab_bin()
    } else {
        bin()
    }
}

/// The repository root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The shipped config.
pub fn shipped_config() -> Config {
    Config::from_file(&root().join("config/faultmon.toml")).expect("shipped config is valid")
}

/// The generated drives of the tests and the benchmarks: one
/// generator, in the core's test support.
pub use faultmon_core::testing::{drive, Drive};

/// A private iceoryx2 domain (root path and prefix) and a config file for one test.
pub struct Domain {
    /// Root path of the domain.
    pub root: PathBuf,
    /// Prefix of the domain.
    pub prefix: String,
    /// Config file written for the test.
    pub config_path: PathBuf,
    dir: PathBuf,
}

static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

impl Domain {
    /// A fresh domain; `extra` is TOML appended to a config with the CoBot geometry and the
    /// shipped defaults (a `[daemon]` table is provided: `extra` adds keys to it when it starts
    /// with keys, or new tables).
    pub fn new(tag: &str, daemon_extra: &str, extra: &str) -> Domain {
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let id = format!("{}_{n}", std::process::id());
        let dir = std::env::temp_dir().join(format!("faultmon-it-{tag}-{id}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let root = dir.join("iox2");
        let prefix = format!("fmit{id}_");
        let d = Domain {
            root: root.clone(),
            prefix: prefix.clone(),
            config_path: dir.join("faultmon.toml"),
            dir,
        };
        d.write_config(daemon_extra, extra);
        d
    }

    /// A second config in the same domain (same root path and prefix, same directory): for a
    /// second daemon beside the first.
    pub fn sibling(&self, file: &str, daemon_extra: &str, extra: &str) -> Domain {
        let d = Domain {
            root: self.root.clone(),
            prefix: self.prefix.clone(),
            config_path: self.dir.join(file),
            dir: self.dir.clone(),
        };
        d.write_config(daemon_extra, extra);
        d
    }

    /// Rewrites the config file (same domain).
    pub fn write_config(&self, daemon_extra: &str, extra: &str) {
        let text = format!(
            "[robot]\ngeometry = \"omni4\"\nwheel_radius_m = 0.1\nhalf_length_m = 0.2\nhalf_width_m = 0.2\n\
             [daemon]\niceoryx2_root_path = \"{}/\"\niceoryx2_prefix = \"{}\"\n{daemon_extra}\n{extra}\n",
            self.root.display(),
            self.prefix
        );
        std::fs::write(&self.config_path, text).unwrap();
    }

    /// A plain iceoryx2 node on this domain (no faultmon code: what a third-party process has).
    pub fn raw_node(&self) -> Node<ipc::Service> {
        let mut cfg = iceoryx2::config::Config::default();
        cfg.global
            .set_root_path(&Path::new(format!("{}/", self.root.display()).as_bytes()).unwrap());
        cfg.global.prefix = FileName::new(self.prefix.as_bytes()).unwrap();
        NodeBuilder::new()
            .config(&cfg)
            .create::<ipc::Service>()
            .unwrap()
    }

    /// The directory of this domain's files (config, state file, sockets).
    pub fn dir(&self) -> &std::path::Path {
        &self.dir
    }

    /// The config, parsed.
    pub fn config(&self) -> Config {
        Config::from_file(&self.config_path).unwrap()
    }

    /// Files (not directories) left in the root path and in /dev/shm for this domain, except
    /// iceoryx2's persistent per-domain node counter (`*.global_mgmt`), which it keeps by design.
    pub fn leftovers(&self) -> Vec<String> {
        let mut out = Vec::new();
        fn walk(p: &std::path::Path, out: &mut Vec<String>) {
            if let Ok(rd) = std::fs::read_dir(p) {
                for e in rd.flatten() {
                    let path = e.path();
                    if path.is_dir() {
                        walk(&path, out);
                    } else {
                        out.push(path.display().to_string());
                    }
                }
            }
        }
        walk(&self.root, &mut out);
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                let name = e.file_name().to_string_lossy().to_string();
                if name.starts_with(&self.prefix) && !name.ends_with(".global_mgmt") {
                    out.push(format!("/dev/shm/{name}"));
                }
            }
        }
        out
    }
}

impl Drop for Domain {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(&self.prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}

/// A child process of the test: stopped when dropped (the library's one kill-on-drop handle,
/// SIGTERM then SIGKILL), and by the kernel if the test process dies first
/// (`FAULTMON_DIE_WITH_PARENT`).
pub struct Proc {
    /// The child.
    pub child: faultmon_lab::supervise::Child,
    /// What it is, for messages.
    pub name: String,
}

impl Proc {
    /// Starts `faultmon ARGS` (or `faultmon-lab ARGS` for a lab command), its stderr piped for
    /// [`Proc::wait`].
    pub fn faultmon(name: &str, args: &[&str]) -> Proc {
        Proc::spawn(
            name,
            std::process::Command::new(bin_for(args.first().copied().unwrap_or("")))
                .args(args)
                .env("FAULTMON_LOG", "info")
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::piped()),
        )
    }

    /// Starts `cmd` as the test's child (it dies with the test process).
    pub fn spawn(name: &str, cmd: &mut std::process::Command) -> Proc {
        let child = cmd
            .env("FAULTMON_DIE_WITH_PARENT", "1")
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        Proc {
            child: faultmon_lab::supervise::Child(child),
            name: name.to_string(),
        }
    }

    /// Sends a signal.
    pub fn signal(&self, sig: rustix::process::Signal) {
        self.child.signal(sig);
    }

    /// Waits for the exit, at most `timeout` (a hung child is killed and the test fails);
    /// returns the exit code and stderr.
    pub fn wait(self, timeout: std::time::Duration) -> (Option<i32>, String) {
        let (code, err, _) = self.wait_output(timeout);
        (code, err)
    }

    /// Like [`Proc::wait`], with what it printed on stdout too (for a child that prints little:
    /// the pipe is read after it exits).
    pub fn wait_output(mut self, timeout: std::time::Duration) -> (Option<i32>, String, String) {
        let status = self
            .child
            .wait_within(&self.name, timeout)
            .unwrap_or_else(|e| panic!("{e}"));
        use std::io::Read;
        let mut err = String::new();
        if let Some(mut e) = self.child.0.stderr.take() {
            let _ = e.read_to_string(&mut err);
        }
        let mut out = String::new();
        if let Some(mut o) = self.child.0.stdout.take() {
            let _ = o.read_to_string(&mut out);
        }
        (status.code(), err, out)
    }
}

/// A generated page of `docs/results` equals its rerun `rerun`, its header comment aside;
/// `flag` is the experiment's that regenerates it.
pub fn assert_results_page(page: &str, flag: &str, rerun: &str) {
    let committed = std::fs::read_to_string(root().join("docs/results").join(page)).unwrap();
    let body = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("<!--"))
            .collect::<Vec<_>>()
            .join("\n")
            .trim()
            .to_string()
    };
    assert_eq!(
        body(&committed),
        body(rerun),
        "docs/results/{page} is stale: run `cargo run --release -p faultmon-lab -- experiment {flag} --markdown docs/results`"
    );
}

/// Aborts the whole test binary if a test hangs: CI must never wait forever.
pub struct HangGuard(std::sync::Arc<std::sync::atomic::AtomicBool>);

impl HangGuard {
    /// Starts the guard for `secs` seconds.
    pub fn new(what: &'static str, secs: u64) -> HangGuard {
        let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let d = std::sync::Arc::clone(&done);
        std::thread::spawn(move || {
            let start = std::time::Instant::now();
            while start.elapsed() < std::time::Duration::from_secs(secs) {
                if d.load(std::sync::atomic::Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
            eprintln!("hang guard: {what} still running after {secs} s; aborting the test binary");
            std::process::exit(101);
        });
        HangGuard(done)
    }
}

impl Drop for HangGuard {
    fn drop(&mut self) {
        self.0.store(true, std::sync::atomic::Ordering::Relaxed);
    }
}

/// Polls `f` every 5 ms until it returns `Some`, at most `timeout`.
pub fn wait_for<T>(timeout: std::time::Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        if let Some(v) = f() {
            return Some(v);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    None
}

/// Runs `cmd` to completion within [`CHILD_TIMEOUT`]; fails the test, with the command and its
/// stderr, unless it exited successfully. Its output.
pub fn succeeds(cmd: &mut std::process::Command) -> std::process::Output {
    let out = cmd
        .output_within(CHILD_TIMEOUT)
        .unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// How long any subprocess a test runs to completion may take before it is killed.
pub const CHILD_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(120);

/// `Command::output` with a hang guard (`faultmon_lab::supervise::run_ok`): a hung child is
/// killed and the test fails, instead of CI waiting forever.
pub trait OutputWithin {
    /// Runs to completion within `timeout`.
    fn output_within(
        &mut self,
        timeout: std::time::Duration,
    ) -> std::io::Result<std::process::Output>;
}

impl OutputWithin for std::process::Command {
    fn output_within(
        &mut self,
        timeout: std::time::Duration,
    ) -> std::io::Result<std::process::Output> {
        faultmon_lab::supervise::run_ok(self, timeout).map_err(std::io::Error::other)
    }
}

/// A test cannot run here (a tool or a module missing). Outside CI it says so and skips; in CI
/// (`CI=true`, which `.ci/run` has, or `FAULTMON_REQUIRE_ALL=1`) a skipped test is a failure:
/// CI installs everything the tests need, so an absence there is a defect.
pub fn skip(why: &str) {
    let ci = std::env::var("CI").as_deref() == Ok("true")
        || std::env::var("FAULTMON_REQUIRE_ALL").as_deref() == Ok("1");
    assert!(!ci, "a test would skip in CI, which is a failure: {why}");
    eprintln!("SKIPPED: {why}");
}

/// The real RB-Kairos recordings: `data/rb-kairos` in this repository, or `$FAULTMON_DATA`;
/// `None` (the test skips, see [`skip`]) when they are absent.
pub fn kairos_data() -> Option<PathBuf> {
    let dir = std::env::var_os("FAULTMON_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("data/rb-kairos"));
    if dir.join("normal_plan_wheels.csv").exists() {
        Some(dir)
    } else {
        skip(&format!(
            "real recordings not found at {} (set FAULTMON_DATA)",
            dir.display()
        ));
        None
    }
}

/// The RB-Kairos sessions of `dir`, read for `cfg` as the monitor sees them.
pub fn kairos_sessions(
    cfg: &faultmon_config::Config,
    dir: PathBuf,
) -> Vec<faultmon_lab::recording::Recording> {
    faultmon_lab::replay::load_recordings(
        cfg,
        &faultmon_lab::replay::Source::Dir(dir),
        &[],
        0.0,
        faultmon_lab::bag::Purpose::Monitor,
    )
    .expect("the RB-Kairos sessions read")
}

/// Whether `python3` can import `modules` (comma-separated). When it cannot, the test skips,
/// saying so and how to install `pip` (see [`skip`]: in CI a failure).
pub fn python_has(modules: &str, pip: &str) -> bool {
    let ok = std::process::Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var("FAULTMON_REQUIRE_PYTHON").as_deref() != Ok("1"),
            "FAULTMON_REQUIRE_PYTHON=1 but python3 cannot import {modules} (pip install {pip})"
        );
        skip(&format!(
            "python3 cannot import {modules} (pip install {pip} to run it)"
        ));
    }
    ok
}

/// Whether `tool --version` runs here (a tool a test needs; see [`skip`] when it does not).
pub fn have(tool: &str) -> bool {
    std::process::Command::new(tool)
        .arg("--version")
        .output_within(CHILD_TIMEOUT)
        .is_ok_and(|o| o.status.success())
}
