//! The daemon's own processing latency: a fixed-bucket histogram (no allocation, O(1) per
//! record), its percentiles, and the figures the telemetry service publishes. Pure: every time
//! is passed in by the loop.
//!
//! Buckets are log-linear: exact below 8 ns, then 8 per power of two, so a bucket is at most
//! 1/8 of its lower edge wide and a percentile reported as its bucket's upper edge is at most
//! 12.5 % high. The largest value is kept exactly.

use faultmon_engine::figures::{Figures, Summary};

/// Sub-buckets per power of two.
const SUB: u64 = 8;
/// Largest power of two resolved (2⁴⁰ ns ≈ 18 min); beyond, the last bucket.
const MAX_EXP: u64 = 40;
/// Buckets: 8 exact ones, then 8 per power of two from 2³ to 2⁴⁰.
const BUCKETS: usize = (SUB + (MAX_EXP - 2) * SUB) as usize;

/// The bucket of `v` (ns).
fn bucket(v: u64) -> usize {
    if v < SUB {
        return v as usize;
    }
    let e = u64::from(63 - v.leading_zeros()).min(MAX_EXP);
    let sub = if e == MAX_EXP && v >= (1 << (MAX_EXP + 1)) {
        SUB - 1
    } else {
        (v >> (e - 3)) & (SUB - 1)
    };
    (SUB + (e - 3) * SUB + sub) as usize
}

/// The largest value bucket `i` holds.
fn upper_edge(i: usize) -> u64 {
    let i = i as u64;
    if i < SUB {
        return i;
    }
    let e = (i - SUB) / SUB + 3;
    let sub = (i - SUB) % SUB;
    ((SUB + sub + 1) << (e - 3)) - 1
}

/// A latency histogram (ns).
#[derive(Clone, Debug)]
pub struct Histogram {
    counts: [u64; BUCKETS],
    total: u64,
    max: u64,
}

impl Default for Histogram {
    fn default() -> Histogram {
        Histogram {
            counts: [0; BUCKETS],
            total: 0,
            max: 0,
        }
    }
}

impl Histogram {
    /// Records `n` values of `v` ns (the inputs of one batch share its latency).
    pub fn record(&mut self, v: u64, n: u64) {
        self.counts[bucket(v)] += n;
        self.total += n;
        self.max = self.max.max(v);
    }

    /// Empties the histogram (the interval's, at each status publication).
    pub fn clear(&mut self) {
        *self = Histogram::default();
    }

    /// The value below which a fraction `q` of the recorded values lie (its bucket's upper
    /// edge, at most the maximum); 0 when empty.
    pub fn quantile(&self, q: f64) -> u64 {
        if self.total == 0 {
            return 0;
        }
        // The rank of the q-quantile, 1-based: at least 1, at most total.
        let rank = ((q.clamp(0.0, 1.0) * self.total as f64).ceil() as u64).clamp(1, self.total);
        let mut seen = 0;
        for (i, c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return upper_edge(i).min(self.max);
            }
        }
        self.max
    }

    /// Count, p50, p99 and max.
    pub fn summary(&self) -> Summary {
        Summary {
            count: self.total,
            p50_ns: self.quantile(0.5),
            p99_ns: self.quantile(0.99),
            max_ns: self.max,
        }
    }
}

/// Input stamps one wake-up can hold for the age figures; beyond, the rest of a batch counts
/// with the oldest stamp held (an over-estimate, never an under-estimate).
pub const BATCH_STAMPS: usize = 4096;

/// What the loop measures about itself: the processing latency (wake-up → SafetyState in shared memory, before its notification) and
/// the input age at publication (input stamp → SafetyState sent), since start and over the
/// status interval; wake-ups; batched inputs.
#[derive(Clone, Debug)]
pub struct LoopTiming {
    /// Processing latency since the daemon started.
    pub since_start: Histogram,
    /// Processing latency since the last status publication.
    pub interval: Histogram,
    /// Input age at publication since start.
    pub age_since_start: Histogram,
    /// Input age at publication since the last status publication.
    pub age_interval: Histogram,
    /// Wake-ups since the last status publication.
    pub wakeups: u64,
    /// Inputs since start that shared their wake-up with another input.
    pub batched_inputs: u64,
    /// The stamps of this wake-up's inputs (capacity [`BATCH_STAMPS`], reserved once).
    batch: Vec<u64>,
    /// Inputs of this wake-up beyond the capacity.
    overflow: u64,
}

impl Default for LoopTiming {
    fn default() -> LoopTiming {
        LoopTiming {
            since_start: Histogram::default(),
            interval: Histogram::default(),
            age_since_start: Histogram::default(),
            age_interval: Histogram::default(),
            wakeups: 0,
            batched_inputs: 0,
            batch: Vec::with_capacity(BATCH_STAMPS),
            overflow: 0,
        }
    }
}

impl LoopTiming {
    /// One wake-up of the loop.
    pub fn wake(&mut self) {
        self.wakeups += 1;
    }

    /// An input stamped `stamp_ns` was taken in this wake-up. Never allocates.
    pub fn input(&mut self, stamp_ns: u64) {
        if self.batch.len() < self.batch.capacity() {
            self.batch.push(stamp_ns);
        } else {
            self.overflow += 1;
        }
    }

    /// The inputs taken since the last call, which arrived in the wake-up at `woke_ns`, are
    /// covered by the SafetyState sent at `sent_ns`.
    pub fn published(&mut self, woke_ns: u64, sent_ns: u64) {
        let n = self.batch.len() as u64 + self.overflow;
        if n == 0 {
            return;
        }
        let v = sent_ns.saturating_sub(woke_ns);
        self.since_start.record(v, n);
        self.interval.record(v, n);
        for &t in &self.batch {
            let age = sent_ns.saturating_sub(t);
            self.age_since_start.record(age, 1);
            self.age_interval.record(age, 1);
        }
        if self.overflow > 0 {
            let oldest = self.batch.iter().copied().min().unwrap_or(woke_ns);
            let age = sent_ns.saturating_sub(oldest);
            self.age_since_start.record(age, self.overflow);
            self.age_interval.record(age, self.overflow);
        }
        if n > 1 {
            self.batched_inputs += n;
        }
        self.batch.clear();
        self.overflow = 0;
    }

    /// The figures for a status interval of `interval_ns`; starts the next interval.
    pub fn take_interval(&mut self, interval_ns: u64) -> Figures {
        let f = Figures {
            since_start: self.since_start.summary(),
            interval: self.interval.summary(),
            age_since_start: self.age_since_start.summary(),
            age_interval: self.age_interval.summary(),
            wakeups_per_s: self.wakeups as f64 / (interval_ns as f64 * 1e-9).max(1e-9),
            batched_inputs: self.batched_inputs,
        };
        self.interval.clear();
        self.age_interval.clear();
        self.wakeups = 0;
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_cover_every_value_in_order_and_within_an_eighth() {
        let mut last = 0;
        for v in (0..100_000u64).chain([1 << 20, (1 << 40) - 1, 1 << 40, u64::MAX]) {
            let b = bucket(v);
            assert!(b < BUCKETS, "{v}");
            assert!(b >= last || v > 100_000, "buckets monotone at {v}");
            last = b;
            if v < (1 << 40) {
                let up = upper_edge(b);
                assert!(up >= v, "{v} above its bucket's upper edge {up}");
                assert!(
                    up as f64 <= v as f64 * 1.125 + 1.0,
                    "{v}: upper edge {up} too far"
                );
            }
        }
    }

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = Histogram::default();
        assert_eq!(h.summary(), Summary::default());
        for v in 1..=1000u64 {
            h.record(v * 1000, 1);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert_eq!(s.max_ns, 1_000_000);
        assert!((500_000..=562_500).contains(&s.p50_ns), "{s:?}");
        assert!((990_000..=1_000_000).contains(&s.p99_ns), "{s:?}");
        let mut t = LoopTiming::default();
        for stamp in [500, 900, 990] {
            t.input(stamp);
        }
        t.published(1_000, 51_000);
        t.input(1_990);
        t.published(2_000, 12_000);
        t.wake();
        t.wake();
        let f = t.take_interval(1_000_000_000);
        assert_eq!(f.interval.count, 4);
        assert_eq!(f.interval.max_ns, 50_000);
        assert_eq!(f.age_interval.count, 4);
        assert_eq!(f.age_interval.max_ns, 50_500);
        assert_eq!(f.batched_inputs, 3);
        assert!((f.wakeups_per_s - 2.0).abs() < 1e-9);
        let g = t.take_interval(1_000_000_000);
        assert_eq!(g.interval, Summary::default());
        assert_eq!(g.since_start.count, 4);
    }

    #[test]
    fn a_flood_beyond_the_batch_capacity_is_counted_at_its_oldest_stamp() {
        let mut t = LoopTiming::default();
        for k in 0..(BATCH_STAMPS as u64 + 10) {
            t.input(1_000 + k);
        }
        t.published(10_000, 20_000);
        let f = t.take_interval(1_000_000_000);
        assert_eq!(f.age_since_start.count, BATCH_STAMPS as u64 + 10);
        assert_eq!(f.age_since_start.max_ns, 19_000);
        assert_eq!(f.since_start.count, BATCH_STAMPS as u64 + 10);
    }
}
