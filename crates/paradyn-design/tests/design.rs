//! The searches and the optimiser against independent references: brute-force scans that
//! fly the model directly and check the limits themselves, and a closed form.
use paradyn_design::{
    latest_opening, min_altitude, min_altitude_warm, optimize, Constraints, ImpactVelocityKind,
    LatestOpeningOptions, MinAltitudeOptions, Objective, OpeningLoadLimit, OptimizeOptions, Variable,
    WarmStart,
};
use paradyn_sim::model::{Param, G};
use paradyn_sim::{fly_summary, Model};

fn load(rel: &str) -> (Model, serde_json::Value) {
    let p = format!("{}/../../{rel}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&p).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    (Model::from_value(&doc).unwrap(), doc)
}

/// Feasibility written out independently of the library: ground speed, peak loads, every
/// canopy of the sequence starting to fill before impact, and every canopy not released
/// before impact fully open before impact (`t_s + t_f ≤ t_impact`, from the fill start and
/// the fill time, not from the reported end of filling).
fn feasible_independent(m: &Model, param: Param, x: f64, vmax: f64, loads: &[(&str, f64)]) -> bool {
    let mut m = m.clone();
    m.set(param, x).unwrap();
    let s = fly_summary(&m).unwrap();
    if s.impact.velocity > vmax {
        return false;
    }
    for (name, lim) in loads {
        let p = s.parachutes.iter().find(|p| p.name == *name).unwrap();
        if p.peak_load.unwrap_or(0.0) > *lim {
            return false;
        }
    }
    let t_i = s.impact.time;
    s.parachutes.iter().all(|p| {
        let started = matches!(p.fill_start_time, Some(t) if t < t_i);
        let released = matches!(p.release_time, Some(t) if t <= t_i);
        let open = matches!((p.fill_start_time, p.fill_time), (Some(ts), Some(tf)) if ts + tf <= t_i);
        started && (released || open)
    })
}

/// Height above ground of the flight at time `t`, from the recorded trajectory (rows every
/// 0.05 s and at each event) by cubic Hermite interpolation with the recorded `vh`.
fn height_at(traj: &paradyn_sim::summary::Trajectory, t: f64) -> f64 {
    let rows = &traj.rows;
    let k = rows.iter().position(|r| r.time >= t).unwrap();
    if k == 0 || rows[k].time == t {
        return rows[k].h;
    }
    let (a, b) = (&rows[k - 1], &rows[k]);
    let dt = b.time - a.time;
    let u = (t - a.time) / dt;
    let (h00, h10, h01, h11) = (
        2.0 * u * u * u - 3.0 * u * u + 1.0,
        u * u * u - 2.0 * u * u + u,
        -2.0 * u * u * u + 3.0 * u * u,
        u * u * u - u * u,
    );
    h00 * a.h + h10 * dt * a.vh + h01 * b.h + h11 * dt * b.vh
}

/// An impact-speed limit (m/s) and one parachute's opening-load limit (N).
fn limits(vmax: f64, chute: &str, load: f64) -> Constraints {
    Constraints {
        max_impact_velocity: Some(vmax),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: chute.into(),
            limit: load,
        }],
        ..Constraints::default()
    }
}

/// Brute force: a uniform scan with `step`, then a 1 cm scan across each change.
fn brute_changes(f: &dyn Fn(f64) -> bool, lo: f64, hi: f64, step: f64) -> Vec<(f64, bool)> {
    let n = ((hi - lo) / step).round() as usize;
    let xs: Vec<f64> = (0..=n).map(|i| lo + step * i as f64).collect();
    let fs: Vec<bool> = xs.iter().map(|&x| f(x)).collect();
    let mut out = Vec::new();
    for i in 0..n {
        if fs[i] != fs[i + 1] {
            // fine scan at 1 cm inside the bracket: first point with the upper state
            let k = ((xs[i + 1] - xs[i]) / 0.01).round() as usize;
            let mut at = xs[i + 1];
            for j in 1..=k {
                let x = xs[i] + 0.01 * j as f64;
                if f(x) == fs[i + 1] {
                    at = x;
                    break;
                }
            }
            out.push((at, fs[i + 1]));
        }
    }
    out
}

#[test]
fn min_altitude_sirac_matches_brute_force() {
    let (m, _) = load("configs/sirac.json");
    let cons = limits(7.0, "drag", 45_000.0);
    let r = min_altitude(&m, &cons, &MinAltitudeOptions::default()).unwrap();
    let h = r.min_altitude.unwrap();
    let f = |x: f64| feasible_independent(&m, Param::RELEASE_ALTITUDE, x, 7.0, &[("drag", 45_000.0)]);
    // Brute force over 10..700 m at 2 m (the flight above 700 m is checked at a few heights).
    let ch = brute_changes(&f, 10.0, 700.0, 2.0);
    assert_eq!(ch.len(), 1, "{ch:?}");
    assert!(ch[0].1);
    assert!((h - ch[0].0).abs() < 0.05, "search {h}, brute force {}", ch[0].0);
    for x in [1000.0, 2500.0, 5000.0] {
        assert!(f(x));
    }
    assert_eq!(
        r.search.binding_constraint.as_deref(),
        Some("impact velocity (ground-relative speed)")
    );
    assert!((r.search.margin.unwrap() - (457.2 - h)).abs() < 1e-9);
}

#[test]
fn min_altitude_non_interval_feasible_set() {
    // Height-triggered main at 300 m, pilot on a 5 s timer: below 300 m the main opens at the
    // release speed (low load); just above, the store falls freely first and the main opens
    // fast (load above 15 kN); higher still the pilot slows it again. Feasible, infeasible,
    // feasible.
    let (m, _) = load("tests/data/design/window.json");
    let cons = Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "main".into(),
            limit: 15_000.0,
        }],
        ..Constraints::default()
    };
    let opts = MinAltitudeOptions {
        range: (10.0, 1000.0),
        ..MinAltitudeOptions::default()
    };
    let r = min_altitude(&m, &cons, &opts).unwrap();
    let f = |x: f64| feasible_independent(&m, Param::RELEASE_ALTITUDE, x, 7.0, &[("main", 15_000.0)]);
    let ch = brute_changes(&f, 10.0, 1000.0, 3.0);
    // The brute force itself shows the set is not an interval.
    let rising = ch.iter().filter(|c| c.1).count();
    assert!(
        rising >= 2,
        "expected at least two infeasible→feasible changes: {ch:?}"
    );
    assert_eq!(
        r.search.crossings.len(),
        ch.len(),
        "{:?} vs {ch:?}",
        r.search.crossings
    );
    for (c, b) in r.search.crossings.iter().zip(&ch) {
        assert!((c.feasible_value - b.0).abs() < 0.05, "{c:?} vs {b:?}");
    }
    assert!((r.min_altitude.unwrap() - ch[0].0).abs() < 0.05);
}

#[test]
fn min_altitude_on_a_higher_range_finds_the_upper_window() {
    // Starting the range inside the infeasible gap: the answer is the upper crossing.
    let (m, _) = load("tests/data/design/window.json");
    let cons = Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "main".into(),
            limit: 15_000.0,
        }],
        ..Constraints::default()
    };
    let opts = MinAltitudeOptions {
        range: (400.0, 600.0),
        ..MinAltitudeOptions::default()
    };
    let r = min_altitude(&m, &cons, &opts).unwrap();
    let f = |x: f64| feasible_independent(&m, Param::RELEASE_ALTITUDE, x, 7.0, &[("main", 15_000.0)]);
    let ch = brute_changes(&f, 400.0, 600.0, 1.0);
    assert_eq!(ch.len(), 1);
    assert!((r.min_altitude.unwrap() - ch[0].0).abs() < 0.05);
    assert_eq!(r.search.binding_constraint.as_deref(), Some("opening load main"));
}

#[test]
fn latest_opening_of_the_rocket_matches_brute_force() {
    let (m, _) = load("configs/sirac.json");
    let cons = Constraints {
        max_impact_velocity: Some(7.0),
        ..Constraints::default()
    };
    let r = latest_opening(
        &m,
        "rocket",
        &cons,
        &LatestOpeningOptions {
            range: None,
            tolerance: None,
            scan: None,
        },
    )
    .unwrap();
    let latest = r.latest.unwrap();
    let delay = m.param("sequence.rocket.trigger.delay").unwrap();
    let f = |x: f64| feasible_independent(&m, delay, x, 7.0, &[]);
    // Brute force over delays 0..8 s at 0.05 s, then 1 ms across the change.
    let xs: Vec<f64> = (0..=160).map(|i| 0.05 * i as f64).collect();
    let fs: Vec<bool> = xs.iter().map(|&x| f(x)).collect();
    let last = fs.iter().rposition(|&b| b).unwrap();
    assert!(
        fs[..=last].iter().all(|&b| b),
        "feasible delays form an interval from 0 here"
    );
    let mut reference = xs[last];
    for j in 1..=50 {
        let x = xs[last] + 0.001 * j as f64;
        if !f(x) {
            break;
        }
        reference = x;
    }
    assert!(
        (latest - reference).abs() < 0.002,
        "search {latest}, brute force {reference}"
    );
    assert_eq!(r.trigger, "delay");
}

/// A 70 kg store released horizontally at 20 m/s over constant-density air (1.2 kg/m³) with
/// one canopy (40.5 m², Cd 0.75, 3.6 kg) deployed at `deploy_at`.
fn one_canopy_drop(altitude: &str, store_area: &str, deploy_at: &str) -> Model {
    let doc = serde_json::json!({
        "name": "one canopy", "release": {"altitude": altitude, "velocity": "20 m/s"},
        "atmosphere": {"model": "constant", "density": "1.2 kg/m3"},
        "store": {"mass": "70 kg", "area": store_area, "cd": 0.2},
        "parachutes": [{"name": "main", "mass": "3.6 kg", "area": "40.5 m2", "cd": 0.75,
                        "added_mass_coefficient": 0.66, "filling": {"a": 1, "b": 3, "c": 2}}],
        "sequence": [{"name": "open", "trigger": {"time": deploy_at}, "actions": [{"deploy": "main"}]}]
    });
    Model::from_value(&doc).unwrap()
}

#[test]
fn optimiser_finds_the_closed_form_canopy_area() {
    // One canopy open from release, constant density, high release: the impact rate of descent
    // is the terminal velocity V = sqrt(2 m g / (ρ (CdS_s + Cd S))) with m = m_s + m_c0 S/S0
    // (mass scales with area). The least S with V ≤ V_max solves
    //   ρ V² (CdS_s + Cd S) = 2 g (m_s + k S),  k = m_c0/S0
    //   S = (2 g m_s − ρ V² CdS_s) / (ρ V² Cd − 2 g k).
    let m = one_canopy_drop("1500 m", "0.037 m2", "0 s");
    let (rho, vmax, ms, cds_s, cd, k) = (1.2, 5.5, 70.0, 0.037 * 0.2, 0.75, 3.6 / 40.5);
    let s_exact = (2.0 * G * ms - rho * vmax * vmax * cds_s) / (rho * vmax * vmax * cd - 2.0 * G * k);
    let cons = Constraints {
        max_impact_velocity: Some(vmax),
        impact_velocity: ImpactVelocityKind::Vertical,
        ..Constraints::default()
    };
    let vars = vec![Variable::parse(&m, "parachutes.main.area=20 m2..100 m2").unwrap()];
    let opts = OptimizeOptions {
        starts: 3,
        max_iters: 60,
        ..OptimizeOptions::default()
    };
    let r = optimize(&m, &cons, &vars, Objective::CanopyArea, &opts).unwrap();
    assert!(r.feasible);
    let s = r.variables[0].optimum;
    assert!(
        (s - s_exact).abs() / s_exact < 0.005,
        "optimum {s}, closed form {s_exact}"
    );
    assert!(r.optimum.evaluation.values[0].active);
}

#[test]
fn bad_variables_are_input_errors() {
    let (m, _) = load("configs/sirac.json");
    for spec in [
        "parachutes.main.area=30 m2..80 m2",
        "parachutes.drag.area=80 m2..30 m2",
        "parachutes.drag.area=30 s..80 s",
        "parachutes.drag.area",
        "sequence.rocket.trigger.time=1 s..2 s",
    ] {
        let e = Variable::parse(&m, spec).unwrap_err();
        assert!(e.is_input(), "{spec}: {e}");
    }
}

#[test]
fn window_search_refuses_a_pilot_still_filling_at_impact() {
    // Before the full-opening constraint the search answered 27.76 m, where the pilot starts
    // filling 0.5 ms before impact and never opens. Now every deployed canopy must be fully
    // open before impact: the answer is the brute force's lowest such height.
    let (m, _) = load("tests/data/design/window.json");
    let r = min_altitude(&m, &Constraints::default(), &MinAltitudeOptions::default()).unwrap();
    let h = r.min_altitude.unwrap();
    let f = |x: f64| feasible_independent(&m, Param::RELEASE_ALTITUDE, x, f64::INFINITY, &[]);
    let ch = brute_changes(&f, 10.0, 100.0, 1.0);
    assert!(!ch.is_empty() && ch[0].1, "{ch:?}");
    assert!((h - ch[0].0).abs() < 0.05, "search {h}, brute force {}", ch[0].0);
    assert!(h > 27.77 + 1.0, "{h}");
    let s = r.search.summary.as_ref().unwrap();
    for p in &s.parachutes {
        let t = p
            .full_open_time
            .unwrap_or_else(|| panic!("{} not fully open", p.name));
        assert!(t <= s.impact.time);
    }
    assert_eq!(r.search.binding_constraint.as_deref(), Some("full open pilot"));
}

#[test]
fn min_altitude_with_a_full_open_height_matches_brute_force() {
    // SIRAC with only the full-opening limits: the drag chute (the pilot is released at
    // timer #1) must be fully open at or above 150 m. The answer must be the lowest release
    // height at which the brute force — fill start + fill time, the height there read off
    // the recorded trajectory — finds it so.
    let (m, _) = load("configs/sirac.json");
    let h_min = 150.0;
    let cons = Constraints {
        min_full_open_height: h_min,
        ..Constraints::default()
    };
    let r = min_altitude(&m, &cons, &MinAltitudeOptions::default()).unwrap();
    let h = r.min_altitude.unwrap();
    let f = |x: f64| {
        if !feasible_independent(&m, Param::RELEASE_ALTITUDE, x, f64::INFINITY, &[]) {
            return false;
        }
        let mut mm = m.clone();
        mm.set(Param::RELEASE_ALTITUDE, x).unwrap();
        let fl = paradyn_sim::fly(&mm, paradyn_sim::FlyOptions { trajectory: true }).unwrap();
        let d = fl.summary.parachutes.iter().find(|p| p.name == "drag").unwrap();
        let t_open = d.fill_start_time.unwrap() + d.fill_time.unwrap();
        height_at(fl.trajectory.as_ref().unwrap(), t_open) >= h_min
    };
    let ch = brute_changes(&f, 10.0, 1000.0, 5.0);
    assert_eq!(ch.len(), 1, "{ch:?}");
    assert!(ch[0].1);
    assert!((h - ch[0].0).abs() < 0.05, "search {h}, brute force {}", ch[0].0);
    assert_eq!(
        r.search.binding_constraint.as_deref(),
        Some("full-open height drag")
    );
    // Without the height the answer is lower: the limit is what binds.
    let r0 = min_altitude(&m, &Constraints::default(), &MinAltitudeOptions::default()).unwrap();
    assert!(r0.min_altitude.unwrap() < h - 100.0);
}

#[test]
fn full_open_slack_is_continuous_across_the_crossing() {
    // Just below the window's answer the pilot is still filling at impact, just above it has
    // finished: the slack (impact time − end of filling, extrapolated when short) changes
    // sign there without a jump, so the scan's slack test can see the crossing coming.
    let (m, _) = load("tests/data/design/window.json");
    let c = Constraints::default();
    let r = min_altitude(&m, &c, &MinAltitudeOptions::default()).unwrap();
    let h = r.min_altitude.unwrap();
    let slack_at = |x: f64| {
        let mut mm = m.clone();
        mm.set(Param::RELEASE_ALTITUDE, x).unwrap();
        let s = fly_summary(&mm).unwrap();
        let e = paradyn_design::evaluate(&mm, &s, &c);
        let v = e.values.iter().find(|v| v.name == "full open pilot").unwrap();
        (
            v.slack.unwrap(),
            v.satisfied,
            s.parachutes[0].full_open_time.is_some(),
        )
    };
    let (below, ok_below, open_below) = slack_at(h - 0.02);
    let (above, ok_above, open_above) = slack_at(h);
    assert!(!ok_below && !open_below && below < 0.0, "{below}");
    assert!(ok_above && open_above && above >= 0.0, "{above}");
    // 2 cm of release height is about 2 cm / 6 m/s of flight time.
    assert!(above - below < 0.01, "jump {below} → {above}");
}

#[test]
fn the_scan_finds_a_free_fall_window_known_in_closed_form() {
    // A store with (almost) no drag of its own, released horizontally at v0 = 20 m/s over
    // constant-density air, with one canopy deployed at T = 6 s; deployments and full opening
    // are not required, the ground-relative impact speed must not exceed V = 40 m/s.
    // Released below H_T = g T²/2 it lands before the canopy deploys, in a free fall whose
    // impact speed is sqrt(v0² + 2 g H): feasible up to H1 = (V² − v0²)/(2 g) = 61.18 m, then
    // infeasible up to H_T = 176.52 m and beyond (a canopy deployed just before impact cannot
    // slow the store); from high enough the store lands under the open canopy at its terminal
    // speed sqrt(2 m g / (ρ Cd S)) ≈ 6 m/s, feasible again. The feasible set is two pieces and
    // the infeasible window (H1, H2) contains (H1, H_T] by the closed form above. Between the
    // first grid values the scan flies (10 m and 808.4 m, both feasible with slacks far from
    // zero), only the discrete state (the deploy fired or not) shows the window.
    let m = one_canopy_drop("500 m", "0.000001 m2", "6 s");
    let (v0, vmax, t) = (20.0, 40.0, 6.0);
    let h1 = (vmax * vmax - v0 * v0) / (2.0 * G);
    let h_t = G * t * t / 2.0;
    let cons = Constraints {
        max_impact_velocity: Some(vmax),
        require_deployments: false,
        require_full_open: false,
        ..Constraints::default()
    };
    let r = min_altitude(&m, &cons, &MinAltitudeOptions::default()).unwrap();
    let c = &r.search.crossings;
    assert_eq!(c.len(), 2, "{c:?}");
    assert_eq!(c[0].direction, paradyn_design::Direction::BecomesInfeasible);
    assert!(
        (c[0].feasible_value - h1).abs() < 0.02,
        "{} vs {h1}",
        c[0].feasible_value
    );
    assert_eq!(c[1].direction, paradyn_design::Direction::BecomesFeasible);
    assert!(c[1].lower > h_t, "{c:?}, H_T = {h_t}");
    // The lowest feasible height is the range's bottom; the upper piece is feasible where the
    // independent check says so.
    assert_eq!(r.min_altitude, Some(10.0));
    assert!(r.search.limited_by_range);
    let f = |x: f64| {
        let mut mm = m.clone();
        mm.set(Param::RELEASE_ALTITUDE, x).unwrap();
        fly_summary(&mm).unwrap().impact.velocity <= vmax
    };
    assert!(f(c[1].feasible_value) && !f(c[1].lower));
    assert!(f(h1 - 0.02) && !f(h1 + 0.02) && !f(h_t));
}

#[test]
fn warm_started_searches_give_the_cold_answers_bit_for_bit() {
    // A sequence of nearby designs as an optimiser visits them (drag area and rocket delay
    // stepping up and down), searched with the optimiser's inner options: each warm search
    // (seeded by the previous one) answers exactly what a cold search of the same design
    // answers, and the sequence costs fewer flights.
    let (m0, _) = load("configs/sirac.json");
    let cons = limits(7.0, "drag", 40_000.0);
    let area = Variable::new(&m0, "parachutes.drag.area", 30.0, 80.0)
        .unwrap()
        .param;
    let delay = Variable::new(&m0, "sequence.rocket.trigger.delay", 0.5, 4.0)
        .unwrap()
        .param;
    let timer = Variable::new(&m0, "sequence.timer1.trigger.time", 3.0, 12.0)
        .unwrap()
        .param;
    let inner = OptimizeOptions::default().inner;
    let mut warm = WarmStart::new();
    let (mut cold_flights, mut warm_flights) = (0, 0);
    for (i, (a, d, t)) in [
        (40.5, 3.0, 9.0),
        (45.0, 2.5, 8.0),
        (47.0, 2.4, 8.1),
        (60.0, 1.0, 4.0),
        (58.0, 0.6, 3.1),
        (58.1, 0.5, 3.0),
        (58.2, 0.52, 3.0),
        (70.0, 0.5, 3.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut m = m0.clone();
        m.set(area, a).unwrap();
        m.set(delay, d).unwrap();
        m.set(timer, t).unwrap();
        let cold = min_altitude(&m, &cons, &inner).unwrap();
        let hot = min_altitude_warm(&m, &cons, &inner, &mut warm).unwrap();
        assert_eq!(
            hot.min_altitude.map(f64::to_bits),
            cold.min_altitude.map(f64::to_bits),
            "design {i}: warm {:?}, cold {:?}",
            hot.min_altitude,
            cold.min_altitude
        );
        assert_eq!(warm.answer(), cold.min_altitude);
        cold_flights += cold.search.flights;
        warm_flights += hot.search.flights;
    }
    assert!(
        warm_flights < cold_flights,
        "warm {warm_flights}, cold {cold_flights}"
    );
}

#[test]
fn a_warm_start_from_another_design_still_finds_the_lowest_window() {
    // window.json's feasible set has a low window (35.28 m, binding: the pilot fully open)
    // below an infeasible band. Seeded by a search of a design whose answer is far above,
    // the warm search still answers the cold one (checked against the brute force in
    // min_altitude_non_interval_feasible_set): the grid below the seeds is flown first.
    let (m, _) = load("tests/data/design/window.json");
    let (sirac, _) = load("configs/sirac.json");
    let cons = Constraints::default();
    let inner = OptimizeOptions::default().inner;
    let mut warm = WarmStart::new();
    let high = min_altitude_warm(&sirac, &cons, &inner, &mut warm).unwrap();
    assert!(high.min_altitude.unwrap() > 100.0);
    let hot = min_altitude_warm(&m, &cons, &inner, &mut warm).unwrap();
    let cold = min_altitude(&m, &cons, &inner).unwrap();
    assert_eq!(
        hot.min_altitude.map(f64::to_bits),
        cold.min_altitude.map(f64::to_bits)
    );
    let f = |x: f64| {
        let mut mm = m.clone();
        mm.set(Param::RELEASE_ALTITUDE, x).unwrap();
        let s = fly_summary(&mm).unwrap();
        paradyn_design::evaluate(&mm, &s, &cons).feasible
    };
    let h = hot.min_altitude.unwrap();
    assert!(f(h) && !f(h - 0.01) && h < 40.0, "{h}");
}
