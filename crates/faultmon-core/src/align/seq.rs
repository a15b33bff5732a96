//! Sequence-number bookkeeping of one stream: lost samples, duplicates, publisher restarts (at
//! most one per [`MIN_RESTART_INTERVAL_NS`] of sample time), and the limits of the sample values.

/// Largest cumulative wheel angle accepted (rad): about 1.6·10¹¹ turns, far beyond any robot's
/// life, and small enough that f64 still resolves micro-radians.
pub const MAX_ABS_ANGLE_RAD: f64 = 1e12;

/// Implausible steps in a row after which the previous sample, not the new ones, is taken to be
/// wrong: the stream is re-anchored on the new sample.
pub const RESYNC_AFTER: u32 = 3;

/// Shortest sample time between two accepted publisher restarts (seq going backwards): a real
/// restart takes longer than this; a publisher that restarts more often is sending garbage.
pub const MIN_RESTART_INTERVAL_NS: u64 = 500_000_000;

/// What a sample's seq says about it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SeqStep {
    /// The next sample (possibly after a gap, counted as lost).
    Next,
    /// The publisher restarted: do not difference across this sample.
    Restart,
    /// A duplicate, or a restart too soon after the last one: reject the sample.
    Refused,
}

/// One stream's seq bookkeeping.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SeqTrack {
    prev: Option<u64>,
    last_restart_stamp: Option<u64>,
}

impl SeqTrack {
    /// Classifies a sample the stream may accept; advances the stream unless it is refused.
    pub(super) fn step(
        &mut self,
        seq: u64,
        stamp: u64,
        lost: &mut u64,
        restarts: &mut u64,
    ) -> SeqStep {
        let step = match self.prev {
            None => SeqStep::Next,
            Some(p) if seq > p => {
                *lost = lost.saturating_add(seq - p - 1);
                SeqStep::Next
            }
            Some(p) if seq == p => SeqStep::Refused,
            Some(_) => match self.last_restart_stamp {
                Some(r) if stamp.saturating_sub(r) < MIN_RESTART_INTERVAL_NS => SeqStep::Refused,
                _ => {
                    *restarts += 1;
                    self.last_restart_stamp = Some(stamp);
                    SeqStep::Restart
                }
            },
        };
        if step != SeqStep::Refused {
            self.prev = Some(seq);
        }
        step
    }

    /// A sample refused before the core looked at it (a wire check): only a gap before it is
    /// counted; it never counts as a restart.
    pub(super) fn refused(&mut self, seq: u64, lost: &mut u64) {
        if let Some(p) = self.prev {
            if seq > p {
                *lost = lost.saturating_add(seq - p - 1);
                self.prev = Some(seq);
            }
        } else {
            self.prev = Some(seq);
        }
    }
}
