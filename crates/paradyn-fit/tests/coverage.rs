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

/// Cheap sanity check, not a calibration: 20 records per case, and each profile interval
/// (and each profile interval) must cover the true constant at least 14 times (a 95 % interval misses that often with
/// probability < 1e-4; the calibration numbers come from the ignored test below).
#[test]
fn profile_intervals_cover_the_true_constants_in_a_small_sample() {
    for &(a, b, c) in &CASES {
        let h = coverage(a, b, c, 1000, 20);
        assert!(h[..6].iter().all(|&x| x >= 14), "({a}, {b}, {c}): {h:?}");
    }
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
#[test]
#[ignore = "calibration experiment, ~45 s in release"]
fn coverage_experiment() {
    let n: u64 = std::env::var("PARADYN_COVERAGE_RECORDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1000);
    for &(a, b, c) in &CASES {
        let h = coverage(a, b, c, 1, n);
        println!(
            "A={a} B={b} C={c}: reported A {} B {} C {} | profile A {} B {} C {} | wald A {} B {} C {} (of {n})",
            h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]
        );
    }
}
