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
        let (a, b) = sinc_cosc(dtheta);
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
        let (a, b) = sinc_cosc(t);
        let det = a * a + b * b;
        [
            (a * self.x + b * self.y) / det,
            (-b * self.x + a * self.y) / det,
            t,
        ]
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// A pose that carries its heading's cosine and sine, for integrating odometry: each encoder
/// step composes one small arc onto it, and rotating (cos, sin) by the step's own rotation
/// (which the arc's `sinc`/`cosc` terms give for free) replaces the `sin_cos` of the accumulated
/// heading that [`Se2::compose`] would need per sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain {
    pose: Se2,
    cos: f64,
    sin: f64,
}

impl Chain {
    /// The origin.
    pub const IDENTITY: Chain = Chain {
        pose: Se2::IDENTITY,
        cos: 1.0,
        sin: 0.0,
    };

    /// The pose reached.
    pub fn pose(&self) -> Se2 {
        self.pose
    }

    /// This pose followed by the constant-twist step `(dx, dy, dθ)`: `self ∘ exp(dx, dy, dθ)`.
    pub fn then_exp(&self, dx: f64, dy: f64, dtheta: f64) -> Chain {
        let (a, b) = sinc_cosc(dtheta);
        let (sx, sy) = (a * dx - b * dy, b * dx + a * dy);
        let (cd, sd) = (1.0 - b * dtheta, a * dtheta);
        let (c, s) = (self.cos, self.sin);
        let (nc, ns) = (c * cd - s * sd, s * cd + c * sd);
        // One Newton step towards |(cos, sin)| = 1 keeps the rounding of a billion steps from
        // accumulating into the length; the angle's own rounding walks by ~1e-16 per step.
        let k = 1.5 - 0.5 * (nc * nc + ns * ns);
        Chain {
            pose: Se2 {
                x: self.pose.x + c * sx - s * sy,
                y: self.pose.y + s * sx + c * sy,
                theta: wrap_angle(self.pose.theta + dtheta),
            },
            cos: nc * k,
            sin: ns * k,
        }
    }
}

/// `(sin θ / θ, (1 − cos θ) / θ)`. An encoder step turns by a few milliradians, where the
/// truncated Taylor series is exact to the last bit and costs a fraction of a libm `sin_cos`
/// (the hottest call of the per-sample path); larger angles take libm.
#[inline]
fn sinc_cosc(t: f64) -> (f64, f64) {
    if t.abs() < 0.1 {
        // Coefficients ±1/(2k+1)! and ±1/(2k+2)!; next terms θ¹²/13! and θ¹³/14!, below 2e-22
        // for |θ| < 0.1. Multiplications only: a chain of divisions costs as much as libm.
        const S: [f64; 6] = [
            1.0,
            -1.0 / 6.0,
            1.0 / 120.0,
            -1.0 / 5040.0,
            1.0 / 362_880.0,
            -1.0 / 39_916_800.0,
        ];
        const C: [f64; 6] = [
            1.0 / 2.0,
            -1.0 / 24.0,
            1.0 / 720.0,
            -1.0 / 40_320.0,
            1.0 / 3_628_800.0,
            -1.0 / 479_001_600.0,
        ];
        let t2 = t * t;
        let a = S[0] + t2 * (S[1] + t2 * (S[2] + t2 * (S[3] + t2 * (S[4] + t2 * S[5]))));
        let b = t * (C[0] + t2 * (C[1] + t2 * (C[2] + t2 * (C[3] + t2 * (C[4] + t2 * C[5])))));
        (a, b)
    } else {
        let (s, c) = t.sin_cos();
        (s / t, (1.0 - c) / t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_agrees_with_compose_over_a_long_drive() {
        let (mut chain, mut pose) = (Chain::IDENTITY, Se2::IDENTITY);
        for k in 0..1_000_000u32 {
            let f = f64::from(k) * 1e-4;
            let (dx, dy, dt) = (
                0.005 * f.cos(),
                0.002 * f.sin(),
                0.004 * (0.7 * f).sin() + 1e-3,
            );
            chain = chain.then_exp(dx, dy, dt);
            pose = pose.compose(&Se2::exp(dx, dy, dt));
        }
        let p = chain.pose();
        assert!(
            (p.x - pose.x).abs() < 1e-8 && (p.y - pose.y).abs() < 1e-8,
            "{p:?} {pose:?}"
        );
        assert!(wrap_angle(p.theta - pose.theta).abs() < 1e-9);
        let (s, c) = p.theta.sin_cos();
        assert!((chain.cos - c).abs() < 1e-9 && (chain.sin - s).abs() < 1e-9);
    }

    #[test]
    fn series_matches_libm_where_it_is_used() {
        for k in -1000..=1000 {
            let t = k as f64 * 0.0999e-3 * if k % 7 == 0 { 1e-3 } else { 1.0 };
            let (a, b) = sinc_cosc(t);
            let (ea, eb) = if t == 0.0 {
                (1.0, 0.0)
            } else {
                (t.sin() / t, (1.0 - t.cos()) / t)
            };
            assert!((a - ea).abs() <= 4.5e-16, "{t}: {a} {ea}");
            // libm's 1 − cos θ loses digits to cancellation; compare with the exact half-angle form.
            let exact_b = if t == 0.0 {
                0.0
            } else {
                2.0 * (t / 2.0).sin().powi(2) / t
            };
            assert!(
                (b - exact_b).abs() <= 8.9e-16 * exact_b.abs().max(1e-300) + 1e-300,
                "{t}: {b} {exact_b} {eb}"
            );
        }
    }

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
