//! The batch report's verdict, `--strict` for unmet requirements, progress lines without a
//! terminal (issue 11).
use std::fs;
use std::path::Path;

use crate::common::*;

fn batch(dir: &Path, limits: &str, studies: &str) -> String {
    batch_file(
        dir,
        "batch.json",
        &format!(r#""limits": {limits}, "studies": [{studies}]"#),
    )
}

// The standard case lands under the drag chute at its terminal velocity
// V_t = sqrt(2 m g / (rho CdS)) = sqrt(2 · 73.6 · 9.80665 / (1.225 · (0.0074 + 0.75 · 40.5)))
// = 6.23 m/s (store 70 kg + drag chute 3.6 kg; sea-level ISA; README, "Where the model and the
// paper differ"). A 6 m/s limit is therefore broken at every release height, 7 m/s is met.
const FLIGHT: &str = r#"{"name": "flight", "kind": "flight"}"#;

#[test]
fn a_limit_broken_at_the_nominal_design_is_fail_and_strict_exits_3() {
    let dir = scratch("report-strict-nominal");
    let b = batch(&dir, r#"{"max_impact_velocity": "6 m/s"}"#, FLIGHT);
    let out = dir.join("o");
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
    assert_eq!(
        r.code, 0,
        "without --strict the verdict is recorded: {}",
        r.stderr
    );
    let text = fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        text.starts_with("{\n  \"verdict\": {"),
        "the verdict tops summary.json"
    );
    let v = &batch_summary(&out)["verdict"];
    assert_eq!(v["result"], "FAIL");
    assert_eq!(v["requirements_met"], false);
    let row = &v["limits"][0];
    assert_eq!(row["result"], "FAIL", "{row}");
    assert!(row["margin"].as_f64().unwrap() < 0.0, "{row}");
    assert!(v["findings"][0].as_str().unwrap().contains("is broken"), "{v}");
    assert!(r.stdout.contains("verdict: FAIL"), "{}", r.stdout);
    let strict = paradyn(&["batch", &b, "--out", dir.join("s").to_str().unwrap(), "--strict"]);
    assert_eq!(strict.code, 3, "{}", strict.stderr);
    assert!(dir.join("s/report.html").is_file());
    // The same batch with a 7 m/s limit passes, and --strict exits 0.
    let ok = batch(&dir, r#"{"max_impact_velocity": "7 m/s"}"#, FLIGHT);
    let r = paradyn(&[
        "batch",
        &ok,
        "--out",
        dir.join("ok").to_str().unwrap(),
        "--strict",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = &batch_summary(&dir.join("ok"))["verdict"];
    assert_eq!(v["result"], "PASS", "{v}");
    assert_eq!(v["limits"][0]["result"], "PASS");
}

#[test]
fn a_probability_target_no_height_meets_is_fail_and_strict_exits_3() {
    // Only the store mass is dispersed (1 %, 1σ): V_t ∝ sqrt(m), so meeting 6 m/s would need
    // a mass 7 % (7σ) below nominal: no sample meets it at any height, whereas the batch's
    // 7 m/s is met by the nominal design. The Monte Carlo has its own limits, like the review's
    // 'dispersions-impact' study.
    let dir = scratch("report-strict-mc");
    let studies = format!(
        r#"{FLIGHT}, {{"name": "mc", "kind": "monte-carlo", "samples": 20, "seed": 1,
            "limits": {{"max_impact_velocity": "6 m/s"}},
            "dispersions": [{{"path": "store.mass", "distribution": "normal", "sd": "1 %"}}],
            "min_height": {{"probability": 0.5, "from": "300 m", "to": "900 m"}}}}"#
    );
    let b = batch(&dir, r#"{"max_impact_velocity": "7 m/s"}"#, &studies);
    let out = dir.join("o");
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v = &batch_summary(&out)["verdict"];
    assert_eq!(v["result"], "FAIL", "{v}");
    assert_eq!(v["limits"][0]["result"], "PASS", "nominal meets 7 m/s: {v}");
    let p = &v["min_firing_height"]["probabilities"][0];
    assert_eq!(p["study"], "mc");
    assert_eq!(p["result"], "FAIL");
    assert_eq!(p["limits_source"], "study");
    assert!(
        v["findings"][0]
            .as_str()
            .unwrap()
            .contains("no release height in 300..900 m"),
        "{v}"
    );
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    let first = html.find("<section").unwrap();
    assert!(html[first..].starts_with("<section id=\"verdict\""));
    assert!(first < html.find("id=\"study-").unwrap());
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.lines().nth(2).unwrap().starts_with("## Verdict: FAIL"), "{md}");
    let strict = paradyn(&["batch", &b, "--out", dir.join("s").to_str().unwrap(), "--strict"]);
    assert_eq!(strict.code, 3, "{}", strict.stderr);
}

#[test]
fn without_a_terminal_batch_prints_one_line_per_finished_study() {
    let dir = scratch("report-progress");
    let studies = format!(
        r#"{FLIGHT}, {{"name": "alt", "kind": "sweep", "paths": [{{"path": "release.altitude", "values": ["300 m", "900 m"]}}]}}"#
    );
    let b = batch(&dir, r#"{"max_impact_velocity": "7 m/s"}"#, &studies);
    let out = dir.join("o");
    // The test's stderr is a pipe, not a terminal.
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let lines: Vec<&str> = r
        .stderr
        .lines()
        .filter(|l| l.starts_with("batch: study "))
        .collect();
    assert_eq!(lines.len(), 2, "{}", r.stderr);
    for (name, kind) in [("flight", "flight"), ("alt", "sweep")] {
        let l = lines
            .iter()
            .find(|l| l.starts_with(&format!("batch: study {name} ({kind}) ok in ")))
            .unwrap_or_else(|| panic!("no line for {name}: {}", r.stderr));
        assert!(l.ends_with(" s"), "{l}");
    }
    assert!(!r.stderr.contains('\r'), "no progress bar drawn: {:?}", r.stderr);
    let again = paradyn(&["batch", &b, "--out", out.to_str().unwrap(), "--resume"]);
    assert_eq!(again.code, 0, "{}", again.stderr);
    assert!(
        again
            .stderr
            .contains("batch: study flight (flight) ok, reused in "),
        "{}",
        again.stderr
    );
}

/// The standard scenario with Knacke's `Cx` on the drag chute.
fn sirac_with_cx(dir: &Path, cx: &str) -> String {
    let text = fs::read_to_string(root().join("configs/sirac.json")).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    doc["parachutes"][1]["opening_force_coefficient"] = serde_json::from_str(cx).unwrap();
    let p = dir.join("sirac-cx.json");
    fs::write(&p, serde_json::to_string(&doc).unwrap()).unwrap();
    p.display().to_string()
}

#[test]
fn every_opening_with_a_cx_has_knackes_hand_estimate_beside_it() {
    let dir = scratch("report-hand");
    let scen = sirac_with_cx(&dir, "1.2");
    let b = dir.join("b.json");
    fs::write(&b, format!(r#"{{"scenario": {scen:?}, "studies": [{FLIGHT}]}}"#)).unwrap();
    let out = dir.join("o");
    let r = paradyn(&["batch", b.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let s = batch_summary(&out);
    let st = &s["studies"][0]["summary"];
    let hc = st["hand_check"].as_array().unwrap();
    assert_eq!(hc.len(), 1, "only the drag chute has a Cx: {hc:?}");
    let h = &hc[0];
    assert_eq!(h["parachute"], "drag");
    let drag = &st["flight"]["parachutes"][1];
    // Independent recomputation from the scenario and the fill-start conditions the flight
    // reports. Mass at fill start: store 70 kg + packed drag chute 3.6 kg (the pilot chute is
    // released by timer1). Density: ISA troposphere rho = 1.225·(1 − 2.25577e-5·h)^4.2559 at
    // the fill-start height (the trajectory row before it is at most 0.01 s earlier: a few cm
    // at V0 ≈ 66 m/s, 1e-5 relative). Filling law A = 1, B = 3 → n = 3.
    let v0 = drag["fill_start_velocity"].as_f64().unwrap();
    let tf = drag["fill_time"].as_f64().unwrap();
    let hfs = drag["fill_start_altitude"].as_f64().unwrap();
    let rho = 1.225 * (1.0 - 2.25577e-5 * hfs).powf(4.2559);
    let cds = 0.75 * 40.5;
    let a = 2.0 * 73.6 / (cds * rho * v0 * tf);
    assert!((h["mass_kg"].as_f64().unwrap() - 73.6).abs() < 1e-9, "{h}");
    assert!(
        (h["ballistic_mass_ratio"].as_f64().unwrap() / a - 1.0).abs() < 1e-3,
        "{h}: A {a}"
    );
    assert_eq!(h["n"], 3.0);
    // Pflanz, n = 3: s*⁴ = A·3·4/5; X1 = s*³·(5/8)² if s* < 1, else (1 + 1/(4A))⁻².
    let s_star = (a * 12.0 / 5.0).powf(0.25);
    let x1 = if s_star < 1.0 {
        s_star.powi(3) * (5.0f64 / 8.0).powi(2)
    } else {
        (1.0 + 1.0 / (4.0 * a)).powi(-2)
    };
    let hand = 1.2 * x1 * 0.5 * rho * v0 * v0 * cds;
    assert!(
        (h["hand_estimate_n"].as_f64().unwrap() / hand - 1.0).abs() < 1e-3,
        "{h}: {hand}"
    );
    let peak = drag["peak_load"].as_f64().unwrap();
    assert!((h["ratio"].as_f64().unwrap() - peak / h["hand_estimate_n"].as_f64().unwrap()).abs() < 1e-12);
    let html = fs::read_to_string(out.join("report.html")).unwrap();
    assert!(
        html.contains("Knacke&#39;s hand method"),
        "the table is in the report"
    );
    assert!(out.join("data/flight-hand-check.csv").is_file());

    // Without a Cx: no row, no table.
    let b2 = dir.join("b2.json");
    let sirac = root().join("configs/sirac.json");
    fs::write(
        &b2,
        format!(r#"{{"scenario": {sirac:?}, "studies": [{FLIGHT}]}}"#),
    )
    .unwrap();
    let r = paradyn(&[
        "batch",
        b2.to_str().unwrap(),
        "--out",
        dir.join("o2").to_str().unwrap(),
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(!dir.join("o2/data/flight-hand-check.csv").exists());

    // A Cx that is not a positive number is bad input naming the field.
    let bad = sirac_with_cx(&dir, "-1");
    let r = paradyn(&["simulate", &bad]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("parachutes[1].opening_force_coefficient"),
        "{}",
        r.stderr
    );
}

#[test]
fn report_numbers_read_by_their_kind() {
    // configs/sirac.json: timer1 at 9 s, the rocket 3 s after it, line stretch 0.5 s later, so
    // the drag chute starts filling at 9 + 3 + 0.5 = 12.5 s; the pilot chute fills from release.
    let dir = scratch("report-kinds");
    let studies = format!(
        r#"{FLIGHT}, {{"name": "latest", "kind": "latest-opening", "event": "rocket", "range": "0 s..6 s"}}"#
    );
    let b = batch(
        &dir,
        r#"{"max_impact_velocity": "7 m/s", "max_opening_load": {"drag": "45 kN"}}"#,
        &studies,
    );
    let out = dir.join("o");
    let r = paradyn(&["batch", &b, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let md = fs::read_to_string(out.join("report.md")).unwrap();
    // Forces in kN in the verdict, the margin is limit − value, and the table says so.
    let row = md
        .lines()
        .find(|l| l.starts_with("| opening load drag |") && l.ends_with("| PASS |"))
        .unwrap_or_else(|| panic!("no verdict row for the drag load:\n{md}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let kn = |c: &str| -> f64 {
        c.strip_suffix(" kN")
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("{c:?} is not in kN"))
    };
    let (value, limit, margin) = (kn(cells[2]), kn(cells[3]), kn(cells[4]));
    assert_eq!(limit, 45.0);
    // Four significant figures each: the difference agrees to their rounding.
    assert!((limit - value - margin).abs() < 0.01, "{row}");
    assert!(margin > 0.0);
    assert!(
        md.contains("Margin: how far the value is on the safe side of the limit"),
        "{md}"
    );
    // Times at their own precision, not padded to three decimals.
    assert!(md.contains("- pilot: filling from t = 0 s at V0 = "), "{md}");
    assert!(md.contains("- drag: filling from t = 12.5 s at V0 = "), "{md}");
    assert!(md.contains(" kN ("), "peak loads in kN: {md}");
    assert!(md.contains("(scenario: 3 s)."), "{md}");
    assert!(!md.contains(".000 s") && !md.contains("Run time: 0.00 s"), "{md}");
    // summary.json keeps SI: the same margin in N, with the same sign.
    let v = &batch_summary(&out)["verdict"];
    let l = v["limits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["constraint"] == "opening load drag")
        .unwrap();
    assert_eq!(l["unit"], "N");
    let (lv, ll, lm) = (
        l["value"].as_f64().unwrap(),
        l["limit"].as_f64().unwrap(),
        l["margin"].as_f64().unwrap(),
    );
    assert_eq!(ll, 45000.0);
    assert!((ll - lv - lm).abs() < 1e-6 * ll, "{l}");
    assert!(
        (lm / 1000.0 - margin).abs() <= 5e-4 * margin.abs() + 1e-3,
        "{l} vs {row}"
    );
    // The design line says what each event does, as configs/sirac.json writes it.
    assert!(
        md.contains(
            "Sequence: release (at release): deploys pilot; timer1 (9 s after release): releases \
             pilot, fires 400 N for 0.05 s; rocket (3 s after timer1): deploys drag (line stretch \
             0.5 s later), fires 200 N for 0.1 s."
        ),
        "{md}"
    );
    // The time-before-impact rows say what they measure: the drag chute starts filling at
    // 12.5 s (above), so its row's value is the impact time less 12.5 s, against 0 s.
    let label = "drag starts filling before impact (time from fill start to impact)";
    let row = md
        .lines()
        .find(|l| l.starts_with(&format!("| {label} |")))
        .unwrap_or_else(|| panic!("no labelled deployment row:\n{md}"));
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let secs = |c: &str| -> f64 {
        c.strip_suffix(" s")
            .and_then(|c| c.parse().ok())
            .unwrap_or_else(|| panic!("{c:?} is not in s"))
    };
    assert_eq!(secs(cells[3]), 0.0, "{row}");
    let d = v["limits"]
        .as_array()
        .unwrap()
        .iter()
        .find(|l| l["constraint"] == "deployment drag")
        .unwrap();
    assert_eq!(d["label"], label);
    let impact = batch_summary(&out)["studies"]
        .as_array()
        .unwrap()
        .iter()
        .find_map(|s| s["summary"]["flight"]["impact"]["time"].as_f64())
        .unwrap_or_else(|| panic!("no flight study's impact time"));
    let dv = d["value"].as_f64().unwrap();
    assert!((dv - (impact - 12.5)).abs() < 1e-9, "{d} against impact {impact}");
    assert!((secs(cells[2]) - dv).abs() <= 5e-4 * dv, "{row} against {dv}");
}
