//! The encoders' own word: with more wheels than the body has freedoms, the travel no rigid
//! motion explains is the encoders' alone — neither the localization nor the gyro enters it, and
//! neither's bias. A wheel whose reading is scaled leaves `q = s·e` in it, chunk by chunk, from
//! its onset on; normal driving leaves noise. It names the encoders; its silence says nothing
//! (a wheel whose controller drives by the same faulty reading keeps the four consistent, and a
//! physical wheel fault — a worn tyre, slip — is never in the readings' disagreement).

use super::HeadingTest;
use crate::detect::wheel::{ConsistencyChunk, ConsistencyWindow};

/// The χ² one scale error explains beyond the band `(lo, hi)` of normal ones, from the sums
/// `Σq·e` and `Σe²`: the fit's excess over the nearer edge (0 inside the band or without travel).
pub fn beyond_band(qe: f64, ee: f64, (lo, hi): (f64, f64)) -> f64 {
    if !(ee > 0.0) {
        return 0.0;
    }
    let excess = (qe - hi * ee).max(lo * ee - qe).max(0.0);
    let x = excess * excess / ee;
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// The best fit of one scale error beyond `band` from some chunk on: the χ² it explains and the
/// onsets tried.
pub(super) fn consistency_fit(
    chunks: impl Iterator<Item = ConsistencyChunk> + Clone,
    band: (f64, f64),
) -> Option<(f64, usize)> {
    let (mut qe, mut ee) = (0.0, 0.0);
    for c in chunks.clone() {
        qe += c.q * c.e;
        ee += c.e * c.e;
    }
    let (mut best, mut onsets) = (0.0_f64, 0);
    // From each chunk on: the totals less what came before it.
    for c in chunks {
        onsets += 1;
        best = best.max(beyond_band(qe, ee, band));
        qe -= c.q * c.e;
        ee -= c.e * c.e;
    }
    (onsets > 0).then_some((best, onsets))
}

impl HeadingTest {
    /// The encoders' consistency names them: on some wheel, one scale error of its reading beyond
    /// the normal band from some chunk on explains the residual no rigid motion does by `attribution_z` and by
    /// `attribution_margin` (in χ²: the other sources' hypotheses leave all of it to noise),
    /// after the look-elsewhere over the onsets and the wheels, 2·ln(onsets·wheels).
    pub(super) fn consistency_names_encoders(&self, w: &ConsistencyWindow<'_>) -> bool {
        let z = self.p.attribution_z.max(self.p.attribution_margin);
        let bar = z * z;
        (0..w.wheels()).any(|i| {
            consistency_fit(w.chunks(i), w.band()).is_some_and(|(explained, onsets)| {
                let look = 2.0 * ((onsets * w.wheels().max(1)) as f64).ln();
                explained >= bar + look
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detect::wheel::{Consistency, WheelSpace};
    use crate::kinematics::MAX_WHEELS;

    /// A wheel test over the omni base's four wheels with the consistency on (noise 1 mm per
    /// chunk), fed 40 chunks of driving that reverses every 3 chunks; wheel 2's reading is scaled
    /// by `1 + eps` from chunk 20 on, and every wheel reads `wobble` of pseudo-random extra.
    fn window_after(eps: f64, wobble: f64) -> (WheelSpace, HeadingTest) {
        let k = crate::testing::omni4();
        let mut w = WheelSpace::new(4, &crate::testing::detectors());
        w.set_consistency(Consistency {
            projector: k.consistency_projector(),
            noise_m: 0.001,
        });
        for c in 0..40 {
            let d = if (c / 3) % 2 == 0 { 0.03 } else { -0.03 };
            for step in 0..10 {
                let mut rad = [0.0; MAX_WHEELS];
                k.wheels_from_body([d, 0.5 * d, 0.0], &mut rad);
                let mut travel: [f64; MAX_WHEELS] = std::array::from_fn(|i| {
                    let noise = ((c * 31 + step * 7 + i * 13) % 11) as f64 / 5.0 - 1.0;
                    rad[i] * k.radii().get(i).copied().unwrap_or(0.0) + wobble * noise
                });
                let implied = travel;
                if c >= 20 {
                    travel[2] *= 1.0 + eps;
                }
                w.update(100_000_000, &travel, &implied, None);
            }
        }
        let h = HeadingTest::new(&crate::testing::heading());
        (w, h)
    }

    #[test]
    fn a_scaled_reading_names_the_encoders_and_normal_wobble_does_not() {
        let (w, h) = window_after(-0.1, 0.0003);
        let c = w.consistency_window().expect("on");
        assert!(h.consistency_names_encoders(&c));
        // The scaled wheel's chunks read q = s·e with s = ε/(1 + ε).
        let last = c.chunks(2).last().expect("chunks");
        assert!((last.q / last.e - (-0.1 / 0.9)).abs() < 0.02, "{last:?}");
        // No fault, or a scale error inside detectors.wheel.seq_margin (0.01 here): nothing named.
        for eps in [0.0, 0.005, -0.005] {
            let (w, h) = window_after(eps, 0.0003);
            let c = w.consistency_window().expect("on");
            assert!(!h.consistency_names_encoders(&c), "{eps}");
        }
        // It needs no gyro: a test that has had none since its reset names the encoders from it,
        // and without it says why it cannot.
        let (w, h) = window_after(-0.1, 0.0003);
        let body = |consistency| crate::detect::heading::BodyEvidence {
            translation_z: 0.0,
            single_wheel: false,
            in_heading: false,
            channels: [None; MAX_WHEELS],
            consistency,
        };
        assert_eq!(
            h.attribute(&body(w.consistency_window())),
            crate::detect::heading::Attribution::Encoders
        );
        assert_eq!(
            h.attribute(&body(None)),
            crate::detect::heading::Attribution::Ambiguous(faultmon_contract::ambiguous::NO_GYRO)
        );
        // Off without its noise.
        let w = WheelSpace::new(4, &crate::testing::detectors());
        assert!(w.consistency_window().is_none());
    }

    fn chunks(v: &[(f64, f64)]) -> impl Iterator<Item = ConsistencyChunk> + Clone + '_ {
        v.iter().map(|&(q, e)| ConsistencyChunk { q, e })
    }

    #[test]
    fn the_fit_finds_the_onset_and_reads_noise_as_noise() {
        // Noise of one σ alternating: nothing explained beyond a χ² of a few.
        let noise: Vec<_> = (0..9)
            .map(|k| (if k % 2 == 0 { 1.0 } else { -1.0 }, 10.0))
            .collect();
        let (x, onsets) = consistency_fit(chunks(&noise), (0.0, 0.0)).expect("chunks");
        assert!(onsets == 9 && x < 2.0, "{x}");
        // From chunk 6 on, q = −0.5·e on a wheel travelling 10σ per chunk (ε ≈ −0.33).
        let mut fault = noise.clone();
        for c in fault[6..].iter_mut() {
            c.0 = -5.0;
        }
        let (x, _) = consistency_fit(chunks(&fault), (0.0, 0.0)).expect("chunks");
        assert!(x > 70.0, "{x}");
        // A wheel standing still says nothing, whatever its residual.
        let still: Vec<_> = (0..9).map(|_| (3.0, 0.0)).collect();
        assert_eq!(consistency_fit(chunks(&still), (0.0, 0.0)), Some((0.0, 9)));
        assert_eq!(consistency_fit(chunks(&[]), (0.0, 0.0)), None);
        // Within the band of normal scale errors, the fault explains nothing; beyond it, the excess.
        let (x_in, _) = consistency_fit(chunks(&fault), (-0.6, 0.1)).expect("chunks");
        let (x_edge, _) = consistency_fit(chunks(&fault), (-0.25, 0.1)).expect("chunks");
        assert!(
            x_in == 0.0 && x_edge > 15.0 && x_edge < x,
            "{x_in} {x_edge} {x}"
        );
        let nan = [(f64::NAN, 1.0)];
        assert_eq!(consistency_fit(chunks(&nan), (0.0, 0.0)), Some((0.0, 1)));
    }
}
