//! The standard normal distribution, computed so that tail probabilities keep their precision.
//!
//! `Φ(z) = erfc(−z/√2)/2` never subtracts from 1, so `Φ(−40)` is ≈ 4e−350 → 0 only below the
//! smallest double, not at 1e−16 as `1 − Φ(40)` would be. The paper's probability
//! `P = Φ(Z+) − Φ(Z−)` is computed from whichever tail keeps it accurate.

use std::f64::consts::FRAC_1_SQRT_2;

/// Cumulative distribution `Φ(z) = P(Z ≤ z)`.
pub fn phi(z: f64) -> f64 {
    0.5 * libm::erfc(-z * FRAC_1_SQRT_2)
}

/// Upper tail `Q(z) = P(Z > z) = Φ(−z)`.
pub fn upper_tail(z: f64) -> f64 {
    0.5 * libm::erfc(z * FRAC_1_SQRT_2)
}

/// `P(lo ≤ Z ≤ hi) = Φ(hi) − Φ(lo)` for `lo ≤ hi`, accurate when the answer is tiny.
///
/// When both bounds sit in the upper tail the difference of two upper tails is used; in the lower
/// tail, of two lower tails; otherwise `1 − Q(hi) − Φ(lo)`, which has no cancellation either.
/// NaN bounds give NaN; the caller decides what NaN means (the detectors treat it as a fault).
pub fn prob_between(lo: f64, hi: f64) -> f64 {
    if lo.is_nan() || hi.is_nan() {
        return f64::NAN;
    }
    if hi <= lo {
        return 0.0;
    }
    let p = if lo >= 0.0 {
        upper_tail(lo) - upper_tail(hi)
    } else if hi <= 0.0 {
        phi(hi) - phi(lo)
    } else {
        1.0 - upper_tail(hi) - phi(lo)
    };
    p.clamp(0.0, 1.0)
}

/// The `z` with `Q(z) = p`, for `0 < p < 1` (NaN otherwise).
///
/// Used only when thresholds are derived from a false-alarm rate, never per sample: Acklam's
/// rational approximation refined by two Newton steps on `Q`, good to ~1e−15 relative.
pub fn upper_quantile(p: f64) -> f64 {
    if !(p > 0.0 && p < 1.0) {
        return f64::NAN;
    }
    // Acklam: quantile of Φ at q = 1 − p, computed from p without forming 1 − p in the tail.
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let tail = |t: f64| {
        let q = (-2.0 * t.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    // `tail(t)` is Acklam's lower-tail quantile Φ⁻¹(t) (negative); Q⁻¹(p) = −Φ⁻¹(p).
    let mut z = if p < 0.02425 {
        -tail(p)
    } else if p > 1.0 - 0.02425 {
        tail(1.0 - p)
    } else {
        let q = 0.5 - p; // quantile of Φ at 1 − p, mid region
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    };
    for _ in 0..2 {
        // Newton on f(z) = Q(z) − p, f' = −pdf(z); relative form for the tail.
        let pdf = (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt();
        if pdf <= 0.0 {
            break;
        }
        z += (upper_tail(z) - p) / pdf;
    }
    z
}

#[cfg(test)]
#[allow(clippy::excessive_precision)] // reference values are quoted to the digits mpmath gave
mod tests {
    use super::*;

    /// Reference values computed independently with mpmath at 50 digits:
    /// `Q(lo) − Q(hi)` with `Q(z) = erfc(z/√2)/2` (lower tail by symmetry).
    const LOWER_TAIL_37: f64 = 5.725_571_176_471_046_7e-300;
    const REFERENCE: &[(f64, f64, f64)] = &[
        (-1.0, 1.0, 0.682_689_492_137_085_9),
        (-3.0, 3.0, 0.997_300_203_936_739_81),
        (0.0, 1.0, 0.341_344_746_068_542_95),
        (1.0, 2.0, 0.135_905_121_983_277_84),
        (5.0, 6.0, 2.856_649_842_341_562_1e-7),
        (7.0, 8.0, 1.279_190_447_828_407_8e-12),
        (10.0, 11.0, 7.619_661_958_203_076_2e-24),
        (20.0, 21.0, 2.753_624_115_326_955_7e-89),
        (-9.0, -8.0, 6.219_831_985_865_830_3e-16),
        (-37.5, -37.0, LOWER_TAIL_37),
        (-0.001, 0.001, 7.978_844_278_221_251_9e-4),
        (3.0, 3.000_001, 4.431_841_764_790_771_3e-9),
    ];

    #[test]
    fn matches_high_precision_reference_including_far_tails() {
        for &(lo, hi, want) in REFERENCE {
            let got = prob_between(lo, hi);
            let rel = ((got - want) / want).abs();
            assert!(
                rel < 1e-9,
                "P({lo} ≤ Z ≤ {hi}) = {got:e}, want {want:e} (rel {rel:e})"
            );
        }
    }

    #[test]
    fn degenerate_and_nan() {
        assert_eq!(prob_between(1.0, 1.0), 0.0);
        assert_eq!(prob_between(2.0, 1.0), 0.0);
        assert!(prob_between(f64::NAN, 1.0).is_nan());
        assert_eq!(prob_between(f64::NEG_INFINITY, f64::INFINITY), 1.0);
        assert_eq!(prob_between(50.0, f64::INFINITY), 0.0);
    }

    #[test]
    fn quantile_inverts_the_tail() {
        for p in [0.5, 0.1, 0.01, 1e-3, 1e-6, 1e-9, 1e-12, 1e-15, 0.9, 0.999] {
            let z = upper_quantile(p);
            let back = upper_tail(z);
            assert!(
                ((back - p) / p).abs() < 1e-10,
                "p {p:e}: z {z} back {back:e}"
            );
        }
        assert!(upper_quantile(0.0).is_nan() && upper_quantile(1.0).is_nan());
    }
}
