//! `paradyn simulate`: the standard case end to end, outputs, overrides, exit codes, and every
//! class of bad input through the real binary.
use serde_json::{json, Value};

use crate::common::*;

fn standard() -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join("configs/sirac.json")).unwrap()).unwrap()
}

#[test]
fn standard_case_text() {
    let r = paradyn(&["simulate", "configs/sirac.json"]).ok();
    for needle in [
        "release",
        "timer1",
        "rocket",
        "pilot",
        "drag",
        "Impact",
        "load factor",
        "V_t",
    ] {
        assert!(r.stdout.contains(needle), "missing {needle:?} in\n{}", r.stdout);
    }
}

#[test]
fn standard_case_json_has_the_documented_fields() {
    let j = paradyn(&["simulate", "configs/sirac.json", "--format", "json"])
        .ok()
        .json();
    for k in [
        "time",
        "velocity",
        "vertical_velocity",
        "range",
        "downrange",
        "crossrange",
        "east",
        "north",
        "bearing",
    ] {
        assert!(j["impact"][k].is_f64(), "impact.{k}");
    }
    // Planar: range = |downrange|, crossrange 0, heading 0 puts the landing point north.
    assert_eq!(j["impact"]["range"], j["impact"]["downrange"]);
    assert_eq!(j["impact"]["crossrange"], 0.0);
    assert_eq!(j["impact"]["north"], j["impact"]["downrange"]);
    for p in j["parachutes"].as_array().unwrap() {
        assert_eq!(p["count"], 1);
        assert!(p.get("peak_cluster_load").is_none(), "only for clusters");
        let st = p["stages"].as_array().unwrap();
        assert_eq!(st.len(), 1, "one stage when unreefed");
        assert_eq!(st[0]["number"], 0);
        assert_eq!(st[0]["drag_area_ratio"], 1.0);
        assert_eq!(st[0]["peak_load"], p["peak_load"]);
        assert_eq!(st[0]["start_time"], p["fill_start_time"]);
        assert_eq!(st[0]["start_velocity"], p["fill_start_velocity"]);
    }
    for p in j["parachutes"].as_array().unwrap() {
        for k in [
            "name",
            "fill_start_time",
            "fill_start_velocity",
            "fill_time",
            "peak_load",
            "peak_load_time",
        ] {
            assert!(!p[k].is_null(), "parachutes[].{k}");
        }
    }
    assert!(j["peak_load_factor"].is_f64() && j["peak_jerk"].is_f64());
    for e in j["events"].as_array().unwrap() {
        for k in ["name", "time", "altitude", "velocity"] {
            assert!(!e[k].is_null(), "events[].{k}");
        }
    }
    assert_eq!(j["stages"].as_array().unwrap().len(), 3);
    assert!(j["stages"][2]["terminal_velocity"].is_f64() && j["stages"][2]["start_time"].is_f64());
    assert!(
        j["solver"]["steps"].as_u64().unwrap() > 10 && j["solver"]["rhs_evaluations"].as_u64().unwrap() > 60
    );
    // Release altitude 1500 ft = 457.2 m, events at 0, 9, 12 s (the paper's timers).
    assert!((j["events"][0]["altitude"].as_f64().unwrap() - 457.2).abs() < 1e-9);
    assert_eq!(j["events"][2]["time"].as_f64(), Some(12.0));
}

#[test]
fn out_writes_summary_and_trajectory() {
    let dir = scratch("sim-out");
    let out = dir.join("run");
    let r = paradyn(&[
        "simulate",
        "configs/sirac.json",
        "--out",
        out.to_str().unwrap(),
        "--format",
        "json",
    ])
    .ok();
    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary, r.json(), "summary.json is the object printed on stdout");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    // Model 2's crossrange columns sit beside their downrange ones.
    assert!(
        header.starts_with("time_s,x_m,y_m,h_m,vx_m_s,vy_m_s,vh_m_s,speed_m_s,"),
        "{header}"
    );
    for col in [
        "time_s",
        "x_m",
        "y_m",
        "h_m",
        "vx_m_s",
        "vy_m_s",
        "vh_m_s",
        "speed_m_s",
        "angle_deg",
        "density_kg_m3",
        "mass_kg",
        "drag_area_m2",
        "added_mass_kg",
        "load_pilot_N",
        "load_drag_N",
        "load_factor_g",
        "stage",
    ] {
        assert!(
            header.split(',').any(|h| h == col),
            "missing column {col} in {header}"
        );
    }
    let rows: Vec<&str> = lines.collect();
    // 0.05 s output interval over ~22.7 s plus event rows.
    assert!(rows.len() > 450, "{} rows", rows.len());
    assert!(
        rows.iter().any(|r| r.ends_with(",rocket")),
        "an event row for the rocket"
    );
    assert!(rows.last().unwrap().ends_with(",impact"));
    // No staging directory left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}

#[test]
fn out_refuses_a_non_empty_directory() {
    let dir = scratch("sim-busy");
    std::fs::write(dir.join("keep.txt"), "x").unwrap();
    let r = paradyn(&["simulate", "configs/sirac.json", "--out", dir.to_str().unwrap()]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("not empty"));
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
}

#[test]
fn failed_flight_exits_1_and_writes_nothing() {
    let dir = scratch("sim-fail");
    let mut v = standard();
    v["solver"] = json!({"max_time": "5 s"});
    let cfg = write(&dir, "short.json", &v.to_string());
    let out = dir.join("never");
    let r = paradyn(&["simulate", &cfg, "--out", out.to_str().unwrap()]);
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(r.stderr.contains("time limit of 5 s"), "{}", r.stderr);
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "only the config remains"
    );
}

#[test]
fn set_and_altitude_override_by_path() {
    let base = paradyn(&["simulate", "configs/sirac.json", "--format", "json"])
        .ok()
        .json();
    let r = paradyn(&[
        "simulate",
        "configs/sirac.json",
        "--format",
        "json",
        "--set",
        "parachutes.drag.area=50 m2",
        "--set",
        "sequence.rocket.trigger.delay=2 s",
        "--set",
        "sequence.timer1.trigger.time=8 s",
        "--set",
        "store.mass=72 kg",
        "--altitude",
        "400 m",
    ])
    .ok()
    .json();
    assert_eq!(r["release_altitude"].as_f64(), Some(400.0));
    assert_eq!(r["events"][1]["time"].as_f64(), Some(8.0));
    assert_eq!(r["events"][2]["time"].as_f64(), Some(10.0));
    assert_eq!(r["parachutes"][1]["fill_start_time"].as_f64(), Some(10.5));
    assert_ne!(r["impact"]["time"], base["impact"]["time"]);
    // Same as editing the file.
    let dir = scratch("sim-set");
    let mut v = standard();
    v["parachutes"][1]["area"] = json!("50 m2");
    v["sequence"][2]["trigger"]["delay"] = json!("2 s");
    v["sequence"][1]["trigger"]["time"] = json!("8 s");
    v["store"]["mass"] = json!("72 kg");
    v["release"]["altitude"] = json!("400 m");
    let cfg = write(&dir, "edited.json", &v.to_string());
    let e = paradyn(&["simulate", &cfg, "--format", "json"]).ok().json();
    assert_eq!(e["impact"], r["impact"]);
    // A bad path is a usage error naming the path.
    let bad = paradyn(&[
        "simulate",
        "configs/sirac.json",
        "--set",
        "parachutes.main.area=50 m2",
    ]);
    assert_eq!(bad.code, 2);
    assert!(
        bad.stderr.contains("main") && bad.stderr.contains("pilot, drag"),
        "{}",
        bad.stderr
    );
}

/// One class of broken scenario: how to break it and what the message must name.
struct Broken {
    what: &'static str,
    text: String,
    must_contain: &'static [&'static str],
}

fn edit(f: impl FnOnce(&mut Value)) -> String {
    let mut v = standard();
    f(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

fn broken_cases() -> Vec<Broken> {
    let std_text = std::fs::read_to_string(root().join("configs/sirac.json")).unwrap();
    let b = |what, text, must_contain| Broken {
        what,
        text,
        must_contain,
    };
    vec![
        b(
            "malformed JSON",
            std_text.replacen("\"store\":", "\"store\" ", 1),
            &["line 5", "column"],
        ),
        b(
            "truncated JSON",
            std_text[..300].to_string(),
            &["line", "column", "EOF"],
        ),
        b(
            "unknown field",
            edit(|v| v["store"]["colour"] = json!("red")),
            &["store.colour", "unknown field"],
        ),
        b(
            "unknown unit",
            edit(|v| v["release"]["altitude"] = json!("1500 furlong")),
            &["release.altitude", "furlong"],
        ),
        b(
            "wrong dimension",
            edit(|v| v["store"]["mass"] = json!("70 m")),
            &["store.mass", "mass"],
        ),
        b(
            "bare angle",
            edit(|v| v["release"]["angle"] = json!(0)),
            &["release.angle", "deg"],
        ),
        b(
            "NaN",
            edit(|v| v["store"]["area"] = json!("NaN m2")),
            &["store.area", "finite"],
        ),
        b(
            "infinite",
            edit(|v| v["store"]["area"] = json!("1e999 m2")),
            &["store.area", "finite"],
        ),
        b(
            "zero mass",
            edit(|v| v["store"]["mass"] = json!("0 kg")),
            &["store.mass", "positive"],
        ),
        b(
            "negative area",
            edit(|v| v["parachutes"][1]["area"] = json!(-2)),
            &["parachutes[1].area", "positive"],
        ),
        b(
            "zero cd",
            edit(|v| v["parachutes"][0]["cd"] = json!(0)),
            &["parachutes[0].cd", "positive"],
        ),
        b(
            "zero C",
            edit(|v| v["parachutes"][1]["filling"]["c"] = json!(0)),
            &["parachutes[1].filling.c", "positive"],
        ),
        b(
            "b < 1",
            edit(|v| v["parachutes"][1]["filling"]["b"] = json!(0.5)),
            &["parachutes[1].filling.b", "at least 1"],
        ),
        b(
            "release height 0",
            edit(|v| v["release"]["altitude"] = json!("0 m")),
            &["release.altitude", "positive"],
        ),
        b(
            "negative release height",
            edit(|v| v["release"]["altitude"] = json!("-10 m")),
            &["release.altitude"],
        ),
        b(
            "duplicate event",
            edit(|v| v["sequence"][2]["name"] = json!("timer1")),
            &["sequence[2].name", "duplicate"],
        ),
        b(
            "duplicate parachute",
            edit(|v| v["parachutes"][1]["name"] = json!("pilot")),
            &["parachutes[1].name", "duplicate"],
        ),
        b(
            "after a missing event",
            edit(|v| v["sequence"][2]["trigger"]["after"] = json!("timer9")),
            &["sequence[2].trigger.after", "timer9"],
        ),
        b(
            "cycle of after",
            edit(|v| {
                v["sequence"][1]["trigger"] = json!({"after": "rocket", "delay": "1 s"});
            }),
            &["cycle"],
        ),
        b(
            "deploy unknown parachute",
            edit(|v| v["sequence"][2]["actions"][0]["deploy"] = json!("main")),
            &["sequence[2].actions[0].deploy", "unknown parachute"],
        ),
        b(
            "deploy already deployed",
            edit(|v| v["sequence"][2]["actions"][0]["deploy"] = json!("pilot")),
            &["sequence[2].actions[0].deploy", "already deployed"],
        ),
        b(
            "release not attached",
            edit(|v| {
                v["sequence"][2]["actions"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"release": "pilot"}));
            }),
            &["sequence[2].actions[2].release", "not attached"],
        ),
        b(
            "deploy after release",
            edit(|v| {
                v["sequence"][0]["actions"] = json!([]);
                v["sequence"][2]["actions"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"deploy": "pilot"}));
            }),
            &["deploy", "not attached"],
        ),
        b(
            "two triggers",
            edit(|v| v["sequence"][1]["trigger"]["height_below"] = json!("100 m")),
            &["sequence[1].trigger", "exactly one"],
        ),
        b(
            "missing section",
            edit(|v| {
                v.as_object_mut().unwrap().remove("store");
            }),
            &["store"],
        ),
        b(
            "unknown atmosphere",
            edit(|v| v["atmosphere"]["model"] = json!("mars")),
            &["atmosphere.model", "mars"],
        ),
    ]
}

#[test]
fn every_bad_input_class_exits_2_with_file_and_path() {
    let dir = scratch("sim-bad");
    for (i, case) in broken_cases().into_iter().enumerate() {
        let name = format!("bad{i}.json");
        let path = write(&dir, &name, &case.text);
        let out = dir.join(format!("out{i}"));
        let r = paradyn(&["simulate", &path, "--out", out.to_str().unwrap()]);
        assert_eq!(r.code, 2, "{}: exit {} stderr {}", case.what, r.code, r.stderr);
        assert!(!r.stderr.contains("panicked"), "{}: {}", case.what, r.stderr);
        assert!(
            r.stderr.contains(&name),
            "{}: message must name the file: {}",
            case.what,
            r.stderr
        );
        for needle in case.must_contain {
            assert!(
                r.stderr.contains(needle),
                "{}: message must contain {needle:?}: {}",
                case.what,
                r.stderr
            );
        }
        assert_eq!(
            r.stderr.trim().lines().count(),
            1,
            "{}: one message: {}",
            case.what,
            r.stderr
        );
        assert!(r.stdout.is_empty(), "{}: no output", case.what);
        assert!(!out.exists(), "{}: no partial output", case.what);
    }
}

#[test]
fn missing_file_and_bad_flags_exit_2() {
    let r = paradyn(&["simulate", "configs/nope.json"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("nope.json"));
    let r = paradyn(&["simulate", "configs/sirac.json", "--altitude", "400 kg"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("--altitude"), "{}", r.stderr);
    let r = paradyn(&["simulate", "configs/sirac.json", "--format", "yaml"]);
    assert_eq!(r.code, 2);
    let r = paradyn(&["simulate", "configs/sirac.json", "--set", "store.mass"]);
    assert_eq!(r.code, 2);
    assert!(r.stderr.contains("PATH=VALUE"), "{}", r.stderr);
}

#[test]
fn reference_cases_agree_with_the_independent_implementation() {
    // tools/reference holds an independent Python implementation of MODEL.md (scipy DOP853
    // at rtol 1e-12) and its outputs: eleven hand-made cases in cases/ and twenty random
    // SIRAC-like drops in random/cases/ (made by random/make_cases.py). The README states
    // what was measured at the default tolerance (rtol = atol = 1e-6): impact, event and
    // fill-start values within 1.2e-6 relative (2.1e-7 on the eleven hand-made cases),
    // peak loads and load factor within 2e-6, terminal velocities to rounding; checked
    // at 2e-6, 4e-6 and 1e-9. The jerk: never below the reference's by more than 1e-5, and
    // above it by at most 5e-4 — the reference takes central differences on 2000 samples per
    // piece, so its last sample before a fill end is up to 1e-5 s short of the left limit
    // (r06: 3561.70 at 0.0644427 s against the one-sided limit 3562.64 at 0.0644527 s).
    // Events are matched by name, stages by order.
    let mut n = 0;
    let mut worst: Vec<(String, f64, String)> = Vec::new();
    for dir in [
        "tools/reference",
        "tools/reference/random",
        "tools/reference/model2",
        // The twenty random drops from 2500–6000 m (high/make_cases.py): their long fully open
        // descents end on the ROS34PW2 stepper, checked here at the same tolerances.
        "tools/reference/high",
        // Five drops of the random model-2 sweep (sweep/sweep.py, seed 1225: clusters, reefing,
        // the distance law, veering winds) that failed these tolerances before a fill with a
        // fractional exponent B got its graded start (`flight::Grading`): a disreefed stage's
        // peak load was 6.3e-5 from the reference.
        "tools/reference/sweep",
    ] {
        let mut cases: Vec<_> = std::fs::read_dir(root().join(dir).join("cases"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        cases.sort();
        for case in cases {
            let reference = root().join(dir).join("out").join(case.file_name().unwrap());
            let want: Value = serde_json::from_str(&std::fs::read_to_string(&reference).unwrap()).unwrap();
            let got = paradyn(&["simulate", case.to_str().unwrap(), "--format", "json"])
                .ok()
                .json();
            let name = case.file_name().unwrap().to_string_lossy().into_owned();
            let mut close = |a: &Value, b: &Value, tol: f64, what: &str| {
                let (a, b) = (
                    a.as_f64().unwrap_or_else(|| panic!("{name}: {what} {a}")),
                    b.as_f64()
                        .unwrap_or_else(|| panic!("{name}: reference {what} {b}")),
                );
                let e = (a - b).abs() / b.abs().max(1e-9);
                assert!(
                    e <= tol,
                    "{name}: {what} {a} vs reference {b} ({e:.2e} > {tol:e})"
                );
                match worst.iter_mut().find(|w| w.0 == what) {
                    Some(w) if e > w.1 => *w = (what.to_string(), e, name.clone()),
                    Some(_) => {}
                    None => worst.push((what.to_string(), e, name.clone())),
                }
            };
            for k in ["time", "velocity"] {
                close(
                    &got["impact"][k],
                    &want["impact"][k],
                    2e-6,
                    &format!("impact.{k}"),
                );
            }
            // The model-1 outputs' signed `range` is model 2's `downrange` (MODEL.md, *Events*).
            let want_down = want["impact"]
                .get("downrange")
                .unwrap_or(&want["impact"]["range"]);
            close(&got["impact"]["downrange"], want_down, 2e-6, "impact.downrange");
            let (gp, wp) = (
                got["parachutes"].as_array().unwrap(),
                want["parachutes"].as_array().unwrap(),
            );
            assert_eq!(gp.len(), wp.len(), "{name}");
            for (g, w) in gp.iter().zip(wp) {
                assert_eq!(g["name"], w["name"], "{name}");
                if w["fill_start_time"].is_null() {
                    assert!(g["fill_start_time"].is_null(), "{name}");
                    continue;
                }
                for k in ["fill_start_time", "fill_start_velocity", "fill_time"] {
                    // A canopy released before it is fully open has no fill time (model 2).
                    if w[k].is_null() {
                        assert!(g[k].is_null(), "{name}: {} {k} {}", g["name"], g[k]);
                        continue;
                    }
                    close(&g[k], &w[k], 2e-6, k);
                }
                close(&g["peak_load"], &w["peak_load"], 4e-6, "peak_load");
                if let Some(ws) = w["stages"].as_array() {
                    compare_stages(&name, g, ws, &mut close);
                }
            }
            if want["impact"].get("crossrange").is_some() {
                compare_landing_point(&name, &got["impact"], &want["impact"]);
            }
            close(
                &got["peak_load_factor"],
                &want["peak_load_factor"]["value"],
                4e-6,
                "peak_load_factor",
            );
            let unbounded = got["notes"]
                .as_array()
                .unwrap()
                .iter()
                .any(|n| n.as_str().unwrap().contains("jerk is unbounded"));
            if !unbounded {
                let (j, r) = (
                    got["peak_jerk"].as_f64().unwrap(),
                    want["peak_jerk_smooth"]["value"].as_f64().unwrap(),
                );
                assert!(
                    j >= r * (1.0 - 1e-5) && j <= r * (1.0 + 5e-4),
                    "{name}: peak_jerk {j} vs reference {r}"
                );
            }
            for w in want["events"].as_array().unwrap() {
                let g = got["events"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|g| g["name"] == w["name"])
                    .unwrap_or_else(|| panic!("{name}: event {} missing", w["name"]));
                assert_eq!(g["fired"], w["fired"], "{name}: event {}", w["name"]);
                if w["fired"] == true {
                    for k in ["time", "altitude", "velocity"] {
                        close(&g[k], &w[k], 2e-6, &format!("event.{k}"));
                    }
                }
            }
            let (gs, ws) = (
                got["stages"].as_array().unwrap(),
                want["terminal_velocity_ground"].as_array().unwrap(),
            );
            // Our stage table also starts a stage at every cutter and holds a reefed canopy at
            // its ratio (issue 10: "the stage table shows reefed stages"); the reference's
            // splits at deploys and releases only, with deployed canopies fully open. So each
            // reference stage is matched by its start time, and its terminal velocity compared
            // where ours is not reefed (then both are the fully open configuration).
            let reefed_table = gs
                .iter()
                .any(|g| g["configuration"].as_str().unwrap().contains("reefed"));
            if !reefed_table {
                assert_eq!(gs.len(), ws.len(), "{name}: stages");
            }
            for w in ws {
                let t = w["start_time"].as_f64().unwrap();
                let g = gs
                    .iter()
                    .find(|g| (g["start_time"].as_f64().unwrap() - t).abs() <= 2e-6 * t.abs().max(1.0))
                    .unwrap_or_else(|| panic!("{name}: no stage starting at {t} s"));
                close(&g["start_time"], &w["start_time"], 2e-6, "stage.start_time");
                if !g["configuration"].as_str().unwrap().contains("reefed") {
                    close(
                        &g["terminal_velocity"],
                        &w["terminal_velocity_ground"],
                        1e-9,
                        "terminal_velocity",
                    );
                }
            }
            if reefed_table {
                close(
                    &gs.last().unwrap()["terminal_velocity"],
                    &ws.last().unwrap()["terminal_velocity_ground"],
                    1e-9,
                    "terminal_velocity (last stage)",
                );
            }
            n += 1;
        }
    }
    for (what, e, case) in &worst {
        eprintln!("worst {what}: {e:.2e} ({case})");
    }
    assert!(n >= 31 + 8, "{n} reference cases");
}

/// A model-2 reference parachute's stages against ours: count, start time and air speed,
/// fill time and full time where the stage got full, per-canopy peak (the tolerances of the
/// parachute-level values).
fn compare_stages(name: &str, g: &Value, ws: &[Value], close: &mut impl FnMut(&Value, &Value, f64, &str)) {
    let gs = g["stages"].as_array().unwrap();
    assert_eq!(gs.len(), ws.len(), "{name}: {} stages", g["name"]);
    for (a, b) in gs.iter().zip(ws) {
        assert_eq!(a["number"], b["number"], "{name}");
        close(
            &a["drag_area_ratio"],
            &b["drag_area_ratio"],
            1e-15,
            "stage.drag_area_ratio",
        );
        close(&a["start_time"], &b["start_time"], 2e-6, "stage.start_time");
        close(
            &a["start_velocity"],
            &b["start_velocity"],
            2e-6,
            "stage.start_velocity",
        );
        assert_eq!(
            a["fill_time"].is_null(),
            b["fill_time"].is_null(),
            "{name}: stage fill_time"
        );
        if !b["fill_time"].is_null() {
            close(&a["fill_time"], &b["fill_time"], 2e-6, "stage.fill_time");
            close(&a["full_time"], &b["full_time"], 2e-6, "stage.full_time");
        }
        if !b["peak_load"].is_null() {
            close(&a["peak_load"], &b["peak_load"], 4e-6, "stage.peak_load");
        }
    }
}

/// The landing point in the track and east/north frames, within 2e-6 of the range (the
/// impact tolerance on a scale that does not blow up for a coordinate near 0).
fn compare_landing_point(name: &str, g: &Value, w: &Value) {
    let scale = w["range"].as_f64().unwrap().max(1.0);
    for k in ["downrange", "crossrange", "range", "east", "north"] {
        let (a, b) = (g[k].as_f64().unwrap(), w[k].as_f64().unwrap());
        assert!(
            (a - b).abs() <= 2e-6 * scale,
            "{name}: impact.{k} {a} vs reference {b} (range {scale})"
        );
    }
}

#[test]
fn wind_scale_is_a_model_parameter_for_set() {
    // tools/reference/cases/wind_profile.json is the standard drop plus a wind table; scaling
    // the wind to zero must give the calm standard flight back.
    let calm = paradyn(&["simulate", "configs/sirac.json", "--format", "json"])
        .ok()
        .json();
    let case = root().join("tools/reference/cases/wind_profile.json");
    let case = case.to_str().unwrap();
    let windy = paradyn(&["simulate", case, "--format", "json"]).ok().json();
    let zero = paradyn(&["simulate", case, "--format", "json", "--set", "wind.scale=0"])
        .ok()
        .json();
    let range = |j: &Value| j["impact"]["range"].as_f64().unwrap();
    assert!(
        (range(&windy) - range(&calm)).abs() > 10.0,
        "the wind moves the landing point"
    );
    assert!(
        (range(&zero) - range(&calm)).abs() < 1e-6 * range(&calm),
        "{} vs {}",
        range(&zero),
        range(&calm)
    );
    let bad = paradyn(&["simulate", case, "--set", "wind.scale=2 m"]);
    assert_eq!(bad.code, 2, "{}", bad.stderr);
    assert!(bad.stderr.contains("wind.scale"), "{}", bad.stderr);
}
