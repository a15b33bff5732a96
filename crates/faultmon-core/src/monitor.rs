//! The monitor: the aligner and every detector behind one interface that takes samples and gives
//! verdicts. The daemon, the replay tool, the experiments and the tests all drive this type.

use crate::align::{
    Aligner, Counters, EncoderSample, GyroCounters, GyroTrack, ImuSample, Observation, PoseSample,
    Rejection,
};
use crate::detect::cusum::{Cusum, CusumDim, SCORE_AT_ALARM};
use crate::detect::heading::{Attribution, BodyEvidence, HeadingEval, HeadingTest};
use crate::detect::paper::{PaperDim, PaperTest};
use crate::detect::wheel::{Consistency, HeadingChannel, HeadingSample, WheelEstimate, WheelSpace};
use crate::detect::window::{WindowDim, WindowTest};
use crate::kinematics::{Kinematics, MAX_WHEELS};
use crate::params::{DetectorKind, DetectorParams, HeadingParams, MonitorSettings};
use crate::ring::Ring;
use faultmon_contract::cause::{FAULT_HEADING, FAULT_THETA, FAULT_WHEEL, FAULT_X, FAULT_Y};

/// Observations held while they wait for the gyro to cover them.
pub const GYRO_WAIT_CAPACITY: usize = 32;

/// Which wheel is most likely at fault, and by how much.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Isolation {
    /// Index in the config's wheel order.
    pub wheel: usize,
    /// ε̂ (+∞: the localization saw no motion while this wheel turned).
    pub scale_error: f64,
    /// 95 % interval of ε.
    pub ci_low: f64,
    /// 95 % interval of ε.
    pub ci_high: f64,
    /// Bit i: wheel i is beyond its margin. More than one bit (all, typically) means the body
    /// did not move as the wheels say — a collision, a stuck robot, a lost localization — rather
    /// than one bad wheel.
    pub wheels_beyond_margin: u8,
    /// The wheel-space detector itself fired (otherwise this is the best guess behind a
    /// body-space alarm).
    pub confident: bool,
}

/// Everything one observation yields.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Verdict {
    /// The observation it evaluates.
    pub observation: Observation,
    /// The paper's test per dimension (n, mean, P).
    pub paper: [PaperDim; 3],
    /// The sliding-window test per dimension.
    pub window: [WindowDim; 3],
    /// The CUSUM per dimension.
    pub cusum: [CusumDim; 3],
    /// Wheel-space estimates as of the last completed chunk.
    pub wheels: [WheelEstimate; MAX_WHEELS],
    /// Bit per [`DetectorKind`] that fired at this observation, active or not.
    pub fired: u8,
    /// An active detector fired.
    pub fault: bool,
    /// [`cause`](faultmon_contract::cause) bits (`FAULT_X`, `FAULT_Y`, `FAULT_THETA`, `FAULT_WHEEL`) of the
    /// active detectors that fired: the same bits the safety state carries.
    pub cause: u32,
    /// The likely wheel, when `fault` and the wheel-space estimates allow it.
    pub isolation: Option<Isolation>,
    /// Smallest "probability of normal" among the active detectors (see each detector's docs).
    pub min_probability: f64,
    /// The heading test's evaluation, when an IMU is configured.
    pub heading: Option<HeadingEval>,
    /// Which source is to blame, when `fault` and an IMU is configured.
    pub attribution: Option<Attribution>,
    /// No fault, but an active detector passed `warn_fraction` of its threshold, or a wheel's
    /// ε interval left its margin without being significant yet.
    pub warning: bool,
}

/// The monitor core. Pure: no I/O, no clock; every stamp comes in with the samples.
#[derive(Clone, Debug)]
pub struct Monitor {
    aligner: Aligner,
    det: Detectors,
    /// The gyro stream, when an IMU is configured.
    gyro: Option<GyroTrack>,
    /// Observations the gyro does not cover yet, oldest first, each with the arrival time of
    /// the sample that completed it.
    waiting: Ring<(Observation, u64)>,
    max_wait_ns: u64,
    /// The newest arrival time the caller passed to [`Monitor::advance_to`].
    now_ns: u64,
}

/// The detectors, apart from the aligner so that the aligner's callback can drive them.
#[derive(Clone, Debug)]
struct Detectors {
    cfg: DetectorParams,
    paper: PaperTest,
    window: WindowTest,
    cusum: Cusum,
    wheel: WheelSpace,
    heading: Option<HeadingTest>,
}

/// The wheel test's heading channel of this geometry and gyro (off without one, or with its
/// noise at 0).
fn heading_channel(k: &Kinematics, h: Option<&HeadingParams>) -> HeadingChannel {
    let Some(h) = h.filter(|h| h.wheel_heading_noise_rad > 0.0) else {
        return HeadingChannel::default();
    };
    HeadingChannel {
        yaw_per_m: k.yaw_per_metre(),
        ratio: h.wheel_yaw_ratio,
        noise_rad: h.wheel_heading_noise_rad,
        margin: h.wheel_heading_margin,
    }
}

/// The encoders' consistency of this geometry for the attribution (off without a gyro, whose
/// attribution reads it, or with its noise at 0).
fn consistency(k: &Kinematics, h: Option<&HeadingParams>) -> Consistency {
    match h.filter(|h| h.consistency_noise_m > 0.0) {
        Some(h) => Consistency {
            projector: k.consistency_projector(),
            noise_m: h.consistency_noise_m,
        },
        None => Consistency::default(),
    }
}

fn dim_bits(fired: [bool; 3]) -> u32 {
    fired
        .iter()
        .zip([FAULT_X, FAULT_Y, FAULT_THETA])
        .filter(|(f, _)| **f)
        .fold(0, |a, (_, b)| a | b)
}

impl Monitor {
    /// Builds the monitor; all of its buffers are allocated here, once.
    pub fn new(cfg: &impl MonitorSettings) -> Monitor {
        let d = cfg.detectors();
        let h = cfg.heading();
        let mut wheel = WheelSpace::new(cfg.kinematics().wheel_count(), d);
        wheel.set_heading(heading_channel(cfg.kinematics(), h));
        wheel.set_consistency(consistency(cfg.kinematics(), h));
        Monitor {
            aligner: Aligner::new(cfg.kinematics().clone(), cfg.alignment().clone()),
            det: Detectors {
                cfg: d.clone(),
                paper: PaperTest::new(d),
                window: WindowTest::new(d),
                cusum: Cusum::new(d),
                wheel,
                heading: h.map(HeadingTest::new),
            },
            gyro: h.map(GyroTrack::new),
            waiting: Ring::new(GYRO_WAIT_CAPACITY, (EMPTY_OBSERVATION, 0)),
            max_wait_ns: h.map_or(0, |h| h.max_wait_ns),
            now_ns: 0,
        }
    }

    /// Applies a reloaded config's thresholds and limits, keeping the evidence.
    ///
    /// Geometry, buffer sizes and the wheel-space window length are fixed at construction; the
    /// caller must refuse a reload that changes them.
    pub fn apply(&mut self, cfg: &impl MonitorSettings) {
        let d = cfg.detectors();
        self.aligner.set_limits(cfg.alignment());
        let det = &mut self.det;
        det.paper.set_params(d);
        det.window.set_params(d);
        det.cusum.set_params(d);
        det.wheel.set_params(d);
        det.cfg = d.clone();
        // Whether there is an IMU is fixed at construction (a reload that changes it is refused).
        det.wheel
            .set_heading(heading_channel(cfg.kinematics(), cfg.heading()));
        det.wheel
            .set_consistency(consistency(cfg.kinematics(), cfg.heading()));
        if let Some(h) = cfg.heading() {
            if let Some(t) = det.heading.as_mut() {
                t.set_params(h);
            }
            if let Some(g) = self.gyro.as_mut() {
                g.set_limits(h);
            }
            self.max_wait_ns = h.max_wait_ns;
        }
    }

    /// Clears every detector's statistics (the alignment state is kept: the streams go on).
    pub fn reset(&mut self) {
        let det = &mut self.det;
        det.paper.reset();
        det.window.reset();
        det.cusum.reset();
        det.wheel.reset();
        if let Some(h) = det.heading.as_mut() {
            h.reset();
        }
    }

    /// Counts of accepted, rejected and lost samples and intervals.
    pub fn counters(&self) -> &Counters {
        self.aligner.counters()
    }

    /// The alignment state (kinematics, newest stamps).
    pub fn aligner(&self) -> &Aligner {
        &self.aligner
    }

    /// The gyro stream's counters, when an IMU is configured.
    pub fn gyro_counters(&self) -> Option<&GyroCounters> {
        self.gyro.as_ref().map(GyroTrack::counters)
    }

    /// The heading test, when an IMU is configured.
    pub fn heading(&self) -> Option<&HeadingTest> {
        self.det.heading.as_ref()
    }

    /// Observations waiting for the gyro.
    pub fn waiting_for_gyro(&self) -> usize {
        self.waiting.len()
    }

    /// Feeds an encoder sample; each observation it completes yields a verdict to `sink`.
    pub fn push_encoder(
        &mut self,
        s: &EncoderSample<'_>,
        sink: &mut impl FnMut(&Verdict),
    ) -> Result<(), Rejection> {
        self.through_aligner(sink, |a, mut out| a.push_encoder(s, &mut out))
    }

    /// Feeds a pose; each observation it completes yields a verdict to `sink`.
    pub fn push_pose(
        &mut self,
        p: &PoseSample,
        sink: &mut impl FnMut(&Verdict),
    ) -> Result<(), Rejection> {
        self.through_aligner(sink, |a, mut out| a.push_pose(p, &mut out))
    }

    /// One push into the aligner: each observation it completes is evaluated, or queued for the
    /// gyro (see [`Monitor::advance_to`] for how long it waits).
    fn through_aligner(
        &mut self,
        sink: &mut impl FnMut(&Verdict),
        push: impl FnOnce(&mut Aligner, &mut dyn FnMut(&Observation)) -> Result<(), Rejection>,
    ) -> Result<(), Rejection> {
        let Monitor {
            aligner,
            det,
            gyro,
            waiting,
            now_ns,
            ..
        } = self;
        push(aligner, &mut |o| {
            route(det, gyro, waiting, o, *now_ns, sink)
        })
    }

    /// The caller's clock: the samples pushed from now on arrived at `now_ns` (the daemon's
    /// receive time, a replay's delivery time). An observation that has waited longer than
    /// `imu.max_wait_ms` of it for the gyro to cover it is evaluated without the gyro, and
    /// counted. Nothing else in the core reads it: within that wait, which verdicts come out is
    /// a function of the stamped data alone, whatever order the streams arrive in. A caller that
    /// never calls it lets an observation wait until the gyro covers it or the queue is full.
    pub fn advance_to(&mut self, now_ns: u64, sink: &mut impl FnMut(&Verdict)) {
        self.now_ns = self.now_ns.max(now_ns);
        let Some(g) = self.gyro.as_mut() else {
            return;
        };
        while let Some((o, queued)) = self.waiting.front().copied() {
            if self.now_ns.saturating_sub(queued) <= self.max_wait_ns {
                break;
            }
            self.waiting.pop_front();
            g.count_without_gyro();
            sink(&self.det.evaluate(&o, None));
        }
    }

    /// Feeds an IMU sample (ignored, `Ok`, when no IMU is configured); the observations it
    /// covers yield their verdicts to `sink`.
    pub fn push_imu(
        &mut self,
        s: &ImuSample,
        sink: &mut impl FnMut(&Verdict),
    ) -> Result<(), Rejection> {
        let Some(g) = self.gyro.as_mut() else {
            return Ok(());
        };
        g.push(s)?;
        let newest = g.newest_stamp().unwrap_or(0);
        while let Some((o, _)) = self.waiting.front().copied() {
            if o.t1_ns > newest {
                break;
            }
            self.waiting.pop_front();
            evaluate_with_gyro(&mut self.det, g, &o, sink);
        }
        Ok(())
    }

    /// An IMU sample refused before the core (a wire check): its seq is accounted.
    pub fn refuse_imu(&mut self, seq: u64) {
        if let Some(g) = self.gyro.as_mut() {
            g.refuse(seq);
        }
    }

    /// An encoder sample refused before the core (a wire check): see [`Aligner::refuse_encoder`].
    pub fn refuse_encoder(&mut self, seq: u64) {
        self.aligner.refuse_encoder(seq);
    }

    /// A pose refused before the core: see [`Aligner::refuse_pose`].
    pub fn refuse_pose(&mut self, seq: u64) {
        self.aligner.refuse_pose(seq);
    }

    /// Runs every detector on one observation (for tools that align by other means), without
    /// the gyro.
    pub fn evaluate(&mut self, o: &Observation) -> Verdict {
        self.det.evaluate(o, None)
    }
}

const EMPTY_OBSERVATION: Observation = Observation {
    t0_ns: 0,
    t1_ns: 0,
    encoder: crate::se2::Se2::IDENTITY,
    localization: crate::se2::Se2::IDENTITY,
    residual: [0.0; 3],
    wheel_count: 0,
    wheel_travel_m: [0.0; MAX_WHEELS],
    wheel_implied_m: [0.0; MAX_WHEELS],
};

/// One observation from the aligner: evaluated now when there is no IMU or the gyro covers it
/// (and nothing older waits), else queued for the gyro. A full queue evaluates its oldest
/// without the gyro (counted).
fn route(
    det: &mut Detectors,
    gyro: &mut Option<GyroTrack>,
    waiting: &mut Ring<(Observation, u64)>,
    o: &Observation,
    now_ns: u64,
    sink: &mut impl FnMut(&Verdict),
) {
    let Some(g) = gyro.as_mut() else {
        sink(&det.evaluate(o, None));
        return;
    };
    if waiting.is_empty() && g.newest_stamp().is_some_and(|t| t >= o.t1_ns) {
        evaluate_with_gyro(det, g, o, sink);
        return;
    }
    if let Some((oldest, _)) = waiting.push((*o, now_ns)) {
        g.count_without_gyro();
        sink(&det.evaluate(&oldest, None));
    }
}

fn evaluate_with_gyro(
    det: &mut Detectors,
    g: &mut GyroTrack,
    o: &Observation,
    sink: &mut impl FnMut(&Verdict),
) {
    let integral = g.integral(o.t0_ns, o.t1_ns);
    if integral.is_none() {
        g.count_without_gyro();
    }
    sink(&det.evaluate(o, integral));
}

impl Detectors {
    fn evaluate(&mut self, o: &Observation, gyro: Option<f64>) -> Verdict {
        let x = &o.residual;
        let paper = self.paper.update(x);
        let window = self.window.update(o.t1_ns, x);
        let cusum = self.cusum.update(x, o.t1_ns - o.t0_ns);
        let heading = self.heading.as_mut().map(|h| h.update(o, gyro));
        let sample = self
            .heading
            .as_ref()
            .zip(heading)
            .filter(|(_, e)| e.with_gyro)
            .map(|(h, e)| HeadingSample {
                encoder_rad: o.encoder.theta,
                localization_rad: o.localization.theta,
                gyro_rad: e.gyro_rad,
                bias_error_rad_s: h.bias_error_interval(),
            });
        self.wheel.update(
            o.t1_ns - o.t0_ns,
            &o.wheel_travel_m,
            &o.wheel_implied_m,
            sample,
        );
        let mut wheels = [WheelEstimate::NONE; MAX_WHEELS];
        let est = self.wheel.estimates();
        let est_len = est.len();
        wheels[..est_len].copy_from_slice(est);
        let heading_fired = heading.is_some_and(|h| h.fired);
        let heading_max = heading.map_or(0.0, |h| h.score.iter().fold(0.0, |a: f64, &b| a.max(b)));

        let body = |k: DetectorKind, f: [bool; 3]| (k, dim_bits(f));
        let per_kind = [
            body(DetectorKind::Paper, paper.map(|d| d.fired)),
            body(DetectorKind::Window, window.map(|d| d.fired)),
            body(DetectorKind::Cusum, cusum.map(|d| d.fired)),
            (
                DetectorKind::Wheel,
                if self.wheel.fired() { FAULT_WHEEL } else { 0 },
            ),
            (
                DetectorKind::WheelSeq,
                if self.wheel.seq_fired() {
                    FAULT_WHEEL
                } else {
                    0
                },
            ),
            (
                DetectorKind::Heading,
                if heading_fired { FAULT_HEADING } else { 0 },
            ),
        ];
        let probs = [
            (DetectorKind::Paper, min3(paper.map(|d| d.p))),
            (DetectorKind::Window, min3(window.map(|d| d.p))),
            (DetectorKind::Cusum, min3(cusum.map(|d| d.score))),
            (DetectorKind::Wheel, self.wheel.probability()),
            (DetectorKind::WheelSeq, self.wheel.seq_probability()),
            (
                DetectorKind::Heading,
                if heading.is_some() {
                    SCORE_AT_ALARM.powf(heading_max)
                } else {
                    1.0
                },
            ),
        ];
        let (fired, cause) = self.fired_and_cause(per_kind);
        let min_probability = probs
            .iter()
            .filter(|(k, _)| self.cfg.is_active(*k))
            .map(|(_, p)| *p)
            .fold(1.0, |a: f64, p| if p.is_nan() { 0.0 } else { a.min(p) });
        let fault = cause != 0;
        let isolation = if fault {
            isolate(
                &wheels[..est.len()],
                self.cfg.is_active(DetectorKind::WheelSeq),
            )
        } else {
            None
        };
        let warning = !fault && self.warns(&paper, &window, &cusum, &wheels, heading_max);
        let attribution = self.attribute(o, fault, cause, isolation, &wheels[..est_len], warning);
        Verdict {
            observation: *o,
            paper,
            window,
            cusum,
            wheels,
            fired,
            fault,
            cause,
            isolation,
            min_probability,
            heading,
            attribution,
            warning,
        }
    }

    /// Which detectors fired (`fired`, active or not) and the cause bits of the active ones.
    fn fired_and_cause(&self, per_kind: [(DetectorKind, u32); 6]) -> (u8, u32) {
        let mut fired = 0u8;
        let mut cause = 0u32;
        for (k, bits) in per_kind {
            if bits != 0 {
                fired |= k.bit();
                if self.cfg.is_active(k) {
                    cause |= bits;
                }
            }
        }
        (fired, cause)
    }

    /// The attribution of a fault verdict (`None` without a gyro or without a fault); the
    /// heading test's bias adapts on every verdict, and only on normal ones.
    fn attribute(
        &mut self,
        o: &Observation,
        fault: bool,
        cause: u32,
        isolation: Option<Isolation>,
        wheels: &[WheelEstimate],
        warning: bool,
    ) -> Option<Attribution> {
        let h = self.heading.as_mut()?;
        let a = fault.then(|| {
            let sd = self.cfg.sigma2.map(f64::sqrt);
            h.settle(&BodyEvidence {
                translation_z: (o.residual[0].abs() / sd[0]).max(o.residual[1].abs() / sd[1]),
                single_wheel: isolation.is_some_and(|i| i.confident),
                // The wheel test's heading channel firing is heading evidence too.
                in_heading: cause & (FAULT_THETA | FAULT_HEADING) != 0
                    || wheels
                        .iter()
                        .any(|e| e.seq_fired && !e.seq_translation_fired),
                channels: std::array::from_fn(|i| {
                    wheels
                        .get(i)
                        .filter(|e| e.seq_fired)
                        .and_then(|_| self.wheel.channel_window(i))
                }),
                consistency: self.wheel.consistency_window(),
            })
        });
        h.adapt(o, fault, !warning);
        a
    }

    /// Whether an active detector has passed `warn_fraction` of its threshold (in log
    /// probability for the P tests), or a wheel's ε interval has left its margin.
    fn warns(
        &self,
        paper: &[PaperDim; 3],
        window: &[WindowDim; 3],
        cusum: &[CusumDim; 3],
        wheels: &[WheelEstimate; MAX_WHEELS],
        heading_max: f64,
    ) -> bool {
        let c = &self.cfg;
        let f = c.warn_fraction;
        let on = |k| c.is_active(k);
        let p_warn = |p: f64, th: f64| p < th.powf(f);
        let wheels = &wheels[..self.wheel.estimates().len()];
        (on(DetectorKind::Paper) && (0..3).any(|d| p_warn(paper[d].p, c.p_thresh[d])))
            || (on(DetectorKind::Window)
                && (0..3).any(|d| p_warn(window[d].p, c.window_p_thresh[d])))
            || (on(DetectorKind::Cusum)
                && (0..3).any(|d| cusum[d].upper.max(cusum[d].lower) > f * c.cusum_threshold[d]))
            || (on(DetectorKind::Wheel)
                && wheels.iter().any(|w| {
                    w.evaluated && (w.ci_low > c.wheel_margin || w.ci_high < -c.wheel_margin)
                }))
            || (on(DetectorKind::WheelSeq)
                && wheels.iter().any(|w| w.seq > f * c.wheel_seq_threshold))
            || (on(DetectorKind::Heading) && heading_max > f)
    }
}

fn min3(p: [f64; 3]) -> f64 {
    p.iter()
        .fold(1.0, |a: f64, &b| if b.is_nan() { 0.0 } else { a.min(b) })
}

/// The wheel with the largest excess over its margin among the evaluated ones.
fn isolate(est: &[WheelEstimate], seq_active: bool) -> Option<Isolation> {
    let mut best: Option<(usize, &WheelEstimate)> = None;
    let mut beyond = 0u8;
    // A wheel the sequential test (when active) has fired for comes first; then the largest
    // excess over the margin.
    let rank = |e: &WheelEstimate| (seq_active && e.seq_fired, e.z_excess);
    for (i, e) in est.iter().enumerate() {
        // A wheel the window test has no verdict on yet still counts when the sequential test
        // fired on it (its estimate is then the best there is).
        if !(e.evaluated || seq_active && e.seq_fired) {
            continue;
        }
        if e.z_excess > 0.0 || (seq_active && e.seq_fired) {
            beyond |= 1 << i;
        }
        if best.is_none_or(|(_, b)| rank(e) > rank(b)) {
            best = Some((i, e));
        }
    }
    best.map(|(i, e)| Isolation {
        wheel: i,
        scale_error: e.scale_error,
        ci_low: e.ci_low,
        ci_high: e.ci_high,
        wheels_beyond_margin: beyond,
        // Confident when a wheel test fired on it from the travel and there is an estimate of its
        // ε (the sequential test can fire before the window holds enough chunks for one). The
        // heading channel alone does not make it confident: a gyro fault moves it too.
        confident: e.fired || (seq_active && e.seq_translation_fired && e.ci_low.is_finite()),
    })
}
