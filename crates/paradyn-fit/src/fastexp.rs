//! `exp(x)` inlined into the inner sums ([`crate::inner::Sums::of`], one call per sample
//! per inner solve: 45 % of a fit's instructions through the C library's `exp`, whose
//! `errno` wrapper and call alone cost a third of it; issue 12).
//!
//! The table method of the C library's own `exp`: `x = k·ln2/N + r` with `N` = 128 and
//! `|r| ≤ ln2/256`, `exp(x) = 2^(k/N)·exp(r)`; `2^(k/N)` is `2^⌊k/N⌋` times a table entry
//! `2^(i/N)`, `exp(r) − 1` a degree-5 Taylor polynomial (truncation below 6·10⁻¹⁹
//! relative). Error at most about one ulp against the correctly rounded value (test:
//! `agrees_with_the_library_exp_to_an_ulp` measures it against the C library over
//! [−700, 700]). Outside [−700, 700] and for NaN the library's `exp` is called.
use std::sync::LazyLock;

/// Table entries.
pub const N: usize = 128;
/// `N / ln 2`.
const INV_LN2_N: f64 = N as f64 / std::f64::consts::LN_2;
/// `ln 2 / N` split in a high part with 21 trailing zero bits (so `k·HI` is exact for
/// |k| < 2²¹) and the rest (fdlibm's `ln2_hi` = 0x3fe62e42fee00000 and `ln2_lo` =
/// 0x3dea39ef35793c76, divided by `N`, exact).
const LN2_N_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000) / N as f64;
const LN2_N_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76) / N as f64;
/// Adding 1.5·2⁵² rounds to an integer held in the low mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;

/// `2^(i/N)`, i = 0 … N − 1.
static TABLE: LazyLock<[f64; N]> = LazyLock::new(|| std::array::from_fn(|i| (i as f64 / N as f64).exp2()));

/// The table, to be fetched once outside a loop of [`exp_with`] calls.
pub fn table() -> &'static [f64; N] {
    &TABLE
}

/// `exp(x)` with the table from [`table`].
#[inline(always)]
pub fn exp_with(table: &[f64; N], x: f64) -> f64 {
    if !(-700.0..=700.0).contains(&x) {
        return x.exp();
    }
    exp_in_range(table, x)
}

/// [`exp_with`] for `x` known to be in [−700, 700] (the caller checks the range of a
/// whole loop once).
#[inline(always)]
pub fn exp_in_range(table: &[f64; N], x: f64) -> f64 {
    let kd = x * INV_LN2_N + SHIFT;
    let k = (kd.to_bits() as i64).wrapping_sub(SHIFT.to_bits() as i64);
    let kd = kd - SHIFT;
    let r = (x - kd * LN2_N_HI) - kd * LN2_N_LO;
    let scale = f64::from_bits(
        table[(k & (N as i64 - 1)) as usize]
            .to_bits()
            .wrapping_add(((k >> 7) as u64) << 52),
    );
    let q = r + r * r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0))));
    scale + scale * q
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two positive finite doubles.
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn agrees_with_the_library_exp_to_an_ulp() {
        let t = table();
        let mut worst = 0;
        let mut rng = crate::synth::SplitMix64::new(7);
        for k in 0..2_000_000 {
            // A sweep over the range and random points near zero (where the fit's values lie).
            let x = if k % 2 == 0 {
                -700.0 + 1400.0 * f64::from(k) / 2_000_000.0
            } else {
                -40.0 * rng.uniform()
            };
            worst = worst.max(ulps(exp_with(t, x), x.exp()));
        }
        // Both are within an ulp of the exact value; they may round to neighbours.
        assert!(worst <= 1, "{worst} ulps");
        // Exact case: exp(0) = 1.
        assert_eq!(exp_with(t, 0.0), 1.0);
        assert_eq!(exp_with(t, -0.0), 1.0);
        // Outside the table's range: the library's exp (0, ∞, NaN as it says).
        assert_eq!(exp_with(t, -800.0), 0.0);
        assert_eq!(exp_with(t, f64::NEG_INFINITY), 0.0);
        assert!(exp_with(t, f64::NAN).is_nan());
        assert_eq!(exp_with(t, 710.0), f64::INFINITY);
    }
}
