//! The canopy filling law of the paper (eqs. 13 and 14), in dimensional form.
//!
//! `S*(τ) = A·τ^B + (1 − A)·τ²` for `0 < τ < 1`, 0 before and 1 after, with
//! `τ = (t − t_s)/t_f` and the filling time `t_f = C·√S / V0` (eq. 14 made
//! dimensional: `V0` is the air-relative speed at the start of filling).

/// The filling constants of one canopy: `A`, `B ≥ 1` and `C > 0` (paper Table 4).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FillingConstants {
    /// Weight of the `τ^B` term (eq. 13).
    pub a: f64,
    /// Exponent of the leading term (eq. 13), `B ≥ 1`.
    pub b: f64,
    /// Dimensionless filling constant of eq. 14, `C > 0`.
    pub c: f64,
}

impl FillingConstants {
    /// Filling time `t_f = C·√S / V0` in s, for canopy area `S` (m²) and speed `V0` (m/s).
    pub fn fill_time(&self, canopy_area: f64, v0: f64) -> f64 {
        self.c * canopy_area.sqrt() / v0
    }

    /// Area ratio `S*(τ)` of eq. 13: 0 for `τ ≤ 0`, 1 for `τ ≥ 1`.
    pub fn s_star(&self, tau: f64) -> f64 {
        s_star(self.a, self.b, tau)
    }

    /// `dS*/dτ`: `A·B·τ^(B−1) + 2(1 − A)·τ` inside `(0, 1)`, 0 outside.
    pub fn s_star_rate(&self, tau: f64) -> f64 {
        s_star_rate(self.a, self.b, tau)
    }
}

/// Area ratio `S*(τ) = A·τ^B + (1 − A)·τ²` (eq. 13), clamped to 0 before and 1 after filling.
pub fn s_star(a: f64, b: f64, tau: f64) -> f64 {
    if tau <= 0.0 {
        0.0
    } else if tau >= 1.0 {
        1.0
    } else {
        a * tau.powf(b) + (1.0 - a) * tau * tau
    }
}

/// `dS*/dτ = A·B·τ^(B−1) + 2(1 − A)·τ` inside `(0, 1)`, 0 outside.
pub fn s_star_rate(a: f64, b: f64, tau: f64) -> f64 {
    if tau <= 0.0 || tau >= 1.0 {
        0.0
    } else {
        a * b * tau.powf(b - 1.0) + 2.0 * (1.0 - a) * tau
    }
}

/// `B` as a small integer when it is one (the paper's 2 and 3), so that [`polynomial_and_rate`]
/// can take its power by multiplication.
pub fn integer_exponent(b: f64) -> Option<i32> {
    (b == b.round() && (1.0..=16.0).contains(&b)).then_some(b as i32)
}

/// `S*` and `dS*/dτ` of the polynomial of eq. 13 at `τ` clamped to `[0, 1]`, sharing one
/// power of `τ`: the simulator's hot path inside a filling piece. At `τ = 1` it gives the
/// left limit of the rate, `A·B + 2(1 − A)` (the end of filling is a breakpoint, and a load
/// that jumps there counts its left limit). `b_int` is [`integer_exponent`]`(b)`.
#[inline]
pub fn polynomial_and_rate(a: f64, b: f64, b_int: Option<i32>, tau: f64) -> (f64, f64) {
    let tau = tau.clamp(0.0, 1.0);
    // τ^(B−1)
    let p = match b_int.map(|n| n - 1) {
        Some(0) => 1.0,
        Some(1) => tau,
        Some(2) => tau * tau,
        Some(n) => tau.powi(n),
        None => tau.powf(b - 1.0),
    };
    with_power(a, b, tau, p)
}

/// [`polynomial_and_rate`] for `B` = 1, 2 or 3 (`b_int` is `Some(B)`): the same numbers,
/// with `τ^(B−1)` by at most one multiplication, no call. Panics for another `B` (the caller
/// chooses it for these only).
#[inline(always)]
pub fn polynomial_and_rate_low(a: f64, b: f64, b_int: Option<i32>, tau: f64) -> (f64, f64) {
    let tau = tau.clamp(0.0, 1.0);
    let p = match b_int {
        Some(1) => 1.0,
        Some(2) => tau,
        Some(3) => tau * tau,
        _ => unreachable!("B = {b} is not 1, 2 or 3"),
    };
    with_power(a, b, tau, p)
}

/// `S*` and `dS*/dτ` at `τ ∈ [0, 1]` from `p = τ^(B−1)`.
#[inline(always)]
fn with_power(a: f64, b: f64, tau: f64, p: f64) -> (f64, f64) {
    (
        a * p * tau + (1.0 - a) * tau * tau,
        a * b * p + 2.0 * (1.0 - a) * tau,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_and_clamping() {
        for &(a, b) in &[(1.0, 2.0), (1.0, 3.0), (0.3, 1.5), (1.4, 4.0)] {
            assert_eq!(s_star(a, b, -0.5), 0.0);
            assert_eq!(s_star(a, b, 0.0), 0.0);
            assert_eq!(s_star(a, b, 1.0), 1.0);
            assert_eq!(s_star(a, b, 3.0), 1.0);
            // The polynomial itself reaches 1 at τ = 1 for any A: A + (1 − A) = 1.
            let just_below = s_star(a, b, 1.0 - 1e-12);
            assert!((just_below - 1.0).abs() < 1e-10);
        }
    }

    #[test]
    fn paper_drag_chute_is_a_cube() {
        // A = 1, B = 3: S* = τ³ exactly.
        for i in 1..10 {
            let tau = f64::from(i) / 10.0;
            assert!((s_star(1.0, 3.0, tau) - tau.powi(3)).abs() < 1e-15);
            assert!((s_star_rate(1.0, 3.0, tau) - 3.0 * tau * tau).abs() < 1e-14);
        }
    }

    #[test]
    fn rate_is_the_derivative() {
        // Central difference of S* against the closed-form derivative.
        for &(a, b) in &[(1.0, 2.0), (0.5, 2.5), (1.3, 3.0), (0.0, 1.0)] {
            for i in 1..20 {
                let tau = f64::from(i) / 20.0;
                let d = 1e-6;
                let fd = (s_star(a, b, tau + d) - s_star(a, b, tau - d)) / (2.0 * d);
                assert!(
                    (fd - s_star_rate(a, b, tau)).abs() < 1e-7,
                    "a={a} b={b} tau={tau}"
                );
                let (s, r) = polynomial_and_rate(a, b, integer_exponent(b), tau);
                assert!((s - s_star(a, b, tau)).abs() < 1e-15);
                assert!((r - s_star_rate(a, b, tau)).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn polynomial_clamps_and_keeps_the_left_limit_at_full_opening() {
        for &(a, b) in &[(1.0, 2.0), (1.0, 3.0), (0.6, 1.5), (0.4, 2.5)] {
            let k = integer_exponent(b);
            assert_eq!(
                polynomial_and_rate(a, b, k, -0.1),
                (0.0, if b == 1.0 { a } else { 0.0 })
            );
            let (s, r) = polynomial_and_rate(a, b, k, 1.5);
            assert!((s - 1.0).abs() < 1e-15);
            assert!(
                (r - (a * b + 2.0 * (1.0 - a))).abs() < 1e-14,
                "left limit of dS*/dτ"
            );
        }
        assert_eq!(integer_exponent(3.0), Some(3));
        assert_eq!(integer_exponent(2.5), None);
    }

    #[test]
    fn low_exponents_give_the_general_numbers() {
        let bits = |(s, r): (f64, f64)| (s.to_bits(), r.to_bits());
        for b in [1.0, 2.0, 3.0] {
            for a in [1.0, 0.4, 1.3, 0.0] {
                for tau in [-0.1, 0.0, 1e-9, 0.05, 0.3, 0.77, 1.0 - 1e-12, 1.0, 1.5] {
                    let k = integer_exponent(b);
                    assert_eq!(
                        bits(polynomial_and_rate_low(a, b, k, tau)),
                        bits(polynomial_and_rate(a, b, k, tau)),
                        "a={a} b={b} tau={tau}"
                    );
                }
            }
        }
    }

    #[test]
    fn fill_time_is_eq_14() {
        // Paper drag chute: C = 2, S = 40.5 m², V0 = 66 m/s → t_f = 2·√40.5/66.
        let k = FillingConstants {
            a: 1.0,
            b: 3.0,
            c: 2.0,
        };
        assert!((k.fill_time(40.5, 66.0) - 2.0 * 40.5f64.sqrt() / 66.0).abs() < 1e-15);
    }
}
