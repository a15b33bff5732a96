//! Replays a recording through the daemon's own engine ([`crate::through_engine`]), with optional injected faults, and
//! reports the verdicts: what `faultmon-lab replay`, `faultmon-lab tune` and the real-data tests use.

use crate::error::LabError;
use crate::fault_spec::FaultSpec;
use crate::recording::{RecordedPose, Recording};
use crate::replay_case::{Injection, ReplayResult};
use crate::through_engine::ThroughEngine;
use faultmon_config::Config;
use faultmon_core::align::{ImuSample, PoseSample};
use faultmon_core::kinematics::MAX_WHEELS;
use faultmon_core::monitor::Verdict;
use faultmon_core::params::DetectorKind;

/// The wheel angles of the last encoder sample at or before `t_ns` (zeros before the first).
fn angles_at(rec: &Recording, t_ns: u64) -> [f64; MAX_WHEELS] {
    rec.encoders
        .iter()
        .take_while(|s| s.stamp_ns <= t_ns)
        .last()
        .map_or([0.0; MAX_WHEELS], |s| s.angles_rad)
}

/// Applies an injection to a recording (a copy).
pub fn inject(rec: &Recording, inj: &Injection) -> Recording {
    let mut out = rec.clone();
    match *inj {
        Injection::Scale {
            wheel,
            eps,
            onset_ns,
        } => {
            // Scale the travel after the onset: angle(t) = a(onset) + (1 + ε)(a(t) − a(onset)).
            let base = angles_at(rec, onset_ns)[wheel];
            for s in out.encoders.iter_mut().filter(|s| s.stamp_ns > onset_ns) {
                let a = &mut s.angles_rad[wheel];
                *a = base + (1.0 + eps) * (*a - base);
            }
        }
        Injection::RigidScale {
            wheel,
            eps,
            onset_ns,
            shares,
        } => {
            let base = angles_at(rec, onset_ns);
            for s in out.encoders.iter_mut().filter(|s| s.stamp_ns > onset_ns) {
                let extra = eps * (s.angles_rad[wheel] - base[wheel]);
                s.angles_rad[wheel] += extra;
                for (a, share) in s.angles_rad.iter_mut().zip(shares) {
                    *a -= share * extra;
                }
            }
        }
        Injection::Jump { dx_m, onset_ns } => {
            for p in out.poses.iter_mut().filter(|p| p.stamp_ns > onset_ns) {
                p.pose[0] += dx_m;
            }
        }
        Injection::YawJump {
            dtheta_rad,
            onset_ns,
        } => {
            for p in out.poses.iter_mut().filter(|p| p.stamp_ns > onset_ns) {
                p.pose[2] += dtheta_rad;
            }
        }
        Injection::Drift { rate_m_s, onset_ns } => {
            for p in out.poses.iter_mut().filter(|p| p.stamp_ns > onset_ns) {
                p.pose[0] += rate_m_s * (p.stamp_ns - onset_ns) as f64 * 1e-9;
            }
        }
        Injection::GyroBias {
            rate_rad_s,
            onset_ns,
        } => {
            for s in out.imu.iter_mut().filter(|s| s.stamp_ns > onset_ns) {
                s.angular_velocity_rad_s[2] += rate_rad_s;
            }
        }
        Injection::GyroScale { eps, onset_ns } => {
            for s in out.imu.iter_mut().filter(|s| s.stamp_ns > onset_ns) {
                s.angular_velocity_rad_s[2] *= 1.0 + eps;
            }
        }
        Injection::FreezePose { onset_ns } => {
            let frozen = rec
                .poses
                .iter()
                .take_while(|p| p.stamp_ns <= onset_ns)
                .last()
                .map(|p| p.pose);
            if let Some(f) = frozen {
                for p in out.poses.iter_mut() {
                    if p.stamp_ns > onset_ns {
                        p.pose = f;
                    }
                }
            }
        }
    }
    out
}

/// What [`Injection::RigidScale`] takes out of each wheel's angle per angle of `wheel`'s extra
/// travel: the residual no rigid motion explains, `P[k][wheel]·r_wheel/r_k`.
pub fn consistency_shares(
    k: &faultmon_core::kinematics::Kinematics,
    wheel: usize,
) -> [f64; MAX_WHEELS] {
    let p = k.consistency_projector();
    let r = k.radii();
    std::array::from_fn(|i| match (r.get(i), r.get(wheel)) {
        (Some(ri), Some(rw)) => p[i][wheel] * rw / ri,
        _ => 0.0,
    })
}

/// When each sample of a recording reaches the monitor: the delivery model of a replay.
///
/// A stream keeps its order (iceoryx2 and DDS deliver a publisher's samples in order): a jittered
/// arrival earlier than its predecessor's is held to it. Batching hands `batch` samples of a
/// stream over at once, at the arrival of the batch's last one (a driver that publishes in bursts).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Delivery {
    /// Poses: `None` keeps the recording's own arrival times; `Some(l)` delivers each pose `l`
    /// after its stamp.
    pub pose_latency_ns: Option<u64>,
    /// Each pose's latency varies uniformly by ± this.
    pub pose_jitter_ns: u64,
    /// Encoders arrive this long after their stamps.
    pub encoder_latency_ns: u64,
    /// The IMU's samples arrive this long after their stamps.
    pub imu_latency_ns: u64,
    /// Samples handed over together, per stream (1: one by one).
    pub batch: usize,
    /// Seed of the jitter.
    pub seed: u64,
    /// The order the streams take among samples that arrive at the same time (the daemon
    /// drains whichever listener woke first).
    pub ties: [Stream; 3],
}

impl Delivery {
    /// The recording's own timing: poses at their recorded arrival, the rest at their stamps.
    pub const RECORDED: Delivery = Delivery {
        pose_latency_ns: None,
        pose_jitter_ns: 0,
        encoder_latency_ns: 0,
        imu_latency_ns: 0,
        batch: 1,
        seed: 0,
        ties: [Stream::Pose, Stream::Imu, Stream::Encoders],
    };

    /// Poses `latency_ms` after their stamps, ± `jitter_ms`.
    pub fn pose_latency(latency_ms: f64, jitter_ms: f64, seed: u64) -> Delivery {
        Delivery {
            pose_latency_ns: Some((latency_ms * 1e6) as u64),
            pose_jitter_ns: (jitter_ms * 1e6) as u64,
            seed,
            ..Delivery::RECORDED
        }
    }
}

/// The arrival of every sample of one stream: `base[k]` plus the latency, ± the jitter, never
/// before its predecessor, batched.
fn arrivals(
    base: impl Iterator<Item = u64>,
    latency: u64,
    jitter: u64,
    batch: usize,
    seed: u64,
) -> Vec<u64> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        // xorshift64*: deterministic, the same jitter for the same seed.
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        state.wrapping_mul(0x2545_F491_4F6C_DD1D)
    };
    let mut out: Vec<u64> = Vec::new();
    for t in base {
        let j = if jitter == 0 {
            0
        } else {
            next() % (2 * jitter + 1)
        };
        let a = (t + latency + j).saturating_sub(jitter);
        let a = out.last().map_or(a, |&p| a.max(p));
        out.push(a);
    }
    let batch = batch.max(1);
    for chunk in out.chunks_mut(batch) {
        let last = chunk[chunk.len() - 1];
        chunk.iter_mut().for_each(|a| *a = last);
    }
    out
}

/// The streams of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Stream {
    /// The localization.
    Pose,
    /// The gyro.
    Imu,
    /// The wheels.
    Encoders,
}

/// Every sample of `rec` as `(arrival, stream, index)`, in the order `delivery` makes them
/// arrive: what a replay feeds the monitor and what `faultmon-lab play` publishes, so that the
/// two agree.
pub fn schedule(rec: &Recording, delivery: &Delivery) -> Vec<(u64, Stream, usize)> {
    let d = delivery;
    let pose_at = match d.pose_latency_ns {
        None => arrivals(
            rec.poses.iter().map(|p| p.arrival_ns),
            0,
            d.pose_jitter_ns,
            d.batch,
            d.seed,
        ),
        Some(l) => arrivals(
            rec.poses.iter().map(|p| p.stamp_ns),
            l,
            d.pose_jitter_ns,
            d.batch,
            d.seed,
        ),
    };
    let enc_at = arrivals(
        rec.encoders.iter().map(|e| e.stamp_ns),
        d.encoder_latency_ns,
        0,
        d.batch,
        d.seed,
    );
    let imu_at = arrivals(
        rec.imu.iter().map(|s| s.stamp_ns),
        d.imu_latency_ns,
        0,
        d.batch,
        d.seed,
    );
    let rank = |s: Stream| d.ties.iter().position(|t| *t == s).unwrap_or(0);
    let mut order = Vec::with_capacity(pose_at.len() + enc_at.len() + imu_at.len());
    order.extend(
        pose_at
            .iter()
            .enumerate()
            .map(|(k, &a)| (a, Stream::Pose, k)),
    );
    order.extend(imu_at.iter().enumerate().map(|(k, &a)| (a, Stream::Imu, k)));
    order.extend(
        enc_at
            .iter()
            .enumerate()
            .map(|(k, &a)| (a, Stream::Encoders, k)),
    );
    order.sort_unstable_by_key(|&(a, s, k)| (a, rank(s), k));
    order
}

/// Feeds the recording to a fresh monitor in arrival order, as the daemon would have seen it
/// with the recording's own timing ([`Delivery::RECORDED`]).
pub fn replay(cfg: &Config, rec: &Recording) -> ReplayResult {
    replay_delivered(cfg, rec, &Delivery::RECORDED)
}

/// Feeds the recording to a fresh engine (the daemon's, [`ThroughEngine`]) in the order
/// `delivery` makes the samples arrive (at equal arrival times in the order of `delivery.ties`).
pub fn replay_delivered(cfg: &Config, rec: &Recording, delivery: &Delivery) -> ReplayResult {
    let mut m = ThroughEngine::new(cfg);
    let n = cfg.kinematics.wheel_count().min(MAX_WHEELS);
    let mut verdicts = Vec::new();
    let mut arrival_ns = Vec::new();
    for (arrival, kind, k) in schedule(rec, delivery) {
        let mut push = |v: &Verdict| {
            verdicts.push(*v);
            arrival_ns.push(arrival);
        };
        match kind {
            Stream::Pose => {
                let RecordedPose {
                    stamp_ns: stamp,
                    pose: x,
                    flags,
                    ..
                } = rec.poses[k];
                let p = PoseSample {
                    stamp_ns: stamp,
                    seq: k as u64 + 1,
                    x_m: x[0],
                    y_m: x[1],
                    theta_rad: x[2],
                    discontinuity: flags & 1 != 0,
                };
                m.pose(&p, arrival, &mut push);
            }
            Stream::Imu => {
                let r = &rec.imu[k];
                let s = ImuSample {
                    stamp_ns: r.stamp_ns,
                    seq: k as u64 + 1,
                    angular_velocity_rad_s: r.angular_velocity_rad_s,
                    linear_acceleration_m_s2: r.linear_acceleration_m_s2,
                };
                m.imu(&s, arrival, &mut push);
            }
            Stream::Encoders => {
                let e = &rec.encoders[k];
                m.encoder(
                    e.stamp_ns,
                    k as u64 + 1,
                    &e.angles_rad[..n],
                    arrival,
                    &mut push,
                );
            }
        }
    }
    let (first, last) = rec.span_ns();
    ReplayResult {
        verdicts,
        counters: *m.monitor().counters(),
        span_ns: (first, last),
        arrival_ns,
    }
}

/// Which statistics were past their warning level in `v` (the monitor's `warns`, told apart).
fn warning_sources(cfg: &Config, v: &faultmon_core::monitor::Verdict) -> String {
    use faultmon_core::params::DetectorKind;
    let d = &cfg.detectors;
    let f = d.warn_fraction;
    let n = cfg.kinematics.wheel_count();
    let mut out = Vec::new();
    for (k, c) in v.cusum.iter().enumerate() {
        let r = c.upper.max(c.lower) / d.cusum_threshold[k];
        if d.is_active(DetectorKind::Cusum) && r > f {
            out.push(format!("cusum {} at {r:.2} of h", ["x", "y", "θ"][k]));
        }
    }
    for (i, w) in v.wheels[..n].iter().enumerate() {
        let name = &cfg.wheels[i].name;
        if d.is_active(DetectorKind::Wheel)
            && w.evaluated
            && (w.ci_low > d.wheel_margin || w.ci_high < -d.wheel_margin)
        {
            out.push(format!(
                "wheel {name}: ε interval [{:+.3}, {:+.3}] outside ±{}",
                w.ci_low, w.ci_high, d.wheel_margin
            ));
        }
        if d.is_active(DetectorKind::WheelSeq) && w.seq > f * d.wheel_seq_threshold {
            out.push(format!(
                "wheel-seq {name} at {:.2} of its threshold",
                w.seq / d.wheel_seq_threshold
            ));
        }
    }
    if let Some(h) = &v.heading {
        let _ = h;
        if out.is_empty() {
            out.push("heading".into());
        }
    }
    if out.is_empty() {
        "a P test".into()
    } else {
        out.join("; ")
    }
}

/// Where the lab tools read recordings from.
#[derive(Clone, Debug)]
pub enum Source {
    /// A directory of RB-Kairos sessions, or of one faultmon-CSV recording.
    Dir(std::path::PathBuf),
    /// rosbag2 bags (directories or `.mcap` files), one session each, mapped by the
    /// `[ros]` section (with the command line's overrides).
    Bags(Vec<std::path::PathBuf>, Box<faultmon_config::raw::RawRos>),
}

impl Source {
    /// What a report names the source by.
    pub fn describe(&self) -> String {
        match self {
            Source::Dir(d) => d.display().to_string(),
            Source::Bags(b, _) => b
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
        }
    }
}

/// Loads the sessions of `source` for the robot of `cfg`: a faultmon-CSV recording when
/// `dir/encoders.csv` exists, else RB-Kairos sessions (`names`, or all of them), or each bag.
/// `purpose` says which topics a bag must have.
pub fn load_recordings(
    cfg: &Config,
    source: &Source,
    names: &[String],
    pose_lag_s: f64,
    purpose: crate::bag::Purpose,
) -> Result<Vec<Recording>, LabError> {
    use crate::recording::{kairos_sessions, read_faultmon, read_kairos};
    let dir = match source {
        Source::Dir(dir) => dir,
        Source::Bags(bags, ros) => {
            if !names.is_empty() {
                return Err(LabError::Argument {
                    flag: "--session",
                    value: names.join(","),
                    allowed: "names RB-Kairos sessions; with --bag each bag is one session",
                });
            }
            let wheels = cfg.kinematics.names();
            return Ok(bags
                .iter()
                .map(|b| crate::bag::read_bag(b, ros, wheels, pose_lag_s, purpose))
                .collect::<Result<_, _>>()?);
        }
    };
    if dir.join("encoders.csv").exists() {
        return Ok(vec![read_faultmon(dir)?]);
    }
    let all = kairos_sessions(dir);
    if all.is_empty() {
        return Err(LabError::NoRecording(dir.to_path_buf()));
    }
    let chosen: Vec<String> = if names.is_empty() {
        all
    } else {
        names.to_vec()
    };
    Ok(chosen
        .iter()
        .map(|n| read_kairos(dir, n, pose_lag_s))
        .collect::<Result<_, _>>()?)
}

/// What `faultmon-lab replay` does with each session.
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// A fault to inject into each session.
    pub inject: Option<FaultSpec>,
    /// Extra localization lag (s) when mapping RB-Kairos pose times.
    pub pose_lag_s: f64,
    /// A summary line every this many seconds.
    pub every_s: f64,
    /// Draw each run to this file (.svg or .png).
    pub plot: Option<std::path::PathBuf>,
}

/// `faultmon-lab replay`: every session of `source` (or those named) through the monitor, with the
/// injection applied to each, reported with a summary line every `every_s` (and drawn).
pub fn replay_sessions(
    cfg: &Config,
    source: &Source,
    sessions: &[String],
    opts: &ReplayOptions,
) -> Result<(), LabError> {
    if let Some(p) = &opts.plot {
        crate::plot::format_of(p)?;
    }
    let recs = load_recordings(
        cfg,
        source,
        sessions,
        opts.pose_lag_s,
        crate::bag::Purpose::Monitor,
    )?;
    for rec in &recs {
        let inj = opts
            .inject
            .as_ref()
            .map(|spec| spec.for_recording(rec, cfg.kinematics.names()))
            .transpose()?;
        let rec = inj
            .as_ref()
            .map_or_else(|| rec.clone(), |i| self::inject(rec, i));
        let result = replay(cfg, &rec);
        print!("{}", report(cfg, &rec, &result, inj.as_ref(), opts.every_s));
        if let Some(path) = &opts.plot {
            let path = if recs.len() > 1 {
                with_session(path, &rec.name)
            } else {
                path.clone()
            };
            let title = match &opts.inject {
                Some(spec) => format!("{}: {spec} injected", rec.name),
                None => rec.name.clone(),
            };
            crate::plot::replay_figure(
                &path,
                &title,
                cfg,
                &result,
                inj.as_ref().map(Injection::onset_ns),
            )?;
            println!("figure written to {}", path.display());
        }
    }
    Ok(())
}

/// `dir/name.ext` → `dir/name-session.ext`.
fn with_session(path: &std::path::Path, session: &str) -> std::path::PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let name = match path.extension() {
        Some(e) => format!("{stem}-{session}.{}", e.to_string_lossy()),
        None => format!("{stem}-{session}"),
    };
    path.with_file_name(name)
}

/// A human-readable report of one replay: counts, a summary line every `every_s`, the first fault.
pub fn report(
    cfg: &Config,
    rec: &Recording,
    r: &ReplayResult,
    inj: Option<&Injection>,
    every_s: f64,
) -> String {
    let mut s = String::new();
    let secs = |t: u64| t.saturating_sub(r.span_ns.0) as f64 * 1e-9;
    report_session(&mut s, cfg, rec, r, inj, &secs);
    report_timeline(&mut s, cfg, r, every_s, &secs);
    report_firsts(&mut s, cfg, r, inj, &secs);
    s
}

/// The report's head: the session's counts, the IMU's use, the injection.
fn report_session(
    s: &mut String,
    cfg: &Config,
    rec: &Recording,
    r: &ReplayResult,
    inj: Option<&Injection>,
    secs: &dyn Fn(u64) -> f64,
) {
    use std::fmt::Write as _;
    let t1 = r.span_ns.1;
    let c = &r.counters;
    let _ = writeln!(
        s,
        "session {}: {:.1} s, {} encoder samples, {} poses -> {} observations ({} repeated poses merged, {} intervals rejected, {} samples rejected)",
        rec.name,
        secs(t1),
        c.encoder_accepted,
        c.pose_accepted,
        c.observations,
        c.pose_repeats_merged,
        c.interval_too_long + c.interval_encoder_gap + c.interval_no_encoder_coverage + c.interval_nonfinite,
        c.encoder_stamp_rejected + c.encoder_nonfinite + c.encoder_wheel_count + c.encoder_implausible + c.pose_stamp_rejected + c.pose_nonfinite
    );
    if rec.poses_dropped > 0 {
        let _ = writeln!(
            s,
            "  {} localization stamps gave no pose (outside the other transforms of the chain)",
            rec.poses_dropped
        );
    }
    match (&cfg.imu, rec.imu.len()) {
        (Some(_), 0) => {
            let _ = writeln!(
                s,
                "  the config has [imu] but the recording has no IMU samples: every interval is evaluated without the gyro"
            );
        }
        (Some(_), n) => {
            let _ = writeln!(s, "  {n} IMU samples (the third source)");
        }
        (None, n) if n > 0 => {
            let _ = writeln!(
                s,
                "  {n} IMU samples not used: the config has no [imu] section"
            );
        }
        _ => {}
    }
    if let Some(i) = inj {
        let _ = writeln!(s, "  injected {:?} at {:.1} s", i, secs(i.onset_ns()));
    }
}

/// A line every `every_s`: each detector's worst dimension, the worst wheel, the verdict.
fn report_timeline(
    s: &mut String,
    cfg: &Config,
    r: &ReplayResult,
    every_s: f64,
    secs: &dyn Fn(u64) -> f64,
) {
    use std::fmt::Write as _;
    let names = cfg.kinematics.names();
    let mut next = every_s;
    for v in &r.verdicts {
        let t = secs(v.observation.t1_ns);
        if t >= next {
            next += every_s;
            let worst = v
                .wheels
                .iter()
                .take(names.len())
                .enumerate()
                .filter(|(_, w)| w.evaluated)
                .max_by(|a, b| a.1.z_excess.total_cmp(&b.1.z_excess));
            let _ = writeln!(
                s,
                "  {t:6.1} s  P paper {:.2e}  P window {:.2e}  CUSUM/h {:.2}  wheel {}  -> {}",
                v.paper.iter().map(|d| d.p).fold(1.0, f64::min),
                v.window.iter().map(|d| d.p).fold(1.0, f64::min),
                (0..3)
                    .map(|d| v.cusum[d].upper.max(v.cusum[d].lower)
                        / cfg.detectors.cusum_threshold[d])
                    .fold(0.0, f64::max),
                worst.map_or("-".to_string(), |(i, w)| format!(
                    "{} ε̂ {:+.3} z {:+.1}",
                    names[i], w.scale_error, w.z_excess
                )),
                if v.fault { "FAULT" } else { "ok" }
            );
        }
    }
}

/// When each detector first fired after the onset, the first warning, and the FAULT's source
/// against the injection's.
fn report_firsts(
    s: &mut String,
    cfg: &Config,
    r: &ReplayResult,
    inj: Option<&Injection>,
    secs: &dyn Fn(u64) -> f64,
) {
    use std::fmt::Write as _;
    let t0 = r.span_ns.0;
    let names = cfg.kinematics.names();
    for kind in DetectorKind::ALL {
        let from = inj.map_or(t0, |i| i.onset_ns());
        match r.first_fire(kind, from) {
            Some(v) => {
                let iso = v.isolation.map_or(String::new(), |i| {
                    format!(
                        ", wheel {} ε̂ {:+.3} [{:+.3}, {:+.3}]",
                        names.get(i.wheel).map_or("?", |n| n.as_str()),
                        i.scale_error,
                        i.ci_low,
                        i.ci_high
                    )
                });
                let _ = writeln!(
                    s,
                    "  {:<6} fired at {:.2} s{}{}",
                    kind.name(),
                    secs(v.observation.t1_ns),
                    if cfg.detectors.is_active(kind) {
                        ""
                    } else {
                        " (inactive)"
                    },
                    iso
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "  {:<6} never fired{}",
                    kind.name(),
                    if cfg.detectors.is_active(kind) {
                        ""
                    } else {
                        " (inactive)"
                    }
                );
            }
        }
    }
    let from = inj.map_or(t0, |i| i.onset_ns());
    if let Some(w) = r
        .verdicts
        .iter()
        .find(|v| v.observation.t1_ns >= from && v.warning)
    {
        let _ = writeln!(
            s,
            "  warning first at {:.2} s ({})",
            secs(w.observation.t1_ns),
            warning_sources(cfg, w)
        );
    }
    if let Some(v) = r.first_fault(from) {
        // The attribution the daemon would report: the first verdict's, settled by the first
        // definite one while the fault is latched.
        let a = attribution_after(&r.verdicts, from);
        let _ = writeln!(
            s,
            "  FAULT at {:.2} s: source {}{}",
            secs(v.observation.t1_ns),
            a.map_or("not attributed (no [imu])".to_string(), |a| a
                .describe()
                .to_string()),
            match (inj.and_then(Injection::source), a) {
                (Some(want), Some(got)) if want == got => " (right)".to_string(),
                (Some(_), Some(faultmon_core::detect::heading::Attribution::Ambiguous(_))) =>
                    " (ambiguous)".to_string(),
                (Some(want), Some(_)) => format!(" (wrong: the injection is the {want:?}'s)"),
                _ => String::new(),
            }
        );
    }
}

/// The attribution of the first fault at or after `from_ns` as the daemon reports it
/// [`ATTRIBUTION_SETTLE_NS`] after the alarm (the daemon goes on settling while the fault is
/// latched, but a report must not wait for evidence a stopped robot never gives).
pub fn attribution_after(
    verdicts: &[Verdict],
    from_ns: u64,
) -> Option<faultmon_core::detect::heading::Attribution> {
    let stamps = verdicts.iter().map(|v| v.observation.t1_ns);
    attribution_reported(verdicts, stamps, from_ns).map(|(_, a)| a)?
}

/// The same rule with the time each verdict was reported at (`at`, in verdict order: its stamp,
/// or a delivery's arrival): the first fault verdict stamped at or after `from_ns`, when it was
/// reported, and the attribution of the newest fault verdict reported within
/// [`ATTRIBUTION_SETTLE_NS`] of it.
pub fn attribution_reported(
    verdicts: &[Verdict],
    at: impl IntoIterator<Item = u64>,
    from_ns: u64,
) -> Option<(u64, Option<faultmon_core::detect::heading::Attribution>)> {
    let mut faults = verdicts
        .iter()
        .zip(at)
        .filter(|(v, _)| v.observation.t1_ns >= from_ns && v.fault);
    let (first, first_at) = faults.next()?;
    let until = first_at + ATTRIBUTION_SETTLE_NS;
    // The core settles the attribution itself (a source once named holds until a reset): the
    // newest fault verdict within the window has it.
    let newest = faults
        .take_while(|(_, t)| *t <= until)
        .last()
        .map_or(first, |(v, _)| v);
    Some((first_at, newest.attribution))
}

/// How long after the first fault verdict stamped at or after `from_ns` (its report time, `at`
/// as for [`attribution_reported`]) the attribution first names `want`, if it ever does: what the
/// attribution would cost in delay if a report waited for it, the robot driving on (a stopped
/// robot gives no more evidence).
pub fn source_named_after(
    verdicts: &[Verdict],
    at: impl IntoIterator<Item = u64>,
    from_ns: u64,
    want: faultmon_core::detect::heading::Attribution,
) -> Option<u64> {
    let mut faults = verdicts
        .iter()
        .zip(at)
        .filter(|(v, _)| v.observation.t1_ns >= from_ns && v.fault);
    let (first, first_at) = faults.next()?;
    if first.attribution == Some(want) {
        return Some(0);
    }
    faults
        .find(|(v, _)| v.attribution == Some(want))
        .map(|(_, t)| t - first_at)
}

/// How long after the alarm a report waits for the attribution to settle (ns): about the time a
/// robot takes to stop, while the evidence still grows.
pub const ATTRIBUTION_SETTLE_NS: u64 = 2_000_000_000;

/// Where recordings come from: the `bags`, mapped by the config's `[ros]` with the
/// overrides applied (and validated like the file), or the directory `data`. Overrides without a
/// bag are an error: they would silently map nothing.
pub fn source(
    cfg: &faultmon_config::Config,
    data: std::path::PathBuf,
    bags: &[std::path::PathBuf],
    o: &crate::bag::RosOverrides,
) -> Result<Source, crate::error::LabError> {
    let mapping_flags = o.joint_states_topic.is_some()
        || o.pose_topic.is_some()
        || o.odom_topic.is_some()
        || o.imu_topic.is_some()
        || o.map_frame.is_some()
        || o.base_frame.is_some()
        || !o.joints.is_empty();
    if bags.is_empty() {
        if mapping_flags {
            return Err(crate::error::LabError::Argument {
                flag: "--pose-topic/--joint/…",
                value: "given".into(),
                allowed: "map the topics of a bag: give the bag with --bag",
            });
        }
        return Ok(Source::Dir(data));
    }
    let mut raw = cfg.ros.clone();
    let ros = &mut raw;
    for (slot, v) in [
        (&mut ros.joint_states_topic, &o.joint_states_topic),
        (&mut ros.pose_topic, &o.pose_topic),
        (&mut ros.odom_topic, &o.odom_topic),
        (&mut ros.imu_topic, &o.imu_topic),
        (&mut ros.map_frame, &o.map_frame),
        (&mut ros.base_frame, &o.base_frame),
    ] {
        if let Some(v) = v {
            slot.clone_from(v);
        }
    }
    for j in &o.joints {
        let Some((wheel, joint)) = j.split_once('=') else {
            return Err(crate::error::LabError::Argument {
                flag: "--joint",
                value: j.clone(),
                allowed: "WHEEL=JOINT, e.g. front_left=front_left_wheel_joint",
            });
        };
        ros.joints.insert(wheel.to_string(), joint.to_string());
    }
    let checked = faultmon_config::Config::check_ros(&raw, &cfg.wheels)?;
    Ok(Source::Bags(bags.to_vec(), Box::new(checked)))
}
