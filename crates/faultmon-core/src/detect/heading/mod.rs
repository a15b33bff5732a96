//! The third source: the heading change over each pose interval from the encoders, from the
//! localization and from the gyro, compared pairwise — and, when a fault fires, which source is
//! the odd one out.
//!
//! Per interval `g = scale·∫ω dt − b̂·Δt` and the residuals `[enc − g, loc − g, enc − loc]` each
//! feed a two-sided CUSUM; the test fires when any pair's score passes 1. The files: this one
//! (the test and its evaluation), `bias.rs` (the gyro bias, its uncertainty, when it has
//! settled, and what the localization and the encoders each say of it), `attribution.rs` (which
//! source is the odd one out, from the pairs' window sums and the wheel test's heading channel),
//! `channel.rs` (the models fitted to that channel). Why it is built this way — the geometry of
//! the three pairs, the biases each hypothesis must hold across, the translation-only rule — is
//! in `docs/third-source.md` ("How the test decides").

use super::cusum::{Cusum, CusumDim};
use super::window::WindowTest;
use crate::align::Observation;
use crate::params::HeadingParams;
use crate::se2::wrap_angle;

mod attribution;
mod bias;
mod channel;
mod consistency;
#[cfg(test)]
mod tests;

pub use attribution::{Attribution, BodyEvidence};
pub use bias::{bias_settled_at, BIAS_SIGMAS, BIAS_WORD_TAU_S};
pub use consistency::beyond_band;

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
    /// [`BIAS_WORD_TAU_S`].
    loc_bias: (f64, f64),
    /// The same from the encoders–gyro residual, `Σ(b̂·Δt − r_eg)` and `ΣΔt`: the bias while the
    /// localization is the source in question.
    enc_bias: (f64, f64),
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
            enc_bias: (0.0, 0.0),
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
