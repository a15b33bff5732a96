//! The gyro stream: yaw rates integrated into a cumulative heading, so that the heading change
//! over any pose interval `[t0, t1]` is a difference of two lookups — over exactly that interval,
//! both ends interpolated inside the step that holds them.
//!
//! The rate is taken as linear between samples (trapezoid), which is exact for the irregular
//! sample spacing real IMUs have (0.3–93 ms on the RB-Kairos recordings). The raw integral is
//! kept; the caller applies the scale and removes the bias per interval (`scale·∫ω − b̂·Δt`), so
//! that a new bias estimate never rewrites history. The same seq bookkeeping and rejections as
//! the other streams: non-increasing stamps, non-finite values, |ω| beyond the plausible
//! maximum, duplicate seqs; a restart (seq backwards) clears the history. A step longer than
//! `max_gap` is a gap: no interval is integrated across it.

use super::seq::{SeqStep, SeqTrack};
use super::Rejection;
use crate::params::HeadingParams;
use crate::ring::Ring;

/// One IMU reading (robot frame, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Time of the measurement (ns).
    pub stamp_ns: u64,
    /// +1 per sample at the publisher.
    pub seq: u64,
    /// Angular velocity about x, y, z (rad/s).
    pub angular_velocity_rad_s: [f64; 3],
    /// Linear acceleration (m/s²); checked for finiteness, not used yet.
    pub linear_acceleration_m_s2: [f64; 3],
}

/// What the gyro stream accounted; nothing is dropped without a count here.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GyroCounters {
    /// Samples accepted.
    pub accepted: u64,
    /// Samples whose stamp did not increase.
    pub stamp_rejected: u64,
    /// Samples with a non-finite value.
    pub nonfinite: u64,
    /// Samples with |ω| beyond `imu.max_rate_rad_s`.
    pub implausible: u64,
    /// Samples with a duplicate seq, or a restart too soon after the last.
    pub seq_rejected: u64,
    /// Samples missing by seq.
    pub lost: u64,
    /// Publisher restarts.
    pub restarts: u64,
    /// Observations evaluated without the gyro: not covered within `imu.max_wait_ms` of arrival time, across a
    /// gyro gap, or starting before the gyro history.
    pub intervals_without_gyro: u64,
}

impl GyroCounters {
    /// Samples rejected, every reason together.
    pub fn rejected(&self) -> u64 {
        self.stamp_rejected + self.nonfinite + self.implausible + self.seq_rejected
    }
}

#[derive(Clone, Copy, Debug)]
struct Entry {
    stamp: u64,
    rate: f64,
    /// ∫ω dt from the first held sample (rad).
    integral: f64,
    /// Gaps up to and including this sample's step.
    gaps: u64,
    step_is_gap: bool,
}

const EMPTY: Entry = Entry {
    stamp: 0,
    rate: 0.0,
    integral: 0.0,
    gaps: 0,
    step_is_gap: false,
};

/// The integrated yaw rate; fixed-size, no allocation after construction.
#[derive(Clone, Debug)]
pub struct GyroTrack {
    ring: Ring<Entry>,
    seq: SeqTrack,
    max_gap_ns: u64,
    max_rate: f64,
    counters: GyroCounters,
}

impl GyroTrack {
    /// An empty track holding `p.history` samples.
    pub fn new(p: &HeadingParams) -> GyroTrack {
        GyroTrack {
            ring: Ring::new(p.history.max(2), EMPTY),
            seq: SeqTrack::default(),
            max_gap_ns: p.max_gap_ns,
            max_rate: p.max_rate_rad_s,
            counters: GyroCounters::default(),
        }
    }

    /// New limits (a reload); the history is kept.
    pub fn set_limits(&mut self, p: &HeadingParams) {
        self.max_gap_ns = p.max_gap_ns;
        self.max_rate = p.max_rate_rad_s;
    }

    /// The counts so far.
    pub fn counters(&self) -> &GyroCounters {
        &self.counters
    }

    /// Counts an observation evaluated without the gyro.
    pub(crate) fn count_without_gyro(&mut self) {
        self.counters.intervals_without_gyro += 1;
    }

    /// Stamp of the newest accepted sample.
    pub fn newest_stamp(&self) -> Option<u64> {
        self.ring.back().map(|e| e.stamp)
    }

    /// A sample refused before the core (a wire check): its seq is accounted.
    pub fn refuse(&mut self, seq: u64) {
        self.seq.refused(seq, &mut self.counters.lost);
    }

    /// Takes one sample.
    pub fn push(&mut self, s: &ImuSample) -> Result<(), Rejection> {
        let c = &mut self.counters;
        let step = self
            .seq
            .step(s.seq, s.stamp_ns, &mut c.lost, &mut c.restarts);
        if step == SeqStep::Refused {
            c.seq_rejected += 1;
            return Err(Rejection::Seq);
        }
        if step == SeqStep::Restart {
            self.ring.clear();
        }
        let finite = s
            .angular_velocity_rad_s
            .iter()
            .chain(&s.linear_acceleration_m_s2)
            .all(|v| v.is_finite());
        if !finite {
            c.nonfinite += 1;
            return Err(Rejection::NonFinite);
        }
        if !s
            .angular_velocity_rad_s
            .iter()
            .all(|w| w.abs() <= self.max_rate)
        {
            c.implausible += 1;
            return Err(Rejection::ImplausibleStep);
        }
        let rate = s.angular_velocity_rad_s[2];
        let entry = match self.ring.back() {
            None => Entry {
                stamp: s.stamp_ns,
                rate,
                ..EMPTY
            },
            Some(prev) => {
                if s.stamp_ns <= prev.stamp {
                    c.stamp_rejected += 1;
                    return Err(Rejection::StampNotIncreasing);
                }
                let dt_ns = s.stamp_ns - prev.stamp;
                let step_is_gap = dt_ns > self.max_gap_ns;
                Entry {
                    stamp: s.stamp_ns,
                    rate,
                    integral: prev.integral + 0.5 * (prev.rate + rate) * dt_ns as f64 * 1e-9,
                    gaps: prev.gaps + u64::from(step_is_gap),
                    step_is_gap,
                }
            }
        };
        c.accepted += 1;
        self.ring.push(entry);
        Ok(())
    }

    /// ∫ω dt over `[t0, t1]` (rad), when the history covers both ends with no gap between.
    pub fn integral(&self, t0: u64, t1: u64) -> Option<f64> {
        let (a, ga) = self.at(t0)?;
        let (b, gb) = self.at(t1)?;
        (ga == gb).then_some(b - a)
    }

    /// The integral at `t` and the gap count there, `None` outside the history or inside a gap.
    fn at(&self, t: u64) -> Option<(f64, u64)> {
        let first = self.ring.front()?;
        if t < first.stamp {
            return None;
        }
        let i = self.ring.partition_point(|e| e.stamp <= t);
        let a = self.ring.get(i - 1)?;
        if a.stamp == t {
            return Some((a.integral, a.gaps));
        }
        let b = self.ring.get(i)?;
        if b.step_is_gap {
            return None;
        }
        let h = (t - a.stamp) as f64 * 1e-9;
        let frac = (t - a.stamp) as f64 / (b.stamp - a.stamp) as f64;
        let rate_t = a.rate + (b.rate - a.rate) * frac;
        Some((a.integral + 0.5 * (a.rate + rate_t) * h, a.gaps))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(k: u64, t_ms: u64, w: f64) -> ImuSample {
        ImuSample {
            stamp_ns: t_ms * 1_000_000,
            seq: k,
            angular_velocity_rad_s: [0.0, 0.0, w],
            linear_acceleration_m_s2: [0.0, 0.0, 9.81],
        }
    }

    #[test]
    fn integrates_exactly_over_any_interval_with_irregular_steps() {
        let mut g = GyroTrack::new(&crate::testing::heading());
        // ω(t) = 0.5 + 0.1·t (linear: the trapezoid is exact), irregular stamps.
        let stamps = [0u64, 3, 20, 21, 60, 61, 150, 151, 200];
        for (k, t) in stamps.iter().enumerate() {
            let w = 0.5 + 0.1 * (*t as f64 * 1e-3);
            g.push(&sample(k as u64 + 1, *t, w)).unwrap();
        }
        let exact = |a: f64, b: f64| 0.5 * (b - a) + 0.05 * (b * b - a * a);
        for (t0, t1) in [(0u64, 200u64), (10, 55), (21, 150), (100, 101)] {
            let got = g.integral(t0 * 1_000_000, t1 * 1_000_000).unwrap();
            let want = exact(t0 as f64 * 1e-3, t1 as f64 * 1e-3);
            assert!((got - want).abs() < 1e-12, "{t0}..{t1}: {got} vs {want}");
        }
        assert!(g.integral(0, 201_000_000).is_none(), "beyond the newest");
    }

    #[test]
    fn rejects_bad_samples_and_never_integrates_across_a_gap() {
        let mut g = GyroTrack::new(&crate::testing::heading());
        g.push(&sample(1, 0, 0.1)).unwrap();
        assert_eq!(
            g.push(&sample(2, 0, 0.1)),
            Err(Rejection::StampNotIncreasing)
        );
        assert_eq!(g.push(&sample(3, 5, f64::NAN)), Err(Rejection::NonFinite));
        assert_eq!(
            g.push(&sample(4, 6, 100.0)),
            Err(Rejection::ImplausibleStep)
        );
        assert_eq!(g.push(&sample(4, 7, 0.1)), Err(Rejection::Seq));
        g.push(&sample(5, 10, 0.1)).unwrap();
        g.push(&sample(6, 500, 0.1)).unwrap(); // a 490 ms gap
        g.push(&sample(7, 510, 0.1)).unwrap();
        assert!(g.integral(0, 10_000_000).is_some());
        assert!(g.integral(5_000_000, 505_000_000).is_none());
        assert!(g.integral(200_000_000, 505_000_000).is_none());
        assert!(g.integral(500_000_000, 510_000_000).is_some());
        let c = g.counters();
        assert_eq!((c.accepted, c.rejected()), (4, 4));
    }
}
