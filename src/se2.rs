//! Planar rigid transforms: the common language of both displacement sources.
//!
//! A pose and a displacement are the same object in SE(2): the displacement between two poses is
//! `a⁻¹ ∘ b`, expressed in the frame of `a` — the paper's "rotation into robot coordinates".

use std::f64::consts::PI;

/// A rigid planar transform: translation (m) then heading (rad).
///
/// As a pose it places the robot in a frame; as a motion it is the displacement expressed in the
/// frame the robot had at the start of the interval.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Se2 {
    /// Forward translation (m).
    pub x: f64,
    /// Leftward translation (m).
    pub y: f64,
    /// Heading (rad), kept in (−π, π] by every operation here.
    pub theta: f64,
}

/// Wraps an angle to (−π, π].
///
/// Recorded yaw jumps by 2π and θ may be any real number on the wire, so every heading difference
/// goes through here. Non-finite input stays non-finite (the caller has rejected it already).
pub fn wrap_angle(a: f64) -> f64 {
    if (-PI..=PI).contains(&a) && a != -PI {
        return a;
    }
    let r = a.rem_euclid(2.0 * PI); // [0, 2π)
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

impl Se2 {
    /// The identity transform (no motion).
    pub const IDENTITY: Se2 = Se2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// A transform from its parts; the heading is wrapped.
    pub fn new(x: f64, y: f64, theta: f64) -> Se2 {
        Se2 {
            x,
            y,
            theta: wrap_angle(theta),
        }
    }

    /// `self ∘ b`: first `self`, then `b` expressed in the frame `self` ends in.
    pub fn compose(&self, b: &Se2) -> Se2 {
        let (s, c) = self.theta.sin_cos();
        Se2 {
            x: self.x + c * b.x - s * b.y,
            y: self.y + s * b.x + c * b.y,
            theta: wrap_angle(self.theta + b.theta),
        }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Se2 {
        let (s, c) = self.theta.sin_cos();
        Se2 {
            x: -(c * self.x + s * self.y),
            y: s * self.x - c * self.y,
            theta: wrap_angle(-self.theta),
        }
    }

    /// The motion from pose `a` to pose `b`, in the frame of `a`: `a⁻¹ ∘ b`.
    pub fn between(a: &Se2, b: &Se2) -> Se2 {
        let (s, c) = a.theta.sin_cos();
        let dx = b.x - a.x;
        let dy = b.y - a.y;
        Se2 {
            x: c * dx + s * dy,
            y: -s * dx + c * dy,
            theta: wrap_angle(b.theta - a.theta),
        }
    }

    /// The transform reached by moving with a constant body twist whose integral over the step is
    /// `(dx, dy, dθ)` (the SE(2) exponential).
    ///
    /// An encoder step is a constant-velocity arc, not a straight line; over a long step (lost
    /// samples) the difference is what keeps the composed motion honest.
    pub fn exp(dx: f64, dy: f64, dtheta: f64) -> Se2 {
        let (a, b) = if dtheta.abs() < 1e-6 {
            // Taylor series of sin(θ)/θ and (1 − cos θ)/θ.
            let t2 = dtheta * dtheta;
            (1.0 - t2 / 6.0, dtheta / 2.0 - dtheta * t2 / 24.0)
        } else {
            (dtheta.sin() / dtheta, (1.0 - dtheta.cos()) / dtheta)
        };
        Se2 {
            x: a * dx - b * dy,
            y: b * dx + a * dy,
            theta: wrap_angle(dtheta),
        }
    }

    /// The integrated constant body twist `(dx, dy, dθ)` whose [`Se2::exp`] is this transform
    /// (the SE(2) logarithm): what the wheels roll along when the motion is an arc.
    pub fn log(&self) -> [f64; 3] {
        let t = self.theta;
        let (a, b) = if t.abs() < 1e-6 {
            let t2 = t * t;
            (1.0 - t2 / 6.0, t / 2.0 - t * t2 / 24.0)
        } else {
            (t.sin() / t, (1.0 - t.cos()) / t)
        };
        let det = a * a + b * b;
        [
            (a * self.x + b * self.y) / det,
            (-b * self.x + a * self.y) / det,
            t,
        ]
    }

    /// `[x, y, θ]`, the order of the per-dimension statistics.
    pub fn to_array(&self) -> [f64; 3] {
        [self.x, self.y, self.theta]
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Se2, b: &Se2) -> bool {
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && wrap_angle(a.theta - b.theta).abs() < 1e-12
    }

    #[test]
    fn wrap_keeps_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(2.0 * PI + 0.1) - 0.1).abs() < 1e-12);
        assert!((wrap_angle(-2.0 * PI - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_angle(1e6) - (1e6f64).rem_euclid(2.0 * PI)).abs() < 1e-6 + PI * 2.0);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn between_is_relative_motion_in_start_frame() {
        // Robot at (1, 1) facing +y moves 1 m forward: it ends at (1, 2).
        let a = Se2::new(1.0, 1.0, PI / 2.0);
        let b = Se2::new(1.0, 2.0, PI / 2.0);
        assert!(close(&Se2::between(&a, &b), &Se2::new(1.0, 0.0, 0.0)));
        assert!(close(&a.compose(&Se2::between(&a, &b)), &b));
        assert!(close(&a.compose(&a.inverse()), &Se2::IDENTITY));
    }

    #[test]
    fn heading_difference_across_the_wrap() {
        let a = Se2 {
            x: 0.0,
            y: 0.0,
            theta: PI - 0.01,
        };
        let b = Se2 {
            x: 0.0,
            y: 0.0,
            theta: -PI + 0.01,
        };
        assert!((Se2::between(&a, &b).theta - 0.02).abs() < 1e-12);
    }

    #[test]
    fn exp_of_quarter_circle() {
        // Drive a quarter circle of radius 1 to the left: arc length π/2, turn π/2.
        let m = Se2::exp(PI / 2.0, 0.0, PI / 2.0);
        assert!(close(&m, &Se2::new(1.0, 1.0, PI / 2.0)));
        // Straight line and tiny turn agree with the series.
        let l = m.log();
        assert!(
            (l[0] - PI / 2.0).abs() < 1e-12
                && l[1].abs() < 1e-12
                && (l[2] - PI / 2.0).abs() < 1e-12
        );
        let back = Se2::exp(0.3, -0.2, 1.1).log();
        assert!(
            (back[0] - 0.3).abs() < 1e-12
                && (back[1] + 0.2).abs() < 1e-12
                && (back[2] - 1.1).abs() < 1e-12
        );
        let s = Se2::exp(1.0, 0.5, 1e-9);
        assert!((s.x - 1.0).abs() < 1e-9 && (s.y - 0.5).abs() < 1e-9);
    }
}
