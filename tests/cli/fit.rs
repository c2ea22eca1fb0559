//! `paradyn fit` through the real binary: the example record, JSON and output directory,
//! `--write-config`, and every class of bad file (exit 2, file and line in the message,
//! nothing written).
use crate::common::*;
use paradyn_fit::synth;

const HEAD: &str = "run,time,drag_area,velocity,canopy_area\n";

fn rows(run: &str, n: usize) -> String {
    (0..n)
        .map(|i| format!("{run},{},{},30,40.5\n", i as f64 * 0.05, i as f64))
        .collect()
}

/// Known constants of `tests/data/drag-chute-tunnel.csv` (its generator,
/// crates/paradyn-fit/examples/gen_tunnel_data.rs).
const TRUE_ABC: (f64, f64, f64) = (1.0, 3.0, 2.0);

fn inside(v: &serde_json::Value, x: f64) -> bool {
    let lo = v[0].as_f64().unwrap();
    let hi = v[1].as_f64().unwrap();
    lo <= x && x <= hi
}

#[test]
fn fit_example_record_table_and_verdict() {
    let r = paradyn(&["fit", "tests/data/drag-chute-tunnel.csv"]).ok();
    for word in ["A ", "B ", "C ", "95 % interval", "verdict", "v20", "v60", "R²"] {
        assert!(r.stdout.contains(word), "missing {word:?} in\n{}", r.stdout);
    }
}

#[test]
fn fit_json_recovers_the_generating_constants() {
    let r = paradyn(&["fit", "tests/data/drag-chute-tunnel.csv", "--format", "json"]).ok();
    let j = r.json();
    let (a, b, c) = TRUE_ABC;
    for (k, v) in [("a", a), ("b", b), ("c", c)] {
        assert!(
            inside(&j["confidence_95"][k], v),
            "{k}: {v} outside {}",
            j["confidence_95"][k]
        );
    }
    assert!((j["c"].as_f64().unwrap() - c).abs() < 0.02);
    assert_eq!(j["runs"].as_array().unwrap().len(), 5);
    for run in j["runs"].as_array().unwrap() {
        assert!(run["run"].is_string() && run["rms"].is_f64());
        assert!((run["full_drag_area"].as_f64().unwrap() - 30.375).abs() < 0.3);
    }
    assert!(j["rms"].as_f64().unwrap() > 0.2 && j["rms"].as_f64().unwrap() < 0.4);
    assert!(j["r_squared"].as_f64().unwrap() > 0.99);
}

#[test]
fn fit_out_writes_json_residuals_and_figures() {
    let dir = scratch("fit-out");
    let csv = root().join("tests/data/drag-chute-tunnel.csv");
    let out = dir.join("results/fit-drag");
    let r = paradyn_in(
        &dir,
        &[
            "fit",
            csv.to_str().unwrap(),
            "--format",
            "json",
            "--out",
            "results/fit-drag",
        ],
    )
    .ok();
    let _ = r.json();
    for f in [
        "fit.json",
        "residuals.csv",
        "fit-runs.svg",
        "fit-collapse.svg",
        "fit-residuals.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let res = std::fs::read_to_string(out.join("residuals.csv")).unwrap();
    assert!(res.starts_with("run,line,time_s,tau,drag_area_m2,fitted_m2,residual_m2\n"));
    assert_eq!(res.lines().count(), 401);
    let svg = std::fs::read_to_string(out.join("fit-runs.svg")).unwrap();
    assert!(svg.contains("time since line stretch t (s)") && svg.contains("drag area CdS (m²)"));
    let svg = std::fs::read_to_string(out.join("fit-collapse.svg")).unwrap();
    assert!(svg.contains("τ"));
    // A second run into the now non-empty directory is refused.
    let again = paradyn_in(&dir, &["fit", csv.to_str().unwrap(), "--out", "results/fit-drag"]);
    assert_eq!(again.code, 2, "{}", again.stderr);
}

#[test]
fn fit_force_and_dynamic_pressure_form() {
    let dir = scratch("fit-force");
    let specs = synth::drag_chute_runs(&[25.0, 45.0, 65.0], 90, 1.5, 0.3);
    let rec = synth::record(&specs, 1.0, 3.0, 2.0, 17, false);
    let path = write(&dir, "force.csv", &synth::to_csv(&rec, true));
    let j = paradyn(&["fit", &path, "--format", "json"]).ok().json();
    assert!(
        inside(&j["confidence_95"]["b"], 3.0) && inside(&j["confidence_95"]["c"], 2.0),
        "{}",
        j["confidence_95"]
    );
}

#[test]
fn fit_given_full_drag_area() {
    let dir = scratch("fit-given");
    let specs = synth::drag_chute_runs(&[20.0, 40.0, 60.0], 80, 1.5, 0.3);
    let rec = synth::record(&specs, 0.8, 3.5, 2.5, 23, true);
    let path = write(&dir, "given.csv", &synth::to_csv(&rec, false));
    let j = paradyn(&["fit", &path, "--format", "json"]).ok().json();
    for run in j["runs"].as_array().unwrap() {
        assert_eq!(run["full_drag_area"].as_f64().unwrap(), 30.375);
        assert_eq!(run["full_drag_area_fitted"], false);
    }
    for (k, v) in [("a", 0.8), ("b", 3.5), ("c", 2.5)] {
        assert!(
            inside(&j["confidence_95"][k], v),
            "{k}: {}",
            j["confidence_95"][k]
        );
    }
}

const SCENARIO: &str = r#"{
  "name": "SIRAC standard drop",
  "parachutes": [
    {"name": "pilot", "area": "2.26 m2", "filling": {"a": 1, "b": 2, "c": 5}},
    {"name": "drag", "area": "40.5 m2",
     "filling": {"a": 1, "b": 3, "c": 2}, "cd": 0.75}
  ]
}
"#;

#[test]
fn fit_write_config_edits_only_the_filling_block() {
    let dir = scratch("fit-config");
    let cfg = write(&dir, "sirac.json", SCENARIO);
    let csv = root().join("tests/data/drag-chute-tunnel.csv");
    let j = paradyn(&[
        "fit",
        csv.to_str().unwrap(),
        "--format",
        "json",
        "--write-config",
        &cfg,
        "--parachute",
        "drag",
    ])
    .ok()
    .json();
    let text = std::fs::read_to_string(&cfg).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["a", "b", "c"] {
        assert_eq!(v["parachutes"][1]["filling"][k].as_f64(), j[k].as_f64(), "{k}");
    }
    // Everything outside the three numbers is byte-for-byte the same.
    let start = text.rfind("\"filling\": {\"a\": ").unwrap();
    let tail = text[start..].find("}, \"cd\"").unwrap();
    let before = SCENARIO.rfind("\"filling\": {\"a\": ").unwrap();
    assert_eq!(text[..start], SCENARIO[..before]);
    assert_eq!(
        text[start + tail..],
        SCENARIO[SCENARIO.find("}, \"cd\"").unwrap()..]
    );
}

#[test]
fn fit_write_config_errors_exit_2_and_leave_the_file() {
    let dir = scratch("fit-config-bad");
    let csv = root().join("tests/data/drag-chute-tunnel.csv");
    let csv = csv.to_str().unwrap();
    let cases = [
        ("unknown.json", SCENARIO, "main", "parachutes"),
        (
            "nofill.json",
            r#"{"parachutes": [{"name": "drag"}]}"#,
            "drag",
            "parachutes[0].filling",
        ),
        (
            "broken.json",
            "{\"parachutes\": [\n  {\"name\": \"drag\",}\n]}",
            "drag",
            "line 2",
        ),
    ];
    for (name, text, chute, needle) in cases {
        let cfg = write(&dir, name, text);
        let out = dir.join(format!("out-{name}"));
        let r = paradyn(&[
            "fit",
            csv,
            "--write-config",
            &cfg,
            "--parachute",
            chute,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        assert!(
            r.stderr.contains(name) && r.stderr.contains(needle),
            "{name}: {}",
            r.stderr
        );
        assert_eq!(std::fs::read_to_string(&cfg).unwrap(), text);
        assert!(!out.exists());
    }
    // --write-config without --parachute is a usage error.
    let r = paradyn(&["fit", csv, "--write-config", "x.json"]);
    assert_eq!(r.code, 2);
}

#[test]
fn fit_bad_files_exit_2_with_file_and_line() {
    let dir = scratch("fit-bad");
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "missing-column.csv",
            "run,time,velocity,canopy_area\nr,0,30,40.5\n".into(),
            "line 1",
        ),
        (
            "non-numeric.csv",
            format!("{HEAD}{}r,abc,1,30,40.5\n", rows("r", 6)),
            "line 8",
        ),
        (
            "nan.csv",
            format!("{HEAD}{}r,1,NaN,30,40.5\n", rows("r", 6)),
            "line 8",
        ),
        (
            "negative-time.csv",
            format!("{HEAD}r,-0.5,0,30,40.5\n{}", rows("r", 6)),
            "line 2",
        ),
        (
            "backwards.csv",
            format!("{HEAD}{}r,0.1,1,30,40.5\n", rows("r", 6)),
            "line 8",
        ),
        (
            "too-few.csv",
            format!("{HEAD}{}{}", rows("a", 8), rows("b", 3)),
            "line 10",
        ),
        (
            "velocity-changes.csv",
            format!("{HEAD}{}r,1,1,31,40.5\n", rows("r", 6)),
            "line 8",
        ),
        (
            "area-changes.csv",
            format!("{HEAD}{}r,1,1,30,41\n", rows("r", 6)),
            "line 8",
        ),
        ("empty.csv", String::new(), "line 1"),
        ("ragged.csv", format!("{HEAD}{}r,1,1\n", rows("r", 6)), "line 8"),
    ];
    for (name, text, line) in cases {
        let path = write(&dir, name, &text);
        let out = dir.join(format!("out-{name}"));
        let r = paradyn(&["fit", &path, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{name}: {}", r.stderr);
        assert!(
            r.stderr.contains(name) && r.stderr.contains(line),
            "{name}: expected {line:?} in {}",
            r.stderr
        );
        assert_eq!(
            r.stderr.lines().count(),
            1,
            "{name}: one clear error\n{}",
            r.stderr
        );
        assert!(r.stdout.is_empty());
        assert!(!out.exists(), "{name}: output written");
    }
    let r = paradyn(&["fit", "no/such/file.csv"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("no/such/file.csv"));
}
