//! The detectors. Each consumes one [`Observation`](crate::align::Observation) at a time with
//! O(1) work (the wheel-space detector does O(window) work once per chunk) in fixed-size state.
//!
//! | detector | statistic | blind spot it fixes |
//! |---|---|---|
//! | [`paper`] | the paper's P(μ− ≤ μ ≤ μ+) over all data since reset | — (the reference) |
//! | [`window`] | the same P over a sliding window, with the variance of a window's sum | delay grows with history |
//! | [`cusum`] | two-sided CUSUM, allowance μ± | delay grows with history |
//! | [`wheel`] | per-wheel scale error, wheel travel vs localization-implied travel | single-wheel faults that cancel in body space |
//! | [`heading`] | three pairwise heading CUSUMs: encoders, localization, gyro | which source failed; gyro faults |
//!
//! All of them run on every observation, so that experiments compare them on the same data; the
//! config's `detectors.active` decides which of them may declare a fault.

pub mod cusum;
pub mod heading;
pub mod paper;
pub mod wheel;
pub mod window;

/// Neumaier-compensated running sum: adding and removing millions of small residuals must not
/// drift the window sums or the paper's mean.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompensatedSum {
    sum: f64,
    comp: f64,
}

impl CompensatedSum {
    /// Adds `v`.
    pub fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.comp += (self.sum - t) + v;
        } else {
            self.comp += (v - t) + self.sum;
        }
        self.sum = t;
    }

    /// The sum.
    pub fn value(&self) -> f64 {
        self.sum + self.comp
    }
}

/// `true` unless `p ≥ thresh`: a NaN probability is a fault, never a pass.
pub(crate) fn below(p: f64, thresh: f64) -> bool {
    !(p >= thresh)
}
