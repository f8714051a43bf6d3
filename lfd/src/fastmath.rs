//! A branch-free `exp` for the E-step's hot loop: written so the compiler can vectorise it,
//! accurate to a few ulp, which is far below what responsibilities need.

const LOG2_E: f64 = std::f64::consts::LOG2_E;
const LN2_HI: f64 = 6.931_471_803_691_238e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1.5·2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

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
    let mut p = 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^n from the integer in the low bits of `shifted` (n ∈ [−1022, 0]).
    let bits = shifted.to_bits().wrapping_add(1023) << 52;
    if keep { p * f64::from_bits(bits) } else { 0.0 }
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
}
