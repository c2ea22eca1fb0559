//! Small numerical edge cases of issue 8 (items 6, 7 and 17): each was a wrong answer or a
//! failed flight on valid input.
use paradyn_sim::{fly, fly_summary, FlyOptions, Model};
use serde_json::{json, Value};

fn sirac() -> Value {
    serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap()
}

#[test]
fn an_event_a_nanometre_above_ground_still_lands() {
    // Item 7: the height root at 1e-9 m left the store a hair below ground, where the
    // ground's sign test never fired again ("still −25 601 m above ground").
    for h in [1e-9, 1e-7, 1e-6] {
        let mut v = sirac();
        v["sequence"][2]["trigger"] = json!({"height_below": h});
        let m = Model::from_value(&v).unwrap();
        let f = fly(&m, FlyOptions { trajectory: true }).unwrap();
        let s = &f.summary;
        let e = &s.events[2];
        assert!(e.fired, "{h}: {e:?}");
        assert!(
            (e.altitude.unwrap() - h).abs() < 1e-9,
            "{h}: fired at {:?}",
            e.altitude
        );
        assert!(s.impact.time >= e.time.unwrap() && s.impact.time - e.time.unwrap() < 1e-6);
        let last = f.trajectory.unwrap().rows.pop().unwrap();
        assert_eq!(last.event.as_deref(), Some("impact"));
        assert!(last.h.abs() < 1e-6, "{h}: impact row at h = {}", last.h);
    }
}

#[test]
fn a_trigger_time_of_minus_zero_is_zero() {
    // Item 17: −0 sorted before +0 (total_cmp), so events at t = 0 fired in another order.
    let with = |t: Value| {
        let mut v = sirac();
        v["sequence"].as_array_mut().unwrap().push(json!({
            "name": "early", "trigger": {"time": t},
            "actions": [{"impulse": {"force": "100 N", "duration": "0.1 s"}}]}));
        v["sequence"][0]["trigger"] = json!({"time": "0 s"});
        let f = fly(&Model::from_value(&v).unwrap(), FlyOptions { trajectory: true }).unwrap();
        (
            serde_json::to_value(&f.summary).unwrap(),
            f.trajectory.unwrap().rows[0].event.clone(),
        )
    };
    let plus = with(json!("0 s"));
    for minus in [json!("-0 s"), json!(-0.0), json!("-0.0 ms")] {
        assert_eq!(with(minus.clone()), plus, "{minus}");
    }
    assert_eq!(plus.1.as_deref(), Some("release,early"));
}

#[test]
fn the_impact_row_is_on_the_ground_at_loose_tolerances() {
    // Item 17: the redone step's height at the interpolant's root was off by the
    // interpolant's error (2.6 mm seen); Newton steps on the redone step close it.
    for (rtol, alt) in [
        (1e-6, "1500 ft"),
        (1e-4, "1500 ft"),
        (1e-3, "900 m"),
        (1e-6, "3000 m"),
    ] {
        let mut v = sirac();
        v["release"]["altitude"] = json!(alt);
        v["solver"] = json!({"rtol": rtol, "atol": rtol});
        let f = fly(&Model::from_value(&v).unwrap(), FlyOptions { trajectory: true }).unwrap();
        let last = f.trajectory.unwrap().rows.pop().unwrap();
        assert!(
            last.h.abs() < 1e-6,
            "rtol {rtol}, {alt}: impact at h = {} m",
            last.h
        );
        assert!((last.time - f.summary.impact.time).abs() == 0.0);
    }
}

#[test]
fn a_backward_impulse_that_stops_the_store_finishes_in_a_normal_step_count() {
    // Item 6: 5000 N against û on a 73.6 kg store: |T| > m g, so once Va reaches 0 the
    // thrust holds it there (û flips whenever it moves); that used to take 767 000 steps
    // (1 s) or the step limit (2 s).
    for duration in ["1 s", "2 s"] {
        let mut v = sirac();
        v["sequence"][1]["actions"][1]["impulse"] =
            json!({"force": "5000 N", "duration": duration, "angle": "180 deg"});
        let s = fly_summary(&Model::from_value(&v).unwrap()).unwrap();
        assert!(s.solver.steps < 2000, "{duration}: {} steps", s.solver.steps);
        assert!(s.impact.time.is_finite() && s.impact.velocity > 0.0);
        assert!(s.peak_jerk < 1e6, "{duration}: jerk {}", s.peak_jerk);
        // While it hovers the thrust balances the weight: the store falls from rest at
        // the impulse's end, 9 s + duration.
        let stopped: f64 = duration.trim_end_matches(" s").parse::<f64>().unwrap() + 9.0;
        let e = s
            .notes
            .iter()
            .find(|n| n.contains("air speed reached 0"))
            .expect("a note");
        assert!(e.contains(&format!("{stopped:.3}")), "{e}");
    }
}

#[test]
fn a_release_from_rest_with_an_immediate_deploy_lands() {
    // Item 17: V0 = 0 made t_f = C√S/V0 unbounded (exit 1). Filling now waits for an air
    // speed of 1 m/s: from rest, nearly in vacuum at that speed (store drag ≈ 0.005 N
    // against 726 N of weight), v = g t, so it starts at t = 1/g.
    let mut v = sirac();
    v["release"]["velocity"] = json!("0 m/s");
    let s = fly_summary(&Model::from_value(&v).unwrap()).unwrap();
    let pilot = &s.parachutes[0];
    let t = pilot.fill_start_time.unwrap();
    let g = paradyn_sim::model::G;
    assert!((t - 1.0 / g).abs() < 1e-5 / g, "fill start {t} vs {}", 1.0 / g);
    assert!((pilot.fill_start_velocity.unwrap() - 1.0).abs() < 1e-6);
    assert!(
        s.notes.iter().any(|n| n.starts_with("pilot: line stretch")),
        "{:?}",
        s.notes
    );
    assert!(s.impact.time > 0.0 && s.impact.velocity.is_finite());
}
