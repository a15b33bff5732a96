//! A fixed-capacity ring of timed entries: allocated once, overwritten oldest-first, never grown.

use faultmon_flight_file::Timed;

/// The ring.
#[derive(Debug)]
pub struct Ring<T: Copy> {
    buf: Vec<Timed<T>>,
    cap: usize,
    /// Next slot to write.
    head: usize,
    /// Entries overwritten since start.
    pub overwritten: u64,
}

/// Touches every page of `v`'s spare capacity now, so that filling it later takes no page
/// fault on the monitor's thread (the memory is resident from the start, as `mlockall` would
/// make it).
pub fn prefault<T>(v: &mut Vec<T>) {
    for x in v.spare_capacity_mut() {
        *x = std::mem::MaybeUninit::zeroed();
    }
    std::hint::black_box(v.spare_capacity_mut());
}

impl<T: Copy> Ring<T> {
    /// A ring of `cap` entries (at least 1), allocated and touched now.
    pub fn new(cap: usize) -> Ring<T> {
        let cap = cap.max(1);
        let mut buf = Vec::with_capacity(cap);
        prefault(&mut buf);
        Ring {
            buf,
            cap,
            head: 0,
            overwritten: 0,
        }
    }

    /// Adds an entry (`order`: its number in the engine's stream, 0 for what is not from it),
    /// overwriting the oldest when full. Allocates nothing.
    pub fn push(&mut self, at_ns: u64, order: u64, value: T) {
        let e = Timed {
            at_ns,
            order,
            value,
        };
        if self.buf.len() < self.cap {
            self.buf.push(e);
        } else {
            self.buf[self.head] = e;
            self.overwritten += 1;
        }
        self.head = (self.head + 1) % self.cap;
    }

    /// The entries, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &Timed<T>> {
        let (newer, older) = if self.buf.len() < self.cap {
            (&self.buf[..], &self.buf[..0])
        } else {
            let (a, b) = self.buf.split_at(self.head);
            (a, b)
        };
        older.iter().chain(newer.iter())
    }

    /// The oldest entry's time (`None`: empty).
    pub fn oldest_ns(&self) -> Option<u64> {
        self.iter().next().map(|e| e.at_ns)
    }

    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.cap
    }

    /// Copies the entries timed in `[from, to]` into `out` (cleared first; it must have the
    /// ring's capacity reserved, then nothing is allocated).
    pub fn copy_window(&self, from: u64, to: u64, out: &mut Vec<Timed<T>>) {
        out.clear();
        out.extend(
            self.iter()
                .filter(|e| e.at_ns >= from && e.at_ns <= to)
                .copied(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_the_newest_in_order_and_counts_what_it_overwrote() {
        let mut r = Ring::new(3);
        for t in 1..=5u64 {
            r.push(t, 0, t * 10);
        }
        let v: Vec<u64> = r.iter().map(|e| e.value).collect();
        assert_eq!(v, [30, 40, 50]);
        assert_eq!((r.overwritten, r.oldest_ns()), (2, Some(3)));
        let mut out = Vec::with_capacity(3);
        r.copy_window(4, 9, &mut out);
        assert_eq!(out.iter().map(|e| e.value).collect::<Vec<_>>(), [40, 50]);
    }
}
