//! The third source: the heading change over each pose interval from the encoders, from the
//! localization and from the gyro, compared pairwise — and, when a fault fires, which source is
//! the odd one out.
//!
//! # The statistic
//! Per interval `[t0, t1]` (Δt long): `g = scale·∫ω dt − b̂·Δt`, and the three residuals
//! `r = [enc − g, loc − g, enc − loc]` (wrapped), each into its own two-sided CUSUM with its own
//! allowance μ± and threshold h (tuned from normal driving by `faultmon tune`, like the body-space
//! CUSUM). A pair's *score* is `max(S⁺, S⁻)/h`: 0 with no evidence of disagreement, 1 at the
//! alarm. The test fires when any pair's score passes 1.
//!
//! # The bias
//! `b̂` starts from `imu.gyro_bias_rad_s` and is estimated online: while every wheel stands still
//! the gyro's reading is its bias (time constant `bias_tau_still_s`); while driving, slowly, from
//! the encoder–gyro residual (`bias_tau_moving_s`, minutes: a scaled wheel must not be learnt as a
//! bias before it is detected). It stays within ±`bias_limit_rad_s`, is not adapted on an
//! interval that warns, and is frozen from the first fault until a reset. A reset keeps it (it is
//! a calibration, not evidence).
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
    };
}

/// What the attribution needs from the other detectors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyEvidence {
    /// The largest |x or y residual| of the interval in single-interval standard deviations.
    pub translation_z: f64,
    /// The wheel test itself fired, naming a wheel.
    pub single_wheel: bool,
    /// The fault is in the heading too: a heading pair's CUSUM or the body-space θ test fired.
    /// Then weak window sums mean "not yet", never "translation only".
    pub in_heading: bool,
}

/// State of the heading test; fixed-size.
#[derive(Clone, Debug)]
pub struct HeadingTest {
    p: HeadingParams,
    cusum: Cusum,
    window: WindowTest,
    bias: f64,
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
            frozen: false,
            with_gyro_since_reset: 0,
            settled: None,
            streak: (None, 0),
            last: HeadingEval {
                bias_rad_s: p.initial_bias_rad_s,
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
            ..HeadingEval::IDLE
        };
    }

    /// The bias estimate (rad/s).
    pub fn bias(&self) -> f64 {
        self.bias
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
        self.last = HeadingEval {
            with_gyro: true,
            gyro_rad: g,
            residual,
            cusum,
            score,
            z,
            fired: cusum.iter().any(|c| c.fired),
            bias_rad_s: self.bias,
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
        let (tau_ns, err) = if still {
            // Standing still: whatever the gyro reads is bias (g already has b̂ removed).
            (self.p.bias_tau_still_ns, self.last.gyro_rad)
        } else {
            // Driving: the encoder–gyro residual is −(b − b̂)·Δt plus noise.
            (self.p.bias_tau_moving_ns, -self.last.residual[0])
        };
        let tau = tau_ns as f64 * 1e-9;
        let k = (dt / tau).min(1.0);
        let step = k * err / dt.max(1e-9);
        if step.is_finite() {
            let lim = self.p.bias_limit_rad_s;
            self.bias = (self.bias + step).clamp(-lim, lim);
        }
    }

    /// The attribution of the fault as it stands after one more fault verdict: the first
    /// verdict's reading when nothing is settled, and the source once it has been read on
    /// `attribution_persist` fault verdicts in a row (a single interval's noise must not name a
    /// source); settled, it holds until a reset.
    pub fn settle(&mut self, body: &BodyEvidence) -> Attribution {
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
    /// sums and the body evidence.
    pub fn attribute(&self, body: &BodyEvidence) -> Attribution {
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
            // Translation only: the gyro agrees with both on the heading.
            return if body.single_wheel {
                Attribution::Encoders
            } else {
                Attribution::Localization
            };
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

    fn body() -> BodyEvidence {
        BodyEvidence {
            translation_z: 0.0,
            single_wheel: false,
            in_heading: false,
        }
    }

    /// Drives intervals turning at 0.3 rad/s, with the gyro, encoders and localization reading
    /// `(1+ge)`, `(1+ee)` and `(1+le)` of the truth; returns the attribution settled over the
    /// 20 intervals from the first firing on (None: it never fired).
    fn run(ee: f64, le: f64, ge: f64, gyro_bias: f64) -> Option<Attribution> {
        let mut t = HeadingTest::new(&crate::testing::heading());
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
        };
        assert_eq!(t.attribute(&one), Attribution::Encoders);
        let jump = BodyEvidence {
            translation_z: 10.0,
            single_wheel: true,
            in_heading: false,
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

    #[test]
    fn nan_fires_never_passes() {
        let mut t = HeadingTest::new(&crate::testing::heading());
        let e = t.update(&obs(0, 0.0, 0.0, 0.05), Some(f64::NAN));
        assert!(e.fired);
    }
}
