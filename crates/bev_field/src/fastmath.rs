//! Branch-free `exp` for f32 slices that the compiler vectorizes (baseline SSE2, no intrinsics).
//!
//! Cody-Waite range reduction x = n ln2 + r, |r| <= ln2/2, then the Cephes polynomial for e^r and
//! 2^n assembled in the exponent bits. Relative error below 3e-7 over [-87, 88]; inputs are
//! clamped to that range first (so e^-1000 gives e^-87 ~ 1.6e-38, negligible in any softmax).

const LOG2E: f32 = std::f32::consts::LOG2_E;
const LN2_HI: f32 = 0.693_359_4;
const LN2_LO: f32 = -2.121_944_4e-4;
const LO: f32 = -87.0;
const HI: f32 = 88.0;
const ROUNDER: f32 = 12_582_912.0;

/// e^x for one value; the same arithmetic as [`exp_slice`].
#[inline(always)]
pub fn exp_f32(x: f32) -> f32 {
    let x = x.clamp(LO, HI);
    // Round to nearest with the 1.5 * 2^23 trick: baseline SSE2 has no vector round instruction,
    // and `f32::round` would become a scalar libm call that stops vectorization.
    let n = (x * LOG2E + ROUNDER) - ROUNDER;
    exp_reduced(x, n)
}

/// e^x for x <= 0 (softmax weights): one clamp fewer than [`exp_f32`].
#[inline(always)]
pub fn exp_nonpos(x: f32) -> f32 {
    let x = x.max(LO);
    let n = (x * LOG2E + ROUNDER) - ROUNDER;
    exp_reduced(x, n)
}

/// e^x given n = round(x / ln2), with x in [-87, 88].
#[inline(always)]
#[allow(clippy::excessive_precision)] // the published Cephes coefficients, kept verbatim
fn exp_reduced(x: f32, n: f32) -> f32 {
    let r = x - n * LN2_HI - n * LN2_LO;
    // Taylor/minimax coefficients of e^r on [-ln2/2, ln2/2] (Cephes expf).
    let p = 1.987_569_1e-4_f32;
    let p = p * r + 1.398_199_9e-3;
    let p = p * r + 8.333_452e-3;
    let p = p * r + 4.166_579_6e-2;
    let p = p * r + 1.666_666_5e-1;
    let p = p * r + 5.000_000_1e-1;
    let e_r = (p * r * r) + r + 1.0;
    // SAFETY: x is clamped to [-87, 88], so n is an integer in [-126, 127] and fits an i32.
    let ni = unsafe { n.to_int_unchecked::<i32>() };
    let bits = ((ni + 127) as u32) << 23;
    e_r * f32::from_bits(bits)
}

/// out[i] = e^(x[i] - shift).
#[inline]
pub fn exp_shifted(x: &[f32], shift: f32, out: &mut [f32]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = exp_f32(v - shift);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn matches_std_exp(x in -87.0f32..88.0) {
            let got = exp_f32(x) as f64;
            let want = (x as f64).exp();
            prop_assert!(((got - want) / want).abs() < 3e-7, "x={x} got={got} want={want}");
        }
    }

    #[test]
    fn limits() {
        assert_eq!(exp_f32(0.0), 1.0);
        assert!(exp_f32(-200.0) < 1e-37);
        assert!(exp_f32(-86.9) > 0.0);
        assert!(exp_f32(1000.0).is_finite());
    }
}
