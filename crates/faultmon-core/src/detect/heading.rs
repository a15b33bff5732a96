//! The third source: the heading change over each pose interval from the encoders, from the
//! localization and from the gyro, compared pairwise — and, when a fault fires, which source is
//! the odd one out.
//!
//! # The statistic
//! Per interval `[t0, t1]` (Δt long): `g = scale·∫ω dt − b̂·Δt`, and the three residuals
//! `r = [enc − g, loc − g, enc − loc]` (wrapped), each into its own two-sided CUSUM with its own
//! allowance μ± and threshold h (tuned from normal driving by `faultmon-lab tune`, like the body-space
//! CUSUM). A pair's *score* is `max(S⁺, S⁻)/h`: 0 with no evidence of disagreement, 1 at the
//! alarm. The test fires when any pair's score passes 1.
//!
//! # The bias, and how well it is known
//! `b̂` starts from `imu.gyro_bias_rad_s` and is estimated online: while every wheel stands still
//! the gyro's reading is its bias (a Kalman filter of the reading with the gyro's noise density,
//! its memory at most `bias_tau_still_s`); while driving, slowly, from the encoder–gyro residual
//! (`bias_tau_moving_s`, minutes: a scaled wheel must not be learnt as a bias before it is
//! detected). It stays within ±`bias_limit_rad_s`, is not adapted on an interval that warns, and
//! is frozen from the first fault until a reset. A reset keeps it (it is a calibration, not
//! evidence).
//!
//! A MEMS gyro's bias differs at every power-up and with temperature, so the tuned value is only
//! where the estimate starts: its variance `σ_b²` starts at `gyro_bias_std_rad_s²` and follows
//! the gain actually applied (`P ← (1−k)²P + k²R`, exact for the filter as it runs, whatever its
//! gain): `R` is the gyro's noise standing still, and while driving the encoder–gyro pair's
//! measured noise (`sum_std²` over the window). The bias is *settled* once three standard
//! deviations of it move neither gyro pair's window sum by more than one standard deviation of
//! normal driving; the time from the first gyro interval to that is reported.
//!
//! # Attribution
//! A source that goes wrong by δ moves the two pairs it is part of by ±δ and leaves the third
//! alone: encoders (δ, 0, δ), localization (0, δ, −δ), gyro (−δ, −δ, 0) in the order
//! (encoders−gyro, localization−gyro, encoders−localization). The third is the difference of the
//! first two, so the evidence is a point in a plane: each pair's sum over the last `window_s`, in
//! standard deviations of normal driving (`z`, from the window's `sum_std`). Each source's fault
//! is a line through the origin of that plane — encoders along the first axis, localization along
//! the second, the gyro along the diagonal the two noises give — and the source named is the line
//! the point lies nearest to (the smallest χ² left after fitting δ), when the fit explains at
//! least `attribution_z`² (the fault is in the heading at all) and the runner-up line is at least
//! `attribution_margin`² further. Normalizing by each pair's own noise, not by its alarm
//! threshold, is what makes the pairs comparable; and a fault that has only just begun, seen in
//! the quiet pair but not yet in the noisy one, fits two lines equally and stays ambiguous until
//! the evidence separates them.
//! A bias error moves the point along the gyro's line, so before a source is named the fit is
//! repeated with the gyro's sums shifted by every bias within three standard deviations of the
//! estimate: when any of them would name another source or none, the attribution is
//! "ambiguous, gyro bias not settled" — never a source that rests on a bias the test does not yet
//! know (an unsettled bias would otherwise blame the gyro for a wheel).
//! While the pairs name no source, a wheel whose sequential statistic fired is read from the
//! wheel test's heading channel instead: over its chunks, the encoders–gyro residual is fitted as
//! that wheel's share of the heading (`a·h`) and as any gyro error (`b·g + β₁·t`, scale and bias
//! step free), each from an onset anywhere in the window and with a bias within the band; the
//! encoders are named when the wheel's fit is better by `attribution_margin`² for every bias in
//! the band and the localization–gyro pair is quiet. A mecanum wheel's share changes sign with
//! the direction of travel and does not follow the turn, so a few chunks separate the two, where
//! the pairs' plain sums cancel.
//! When no pair disagrees (and neither the heading CUSUMs nor the body-space θ test fired) the
//! fault is in translation only. One wheel's scale error cannot be: on every base faultmon models
//! a wheel's error turns the body too (on the RB-Kairos 2.2 rad per metre of error along x, on a
//! differential base 1/half-width), so its heading evidence would show before or with the
//! translation's. A translation-only fault is the localization's (a jump, a drift) — unless the
//! wheel test itself has named a wheel. Before all of this: an interval whose x or y residual is
//! beyond `jump_z` standard deviations is a jump no wheel can make (a collision at full speed
//! stays far below it), the localization's, decided at once. Otherwise the attribution is
//! ambiguous, with the reason.

use super::cusum::{Cusum, CusumDim};
use super::wheel::{ChannelChunk, ChannelWindow};
use super::window::WindowTest;
use crate::align::Observation;
use crate::params::HeadingParams;
use crate::se2::wrap_angle;
use faultmon_contract::ambiguous;
use faultmon_contract::cause::{
    SOURCE_AMBIGUOUS, SOURCE_ENCODERS, SOURCE_IMU, SOURCE_LOCALIZATION,
};

/// Which source a fault is attributed to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attribution {
    /// The encoders disagree with the gyro and the localization.
    Encoders,
    /// The localization disagrees with the encoders and the gyro.
    Localization,
    /// The gyro disagrees with the encoders and the localization.
    Imu,
    /// No source stands out; the value is an `ambiguous` reason of the contract.
    Ambiguous(u32),
}

impl Attribution {
    /// The cause bit of the safety state.
    pub fn bit(self) -> u32 {
        match self {
            Attribution::Encoders => SOURCE_ENCODERS,
            Attribution::Localization => SOURCE_LOCALIZATION,
            Attribution::Imu => SOURCE_IMU,
            Attribution::Ambiguous(_) => SOURCE_AMBIGUOUS,
        }
    }

    /// The reason of an ambiguous attribution (`ambiguous::NONE` otherwise).
    pub fn reason(self) -> u32 {
        match self {
            Attribution::Ambiguous(r) => r,
            _ => ambiguous::NONE,
        }
    }

    /// Words for the log.
    pub fn describe(self) -> &'static str {
        match self {
            Attribution::Encoders => {
                "encoders (they disagree with the gyro and the localization, which agree)"
            }
            Attribution::Localization => {
                "localization (it disagrees with the encoders and the gyro, which agree)"
            }
            Attribution::Imu => "imu (the gyro disagrees with the encoders and the localization)",
            Attribution::Ambiguous(r) => ambiguous::name(r),
        }
    }
}

/// The heading test's evaluation of one interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeadingEval {
    /// The gyro covered this interval (otherwise the statistics are the previous interval's).
    pub with_gyro: bool,
    /// The gyro's heading change, scaled and bias-corrected (rad; NaN without the gyro).
    pub gyro_rad: f64,
    /// The pairwise residuals (rad): encoders−gyro, localization−gyro, encoders−localization.
    pub residual: [f64; 3],
    /// The pairwise CUSUMs.
    pub cusum: [CusumDim; 3],
    /// `max(S⁺, S⁻)/h` per pair.
    pub score: [f64; 3],
    /// Each pair's window sum in standard deviations of normal driving (what attribution reads).
    pub z: [f64; 3],
    /// A pair passed its threshold (or a sum is NaN).
    pub fired: bool,
    /// The bias estimate used (rad/s).
    pub bias_rad_s: f64,
    /// Its standard deviation (rad/s).
    pub bias_std_rad_s: f64,
}

impl HeadingEval {
    /// Before any gyro evidence.
    pub const IDLE: HeadingEval = HeadingEval {
        with_gyro: false,
        gyro_rad: f64::NAN,
        residual: [0.0; 3],
        cusum: [CusumDim {
            upper: 0.0,
            lower: 0.0,
            score: 1.0,
            fired: false,
        }; 3],
        score: [0.0; 3],
        z: [0.0; 3],
        fired: false,
        bias_rad_s: 0.0,
        bias_std_rad_s: 0.0,
    };
}

/// The bias band the attribution must hold across, in standard deviations of the estimate.
pub const BIAS_SIGMAS: f64 = 3.0;

/// How long the localization's word on the bias is remembered (s): long enough to average its
/// heading noise, short enough to follow the bias with temperature.
pub const LOC_BIAS_TAU_S: f64 = 60.0;

/// Shifts of the gyro's sums the attribution is repeated at, as fractions of the band.
const BIAS_SHIFTS: [f64; 8] = [-1.0, -0.75, -0.5, -0.25, 0.25, 0.5, 0.75, 1.0];

/// What the attribution needs from the other detectors.
#[derive(Clone, Copy, Debug)]
pub struct BodyEvidence<'a> {
    /// The largest |x or y residual| of the interval in single-interval standard deviations.
    pub translation_z: f64,
    /// The wheel test itself fired, naming a wheel.
    pub single_wheel: bool,
    /// The fault is in the heading too: a heading pair's CUSUM or the body-space θ test fired.
    /// Then weak window sums mean "not yet", never "translation only".
    pub in_heading: bool,
    /// The wheel test's sequential statistic fired on a wheel: the heading channel's window there,
    /// which a wheel's fault moves long before the pairs' window sums show it (those are plain
    /// sums, and a mecanum wheel's share of the heading changes sign with the direction of
    /// travel).
    pub channel: Option<ChannelWindow<'a>>,
}

/// State of the heading test; fixed-size.
#[derive(Clone, Debug)]
pub struct HeadingTest {
    p: HeadingParams,
    cusum: Cusum,
    window: WindowTest,
    bias: f64,
    /// The variance of `bias` (rad²/s²).
    bias_var: f64,
    /// What the localization says of the bias, for the wheel test's heading channel: the
    /// localization–gyro residual's sums, `Σ(b̂·Δt − r_lg)` and `ΣΔt` (s), forgetting with
    /// [`LOC_BIAS_TAU_S`].
    loc_bias: (f64, f64),
    /// The end of the first interval with the gyro, and how long after it the bias settled
    /// (observation time, ns).
    first_gyro_ns: Option<u64>,
    settled_after_ns: Option<u64>,
    frozen: bool,
    with_gyro_since_reset: u64,
    last: HeadingEval,
    /// The attribution of the fault since the last reset: ambiguous until one source has been
    /// named on `attribution_persist` fault verdicts in a row, then that source until a reset.
    settled: Option<Attribution>,
    streak: (Option<Attribution>, u32),
}

impl HeadingTest {
    /// A test with no evidence, the bias at its initial value.
    pub fn new(p: &HeadingParams) -> HeadingTest {
        HeadingTest {
            cusum: Cusum::with(
                p.mu_minus,
                p.mu_plus,
                p.cusum_threshold,
                p.cusum_reference_ns,
            ),
            window: window_of(p),
            bias: p
                .initial_bias_rad_s
                .clamp(-p.bias_limit_rad_s, p.bias_limit_rad_s),
            bias_var: p.initial_bias_std_rad_s * p.initial_bias_std_rad_s,
            loc_bias: (0.0, 0.0),
            first_gyro_ns: None,
            settled_after_ns: None,
            frozen: false,
            with_gyro_since_reset: 0,
            settled: None,
            streak: (None, 0),
            last: HeadingEval {
                bias_rad_s: p.initial_bias_rad_s,
                bias_std_rad_s: p.initial_bias_std_rad_s,
                ..HeadingEval::IDLE
            },
            p: p.clone(),
        }
    }

    /// New parameters (a reload): the sums and the bias estimate are kept.
    pub fn set_params(&mut self, p: &HeadingParams) {
        self.cusum.set(
            p.mu_minus,
            p.mu_plus,
            p.cusum_threshold,
            p.cusum_reference_ns,
        );
        let w = window_of(p);
        self.window.set_params_from(&w);
        self.bias = self.bias.clamp(-p.bias_limit_rad_s, p.bias_limit_rad_s);
        self.p = p.clone();
    }

    /// Clears the evidence and unfreezes the bias (which is kept).
    pub fn reset(&mut self) {
        self.cusum.reset();
        self.window.reset();
        self.frozen = false;
        self.with_gyro_since_reset = 0;
        self.settled = None;
        self.streak = (None, 0);
        self.last = HeadingEval {
            bias_rad_s: self.bias,
            bias_std_rad_s: self.bias_std(),
            ..HeadingEval::IDLE
        };
    }

    /// The bias estimate (rad/s).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// The standard deviation of the bias estimate (rad/s).
    pub fn bias_std(&self) -> f64 {
        self.bias_var.sqrt()
    }

    /// [`BIAS_SIGMAS`] standard deviations of the bias (rad/s): the band a bias error may still
    /// be within.
    pub fn bias_band_rad_s(&self) -> f64 {
        BIAS_SIGMAS * self.bias_std()
    }

    /// The interval the bias error (the true bias less the estimate) may still be in (rad/s), for
    /// the wheel test's heading channel: the band, narrowed to what the localization–gyro
    /// residual has said of the bias over the last minute or so, three standard deviations of
    /// that (never narrower than one `sum_std` over the window: the localization's own heading
    /// mismatch). The localization's heading is independent of the wheels, so a wheel's fault
    /// cannot move it; when the two disagree outright the band alone is used.
    pub fn bias_error_interval(&self) -> (f64, f64) {
        let band = self.bias_band_rad_s();
        let (num, den) = self.loc_bias;
        let w = self.p.window_ns as f64 * 1e-9;
        if !(den > 0.0 && w > 0.0) {
            return (-band, band);
        }
        let s = self.p.window_sum_std[1];
        // The residual's noise density (rad²/s) over ΣΔt: a conservative variance with forgetting.
        let half =
            (BIAS_SIGMAS * (s * s / w / den).sqrt()).max(s.min(self.p.window_sum_std[0]) / w);
        let centre = num / den - self.bias;
        let (lo, hi) = ((centre - half).max(-band), (centre + half).min(band));
        if lo <= hi && lo.is_finite() && hi.is_finite() {
            (lo, hi)
        } else {
            (-band, band)
        }
    }

    /// How far a bias error at the edge of the band moves a gyro pair's window sum (rad).
    fn bias_band_rad(&self) -> f64 {
        self.bias_band_rad_s() * self.p.window_ns as f64 * 1e-9
    }

    /// The bias is known well enough that its uncertainty moves neither gyro pair's window sum by
    /// more than one standard deviation of normal driving.
    pub fn bias_settled(&self) -> bool {
        bias_settled_at(&self.p, self.bias_std())
    }

    /// Seconds from the first interval with the gyro until the bias first settled (`None`: not
    /// yet).
    pub fn bias_settled_after_s(&self) -> Option<f64> {
        self.settled_after_ns.map(|ns| ns as f64 * 1e-9)
    }

    /// The bias is frozen (a fault since the last reset).
    pub fn frozen(&self) -> bool {
        self.frozen
    }

    /// The gyro's relative scale in force.
    pub fn scale(&self) -> f64 {
        self.p.gyro_scale
    }

    /// The newest evaluation.
    pub fn last(&self) -> &HeadingEval {
        &self.last
    }

    /// Evaluates one interval; `gyro` is ∫ω dt over it, `None` when the gyro did not cover it
    /// (the statistics then stay as they are).
    pub fn update(&mut self, o: &Observation, gyro: Option<f64>) -> HeadingEval {
        let Some(integral) = gyro else {
            self.last.with_gyro = false;
            self.last.gyro_rad = f64::NAN;
            return self.last;
        };
        let dt = (o.t1_ns - o.t0_ns) as f64 * 1e-9;
        let g = self.p.gyro_scale * integral - self.bias * dt;
        let (enc, loc) = (o.encoder.theta, o.localization.theta);
        let residual = [
            wrap_angle(enc - g),
            wrap_angle(loc - g),
            wrap_angle(enc - loc),
        ];
        let cusum = self.cusum.update(&residual, o.t1_ns - o.t0_ns);
        let win = self.window.update(o.t1_ns, &residual);
        let z = [0, 1, 2].map(|k| {
            let mid = 0.5 * (self.p.mu_minus[k] + self.p.mu_plus[k]);
            (win[k].sum - f64::from(win[k].n) * mid) / self.p.window_sum_std[k]
        });
        let h = self.p.cusum_threshold;
        let score = [0, 1, 2].map(|k| {
            let s = cusum[k].upper.max(cusum[k].lower) / h[k];
            if s.is_nan() {
                f64::INFINITY
            } else {
                s
            }
        });
        self.with_gyro_since_reset += 1;
        let first = *self.first_gyro_ns.get_or_insert(o.t1_ns);
        if self.settled_after_ns.is_none() && self.bias_settled() {
            self.settled_after_ns = Some(o.t1_ns.saturating_sub(first));
        }
        self.last = HeadingEval {
            with_gyro: true,
            gyro_rad: g,
            residual,
            cusum,
            score,
            z,
            fired: cusum.iter().any(|c| c.fired),
            bias_rad_s: self.bias,
            bias_std_rad_s: self.bias_std(),
        };
        self.last
    }

    /// Adapts the bias after an evaluation: `quiet` is false when the interval warned or faulted;
    /// a fault freezes the estimate until a reset.
    pub fn adapt(&mut self, o: &Observation, fault: bool, quiet: bool) {
        if fault {
            self.frozen = true;
        }
        if self.frozen || !quiet || !self.last.with_gyro {
            return;
        }
        let dt = (o.t1_ns - o.t0_ns) as f64 * 1e-9;
        let n = o.wheel_count;
        let still = o.wheel_travel_m[..n]
            .iter()
            .all(|d| d.abs() < self.p.still_travel_m);
        let dt = dt.max(1e-9);
        let forget = 1.0 - (dt / LOC_BIAS_TAU_S).min(1.0);
        let (num, den) = self.loc_bias;
        let next = (
            num * forget + self.bias * dt - self.last.residual[1],
            den * forget + dt,
        );
        if next.0.is_finite() && next.1.is_finite() {
            self.loc_bias = next;
        }
        let floor = |tau_ns: u64| (dt / (tau_ns as f64 * 1e-9)).min(1.0);
        let (k, r, err) = if still {
            // Standing still: whatever the gyro reads is bias (g already has b̂ removed); its
            // rate averaged over Δt has the variance density²/Δt.
            let r = self.p.noise_density * self.p.noise_density / dt;
            let kalman = self.bias_var / (self.bias_var + r);
            let k = kalman.max(floor(self.p.bias_tau_still_ns));
            (k, r, self.last.gyro_rad)
        } else {
            // Driving: the encoder–gyro residual is −(b − b̂)·Δt plus noise whose sum over the
            // window has the standard deviation sum_std[0].
            let w = (self.p.window_ns as f64 * 1e-9).max(dt);
            let s = self.p.window_sum_std[0];
            let r = s * s / (w * dt);
            (floor(self.p.bias_tau_moving_ns), r, -self.last.residual[0])
        };
        let step = k * err / dt;
        let var = (1.0 - k) * (1.0 - k) * self.bias_var + k * k * r;
        if step.is_finite() && var.is_finite() {
            let lim = self.p.bias_limit_rad_s;
            self.bias = (self.bias + step).clamp(-lim, lim);
            self.bias_var = var;
        }
    }

    /// The attribution of the fault as it stands after one more fault verdict: the first
    /// verdict's reading when nothing is settled, and the source once it has been read on
    /// `attribution_persist` fault verdicts in a row (a single interval's noise must not name a
    /// source); settled, it holds until a reset.
    pub fn settle(&mut self, body: &BodyEvidence<'_>) -> Attribution {
        if let Some(s @ (Attribution::Encoders | Attribution::Localization | Attribution::Imu)) =
            self.settled
        {
            return s;
        }
        let now = self.attribute(body);
        if now == Attribution::Localization && body.translation_z > self.p.jump_z {
            // A jump no wheel can make is decisive in one interval; what follows it (the wheel
            // test reading the jump as a scale error) must not overrule it.
            self.settled = Some(now);
            return now;
        }
        let definite = !matches!(now, Attribution::Ambiguous(_));
        self.streak = match self.streak {
            (Some(a), k) if a == now && definite => (Some(a), k + 1),
            _ if definite => (Some(now), 1),
            _ => (None, 0),
        };
        if definite && self.streak.1 >= self.p.attribution_persist {
            self.settled = Some(now);
            return now;
        }
        // Not settled: the first reading, or (when it was definite but did not persist) why not.
        let shown = match self.settled {
            Some(a) => a,
            None if definite => Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT),
            None => now,
        };
        self.settled = Some(shown);
        shown
    }

    /// The source to blame for a fault from this interval's evidence alone: the pairwise window
    /// sums and the body evidence — and, while those name no source, the wheel test's heading
    /// channel.
    pub fn attribute(&self, body: &BodyEvidence<'_>) -> Attribution {
        let pairs = self.attribute_by_pairs(body);
        let undecided = matches!(
            pairs,
            Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT | ambiguous::BIAS_NOT_SETTLED)
        );
        match body.channel {
            Some(w) if undecided && self.channel_names_encoders(w.chunks()) => {
                Attribution::Encoders
            }
            _ => pairs,
        }
    }

    /// The channel's window names the encoders: the wheel's share explains the encoders–gyro
    /// residual by itself (by `attribution_z`), and one scale error of the wheel explains that
    /// residual and the wheel's translation residual together better (by `attribution_margin`, in
    /// χ²) than any gyro error can — a scale error and a bias step at any chunk, both fitted
    /// freely, the translation left as it is — for every bias within the band; and the
    /// localization–gyro pair's window sum is within `attribution_z` (a gyro error that moves the
    /// encoders–gyro residual moves it too).
    /// Either fault may have begun at any chunk of the window; a fault seen in one chunk only fits
    /// both alike and names nothing.
    fn channel_names_encoders(&self, chunks: impl Iterator<Item = ChannelChunk> + Clone) -> bool {
        if !(self.last.z[1].abs() < self.p.attribution_z) {
            return false;
        }
        let agree = self.p.attribution_z * self.p.attribution_z;
        let margin = self.p.attribution_margin * self.p.attribution_margin;
        let band = self.bias_band_rad_s() / self.p.wheel_heading_noise_rad.max(1e-12);
        let Some(fit) = channel_fit(chunks, band) else {
            return false;
        };
        // The best of `onsets` onsets is a look-elsewhere: both bars are raised by 2·ln(onsets)
        // in χ² (Bonferroni), so noise alone names a wheel no more often than at one onset.
        let look = 2.0 * (fit.onsets as f64).ln();
        fit.gyro
            .iter()
            .zip(fit.wheel)
            .all(|(&gyro, (wheel, along))| along >= agree + look && gyro - wheel >= margin + look)
    }

    /// [`attribute`](Self::attribute) from the pairs' window sums alone.
    fn attribute_by_pairs(&self, body: &BodyEvidence<'_>) -> Attribution {
        if self.with_gyro_since_reset == 0 {
            return Attribution::Ambiguous(ambiguous::NO_GYRO);
        }
        if body.translation_z > self.p.jump_z {
            // No wheel moves the robot that far in one interval: whatever the heading says.
            return Attribution::Localization;
        }
        let [ze, zl, _] = self.last.z;
        if !(ze.is_finite() && zl.is_finite()) {
            return Attribution::Ambiguous(ambiguous::ALL_DISAGREE);
        }
        let chi0 = ze * ze + zl * zl;
        let agree = self.p.attribution_z * self.p.attribution_z;
        if chi0 < agree && (body.in_heading || self.last.fired) {
            return Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT);
        }
        if chi0 < agree {
            // Translation only: the gyro agrees with both on the heading (a bias error would
            // make both gyro pairs disagree, so this does not rest on the bias).
            return if body.single_wheel {
                Attribution::Encoders
            } else {
                Attribution::Localization
            };
        }
        let named = self.nearest_line(ze, zl);
        if matches!(named, Attribution::Ambiguous(_)) {
            return named;
        }
        // A bias error β moves both gyro pairs' sums by −β·window: the source must be the same
        // for every bias in the band, else it rests on a bias not yet known.
        let s = &self.p.window_sum_std;
        let band = self.bias_band_rad();
        let holds = BIAS_SHIFTS
            .iter()
            .all(|f| self.nearest_line(ze + f * band / s[0], zl + f * band / s[1]) == named);
        if holds {
            named
        } else if self.bias_settled() {
            // The bias is known to within the pairs' own noise: the point is at a margin.
            Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT)
        } else {
            Attribution::Ambiguous(ambiguous::BIAS_NOT_SETTLED)
        }
    }

    /// The source whose line through the origin of the (z_eg, z_lg) plane the point lies nearest
    /// to, when the fit explains the disagreement and beats the runner-up by the margin.
    fn nearest_line(&self, ze: f64, zl: f64) -> Attribution {
        let chi0 = ze * ze + zl * zl;
        let agree = self.p.attribution_z * self.p.attribution_z;
        if chi0 < agree {
            return Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT);
        }
        // Each source's line in the plane of (z_eg, z_lg): a gyro error δ moves both sums by δ,
        // that is by δ/σ in z.
        let s = &self.p.window_sum_std;
        let lines = [
            (Attribution::Encoders, (1.0, 0.0)),
            (Attribution::Localization, (0.0, 1.0)),
            (Attribution::Imu, (1.0 / s[0], 1.0 / s[1])),
        ];
        let mut fit = lines.map(|(a, (ux, uy))| {
            let along = (ux * ze + uy * zl) / (ux * ux + uy * uy).sqrt();
            (a, chi0 - along * along)
        });
        fit.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, second) = (fit[0], fit[1]);
        let margin = self.p.attribution_margin * self.p.attribution_margin;
        if chi0 - best.1 >= agree && second.1 - best.1 >= margin {
            best.0
        } else if best.1 >= agree {
            Attribution::Ambiguous(ambiguous::ALL_DISAGREE)
        } else {
            Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT)
        }
    }
}

/// Sums over chunks of the channel, indexed by the constants below: Σr², Σr·h, Σh², Σr·g, Σg²,
/// Σg·t, Σr·t, Σt², Σh·t, and the translation's Σrt², Σrt·et, Σet².
#[derive(Clone, Copy, Default)]
struct ChannelSums([f64; 12]);

const RR: usize = 0;
const RH: usize = 1;
const HH: usize = 2;
const RG: usize = 3;
const GG: usize = 4;
const GT: usize = 5;
const RT: usize = 6;
const TT: usize = 7;
const HT: usize = 8;
const TR: usize = 9;
const TE: usize = 10;
const EE: usize = 11;

impl ChannelSums {
    fn add(&mut self, c: &ChannelChunk) {
        let terms = [
            c.r * c.r,
            c.r * c.h,
            c.h * c.h,
            c.r * c.g,
            c.g * c.g,
            c.g * c.t,
            c.r * c.t,
            c.t * c.t,
            c.h * c.t,
            c.rt * c.rt,
            c.rt * c.et,
            c.et * c.et,
        ];
        for (s, t) in self.0.iter_mut().zip(terms) {
            *s += t;
        }
    }

    fn minus(&self, o: &ChannelSums) -> ChannelSums {
        let mut d = *self;
        for (s, t) in d.0.iter_mut().zip(o.0) {
            *s -= t;
        }
        d
    }
}

impl std::ops::Index<usize> for ChannelSums {
    type Output = f64;

    fn index(&self, k: usize) -> &f64 {
        &self.0[k]
    }
}

/// The two models' fits to the channel's window, per bias shift (0 and each of
/// [`BIAS_SHIFTS`] of the band: a bias error `β` moves `r` by `β·t`, and either model may rest on
/// any bias within the band).
struct ChannelFit {
    /// The χ² left by the best gyro error `r + β·t = b·g + β₁·t·[chunk ≥ k]`, `b` and `β₁` free,
    /// the step at the best chunk `k` (from the window's first chunk on, `β₁` is a bias error of
    /// any size).
    gyro: [f64; 1 + BIAS_SHIFTS.len()],
    /// The χ² left by the best wheel error `r + β·t = a·h·[chunk ≥ k]`, `rt = a·et·[chunk ≥ k]`
    /// (one scale error, in both), and the χ² the heading's share alone explains at that `k`.
    wheel: [(f64, f64); 1 + BIAS_SHIFTS.len()],
    /// The onsets tried (the window's chunks).
    onsets: usize,
}

/// Fits both models to the window, each fault beginning at any of its chunks; `band` is the bias
/// band in the noise's units per second (`None`: no chunks).
fn channel_fit(
    chunks: impl Iterator<Item = ChannelChunk> + Clone,
    band: f64,
) -> Option<ChannelFit> {
    let mut total = ChannelSums::default();
    for c in chunks.clone() {
        total.add(&c);
    }
    let mut shifts = [0.0; 1 + BIAS_SHIFTS.len()];
    shifts[1..].copy_from_slice(&BIAS_SHIFTS);
    let mut fit = ChannelFit {
        gyro: [f64::INFINITY; 1 + BIAS_SHIFTS.len()],
        wheel: [(f64::INFINITY, 0.0); 1 + BIAS_SHIFTS.len()],
        onsets: 0,
    };
    let mut before = ChannelSums::default();
    for c in chunks {
        fit.onsets += 1;
        // The fault from this chunk on: `s` holds the sums from here to the newest.
        let s = total.minus(&before);
        for ((g, w), f) in fit.gyro.iter_mut().zip(fit.wheel.iter_mut()).zip(shifts) {
            let beta = f * band;
            let rr = total[RR] + 2.0 * beta * total[RT] + beta * beta * total[TT];
            let rg = total[RG] + beta * total[GT];
            let ru = s[RT] + beta * s[TT];
            // A gyro error leaves the translation's residual unexplained.
            *g = g.min(rr + total[TR] - explained([[total[GG], s[GT]], [s[GT], s[TT]]], [rg, ru]));
            let rh = s[RH] + beta * s[HT];
            let xx = s[HH] + s[EE];
            if s[HH] > 0.0 && xx > 0.0 {
                let joint = rh + s[TE];
                let chi = rr + total[TR] - joint * joint / xx;
                if chi < w.0 {
                    *w = (chi, rh * rh / s[HH]);
                }
            }
        }
        before.add(&c);
    }
    (fit.onsets > 0).then_some(fit)
}

/// The χ² that least squares on two regressors explains (normal matrix `a`, right-hand side
/// `b`); a regressor that adds nothing (a singular matrix) is dropped.
fn explained(a: [[f64; 2]; 2], b: [f64; 2]) -> f64 {
    let one = |k: usize| {
        if a[k][k] > 0.0 {
            b[k] * b[k] / a[k][k]
        } else {
            0.0
        }
    };
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let both = if det > 1e-9 * a[0][0] * a[1][1] {
        (a[1][1] * b[0] * b[0] - 2.0 * a[0][1] * b[0] * b[1] + a[0][0] * b[1] * b[1]) / det
    } else {
        0.0
    };
    let e = both.max(one(0)).max(one(1));
    if e.is_finite() {
        e
    } else {
        0.0
    }
}

/// Whether a bias known to within `std` (rad/s) has settled under `p`: [`BIAS_SIGMAS`] of it over
/// the window move neither gyro pair's sum by more than one `window_sum_std`.
pub fn bias_settled_at(p: &HeadingParams, std: f64) -> bool {
    let s = &p.window_sum_std;
    BIAS_SIGMAS * std * p.window_ns as f64 * 1e-9 <= s[0].min(s[1])
}

fn window_of(p: &HeadingParams) -> WindowTest {
    // Only the sums are read; the window's own P test is not used (its threshold never fires).
    WindowTest::with(
        p.window_ns,
        p.mu_minus,
        p.mu_plus,
        p.window_sum_std,
        [0.0; 3],
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::se2::Se2;

    fn obs(k: u64, enc: f64, loc: f64, travel: f64) -> Observation {
        Observation {
            t0_ns: k * 100_000_000,
            t1_ns: (k + 1) * 100_000_000,
            encoder: Se2::new(0.05, 0.0, enc),
            localization: Se2::new(0.05, 0.0, loc),
            residual: [0.0, 0.0, enc - loc],
            wheel_count: 2,
            wheel_travel_m: [travel, travel, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            wheel_implied_m: [travel; 8],
        }
    }

    fn body() -> BodyEvidence<'static> {
        BodyEvidence {
            translation_z: 0.0,
            single_wheel: false,
            in_heading: false,
            channel: None,
        }
    }

    /// Drives intervals turning at 0.3 rad/s, with the gyro, encoders and localization reading
    /// `(1+ge)`, `(1+ee)` and `(1+le)` of the truth; returns the attribution settled over the
    /// 20 intervals from the first firing on (None: it never fired).
    fn run(ee: f64, le: f64, ge: f64, gyro_bias: f64) -> Option<Attribution> {
        run_with(&settled_params(), ee, le, ge, gyro_bias)
    }

    /// The test's parameters with a bias known from the start (its std far below the band).
    fn settled_params() -> HeadingParams {
        HeadingParams {
            initial_bias_std_rad_s: 0.0001,
            ..crate::testing::heading()
        }
    }

    fn run_with(
        p: &HeadingParams,
        ee: f64,
        le: f64,
        ge: f64,
        gyro_bias: f64,
    ) -> Option<Attribution> {
        let mut t = HeadingTest::new(p);
        let mut fired_at = None;
        let mut settled = None;
        for k in 0..600 {
            let truth = 0.03 * if (k / 50) % 2 == 0 { 1.0 } else { -1.0 };
            let o = obs(k, truth * (1.0 + ee), truth * (1.0 + le), 0.05);
            let e = t.update(&o, Some(truth * (1.0 + ge) + gyro_bias * 0.1));
            if e.fired {
                fired_at.get_or_insert(k);
                settled = Some(t.settle(&body()));
            }
            if fired_at.is_some_and(|f| k >= f + 20) {
                break;
            }
            t.adapt(&o, e.fired, !e.fired);
        }
        settled
    }

    #[test]
    fn consistent_sources_never_fire_and_the_odd_one_out_is_named() {
        assert_eq!(run(0.0, 0.0, 0.0, 0.0), None);
        assert_eq!(run(0.3, 0.0, 0.0, 0.0), Some(Attribution::Encoders));
        assert_eq!(run(0.0, 0.3, 0.0, 0.0), Some(Attribution::Localization));
        assert_eq!(run(0.0, 0.0, 0.3, 0.0), Some(Attribution::Imu));
        assert_eq!(run(0.0, 0.0, 0.0, 0.03), Some(Attribution::Imu));
    }

    #[test]
    fn a_bias_not_yet_known_makes_the_attribution_ambiguous_never_wrong() {
        // The true bias is off the configured one by up to 0.008 rad/s; the test is told it may
        // be off by 0.005 (one standard deviation), and the robot never stands still to learn it.
        let fresh = crate::testing::heading();
        let mut not_settled = 0;
        for (ee, le) in [(0.3, 0.0), (0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1)] {
            let right = if ee != 0.0 {
                Attribution::Encoders
            } else {
                Attribution::Localization
            };
            for b in [-0.008, -0.004, 0.004, 0.008] {
                let a = run_with(&fresh, ee, le, 0.0, b);
                match a {
                    Some(Attribution::Ambiguous(r)) => {
                        not_settled += usize::from(r == ambiguous::BIAS_NOT_SETTLED)
                    }
                    Some(a) => assert_eq!(a, right, "ε = ({ee}, {le}), bias {b}"),
                    None => panic!("ε = ({ee}, {le}), bias {b}: not found"),
                }
            }
        }
        assert!(not_settled >= 4, "{not_settled}");
        // Strong evidence is named whatever the bias in the band: a 30 % wheel error is the
        // encoders' at once.
        for b in [-0.008, 0.008] {
            assert_eq!(
                run_with(&fresh, 0.3, 0.0, 0.0, b),
                Some(Attribution::Encoders)
            );
        }
        // A gyro error far beyond the band is still the gyro's.
        assert_eq!(
            run_with(&fresh, 0.0, 0.0, 0.0, 0.05),
            Some(Attribution::Imu)
        );
    }

    #[test]
    fn the_bias_uncertainty_shrinks_standing_still_and_the_settling_time_is_reported() {
        let p = crate::testing::heading();
        let mut t = HeadingTest::new(&p);
        assert!(!t.bias_settled());
        assert_eq!(t.bias_settled_after_s(), None);
        let mut settled_at = None;
        for k in 0..600 {
            let o = obs(k, 0.0, 0.0, 0.0);
            t.update(&o, Some(0.004 * 0.1));
            t.adapt(&o, false, true);
            if settled_at.is_none() && t.bias_settled() {
                settled_at = Some(k);
            }
        }
        // The band is 3σ_b·5 s against the pairs' 0.01 rad: σ_b ≤ 0.00067 rad/s. With a noise
        // density of 0.001 rad/s/√Hz the Kalman filter reaches it after about 2.3 s.
        let after = t.bias_settled_after_s().expect("settled standing still");
        assert!((1.5..4.0).contains(&after), "{after}");
        assert!(settled_at.is_some());
        assert!(
            (t.bias() - 0.004).abs() < 3.0 * t.bias_std(),
            "{} ± {}",
            t.bias(),
            t.bias_std()
        );
        // The variance never goes below what the memory floor allows (density²/(2τ)).
        let floor = p.noise_density / (2.0 * p.bias_tau_still_ns as f64 * 1e-9).sqrt();
        assert!(t.bias_std() >= 0.9 * floor, "{} vs {floor}", t.bias_std());
        // Driving without standing still, the estimate's uncertainty shrinks only slowly.
        let mut d = HeadingTest::new(&p);
        for k in 0..100 {
            let o = obs(k, 0.01, 0.01, 0.05);
            d.update(&o, Some(0.01));
            d.adapt(&o, false, true);
        }
        assert!(
            d.bias_std() > 0.9 * 0.005 * (-10.0f64 / 120.0).exp(),
            "{}",
            d.bias_std()
        );
        assert!(!d.bias_settled());
    }

    #[test]
    fn the_bias_is_learnt_standing_still_bounded_and_frozen_by_a_fault() {
        let p = crate::testing::heading();
        let mut t = HeadingTest::new(&p);
        for k in 0..200 {
            let o = obs(k, 0.0, 0.0, 0.0);
            t.update(&o, Some(0.005 * 0.1));
            t.adapt(&o, false, true);
        }
        assert!((t.bias() - 0.005).abs() < 1e-4, "{}", t.bias());
        for k in 200..400 {
            let o = obs(k, 0.0, 0.0, 0.0);
            t.update(&o, Some(1.0 * 0.1));
            t.adapt(&o, false, true);
        }
        assert_eq!(t.bias(), p.bias_limit_rad_s);
        let o = obs(400, 0.0, 0.0, 0.0);
        t.update(&o, Some(0.0));
        t.adapt(&o, true, false);
        let frozen = t.bias();
        for k in 401..500 {
            let o = obs(k, 0.0, 0.0, 0.0);
            t.update(&o, Some(0.0));
            t.adapt(&o, false, true);
        }
        assert_eq!(t.bias(), frozen);
        t.reset();
        assert!(!t.frozen());
        assert_eq!(t.bias(), frozen, "a reset keeps the calibration");
    }

    #[test]
    fn translation_only_goes_by_the_body_evidence() {
        let mut t = HeadingTest::new(&crate::testing::heading());
        assert_eq!(
            t.attribute(&body()),
            Attribution::Ambiguous(ambiguous::NO_GYRO)
        );
        t.update(&obs(0, 0.0, 0.0, 0.05), Some(0.0));
        assert_eq!(t.attribute(&body()), Attribution::Localization);
        let one = BodyEvidence {
            translation_z: 1.0,
            single_wheel: true,
            in_heading: false,
            channel: None,
        };
        assert_eq!(t.attribute(&one), Attribution::Encoders);
        let jump = BodyEvidence {
            translation_z: 10.0,
            single_wheel: true,
            in_heading: false,
            channel: None,
        };
        assert_eq!(t.attribute(&jump), Attribution::Localization);
        let early = BodyEvidence {
            in_heading: true,
            ..one
        };
        assert_eq!(
            t.attribute(&early),
            Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT),
            "heading evidence too weak to name a source yet is no translation fault"
        );
        assert_eq!(t.attribute(&jump), Attribution::Localization);
    }

    /// Nine 1 s chunks of a mecanum wheel's channel: its share of the heading changes sign with
    /// the direction of travel (forward, sideways, back), the body turns a little; `r` gives the
    /// encoders–gyro residual (rad) and the scale error the wheel's translation residual shows
    /// (its travel 0.2 m per chunk, the translation's noise 0.0168 m).
    fn chunks(r: impl Fn(usize, f64, f64) -> (f64, f64)) -> Vec<ChannelChunk> {
        let h = [0.1, -0.12, 0.08, 0.11, -0.09, -0.1, 0.12, 0.1, -0.11];
        let g = [0.05, 0.0, -0.04, 0.1, 0.02, -0.06, 0.0, 0.03, 0.08];
        (0..9)
            .map(|k| {
                let (rh, s_t) = r(k, h[k], g[k]);
                let e = 0.2 * h[k].signum() / 0.0168;
                ChannelChunk {
                    r: rh / 0.003,
                    h: h[k] / 0.003,
                    g: g[k],
                    t: 1.0,
                    rt: s_t * e,
                    et: e,
                }
            })
            .collect()
    }

    /// A test with a settled bias and the heading channel's noise of the chunks above.
    fn channel_test() -> HeadingTest {
        HeadingTest::new(&HeadingParams {
            wheel_heading_noise_rad: 0.003,
            ..settled_params()
        })
    }

    #[test]
    fn the_wheel_channel_names_the_encoders_only_when_no_gyro_error_fits() {
        let t = channel_test();
        let names = |c: &[ChannelChunk]| t.channel_names_encoders(c.iter().copied());
        let from = |k0: usize, s: f64, s_t: f64| {
            chunks(move |k, h, _| if k >= k0 { (s * h, s_t) } else { (0.0, 0.0) })
        };
        // A wheel reading 0.8 of its travel from the fourth chunk on (s = −0.25 of its share and
        // of its travel), or seen in the heading only (the translation too noisy to say).
        assert!(names(&from(3, -0.25, -0.25)));
        assert!(names(&from(3, -0.25, 0.0)));
        // Seen in one chunk only: both models fit it, nothing is named.
        assert!(!names(&from(8, -0.25, 0.0)));
        // The gyro's scale off by 0.2, or its bias stepping by 0.03 rad/s in the window.
        assert!(!names(&chunks(|_, _, g| (-0.2 * g, 0.0))));
        assert!(!names(&chunks(|k, _, _| {
            (if k >= 5 { -0.03 } else { 0.0 }, 0.0)
        })));
        // No fault; a translation residual alone (the localization's drift) names no wheel.
        assert!(!names(&chunks(|_, _, _| (0.0, 0.0))));
        assert!(!names(&from(3, 0.0, 0.3)));
        // Driving straight ahead (the share follows time), the bias not yet known: a wheel's error
        // and a bias error look alike.
        let fresh = HeadingTest::new(&HeadingParams {
            wheel_heading_noise_rad: 0.003,
            ..crate::testing::heading()
        });
        let straight: Vec<ChannelChunk> = (0..9)
            .map(|k| ChannelChunk {
                r: if k >= 3 { -0.25 * 0.1 / 0.003 } else { 0.0 },
                h: 0.1 / 0.003,
                g: 0.0,
                t: 1.0,
                rt: 0.0,
                et: 0.0,
            })
            .collect();
        assert!(!fresh.channel_names_encoders(straight.iter().copied()));
        // NaN anywhere names nothing.
        let mut bad = from(3, -0.25, -0.25);
        bad[4].r = f64::NAN;
        assert!(!names(&bad));
    }

    /// A fixed stream of normal deviates (SplitMix64, Box–Muller): the same runs every time.
    fn normals(seed: u64) -> impl FnMut() -> f64 {
        let mut z = seed;
        let mut uniform = move || {
            z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut x = z;
            x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            x ^= x >> 31;
            ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        move || {
            let (u, v) = (uniform(), uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
    }

    #[test]
    fn no_gyro_error_and_no_noise_ever_names_a_wheel_from_the_channel() {
        // 12,000 windows of a mecanum wheel driving at random (its share, the body's turn), each
        // chunk with the gyro's and the translation's noise, and a gyro error of its own: a
        // scale error up to 30 %, a bias step up to 0.05 rad/s from a random chunk, a bias error
        // within the band, or none. The wheel is always sound, so the encoders are never named
        // (without the look-elsewhere correction of the onset, 7 in 40,000 were).
        let t = channel_test();
        let band = t.bias_band_rad_s();
        let mut n = normals(7);
        for run in 0..12_000 {
            let kind = run % 4;
            let scale = 0.3 * n().clamp(-1.0, 1.0);
            let step = 0.05 * n().clamp(-1.0, 1.0);
            let from = (run / 4) % 9;
            let bias = band * n().clamp(-1.0, 1.0);
            let chunks: Vec<ChannelChunk> = (0..9)
                .map(|k| {
                    let h = 0.12 * n();
                    let g = 0.5 * h + 0.05 * n();
                    let gyro_error = match kind {
                        0 => scale * g,
                        1 if k >= from => step,
                        2 => bias,
                        _ => 0.0,
                    };
                    let e = 0.2 * h.signum() / 0.0168;
                    ChannelChunk {
                        r: (-gyro_error) / 0.003 + n(),
                        h: h / 0.003,
                        g,
                        t: 1.0,
                        rt: n(),
                        et: e,
                    }
                })
                .collect();
            assert!(
                !t.channel_names_encoders(chunks.iter().copied()),
                "run {run}: kind {kind}, scale {scale:+.3}, step {step:+.3} from {from}, bias {bias:+.4}"
            );
        }
    }

    #[test]
    fn nan_fires_never_passes() {
        let mut t = HeadingTest::new(&crate::testing::heading());
        let e = t.update(&obs(0, 0.0, 0.0, 0.05), Some(f64::NAN));
        assert!(e.fired);
    }
}
