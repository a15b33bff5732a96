//! Two-sided CUSUM per dimension, its allowance tied to the paper's band and given per unit of
//! time: `S⁺ ← max(0, S⁺ + x − μ+·k)`, `S⁻ ← max(0, S⁻ + μ−·k − x)` with `k = Δt/T`
//! (`detectors.cusum.reference_interval_s`), the half-width scaled by `min(1, k)`; an alarm when
//! either exceeds h. Per unit of time, so that the delay does not depend on how often the robot
//! reports; why the centre and the heading pairs are kept as they are, with the measurements:
//! `docs/detection.md`, "The delay does not depend on the rates".
//!
//! Its score, `P_CUSUM = 0.01^(S/h)`, is 1 with no evidence and crosses 0.01 exactly when it
//! alarms: not a probability of the mean, but one `min_probability` ranks every detector by it.

use crate::params::DetectorParams;

/// The CUSUM's reference level for its reported score.
pub const SCORE_AT_ALARM: f64 = 0.01;

/// CUSUM statistic for one dimension.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CusumDim {
    /// Upper sum S⁺.
    pub upper: f64,
    /// Lower sum S⁻.
    pub lower: f64,
    /// `SCORE_AT_ALARM^(max(S⁺, S⁻)/h)`.
    pub score: f64,
    /// `max(S⁺, S⁻) > h` (or a sum is NaN).
    pub fired: bool,
}

/// State of the CUSUM.
#[derive(Clone, Debug)]
pub struct Cusum {
    upper: [f64; 3],
    lower: [f64; 3],
    mu_minus: [f64; 3],
    mu_plus: [f64; 3],
    h: [f64; 3],
    /// T (ns); 0: the allowance per observation.
    reference_ns: u64,
    /// An observation longer than T moves the band's centre by Δt/T (the body-space residual,
    /// whose centre is a mismatch per unit of travel); false: the band stays as tuned.
    centre_per_time: bool,
}

impl Cusum {
    /// Zeroed sums with the config's parameters.
    pub fn new(cfg: &DetectorParams) -> Cusum {
        Cusum {
            centre_per_time: true,
            ..Cusum::with(
                cfg.mu_minus,
                cfg.mu_plus,
                cfg.cusum_threshold,
                cfg.cusum_reference_ns,
            )
        }
    }

    /// Zeroed sums with the allowance μ± (per `reference_ns` of observation; 0: per
    /// observation) and threshold h given per dimension (for statistics other than the
    /// body-space residual: the pairwise heading test).
    pub fn with(mu_minus: [f64; 3], mu_plus: [f64; 3], h: [f64; 3], reference_ns: u64) -> Cusum {
        Cusum {
            upper: [0.0; 3],
            lower: [0.0; 3],
            mu_minus,
            mu_plus,
            h,
            reference_ns,
            centre_per_time: false,
        }
    }

    /// Takes a new allowance, threshold and reference interval, keeping the sums.
    pub fn set(&mut self, mu_minus: [f64; 3], mu_plus: [f64; 3], h: [f64; 3], reference_ns: u64) {
        (self.mu_minus, self.mu_plus, self.h, self.reference_ns) =
            (mu_minus, mu_plus, h, reference_ns);
    }

    /// Takes new parameters, keeping the sums.
    pub fn set_params(&mut self, cfg: &DetectorParams) {
        self.set(
            cfg.mu_minus,
            cfg.mu_plus,
            cfg.cusum_threshold,
            cfg.cusum_reference_ns,
        );
    }

    /// Zeroes the sums.
    pub fn reset(&mut self) {
        self.upper = [0.0; 3];
        self.lower = [0.0; 3];
    }

    /// The statistic before any evidence.
    pub fn idle() -> [CusumDim; 3] {
        [CusumDim {
            score: 1.0,
            ..CusumDim::default()
        }; 3]
    }

    /// Adds one observation covering `dt_ns` and evaluates.
    pub fn update(&mut self, x: &[f64; 3], dt_ns: u64) -> [CusumDim; 3] {
        let mut out = [CusumDim::default(); 3];
        let k = if self.reference_ns == 0 {
            1.0
        } else {
            dt_ns as f64 / self.reference_ns as f64
        };
        for d in 0..3 {
            // The band's centre (the robot's systematic mismatch) grows with the interval; its
            // half-width (the allowance for noise) at most to the tuned one.
            let kc = if self.centre_per_time { k } else { k.min(1.0) };
            let centre = 0.5 * (self.mu_plus[d] + self.mu_minus[d]) * kc;
            let half = 0.5 * (self.mu_plus[d] - self.mu_minus[d]) * k.min(1.0);
            // f64::max ignores NaN; keep NaN visible so that it alarms.
            let up = self.upper[d] + x[d] - (centre + half);
            let lo = self.lower[d] + (centre - half) - x[d];
            self.upper[d] = if up > 0.0 || up.is_nan() { up } else { 0.0 };
            self.lower[d] = if lo > 0.0 || lo.is_nan() { lo } else { 0.0 };
            let s = self.upper[d].max(self.lower[d]);
            let fired = !(self.upper[d] <= self.h[d] && self.lower[d] <= self.h[d]);
            out[d] = CusumDim {
                upper: self.upper[d],
                lower: self.lower[d],
                score: if fired && s.is_nan() {
                    0.0
                } else {
                    SCORE_AT_ALARM.powf(s / self.h[d])
                },
                fired,
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_sides_and_drain() {
        let cfg = DetectorParams {
            cusum_threshold: [0.01; 3],
            ..crate::testing::detectors()
        };
        let mut c = Cusum::new(&cfg);
        // 0.003 − 0.001 = 0.002 per step: S⁺ passes 0.01 at step 6.
        let fired: Vec<bool> = (0..6)
            .map(|_| c.update(&[0.003, -0.003, 0.0], 100_000_000)[0].fired)
            .collect();
        assert_eq!(fired, [false, false, false, false, false, true]);
        let s = c.update(&[0.0, -0.003, 0.0], 100_000_000);
        assert!((s[1].lower - 0.014).abs() < 1e-12 && s[1].fired);
        assert!((s[0].upper - 0.011).abs() < 1e-12);
        // Inside the band the sums drain to 0 and the score returns to 1.
        for _ in 0..100 {
            c.update(&[0.0; 3], 100_000_000);
        }
        let s = c.update(&[0.0; 3], 100_000_000);
        assert_eq!((s[0].upper, s[1].lower, s[0].score), (0.0, 0.0, 1.0));
        assert!(c.update(&[f64::NAN, 0.0, 0.0], 100_000_000)[0].fired);
    }

    #[test]
    fn the_allowance_is_per_unit_of_time() {
        // The same drift (0.03 per second, allowance 0.001 per 0.1 s) reported at 10 Hz and at
        // 1 kHz crosses h after the same time.
        let cfg = DetectorParams {
            cusum_threshold: [0.1; 3],
            cusum_reference_ns: 100_000_000,
            ..crate::testing::detectors()
        };
        let time_to_alarm = |hz: u64| {
            let mut c = Cusum::new(&cfg);
            let dt = 1_000_000_000 / hz;
            let x = 0.03 * dt as f64 * 1e-9;
            (1..)
                .find(|_| c.update(&[x, 0.0, 0.0], dt)[0].fired)
                .unwrap() as f64
                / hz as f64
        };
        let (slow, fast) = (time_to_alarm(10), time_to_alarm(1000));
        assert!(
            (slow - fast).abs() <= 0.1 + 1e-9,
            "{slow} s at 10 Hz, {fast} s at 1 kHz"
        );
        // Per observation (reference 0) the fast stream would never alarm.
        let mut c = Cusum::new(&DetectorParams {
            cusum_reference_ns: 0,
            ..cfg
        });
        assert!((0..100_000).all(|_| !c.update(&[0.00003, 0.0, 0.0], 1_000_000)[0].fired));
    }
}
