//! The monitor: the aligner and every detector behind one interface that takes samples and gives
//! verdicts. The daemon, the replay tool, the experiments and the tests all drive this type.

use crate::align::{Aligner, Counters, EncoderSample, Observation, PoseSample, Rejection};
use crate::cause::{FAULT_THETA, FAULT_WHEEL, FAULT_X, FAULT_Y};
use crate::detect::cusum::{Cusum, CusumDim};
use crate::detect::paper::{PaperDim, PaperTest};
use crate::detect::wheel::{WheelEstimate, WheelSpace};
use crate::detect::window::{WindowDim, WindowTest};
use crate::kinematics::MAX_WHEELS;
use crate::params::{DetectorKind, DetectorParams, MonitorSettings};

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
    /// [`cause`](crate::cause) bits (`FAULT_X`, `FAULT_Y`, `FAULT_THETA`, `FAULT_WHEEL`) of the
    /// active detectors that fired: the same bits the safety state carries.
    pub cause: u32,
    /// The likely wheel, when `fault` and the wheel-space estimates allow it.
    pub isolation: Option<Isolation>,
    /// Smallest "probability of normal" among the active detectors (see each detector's docs).
    pub min_probability: f64,
}

/// The monitor core. Pure: no I/O, no clock; every stamp comes in with the samples.
#[derive(Clone, Debug)]
pub struct Monitor {
    aligner: Aligner,
    det: Detectors,
}

/// The detectors, apart from the aligner so that the aligner's callback can drive them.
#[derive(Clone, Debug)]
struct Detectors {
    cfg: DetectorParams,
    paper: PaperTest,
    window: WindowTest,
    cusum: Cusum,
    wheel: WheelSpace,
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
        Monitor {
            aligner: Aligner::new(cfg.kinematics().clone(), cfg.alignment().clone()),
            det: Detectors {
                cfg: d.clone(),
                paper: PaperTest::new(d),
                window: WindowTest::new(d),
                cusum: Cusum::new(d),
                wheel: WheelSpace::new(cfg.kinematics().wheel_count(), d),
            },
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
    }

    /// Clears every detector's statistics (the alignment state is kept: the streams go on).
    pub fn reset(&mut self) {
        let det = &mut self.det;
        det.paper.reset();
        det.window.reset();
        det.cusum.reset();
        det.wheel.reset();
    }

    /// Counts of accepted, rejected and lost samples and intervals.
    pub fn counters(&self) -> &Counters {
        self.aligner.counters()
    }

    /// The alignment state (kinematics, newest stamps).
    pub fn aligner(&self) -> &Aligner {
        &self.aligner
    }

    /// Feeds an encoder sample; each observation it completes yields a verdict to `sink`.
    pub fn push_encoder(
        &mut self,
        s: &EncoderSample<'_>,
        sink: &mut impl FnMut(&Verdict),
    ) -> Result<(), Rejection> {
        let Monitor { aligner, det } = self;
        aligner.push_encoder(s, &mut |o| sink(&det.evaluate(o)))
    }

    /// Feeds a pose; each observation it completes yields a verdict to `sink`.
    pub fn push_pose(
        &mut self,
        p: &PoseSample,
        sink: &mut impl FnMut(&Verdict),
    ) -> Result<(), Rejection> {
        let Monitor { aligner, det } = self;
        aligner.push_pose(p, &mut |o| sink(&det.evaluate(o)))
    }

    /// An encoder sample refused before the core (a wire check): see [`Aligner::refuse_encoder`].
    pub fn refuse_encoder(&mut self, seq: u64) {
        self.aligner.refuse_encoder(seq);
    }

    /// A pose refused before the core: see [`Aligner::refuse_pose`].
    pub fn refuse_pose(&mut self, seq: u64) {
        self.aligner.refuse_pose(seq);
    }

    /// Runs every detector on one observation (for tools that align by other means).
    pub fn evaluate(&mut self, o: &Observation) -> Verdict {
        self.det.evaluate(o)
    }
}

impl Detectors {
    fn evaluate(&mut self, o: &Observation) -> Verdict {
        let x = &o.residual;
        let paper = self.paper.update(x);
        let window = self.window.update(o.t1_ns, x);
        let cusum = self.cusum.update(x);
        self.wheel
            .update(o.t1_ns - o.t0_ns, &o.wheel_travel_m, &o.wheel_implied_m);
        let mut wheels = [WheelEstimate::NONE; MAX_WHEELS];
        let est = self.wheel.estimates();
        wheels[..est.len()].copy_from_slice(est);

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
        ];
        let probs = [
            (DetectorKind::Paper, min3(paper.map(|d| d.p))),
            (DetectorKind::Window, min3(window.map(|d| d.p))),
            (DetectorKind::Cusum, min3(cusum.map(|d| d.score))),
            (DetectorKind::Wheel, self.wheel.probability()),
            (DetectorKind::WheelSeq, self.wheel.seq_probability()),
        ];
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
        let min_probability = probs
            .iter()
            .filter(|(k, _)| self.cfg.is_active(*k))
            .map(|(_, p)| *p)
            .fold(1.0, |a: f64, p| if p.is_nan() { 0.0 } else { a.min(p) });
        let fault = cause != 0;
        Verdict {
            observation: *o,
            paper,
            window,
            cusum,
            wheels,
            fired,
            fault,
            cause,
            isolation: if fault {
                isolate(
                    &wheels[..est.len()],
                    self.cfg.is_active(DetectorKind::WheelSeq),
                )
            } else {
                None
            },
            min_probability,
        }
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
        // Confident when a wheel test fired on it and there is an estimate of its ε (the
        // sequential test can fire before the window holds enough chunks for one).
        confident: e.fired || (seq_active && e.seq_fired && e.ci_low.is_finite()),
    })
}
