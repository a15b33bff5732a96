//! A fixed-capacity ring buffer: all the history the hot path keeps.
//!
//! Storage is allocated once, when the monitor is built; pushing into a full ring evicts the
//! oldest entry and says so, so the caller decides what an eviction means.

/// Fixed-capacity FIFO over `T: Copy`.
#[derive(Clone, Debug)]
pub struct Ring<T: Copy> {
    buf: Box<[T]>,
    head: usize,
    len: usize,
}

impl<T: Copy> Ring<T> {
    /// A ring of `capacity` entries (at least 1), filled with `fill` until used.
    pub fn new(capacity: usize, fill: T) -> Ring<T> {
        Ring {
            buf: vec![fill; capacity.max(1)].into_boxed_slice(),
            head: 0,
            len: 0,
        }
    }

    /// Entries held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Capacity.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Appends; returns the evicted oldest entry when the ring was full.
    pub fn push(&mut self, v: T) -> Option<T> {
        let cap = self.buf.len();
        if self.len == cap {
            let old = self.buf[self.head];
            self.buf[self.head] = v;
            self.head = (self.head + 1) % cap;
            Some(old)
        } else {
            self.buf[(self.head + self.len) % cap] = v;
            self.len += 1;
            None
        }
    }

    /// Removes and returns the oldest entry.
    pub fn pop_front(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let v = self.buf[self.head];
        self.head = (self.head + 1) % self.buf.len();
        self.len -= 1;
        Some(v)
    }

    /// The `i`-th oldest entry.
    pub fn get(&self, i: usize) -> Option<&T> {
        if i < self.len {
            Some(&self.buf[(self.head + i) % self.buf.len()])
        } else {
            None
        }
    }

    /// Mutable access to the `i`-th oldest entry.
    pub fn get_mut(&mut self, i: usize) -> Option<&mut T> {
        if i < self.len {
            let cap = self.buf.len();
            Some(&mut self.buf[(self.head + i) % cap])
        } else {
            None
        }
    }

    /// The oldest entry.
    pub fn front(&self) -> Option<&T> {
        self.get(0)
    }

    /// The newest entry.
    pub fn back(&self) -> Option<&T> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Drops everything.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// Index of the first entry for which `pred` is false, entries being partitioned so that
    /// `pred` holds for a prefix (binary search).
    pub fn partition_point(&self, pred: impl Fn(&T) -> bool) -> usize {
        let (mut lo, mut hi) = (0, self.len);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(&self.buf[(self.head + mid) % self.buf.len()]) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Iterates oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &T> + Clone + '_ {
        (0..self.len).map(move |i| &self.buf[(self.head + i) % self.buf.len()])
    }
}

#[cfg(test)]
mod tests {
    use super::Ring;

    #[test]
    fn evicts_oldest_and_searches() {
        let mut r = Ring::new(3, 0u32);
        assert_eq!(r.push(1), None);
        assert_eq!(r.push(2), None);
        assert_eq!(r.push(3), None);
        assert_eq!(r.push(4), Some(1));
        assert_eq!(r.iter().copied().collect::<Vec<_>>(), vec![2, 3, 4]);
        assert_eq!(r.partition_point(|&v| v <= 3), 2);
        assert_eq!(r.pop_front(), Some(2));
        assert_eq!((r.front(), r.back()), (Some(&3), Some(&4)));
        r.clear();
        assert!(r.is_empty() && r.back().is_none());
    }
}
