//! Sine and cosine for forward kinematics: branch-free and inlined, so a
//! whole joint vector is done in one pass the compiler can vectorise,
//! instead of one libm call per joint.
//!
//! The angle is reduced to r ∈ [−π/4, π/4] by a multiple n of π/2 in three
//! parts (the first two with 33 significant bits, so n·part is exact for
//! |n| < 2²⁰), then sin r and cos r are Taylor polynomials to r¹⁵ and r¹⁶,
//! whose truncation errors ((π/4)¹⁷/17! ≈ 5·10⁻¹⁷, (π/4)¹⁸/18! ≈ 2·10⁻¹⁸)
//! are below half an ulp. Angles beyond [`REDUCED_RANGE`] fall back to the
//! standard library.

/// π/2 in three parts: the first two to 33 significant bits.
const HALF_PI: [f64; 3] = [
    1.570_796_326_734_125_6,
    6.077_100_506_303_966e-11,
    2.022_266_248_795_950_6e-21,
];

/// |x| up to which the three-part reduction is exact enough (n < 2²⁰).
pub(super) const REDUCED_RANGE: f64 = 1.0e5;

/// sin r and cos r for |r| ≤ π/4.
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let (z2, z4) = (z * z, z * z * (z * z));
    // sin r = r + r z S(z), cos r = 1 + z C(z), with 1/k! coefficients;
    // S and C by Estrin's scheme (short dependency chains).
    let s = (-1.0 / 6.0 + z * (1.0 / 120.0))
        + z2 * (-1.0 / 5040.0 + z * (1.0 / 362_880.0))
        + z4 * ((-1.0 / 39_916_800.0 + z * (1.0 / 6_227_020_800.0))
            + z2 * (-1.0 / 1_307_674_368_000.0));
    let c = (-0.5 + z * (1.0 / 24.0))
        + z2 * (-1.0 / 720.0 + z * (1.0 / 40_320.0))
        + z4 * ((-1.0 / 3_628_800.0 + z * (1.0 / 479_001_600.0))
            + z2 * (-1.0 / 87_178_291_200.0 + z * (1.0 / 20_922_789_888_000.0)));
    (r + r * z * s, 1.0 + z * c)
}

/// (sin x, cos x) for |x| ≤ [`REDUCED_RANGE`], without branches.
#[inline(always)]
fn reduced_sin_cos(x: f64) -> (f64, f64) {
    // Round to nearest by adding and removing 1.5·2⁵² (exact for |n| < 2⁵¹;
    // `f64::round` would be a libm call on baseline x86-64).
    // The low mantissa bits of the shifted value are n's, two's complement.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let shifted = x * std::f64::consts::FRAC_2_PI + SHIFTER;
    let n = shifted - SHIFTER;
    let r = ((x - n * HALF_PI[0]) - n * HALF_PI[1]) - n * HALF_PI[2];
    let (s, c) = kernel(r);
    // x = r + n π/2: rotate (s, c) by the quadrant n mod 4.
    let quadrant = shifted.to_bits() & 3;
    let (sin, cos) = if quadrant & 1 == 0 { (s, c) } else { (c, -s) };
    if quadrant & 2 == 0 {
        (sin, cos)
    } else {
        (-sin, -cos)
    }
}

/// Writes (sin x, cos x) of every angle of `angles` into `out` (same
/// length).
pub(super) fn sin_cos_all(angles: &[f64], out: &mut [(f64, f64)]) {
    let mut wide = false;
    for (slot, &x) in out.iter_mut().zip(angles) {
        *slot = reduced_sin_cos(x);
        wide |= x.abs() > REDUCED_RANGE || x.is_nan();
    }
    if wide {
        for (slot, &x) in out.iter_mut().zip(angles) {
            if x.abs() > REDUCED_RANGE || x.is_nan() {
                *slot = x.sin_cos();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite values.
    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * a.abs().max(b.abs()).max(f64::MIN_POSITIVE))
    }

    #[test]
    fn agrees_with_the_standard_library_to_a_few_ulps() {
        // Dense near the quadrant boundaries and over the joint range, plus
        // wide angles up to the reduced range.
        let mut angles: Vec<f64> = (-20_000..=20_000).map(|k| k as f64 * 1.0e-3).collect();
        for k in -8..=8 {
            let edge = k as f64 * std::f64::consts::FRAC_PI_4;
            angles.extend([edge, edge + 1e-12, edge - 1e-12, edge + 1e-7]);
        }
        angles.extend([1e3 + 0.1, -4.0e4 + 0.37, 99_999.9, 1e-300, 0.0, -0.0]);
        let mut out = vec![(0.0, 0.0); angles.len()];
        sin_cos_all(&angles, &mut out);
        for (&x, &(s, c)) in angles.iter().zip(&out) {
            let (s0, c0) = x.sin_cos();
            // Relative to the value, or absolute near a zero (where the
            // reduction's last bits dominate).
            assert!(
                ulps(s, s0) <= 2.0 || (s - s0).abs() < 4e-16 * x.abs().max(1.0),
                "sin {x}: {s} vs {s0}"
            );
            assert!(
                ulps(c, c0) <= 2.0 || (c - c0).abs() < 4e-16 * x.abs().max(1.0),
                "cos {x}: {c} vs {c0}"
            );
        }
    }

    #[test]
    fn known_values_are_exact_or_nearly() {
        let angles = [
            0.0,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            -std::f64::consts::FRAC_PI_6,
        ];
        let mut out = [(0.0, 0.0); 4];
        sin_cos_all(&angles, &mut out);
        assert_eq!(out[0], (0.0, 1.0));
        assert!((out[1].0 - 1.0).abs() <= f64::EPSILON && out[1].1.abs() < 1e-16);
        assert!(out[2].0.abs() < 2e-16 && (out[2].1 + 1.0).abs() <= f64::EPSILON);
        assert!((out[3].0 + 0.5).abs() <= f64::EPSILON);
        assert!((out[3].1 - 3f64.sqrt() / 2.0).abs() <= f64::EPSILON);
    }

    #[test]
    fn wide_and_invalid_angles_fall_back_to_the_standard_library() {
        let angles = [1e9 + 0.5, -3e7, f64::INFINITY, f64::NAN, 0.25];
        let mut out = [(0.0, 0.0); 5];
        sin_cos_all(&angles, &mut out);
        assert_eq!(out[0], (1e9_f64 + 0.5).sin_cos());
        assert_eq!(out[1], (-3e7_f64).sin_cos());
        assert!(out[2].0.is_nan() && out[3].1.is_nan());
        assert!(ulps(out[4].0, 0.25_f64.sin()) <= 1.0);
    }
}
