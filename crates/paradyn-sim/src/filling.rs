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

/// `S*` and `dS*/dτ` together, sharing one `powf` (the simulator's hot path).
#[inline]
pub fn s_star_and_rate(a: f64, b: f64, tau: f64) -> (f64, f64) {
    if tau <= 0.0 {
        (0.0, 0.0)
    } else if tau >= 1.0 {
        (1.0, 0.0)
    } else {
        let p = tau.powf(b - 1.0); // τ^(B−1)
        (
            a * p * tau + (1.0 - a) * tau * tau,
            a * b * p + 2.0 * (1.0 - a) * tau,
        )
    }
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
                let (s, r) = s_star_and_rate(a, b, tau);
                assert!((s - s_star(a, b, tau)).abs() < 1e-15);
                assert!((r - s_star_rate(a, b, tau)).abs() < 1e-13);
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
