//! Stream alignment: turns cumulative wheel angles and localization poses into one observation
//! per pose interval, `x = encoder motion − localization motion`, over exactly the same interval,
//! so that lost samples lose no displacement and nothing is guessed across a gap.
//!
//! How the motion is composed, what is rejected and counted in [`Counters`] (stamps, values,
//! [`MAX_ABS_ANGLE_RAD`], rates with [`RESYNC_AFTER`], intervals), how every seq is accounted
//! (restarts at most once per `MIN_RESTART_INTERVAL_NS`), repeated poses and the bounded
//! buffers: `docs/detection.md`, the first section.

use crate::kinematics::{Kinematics, MAX_WHEELS};
use crate::params::AlignmentParams;
use crate::ring::Ring;
use crate::se2::{wrap_angle, Chain, Se2};

mod gyro;
mod samples;
mod seq;

pub use gyro::{GyroCounters, GyroTrack, ImuSample};

pub use samples::{Counters, EncoderSample, Observation, PoseSample, Rejection};
use seq::{SeqStep, SeqTrack};
pub use seq::{MAX_ABS_ANGLE_RAD, MIN_RESTART_INTERVAL_NS, RESYNC_AFTER};

#[derive(Clone, Copy, Debug)]
struct EncEntry {
    stamp: u64,
    angles: [f64; MAX_WHEELS],
    odom: Chain,
    /// Steps longer than the gap limit up to and including this sample's step.
    gaps: u64,
    /// This sample's step (from the previous sample) is longer than the gap limit.
    step_is_gap: bool,
}

const EMPTY_ENTRY: EncEntry = EncEntry {
    stamp: 0,
    angles: [0.0; MAX_WHEELS],
    odom: Chain::IDENTITY,
    gaps: 0,
    step_is_gap: false,
};

#[derive(Clone, Copy, Debug)]
struct PosePoint {
    stamp: u64,
    raw: [f64; 3],
    pose: Se2,
    discontinuity: bool,
}

const EMPTY_POSE: PosePoint = PosePoint {
    stamp: 0,
    raw: [0.0; 3],
    pose: Se2::IDENTITY,
    discontinuity: false,
};

/// The encoder odometry at a time inside the history.
struct EncPoint {
    angles: [f64; MAX_WHEELS],
    odom: Se2,
    gaps: u64,
    in_gap: bool,
}

/// Aligns the two streams; fixed-size state, no allocation after construction.
#[derive(Clone, Debug)]
pub struct Aligner {
    kin: Kinematics,
    cfg: AlignmentParams,
    enc: Ring<EncEntry>,
    enc_seq: SeqTrack,
    pending: Ring<PosePoint>,
    pose_seq: SeqTrack,
    last_pose_stamp: Option<u64>,
    anchor: Option<PosePoint>,
    counters: Counters,
    implausible_run: u32,
}

impl Aligner {
    /// An aligner for the given kinematics and limits; allocates its buffers once.
    pub fn new(kin: Kinematics, cfg: AlignmentParams) -> Aligner {
        Aligner {
            enc: Ring::new(cfg.encoder_history, EMPTY_ENTRY),
            pending: Ring::new(cfg.pose_queue, EMPTY_POSE),
            kin,
            cfg,
            enc_seq: SeqTrack::default(),
            pose_seq: SeqTrack::default(),
            last_pose_stamp: None,
            anchor: None,
            counters: Counters::default(),
            implausible_run: 0,
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The kinematics in use.
    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    /// Takes new limits without losing the streams' state (a config reload).
    ///
    /// The buffer sizes stay as built; a change of `encoder_history` or `pose_queue` needs a
    /// restart.
    pub fn set_limits(&mut self, cfg: &AlignmentParams) {
        let keep = (self.cfg.encoder_history, self.cfg.pose_queue);
        self.cfg = cfg.clone();
        (self.cfg.encoder_history, self.cfg.pose_queue) = keep;
    }

    /// An encoder sample refused before the core (a wire check failed): its seq is accounted,
    /// so that the samples after it are not counted as lost.
    pub fn refuse_encoder(&mut self, seq: u64) {
        self.enc_seq.refused(seq, &mut self.counters.encoder_lost);
    }

    /// A pose refused before the core; see [`Aligner::refuse_encoder`].
    pub fn refuse_pose(&mut self, seq: u64) {
        self.pose_seq.refused(seq, &mut self.counters.pose_lost);
    }

    /// Poses waiting for the encoders to cover their stamps.
    pub fn pending_poses(&self) -> usize {
        self.pending.len()
    }

    /// Stamp of the newest accepted encoder sample.
    pub fn last_encoder_stamp(&self) -> Option<u64> {
        self.enc.back().map(|e| e.stamp)
    }

    /// Feeds an encoder sample; observations it completes go to `out`.
    pub fn push_encoder(
        &mut self,
        s: &EncoderSample<'_>,
        out: &mut impl FnMut(&Observation),
    ) -> Result<(), Rejection> {
        let c = &mut self.counters;
        let n = self.kin.wheel_count();
        // The seq first: every sample received is accounted for, whatever else is wrong with it.
        let seq = self.enc_seq.step(
            s.seq,
            s.stamp_ns,
            &mut c.encoder_lost,
            &mut c.encoder_restarts,
        );
        if seq == SeqStep::Refused {
            c.encoder_seq_rejected += 1;
            return Err(Rejection::Seq);
        }
        if seq == SeqStep::Restart {
            // A restarted publisher may have reset its counters: never difference across it.
            self.enc.clear();
        }
        if s.position_rad.len() != n {
            c.encoder_wheel_count += 1;
            return Err(Rejection::WheelCount {
                got: s.position_rad.len(),
                expected: n,
            });
        }
        if !s
            .position_rad
            .iter()
            .all(|v| v.is_finite() && v.abs() <= MAX_ABS_ANGLE_RAD)
        {
            c.encoder_nonfinite += 1;
            return Err(Rejection::NonFinite);
        }
        if let Some(last) = self.enc.back() {
            if s.stamp_ns <= last.stamp {
                c.encoder_stamp_rejected += 1;
                return Err(Rejection::StampNotIncreasing);
            }
        }
        let mut angles = [0.0; MAX_WHEELS];
        angles[..n].copy_from_slice(s.position_rad);
        let entry = match self.enc.back() {
            None => EncEntry {
                stamp: s.stamp_ns,
                angles,
                ..EMPTY_ENTRY
            },
            Some(prev) => {
                let dt_ns = s.stamp_ns - prev.stamp;
                let dt = dt_ns as f64 * 1e-9;
                let mut d = [0.0; MAX_WHEELS];
                let limit = self.cfg.max_wheel_rate_rad_s * dt;
                let mut plausible = true;
                for i in 0..n {
                    d[i] = angles[i] - prev.angles[i];
                    // `!(a <= b)` also rejects a NaN difference.
                    plausible &= d[i].abs() <= limit;
                }
                if !plausible {
                    c.encoder_implausible += 1;
                    self.implausible_run += 1;
                    if self.implausible_run < RESYNC_AFTER {
                        return Err(Rejection::ImplausibleStep);
                    }
                    // Persistently implausible: the reference is what is wrong. Start afresh
                    // from this sample (counted as rejected too: it is not differenced).
                    c.encoder_resyncs += 1;
                    self.implausible_run = 0;
                    self.enc.clear();
                    self.enc.push(EncEntry {
                        stamp: s.stamp_ns,
                        angles,
                        ..EMPTY_ENTRY
                    });
                    return Err(Rejection::ImplausibleStep);
                }
                self.implausible_run = 0;
                let m = self.kin.body_from_wheels(&d[..n]);
                let step_is_gap = dt_ns > self.cfg.max_encoder_gap_ns;
                EncEntry {
                    stamp: s.stamp_ns,
                    angles,
                    odom: prev.odom.then_exp(m[0], m[1], m[2]),
                    gaps: prev.gaps + u64::from(step_is_gap),
                    step_is_gap,
                }
            }
        };
        c.encoder_accepted += 1;
        self.enc.push(entry);
        self.drain_pending(out);
        Ok(())
    }

    /// Feeds a pose; observations it completes go to `out`.
    pub fn push_pose(
        &mut self,
        p: &PoseSample,
        out: &mut impl FnMut(&Observation),
    ) -> Result<(), Rejection> {
        let c = &mut self.counters;
        let seq = self
            .pose_seq
            .step(p.seq, p.stamp_ns, &mut c.pose_lost, &mut c.pose_restarts);
        if seq == SeqStep::Refused {
            c.pose_seq_rejected += 1;
            return Err(Rejection::Seq);
        }
        let restarted = seq == SeqStep::Restart;
        if !(p.x_m.is_finite() && p.y_m.is_finite() && p.theta_rad.is_finite()) {
            c.pose_nonfinite += 1;
            return Err(Rejection::NonFinite);
        }
        if let Some(last) = self.last_pose_stamp {
            if p.stamp_ns <= last {
                c.pose_stamp_rejected += 1;
                return Err(Rejection::StampNotIncreasing);
            }
        }
        c.pose_accepted += 1;
        self.last_pose_stamp = Some(p.stamp_ns);
        let point = PosePoint {
            stamp: p.stamp_ns,
            raw: [p.x_m, p.y_m, p.theta_rad],
            pose: Se2::new(p.x_m, p.y_m, p.theta_rad),
            discontinuity: p.discontinuity || restarted,
        };
        if let Some(dropped) = self.pending.push(point) {
            c.pose_queue_overflow += 1;
            if dropped.discontinuity {
                if let Some(next) = self.pending.get_mut(0) {
                    next.discontinuity = true;
                }
            }
        }
        self.drain_pending(out);
        Ok(())
    }

    fn drain_pending(&mut self, out: &mut impl FnMut(&Observation)) {
        let Some(covered_to) = self.enc.back().map(|e| e.stamp) else {
            return;
        };
        while let Some(p) = self.pending.front().copied() {
            if p.stamp > covered_to {
                break;
            }
            self.pending.pop_front();
            self.process_pose(p, out);
        }
    }

    fn process_pose(&mut self, p: PosePoint, out: &mut impl FnMut(&Observation)) {
        let Some(anchor) = self.anchor else {
            self.anchor = Some(p);
            return;
        };
        let c = &mut self.counters;
        if p.discontinuity {
            c.pose_discontinuities += 1;
            self.anchor = Some(p);
            return;
        }
        if p.raw == anchor.raw && p.stamp - anchor.stamp < self.cfg.repeat_hold_ns {
            c.pose_repeats_merged += 1;
            return;
        }
        self.anchor = Some(p);
        if p.stamp - anchor.stamp > self.cfg.max_pose_interval_ns {
            c.interval_too_long += 1;
            return;
        }
        let (Some(e0), Some(e1)) = (self.encoder_at(anchor.stamp), self.encoder_at(p.stamp)) else {
            self.counters.interval_no_encoder_coverage += 1;
            return;
        };
        if e0.in_gap || e1.in_gap || e0.gaps != e1.gaps {
            self.counters.interval_encoder_gap += 1;
            return;
        }
        let encoder = Se2::between(&e0.odom, &e1.odom);
        let localization = Se2::between(&anchor.pose, &p.pose);
        let n = self.kin.wheel_count();
        let mut obs = Observation {
            t0_ns: anchor.stamp,
            t1_ns: p.stamp,
            encoder,
            localization,
            residual: [
                encoder.x - localization.x,
                encoder.y - localization.y,
                wrap_angle(encoder.theta - localization.theta),
            ],
            wheel_count: n,
            wheel_travel_m: [0.0; MAX_WHEELS],
            wheel_implied_m: [0.0; MAX_WHEELS],
        };
        // The wheels roll along the arc, not the chord: the localization's motion is mapped to
        // wheel travel through the constant twist that produces it (the SE(2) logarithm).
        let mut implied = [0.0; MAX_WHEELS];
        self.kin.wheels_from_body(localization.log(), &mut implied);
        let radii = self.kin.radii();
        for i in 0..n {
            obs.wheel_travel_m[i] = (e1.angles[i] - e0.angles[i]) * radii[i];
            obs.wheel_implied_m[i] = implied[i] * radii[i];
        }
        let finite = encoder.is_finite()
            && localization.is_finite()
            && obs.residual.iter().all(|v| v.is_finite())
            && obs.wheel_travel_m[..n]
                .iter()
                .chain(&obs.wheel_implied_m[..n])
                .all(|v| v.is_finite());
        if !finite {
            self.counters.interval_nonfinite += 1;
            return;
        }
        self.counters.observations += 1;
        out(&obs);
    }

    /// Encoder odometry and angles at `t`, interpolated inside the step that holds `t`.
    fn encoder_at(&self, t: u64) -> Option<EncPoint> {
        let first = self.enc.front()?;
        if t < first.stamp {
            return None;
        }
        // Index of the first entry with stamp > t; the step ending there holds t.
        let i = self.enc.partition_point(|e| e.stamp <= t);
        let a = self.enc.get(i - 1)?;
        if a.stamp == t || i == self.enc.len() {
            // Exactly on a sample, or at the newest one (the caller has checked coverage).
            return (a.stamp == t).then_some(EncPoint {
                angles: a.angles,
                odom: a.odom.pose(),
                gaps: a.gaps,
                in_gap: false,
            });
        }
        let b = self.enc.get(i)?;
        let n = self.kin.wheel_count();
        let frac = (t - a.stamp) as f64 / (b.stamp - a.stamp) as f64;
        let mut angles = a.angles;
        let mut d = [0.0; MAX_WHEELS];
        for k in 0..n {
            d[k] = (b.angles[k] - a.angles[k]) * frac;
            angles[k] += d[k];
        }
        let m = self.kin.body_from_wheels(&d[..n]);
        Some(EncPoint {
            angles,
            odom: a.odom.then_exp(m[0], m[1], m[2]).pose(),
            gaps: a.gaps,
            in_gap: b.step_is_gap,
        })
    }
}
