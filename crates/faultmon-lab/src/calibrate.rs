//! Calibrating a mecanum base's wheel geometry from a recording that has the base's own
//! odometry twist: fit `twist = A · wheel_rates` by least squares (A is the pseudo-inverse of the
//! Jacobian), invert it, and read radius, roller directions and the lever arm `l + w` off the
//! rows `J_i = (1/r)·(1, −cot γ, −(cot γ·x + y))`. The wheels' quadrants come from their names
//! (front/back, left/right); only `l + w` is identifiable, so `l = w`.

use crate::recording::{RecordedTwist, Recording};
use faultmon_core::kinematics::MAX_WHEELS;
use nalgebra::DMatrix;

/// The fitted geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct MecanumFit {
    /// Wheel names, in the recording's order.
    pub names: Vec<String>,
    /// Rolling radius (m), mean over the wheels.
    pub radius_m: f64,
    /// `l + w` (m).
    pub lever_m: f64,
    /// Roller angle per wheel (degrees, ±45).
    pub roller_deg: Vec<f64>,
    /// Fitted A (twist per wheel rate), rows vx, vy, wz.
    pub a: Vec<[f64; 3]>,
    /// R² of vx, vy, wz predicted from the wheel rates by the fit.
    pub r2: [f64; 3],
    /// Samples used.
    pub samples: usize,
}

fn interp(xs: &[u64], ys: &[[f64; MAX_WHEELS]], t: u64, i: usize) -> Option<f64> {
    let k = xs.partition_point(|&x| x <= t);
    if k == 0 || k >= xs.len() {
        return None;
    }
    let (t0, t1) = (xs[k - 1], xs[k]);
    let f = (t - t0) as f64 / (t1 - t0).max(1) as f64;
    Some(ys[k - 1][i] + f * (ys[k][i] - ys[k - 1][i]))
}

/// Fits the geometry of a four-wheel mecanum base; `None` without odometry or wheel rates.
pub fn fit_mecanum(recs: &[Recording]) -> Option<MecanumFit> {
    let first = recs.first()?;
    let n = first.wheel_names.len();
    if n != 4 {
        return None;
    }
    let mut rows: Vec<[f64; 4]> = Vec::new();
    let mut targets: Vec<[f64; 3]> = Vec::new();
    for rec in recs {
        let xs: Vec<u64> = rec.encoders.iter().map(|e| e.stamp_ns).collect();
        if rec.wheel_rates.len() != xs.len() {
            return None;
        }
        for RecordedTwist {
            stamp_ns: t,
            twist: tw,
        } in &rec.odom_twist
        {
            let mut r = [0.0; 4];
            let mut ok = true;
            for (i, ri) in r.iter_mut().enumerate() {
                match interp(&xs, &rec.wheel_rates, *t, i) {
                    Some(v) => *ri = v,
                    None => ok = false,
                }
            }
            if ok && r.iter().any(|v| v.abs() > 1e-3) {
                rows.push(r);
                targets.push(*tw);
            }
        }
    }
    if rows.len() < 20 {
        return None;
    }
    let m = DMatrix::from_fn(rows.len(), 4, |i, j| rows[i][j]);
    let svd = m.clone().svd(true, true);
    let mut a = vec![[0.0; 3]; 4];
    let mut r2 = [0.0; 3];
    for d in 0..3 {
        let y = nalgebra::DVector::from_fn(rows.len(), |i, _| targets[i][d]);
        let x = svd.solve(&y, 1e-12).ok()?;
        for j in 0..4 {
            a[j][d] = x[j];
        }
        let pred = &m * &x;
        let mean = y.mean();
        let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
        let ss_res: f64 = y
            .iter()
            .zip(pred.iter())
            .map(|(a, b)| (a - b).powi(2))
            .sum();
        r2[d] = if ss_tot > 0.0 {
            1.0 - ss_res / ss_tot
        } else {
            0.0
        };
    }
    // J = pinv(A): 4×3 from A (3×4).
    let am = DMatrix::from_fn(3, 4, |d, j| a[j][d]);
    let j = am.pseudo_inverse(1e-12).ok()?;
    let mut radius = 0.0;
    let mut cots = Vec::new();
    for i in 0..4 {
        let r = 1.0 / j[(i, 0)];
        radius += r / 4.0;
        cots.push(-j[(i, 1)] * r);
    }
    let mut lever = 0.0;
    for (i, name) in first.wheel_names.iter().enumerate() {
        let sx = if name.contains("front") { 1.0 } else { -1.0 };
        let sy = if name.contains("left") { 1.0 } else { -1.0 };
        let r = 1.0 / j[(i, 0)];
        // −J_i2·r = cot γ·x + y = (s/2)(cot γ·sx + sy)
        let k = cots[i].signum() * sx + sy;
        if k.abs() > 0.5 {
            lever += 2.0 * (-j[(i, 2)] * r) / k / 4.0;
        }
    }
    Some(MecanumFit {
        names: first.wheel_names.clone(),
        radius_m: radius,
        lever_m: lever,
        roller_deg: cots
            .iter()
            .map(|c| if *c > 0.0 { 45.0 } else { -45.0 })
            .collect(),
        a,
        r2,
        samples: rows.len(),
    })
}

impl MecanumFit {
    /// The `[robot]` section of a config for this base, wheel order as recorded.
    pub fn config_section(&self) -> String {
        let half = self.lever_m / 2.0;
        let mut s = format!(
            "# Calibrated from {} odometry samples: R² vx {:.4}, vy {:.4}, wz {:.4}.\n# radius {:.4} m, l + w = {:.4} m (split evenly: only the sum is observable).\n[robot]\ngeometry = \"custom\"\n",
            self.samples, self.r2[0], self.r2[1], self.r2[2], self.radius_m, self.lever_m
        );
        for (i, name) in self.names.iter().enumerate() {
            let sx = if name.contains("front") { 1.0 } else { -1.0 };
            let sy = if name.contains("left") { 1.0 } else { -1.0 };
            s.push_str(&format!(
                "\n[[robot.wheels]]\nname = \"{name}\"\nx_m = {:.4}\ny_m = {:.4}\nheading_deg = 0.0\nroller_deg = {:.1}\nradius_m = {:.4}\n",
                sx * half,
                sy * half,
                self.roller_deg[i],
                self.radius_m
            ));
        }
        s
    }
}

/// `faultmon-lab calibrate`: fits the geometry from the sessions of `source` (the wheel names, and
/// a bag's mapping, from `cfg`) and prints the `[kinematics]` section.
pub fn calibrate(
    cfg: &faultmon_config::Config,
    source: &crate::replay::Source,
) -> Result<(), crate::error::LabError> {
    let recs =
        crate::replay::load_recordings(cfg, source, &[], 0.0, crate::bag::Purpose::Calibrate)?;
    let fit = fit_mecanum(&recs).ok_or(crate::error::LabError::NothingToFit)?;
    print!("{}", fit.config_section());
    Ok(())
}
