//! Coverage of the 95 % intervals on synthetic records with known constants (five runs at
//! 20–60 m/s, 120 samples each to 1.4 fill times, noise 0.3 m², (CdS)₀ fitted).
use paradyn_fit::{fit, synth, SearchOptions};

const CASES: [(f64, f64, f64); 3] = [(1.0, 3.0, 2.0), (0.6, 1.5, 4.0), (0.8, 2.5, 3.0)];

fn inside(ci: [f64; 2], v: f64) -> bool {
    ci[0] <= v && v <= ci[1]
}

/// Hits of [reported A, B, C, profile A, B, C, Wald A, B, C] over `records` seeds from
/// `first_seed`.
fn coverage(a: f64, b: f64, c: f64, first_seed: u64, records: u64) -> [u32; 9] {
    let specs = synth::drag_chute_runs(&[20.0, 30.0, 40.0, 50.0, 60.0], 120, 1.4, 0.3);
    let mut hits = [0u32; 9];
    for seed in first_seed..first_seed + records {
        let rec = synth::record(&specs, a, b, c, seed, false);
        let r = fit(&rec, &SearchOptions::default()).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let (h, p, w) = (r.confidence_95, r.confidence_95_profile, r.confidence_95_wald);
        for (k, (ci, v)) in [
            (h.a, a),
            (h.b, b),
            (h.c, c),
            (p.a, a),
            (p.b, b),
            (p.c, c),
            (w.a, a),
            (w.b, b),
            (w.c, c),
        ]
        .into_iter()
        .enumerate()
        {
            hits[k] += u32::from(inside(ci, v));
        }
    }
    hits
}

/// Coverage the README and the crate doc claim for the reported (hull) intervals of A, B
/// and C: between 95.7 % and 97.7 % in every case (measured on 1000 records per case).
const CLAIMED: (f64, f64) = (0.957, 0.977);

/// ln P(X = i) for X ~ Binomial(n, p), 0 < p < 1.
fn ln_pmf(n: u64, p: f64, i: u64) -> f64 {
    // ln C(n, i) as a sum of logs (exact enough for n ≤ 10⁵).
    let ln_choose: f64 = (1..=i).map(|j| ((n - i + j) as f64).ln() - (j as f64).ln()).sum();
    ln_choose + i as f64 * p.ln() + (n - i) as f64 * (1.0 - p).ln()
}

/// P(X ≤ k) for X ~ Binomial(n, p).
fn cdf(n: u64, p: f64, k: i64) -> f64 {
    (0..=k.min(n as i64)).map(|i| ln_pmf(n, p, i as u64).exp()).sum()
}

/// The band `lo..=hi` of hit counts out of `n` records that a true coverage inside `claimed`
/// produces except with probability `alpha` per side: `lo` is the largest count with
/// `P(X ≤ lo − 1 | p₀) ≤ alpha` at p₀ = claimed.0 (for any larger coverage that tail is
/// smaller still: the binomial CDF falls as p grows), `hi` the smallest with
/// `P(X ≥ hi + 1 | p₁) ≤ alpha` at p₁ = claimed.1. Exact binomial tails, no normal
/// approximation (n is small in the cheap test).
fn band(n: u64, claimed: (f64, f64), alpha: f64) -> (u64, u64) {
    let lo = (0..=n)
        .take_while(|&k| cdf(n, claimed.0, k as i64 - 1) <= alpha)
        .last()
        .unwrap_or(0);
    let hi = (0..=n)
        .find(|&k| 1.0 - cdf(n, claimed.1, k as i64) <= alpha)
        .unwrap_or(n);
    (lo, hi)
}

/// Assert the reported intervals' hits (the first three of `coverage`) of every case inside
/// the binomial band of the claim. Nine counts (3 cases × A, B, C) at `alpha` each: the
/// chance that a claim that holds fails this test anywhere is at most 9·2·alpha.
fn assert_claim(records: u64, first_seed: u64, alpha: f64) {
    let (lo, hi) = band(records, CLAIMED, alpha);
    for &(a, b, c) in &CASES {
        let h = coverage(a, b, c, first_seed, records);
        println!(
            "A={a} B={b} C={c}: reported A {} B {} C {} | profile A {} B {} C {} | wald A {} B {} C {} (of {records}; band {lo}–{hi})",
            h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]
        );
        for (k, name) in ["A", "B", "C"].into_iter().enumerate() {
            assert!(
                (lo..=hi).contains(&u64::from(h[k])),
                "({a}, {b}, {c}): the reported interval of {name} covered {} of {records}, outside the band {lo}–{hi} of a coverage in {CLAIMED:?}",
                h[k]
            );
        }
    }
}

#[test]
fn binomial_band_matches_hand_values() {
    // n = 1, p = 0.5: P(X ≤ 0) = 0.5. n = 3, p = 0.9: P(X ≤ 1) = 0.001 + 0.027 = 0.028.
    assert!((cdf(1, 0.5, 0) - 0.5).abs() < 1e-15);
    assert!((cdf(3, 0.9, 1) - 0.028).abs() < 1e-12);
    assert!((cdf(1000, 0.957, 1000) - 1.0).abs() < 1e-9);
    // n = 20 at p₀ = 0.957: P(X ≤ 14) = 1.45e-4 ≤ 1e-3 < P(X ≤ 15) = 1.32e-3, so lo = 15
    // (Σ C(20, i)·0.957^i·0.043^(20−i), summed independently in Python's exact `comb`).
    assert_eq!(band(20, CLAIMED, 1e-3), (15, 20));
    // 1000 records (same independent sums): 936–990, about −3.3σ / +2.8σ around the claim.
    assert_eq!(band(1000, CLAIMED, 1e-3), (936, 990));
}

/// The cheap check that runs everywhere: 20 records per case (seeds 1000–1019), each
/// reported interval must cover at least the lower end of the exact binomial band of the
/// claim at alpha = 1e-3 (15 of 20; 20 records cannot refute over-coverage, the upper end
/// is 20). A true coverage of 95.7 % or more fails it with probability ≤ 9·1.5e-4 = 1.3e-3
/// over the nine counts; the seeds are fixed, so the outcome itself is reproducible.
#[test]
fn reported_intervals_cover_as_claimed_in_a_small_sample() {
    assert_claim(20, 1000, 1e-3);
}

/// The calibration experiment: 1000 records per case (seeds 1–1000; set
/// `PARADYN_COVERAGE_RECORDS` to change). Run with
/// `cargo test --release -p paradyn-fit --test coverage -- --ignored --nocapture`.
/// Measured (hits of 1000, seeds 1–1000; a binomial 95 % band around 950 is 936–964):
///
/// | case (A, B, C)  | reported A | B   | C   | profile A | B   | C   | Wald A | B   | C   |
/// |-----------------|------------|-----|-----|-----------|-----|-----|--------|-----|-----|
/// | 1, 3, 2 (paper) | 966        | 974 | 970 | 964       | 937 | 955 | 960    | 974 | 970 |
/// | 0.6, 1.5, 4     | 971        | 957 | 968 | 952       | 953 | 965 | 951    | 957 | 968 |
/// | 0.8, 2.5, 3     | 963        | 977 | 971 | 945       | 943 | 960 | 938    | 977 | 970 |
///
/// The profile intervals are close to nominal but B in the paper case (true A = 1 on the
/// physical limit A ≤ 1 for B > 2, where the usual asymptotics do not strictly hold) is low;
/// the Jacobian intervals over-cover B and C and under-cover A when A and B trade off
/// strongly. The reported interval, their hull, covers at least nominally in every case.
///
/// Asserted: every reported count inside the exact binomial band of the claimed
/// 95.7–97.7 % at alpha = 1e-3 per side and count (936–990 of 1000; the binomial standard
/// deviations are √(1000·0.957·0.043) = 6.4 below and √(1000·0.977·0.023) = 4.7 above); a
/// claim that holds fails it with probability ≤ 9·2·1e-3 = 1.8 % over the nine counts.
#[test]
#[ignore = "calibration experiment, ~45 s in release"]
fn coverage_experiment() {
    let n: u64 = std::env::var("PARADYN_COVERAGE_RECORDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    assert_claim(n, 1, 1e-3);
}
