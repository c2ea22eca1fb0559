//! `paradyn design` tests: exit codes, JSON fields, the design section, output directories.
//! The numerical checks against brute force and closed forms are in crates/paradyn-design/tests.
use crate::common::*;

const SIRAC: &str = "configs/sirac.json";

#[test]
fn design_min_altitude_json_has_the_documented_fields() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--max-impact-velocity",
        "7 m/s",
        "--max-opening-load",
        "drag=45 kN",
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    let h = j["min_altitude"].as_f64().unwrap();
    assert!(h > 300.0 && h < 457.2, "{h}");
    assert_eq!(j["feasible"], true);
    assert_eq!(j["impact_velocity_kind"], "ground");
    assert!(j["binding_constraint"].is_string());
    assert!((j["margin"].as_f64().unwrap() - (457.2 - h)).abs() < 1e-6);
    assert!(j["scan"].as_array().unwrap().len() >= 51);
    assert!(j["flights"].as_u64().unwrap() > 51);
    assert!(j["summary"]["impact"]["velocity"].as_f64().unwrap() <= 7.0);
}

#[test]
fn design_text_says_which_impact_velocity() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--max-impact-velocity",
        "7 m/s",
        "--impact-velocity",
        "vertical",
    ])
    .ok();
    assert!(r.stdout.contains("vertical component"), "{}", r.stdout);
    assert!(r.stdout.contains("minimum altitude:"), "{}", r.stdout);
}

#[test]
fn design_infeasible_limits_exit_3_after_printing() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--max-impact-velocity",
        "2 m/s",
        "--format",
        "json",
    ]);
    assert_eq!(r.code, 3, "stderr: {}", r.stderr);
    let j = r.json();
    assert_eq!(j["feasible"], false);
    assert!(j["min_altitude"].is_null());
    assert!(!j["best_infeasible"]["violated"].as_array().unwrap().is_empty());
    assert!(r.stderr.contains("infeasible"), "{}", r.stderr);
}

#[test]
fn design_bad_vary_paths_and_ranges_exit_2() {
    for vary in [
        "parachutes.main.area=30 m2..80 m2",
        "parachutes.drag.area=80 m2..30 m2",
        "parachutes.drag.area=30 s..80 s",
        "sequence.rocket.trigger.time=1 s..2 s",
        "parachutes.drag.colour=1..2",
    ] {
        let r = paradyn(&[
            "design",
            SIRAC,
            "--optimize",
            "--minimize",
            "canopy-area",
            "--vary",
            vary,
            "--max-impact-velocity",
            "7 m/s",
        ]);
        assert_eq!(r.code, 2, "{vary}: {}", r.stderr);
        assert!(r.stderr.contains("--vary"), "{vary}: {}", r.stderr);
    }
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--altitude-range",
        "500 m..100 m",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--max-opening-load",
        "main=4 kN",
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("main"), "{}", r.stderr);
    let r = paradyn(&["design", SIRAC, "--latest-opening", "nope"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
}

#[test]
fn design_section_is_read_and_flags_win() {
    let dir = scratch("design-section");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join(SIRAC)).unwrap()).unwrap();
    doc["design"] = serde_json::json!({"max_impact_velocity": "2 m/s", "altitude_range": "10 m..3000 m"});
    let p = write(&dir, "s.json", &doc.to_string());
    let r = paradyn(&["design", &p, "--min-altitude", "--format", "json"]);
    assert_eq!(r.code, 3, "{}", r.stderr);
    let r = paradyn(&[
        "design",
        &p,
        "--min-altitude",
        "--max-impact-velocity",
        "7 m/s",
        "--format",
        "json",
    ])
    .ok();
    assert_eq!(r.json()["range"][1], 3000.0);
    doc["design"] = serde_json::json!({"max_impact_velocity": "7 m/s", "colour": 3});
    let p = write(&dir, "bad.json", &doc.to_string());
    let r = paradyn(&["design", &p, "--min-altitude"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("design.colour"), "{}", r.stderr);
}

#[test]
fn design_latest_opening_and_out_dir() {
    let dir = scratch("design-out");
    let out = dir.join("res");
    let r = paradyn(&[
        "design",
        SIRAC,
        "--latest-opening",
        "rocket",
        "--max-impact-velocity",
        "7 m/s",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    assert_eq!(j["trigger"], "delay");
    assert!(j["latest"].as_f64().unwrap() > 3.0);
    assert!(out.join("result.json").exists() && out.join("scan.csv").exists());
}

#[test]
fn design_optimize_writes_a_trace() {
    let dir = scratch("design-opt");
    let out = dir.join("opt");
    let r = paradyn(&[
        "design",
        SIRAC,
        "--optimize",
        "--minimize",
        "canopy-area",
        "--vary",
        "parachutes.drag.area=20 m2..80 m2",
        "--max-impact-velocity",
        "7 m/s",
        "--starts",
        "2",
        "--max-iters",
        "30",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    assert_eq!(j["feasible"], true);
    assert!(j["optimum"]["evaluation"]["values"][0]["slack"].as_f64().unwrap() >= 0.0);
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert!(
        trace.starts_with("start,iteration,best_cost,parachutes.drag.area_m2"),
        "{trace}"
    );
}

#[test]
fn design_sensitivity_reports_derivatives() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--sensitivity",
        "sequence.timer1.trigger.time",
        "--max-impact-velocity",
        "7 m/s",
        "--format",
        "json",
    ])
    .ok();
    let row = &r.json()["rows"][0];
    // Firing later needs more height: the derivative is positive (of the order of the fall speed).
    let d = row["d_min_altitude"].as_f64().unwrap();
    assert!(d > 5.0 && d < 100.0, "{d}");
    assert!(row["step"].as_f64().unwrap() > 0.0);
}
