//! The paper's test, exactly (Mendoza, Veloso, Simmons, equations 1 and 2).
//!
//! Per dimension: n and the sample mean X̄ of every observation since the last reset;
//! `Z± = (μ± − X̄)/√(σ²/n)`; `P = Φ(Z+) − Φ(Z−)`; a fault when `P < p_thresh`. Running sums make
//! it O(1) per observation. Its flaw, kept on purpose: after a long normal history a new fault
//! moves X̄ only slowly, so its delay grows with the history before the fault.

use super::{below, CompensatedSum};
use crate::gaussian::prob_between;
use crate::params::DetectorParams;

/// The paper's statistic for one dimension.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PaperDim {
    /// Observations since reset.
    pub n: u64,
    /// Their mean.
    pub mean: f64,
    /// P(μ− ≤ μ ≤ μ+); 1.0 before any evidence.
    pub p: f64,
    /// `p < p_thresh`.
    pub fired: bool,
}

/// State of the global test.
#[derive(Clone, Debug)]
pub struct PaperTest {
    n: u64,
    sums: [CompensatedSum; 3],
    mu_minus: [f64; 3],
    mu_plus: [f64; 3],
    sigma2: [f64; 3],
    p_thresh: [f64; 3],
}

impl PaperTest {
    /// A test with the config's parameters and no evidence.
    pub fn new(cfg: &DetectorParams) -> PaperTest {
        PaperTest {
            n: 0,
            sums: Default::default(),
            mu_minus: cfg.mu_minus,
            mu_plus: cfg.mu_plus,
            sigma2: cfg.sigma2,
            p_thresh: cfg.p_thresh,
        }
    }

    /// Takes new parameters, keeping the evidence.
    pub fn set_params(&mut self, cfg: &DetectorParams) {
        self.mu_minus = cfg.mu_minus;
        self.mu_plus = cfg.mu_plus;
        self.sigma2 = cfg.sigma2;
        self.p_thresh = cfg.p_thresh;
    }

    /// Forgets the evidence.
    pub fn reset(&mut self) {
        self.n = 0;
        self.sums = Default::default();
    }

    /// The statistic before any evidence.
    pub fn idle() -> [PaperDim; 3] {
        [PaperDim {
            p: 1.0,
            ..PaperDim::default()
        }; 3]
    }

    /// Adds one observation and evaluates.
    pub fn update(&mut self, x: &[f64; 3]) -> [PaperDim; 3] {
        self.n += 1;
        let n = self.n as f64;
        let mut out = [PaperDim::default(); 3];
        for d in 0..3 {
            self.sums[d].add(x[d]);
            let mean = self.sums[d].value() / n;
            let s = (self.sigma2[d] / n).sqrt();
            let p = prob_between((self.mu_minus[d] - mean) / s, (self.mu_plus[d] - mean) / s);
            out[d] = PaperDim {
                n: self.n,
                mean,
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

    fn cfg() -> DetectorParams {
        crate::testing::detectors()
    }

    #[test]
    fn matches_equations_one_and_two_by_hand() {
        let mut t = PaperTest::new(&cfg());
        // n = 4, X̄ = 0.002: Z± = (±0.001 − 0.002)/√(0.001/4) = (−0.0632456, −0.1897367).
        let mut last = [PaperDim::default(); 3];
        for _ in 0..4 {
            last = t.update(&[0.002, 0.0, -0.002]);
        }
        let s = (0.001f64 / 4.0).sqrt();
        let want = crate::gaussian::phi(-0.001 / s) - crate::gaussian::phi(-0.003 / s);
        assert!((last[0].p - want).abs() < 1e-15);
        assert!(
            (last[0].p - 0.050_027_739_393_035_12).abs() < 1e-9,
            "{}",
            last[0].p
        );
        assert!((last[2].p - last[0].p).abs() < 1e-15, "symmetric");
        assert_eq!(last[0].n, 4);
        assert!((last[0].mean - 0.002).abs() < 1e-15);
    }

    #[test]
    fn fires_when_mean_leaves_band_and_reset_forgets() {
        let mut t = PaperTest::new(&cfg());
        let mut fired_at = None;
        for k in 1..=100_000 {
            if t.update(&[0.01, 0.0, 0.0])[0].fired {
                fired_at = Some(k);
                break;
            }
        }
        // X̄ = 0.01: Z+ = −0.009·√n/√0.001 < −2.33 for n ≥ 67 or so.
        let k = fired_at.unwrap();
        assert!((60..=80).contains(&k), "{k}");
        t.reset();
        assert!(!t.update(&[0.0; 3])[0].fired);
    }
}
