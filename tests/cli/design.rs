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

/// Every canopy deployed and not released before impact is fully open before impact.
fn assert_fully_open(summary: &serde_json::Value) {
    let t_i = summary["impact"]["time"].as_f64().unwrap();
    for p in summary["parachutes"].as_array().unwrap() {
        if p["deploy_time"].is_null() || p["release_time"].as_f64().is_some_and(|t| t <= t_i) {
            continue;
        }
        let t = p["full_open_time"].as_f64();
        assert!(
            t.is_some_and(|t| t <= t_i),
            "{} not fully open before impact at {t_i} s: {p}",
            p["name"]
        );
    }
}

#[test]
fn design_readme_optimize_example_leaves_every_canopy_fully_open() {
    // Before the full-opening constraint this example answered 69.9 m with the drag chute's
    // filling started 0.44 s before impact and never finished (full_open_time null).
    let r = paradyn(&[
        "design",
        SIRAC,
        "--optimize",
        "--minimize",
        "min-altitude",
        "--vary",
        "sequence.timer1.trigger.time=3 s..12 s",
        "--vary",
        "sequence.rocket.trigger.delay=0.5 s..4 s",
        "--vary",
        "parachutes.drag.area=30 m2..80 m2",
        "--max-impact-velocity",
        "7 m/s",
        "--max-opening-load",
        "drag=40 kN",
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    assert_eq!(j["feasible"], true);
    assert_fully_open(&j["optimum"]["summary"]);
    let rows = j["optimum"]["evaluation"]["values"].as_array().unwrap();
    let row = rows.iter().find(|v| v["name"] == "full open drag").unwrap();
    assert_eq!(row["kind"], "full_open");
    assert_eq!(row["unit"], "s");
    assert!(row["slack"].as_f64().unwrap() >= 0.0, "{row}");
}

#[test]
fn design_window_min_altitude_is_fully_open_unless_partial_opening_is_allowed() {
    let w = "tests/data/design/window.json";
    let r = paradyn(&["design", w, "--min-altitude", "--format", "json"]).ok();
    let j = r.json();
    let h = j["min_altitude"].as_f64().unwrap();
    assert_fully_open(&j["summary"]);
    assert_eq!(j["binding_constraint"], "full open pilot");
    // --allow-partial-open and "require_full_open": false both bring back the old answer, with
    // the pilot still filling at impact.
    let dir = scratch("design-partial");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join(w)).unwrap()).unwrap();
    doc["design"] = serde_json::json!({"require_full_open": false});
    let p = write(&dir, "w.json", &doc.to_string());
    let flag = paradyn(&[
        "design",
        w,
        "--min-altitude",
        "--allow-partial-open",
        "--format",
        "json",
    ])
    .ok();
    let sect = paradyn(&["design", &p, "--min-altitude", "--format", "json"]).ok();
    let (jf, js) = (flag.json(), sect.json());
    let hf = jf["min_altitude"].as_f64().unwrap();
    assert!(hf < h - 1.0, "{hf} vs {h}");
    assert_eq!(js["min_altitude"].as_f64().unwrap(), hf);
    let pilot = &jf["summary"]["parachutes"][0];
    assert_eq!(pilot["name"], "pilot");
    assert!(pilot["full_open_time"].is_null(), "{pilot}");
    let names: Vec<&str> = jf["evaluation"]["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["name"].as_str().unwrap())
        .collect();
    assert!(!names.iter().any(|n| n.starts_with("full open")), "{names:?}");
}

#[test]
fn design_min_full_open_height_from_flag_and_section() {
    let r = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--min-full-open-height",
        "150 m",
        "--format",
        "json",
    ])
    .ok();
    let j = r.json();
    let h = j["min_altitude"].as_f64().unwrap();
    assert_eq!(j["binding_constraint"], "full-open height drag");
    let drag = &j["summary"]["parachutes"][1];
    assert_eq!(drag["name"], "drag");
    let h_open = drag["full_open_altitude"].as_f64().unwrap();
    assert!((150.0..150.05).contains(&h_open), "{h_open}");
    let dir = scratch("design-open-height");
    let mut doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join(SIRAC)).unwrap()).unwrap();
    doc["design"] = serde_json::json!({"min_full_open_height": "150 m"});
    let p = write(&dir, "s.json", &doc.to_string());
    let s = paradyn(&["design", &p, "--min-altitude", "--format", "json"]).ok();
    assert_eq!(s.json()["min_altitude"].as_f64().unwrap(), h);
    // The flag wins over the section.
    let f = paradyn(&[
        "design",
        &p,
        "--min-altitude",
        "--min-full-open-height",
        "0 m",
        "--format",
        "json",
    ])
    .ok();
    assert!(f.json()["min_altitude"].as_f64().unwrap() < h - 100.0);
    // Bad values: one error naming the flag or the field, exit 2.
    for (args, name) in [
        (vec!["--min-full-open-height=-5 m"], "--min-full-open-height"),
        (vec!["--min-full-open-height", "5 s"], "--min-full-open-height"),
        (
            vec!["--min-full-open-height", "50 m", "--allow-partial-open"],
            "--min-full-open-height",
        ),
    ] {
        let mut a = vec!["design", SIRAC, "--min-altitude"];
        a.extend(args.iter().copied());
        let r = paradyn(&a);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(name), "{args:?}: {}", r.stderr);
    }
    for bad in [
        serde_json::json!({"min_full_open_height": "5 s"}),
        serde_json::json!({"min_full_open_height": "50 m", "require_full_open": false}),
        serde_json::json!({"require_full_open": "yes"}),
    ] {
        doc["design"] = bad.clone();
        let p = write(&dir, "bad.json", &doc.to_string());
        let r = paradyn(&["design", &p, "--min-altitude"]);
        assert_eq!(r.code, 2, "{bad}: {}", r.stderr);
        assert!(r.stderr.contains("design."), "{bad}: {}", r.stderr);
    }
}

#[test]
fn design_huge_counts_exit_2_naming_the_flag_and_write_nothing() {
    let dir = scratch("design-counts");
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let huge = "18446744073709551615";
    let area = "parachutes.drag.area=30 m2..80 m2";
    for (args, flag) in [
        (vec!["--min-altitude", "--scan-points", huge], "--scan-points"),
        (vec!["--min-altitude", "--scan-points", "20001"], "--scan-points"),
        (
            vec!["--min-altitude", "--scan-points", "100", "--max-flights", "50"],
            "--scan-points",
        ),
        (vec!["--min-altitude", "--max-flights", "0"], "--max-flights"),
        (vec!["--min-altitude", "--max-flights", huge], "--max-flights"),
        (
            vec!["--latest-opening", "rocket", "--scan-points", huge],
            "--scan-points",
        ),
        (
            vec![
                "--optimize",
                "--minimize",
                "canopy-area",
                "--vary",
                area,
                "--starts",
                huge,
            ],
            "--starts",
        ),
        (
            vec![
                "--optimize",
                "--minimize",
                "canopy-area",
                "--vary",
                area,
                "--max-iters",
                huge,
            ],
            "--max-iters",
        ),
    ] {
        let mut a = vec!["design", SIRAC, "--out", o];
        a.extend(args.iter().copied());
        let r = paradyn(&a);
        assert_eq!(r.code, 2, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(flag), "{args:?}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{args:?}: {}", r.stderr);
        assert!(!out.exists(), "{args:?}: left {}", out.display());
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "{args:?}: staging left"
        );
    }
}

#[test]
fn batch_huge_counts_exit_2_naming_the_field() {
    let dir = scratch("batch-counts");
    let scen = root().join(SIRAC);
    for (study, field) in [
        (
            r#"{"name": "m", "kind": "min-altitude", "scan_points": 1e11}"#,
            "m.scan_points",
        ),
        (
            r#"{"name": "m", "kind": "min-altitude", "scan_points": 100000000000}"#,
            "m.scan_points",
        ),
        (
            r#"{"name": "m", "kind": "min-altitude", "scan_points": 18446744073709551615}"#,
            "m.scan_points",
        ),
        (
            r#"{"name": "o", "kind": "optimize", "vary": ["parachutes.drag.area=30 m2..80 m2"],
                "objective": "canopy-area", "starts": 18446744073709551615}"#,
            "o.starts",
        ),
        (
            r#"{"name": "o", "kind": "optimize", "vary": ["parachutes.drag.area=30 m2..80 m2"],
                "objective": "canopy-area", "max_iters": 18446744073709551615}"#,
            "o.max_iters",
        ),
    ] {
        let b = write(
            &dir,
            "b.json",
            &format!(
                r#"{{"scenario": {:?}, "studies": [{study}]}}"#,
                scen.to_str().unwrap()
            ),
        );
        let out = dir.join("out");
        let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{study}: {}", r.stderr);
        assert!(r.stderr.contains(field), "{study}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{study}: {}", r.stderr);
        assert!(!out.exists(), "{study}: wrote {}", out.display());
    }
}

#[test]
fn batch_limits_carry_the_full_open_constraints() {
    // The batch's limits accept the new fields, and the designer study answers as the CLI.
    let dir = scratch("batch-open-height");
    let scen = root().join(SIRAC);
    let b = write(
        &dir,
        "b.json",
        &format!(
            r#"{{"scenario": {:?}, "limits": {{"min_full_open_height": "150 m"}},
                "studies": [{{"name": "m", "kind": "min-altitude"}}]}}"#,
            scen.to_str().unwrap()
        ),
    );
    let out = dir.join("out");
    paradyn(&["batch", &b, "--out", out.to_str().unwrap()]).ok();
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let text = s.to_string();
    let d = paradyn(&[
        "design",
        SIRAC,
        "--min-altitude",
        "--min-full-open-height",
        "150 m",
        "--format",
        "json",
    ])
    .ok();
    let h = d.json()["min_altitude"].as_f64().unwrap();
    assert!(text.contains(&format!("{h}")), "{h} not in {text:.2000}");
    assert!(text.contains("full-open height drag"), "{text:.2000}");
    let bad = write(
        &dir,
        "bad.json",
        &format!(
            r#"{{"scenario": {:?}, "limits": {{"min_full_open_height": "5 kg"}},
                "studies": [{{"name": "m", "kind": "min-altitude"}}]}}"#,
            scen.to_str().unwrap()
        ),
    );
    let r = paradyn(&["batch", &bad, "--out", dir.join("out2").to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("limits.min_full_open_height"), "{}", r.stderr);
}
