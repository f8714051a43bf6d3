//! Branch-free `exp`, `ln` and a rough cube root for the hot loops (the E-step, foot
//! points): floating-point and 64-bit shift/add operations only, so that the compiler can
//! vectorise the loops that call them (SSE2 has no 64-bit integer division, multiply-high
//! or float conversion); `exp` and `ln` are accurate to a few ulp.

const LOG2_E: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1.5·2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// `x = 2^e · m` for finite `x > 0`: `(e, m)` with `m ∈ [1, 2)`, read off the bits (the
/// exponent field turned into a float by the 2^52 trick, no integer conversion).
#[inline(always)]
fn exponent_and_mantissa(x: f64) -> (f64, f64) {
    let bits = x.to_bits();
    let biased = f64::from_bits((bits >> 52) | 0x4330_0000_0000_0000) - TWO_52;
    let mantissa = f64::from_bits((bits & 0x000F_FFFF_FFFF_FFFF) | 0x3FF0_0000_0000_0000);
    (biased - 1023.0, mantissa)
}

/// `2^n` for `shifted = n + ROUNDER` with the integer `n` in its low mantissa bits
/// (`n ∈ [−1022, 1023]`).
#[inline(always)]
fn power_of_two(shifted: f64) -> f64 {
    f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52)
}

/// The polynomial with `coefficients` (highest degree first, at least one) at `x`, by
/// Horner's rule. The array's length is known at compile time, so the loop unrolls into the
/// same chain of multiply-adds as writing it out.
#[inline(always)]
fn horner<const N: usize>(x: f64, coefficients: &[f64; N]) -> f64 {
    let mut p = coefficients[0];
    for &c in &coefficients[1..] {
        p = p * x + c;
    }
    p
}

/// Below this argument `exp_nonpositive` returns exactly 0.
pub const EXP_CUTOFF: f64 = -600.0;

/// `e^x` for `x ≤ 0` (positive arguments are clamped to 0), and exactly 0 below
/// [`EXP_CUTOFF`]. The cut-off matters for speed, not accuracy: responsibilities near e^−708
/// make every later product a subnormal number, which the processor handles a hundred times
/// slower, while a weight of e^−600 changes no sum.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let keep = x >= EXP_CUTOFF;
    let x = x.clamp(EXP_CUTOFF, 0.0);
    let shifted = x * LOG2_E + ROUNDER;
    let n = shifted - ROUNDER;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    // Taylor series to degree 12 on |r| ≤ ln2/2: truncation error below 2e-16.
    let p = horner(
        r,
        &[
            1.0 / 479_001_600.0,
            1.0 / 39_916_800.0,
            1.0 / 3_628_800.0,
            1.0 / 362_880.0,
            1.0 / 40_320.0,
            1.0 / 5_040.0,
            1.0 / 720.0,
            1.0 / 120.0,
            1.0 / 24.0,
            1.0 / 6.0,
            0.5,
            1.0,
            1.0,
        ],
    );
    if keep { p * power_of_two(shifted) } else { 0.0 }
}

/// A cube root of `x ≥ 0` to within about 3 %, exactly 0 at 0; only a starting point.
/// `2^(log2(x)/3)` with `log2` read off the bits (exponent plus mantissa − 1) and `2^f` by a
/// quadratic.
#[inline(always)]
pub fn rough_cbrt(x: f64) -> f64 {
    let (exponent, mantissa) = exponent_and_mantissa(x);
    let third = (exponent + (mantissa - 1.0)) / 3.0;
    let shifted = third + ROUNDER;
    let whole = shifted - ROUNDER;
    let f = third - whole;
    let fraction = 1.0 + f * (std::f64::consts::LN_2 + f * 0.240_226_506_959_100_7);
    if x > 0.0 {
        fraction * power_of_two(shifted)
    } else {
        0.0
    }
}

/// `ln x` for finite `x ≥ 1`, to a few ulp: `x = 2^e m` with `m ∈ [√½, √2)`, then
/// `ln m = 2 atanh((m − 1)/(m + 1))` by its series, `|s| ≤ 0.172`, to `s^21`.
#[inline(always)]
pub fn ln_at_least_one(x: f64) -> f64 {
    let (exponent, m) = exponent_and_mantissa(x);
    let high = m > std::f64::consts::SQRT_2;
    let m = if high { 0.5 * m } else { m };
    let e = exponent + if high { 1.0 } else { 0.0 };
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let p = horner(
        s2,
        &[
            1.0 / 21.0,
            1.0 / 19.0,
            1.0 / 17.0,
            1.0 / 15.0,
            1.0 / 13.0,
            1.0 / 11.0,
            1.0 / 9.0,
            1.0 / 7.0,
            1.0 / 5.0,
            1.0 / 3.0,
        ],
    );
    let ln_m = 2.0 * s + 2.0 * s * s2 * p;
    e * LN2_HI + (ln_m + e * LN2_LO)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_standard_exp() {
        let mut worst: f64 = 0.0;
        for i in 0..200_000 {
            let x = -(i as f64) * 600.0 / 200_000.0;
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst < 1e-14, "relative error {worst}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-600.5), 0.0);
        assert_eq!(exp_nonpositive(-1e6), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
    }

    #[test]
    fn the_branch_free_logarithm_matches_the_library() {
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let x = 10f64.powf(300.0 * i as f64 / 100_000.0);
            let (a, b) = (ln_at_least_one(x), x.ln());
            worst = worst.max((a - b).abs() / b.max(1e-300));
            let y = 1.0 + i as f64 * 1e-5;
            let (a, b) = (ln_at_least_one(y), y.ln());
            if b > 0.0 {
                worst = worst.max((a - b).abs() / b);
            }
        }
        assert!(worst <= 4e-16, "worst relative error {worst:e}");
        assert_eq!(ln_at_least_one(1.0), 0.0);
    }

    #[test]
    fn the_rough_cube_root_is_within_three_percent() {
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let x = 10f64.powf(-300.0 + 600.0 * i as f64 / 100_000.0);
            worst = worst.max((rough_cbrt(x) / x.cbrt() - 1.0).abs());
        }
        assert!(worst <= 0.03, "worst relative error {worst:e}");
        assert_eq!(rough_cbrt(0.0), 0.0);
        assert_eq!(rough_cbrt(1.0), 1.0);
    }
}
