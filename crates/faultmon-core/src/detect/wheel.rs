//! Wheel-space detector: each wheel's encoder travel against the travel the localization
//! implies for it, `r·(J·Δloc)`.
//!
//! A scaled encoder (reports `(1 + ε)·d`) leaves a residual `r = e − d = s·e` with
//! `s = ε/(1 + ε)` on that wheel only, whatever the direction of travel — so it does not cancel
//! when the robot drives back and forth, as a body-space mean does. Residuals and travel are
//! summed over chunks of `chunk_s` (≈ 1 s, which averages the pose noise that dominates single
//! intervals); over the last `window_chunks` chunks the scale is regressed on the *encoder*
//! travel (the regressor with little noise: regressing on the noisy localization-implied travel
//! biases ŝ towards −1), `ŝ = Σre/Σe²`, with the standard error from the scatter about the fit.
//! A fault when ŝ lies more than `z` standard errors beyond the margin (±`margin` in ε).
//!
//! This is the isolation too: the wheel with the largest excess is the likely culprit, with
//! `ε̂ = ŝ/(1 − ŝ)` and a 95 % interval. A stuck robot or a collision (wheels turn, the robot does
//! not move) reads ŝ ≈ 1 (ε̂ → ∞) on every wheel: no single wheel is to blame.
//!
//! Reported probability: the normal upper-tail probability `Q(z_excess)` of the worst wheel,
//! i.e. how plausible it is that its scale error is still inside the margin.

use crate::gaussian::upper_tail;
use crate::kinematics::MAX_WHEELS;
use crate::params::DetectorParams;
use crate::ring::Ring;

/// z of the reported confidence interval (95 %, two-sided).
pub const CI_Z: f64 = 1.959_963_984_540_054;

/// The estimate for one wheel at the last completed chunk.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelEstimate {
    /// Enough travel and chunks for a verdict.
    pub evaluated: bool,
    /// ε̂, the encoder's relative scale error (+∞ when the localization saw no motion at all).
    pub scale_error: f64,
    /// Lower end of the 95 % interval of ε.
    pub ci_low: f64,
    /// Upper end of the 95 % interval of ε.
    pub ci_high: f64,
    /// Standard errors beyond the margin (negative: inside it).
    pub z_excess: f64,
    /// `z_excess > z`.
    pub fired: bool,
    /// The sequential test's statistic, max(S⁺, S⁻) (log-likelihood ratio; 0 with no evidence).
    pub seq: f64,
    /// `seq > seq_threshold` (the sequential test fired for this wheel).
    pub seq_fired: bool,
    /// The translation's evidence alone passed the threshold (without the heading channel's):
    /// what names a wheel for the attribution, since a gyro fault moves the heading channel too.
    pub seq_translation_fired: bool,
}

impl WheelEstimate {
    /// No estimate yet.
    pub const NONE: WheelEstimate = WheelEstimate {
        evaluated: false,
        scale_error: 0.0,
        ci_low: f64::NEG_INFINITY,
        ci_high: f64::INFINITY,
        z_excess: f64::NEG_INFINITY,
        fired: false,
        seq: 0.0,
        seq_fired: false,
        seq_translation_fired: false,
    };
}

#[derive(Clone, Copy, Debug)]
struct Chunk {
    e: [f64; MAX_WHEELS],
    r: [f64; MAX_WHEELS],
    /// The heading channel: Σ (θ_enc − ratio·g) over the intervals with the gyro, each wheel's
    /// share of θ_enc over the same intervals (c_w·travel_w), and their length (s).
    hr: f64,
    he: [f64; MAX_WHEELS],
    ht_s: f64,
    /// Σ g over the same intervals, for the attribution.
    hg: f64,
    /// Σ (θ_loc − g) over the same intervals, for the attribution: what a gyro error moves and a
    /// wheel's does not.
    hl: f64,
}

const ZERO_CHUNK: Chunk = Chunk {
    e: [0.0; MAX_WHEELS],
    r: [0.0; MAX_WHEELS],
    hr: 0.0,
    he: [0.0; MAX_WHEELS],
    ht_s: 0.0,
    hg: 0.0,
    hl: 0.0,
};

/// The heading channel of the sequential test (with an IMU): a wheel's scale error turns the
/// body too, and the gyro sees that far more sharply than the localization sees the travel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HeadingChannel {
    /// θ of the body per metre of each wheel's travel (the least-squares inverse's θ row).
    pub yaw_per_m: [f64; MAX_WHEELS],
    /// The encoders' yaw over the gyro's in normal driving.
    pub ratio: f64,
    /// One chunk's standard deviation of `θ_enc − ratio·g` (rad); 0: off.
    pub noise_rad: f64,
    /// The channel's margin in ε.
    pub margin: f64,
}

/// The encoders checking one another: with more wheels than the body has freedoms, what no rigid
/// motion explains ([`Kinematics::consistency_projector`](crate::kinematics::Kinematics::consistency_projector))
/// is the encoders' alone. The attribution reads it: a localization or gyro fault cannot move it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Consistency {
    /// The projector on the wheels' travel (m).
    pub projector: [[f64; MAX_WHEELS]; MAX_WHEELS],
    /// One chunk's standard deviation of the residual along one direction of the residual space
    /// in normal driving (m); 0: off.
    pub noise_m: f64,
}

impl Default for Consistency {
    fn default() -> Consistency {
        Consistency {
            projector: [[0.0; MAX_WHEELS]; MAX_WHEELS],
            noise_m: 0.0,
        }
    }
}

/// One chunk of the consistency as the attribution reads it, for one wheel `i`: the residual on
/// that wheel `q = (P·e)ᵢ / (σ·√Pᵢᵢ)` and its travel `e = √Pᵢᵢ·eᵢ / σ`, both in the residual's
/// noise `σ` along the wheel's own direction of the residual space. A scale error `s` of the
/// wheel's reading gives `q = s·e`; no other source enters.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ConsistencyChunk {
    /// The wheel's residual / its noise.
    pub q: f64,
    /// The wheel's travel, scaled alike.
    pub e: f64,
}

/// The consistency's window (the wheel test's chunks, oldest first) on every wheel.
#[derive(Clone, Copy, Debug)]
pub struct ConsistencyWindow<'a> {
    space: &'a WheelSpace,
}

impl<'a> ConsistencyWindow<'a> {
    /// The number of wheels.
    pub fn wheels(&self) -> usize {
        self.space.n
    }

    /// The scale errors of a wheel's reading that are normal: `detectors.wheel.seq_margin`'s,
    /// the readings' own mismatch (tyres of slightly different radii, the controllers' tracking).
    pub fn band(&self) -> (f64, f64) {
        scale_band(self.space.seq_margin)
    }

    /// Wheel `i`'s chunks, oldest first (none for a wheel outside every redundant direction).
    pub fn chunks(&self, i: usize) -> impl Iterator<Item = ConsistencyChunk> + Clone + 'a {
        let (c, n) = (&self.space.consistency, self.space.n);
        let row = c.projector.get(i).copied().unwrap_or([0.0; MAX_WHEELS]);
        // The wheel's own direction of the residual space has length √Pᵢᵢ; a wheel outside every
        // redundant direction (or the consistency off) has none, and no chunks.
        let scale = row
            .get(i)
            .filter(|&&d| d > 1e-9 && c.noise_m > 0.0)
            .map(|d| (d.sqrt(), c.noise_m));
        let chunks = self.space.chunks.iter();
        chunks.filter_map(move |k| {
            let (w, noise) = scale?;
            let res: f64 = row[..n].iter().zip(&k.e[..n]).map(|(p, e)| p * e).sum();
            Some(ConsistencyChunk {
                q: res / (noise * w),
                e: w * k.e[i] / noise,
            })
        })
    }
}

/// One chunk of the heading channel as the attribution reads it, for one wheel: the
/// encoders–gyro heading residual `r = θ_enc − ratio·g` and the wheel's share of the heading `h`
/// (both in the chunk noise's units), the gyro's heading `g` (rad), the time the gyro covered `t`
/// (s), and the wheel's translation residual and travel (in the translation's chunk noise). A
/// wheel's scale error `s` moves both residuals, `r = s·h` and the translation's `s·travel`; a
/// gyro's scale error moves `r` along `g`, its bias along `t`: a mecanum wheel's share changes sign with the direction of travel and does not follow
/// the body's turn, so a few chunks tell them apart long before the pairs' window sums do.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ChannelChunk {
    /// r / noise.
    pub r: f64,
    /// The wheel's share of θ_enc / noise.
    pub h: f64,
    /// The wheel's translation residual / the translation's noise.
    pub rt: f64,
    /// The wheel's travel / the translation's noise.
    pub et: f64,
    /// The gyro's heading change (rad).
    pub g: f64,
    /// The time the gyro covered (s).
    pub t: f64,
    /// The localization–gyro heading residual `θ_loc − g` (rad).
    pub l: f64,
}

/// The heading channel's window on one wheel (the wheel test's chunks, oldest first).
#[derive(Clone, Copy, Debug)]
pub struct ChannelWindow<'a> {
    space: &'a WheelSpace,
    wheel: usize,
}

impl<'a> ChannelWindow<'a> {
    /// The window's chunks, oldest first.
    pub fn chunks(&self) -> impl Iterator<Item = ChannelChunk> + Clone + 'a {
        let (i, noise) = (self.wheel, self.space.heading.noise_rad);
        // Without a translation noise the translation says nothing here.
        let tn = self.space.seq_noise_m;
        let t_scale = if tn > 0.0 { 1.0 / tn } else { 0.0 };
        self.space.chunks.iter().map(move |c| ChannelChunk {
            r: c.hr / noise,
            h: c.he[i] / noise,
            g: c.hg,
            t: c.ht_s,
            l: c.hl,
            rt: c.r[i] * t_scale,
            et: c.e[i] * t_scale,
        })
    }
}

/// What one interval tells the heading channel: the encoders' heading change, the gyro's (scaled,
/// bias-corrected), and the interval (rad/s) its bias error may still be in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingSample {
    /// θ_enc (rad).
    pub encoder_rad: f64,
    /// θ_loc (rad).
    pub localization_rad: f64,
    /// g (rad).
    pub gyro_rad: f64,
    /// The interval the gyro's bias error (the true bias less the estimate) may still be in
    /// (rad/s): three standard deviations of the estimate, narrowed by what the localization has
    /// said about it ([`HeadingTest::bias_error_interval`](super::heading::HeadingTest::bias_error_interval)).
    pub bias_error_rad_s: (f64, f64),
}

/// State of the wheel-space detector.
#[derive(Clone, Debug)]
pub struct WheelSpace {
    n: usize,
    chunks: Ring<Chunk>,
    current: Chunk,
    current_ns: u64,
    estimates: [WheelEstimate; MAX_WHEELS],
    chunk_ns: u64,
    margin: f64,
    z: f64,
    min_travel_m: f64,
    /// Sequential test: (S⁺, S⁻) per wheel, the translation alone.
    seq: [(f64, f64); MAX_WHEELS],
    /// The same with the heading channel's evidence added (zero without it), one pair per bias
    /// error of [`BIAS_GRID`].
    seq_joint: [[(f64, f64); BIAS_GRID.len()]; MAX_WHEELS],
    seq_margin: f64,
    seq_noise_m: f64,
    seq_min_eps: f64,
    seq_threshold: f64,
    heading: HeadingChannel,
    consistency: Consistency,
    /// The union of the bias-error intervals of the current chunk's intervals (rad/s).
    bias_error: (f64, f64),
}

/// The bias errors the heading channel's joint statistic runs at, as fractions of the half-width
/// of the interval the error may be in, about its centre. Each runs with the worst case of its own cell (half the
/// spacing, [`BIAS_CELL`]) allowed on every chunk, so it bounds from below the statistic of every
/// bias in its cell: when the least of them passes the threshold, so does every bias in the band.
/// 33 points, a chunk's statistic per point costing a few operations once per chunk.
const BIAS_GRID: [f64; 33] = bias_grid();
/// Half the spacing of [`BIAS_GRID`].
const BIAS_CELL: f64 = 1.0 / (BIAS_GRID.len() - 1) as f64;

const fn bias_grid<const N: usize>() -> [f64; N] {
    let mut g = [0.0; N];
    let mut k = 0;
    while k < N {
        g[k] = -1.0 + 2.0 * k as f64 / (N - 1) as f64;
        k += 1;
    }
    g
}

/// The empty union of bias-error intervals.
const NO_BIAS_ERROR: (f64, f64) = (f64::INFINITY, f64::NEG_INFINITY);

/// One CUSUM step of a (S⁺, S⁻) pair; NaN (absurd sums) sticks: a fault, never a pass.
fn step(s: &mut (f64, f64), g_up: f64, g_down: f64) {
    let next = |v: f64, g: f64| {
        if v.is_nan() || g.is_nan() {
            f64::NAN
        } else {
            (v + g).max(0.0)
        }
    };
    *s = (next(s.0, g_up), next(s.1, g_down));
}

/// The scale errors `s = ε/(1 + ε)` of a wheel whose ε is within `±margin`: `(s(−margin),
/// s(margin))`.
pub fn scale_band(margin: f64) -> (f64, f64) {
    (s_of_eps(-margin), s_of_eps(margin))
}

/// ε → s = ε/(1 + ε).
fn s_of_eps(eps: f64) -> f64 {
    eps / (1.0 + eps)
}

/// s → ε = s/(1 − s), +∞ at and beyond s = 1.
fn eps_of_s(s: f64) -> f64 {
    if s >= 1.0 {
        f64::INFINITY
    } else {
        s / (1.0 - s)
    }
}

impl WheelSpace {
    /// An empty detector for `wheels` wheels; the chunk ring is sized once to the config's window.
    pub fn new(wheels: usize, cfg: &DetectorParams) -> WheelSpace {
        let mut w = WheelSpace {
            n: wheels.min(MAX_WHEELS),
            chunks: Ring::new(cfg.wheel_window_chunks, ZERO_CHUNK),
            current: ZERO_CHUNK,
            current_ns: 0,
            estimates: [WheelEstimate::NONE; MAX_WHEELS],
            chunk_ns: 0,
            margin: 0.0,
            z: 0.0,
            min_travel_m: 0.0,
            seq: [(0.0, 0.0); MAX_WHEELS],
            seq_joint: [[(0.0, 0.0); BIAS_GRID.len()]; MAX_WHEELS],
            seq_margin: 0.0,
            seq_noise_m: 0.0,
            seq_min_eps: 0.0,
            seq_threshold: 0.0,
            heading: HeadingChannel::default(),
            consistency: Consistency::default(),
            bias_error: NO_BIAS_ERROR,
        };
        w.set_params(cfg);
        w
    }

    /// Turns the heading channel on (`noise_rad > 0`) or off.
    pub fn set_heading(&mut self, h: HeadingChannel) {
        self.heading = h;
    }

    /// Turns the encoders' consistency on (`noise_m > 0`) or off.
    pub fn set_consistency(&mut self, c: Consistency) {
        self.consistency = c;
    }

    /// Takes new thresholds (the window length stays as built: a change needs a restart).
    pub fn set_params(&mut self, cfg: &DetectorParams) {
        self.chunk_ns = cfg.wheel_chunk_ns;
        self.margin = cfg.wheel_margin;
        self.z = cfg.wheel_z;
        self.min_travel_m = cfg.wheel_min_travel_m;
        self.seq_margin = cfg.wheel_seq_margin;
        self.seq_noise_m = cfg.wheel_seq_noise_m;
        self.seq_min_eps = cfg.wheel_seq_min_eps;
        self.seq_threshold = cfg.wheel_seq_threshold;
    }

    /// Forgets every chunk.
    pub fn reset(&mut self) {
        self.chunks.clear();
        self.current = ZERO_CHUNK;
        self.current_ns = 0;
        self.estimates = [WheelEstimate::NONE; MAX_WHEELS];
        self.seq = [(0.0, 0.0); MAX_WHEELS];
        self.seq_joint = [[(0.0, 0.0); BIAS_GRID.len()]; MAX_WHEELS];
    }

    /// The estimates of the last completed chunk.
    pub fn estimates(&self) -> &[WheelEstimate] {
        &self.estimates[..self.n]
    }

    /// Adds one interval's wheel travel; returns true when a chunk completed and the estimates
    /// were renewed.
    pub fn update(
        &mut self,
        dt_ns: u64,
        travel: &[f64; MAX_WHEELS],
        implied: &[f64; MAX_WHEELS],
        heading: Option<HeadingSample>,
    ) -> bool {
        for i in 0..self.n {
            self.current.e[i] += travel[i];
            self.current.r[i] += travel[i] - implied[i];
        }
        if let Some(h) = heading.filter(|_| self.heading.noise_rad > 0.0) {
            self.current.hr += h.encoder_rad - self.heading.ratio * h.gyro_rad;
            for i in 0..self.n {
                self.current.he[i] += self.heading.yaw_per_m[i] * travel[i];
            }
            self.current.ht_s += dt_ns as f64 * 1e-9;
            self.current.hg += h.gyro_rad;
            self.current.hl += h.localization_rad - h.gyro_rad;
            let (lo, hi) = h.bias_error_rad_s;
            self.bias_error = (self.bias_error.0.min(lo), self.bias_error.1.max(hi));
        }
        self.current_ns = self.current_ns.saturating_add(dt_ns);
        if self.current_ns < self.chunk_ns {
            return false;
        }
        self.chunks.push(self.current);
        let chunk = self.current;
        self.current = ZERO_CHUNK;
        self.current_ns = 0;
        self.evaluate();
        self.sequential(&chunk);
        self.bias_error = NO_BIAS_ERROR;
        true
    }

    /// The sequential test on one completed chunk. Per wheel, `y = r·sgn(e) = s·|e| + noise`
    /// whatever the direction of travel; two log-likelihood-ratio CUSUMs test the margin's edge
    /// `s = s(±seq_margin)` against a fault of `s(±min_eps)`, each chunk weighted by its travel:
    /// `g⁺ = δ⁺|e|/σ² · (y − (s⁺ + δ⁺/2)|e|)`, `S⁺ = max(0, S⁺ + g⁺)`, and the mirror image
    /// below. A wheel that stands still adds nothing; a fault inside the margin drifts the
    /// statistic down, so the delay does not grow with the history before the fault.
    fn sequential(&mut self, c: &Chunk) {
        let var = self.seq_noise_m * self.seq_noise_m;
        let (s_lo, s_hi) = (s_of_eps(-self.seq_margin), s_of_eps(self.seq_margin));
        let d_hi = s_of_eps(self.seq_min_eps) - s_hi;
        let d_lo = s_lo - s_of_eps(-self.seq_min_eps);
        // The heading channel: y = r·sgn(he) = s·|he| + noise, its margin the channel's own. The
        // bias error is one constant within the band, not yet known (β·Δt of the chunk moves r):
        // the joint statistic runs once per cell of a grid across the band and counts only what
        // every one of them says. A constant error cancels where the wheel's share changes sign
        // (a mecanum wheel's does with the direction of travel); a worst case on every chunk
        // would not let it.
        let hc = self.heading;
        let hvar = hc.noise_rad * hc.noise_rad;
        let (hs_lo, hs_hi) = (s_of_eps(-hc.margin), s_of_eps(hc.margin));
        let hd_hi = s_of_eps(self.seq_min_eps) - hs_hi;
        let hd_lo = hs_lo - s_of_eps(-self.seq_min_eps);
        // The grid's centre and half-width, as radians over the chunk (a bias error β moves
        // r = θ_enc − ratio·g by ratio·β·Δt; ratio is within 2 % of 1 and ignored).
        let (lo, hi) = if self.bias_error.0 <= self.bias_error.1 {
            self.bias_error
        } else {
            (0.0, 0.0)
        };
        let (mid_rad, bias_rad) = (0.5 * (lo + hi) * c.ht_s, 0.5 * (hi - lo) * c.ht_s);
        for i in 0..self.n {
            let (e, r) = (c.e[i], c.r[i]);
            let (mut t_up, mut t_down, mut translation) = (0.0, 0.0, false);
            if var > 0.0 && d_hi > 0.0 && d_lo > 0.0 && e != 0.0 {
                let a = e.abs();
                let y = r * e.signum();
                t_up = d_hi * a / var * (y - (s_hi + d_hi / 2.0) * a);
                t_down = -d_lo * a / var * (y - (s_lo - d_lo / 2.0) * a);
                translation = true;
            }
            let he = c.he[i];
            let heading = hvar > 0.0 && hd_hi > 0.0 && hd_lo > 0.0 && he != 0.0 && c.ht_s > 0.0;
            if translation {
                step(&mut self.seq[i], t_up, t_down);
            }
            // The joint statistic: the least any bias of the grid leaves (NaN sticks).
            let (a, cell) = (he.abs(), BIAS_CELL * bias_rad);
            let mut joint = f64::INFINITY;
            for (s, f) in self.seq_joint[i].iter_mut().zip(BIAS_GRID) {
                let (mut h_up, mut h_down) = (0.0, 0.0);
                if heading {
                    let y = (c.hr + mid_rad + f * bias_rad) * he.signum();
                    h_up = hd_hi * a / hvar * (y - cell - (hs_hi + hd_hi / 2.0) * a);
                    h_down = -hd_lo * a / hvar * (y + cell - (hs_lo - hd_lo / 2.0) * a);
                }
                if translation || heading {
                    step(s, t_up + h_up, t_down + h_down);
                }
                let v = s.0.max(s.1);
                joint = if joint.is_nan() || s.0.is_nan() || s.1.is_nan() {
                    f64::NAN
                } else {
                    joint.min(v)
                };
            }
            // The joint statistic only adds evidence: the translation's alone still decides
            // when the heading channel has none (or an unsettled bias leaves it none).
            let (tu, td) = self.seq[i];
            let stat = if joint.is_nan() || tu.is_nan() || td.is_nan() {
                f64::NAN
            } else {
                tu.max(td).max(joint)
            };
            let est = &mut self.estimates[i];
            est.seq = stat;
            est.seq_fired = !(stat <= self.seq_threshold);
            est.seq_translation_fired =
                !(tu.max(td) <= self.seq_threshold) || tu.is_nan() || td.is_nan();
        }
    }

    fn evaluate(&mut self) {
        let m = self.chunks.len();
        let min_chunks = (self.chunks.capacity() / 2).max(3);
        let (s_lo, s_hi) = (s_of_eps(-self.margin), s_of_eps(self.margin));
        for i in 0..self.n {
            let (mut see, mut sre, mut srr) = (0.0, 0.0, 0.0);
            for c in self.chunks.iter() {
                see += c.e[i] * c.e[i];
                sre += c.r[i] * c.e[i];
                srr += c.r[i] * c.r[i];
            }
            // Too few chunks make the scatter (and so the standard error) meaningless.
            if m < min_chunks || see <= 0.0 || see.is_nan() {
                self.estimates[i] = WheelEstimate::NONE;
                continue;
            }
            // Below the travel floor the window test gives no verdict, but the estimate is kept
            // (unevaluated) for the isolation when the sequential test fires on this wheel.
            let evaluated = see.sqrt() >= self.min_travel_m;
            let s = sre / see;
            let var = ((srr - s * sre) / (m - 1) as f64).max(0.0);
            let se = (var / see).sqrt();
            let excess = (s - s_hi).max(s_lo - s);
            let z_excess = if se > 0.0 {
                excess / se
            } else if excess > 0.0 {
                f64::INFINITY
            } else {
                f64::NEG_INFINITY
            };
            self.estimates[i] = WheelEstimate {
                evaluated,
                scale_error: eps_of_s(s),
                ci_low: eps_of_s(s - CI_Z * se),
                ci_high: eps_of_s(s + CI_Z * se),
                z_excess,
                // NaN (absurd sums) is a fault, never a pass.
                fired: evaluated && !(z_excess <= self.z),
                seq: 0.0,
                seq_fired: false,
                seq_translation_fired: false,
            };
        }
    }

    /// The heading channel's window on wheel `i` (`None`: the channel is off).
    pub fn channel_window(&self, i: usize) -> Option<ChannelWindow<'_>> {
        (i < self.n && self.heading.noise_rad > 0.0).then_some(ChannelWindow {
            space: self,
            wheel: i,
        })
    }

    /// The encoders' consistency over the window (`None`: off).
    pub fn consistency_window(&self) -> Option<ConsistencyWindow<'_>> {
        (self.consistency.noise_m > 0.0).then_some(ConsistencyWindow { space: self })
    }

    /// The reported probability that the worst wheel is still inside the margin.
    pub fn probability(&self) -> f64 {
        let worst = self.estimates[..self.n]
            .iter()
            .filter(|e| e.evaluated)
            .map(|e| e.z_excess)
            .fold(
                f64::NEG_INFINITY,
                |a, b| if b.is_nan() || b > a { b } else { a },
            );
        if worst.is_nan() {
            0.0
        } else {
            upper_tail(worst)
        }
    }

    /// True when any wheel's estimate is a fault.
    pub fn fired(&self) -> bool {
        self.estimates[..self.n].iter().any(|e| e.fired)
    }

    /// True when the sequential test fired for any wheel.
    pub fn seq_fired(&self) -> bool {
        self.estimates[..self.n].iter().any(|e| e.seq_fired)
    }

    /// The sequential test's "probability of normal": `exp(−max S)`, the likelihood ratio's
    /// bound (0 for NaN).
    pub fn seq_probability(&self) -> f64 {
        let worst = self.estimates[..self.n]
            .iter()
            .map(|e| e.seq)
            .fold(0.0, |a: f64, b| if b.is_nan() || b > a { b } else { a });
        if worst.is_nan() {
            0.0
        } else {
            (-worst).exp()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det() -> WheelSpace {
        let cfg = crate::testing::detectors();
        WheelSpace::new(4, &cfg)
    }

    #[test]
    fn scaled_wheel_is_estimated_and_named() {
        let mut w = det();
        // 10 Hz, travel alternating in direction; wheel 2 reports 0.8·d.
        for k in 0..200 {
            let d = if (k / 30) % 2 == 0 { 0.05 } else { -0.05 };
            let mut travel = [d; MAX_WHEELS];
            travel[2] = 0.8 * d + 0.001 * ((k * 7919 % 13) as f64 - 6.0) / 6.0;
            w.update(100_000_000, &travel, &[d; MAX_WHEELS], None);
        }
        let e = w.estimates();
        assert!(
            e[2].fired && (e[2].scale_error + 0.2).abs() < 0.01,
            "{:?}",
            e[2]
        );
        assert!(e[2].ci_low < -0.19 && e[2].ci_high > -0.21);
        for i in [0, 1, 3] {
            assert!(
                !e[i].fired && e[i].scale_error.abs() < 1e-9,
                "{i}: {:?}",
                e[i]
            );
        }
        assert!(w.probability() < 1e-6);
    }

    #[test]
    fn standing_still_gives_no_verdict_and_stuck_robot_fires_everywhere() {
        let mut w = det();
        for _ in 0..100 {
            w.update(100_000_000, &[0.0; MAX_WHEELS], &[0.0; MAX_WHEELS], None);
        }
        assert!(w.estimates().iter().all(|e| !e.evaluated) && w.probability() == 1.0);
        for _ in 0..50 {
            w.update(100_000_000, &[0.05; MAX_WHEELS], &[0.0; MAX_WHEELS], None);
        }
        assert!(w
            .estimates()
            .iter()
            .all(|e| e.fired && e.scale_error == f64::INFINITY));
    }

    /// Chunks of alternating direction (the body-frame bias of a scaled wheel changes sign),
    /// `noise` of pseudo-random residual per chunk; wheel 1 reports (1 + ε)·d from chunk `onset`.
    fn alternating(w: &mut WheelSpace, chunks: usize, onset: usize, eps: f64) -> Option<usize> {
        let mut fired_at = None;
        for c in 0..chunks {
            let d = if (c / 3) % 2 == 0 { 0.3 } else { -0.3 };
            let noise = 0.02 * (((c * 7919) % 17) as f64 - 8.0) / 8.0;
            let mut travel = [d; MAX_WHEELS];
            if c >= onset {
                travel[1] = (1.0 + eps) * d;
            }
            let mut implied = [d; MAX_WHEELS];
            implied[1] += noise;
            // One chunk = ten intervals of 0.1 s.
            for _ in 0..10 {
                let t = travel.map(|v| v / 10.0);
                let i = implied.map(|v| v / 10.0);
                w.update(100_000_000, &t, &i, None);
            }
            if fired_at.is_none() && w.seq_fired() {
                fired_at = Some(c);
            }
        }
        fired_at
    }

    #[test]
    fn the_sequential_test_is_sign_invariant_and_quiet_in_normal_driving() {
        // Normal: the statistic stays at or near 0 however long it runs.
        let mut w = det();
        assert_eq!(alternating(&mut w, 2000, usize::MAX, 0.0), None);
        assert!(
            w.estimates().iter().all(|e| e.seq < 1.0),
            "{:?}",
            w.estimates()
        );
        // A scale error beyond the margin on a robot that keeps reversing: found, on that wheel.
        let mut w = det();
        let at = alternating(&mut w, 400, 20, -0.2).expect("ε = −0.2 found");
        assert!(at > 20 && at < 80, "{at}");
        let e = w.estimates();
        assert!(
            e[1].seq_fired && !e[0].seq_fired && !e[2].seq_fired,
            "{e:?}"
        );
        // Short of the midpoint between seq_margin and seq_min_eps: never accumulates.
        let mut w = det();
        assert_eq!(alternating(&mut w, 2000, 20, -0.03), None);
    }

    #[test]
    fn the_sequential_delay_does_not_grow_with_the_history_before_the_fault() {
        let delay = |history: usize| {
            let mut w = det();
            alternating(&mut w, history + 400, history, -0.2).map(|c| c - history)
        };
        let short = delay(20).expect("found after 20 chunks");
        let long = delay(3600).expect("found after an hour");
        assert!(long.abs_diff(short) <= 2, "{short} vs {long}");
    }

    /// Chunks of 10 intervals where every wheel travels 0.02 m per interval, alternating forward
    /// and back every `flip` chunks (0: always forward), the heading channel on; wheel 1 reads
    /// (1+eps) of its travel in the encoders' heading only (its translation residual stays 0), and
    /// the gyro's estimate is off by `bias` (rad/s), told to be within `band`. Returns the first
    /// chunk the sequential test fired on wheel 1, and whether the translation alone fired.
    fn heading_only(eps: f64, band: f64, bias: f64, flip: usize) -> Option<(usize, bool)> {
        let mut w = det();
        let c = [-0.5, 0.5, -0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
        w.set_heading(HeadingChannel {
            yaw_per_m: c,
            ratio: 1.0,
            noise_rad: 0.003,
            margin: 0.03,
        });
        for chunk in 0..200 {
            let sign = if flip == 0 || (chunk / flip) % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            for _ in 0..10 {
                let t = [0.02 * sign; MAX_WHEELS];
                // The body's true turn is 0 (the wheels' shares cancel); the faulty wheel's extra
                // travel turns the encoders' estimate by c₁·eps·t.
                let enc = c[1] * eps * t[1];
                w.update(
                    100_000_000,
                    &t,
                    &t,
                    Some(HeadingSample {
                        encoder_rad: enc,
                        localization_rad: 0.0,
                        gyro_rad: bias * 0.1,
                        bias_error_rad_s: (-band, band),
                    }),
                );
            }
            let e = w.estimates()[1];
            if e.seq_fired {
                return Some((chunk, e.seq_translation_fired));
            }
        }
        None
    }

    #[test]
    fn the_heading_channel_adds_evidence_and_an_unknown_bias_takes_it_away() {
        // Consistent sources never fire, nor does any bias error within the band, driving back
        // and forth or always forward.
        assert_eq!(heading_only(0.0, 0.0, 0.0, 5), None);
        for bias in [-0.02, -0.013, -0.004, 0.007, 0.0165, 0.02] {
            for flip in [0, 1, 3, 5] {
                assert_eq!(heading_only(0.0, 0.02, bias, flip), None, "{bias} {flip}");
            }
        }
        // A 10 % wheel error the translation cannot see yet is found through the heading alone.
        let (chunk, translation) =
            heading_only(-0.1, 0.0, 0.0, 5).expect("found through the heading");
        assert!(!translation && chunk < 20, "{chunk} {translation}");
        // Driving back and forth, a constant bias cannot explain it: found whatever the bias
        // within a band as large as the fault's own turn per chunk (0.01 rad).
        for bias in [-0.01, -0.004, 0.0, 0.0075, 0.01] {
            assert!(heading_only(-0.1, 0.01, bias, 5).is_some(), "{bias}");
        }
        // Always forward, a bias within the band explains the fault's turn: the channel says
        // nothing.
        assert_eq!(heading_only(-0.1, 0.02, 0.0, 0), None);
    }

    #[test]
    fn absurd_sums_fire_the_sequential_test() {
        let mut w = det();
        let mut t = [0.05; MAX_WHEELS];
        t[0] = f64::NAN;
        for _ in 0..10 {
            w.update(100_000_000, &t, &[0.05; MAX_WHEELS], None);
        }
        assert!(w.estimates()[0].seq_fired && w.seq_probability() == 0.0);
    }
}
