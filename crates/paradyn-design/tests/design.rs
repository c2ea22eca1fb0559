//! The searches and the optimiser against independent references: brute-force scans that
//! fly the model directly and check the limits themselves, and a closed form.
use paradyn_design::{
    latest_opening, min_altitude, optimize, Constraints, ImpactVelocityKind, LatestOpeningOptions,
    MinAltitudeOptions, Objective, OpeningLoadLimit, OptimizeOptions, Variable,
};
use paradyn_sim::model::{Param, G};
use paradyn_sim::{fly_summary, Model};

fn load(rel: &str) -> (Model, serde_json::Value) {
    let p = format!("{}/../../{rel}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&p).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    (Model::from_value(&doc).unwrap(), doc)
}

/// Feasibility written out independently of the library: ground speed, peak loads, and
/// every canopy of the sequence starting to fill before impact.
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
    s.parachutes
        .iter()
        .all(|p| matches!(p.fill_start_time, Some(t) if t < s.impact.time))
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
    let cons = Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "drag".into(),
            limit: 45_000.0,
        }],
        ..Constraints::default()
    };
    let r = min_altitude(&m, &cons, &MinAltitudeOptions::default()).unwrap();
    let h = r.min_altitude.unwrap();
    let f = |x: f64| feasible_independent(&m, Param::ReleaseAltitude, x, 7.0, &[("drag", 45_000.0)]);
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
    let f = |x: f64| feasible_independent(&m, Param::ReleaseAltitude, x, 7.0, &[("main", 15_000.0)]);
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
    let f = |x: f64| feasible_independent(&m, Param::ReleaseAltitude, x, 7.0, &[("main", 15_000.0)]);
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
    let e = m.event_index("rocket").unwrap();
    let f = |x: f64| feasible_independent(&m, Param::EventDelay(e), x, 7.0, &[]);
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

#[test]
fn optimiser_finds_the_closed_form_canopy_area() {
    // One canopy open from release, constant density, high release: the impact rate of descent
    // is the terminal velocity V = sqrt(2 m g / (ρ (CdS_s + Cd S))) with m = m_s + m_c0 S/S0
    // (mass scales with area). The least S with V ≤ V_max solves
    //   ρ V² (CdS_s + Cd S) = 2 g (m_s + k S),  k = m_c0/S0
    //   S = (2 g m_s − ρ V² CdS_s) / (ρ V² Cd − 2 g k).
    let doc: serde_json::Value = serde_json::from_str(
        r#"{"name": "terminal", "release": {"altitude": "1500 m", "velocity": "20 m/s"},
            "atmosphere": {"model": "constant", "density": "1.2 kg/m3"},
            "store": {"mass": "70 kg", "area": "0.037 m2", "cd": 0.2},
            "parachutes": [{"name": "main", "mass": "3.6 kg", "area": "40.5 m2", "cd": 0.75,
                            "added_mass_coefficient": 0.66, "filling": {"a": 1, "b": 3, "c": 2}}],
            "sequence": [{"name": "open", "trigger": {"time": "0 s"}, "actions": [{"deploy": "main"}]}]}"#,
    )
    .unwrap();
    let m = Model::from_value(&doc).unwrap();
    let (rho, vmax, ms, cds_s, cd, k) = (1.2, 5.5, 70.0, 0.037 * 0.2, 0.75, 3.6 / 40.5);
    let s_exact = (2.0 * G * ms - rho * vmax * vmax * cds_s) / (rho * vmax * vmax * cd - 2.0 * G * k);
    let cons = Constraints {
        max_impact_velocity: Some(vmax),
        impact_velocity: ImpactVelocityKind::Vertical,
        ..Constraints::default()
    };
    let vars = vec![Variable::parse(&m, &doc, "parachutes.main.area=20 m2..100 m2").unwrap()];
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
    let (m, doc) = load("configs/sirac.json");
    for spec in [
        "parachutes.main.area=30 m2..80 m2",
        "parachutes.drag.area=80 m2..30 m2",
        "parachutes.drag.area=30 s..80 s",
        "parachutes.drag.area",
        "sequence.rocket.trigger.time=1 s..2 s",
    ] {
        let e = Variable::parse(&m, &doc, spec).unwrap_err();
        assert!(e.is_input(), "{spec}: {e}");
    }
}
