//! Small statistics for the Monte Carlo: percentiles, binomial confidence intervals, an
//! order-statistic bound on a quantile, covariance ellipses. The normal quantile and the
//! binomial distribution are statrs' (exact to rounding); each function has its formula in
//! its doc comment and a test against a known value.
use statrs::distribution::{Binomial, ContinuousCDF, DiscreteCDF, Normal};

/// Percentile `p` (0..=100) of sorted data by linear interpolation between order statistics
/// (Hyndman–Fan type 7, the default of R and NumPy). `None` for empty data.
pub fn percentile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    let n = sorted.len();
    if n == 0 || !p.is_finite() {
        return None;
    }
    let h = (n - 1) as f64 * (p / 100.0).clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(n - 1);
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// Sort finite values ascending (non-finite ones are dropped). In place and unstable: under
/// `total_cmp` values compare equal only when their bits are equal, so the order is the
/// stable sort's, without its scratch buffer (half the values again) and in fewer
/// instructions (a Monte Carlo sorts one column per outcome).
pub fn sorted(values: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_unstable_by(f64::total_cmp);
    v
}

/// Mean and sample standard deviation (n − 1). `None` for fewer than one value.
pub fn mean_sd(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = if v.len() > 1 {
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    Some((m, var.sqrt()))
}

/// Inverse of the standard normal CDF, `Φ⁻¹(p)` (statrs: `−√2 erfc⁻¹(2p)`). `p` in (0, 1);
/// `−∞` / `+∞` at or beyond the ends, NaN for NaN.
pub fn normal_quantile(p: f64) -> f64 {
    if p.is_nan() {
        return f64::NAN;
    }
    if p <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if p >= 1.0 {
        return f64::INFINITY;
    }
    match Normal::new(0.0, 1.0) {
        Ok(n) => n.inverse_cdf(p),
        Err(_) => f64::NAN,
    }
}

/// Wilson score interval for `k` successes in `n` trials at two-sided `confidence`:
/// `(p̂ + z²/2n ± z·sqrt(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)`. `(0, 1)` when `n = 0`.
pub fn wilson(k: usize, n: usize, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = normal_quantile(0.5 + confidence / 2.0);
    let nf = n as f64;
    let p = k as f64 / nf;
    let z2 = z * z;
    let centre = p + z2 / (2.0 * nf);
    let half = z * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    let d = 1.0 + z2 / nf;
    (((centre - half) / d).max(0.0), ((centre + half) / d).min(1.0))
}

/// `P(X ≤ k)` for `X ~ Binomial(n, p)` (statrs: `I_{1−p}(n − k, k + 1)`, the regularised
/// incomplete beta function). `p` is clamped to [0, 1].
pub fn binomial_cdf(k: usize, n: usize, p: f64) -> f64 {
    if k >= n {
        return 1.0;
    }
    match Binomial::new(p.clamp(0.0, 1.0), n as u64) {
        Ok(b) => b.cdf(k as u64),
        Err(_) => f64::NAN,
    }
}

/// Distribution-free upper confidence bound for the `q`-quantile of a continuous distribution
/// from `n` samples: the smallest 1-based rank `r` with `P(Binomial(n, q) ≤ r − 1) ≥ confidence`;
/// then `P(X_(r) ≥ x_q) ≥ confidence`. `None` when even the largest sample is not enough
/// (`q^n > 1 − confidence`, too few samples).
pub fn quantile_upper_rank(n: usize, q: f64, confidence: f64) -> Option<usize> {
    if n == 0 {
        return None;
    }
    // The CDF is increasing in r; start near the normal approximation and walk (bounded by n).
    let guess = (n as f64 * q).floor() as usize;
    let mut r = guess.clamp(1, n);
    while r > 1 && binomial_cdf(r - 2, n, q) >= confidence {
        r -= 1;
    }
    while r <= n {
        if binomial_cdf(r - 1, n, q) >= confidence {
            return Some(r);
        }
        r += 1;
    }
    None
}

/// Sample covariance of paired values: `(mean_x, mean_y, s_xx, s_xy, s_yy)`.
pub fn covariance(xs: &[f64], ys: &[f64]) -> Option<(f64, f64, f64, f64, f64)> {
    let n = xs.len().min(ys.len());
    if n < 2 {
        return None;
    }
    let nf = n as f64;
    let mx = xs[..n].iter().sum::<f64>() / nf;
    let my = ys[..n].iter().sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (dx, dy) = (xs[i] - mx, ys[i] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    Some((mx, my, sxx / (nf - 1.0), sxy / (nf - 1.0), syy / (nf - 1.0)))
}

/// The principal axes of a covariance `(s_xx, s_xy, s_yy)` (the tuple of [`covariance`]):
/// the eigenvalues `λ₁ ≥ λ₂ ≥ 0` of the symmetric 2×2 matrix and the angle (rad) of `λ₁`'s
/// eigenvector `(s_xy, λ₁ − s_xx)` from the x axis. The `k`σ ellipse has semi-axes `k√λ₁`,
/// `k√λ₂`.
pub fn principal_axes(c: (f64, f64, f64, f64, f64)) -> (f64, f64, f64) {
    let (_, _, sxx, sxy, syy) = c;
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let l1 = (tr / 2.0 + disc).max(0.0);
    let l2 = (tr / 2.0 - disc).max(0.0);
    let angle = if sxy.abs() > 0.0 {
        (l1 - sxx).atan2(sxy)
    } else if sxx >= syy {
        0.0
    } else {
        std::f64::consts::FRAC_PI_2
    };
    (l1, l2, angle)
}

/// The `k`σ ellipse of a covariance `(s_xx, s_xy, s_yy)` about `(mx, my)`: the points with
/// Mahalanobis distance `k`, as a closed polyline of `n` points (for a bivariate normal it holds
/// `1 − exp(−k²/2)` of the mass: 39.3 %, 86.5 %, 98.9 % for k = 1, 2, 3).
pub fn ellipse(c: (f64, f64, f64, f64, f64), k: f64, n: usize) -> Vec<(f64, f64)> {
    let (mx, my, ..) = c;
    let (l1, l2, angle) = principal_axes(c);
    let (ca, sa) = (angle.cos(), angle.sin());
    (0..=n)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / n.max(1) as f64;
            let (u, v) = (k * l1.sqrt() * t.cos(), k * l2.sqrt() * t.sin());
            (mx + u * ca - v * sa, my + u * sa + v * ca)
        })
        .collect()
}

/// Radial percentiles of paired points `p_i = (x_i, y_i)` about their mean `p̄`: for each
/// `p` (0..=100) of `ps`, the type-7 percentile ([`percentile_sorted`]: linear interpolation
/// between order statistics, `h = (n − 1)·p/100`) of the distances `d_i = |p_i − p̄|`
/// (Euclidean). `R50` is the circular error probable about the mean point. Non-finite points
/// are dropped first; `None` when no point is left.
pub fn radial_percentiles(xs: &[f64], ys: &[f64], ps: &[f64]) -> Option<Vec<f64>> {
    let pts: Vec<(f64, f64)> = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| (*x, *y))
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    if pts.is_empty() {
        return None;
    }
    let nf = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let d = sorted(pts.iter().map(|(x, y)| (x - mx).hypot(y - my)));
    ps.iter().map(|p| percentile_sorted(&d, *p)).collect()
}

/// Squared Mahalanobis distance of `(x, y)` for a covariance from [`covariance`]; infinite
/// when the covariance is singular.
pub fn mahalanobis2(c: (f64, f64, f64, f64, f64), x: f64, y: f64) -> f64 {
    let (mx, my, sxx, sxy, syy) = c;
    let det = sxx * syy - sxy * sxy;
    if det <= 0.0 {
        return f64::INFINITY;
    }
    let (dx, dy) = (x - mx, y - my);
    (syy * dx * dx - 2.0 * sxy * dx * dy + sxx * dy * dy) / det
}

/// The bound `H_(r)` of [`quantile_upper_rank`] on unsorted values that may hold `+∞` (samples
/// without a value): `(H_(r), r, true)`; with too few samples for the bound, the sample maximum
/// `(H_(n), n, false)`; `(NaN, 0, false)` without values.
pub fn quantile_upper_bound(values: &[f64], q: f64, confidence: f64) -> (f64, usize, bool) {
    let mut s = values.to_vec();
    s.sort_unstable_by(f64::total_cmp); // as in `sorted`
    match (quantile_upper_rank(s.len(), q, confidence), s.last()) {
        (Some(r), _) => (s[r - 1], r, true),
        (None, Some(&max)) => (max, s.len(), false),
        (None, None) => (f64::NAN, 0, false),
    }
}

/// The type-7 `q`-quantile ([`percentile_sorted`]) of unsorted values that may hold `+∞`:
/// `+∞` when an order statistic it weighs is infinite; NaN without values.
pub fn quantile_of(values: &[f64], q: f64) -> f64 {
    let mut s = values.to_vec();
    s.sort_unstable_by(f64::total_cmp); // as in `sorted`
    let Some(last) = s.len().checked_sub(1) else {
        return f64::NAN;
    };
    let p = 100.0 * q;
    let h = last as f64 * (p / 100.0).clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let weighs_hi = h > lo as f64 && !s[(lo + 1).min(last)].is_finite();
    if !s[lo].is_finite() || weighs_hi {
        return f64::INFINITY;
    }
    let finite: Vec<f64> = s
        .iter()
        .map(|x| if x.is_finite() { *x } else { f64::MAX })
        .collect();
    percentile_sorted(&finite, p).unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate() {
        let v = sorted([4.0, 1.0, 3.0, 2.0, f64::NAN]);
        assert_eq!(v, vec![1.0, 2.0, 3.0, 4.0]);
        assert_eq!(percentile_sorted(&v, 50.0), Some(2.5));
        assert_eq!(percentile_sorted(&v, 0.0), Some(1.0));
        assert_eq!(percentile_sorted(&v, 100.0), Some(4.0));
        assert_eq!(percentile_sorted(&[], 50.0), None);
    }

    #[test]
    fn normal_quantiles() {
        // Φ⁻¹(0.975) = 1.959963985 and Φ⁻¹(0.01) = −2.326347874 (√2 erf⁻¹(2p − 1) with
        // mpmath at 30 digits: 1.95996398454005, −2.32634787404084).
        assert!((normal_quantile(0.975) - 1.959_963_984_540_05).abs() < 1e-13);
        assert_eq!(normal_quantile(0.5), 0.0);
        assert!((normal_quantile(0.01) + 2.326_347_874_040_84).abs() < 1e-13);
        assert_eq!(normal_quantile(0.0), f64::NEG_INFINITY);
        assert_eq!(normal_quantile(1.0), f64::INFINITY);
    }

    #[test]
    fn wilson_matches_a_textbook_case() {
        // 0 of 100 at 95 %: upper bound 3.70 %; 10 of 100: (5.52 %, 17.44 %).
        let (lo, hi) = wilson(0, 100, 0.95);
        assert_eq!(lo, 0.0);
        assert!((hi - 0.0370).abs() < 2e-4, "{hi}");
        let (lo, hi) = wilson(10, 100, 0.95);
        assert!(
            (lo - 0.0552).abs() < 2e-4 && (hi - 0.1744).abs() < 2e-4,
            "{lo} {hi}"
        );
        // 3 of 10 at 95 %, by hand with z = 1.959963985: z² = 3.841458821, centre
        // (0.3 + 0.192072941) / 1.384145882 = 0.355507, half width
        // z·sqrt(0.021 + 0.009603647) / 1.384145882 = 0.247715: (0.107791, 0.603222).
        let (lo, hi) = wilson(3, 10, 0.95);
        assert!(
            (lo - 0.107_791).abs() < 2e-6 && (hi - 0.603_222).abs() < 2e-6,
            "{lo} {hi}"
        );
    }

    #[test]
    fn binomial_and_quantile_rank() {
        // By hand: P(X ≤ 0 | 10, ½) = 1/1024; P(X ≤ 5 | 10, ½) = (1+10+45+120+210+252)/1024.
        assert!((binomial_cdf(0, 10, 0.5) - 1.0 / 1024.0).abs() < 1e-15);
        assert!((binomial_cdf(5, 10, 0.5) - 638.0 / 1024.0).abs() < 1e-14);
        // P(X ≤ 1 | 20, 0.1) = 0.9^20 + 20·0.1·0.9^19 = 0.9^19 · 2.9.
        let d = binomial_cdf(1, 20, 0.1) - 0.9_f64.powi(19) * 2.9;
        assert!(d.abs() < 1e-13, "{d:e}"); // statrs' continued fraction: 1.3e-14 here
        assert_eq!(binomial_cdf(3, 3, 0.7), 1.0);
        assert_eq!(binomial_cdf(2, 5, 0.0), 1.0);
        assert_eq!(binomial_cdf(2, 5, 1.0), 0.0);
        // n = 59, q = 0.95, 95 %: the sample maximum is the classic bound (0.95^59 < 0.05).
        assert_eq!(quantile_upper_rank(59, 0.95, 0.95), Some(59));
        assert_eq!(quantile_upper_rank(58, 0.95, 0.95), None);
        // n = 93, q = 0.95, 95 %: P(X ≤ 91) = 1 − 0.95^93 − 93·0.05·0.95^92 = 0.95002 ≥ 0.95
        // and P(X ≤ 90) = 0.8496 < 0.95: rank 92 (the second largest).
        assert_eq!(quantile_upper_rank(93, 0.95, 0.95), Some(92));
        // Large n: close to n q + z sqrt(n q (1 − q)).
        let r = quantile_upper_rank(10_000, 0.99, 0.95).unwrap();
        assert!((9914..=9919).contains(&r), "{r}");
    }

    #[test]
    fn radial_percentiles_of_a_constructed_sample() {
        // About (100, 200): (4, 0), (−4, 3), (0, −3) sum to zero (norms 4, 5, 3), (±1, 0) and
        // the centre itself: the mean is (100, 200) exactly and the sorted distances are
        // 0, 1, 1, 3, 4, 5 (n = 6). Type 7, h = 5p/100: R50 at h = 2.5 → 1 + 0.5·(3 − 1) = 2;
        // R90 at h = 4.5 → 4 + 0.5·(5 − 4) = 4.5; R95 at h = 4.75 → 4.75; R0 = 0, R100 = 5.
        let d = [
            (4.0, 0.0),
            (-4.0, 3.0),
            (0.0, -3.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (0.0, 0.0),
        ];
        let xs: Vec<f64> = d.iter().map(|p| 100.0 + p.0).collect();
        let ys: Vec<f64> = d.iter().map(|p| 200.0 + p.1).collect();
        let r = radial_percentiles(&xs, &ys, &[50.0, 90.0, 95.0, 0.0, 100.0]).unwrap();
        assert_eq!(r, vec![2.0, 4.5, 4.75, 0.0, 5.0]);
        assert_eq!(radial_percentiles(&[], &[], &[50.0]), None);
        assert_eq!(radial_percentiles(&[f64::NAN], &[1.0], &[50.0]), None);
    }

    #[test]
    fn radial_percentiles_of_an_isotropic_normal_are_rayleigh_quantiles() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        // For p ~ N(0, σ²I₂) the distance |p| is Rayleigh: P(|p| ≤ r) = 1 − exp(−r²/2σ²), so
        // R_q = σ√(−2 ln(1 − q)): σ√(2 ln 2), σ√(2 ln 10), σ√(2 ln 20). The sample q-quantile
        // has standard error √(q(1 − q)/n) / f(R_q) with the density f(r) = (r/σ²)exp(−r²/2σ²)
        // = (R_q/σ²)(1 − q) there: σ²√(q/(n(1 − q)))/R_q, for σ = 3, n = 20 000:
        // 0.0180 m (R50), 0.0297 m (R90), 0.0378 m (R95). Using the sample mean instead of the
        // true centre moves each distance by O(σ/√n) in a random direction, O(σ²/n) on average
        // (negligible). Tolerance: 4 standard errors.
        let (sigma, n) = (3.0_f64, 20_000);
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(20_261_215);
        let mut xs = Vec::with_capacity(n);
        let mut ys = Vec::with_capacity(n);
        for _ in 0..n {
            let (zx, zy): (f64, f64) = (StandardNormal.sample(&mut rng), StandardNormal.sample(&mut rng));
            xs.push(5.0 + sigma * zx);
            ys.push(-7.0 + sigma * zy);
        }
        let qs = [0.5, 0.9, 0.95];
        let r = radial_percentiles(&xs, &ys, &qs.map(|q| 100.0 * q)).unwrap();
        for (q, got) in qs.iter().zip(&r) {
            let want = sigma * (-2.0 * (1.0 - q).ln()).sqrt();
            let se = sigma * sigma * (q / (n as f64 * (1.0 - q))).sqrt() / want;
            assert!(
                (got - want).abs() < 4.0 * se,
                "R{}: {got} vs {want} (se {se})",
                q * 100.0
            );
        }
    }

    #[test]
    fn principal_axes_of_a_rotated_covariance() {
        // Σ = R diag(9, 1) Rᵀ with R a rotation by 30°: s_xx = 9c² + s² = 7, s_yy = 9s² + c² = 3,
        // s_xy = 8cs = 2√3 (c = √3/2, s = 1/2).
        let c = (0.0, 0.0, 7.0, 2.0 * 3.0_f64.sqrt(), 3.0);
        let (l1, l2, a) = principal_axes(c);
        assert!((l1 - 9.0).abs() < 1e-12 && (l2 - 1.0).abs() < 1e-12, "{l1} {l2}");
        assert!((a - std::f64::consts::PI / 6.0).abs() < 1e-12, "{a}");
    }

    #[test]
    fn ellipse_has_mahalanobis_k() {
        let c = (1.0, 2.0, 4.0, 1.0, 1.0);
        for (x, y) in ellipse(c, 2.0, 16) {
            assert!((mahalanobis2(c, x, y) - 4.0).abs() < 1e-9);
        }
    }

    #[test]
    fn bound_and_quantile_with_samples_without_a_value() {
        // 59 samples bound the 0.95-quantile at 95 % with the largest (0.95^59 = 0.0485 < 0.05).
        let v: Vec<f64> = (1..=59).rev().map(f64::from).collect();
        assert_eq!(quantile_upper_bound(&v, 0.95, 0.95), (59.0, 59, true));
        // 58 do not (0.95^58 = 0.051): the sample maximum, flagged.
        assert_eq!(quantile_upper_bound(&v[..58], 0.95, 0.95), (59.0, 58, false));
        let mut w = vec![1.0, 2.0, 3.0, 4.0, 5.0];
        // Type 7 median of 1..5 is 3; the 0.9-quantile 4.6.
        assert_eq!(quantile_of(&w, 0.5), 3.0);
        assert!((quantile_of(&w, 0.9) - 4.6).abs() < 1e-12);
        w[4] = f64::INFINITY;
        assert_eq!(quantile_of(&w, 0.9), f64::INFINITY);
        assert_eq!(quantile_of(&w, 0.5), 3.0);
        assert!(quantile_of(&[], 0.5).is_nan());
    }
}
