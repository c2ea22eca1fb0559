//! The robust optimiser (issue 13) against brute force: one variable, a grid of candidates
//! each evaluated by the existing Monte Carlo `min_height` study with the same seed and
//! samples; the optimiser's design must be the grid's best to within the grid spacing, and
//! its bound on the same samples no higher than the grid's best (both to the tolerance).
use paradyn_design::{Constraints, OpeningLoadLimit, Variable};
use paradyn_report::spec::{dispersions_from_value, Batch, BatchFile};
use paradyn_report::study::robust::{optimize, verification_seed, Problem, RobustOptions};
use paradyn_report::{run_batch, Hooks, StudyResult};

const SIRAC: &str = include_str!("../../../configs/sirac.json");
const DISPERSIONS: &str = include_str!("../../../tests/data/robust/dispersions.json");
const SAMPLES: usize = 40;
const SEED: u64 = 11;
const PATH: &str = "parachutes.drag.area";
const TIMER: &str = "sequence.timer1.trigger.time";
const LIMITS: &str = r#"{"max_impact_velocity": "7 m/s", "max_opening_load": {"drag": "45 kN"}}"#;

/// Run every study of `batch` without progress or checkpoints.
fn run(batch: &Batch) -> Vec<StudyResult> {
    let hooks = Hooks::silent();
    run_batch(batch, &[], "test", &hooks)
}

/// The Monte Carlo study's bound `H_(r)` at each grid value of the variable.
fn grid_bounds(grid: &[f64]) -> Vec<f64> {
    let studies: Vec<String> = grid
        .iter()
        .enumerate()
        .map(|(k, t)| {
            format!(
                r#"{{"name": "g{k}", "kind": "monte-carlo", "samples": {SAMPLES}, "seed": {SEED},
                    "set": {{"{PATH}": "{t} m2"}}, "dispersions": {DISPERSIONS},
                    "min_height": {{"probability": 0.9, "confidence": 0.9, "from": "50 m", "to": "1500 m", "tolerance": "1 cm"}}}}"#
            )
        })
        .collect();
    let text = format!(
        r#"{{"scenario": "sirac.json", "limits": {LIMITS}, "studies": [{}]}}"#,
        studies.join(",")
    );
    let batch = Batch::resolve(&BatchFile::parse(&text).unwrap(), SIRAC, "sirac.json").unwrap();
    run(&batch)
        .iter()
        .map(|r| {
            r.summary["min_height"]["upper_bound_m"]
                .as_f64()
                .unwrap_or(f64::INFINITY)
        })
        .collect()
}

#[test]
fn the_robust_optimum_is_the_best_of_a_brute_force_grid_of_monte_carlo_studies() {
    // The drag canopy's area: a larger one descends slower but takes longer to fill; the
    // nominal design's minimum height is lowest near 90..110 m² (388.3 m at 90 m², 393.2 m at
    // 70 m², 389.8 m at 160 m²), inside the box. The Monte Carlo's `set` keeps the canopy
    // mass, so the optimiser does too.
    let (lo, hi, steps) = (60.0, 140.0, 9);
    let spacing = (hi - lo) / (steps - 1) as f64;
    let grid: Vec<f64> = (0..steps).map(|k| lo + spacing * k as f64).collect();
    let bounds = grid_bounds(&grid);
    let (k_best, b_best) = bounds
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(k, b)| (k, *b))
        .unwrap();
    assert!(b_best.is_finite(), "grid {grid:?} bounds {bounds:?}");

    let doc: serde_json::Value = serde_json::from_str(SIRAC).unwrap();
    let model = paradyn_sim::Model::from_value(&doc).unwrap();
    let dispersions =
        dispersions_from_value(&serde_json::from_str(DISPERSIONS).unwrap(), "dispersions", &model).unwrap();
    let limits = Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "drag".into(),
            limit: 45_000.0,
        }],
        ..Constraints::default()
    };
    let variables = vec![Variable::new(&model, PATH, lo, hi).unwrap()];
    let options = RobustOptions {
        probability: 0.9,
        confidence: 0.9,
        samples: SAMPLES,
        search_samples: SAMPLES,
        seed: SEED,
        range: (50.0, 1500.0),
        fixed_canopy_mass: true,
        ..RobustOptions::default()
    };
    let problem = Problem {
        model: &model,
        limits: &limits,
        variables: &variables,
        dispersions: &dispersions,
        options: &options,
    };
    let r = optimize(&problem, &|_| {}).unwrap();
    let x = r.refine.best.values[0];
    eprintln!(
        "grid {grid:?}\nbounds {bounds:?}\noptimum {x} bound {}",
        r.refine.best.bound
    );
    assert!(
        (x - grid[k_best]).abs() <= spacing,
        "optimum {x} s, grid best {} s (bounds {bounds:?})",
        grid[k_best]
    );
    // Same samples (seed and index): the optimiser's bound is no worse than the grid's best,
    // up to the two searches' 1 cm tolerances.
    assert!(
        r.refine.best.bound <= b_best + 0.02,
        "{} vs {b_best}",
        r.refine.best.bound
    );
    assert_ne!(r.verification.seed, SEED);
    assert_eq!(r.verification.seed, verification_seed(SEED));
}

fn batch_with(study: &str) -> paradyn_report::Result<Batch> {
    let text = format!(r#"{{"scenario": "sirac.json", "limits": {LIMITS}, "studies": [{study}]}}"#);
    Batch::resolve(&BatchFile::parse(&text)?, SIRAC, "sirac.json")
}

#[test]
fn a_robust_optimize_study_runs_in_a_batch_and_rejects_unknown_fields() {
    let study = format!(
        r#"{{"name": "robust", "kind": "robust-optimize", "objective": "min-altitude",
            "vary": ["{TIMER}=3 s..6 s"], "probability": 0.9, "confidence": 0.9,
            "samples": 24, "search_samples": 22, "starts": 1, "max_iters": 4, "seed": 5,
            "range": "50 m..1500 m", "dispersions": {DISPERSIONS}}}"#
    );
    let b = batch_with(&study).unwrap();
    let r = &run(&b)[0];
    assert_eq!(r.error, None);
    let s = &r.summary;
    assert_eq!(s["search"]["seed"], 5);
    assert_eq!(s["verification"]["seed"], verification_seed(5));
    assert!(s["verification"]["optimum"]["bound"].as_f64().unwrap() > 50.0);
    assert!(
        r.findings[0].starts_with("Robust optimum (minimum firing height)"),
        "{:?}",
        r.findings
    );
    // The verdict's first page carries the redesign's finding as a note.
    let v = paradyn_report::verdict::build(&b, std::slice::from_ref(r));
    let note = format!("Redesign under the dispersions (study robust): {}", r.findings[0]);
    assert!(v.notes.contains(&note), "{:?}", v.notes);
    assert!(v.to_markdown().contains(&format!("- {note}")));

    let bad = study.replace("\"seed\": 5", "\"seed\": 5, \"sede\": 1");
    let e = batch_with(&bad).unwrap_err().to_string();
    assert!(e.contains("study robust") && e.contains("sede"), "{e}");
    let bad = study.replace("\"distribution\": \"normal\"", "\"distribution\": \"normall\"");
    let e = batch_with(&bad).unwrap_err().to_string();
    assert!(e.contains("study robust.dispersions[0].distribution"), "{e}");
    let bad = study.replace("\"samples\": 24", "\"samples\": 5");
    let e = batch_with(&bad).unwrap_err().to_string();
    assert!(e.contains("study robust.samples") && e.contains("too few"), "{e}");
}

#[test]
fn a_nominal_height_at_the_bottom_of_the_searched_range_is_said_to_be_at_or_below_it() {
    // The standard case's nominal minimum firing height is 405.3 m with timer #1 at 9 s
    // (README, the paper review); with timer #1 at 3..6 s the drag chute opens 3 to 6 s
    // earlier, lower and slower, so the design already meets the limits at 450 m: the search
    // from 450 m returns its bottom, and the finding must not call 450 m the minimum.
    let study = |range: &str| {
        format!(
            r#"{{"name": "robust", "kind": "robust-optimize", "objective": "min-altitude",
                "vary": ["{TIMER}=3 s..6 s"], "probability": 0.9, "confidence": 0.9,
                "samples": 24, "search_samples": 22, "starts": 1, "max_iters": 4, "seed": 5,
                "range": "{range}", "dispersions": {DISPERSIONS}}}"#
        )
    };
    let r = &run(&batch_with(&study("450 m..1500 m")).unwrap())[0];
    assert_eq!(r.error, None);
    let v = &r.summary["verification"];
    assert_eq!(v["nominal_min_height"], 450.0, "{v}");
    assert_eq!(v["nominal_min_height_at_range_bottom"], true, "{v}");
    assert!(
        r.findings[0]
            .contains("nominal minimum firing height is at or below the searched range's bottom, 450 m"),
        "{:?}",
        r.findings
    );
    // From 50 m the nominal minimum is a crossing inside the range, printed as a height.
    let r = &run(&batch_with(&study("50 m..1500 m")).unwrap())[0];
    let v = &r.summary["verification"];
    assert_eq!(v["nominal_min_height_at_range_bottom"], false, "{v}");
    let h = v["nominal_min_height"].as_f64().unwrap();
    assert!(h > 50.0 && h < 405.3, "{h}");
    assert!(!r.findings[0].contains("at or below"), "{:?}", r.findings);
}

#[test]
fn a_start_design_without_a_bound_is_said_in_words_in_the_finding_and_the_table() {
    // The standard case with a 45 kN drag limit: the scenario's 40.5 m² drag canopy leaves
    // too many of the 40 fresh samples without a height for the 0.9-quantile's bound.
    let study = format!(
        r#"{{"name": "robust", "kind": "robust-optimize", "objective": "min-altitude",
            "vary": ["{PATH}=30 m2..80 m2"], "probability": 0.9, "confidence": 0.9,
            "samples": 40, "search_samples": 24, "starts": 2, "max_iters": 6,
            "range": "50 m..1500 m", "dispersions": {DISPERSIONS}}}"#
    );
    let r = &run(&batch_with(&study).unwrap())[0];
    assert_eq!(r.error, None);
    let start = &r.summary["verification"]["start"];
    assert!(start["bound"].is_null(), "{start}");
    let k = start["samples_without"].as_u64().unwrap();
    // Rank 39 of 40 at q = 0.9, 90 % (P(Bin(40, 0.9) ≤ 38) = 0.920 ≥ 0.9 > 0.777 at 37).
    let words = format!(
        "(start design none — no height up to 1500 m meets the limits with probability 0.9 on \
         these samples ({k} of 40 have none; the bound allows at most 1))"
    );
    assert!(r.findings[0].contains(&words), "{:?}", r.findings);
    assert!(!r.findings[0].contains("— m"), "{:?}", r.findings);
    let md = r.tables[0].to_markdown();
    let row = md
        .lines()
        .find(|l| l.contains("start design: upper confidence bound"))
        .unwrap();
    assert!(
        row.contains("none: no height up to 1500 m") && !row.contains("| m"),
        "{row}"
    );
}
