//! Which source is the odd one out: a source that goes wrong moves the two pairs it is part of
//! and leaves the third alone, so the pairs' window sums (in standard deviations of normal
//! driving) lie near one source's line; the answer must hold for every bias the hypotheses
//! leave possible (each source weighed with the other sources' word on the bias).

use super::channel::{bias_points, channel_fit, LocNoise};
use super::HeadingTest;
use crate::detect::wheel::{ChannelChunk, ChannelWindow, ConsistencyWindow};
use crate::kinematics::MAX_WHEELS;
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
    /// The heading channel's window on each wheel whose sequential statistic fired, which a
    /// wheel's fault moves long before the pairs' window sums show it (those are plain sums, and a
    /// mecanum wheel's share of the heading changes sign with the direction of travel). Every
    /// fired wheel, not only the strongest: one wheel's error turns the body, which the
    /// channels of the others read too, sometimes more strongly than its own.
    pub channels: [Option<ChannelWindow<'a>>; MAX_WHEELS],
    /// The encoders checking one another over the same chunks, on every wheel (`None`: no
    /// redundant wheel, or its noise not configured).
    pub consistency: Option<ConsistencyWindow<'a>>,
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
    /// sums and the body evidence — and, while those name no source, the encoders' consistency
    /// and then the wheel test's heading channel.
    pub fn attribute(&self, body: &BodyEvidence<'_>) -> Attribution {
        let pairs = self.attribute_by_pairs(body);
        let undecided = matches!(
            pairs,
            Attribution::Ambiguous(ambiguous::NONE_STANDS_OUT | ambiguous::BIAS_NOT_SETTLED)
        );
        // The encoders' consistency needs no gyro: without one yet it still speaks.
        if (undecided || pairs == Attribution::Ambiguous(ambiguous::NO_GYRO))
            && body
                .consistency
                .is_some_and(|w| self.consistency_names_encoders(&w))
        {
            return Attribution::Encoders;
        }
        if !undecided {
            return pairs;
        }
        let fired = body.channels.iter().flatten().count();
        if body
            .channels
            .iter()
            .flatten()
            .any(|w| self.channel_names_encoders(w.chunks(), fired))
        {
            Attribution::Encoders
        } else {
            pairs
        }
    }

    /// The channel's window names the encoders: the wheel's share explains the encoders–gyro
    /// residual by itself (by `attribution_z`, beyond the encoders' own slip), and one scale
    /// error of the wheel explains that residual, the wheel's translation residual and the
    /// localization–gyro residual together better (by `attribution_margin`, in χ²) than any gyro
    /// error can and than a fault of the localization can (the models in `channel.rs`), for
    /// every bias the localization's word leaves possible; and the localization–gyro pair's
    /// window sum is within `attribution_z`. Either fault may have begun at any chunk of the
    /// window; a fault seen in one chunk only fits both alike and names nothing.
    ///
    /// `wheels` is how many wheels' windows are read for the same fault: the best of them is a
    /// look-elsewhere too.
    pub(super) fn channel_names_encoders(
        &self,
        chunks: impl Iterator<Item = ChannelChunk> + Clone,
        wheels: usize,
    ) -> bool {
        if !(self.last.z[1].abs() < self.p.attribution_z) {
            return false;
        }
        let agree = self.p.attribution_z * self.p.attribution_z;
        let margin = self.p.attribution_margin * self.p.attribution_margin;
        let noise = self.p.wheel_heading_noise_rad.max(1e-12);
        let (lo, hi) = self.bias_error_interval();
        let loc = LocNoise::of(&self.p);
        let Some(fit) = channel_fit(chunks, bias_points((lo / noise, hi / noise)), loc) else {
            return false;
        };
        // The best of `onsets` onsets on the best of `wheels` wheels is a look-elsewhere: both
        // bars are raised by 2·ln(onsets·wheels) in χ² (Bonferroni), so noise alone names a
        // wheel no more often than at one onset on one wheel.
        let look = 2.0 * ((fit.onsets * wheels.max(1)) as f64).ln();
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
        let nearest = bias_points(own).iter().all(|&e| {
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
                bias_points(interval)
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
