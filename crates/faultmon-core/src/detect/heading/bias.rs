//! The gyro bias: where it starts, how it is learnt (standing still from the gyro alone, while
//! driving slowly from the encoder–gyro residual), how well it is known, and when it has settled.

use super::HeadingTest;
use crate::align::Observation;
use crate::params::HeadingParams;

/// The bias band the attribution must hold across, in standard deviations of the estimate.
pub const BIAS_SIGMAS: f64 = 3.0;

/// How long the localization's and the encoders' word on the bias is remembered (s): long enough
/// to average their heading noise, short enough to follow the bias with temperature.
pub const BIAS_WORD_TAU_S: f64 = 60.0;

impl HeadingTest {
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

    /// The interval the bias error (the true bias less the estimate) may still be in (rad/s)
    /// while the localization is sound: the band, narrowed to what the localization–gyro
    /// residual has said of the bias over the last minute or so. The localization's heading is
    /// independent of the wheels, so a wheel's fault cannot move it: this is the interval of the
    /// wheel test's heading channel and of every hypothesis that blames another source.
    pub fn bias_error_interval(&self) -> (f64, f64) {
        self.word_interval(self.loc_bias, 1)
    }

    /// The same while the encoders are sound: the band, narrowed to what the encoders–gyro
    /// residual has said of the bias. It is what a fault of the localization is weighed with,
    /// whose own word on the bias would then be the fault's.
    pub fn bias_error_interval_encoders(&self) -> (f64, f64) {
        self.word_interval(self.enc_bias, 0)
    }

    /// A source's word on the bias as an interval of the bias error: three standard deviations of
    /// the mean of its residual's sums `(Σ(b̂·Δt − r), ΣΔt)` (its noise that of a random walk with
    /// the pair's `sum_std` over the window), never narrower than one `sum_std` over the window
    /// (the pair's own mismatch), within the band; the band alone when the two disagree outright
    /// or the source has not spoken.
    fn word_interval(&self, (num, den): (f64, f64), pair: usize) -> (f64, f64) {
        let band = self.bias_band_rad_s();
        let w = self.p.window_ns as f64 * 1e-9;
        if !(den > 0.0 && w > 0.0) {
            return (-band, band);
        }
        let s = self.p.window_sum_std[pair];
        let half = (BIAS_SIGMAS * (s * s / w / den).sqrt())
            .max(s.min(self.p.window_sum_std[1 - pair]) / w);
        let centre = num / den - self.bias;
        let (lo, hi) = ((centre - half).max(-band), (centre + half).min(band));
        if lo <= hi && lo.is_finite() && hi.is_finite() {
            (lo, hi)
        } else {
            (-band, band)
        }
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
        let forget = 1.0 - (dt / BIAS_WORD_TAU_S).min(1.0);
        let word = |(num, den): (f64, f64), r: f64| {
            let next = (num * forget + self.bias * dt - r, den * forget + dt);
            if next.0.is_finite() && next.1.is_finite() {
                next
            } else {
                (num, den)
            }
        };
        self.loc_bias = word(self.loc_bias, self.last.residual[1]);
        self.enc_bias = word(self.enc_bias, self.last.residual[0]);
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
}

/// Whether a bias known to within `std` (rad/s) has settled under `p`: [`BIAS_SIGMAS`] of it over
/// the window move neither gyro pair's sum by more than one `window_sum_std`.
pub fn bias_settled_at(p: &HeadingParams, std: f64) -> bool {
    let s = &p.window_sum_std;
    BIAS_SIGMAS * std * p.window_ns as f64 * 1e-9 <= s[0].min(s[1])
}
