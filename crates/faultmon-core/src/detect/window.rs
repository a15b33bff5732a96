//! The paper's statistic over a sliding window, with an honest variance.
//!
//! Observations older than `window_s` leave the window, so the delay after a fault onset does not
//! depend on the history before it. The variance is not σ²/n of single steps: the residuals are
//! strongly (negatively) autocorrelated, because one pose's error enters two consecutive
//! differences with opposite signs. The config gives `sum_std`, the standard deviation of the
//! sum of x over one window measured on normal recordings (`faultmon-lab tune` estimates it).
//! With S the window sum over n observations: `Z± = (n·μ± − S)/sum_std`, `P = Φ(Z+) − Φ(Z−)`.

use super::below;
use crate::gaussian::prob_between;
use crate::params::DetectorParams;
use crate::ring::Ring;

/// Most observations a window holds; a longer window at a higher pose rate is truncated to the
/// newest `WINDOW_CAPACITY` observations (documented in the config file).
pub const WINDOW_CAPACITY: usize = 4096;

/// Window statistic for one dimension.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WindowDim {
    /// Sum of x over the window.
    pub sum: f64,
    /// Observations in the window.
    pub n: u32,
    /// P(μ− ≤ μ ≤ μ+) for the window; 1.0 before any evidence.
    pub p: f64,
    /// `p < p_thresh`.
    pub fired: bool,
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    t1: u64,
    x: [f64; 3],
}

/// State of the sliding-window test.
#[derive(Clone, Debug)]
pub struct WindowTest {
    ring: Ring<Entry>,
    sums: [f64; 3],
    since_exact: usize,
    window_ns: u64,
    mu_minus: [f64; 3],
    mu_plus: [f64; 3],
    sum_std: [f64; 3],
    p_thresh: [f64; 3],
}

impl WindowTest {
    /// An empty window with the config's parameters.
    pub fn new(cfg: &DetectorParams) -> WindowTest {
        WindowTest::with(
            cfg.window_ns,
            cfg.mu_minus,
            cfg.mu_plus,
            cfg.window_sum_std,
            cfg.window_p_thresh,
        )
    }

    /// An empty window with its parameters given one by one (for statistics other than the
    /// body-space residual: the pairwise heading sums the attribution reads).
    pub fn with(
        window_ns: u64,
        mu_minus: [f64; 3],
        mu_plus: [f64; 3],
        sum_std: [f64; 3],
        p_thresh: [f64; 3],
    ) -> WindowTest {
        WindowTest {
            ring: Ring::new(WINDOW_CAPACITY, Entry { t1: 0, x: [0.0; 3] }),
            sums: [0.0; 3],
            since_exact: 0,
            p_thresh,
            window_ns,
            mu_minus,
            mu_plus,
            sum_std,
        }
    }

    /// Takes new parameters, keeping the window's content.
    pub fn set_params(&mut self, cfg: &DetectorParams) {
        self.window_ns = cfg.window_ns;
        self.mu_minus = cfg.mu_minus;
        self.mu_plus = cfg.mu_plus;
        self.sum_std = cfg.window_sum_std;
        self.p_thresh = cfg.window_p_thresh;
    }

    /// Takes the parameters of `other`, keeping this window's content.
    pub fn set_params_from(&mut self, other: &WindowTest) {
        self.window_ns = other.window_ns;
        self.mu_minus = other.mu_minus;
        self.mu_plus = other.mu_plus;
        self.sum_std = other.sum_std;
        self.p_thresh = other.p_thresh;
    }

    /// Empties the window.
    pub fn reset(&mut self) {
        self.ring.clear();
        self.sums = [0.0; 3];
        self.since_exact = 0;
    }

    /// The statistic before any evidence.
    pub fn idle() -> [WindowDim; 3] {
        [WindowDim {
            p: 1.0,
            ..WindowDim::default()
        }; 3]
    }

    fn remove(&mut self, e: &Entry) {
        for d in 0..3 {
            self.sums[d] -= e.x[d];
        }
    }

    /// Adds the observation that ends at `t1_ns` and evaluates the window ending there.
    pub fn update(&mut self, t1_ns: u64, x: &[f64; 3]) -> [WindowDim; 3] {
        if let Some(old) = self.ring.push(Entry { t1: t1_ns, x: *x }) {
            self.remove(&old);
        }
        for d in 0..3 {
            self.sums[d] += x[d];
        }
        let start = t1_ns.saturating_sub(self.window_ns);
        while let Some(&old) = self.ring.front() {
            if old.t1 > start {
                break;
            }
            self.ring.pop_front();
            self.remove(&old);
        }
        // Adding and subtracting drifts; re-add exactly once per capacity updates (amortized O(1)).
        self.since_exact += 1;
        if self.since_exact >= WINDOW_CAPACITY {
            self.since_exact = 0;
            let mut s = [super::CompensatedSum::default(); 3];
            for e in self.ring.iter() {
                for d in 0..3 {
                    s[d].add(e.x[d]);
                }
            }
            self.sums = [s[0].value(), s[1].value(), s[2].value()];
        }
        let n = self.ring.len();
        let mut out = [WindowDim::default(); 3];
        for d in 0..3 {
            let (nf, sum, sd) = (n as f64, self.sums[d], self.sum_std[d]);
            let p = prob_between(
                (nf * self.mu_minus[d] - sum) / sd,
                (nf * self.mu_plus[d] - sum) / sd,
            );
            out[d] = WindowDim {
                sum,
                n: n as u32,
                p,
                fired: below(p, self.p_thresh[d]),
            };
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_history_leaves_the_window() {
        let cfg = DetectorParams {
            window_ns: 1_000_000_000,
            window_sum_std: [0.01; 3],
            ..crate::testing::detectors()
        };
        let mut w = WindowTest::new(&cfg);
        let step = 100_000_000; // 10 Hz
                                // One hour of clean data, then a bias of 0.01 per observation.
        for k in 1..=36_000u64 {
            assert!(!w.update(k * step, &[0.0; 3])[0].fired);
        }
        let mut fired = None;
        for k in 36_001..36_100u64 {
            if w.update(k * step, &[0.01, 0.0, 0.0])[0].fired {
                fired = Some(k - 36_000);
                break;
            }
        }
        // Sum reaches ~0.05 (5σ beyond the band) after ~6 observations, regardless of the hour before.
        assert!(fired.is_some_and(|k| k <= 8), "{fired:?}");
        assert!(w.update(36_200 * step, &[0.0; 3])[0].n <= 10);
    }
}
