//! Problems paired with their exact answers (vacuum parabola, drop from rest with drag,
//! terminal velocity, event location), and the convergence of the standard case.
use paradyn_sim::model::G;
use paradyn_sim::{fly, fly_summary, FlyOptions, Model};
use serde_json::{json, Value};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// A scenario with a store only (no parachutes) at constant density.
fn store_only(h0: f64, v0: f64, angle_deg: f64, density: f64, tol: f64) -> Value {
    json!({
        "name": "closed form",
        "release": {"altitude": h0, "velocity": v0, "angle": format!("{angle_deg} deg")},
        "atmosphere": {"model": "constant", "density": density},
        "store": {"mass": 70.0, "area": 0.037, "cd": 0.2},
        "parachutes": [],
        "sequence": [],
        "solver": {"rtol": tol, "atol": tol}
    })
}

#[test]
fn vacuum_parabola() {
    // With ρ = 1e-15 kg/m³ the drag is ~1e-15 of the weight: a parabola.
    // h(t) = h0 + v sinθ t − g t²/2 = 0  →  t* = (v sinθ + sqrt(v² sin²θ + 2 g h0))/g,
    // range = v cosθ t*, impact speed = sqrt(v² + 2 g h0) (energy).
    for &(h0, v, ang) in &[(457.2, 41.15, 0.0), (100.0, 30.0, 35.0), (1000.0, 80.0, -20.0)] {
        let m = Model::from_value(&store_only(h0, v, ang, 1e-15, 1e-11)).unwrap();
        let s = fly_summary(&m).unwrap();
        let th = f64::to_radians(ang);
        let t_star = (v * th.sin() + ((v * th.sin()).powi(2) + 2.0 * G * h0).sqrt()) / G;
        assert!(
            rel(s.impact.time, t_star) < 1e-10,
            "time {} vs {t_star}",
            s.impact.time
        );
        assert!(rel(s.impact.range, v * th.cos() * t_star) < 1e-9, "range");
        assert!(
            rel(s.impact.velocity, (v * v + 2.0 * G * h0).sqrt()) < 1e-10,
            "speed"
        );
        // Ground located to far better than 1 mm: the height error is |vh|·Δt.
        let dt = (s.impact.time - t_star).abs();
        assert!(
            dt * s.impact.velocity < 1e-6,
            "ground missed by {} m",
            dt * s.impact.velocity
        );
    }
}

#[test]
fn drop_from_rest_with_drag_is_tanh() {
    // Vertical drop from rest at constant ρ: V(t) = V_t tanh(g t/V_t),
    // h0 − h(t) = (V_t²/g) ln cosh(g t/V_t), so impact at t* = (V_t/g) acosh(exp(g h0/V_t²)).
    let (h0, rho) = (2000.0, 1.2);
    let m = Model::from_value(&store_only(h0, 0.0, 0.0, rho, 1e-11)).unwrap();
    let vt = (2.0 * 70.0 * G / (rho * 0.2 * 0.037)).sqrt();
    let t_star = vt / G * (G * h0 / (vt * vt)).exp().acosh();
    let v_star = vt * (G * t_star / vt).tanh();
    let s = fly_summary(&m).unwrap();
    assert!(rel(s.impact.time, t_star) < 1e-9, "{} vs {t_star}", s.impact.time);
    assert!(
        rel(s.impact.velocity, v_star) < 1e-9,
        "{} vs {v_star}",
        s.impact.velocity
    );
    assert!(s.impact.range.abs() < 1e-9, "a drop from rest stays vertical");
    // The trajectory follows the closed form at every output time.
    let f = fly(&m, FlyOptions { trajectory: true }).unwrap();
    let rows = &f.trajectory.unwrap().rows;
    assert!(rows.len() > 100);
    for r in rows {
        let v_exact = vt * (G * r.time / vt).tanh();
        assert!(
            (r.speed - v_exact).abs() < 1e-7 * vt,
            "t={} {} vs {v_exact}",
            r.time,
            r.speed
        );
        let h_exact = h0 - vt * vt / G * (G * r.time / vt).cosh().ln();
        assert!(
            (r.h - h_exact).abs() < 1e-6,
            "t={} h {} vs {h_exact}",
            r.time,
            r.h
        );
    }
}

/// A single chute deployed at release, no line stretch, constant density.
fn one_chute(h0: f64, v0: f64, density: f64, area: f64) -> Value {
    json!({
        "release": {"altitude": h0, "velocity": v0, "angle": "0 deg"},
        "atmosphere": {"model": "constant", "density": density},
        "store": {"mass": 70.0, "area": 0.037, "cd": 0.2},
        "parachutes": [{"name": "main", "mass": 3.6, "area": area, "cd": 0.75,
                        "added_mass_coefficient": 0.66, "filling": {"a": 1, "b": 3, "c": 2}}],
        "sequence": [{"name": "go", "trigger": {"time": "0 s"}, "actions": [{"deploy": "main"}]}],
        "solver": {"rtol": 1e-10, "atol": 1e-10}
    })
}

#[test]
fn terminal_velocity_is_reached() {
    // Long open: V → V_t = sqrt(2 m g/(ρ [(CdS)_s + (CdS)_main])) (MODEL.md), exactly at
    // constant density (the added-mass rate vanishes once open and ρ is constant).
    let (rho, area) = (1.1, 40.5);
    let m = Model::from_value(&one_chute(1500.0, 41.15, rho, area)).unwrap();
    let s = fly_summary(&m).unwrap();
    let vt = (2.0 * 73.6 * G / (rho * (0.2 * 0.037 + 0.75 * area))).sqrt();
    assert!(rel(s.impact.velocity, vt) < 1e-9, "{} vs {vt}", s.impact.velocity);
    assert!(rel(s.stages[0].terminal_velocity, vt) < 1e-12);
    // The fill time is eq. 14: C√S/V0 with V0 the release speed.
    let p = &s.parachutes[0];
    assert!(rel(p.fill_time.unwrap(), 2.0 * area.sqrt() / 41.15) < 1e-14);
    assert_eq!(p.fill_start_time, Some(0.0));
}

#[test]
fn paper_table4_terminal_velocities_at_sea_level() {
    // MODEL.md: with Tables 1–2 and sea-level ISA the model gives about 32 m/s (pilot stage)
    // and 6.2 m/s (drag stage) — not Table 4's 25.75 and 5.12 m/s. Closed form here:
    // V_t = sqrt(2 m g/(ρ0 CdS)), ρ0 = p0/(R T0).
    let m = Model::from_json_str(include_str!("../../../configs/sirac.json")).unwrap();
    let s = fly_summary(&m).unwrap();
    let rho0 = 101_325.0 / (287.052_87 * 288.15);
    let vt1 = (2.0 * 74.1 * G / (rho0 * (0.0074 + 0.5 * 2.26))).sqrt();
    let vt3 = (2.0 * 73.6 * G / (rho0 * (0.0074 + 0.75 * 40.5))).sqrt();
    assert_eq!(s.stages.len(), 3);
    assert!(
        rel(s.stages[0].terminal_velocity, vt1) < 1e-9,
        "{}",
        s.stages[0].terminal_velocity
    );
    assert!(
        rel(s.stages[2].terminal_velocity, vt3) < 1e-9,
        "{}",
        s.stages[2].terminal_velocity
    );
    assert!((vt1 - 32.3).abs() < 0.1 && (vt3 - 6.23).abs() < 0.01);
}

#[test]
fn height_trigger_fires_at_its_height() {
    // Vacuum drop from 500 m at rest: h = 500 − g t²/2 reaches 150 m at t = sqrt(2·350/g).
    let mut v = store_only(500.0, 0.0, 0.0, 1e-15, 1e-11);
    v["parachutes"] = json!([{"name": "main", "mass": 1.0, "area": 10.0, "cd": 0.8,
        "added_mass_coefficient": 0.5, "filling": {"a": 1, "b": 2, "c": 4}}]);
    v["sequence"] = json!([
        {"name": "low", "trigger": {"height_below": "150 m"}, "actions": [{"deploy": "main"}]},
        {"name": "late", "trigger": {"after": "low", "delay": "1000 s"}, "actions": []},
        {"name": "chained", "trigger": {"after": "late", "delay": "1 s"}, "actions": []}
    ]);
    let m = Model::from_value(&v).unwrap();
    let s = fly_summary(&m).unwrap();
    let ev = &s.events[0];
    let t_exact = (2.0 * 350.0 / G).sqrt();
    assert!(
        (ev.time.unwrap() - t_exact).abs() < 1e-10,
        "{:?} vs {t_exact}",
        ev.time
    );
    assert!(
        (ev.altitude.unwrap() - 150.0).abs() < 1e-6,
        "fired at {:?} m",
        ev.altitude
    );
    // The rest of the sequence never comes, and the summary says why.
    assert!(!s.events[1].fired && !s.events[2].fired);
    assert!(s.events[2]
        .not_fired_because
        .as_deref()
        .unwrap()
        .contains("never fired"));
}

#[test]
fn height_trigger_already_below_fires_at_release() {
    let mut v = store_only(100.0, 20.0, 0.0, 1.2, 1e-9);
    v["sequence"] = json!([{"name": "low", "trigger": {"height_below": "250 m"}, "actions": []}]);
    let s = fly_summary(&Model::from_value(&v).unwrap()).unwrap();
    assert_eq!(s.events[0].time, Some(0.0));
}

#[test]
fn standard_case_converges_under_tolerance_halving() {
    // Halving the tolerance changes impact time and velocity by less than the tolerance's order.
    let base: Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    let run = |tol: f64| {
        let mut v = base.clone();
        v["solver"] = json!({"rtol": tol, "atol": tol});
        fly_summary(&Model::from_value(&v).unwrap()).unwrap()
    };
    for &tol in &[1e-6, 1e-7, 1e-8, 1e-9] {
        let a = run(tol);
        let b = run(tol / 2.0);
        for (x, y, what) in [
            (a.impact.time, b.impact.time, "impact time"),
            (a.impact.velocity, b.impact.velocity, "impact velocity"),
            (a.impact.range, b.impact.range, "range"),
        ] {
            assert!(
                rel(x, y) < 10.0 * tol,
                "tol {tol}: {what} {x} vs {y} ({:e})",
                rel(x, y)
            );
        }
        let (pa, pb) = (
            a.parachutes[1].peak_load.unwrap(),
            b.parachutes[1].peak_load.unwrap(),
        );
        assert!(rel(pa, pb) < 100.0 * tol, "tol {tol}: peak load {pa} vs {pb}");
    }
}

#[test]
fn default_tolerance_is_converged_to_1e6() {
    // The benchmark's claim: at the default tolerance impact velocity and time agree with a
    // 1000× tighter run to 1e-6 relative.
    let base: Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    let d = fly_summary(&Model::from_value(&base).unwrap()).unwrap();
    let mut tight = base.clone();
    tight["solver"] = json!({"rtol": 1e-11, "atol": 1e-11});
    let t = fly_summary(&Model::from_value(&tight).unwrap()).unwrap();
    assert!(rel(d.impact.time, t.impact.time) < 1e-6);
    assert!(rel(d.impact.velocity, t.impact.velocity) < 1e-6);
}

#[test]
fn standard_case_matches_the_paper_narrative() {
    // Issue 2: the drag chute starts filling roughly 80 m above ground at roughly 66 m/s,
    // and the store lands after about 23 s at a little over 6 m/s. Events at 0, 9, 12 s.
    let m = Model::from_json_str(include_str!("../../../configs/sirac.json")).unwrap();
    let s = fly_summary(&m).unwrap();
    let drag = &s.parachutes[1];
    assert_eq!(drag.fill_start_time, Some(12.5));
    assert!((drag.fill_start_altitude.unwrap() - 80.0).abs() < 5.0);
    assert!((drag.fill_start_velocity.unwrap() - 66.0).abs() < 2.0);
    assert!((s.impact.time - 23.0).abs() < 1.0);
    assert!(s.impact.velocity > 6.0 && s.impact.velocity < 6.5);
    let times: Vec<f64> = s.events.iter().map(|e| e.time.unwrap()).collect();
    assert_eq!(times, vec![0.0, 9.0, 12.0]);
    // The pilot chute was released at 9 s and carries no load after that.
    assert_eq!(s.parachutes[0].release_time, Some(9.0));
    assert!(s.parachutes[0].peak_load_time.unwrap() < 9.0);
}

#[test]
fn wind_table_at_ground_level_keeps_loose_tolerances_accurate() {
    // Regression: a wind table whose first point is at 0 m used to put a kink (dw/dh → 0)
    // inside the step that crosses the ground; the impact speed then carried an error ten
    // times the tolerance. Loose and tight tolerances must agree to the loose one's order.
    let mut v: Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    v["wind"] = json!([{"height": "0 m", "speed": "2 m/s"}, {"height": "200 m", "speed": "5 m/s"},
                       {"height": "400 m", "speed": "10 m/s"}]);
    let run = |tol: f64| {
        let mut w = v.clone();
        w["solver"] = json!({"rtol": tol, "atol": tol});
        fly_summary(&Model::from_value(&w).unwrap()).unwrap()
    };
    let exact = run(1e-12);
    for tol in [1e-6, 1e-7] {
        let s = run(tol);
        assert!(
            rel(s.impact.velocity, exact.impact.velocity) < tol,
            "tol {tol}: {} vs {}",
            s.impact.velocity,
            exact.impact.velocity
        );
        assert!(rel(s.impact.time, exact.impact.time) < tol);
    }
}

#[test]
fn the_two_integrators_agree() {
    // Dormand–Prince 5(4) and 8(5,3) share nothing but the right-hand side: at tight
    // tolerances they must give the same flight, here the standard case and a windy,
    // height-triggered variant.
    let base: Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    let mut windy = base.clone();
    windy["wind"] = json!([{"height": "0 m", "speed": "3 m/s"}, {"height": "300 m", "speed": "9 m/s"}]);
    windy["sequence"][2]["trigger"] = json!({"height_below": "150 m"});
    for case in [base, windy] {
        let run = |method: &str| {
            let mut v = case.clone();
            v["solver"] = json!({"method": method, "rtol": 1e-11, "atol": 1e-11});
            fly_summary(&Model::from_value(&v).unwrap()).unwrap()
        };
        let (a, b) = (run("dopri5"), run("dop853"));
        assert!(
            b.solver.rhs_evaluations < a.solver.rhs_evaluations,
            "8th order is cheaper at 1e-11"
        );
        for (x, y, what) in [
            (a.impact.time, b.impact.time, "impact time"),
            (a.impact.velocity, b.impact.velocity, "impact velocity"),
            (a.impact.range, b.impact.range, "range"),
            (
                a.parachutes[1].fill_start_velocity.unwrap(),
                b.parachutes[1].fill_start_velocity.unwrap(),
                "V0",
            ),
            (
                a.parachutes[1].peak_load.unwrap(),
                b.parachutes[1].peak_load.unwrap(),
                "peak load",
            ),
            (a.peak_load_factor, b.peak_load_factor, "load factor"),
        ] {
            assert!(rel(x, y) < 1e-9, "{what}: dopri5 {x} vs dop853 {y}");
        }
    }
}

#[test]
fn vacuum_parabola_with_dop853() {
    let mut v = store_only(457.2, 41.15, 10.0, 1e-15, 1e-11);
    v["solver"]["method"] = json!("dop853");
    let s = fly_summary(&Model::from_value(&v).unwrap()).unwrap();
    let (h0, vv, th) = (457.2, 41.15, 10f64.to_radians());
    let t_star = (vv * th.sin() + ((vv * th.sin()).powi(2) + 2.0 * G * h0).sqrt()) / G;
    assert!(rel(s.impact.time, t_star) < 1e-10);
    assert!(rel(s.impact.velocity, (vv * vv + 2.0 * G * h0).sqrt()) < 1e-10);
}
