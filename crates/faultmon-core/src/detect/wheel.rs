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

use crate::kinematics::MAX_WHEELS;
use crate::normal::upper_tail;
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
    };
}

#[derive(Clone, Copy, Debug)]
struct Chunk {
    e: [f64; MAX_WHEELS],
    r: [f64; MAX_WHEELS],
}

const ZERO_CHUNK: Chunk = Chunk {
    e: [0.0; MAX_WHEELS],
    r: [0.0; MAX_WHEELS],
};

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
        };
        w.set_params(cfg);
        w
    }

    /// Takes new thresholds (the window length stays as built: a change needs a restart).
    pub fn set_params(&mut self, cfg: &DetectorParams) {
        self.chunk_ns = cfg.wheel_chunk_ns;
        self.margin = cfg.wheel_margin;
        self.z = cfg.wheel_z;
        self.min_travel_m = cfg.wheel_min_travel_m;
    }

    /// Forgets every chunk.
    pub fn reset(&mut self) {
        self.chunks.clear();
        self.current = ZERO_CHUNK;
        self.current_ns = 0;
        self.estimates = [WheelEstimate::NONE; MAX_WHEELS];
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
    ) -> bool {
        for i in 0..self.n {
            self.current.e[i] += travel[i];
            self.current.r[i] += travel[i] - implied[i];
        }
        self.current_ns = self.current_ns.saturating_add(dt_ns);
        if self.current_ns < self.chunk_ns {
            return false;
        }
        self.chunks.push(self.current);
        self.current = ZERO_CHUNK;
        self.current_ns = 0;
        self.evaluate();
        true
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
            if m < min_chunks || !(see.sqrt() >= self.min_travel_m) || see <= 0.0 {
                self.estimates[i] = WheelEstimate::NONE;
                continue;
            }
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
                evaluated: true,
                scale_error: eps_of_s(s),
                ci_low: eps_of_s(s - CI_Z * se),
                ci_high: eps_of_s(s + CI_Z * se),
                z_excess,
                // NaN (absurd sums) is a fault, never a pass.
                fired: !(z_excess <= self.z),
            };
        }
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
            w.update(100_000_000, &travel, &[d; MAX_WHEELS]);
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
            w.update(100_000_000, &[0.0; MAX_WHEELS], &[0.0; MAX_WHEELS]);
        }
        assert!(w.estimates().iter().all(|e| !e.evaluated) && w.probability() == 1.0);
        for _ in 0..50 {
            w.update(100_000_000, &[0.05; MAX_WHEELS], &[0.0; MAX_WHEELS]);
        }
        assert!(w
            .estimates()
            .iter()
            .all(|e| e.fired && e.scale_error == f64::INFINITY));
    }
}
