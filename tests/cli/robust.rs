//! `paradyn design --optimize --dispersions FILE` (issue 13): thread-count independence, the
//! fresh verification seed, the flight budget and bad dispersion files. The optimum against a
//! brute-force grid of Monte Carlo studies is in crates/paradyn-report/tests/robust.rs.
use crate::common::*;

const SIRAC: &str = "configs/sirac.json";
const DISPERSIONS: &str = "tests/data/robust/dispersions.json";

/// A small robust run (q = 0.9 at 90 %: 22 samples suffice for the bound) of `vary` under
/// the drag chute's opening-load limit `load`, then `extra`.
fn robust_run(vary: &str, load: &str, extra: &[&str]) -> Run {
    let mut args = vec![
        "design",
        SIRAC,
        "--optimize",
        "--minimize",
        "min-altitude",
        "--dispersions",
        DISPERSIONS,
        "--vary",
        vary,
        "--max-impact-velocity",
        "7 m/s",
        "--max-opening-load",
        load,
        "--probability",
        "0.9",
        "--confidence",
        "0.9",
        "--samples",
        "40",
        "--search-samples",
        "24",
        "--starts",
        "2",
        "--max-iters",
        "6",
    ];
    args.extend_from_slice(extra);
    paradyn(&args)
}

/// A small robust run of one variable, JSON out.
fn small(extra: &[&str]) -> Run {
    let mut args = vec!["--format", "json"];
    args.extend_from_slice(extra);
    robust_run("sequence.timer1.trigger.time=6 s..12 s", "drag=60 kN", &args)
}

#[test]
fn robust_results_do_not_depend_on_the_thread_count() {
    let one = small(&["--jobs", "1"]).ok();
    let two = small(&["--jobs", "2"]).ok();
    assert_eq!(one.stdout, two.stdout);
    let j = one.json();
    assert!(j["verification"]["optimum"]["bound"].as_f64().unwrap() > 0.0);
    assert!(j["search"]["mean_flights_per_sample"].as_f64().unwrap() > 0.0);
}

#[test]
fn robust_verification_uses_a_fresh_seed() {
    let j = small(&["--seed", "7"]).ok().json();
    assert_eq!(j["search"]["seed"], 7);
    assert_eq!(j["refine"]["seed"], 7);
    let v = j["verification"]["seed"].as_u64().unwrap();
    assert_ne!(v, 7);
    // The reported optimum is the refinement's design, evaluated on the fresh samples.
    assert_eq!(
        j["verification"]["optimum"]["values"],
        j["refine"]["best"]["values"]
    );
    assert_eq!(j["verification"]["samples"], 40);
}

#[test]
fn robust_flight_budget_too_small_exits_1_saying_what_was_reached() {
    let r = small(&["--max-flights", "300"]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(
        r.stderr
            .contains("flight budget (max_flights = 300) ran out in the search stage"),
        "{}",
        r.stderr
    );
    assert!(r.stdout.is_empty(), "{}", r.stdout);
}

#[test]
fn bad_dispersion_files_exit_2_naming_the_file_and_field() {
    let dir = scratch("robust-bad-dispersions");
    let cases = [
        (
            r#"[{"path": "store.mass", "distribution": "normal", "sd": "heavy"}]"#,
            "[0].sd",
        ),
        (
            r#"[{"path": "store.colour", "distribution": "normal", "sd": "1 %"}]"#,
            "[0].path",
        ),
        (r#"{"dispersions": [], "seed": 3}"#, "seed: unknown field"),
        (
            r#"{"studies": [{"name": "a", "kind": "flight"}]}"#,
            "studies: no study of kind \"monte-carlo\"",
        ),
        (
            r#"{"studies": [{"name": "a", "kind": "flight"}, {"name": "m", "kind": "monte-carlo",
               "dispersions": [{"path": "store.mass", "distribution": "gaussian", "sd": "1 %"}]}]}"#,
            "studies[1].dispersions[0].distribution",
        ),
        ("7", "(top level)"),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let f = write(&dir, &format!("d{i}.json"), text);
        let out = dir.join(format!("out{i}"));
        let r = paradyn(&[
            "design",
            SIRAC,
            "--optimize",
            "--dispersions",
            &f,
            "--vary",
            "parachutes.drag.area=30 m2..80 m2",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 2, "{text}: {}", r.stderr);
        assert!(
            r.stderr.contains(&f) && r.stderr.contains(field),
            "{text}: {}",
            r.stderr
        );
        assert!(!out.exists(), "no output directory on bad input");
    }
}

#[test]
fn robust_flags_need_the_robust_mode() {
    let r = paradyn(&["design", SIRAC, "--min-altitude", "--probability", "0.99"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--probability does not apply"), "{}", r.stderr);
    // 40 samples cannot bound the 0.9-quantile at 99.9 % (0.9^40 = 0.015 > 0.001).
    let r = paradyn(&[
        "design",
        SIRAC,
        "--optimize",
        "--dispersions",
        DISPERSIONS,
        "--vary",
        "parachutes.drag.area=30 m2..80 m2",
        "--probability",
        "0.9",
        "--confidence",
        "0.999",
        "--samples",
        "40",
    ]);
    assert_eq!(r.code, 2);
    assert!(
        r.stderr.contains("--samples") && r.stderr.contains("too few"),
        "{}",
        r.stderr
    );
}

#[test]
fn robust_impact_velocity_is_bounded_at_the_scenario_height() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--optimize",
        "--minimize",
        "impact-velocity",
        "--dispersions",
        DISPERSIONS,
        "--vary",
        "parachutes.drag.area=30 m2..80 m2",
        "--max-impact-velocity",
        "7 m/s",
        "--probability",
        "0.9",
        "--confidence",
        "0.9",
        "--samples",
        "30",
        "--search-samples",
        "30",
        "--starts",
        "1",
        "--max-iters",
        "8",
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    assert_eq!(j["unit"], "m/s");
    let v = &j["verification"];
    // A sample breaking the 7 m/s limit counts as +∞: a finite bound is within the limit.
    let b = v["optimum"]["bound"].as_f64().unwrap();
    assert!(b > 0.0 && b <= 7.0, "{b}");
    // Flown at the scenario's own release height (1500 ft).
    assert!((v["release_height"].as_f64().unwrap() - 457.2).abs() < 1e-9);
    // A larger canopy lands slower: the optimum is not below the start's area.
    let x = &j["variables"][0];
    assert!(
        x["optimum"].as_f64().unwrap() >= x["start"].as_f64().unwrap(),
        "{x}"
    );
}

/// The standard case with the drag canopy's area varied and a 45 kN drag limit: the
/// scenario's own design (40.5 m²) has too many samples without a height for the bound.
fn no_start_height(format: &str) -> Run {
    robust_run(
        "parachutes.drag.area=30 m2..80 m2",
        "drag=45 kN",
        &["--altitude-range", "50 m..1500 m", "--format", format],
    )
    .ok()
}

#[test]
fn a_starting_design_without_a_height_is_said_in_words() {
    let j = no_start_height("json").json();
    let start = &j["verification"]["start"];
    // No bound: JSON null (the README's "Robust optimisation" section), never a number.
    assert!(start["bound"].is_null(), "{start}");
    let k = start["samples_without"].as_u64().unwrap();
    // 40 samples, q = 0.9 at 90 %: the rank is 39 (P(Bin(40, 0.9) ≤ 37) = 0.777 < 0.9 ≤
    // P(Bin(40, 0.9) ≤ 38) = 0.920), so the bound allows one sample without a height.
    assert_eq!(start["rank"], 39);
    assert!(k > 1, "{start}");
    let text = no_start_height("text").stdout;
    let want = format!(
        "  starting design: no height up to 1500 m meets the limits with probability 0.9 on these \
         samples ({k} of 40 have none; the bound allows at most 1)"
    );
    assert!(text.contains(&want), "{text}");
    assert!(!text.contains("none m"), "{text}");
}
