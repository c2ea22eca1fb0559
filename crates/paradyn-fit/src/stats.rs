//! Uncertainty of the fitted constants: covariance from the Jacobian at the optimum (the
//! standard errors, correlations and `confidence_95_wald`; the reported `confidence_95` are
//! the profile intervals of [`crate::profile`]).
//!
//! Parameters: A, B, C and every fitted (CdS)₀. The covariance is the larger (per
//! parameter) of the classical `s²(JᵀJ)⁻¹` and the heteroscedasticity-robust sandwich
//! `(JᵀJ)⁻¹ Jᵀdiag(r²)J (JᵀJ)⁻¹·N/(N−p)`, inflated by `(1+ρ)/(1−ρ)` when the residuals of
//! consecutive samples are positively correlated (lag-one correlation ρ, an AR(1) model of
//! tunnel noise that is not white). Intervals are `±t₀.₉₇₅(N−p)·σ`. Directions the data do not
//! determine (tiny eigenvalues of the scaled JᵀJ) get an enormous variance, which the caller
//! clips to the search box and reports as not determined.
use nalgebra::{DMatrix, DVector};
use paradyn_sim::filling::{s_star, s_star_rate};

use crate::record::Record;

/// Model value and Jacobian row at one sample.
pub struct Point {
    pub tau: f64,
    pub value: f64,
    /// ∂/∂A, ∂/∂B, ∂/∂C, ∂/∂(CdS)₀ of this run.
    pub grad: [f64; 4],
}

/// Model and its derivatives at time `t` of a run with rate V/√S.
pub fn point(a: f64, b: f64, c: f64, d: f64, rate: f64, t: f64) -> Point {
    let tau = t * rate / c;
    let s = s_star(a, b, tau);
    if tau <= 0.0 || tau >= 1.0 {
        return Point {
            tau,
            value: d * s,
            grad: [0.0, 0.0, 0.0, s],
        };
    }
    let tb = tau.powf(b);
    let ds_dtau = s_star_rate(a, b, tau);
    Point {
        tau,
        value: d * s,
        grad: [
            d * (tb - tau * tau),
            d * a * tb * tau.ln(),
            -d * ds_dtau * tau / c,
            s,
        ],
    }
}

/// Covariance of all parameters and the diagnostics behind it.
pub struct Covariance {
    /// p×p, order A, B, C, then fitted (CdS)₀ in run order.
    pub cov: DMatrix<f64>,
    /// Classical correlation matrix (same order).
    pub corr: DMatrix<f64>,
    /// Lag-one correlation of residuals within runs.
    pub rho: f64,
    /// Degrees of freedom N − p.
    pub dof: usize,
    /// Smallest eigenvalue / largest of the scaled JᵀJ.
    pub conditioning: f64,
}

/// `fitted[r]` says whether run r's (CdS)₀ is a parameter; `d[r]` is its value.
pub fn covariance(record: &Record, a: f64, b: f64, c: f64, d: &[f64], fitted: &[bool]) -> Covariance {
    let mut col = vec![usize::MAX; d.len()];
    let mut p = 3;
    for (r, &f) in fitted.iter().enumerate() {
        if f {
            col[r] = p;
            p += 1;
        }
    }
    let mut jtj = DMatrix::<f64>::zeros(p, p);
    let mut meat = DMatrix::<f64>::zeros(p, p);
    let (mut rss, mut n) = (0.0, 0usize);
    let (mut lag, mut lag0) = (0.0, 0.0);
    let mut row = DVector::<f64>::zeros(p);
    for (r, run) in record.runs.iter().enumerate() {
        let rate = run.rate();
        let mut prev: Option<f64> = None;
        for (&t, &y) in run.time.iter().zip(&run.drag_area) {
            let pt = point(a, b, c, d[r], rate, t);
            let res = y - pt.value;
            row.fill(0.0);
            row[0] = pt.grad[0];
            row[1] = pt.grad[1];
            row[2] = pt.grad[2];
            if col[r] != usize::MAX {
                row[col[r]] = pt.grad[3];
            }
            jtj.ger(1.0, &row, &row, 1.0);
            meat.ger(res * res, &row, &row, 1.0);
            rss += res * res;
            n += 1;
            if let Some(pr) = prev {
                lag += res * pr;
                lag0 += res * res;
            }
            prev = Some(res);
        }
    }
    let dof = n.saturating_sub(p).max(1);
    let s2 = rss / dof as f64;
    let rho = if lag0 > 0.0 {
        (lag / lag0).clamp(-0.99, 0.99)
    } else {
        0.0
    };
    let inflate = if rho > 0.0 { (1.0 + rho) / (1.0 - rho) } else { 1.0 };

    // Scale to unit diagonal, invert through the eigen-decomposition with a floor.
    let scale: Vec<f64> = (0..p)
        .map(|i| {
            let v = jtj[(i, i)];
            if v > 0.0 {
                1.0 / v.sqrt()
            } else {
                1.0
            }
        })
        .collect();
    let sm = DMatrix::from_fn(p, p, |i, j| jtj[(i, j)] * scale[i] * scale[j]);
    let eig = sm.symmetric_eigen();
    let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, &l| m.max(l));
    let lmin = eig.eigenvalues.iter().fold(f64::INFINITY, |m, &l| m.min(l));
    let floor = (lmax * 1e-14).max(f64::MIN_POSITIVE);
    let inv_eig = DMatrix::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.max(floor)));
    let sinv = &eig.eigenvectors * inv_eig * eig.eigenvectors.transpose();
    let inv = DMatrix::from_fn(p, p, |i, j| sinv[(i, j)] * scale[i] * scale[j]);
    let classical = &inv * s2;
    let sandwich = &inv * &meat * &inv * (n as f64 / dof as f64);
    let mut cov = classical.clone();
    for i in 0..p {
        let ratio = if classical[(i, i)] > 0.0 {
            (sandwich[(i, i)] / classical[(i, i)]).max(1.0)
        } else {
            1.0
        };
        for j in 0..p {
            cov[(i, j)] *= ratio.sqrt();
            cov[(j, i)] *= ratio.sqrt();
        }
    }
    cov *= inflate;
    let corr = DMatrix::from_fn(p, p, |i, j| {
        let den = (classical[(i, i)] * classical[(j, j)]).sqrt();
        if den > 0.0 {
            classical[(i, j)] / den
        } else {
            0.0
        }
    });
    Covariance {
        cov,
        corr,
        rho,
        dof,
        conditioning: if lmax > 0.0 { lmin.max(0.0) / lmax } else { 0.0 },
    }
}

/// Two-sided 95 % quantile of Student's t with `nu` degrees of freedom (Cornish–Fisher
/// expansion about the normal 1.959964; better than 1e-3 above ν = 10, a table up to it).
pub fn t975(nu: usize) -> f64 {
    const TABLE: [f64; 10] = [
        12.7062, 4.3027, 3.1824, 2.7764, 2.5706, 2.4469, 2.3646, 2.3060, 2.2622, 2.2281,
    ];
    if nu == 0 {
        return f64::INFINITY;
    }
    if nu <= TABLE.len() {
        return TABLE[nu - 1];
    }
    let z: f64 = 1.959_963_984_540_054;
    let v = nu as f64;
    let z3 = z.powi(3);
    let z5 = z.powi(5);
    let z7 = z.powi(7);
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_tables() {
        for &(nu, t) in &[
            (4, 2.776),
            (10, 2.228),
            (11, 2.201),
            (15, 2.131),
            (30, 2.042),
            (120, 1.980),
        ] {
            assert!((t975(nu) - t).abs() < 2e-3, "{nu}: {}", t975(nu));
        }
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (a, b, c, d, rate) = (0.8, 2.7, 2.2, 30.0, 5.0);
        for &t in &[0.05, 0.2, 0.35] {
            let p = point(a, b, c, d, rate, t);
            let h = 1e-6;
            let fd = [
                (point(a + h, b, c, d, rate, t).value - point(a - h, b, c, d, rate, t).value) / (2.0 * h),
                (point(a, b + h, c, d, rate, t).value - point(a, b - h, c, d, rate, t).value) / (2.0 * h),
                (point(a, b, c + h, d, rate, t).value - point(a, b, c - h, d, rate, t).value) / (2.0 * h),
                (point(a, b, c, d + h, rate, t).value - point(a, b, c, d - h, rate, t).value) / (2.0 * h),
            ];
            for (k, (f, g)) in fd.iter().zip(p.grad).enumerate() {
                assert!((f - g).abs() < 1e-5 * (1.0 + f.abs()), "t={t} k={k}");
            }
        }
    }
}
