//! Which source is the odd one out: a source that goes wrong moves the two pairs it is part of
//! and leaves the third alone, so the pairs' window sums (in standard deviations of normal
//! driving) lie near one source's line; the answer must hold for every bias in the band.

use super::{HeadingTest, BIAS_SHIFTS};
use crate::detect::wheel::{ChannelChunk, ChannelWindow};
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

impl HeadingTest {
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
    pub(super) fn channel_names_encoders(
        &self,
        chunks: impl Iterator<Item = ChannelChunk> + Clone,
    ) -> bool {
        if !(self.last.z[1].abs() < self.p.attribution_z) {
            return false;
        }
        let agree = self.p.attribution_z * self.p.attribution_z;
        let margin = self.p.attribution_margin * self.p.attribution_margin;
        let noise = self.p.wheel_heading_noise_rad.max(1e-12);
        let (lo, hi) = self.bias_error_interval();
        let loc = LocTerm::of(&self.p, chunks.clone());
        let Some(fit) = channel_fit(chunks, bias_points(lo / noise, hi / noise), loc) else {
            return false;
        };
        // The best of `onsets` onsets is a look-elsewhere: both bars are raised by 2·ln(onsets)
        // in χ² (Bonferroni), so noise alone names a wheel no more often than at one onset.
        let look = 2.0 * (fit.onsets as f64).ln();
        fit.gyro
            .iter()
            .zip(fit.wheel)
            .all(|(&gyro, (wheel, along))| {
                along >= agree + look
                    && gyro - wheel >= margin + look
                    && fit.localization - wheel >= margin + look
            })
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
        if matches!(named, Attribution::Ambiguous(_))
            && named.reason() != ambiguous::NONE_STANDS_OUT
        {
            return named;
        }
        // A bias error moves both gyro pairs' sums along the gyro's line: a source is named when
        // it is the nearest line at every bias its own fault leaves possible, and beats each other
        // source at every bias that source's fault would leave possible (see `holds`), so that no
        // source is named on a bias the evidence does not know.
        let sources = [
            Attribution::Encoders,
            Attribution::Localization,
            Attribution::Imu,
        ];
        match sources.into_iter().find(|&a| self.holds(a, ze, zl)) {
            Some(a) => a,
            None if matches!(named, Attribution::Ambiguous(_)) => named,
            None if self.bias_settled() => Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT),
            None => Attribution::Ambiguous(ambiguous::BIAS_NOT_SETTLED),
        }
    }

    /// Whether the pairs' sums name `source` whatever the bias: a bias error `e` moves the point
    /// to `(ze, zl) + e·window·(1/s₀, 1/s₁)`, and the biases possible differ with the hypothesis.
    /// A fault of the encoders leaves the localization sound, so its word on the bias
    /// ([`bias_error_interval`](Self::bias_error_interval)) holds; a fault of the localization
    /// leaves the encoders' word ([`bias_error_interval_encoders`](Self::bias_error_interval_encoders));
    /// a fault of the gyro is weighed over the whole band (its bias is what failed). `source`
    /// must be the nearest line at every bias of its own interval, and beat the other source by
    /// the margin at every bias of that source's.
    fn holds(&self, source: Attribution, ze: f64, zl: f64) -> bool {
        let s = &self.p.window_sum_std;
        let w = self.p.window_ns as f64 * 1e-9;
        let at = |e: f64| (ze + e * w / s[0], zl + e * w / s[1]);
        let band = self.bias_band_rad_s();
        let points = |(lo, hi): (f64, f64)| bias_points(lo, hi);
        let (own, other) = match source {
            Attribution::Encoders => (
                self.bias_error_interval(),
                Some((
                    Attribution::Localization,
                    self.bias_error_interval_encoders(),
                )),
            ),
            Attribution::Localization => (
                self.bias_error_interval_encoders(),
                Some((Attribution::Encoders, self.bias_error_interval())),
            ),
            _ => ((-band, band), None),
        };
        let nearest = points(own).iter().all(|&e| {
            let (x, y) = at(e);
            self.nearest_line(x, y) == source
        });
        let margin = self.p.attribution_margin * self.p.attribution_margin;
        // The encoders' line is the first axis (its χ² the second coordinate²), the
        // localization's the second.
        let chi = |a: Attribution, (x, y): (f64, f64)| {
            if a == Attribution::Encoders {
                y * y
            } else {
                x * x
            }
        };
        nearest
            && other.is_none_or(|(o, interval)| {
                points(interval)
                    .iter()
                    .all(|&e| chi(o, at(e)) - chi(source, at(e)) >= margin)
            })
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
struct ChannelSums([f64; 15]);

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
const L1: usize = 12;
const T1: usize = 13;
const G1: usize = 14;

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
            c.l,
            c.t,
            c.g,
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
    /// The χ² left by the localization's fault: its residual then says nothing (nor of the bias,
    /// which may be anything), the gyro and the wheels are sound, so `r` is a bias error `β·t` of
    /// any size and the translation's residual stays unexplained.
    localization: f64,
    /// The onsets tried (the window's chunks).
    onsets: usize,
}

/// Fits both models to the window, each fault beginning at any of its chunks; `band` is the bias
/// band in the noise's units per second (`None`: no chunks).
fn channel_fit(
    chunks: impl Iterator<Item = ChannelChunk> + Clone,
    betas: [f64; 1 + BIAS_SHIFTS.len()],
    loc: Option<LocTerm>,
) -> Option<ChannelFit> {
    let mut total = ChannelSums::default();
    for c in chunks.clone() {
        total.add(&c);
    }
    let mut fit = ChannelFit {
        gyro: [f64::INFINITY; 1 + BIAS_SHIFTS.len()],
        wheel: [(f64::INFINITY, 0.0); 1 + BIAS_SHIFTS.len()],
        localization: total[RR] + total[TR]
            - if total[TT] > 0.0 {
                total[RT] * total[RT] / total[TT]
            } else {
                0.0
            },
        onsets: 0,
    };
    let mut before = ChannelSums::default();
    for c in chunks {
        fit.onsets += 1;
        // The fault from this chunk on: `s` holds the sums from here to the newest.
        let s = total.minus(&before);
        for ((g, w), beta) in fit.gyro.iter_mut().zip(fit.wheel.iter_mut()).zip(betas) {
            let rr = total[RR] + 2.0 * beta * total[RT] + beta * beta * total[TT];
            let rg = total[RG] + beta * total[GT];
            let ru = s[RT] + beta * s[TT];
            // The localization–gyro residual over the window, the bias error taken out, in its
            // own noise: a gyro error moves it as it moves `r`, a wheel's leaves it alone.
            let (lz, lg, lu) = match loc {
                Some(m) => (
                    (total[L1] + beta * m.noise * total[T1]) / m.std,
                    m.nu * total[G1] / m.std,
                    m.nu * s[T1] / m.std,
                ),
                None => (0.0, 0.0, 0.0),
            };
            // A gyro error leaves the translation's residual unexplained.
            let a = [
                [total[GG] + lg * lg, s[GT] + lg * lu],
                [s[GT] + lg * lu, s[TT] + lu * lu],
            ];
            *g = g.min(rr + total[TR] + lz * lz - explained(a, [rg + lg * lz, ru + lu * lz]));
            let rh = s[RH] + beta * s[HT];
            let xx = s[HH] + s[EE];
            if s[HH] > 0.0 && xx > 0.0 {
                let joint = rh + s[TE];
                let chi = rr + total[TR] + lz * lz - joint * joint / xx;
                if chi < w.0 {
                    *w = (chi, rh * rh / s[HH]);
                }
            }
        }
        before.add(&c);
    }
    (fit.onsets > 0).then_some(fit)
}

/// The localization–gyro residual's place in the channel's fits: the window's sum of it, in
/// rad, has the standard deviation `std` (its noise is the localization's heading error, which
/// does not grow with time the way the encoders' does: one `sum_std` of the pair over the
/// attribution's window, and as a random walk beyond it); `nu` turns the encoders–gyro
/// residual's units (the channel's noise, through `wheel_yaw_ratio`) into its radians.
#[derive(Clone, Copy)]
struct LocTerm {
    std: f64,
    nu: f64,
    noise: f64,
}

impl LocTerm {
    fn of(
        p: &crate::params::HeadingParams,
        chunks: impl Iterator<Item = ChannelChunk>,
    ) -> Option<LocTerm> {
        let span: f64 = chunks.map(|c| c.t).sum();
        let w = p.window_ns as f64 * 1e-9;
        let std = p.window_sum_std[1] * (span.max(w) / w).sqrt();
        let noise = p.wheel_heading_noise_rad;
        let nu = noise / p.wheel_yaw_ratio;
        (std > 0.0 && nu.is_finite() && nu > 0.0).then_some(LocTerm { std, nu, noise })
    }
}

/// The bias errors a fit is repeated at, within `[lo, hi]`: the one nearest no error, then
/// [`BIAS_SHIFTS`]`.len()` points from one end to the other.
pub(super) fn bias_points(lo: f64, hi: f64) -> [f64; 1 + BIAS_SHIFTS.len()] {
    let mut p = [0.0_f64.clamp(lo.min(hi), hi.max(lo)); 1 + BIAS_SHIFTS.len()];
    let last = (BIAS_SHIFTS.len() - 1) as f64;
    for (k, v) in p[1..].iter_mut().enumerate() {
        *v = lo + (hi - lo) * k as f64 / last;
    }
    p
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
