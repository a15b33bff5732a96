//! Wheel kinematics: how each wheel's rotation relates to the body's motion, and the least-squares
//! map back from encoder travel to body motion.
//!
//! Every wheel type the presets use is one model: a wheel at contact point `(x, y)` in the robot
//! frame, driven along `heading`, whose free rollers let the contact point slide along a direction
//! at `roller` from the drive direction (90° for omni wheels and for ordinary wheels, which only
//! measure along their heading; ±45° for mecanum wheels). The velocity of the contact point
//! projected on the normal `n` of the free direction is all the wheel measures:
//! `r·ω = n·v_c / (n·f)`, with `v_c = v + ω × p`. Stacking one such row per wheel gives the
//! Jacobian `J` (wheel radians per unit body motion); its pseudo-inverse, computed once when the
//! config is loaded, is the least-squares estimate the paper uses.

use nalgebra::{DMatrix, SVD};
use thiserror::Error;

/// The largest number of wheels a robot may have (fixed by the wire format, `position_rad: [f64; 8]`).
pub const MAX_WHEELS: usize = 8;

/// One wheel's geometry, as configured.
#[derive(Clone, Debug, PartialEq)]
pub struct WheelSpec {
    /// Name used in messages and isolation reports.
    pub name: String,
    /// Contact point, forward of the robot centre (m).
    pub x_m: f64,
    /// Contact point, left of the robot centre (m).
    pub y_m: f64,
    /// Direction the wheel drives when its angle increases, from the robot's x axis (rad).
    pub heading_rad: f64,
    /// Direction the rollers let the contact slide freely, from the drive direction (rad).
    pub roller_rad: f64,
    /// Rolling radius (m).
    pub radius_m: f64,
}

/// Why a wheel layout cannot serve as a kinematic model.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum KinematicsError {
    /// No wheel, or more than the wire format carries.
    #[error("{count} wheels configured; between 1 and {MAX_WHEELS} are supported")]
    WheelCount {
        /// How many were given.
        count: usize,
    },
    /// A radius that is zero, negative or not finite.
    #[error("wheel {index} ('{name}'): radius_m = {radius} must be finite and > 0")]
    Radius {
        /// Index in the config's wheel order.
        index: usize,
        /// Wheel name.
        name: String,
        /// The bad radius.
        radius: f64,
    },
    /// A position or angle that is not finite.
    #[error("wheel {index} ('{name}'): {field} must be finite")]
    NonFinite {
        /// Index in the config's wheel order.
        index: usize,
        /// Wheel name.
        name: String,
        /// Offending field.
        field: &'static str,
    },
    /// Free rollers parallel to the drive direction: the wheel measures nothing.
    #[error("wheel {index} ('{name}'): roller angle {roller_deg}° is parallel to the drive direction; |sin(roller)| must be ≥ 0.1")]
    Roller {
        /// Index in the config's wheel order.
        index: usize,
        /// Wheel name.
        name: String,
        /// The roller angle in degrees.
        roller_deg: f64,
    },
    /// Two wheels with the same name, or the same contact point and direction.
    #[error("wheel {index} ('{name}') repeats wheel {first} ('{first_name}'): {what}")]
    Duplicate {
        /// Index of the repeat.
        index: usize,
        /// Its name.
        name: String,
        /// Index of the first occurrence.
        first: usize,
        /// Name of the first occurrence.
        first_name: String,
        /// Same name, or same geometry.
        what: &'static str,
    },
    /// The wheels together do not determine every motion component.
    #[error("the wheels ({wheels}) determine only {rank} of the {needed} motion components; undetermined body motion ≈ (dx {null_x:.3}, dy {null_y:.3}, dθ {null_t:.3})")]
    RankDeficient {
        /// Comma-separated wheel names.
        wheels: String,
        /// Rank found.
        rank: usize,
        /// Rank needed (3, or 2 with lateral motion constrained).
        needed: usize,
        /// Direction of body motion no wheel sees.
        null_x: f64,
        /// Direction of body motion no wheel sees.
        null_y: f64,
        /// Direction of body motion no wheel sees.
        null_t: f64,
    },
}

/// A validated kinematic model with its least-squares inverse, in fixed-size storage.
#[derive(Clone, Debug)]
pub struct Kinematics {
    n: usize,
    /// Wheel radians per unit body motion, one row per wheel.
    j: [[f64; 3]; MAX_WHEELS],
    /// Body motion per wheel radian (pseudo-inverse of `j`, or of its (x, θ) columns when lateral
    /// motion is constrained).
    pinv: [[f64; MAX_WHEELS]; 3],
    radius: [f64; MAX_WHEELS],
    lateral_constrained: bool,
    names: Vec<String>,
}

/// Wheel `i` on its own (finite, a radius, a roller that is not along the wheel) and against
/// the wheels before it (no second wheel of the same name or the same placement).
fn check_wheel(i: usize, w: &WheelSpec, before: &[WheelSpec]) -> Result<(), KinematicsError> {
    finite_or(i, w, w.x_m, "x_m")?;
    finite_or(i, w, w.y_m, "y_m")?;
    finite_or(i, w, w.heading_rad, "heading_deg")?;
    finite_or(i, w, w.roller_rad, "roller_deg")?;
    if !(w.radius_m.is_finite() && w.radius_m > 0.0) {
        return Err(KinematicsError::Radius {
            index: i,
            name: w.name.clone(),
            radius: w.radius_m,
        });
    }
    if w.roller_rad.sin().abs() < 0.1 {
        return Err(KinematicsError::Roller {
            index: i,
            name: w.name.clone(),
            roller_deg: w.roller_rad.to_degrees(),
        });
    }
    for (k, other) in before.iter().enumerate() {
        let what = if other.name == w.name {
            Some("same name")
        } else if (other.x_m - w.x_m).abs() < 1e-9
            && (other.y_m - w.y_m).abs() < 1e-9
            && crate::se2::wrap_angle(other.heading_rad - w.heading_rad).abs() < 1e-9
            && crate::se2::wrap_angle(other.roller_rad - w.roller_rad).abs() < 1e-9
        {
            Some("same contact point and directions")
        } else {
            None
        };
        if let Some(what) = what {
            return Err(KinematicsError::Duplicate {
                index: i,
                name: w.name.clone(),
                first: k,
                first_name: other.name.clone(),
                what,
            });
        }
    }
    Ok(())
}

/// The least-squares inverse of the wheel matrix `j` over the body's columns `cols`; a matrix
/// that cannot see some motion is refused, naming that motion (the right-singular vector of
/// the smallest singular value).
fn pseudo_inverse(
    wheels: &[WheelSpec],
    j: &[[f64; 3]],
    cols: &[usize],
) -> Result<DMatrix<f64>, KinematicsError> {
    let n = j.len();
    let m = DMatrix::from_fn(n, cols.len(), |r, c| j[r][cols[c]]);
    let svd = SVD::new(m.clone(), true, true);
    let smax = svd.singular_values.max();
    let tol = smax * 1e-9;
    let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
    if rank < cols.len() {
        // The right-singular vector of the smallest singular value spans the blind motion.
        let (mut k_min, mut s_min) = (0, f64::INFINITY);
        for (k, &s) in svd.singular_values.iter().enumerate() {
            if s < s_min {
                (k_min, s_min) = (k, s);
            }
        }
        let mut null = [0.0; 3];
        if let Some(vt) = &svd.v_t {
            for (c, &col) in cols.iter().enumerate() {
                null[col] = vt[(k_min, c)];
            }
        }
        return Err(KinematicsError::RankDeficient {
            wheels: wheels
                .iter()
                .map(|w| w.name.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            rank,
            needed: cols.len(),
            null_x: null[0],
            null_y: null[1],
            null_t: null[2],
        });
    }
    let p = match svd.pseudo_inverse(tol) {
        Ok(p) => p,
        Err(_) => {
            return Err(KinematicsError::RankDeficient {
                wheels: String::new(),
                rank,
                needed: cols.len(),
                null_x: 0.0,
                null_y: 0.0,
                null_t: 0.0,
            })
        }
    };
    Ok(p)
}

fn finite_or(
    idx: usize,
    w: &WheelSpec,
    v: f64,
    field: &'static str,
) -> Result<(), KinematicsError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(KinematicsError::NonFinite {
            index: idx,
            name: w.name.clone(),
            field,
        })
    }
}

/// Whether the base can move sideways, which decides what the least squares solves for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lateral {
    /// Holonomic (omni, mecanum): (dx, dy, dθ).
    Free,
    /// A differential drive, whose wheels cannot slide sideways: (dx, dθ), dy = 0.
    Constrained,
}

impl Kinematics {
    /// Validates the layout and computes the least-squares inverse.
    pub fn new(wheels: &[WheelSpec], lateral: Lateral) -> Result<Kinematics, KinematicsError> {
        let lateral_constrained = lateral == Lateral::Constrained;
        let n = wheels.len();
        if n == 0 || n > MAX_WHEELS {
            return Err(KinematicsError::WheelCount { count: n });
        }
        let mut j = [[0.0; 3]; MAX_WHEELS];
        let mut radius = [0.0; MAX_WHEELS];
        for (i, w) in wheels.iter().enumerate() {
            check_wheel(i, w, &wheels[..i])?;
            // n = normal of the free direction s = (cos(h+γ), sin(h+γ)); n·f = −sin γ.
            let free = w.heading_rad + w.roller_rad;
            let (nx, ny) = (-free.sin(), free.cos());
            let scale = 1.0 / (-w.roller_rad.sin() * w.radius_m);
            j[i] = [nx * scale, ny * scale, (ny * w.x_m - nx * w.y_m) * scale];
            radius[i] = w.radius_m;
        }

        let cols: &[usize] = if lateral_constrained {
            &[0, 2]
        } else {
            &[0, 1, 2]
        };
        let p = pseudo_inverse(wheels, &j[..n], cols)?;
        let mut pinv = [[0.0; MAX_WHEELS]; 3];
        for (c, &col) in cols.iter().enumerate() {
            for r in 0..n {
                pinv[col][r] = p[(c, r)];
            }
        }
        Ok(Kinematics {
            n,
            j,
            pinv,
            radius,
            lateral_constrained,
            names: wheels.iter().map(|w| w.name.clone()).collect(),
        })
    }

    /// Number of wheels.
    pub fn wheel_count(&self) -> usize {
        self.n
    }

    /// Wheel names in config order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Rolling radius of each wheel (m), in config order.
    pub fn radii(&self) -> &[f64] {
        &self.radius[..self.n]
    }

    /// The Jacobian rows (wheel rad per unit body motion).
    pub fn jacobian(&self) -> &[[f64; 3]] {
        &self.j[..self.n]
    }

    /// Whether lateral motion is assumed zero (differential drive).
    pub fn lateral_constrained(&self) -> bool {
        self.lateral_constrained
    }

    /// Least-squares body motion `[dx, dy, dθ]` from wheel angle increments (rad).
    ///
    /// `dangle` must hold at least `wheel_count()` entries; extra entries are ignored.
    pub fn body_from_wheels(&self, dangle: &[f64]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (d, row) in out.iter_mut().zip(self.pinv.iter()) {
            *d = row[..self.n].iter().zip(dangle).map(|(p, a)| p * a).sum();
        }
        out
    }

    /// The body's heading change per metre of each wheel's travel alone (rad/m): the θ row of the
    /// least-squares inverse over the radii. A wheel's scale error ε turns the estimate by
    /// ε·this·travel, which is what a gyro sees.
    pub fn yaw_per_metre(&self) -> [f64; MAX_WHEELS] {
        let mut out = [0.0; MAX_WHEELS];
        for (w, o) in out.iter_mut().enumerate().take(self.n) {
            *o = self.pinv[2][w] / self.radii()[w];
        }
        out
    }

    /// The part of the wheels' travel no rigid motion explains, as a matrix on travel (m): row `i`
    /// of `P = I − R·J·J⁺·R⁻¹` gives wheel `i`'s share of the least-squares residual. With more
    /// wheels than the body has freedoms, the encoders check one another: a wheel whose reading
    /// is scaled moves this residual, which neither the localization nor the gyro enters (zero
    /// for a robot without redundant wheels). Entries past `wheel_count()` are 0.
    pub fn consistency_projector(&self) -> [[f64; MAX_WHEELS]; MAX_WHEELS] {
        let mut p = [[0.0; MAX_WHEELS]; MAX_WHEELS];
        let r = &self.radius;
        for (i, row) in p.iter_mut().enumerate().take(self.n) {
            for (k, v) in row.iter_mut().enumerate().take(self.n) {
                // (J·J⁺)[i][k] in radians, then to metres on wheel i from metres on wheel k.
                let jj: f64 = (0..3).map(|c| self.j[i][c] * self.pinv[c][k]).sum();
                *v = f64::from(u8::from(i == k)) - r[i] * jj / r[k];
            }
        }
        p
    }

    /// Wheel angle increments (rad) that the body motion `[dx, dy, dθ]` implies: `J·m`.
    pub fn wheels_from_body(&self, m: [f64; 3], out: &mut [f64; MAX_WHEELS]) {
        for (o, row) in out.iter_mut().zip(self.j[..self.n].iter()) {
            *o = row[0] * m[0] + row[1] * m[1] + row[2] * m[2];
        }
        for o in out[self.n..].iter_mut() {
            *o = 0.0;
        }
    }
}

/// Preset layouts. Wheel order is part of the wire contract (`position_rad[i]` is wheel `i`).
pub mod presets {
    use super::WheelSpec;
    use std::f64::consts::FRAC_PI_2;
    use std::f64::consts::FRAC_PI_4;

    fn wheel(name: &str, x: f64, y: f64, heading: f64, roller: f64, r: f64) -> WheelSpec {
        WheelSpec {
            name: name.to_string(),
            x_m: x,
            y_m: y,
            heading_rad: heading,
            roller_rad: roller,
            radius_m: r,
        }
    }

    /// CoBot-style omnidirectional base: four omni wheels at the corners `(±l, ±w)`, each driving
    /// at 45° to the axes, tangentially (counter-clockwise), so that a pure rotation turns all
    /// four forward. Order: front_left, front_right, back_left, back_right.
    pub fn omni4(radius: f64, l: f64, w: f64) -> Vec<WheelSpec> {
        let q = FRAC_PI_4;
        vec![
            wheel("front_left", l, w, 3.0 * q, FRAC_PI_2, radius),
            wheel("front_right", l, -w, q, FRAC_PI_2, radius),
            wheel("back_left", -l, w, -3.0 * q, FRAC_PI_2, radius),
            wheel("back_right", -l, -w, -q, FRAC_PI_2, radius),
        ]
    }

    /// Mecanum base in the usual "X" arrangement seen from above: all wheels drive forward; the
    /// rollers of front_left and back_right are at +45°, the others at −45°, giving
    /// `r·ω = vx ∓ vy ∓ (l + w)·ω` per wheel. Order: front_left, front_right, back_left, back_right.
    pub fn mecanum4(radius: f64, l: f64, w: f64) -> Vec<WheelSpec> {
        let q = FRAC_PI_4;
        vec![
            wheel("front_left", l, w, 0.0, q, radius),
            wheel("front_right", l, -w, 0.0, -q, radius),
            wheel("back_left", -l, w, 0.0, -q, radius),
            wheel("back_right", -l, -w, 0.0, q, radius),
        ]
    }

    /// Differential drive: two wheels on the y axis at `±w`, both driving forward. Lateral motion
    /// must be constrained to zero for the model to be determined. Order: left, right.
    pub fn differential(radius: f64, w: f64) -> Vec<WheelSpec> {
        vec![
            wheel("left", 0.0, w, 0.0, FRAC_PI_2, radius),
            wheel("right", 0.0, -w, 0.0, FRAC_PI_2, radius),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::presets::*;
    use super::*;

    #[test]
    fn the_consistency_residual_is_zero_for_rigid_motion_and_sees_one_scaled_wheel() {
        let k = Kinematics::new(&mecanum4(0.125, 0.23, 0.23), Lateral::Free).expect("valid");
        let p = k.consistency_projector();
        let apply = |d: &[f64; MAX_WHEELS]| -> [f64; MAX_WHEELS] {
            std::array::from_fn(|i| (0..MAX_WHEELS).map(|c| p[i][c] * d[c]).sum())
        };
        // Any rigid motion: no residual.
        let mut rad = [0.0; MAX_WHEELS];
        k.wheels_from_body([0.3, -0.2, 0.4], &mut rad);
        let travel = std::array::from_fn(|i| rad[i] * k.radii().get(i).copied().unwrap_or(0.0));
        assert!(apply(&travel).iter().all(|v| v.abs() < 1e-12));
        // One wheel's extra 0.1 m: a quarter of it on that wheel (one redundant direction of four
        // wheels), and the projector is idempotent.
        let mut one = [0.0; MAX_WHEELS];
        one[2] = 0.1;
        let res = apply(&one);
        assert!(
            (res[2] - 0.025).abs() < 1e-12 && (p[2][2] - 0.25).abs() < 1e-12,
            "{res:?}"
        );
        let again = apply(&res);
        assert!(res.iter().zip(again).all(|(a, b)| (a - b).abs() < 1e-12));
        // A differential drive's two wheels have no redundancy.
        let d = Kinematics::new(&differential(0.1, 0.4), Lateral::Constrained).expect("valid");
        assert!(d
            .consistency_projector()
            .iter()
            .flatten()
            .all(|v| v.abs() < 1e-12));
    }

    fn assert_rows(k: &Kinematics, expect: &[[f64; 3]]) {
        for (i, (row, e)) in k.jacobian().iter().zip(expect).enumerate() {
            for c in 0..3 {
                assert!(
                    (row[c] - e[c]).abs() < 1e-12,
                    "row {i} col {c}: {} vs {}",
                    row[c],
                    e[c]
                );
            }
        }
    }

    #[test]
    fn mecanum_rows_match_the_textbook() {
        // r = 0.1, l + w = 0.5: r·ω = vx ∓ vy ∓ 0.5·ω, divided by r.
        let k = Kinematics::new(&mecanum4(0.1, 0.3, 0.2), Lateral::Free).unwrap();
        assert_rows(
            &k,
            &[
                [10.0, -10.0, -5.0],
                [10.0, 10.0, 5.0],
                [10.0, 10.0, -5.0],
                [10.0, -10.0, 5.0],
            ],
        );
        // Straight forward 1 m: every wheel turns 10 rad.
        let m = k.body_from_wheels(&[10.0, 10.0, 10.0, 10.0]);
        assert!((m[0] - 1.0).abs() < 1e-12 && m[1].abs() < 1e-12 && m[2].abs() < 1e-12);
    }

    #[test]
    fn omni_rows_by_hand() {
        // Corners at (±0.2, ±0.2), r = 0.05; drive directions ±45°/±135°, rotation arm 0.2·√2.
        let h = std::f64::consts::FRAC_1_SQRT_2 / 0.05;
        let arm = (0.2 * std::f64::consts::SQRT_2) / 0.05;
        let k = Kinematics::new(&omni4(0.05, 0.2, 0.2), Lateral::Free).unwrap();
        assert_rows(
            &k,
            &[[-h, h, arm], [h, h, arm], [-h, -h, arm], [h, -h, arm]],
        );
        // A pure rotation of 1 rad turns every wheel by arm.
        let m = k.body_from_wheels(&[arm; 4]);
        assert!(m[0].abs() < 1e-12 && m[1].abs() < 1e-12 && (m[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn differential_rows_by_hand() {
        let k = Kinematics::new(&differential(0.1, 0.25), Lateral::Constrained).unwrap();
        assert_rows(&k, &[[10.0, 0.0, -2.5], [10.0, 0.0, 2.5]]);
        // Right wheel forward 2.5 rad, left back 2.5 rad: turn on the spot by 1 rad.
        let m = k.body_from_wheels(&[-2.5, 2.5]);
        assert!(m[0].abs() < 1e-12 && m[1] == 0.0 && (m[2] - 1.0).abs() < 1e-12);
        // Without the constraint a differential drive cannot see lateral motion.
        let e = Kinematics::new(&differential(0.1, 0.25), Lateral::Free).unwrap_err();
        assert!(
            matches!(
                e,
                KinematicsError::RankDeficient {
                    rank: 2,
                    needed: 3,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("left, right"));
    }

    #[test]
    fn round_trip_every_preset() {
        let layouts = [
            (omni4(0.1, 0.25, 0.2), Lateral::Free),
            (mecanum4(0.125, 0.25, 0.21), Lateral::Free),
            (differential(0.08, 0.2), Lateral::Constrained),
        ];
        for (wheels, lat) in layouts {
            let k = Kinematics::new(&wheels, lat).unwrap();
            for m in [[0.3, -0.2, 0.7], [-1.0, 0.5, -0.1], [0.0, 0.0, 2.0]] {
                let m = if lat == Lateral::Constrained {
                    [m[0], 0.0, m[2]]
                } else {
                    m
                };
                let mut w = [0.0; MAX_WHEELS];
                k.wheels_from_body(m, &mut w);
                let back = k.body_from_wheels(&w);
                for c in 0..3 {
                    assert!((back[c] - m[c]).abs() < 1e-12, "{:?} -> {:?}", m, back);
                }
            }
        }
    }

    #[test]
    fn bad_layouts_name_the_wheel() {
        let mut w = omni4(0.1, 0.2, 0.2);
        w[2].radius_m = 0.0;
        let e = Kinematics::new(&w, Lateral::Free).unwrap_err().to_string();
        assert!(e.contains("back_left") && e.contains("radius"), "{e}");

        let mut w = omni4(0.1, 0.2, 0.2);
        w[3] = w[1].clone();
        w[3].name = "spare".into();
        let e = Kinematics::new(&w, Lateral::Free).unwrap_err().to_string();
        assert!(e.contains("spare") && e.contains("front_right"), "{e}");

        let mut w = mecanum4(0.1, 0.2, 0.2);
        w[1].name = "front_left".into();
        let e = Kinematics::new(&w, Lateral::Free).unwrap_err().to_string();
        assert!(e.contains("same name"), "{e}");

        // Four wheels all driving forward along x see neither dy nor dθ apart.
        let mut w = omni4(0.1, 0.2, 0.2);
        for x in w.iter_mut() {
            x.heading_rad = 0.0;
            x.y_m = 0.0;
        }
        w.iter_mut()
            .enumerate()
            .for_each(|(i, x)| x.x_m = i as f64 * 0.1);
        let e = Kinematics::new(&w, Lateral::Free).unwrap_err();
        assert!(
            matches!(e, KinematicsError::RankDeficient { rank: 1, .. }),
            "{e}"
        );

        let mut w = mecanum4(0.1, 0.2, 0.2);
        w[0].roller_rad = 0.0;
        assert!(Kinematics::new(&w, Lateral::Free)
            .unwrap_err()
            .to_string()
            .contains("front_left"));
        assert!(matches!(
            Kinematics::new(&[], Lateral::Free),
            Err(KinematicsError::WheelCount { count: 0 })
        ));
    }
}
