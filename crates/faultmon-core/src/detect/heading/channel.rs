//! The models the attribution fits to the wheel test's heading channel on one wheel, each fault
//! beginning at any chunk of the window: the wheel's scale error, a gyro error, and a fault of the
//! localization. Least squares over a handful of sums per chunk, once per fault verdict.
//!
//! Per chunk the channel gives the encoders–gyro residual `r` and the wheel's share `h` (in the
//! channel's noise), the gyro's heading `g`, the time `t`, the wheel's translation residual `rt`
//! and travel `et` (in the translation's noise), and the localization–gyro residual `l` (rad).
//! Every model carries the encoders' own yaw ratio off by `b'` (`b'·g` in `r`: their slip while
//! turning, normal driving that `wheel_yaw_ratio` only averages), which leaves `l` alone.

use crate::detect::wheel::ChannelChunk;
use crate::params::HeadingParams;
use nalgebra::{Matrix3, Vector3};

/// The bias errors each fit is repeated at: the one nearest no error, then eight from one end of
/// the interval to the other.
pub(super) const BIAS_POINTS: usize = 9;

/// The fits per bias error `β` (in the channel's noise per second; it moves `r` by `β·t` and `l`
/// by `β·ν·t`), each the least χ² over the onsets.
pub(super) struct ChannelFit {
    /// The gyro's error: `r = c·g + β₁·t·[k]`, `l = ν·(b·g + β₁·t·[k])` (its scale error `b`
    /// moves both, `c` is it and the encoders' `b'` together; a bias step `β₁` from chunk `k`,
    /// from the first chunk a bias error of any size); the translation unexplained.
    pub gyro: [f64; BIAS_POINTS],
    /// The wheel's error: `r = a·h·[k] + b'·g`, `rt = a·et·[k]` (one scale error in both), `l`
    /// noise; and the χ² the wheel's share explains beyond `b'·g` at that onset.
    pub wheel: [(f64, f64); BIAS_POINTS],
    /// The localization's fault: `l` then says nothing (nor of the bias), the gyro and the
    /// wheels are sound, so `r = b'·g + β₁·t` with `β₁` any bias error; the translation
    /// unexplained.
    pub localization: f64,
    /// The onsets tried (the window's chunks).
    pub onsets: usize,
}

/// How the localization–gyro residual enters: `ν` turns a gyro error in `r`'s units into the
/// radians it moves `l` by (the channel's noise over `wheel_yaw_ratio`), and `chunk_std` is one
/// chunk's standard deviation of `l` for the fits. The localization's heading error does not grow
/// with time, so a chunk's `l` is the difference of two errors and neighbours are negatively
/// correlated; twice the pair's `sum_std` over the window bounds that covariance's largest
/// eigenvalue (at most twice a chunk's variance), so the fits never read more from `l` than it
/// holds, whatever the pattern.
#[derive(Clone, Copy)]
pub(super) struct LocNoise {
    pub nu: f64,
    pub chunk_std: f64,
}

impl LocNoise {
    /// `None` when the config leaves it undefined (no channel noise or no `sum_std`).
    pub fn of(p: &HeadingParams) -> Option<LocNoise> {
        let nu = p.wheel_heading_noise_rad / p.wheel_yaw_ratio;
        let chunk_std = 2.0 * p.window_sum_std[1];
        (nu.is_finite() && nu > 0.0 && chunk_std > 0.0).then_some(LocNoise { nu, chunk_std })
    }
}

/// Sums over chunks, indexed by the constants below.
#[derive(Clone, Copy, Default)]
struct Sums([f64; 16]);

const RR: usize = 0;
const RH: usize = 1;
const HH: usize = 2;
const RG: usize = 3;
const GG: usize = 4;
const GT: usize = 5;
const RT: usize = 6;
const TT: usize = 7;
const HT: usize = 8;
const HG: usize = 9;
const TR: usize = 10;
const TE: usize = 11;
const EE: usize = 12;
const LL: usize = 13;
const LG: usize = 14;
const LT: usize = 15;

impl Sums {
    fn add(&mut self, c: &ChannelChunk, l: f64) {
        self.accumulate([
            c.r * c.r,
            c.r * c.h,
            c.h * c.h,
            c.r * c.g,
            c.g * c.g,
            c.g * c.t,
            c.r * c.t,
            c.t * c.t,
            c.h * c.t,
            c.h * c.g,
            c.rt * c.rt,
            c.rt * c.et,
            c.et * c.et,
            l * l,
            l * c.g,
            l * c.t,
        ]);
    }

    fn minus(&self, o: &Sums) -> Sums {
        let mut d = *self;
        d.accumulate(o.0.map(|t| -t));
        d
    }

    fn accumulate(&mut self, terms: [f64; 16]) {
        for (s, t) in self.0.iter_mut().zip(terms) {
            *s += t;
        }
    }
}

impl std::ops::Index<usize> for Sums {
    type Output = f64;

    fn index(&self, k: usize) -> &f64 {
        &self.0[k]
    }
}

/// Fits the three models to the window at each bias error of `betas`; `None` without chunks.
pub(super) fn channel_fit(
    chunks: impl Iterator<Item = ChannelChunk> + Clone,
    betas: [f64; BIAS_POINTS],
    loc: Option<LocNoise>,
) -> Option<ChannelFit> {
    // `l` in its chunk noise; `u` = ν/σ, what a unit of `r`'s gyro error moves it by.
    let (u, scale) = loc.map_or((0.0, 0.0), |m| (m.nu / m.chunk_std, 1.0 / m.chunk_std));
    let mut total = Sums::default();
    for c in chunks.clone() {
        total.add(&c, c.l * scale);
    }
    let mut fit = ChannelFit {
        gyro: [f64::INFINITY; BIAS_POINTS],
        wheel: [(f64::INFINITY, 0.0); BIAS_POINTS],
        localization: total[RR] + total[TR]
            - explained(
                [[total[GG], total[GT]], [total[GT], total[TT]]],
                [total[RG], total[RT]],
            ),
        onsets: 0,
    };
    let mut before = Sums::default();
    for c in chunks {
        fit.onsets += 1;
        // The fault from this chunk on: `s` holds the sums from here to the newest.
        let s = total.minus(&before);
        for ((g, w), beta) in fit.gyro.iter_mut().zip(fit.wheel.iter_mut()).zip(betas) {
            // The bias error taken out of `r` and `l`.
            let bl = beta * u;
            let rr = total[RR] + 2.0 * beta * total[RT] + beta * beta * total[TT];
            let ll = total[LL] + 2.0 * bl * total[LT] + bl * bl * total[TT];
            let rg = total[RG] + beta * total[GT];
            let ru = s[RT] + beta * s[TT];
            let lg = total[LG] + bl * total[GT];
            let lu = s[LT] + bl * s[TT];
            // Gyro: parameters (c, β₁, b); r on (g, t·[k], 0), l on (0, u·t·[k], u·g).
            let gyro = explained3(
                [
                    [total[GG], s[GT], 0.0],
                    [s[GT], s[TT] * (1.0 + u * u), u * u * s[GT]],
                    [0.0, u * u * s[GT], u * u * total[GG]],
                ],
                [rg, ru + u * lu, u * lg],
            );
            *g = g.min(rr + ll + total[TR] - gyro);
            // Wheel: parameters (a, b'); r on (h·[k], g), rt on (et·[k], 0).
            let rh = s[RH] + beta * s[HT];
            let xx = s[HH] + s[EE];
            if s[HH] > 0.0 && xx > 0.0 {
                let both = explained([[xx, s[HG]], [s[HG], total[GG]]], [rh + s[TE], rg]);
                let share = explained([[s[HH], s[HG]], [s[HG], total[GG]]], [rh, rg])
                    - explained([[total[GG], 0.0], [0.0, 0.0]], [rg, 0.0]);
                let chi = rr + ll + total[TR] - both;
                if chi < w.0 {
                    *w = (chi, share);
                }
            }
        }
        before.add(&c, c.l * scale);
    }
    (fit.onsets > 0).then_some(fit)
}

/// The [`BIAS_POINTS`] bias errors a fit is repeated at, within `[lo, hi]`.
pub(super) fn bias_points((lo, hi): (f64, f64)) -> [f64; BIAS_POINTS] {
    let mut p = [0.0_f64.clamp(lo.min(hi), hi.max(lo)); BIAS_POINTS];
    let last = (BIAS_POINTS - 2) as f64;
    for (k, v) in p[1..].iter_mut().enumerate() {
        *v = lo + (hi - lo) * k as f64 / last;
    }
    p
}

/// The χ² that least squares on two regressors explains (normal matrix `a`, right-hand side
/// `b`); a regressor that adds nothing (a singular matrix) is dropped.
fn explained(a: [[f64; 2]; 2], b: [f64; 2]) -> f64 {
    let one = |k: usize| {
        if a[k][k] > 0.0 {
            b[k] * b[k] / a[k][k]
        } else {
            0.0
        }
    };
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let both = if det > 1e-9 * a[0][0] * a[1][1] {
        (a[1][1] * b[0] * b[0] - 2.0 * a[0][1] * b[0] * b[1] + a[0][0] * b[1] * b[1]) / det
    } else {
        0.0
    };
    finite_or_zero(both.max(one(0)).max(one(1)))
}

/// [`explained`] on three regressors: the full fit (`bᵀ·a⁻¹·b`) when the matrix is well
/// conditioned, else the best fit on two of them.
fn explained3(a: [[f64; 3]; 3], b: [f64; 3]) -> f64 {
    let pair =
        |i: usize, j: usize| explained([[a[i][i], a[i][j]], [a[j][i], a[j][j]]], [b[i], b[j]]);
    let best_pair = pair(0, 1).max(pair(0, 2)).max(pair(1, 2));
    // `a` is symmetric, so nalgebra reading the rows as columns changes nothing.
    let m = Matrix3::from(a);
    let v = Vector3::from(b);
    if !(m.determinant() > 1e-9 * a[0][0] * a[1][1] * a[2][2]) {
        return best_pair;
    }
    let full = m.try_inverse().map_or(0.0, |inv| v.dot(&(inv * v)));
    finite_or_zero(full.max(best_pair))
}

fn finite_or_zero(e: f64) -> f64 {
    if e.is_finite() {
        e
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_regressors_explain_what_two_and_one_do_and_no_more_than_all() {
        // b = a·x for x = (1, −2, 0.5): the full fit explains bᵀx.
        let a = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 2.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [0, 1, 2].map(|i| (0..3).map(|j| a[i][j] * x[j]).sum::<f64>());
        let want: f64 = (0..3).map(|i| b[i] * x[i]).sum();
        assert!((explained3(a, b) - want).abs() < 1e-9 * want.abs().max(1.0));
        // A singular matrix falls back to the best pair.
        let s = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!((explained3(s, [1.0, 1.0, 2.0]) - 5.0).abs() < 1e-9);
        assert_eq!(explained3([[f64::NAN; 3]; 3], [1.0; 3]), 0.0);
    }
}
