//! Issue 12 item 2: the standard drop released at 5000 m, whose fully-open descent turns stiff
//! for Dormand–Prince 5(4) and is finished by the Rosenbrock method (`paradyn_sim::rosenbrock`),
//! against the same drop by Dormand–Prince alone at rtol = atol = 1e-10 (accuracy-limited there:
//! its steps stay far below the stability bound, so no switch; the DOP853 flight at 1e-12
//! confirms the reference to 1e-7).
use paradyn_sim::{fly, FlyOptions, Model};

fn drop_5000m(method: &str, tol: f64) -> Model {
    Model::from_value(&drop_5000m_json(method, tol)).unwrap()
}

fn drop_5000m_json(method: &str, tol: f64) -> serde_json::Value {
    let mut v: serde_json::Value = serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap();
    v["release"]["altitude"] = serde_json::json!("5000 m");
    v["solver"] = serde_json::json!({"method": method, "rtol": tol, "atol": tol});
    v
}

/// The bound on the landing's deviation at tolerance `tol`. Each accepted step's scaled RMS
/// error is at most 1, so its local error in component `i` is at most `√N·(atol + rtol·Y_i)`,
/// `Y_i` the largest `|y_i|` of the flight; with no damping assumed these add up over the `n`
/// steps, and the located root adds at most one more (its interpolant is of the method's
/// order): `E_i = (n + 1)·√N·tol·(1 + Y_i)`. The impact time moves by the height error over
/// the descent rate, the landing point by the range error plus the horizontal drift over that
/// time.
#[test]
fn a_5000m_drop_lands_where_dormand_prince_at_1e_10_lands() {
    let reference = fly(&drop_5000m("dopri5", 1e-10), FlyOptions { trajectory: true }).unwrap();
    let check = fly(&drop_5000m("dop853", 1e-12), FlyOptions::default())
        .unwrap()
        .summary
        .impact;
    let r = &reference.summary.impact;
    assert!((check.time - r.time).abs() < 1e-7 && (check.velocity - r.velocity).abs() < 1e-7);
    let rows = &reference.trajectory.as_ref().unwrap().rows;
    let max =
        |f: &dyn Fn(&paradyn_sim::summary::Row) -> f64| rows.iter().map(|r| f(r).abs()).fold(0.0, f64::max);
    let (h_max, x_max, v_max) = (max(&|r| r.h), max(&|r| r.x), max(&|r| r.speed));
    for tol in [1e-6, 1e-8] {
        let s = fly(&drop_5000m("dopri5", tol), FlyOptions::default())
            .unwrap()
            .summary;
        let n = s.solver.steps as f64;
        let bound = |y: f64| (n + 1.0) * 2.0 * tol * (1.0 + y);
        let dt = bound(h_max) / r.descent_rate;
        let i = &s.impact;
        assert!(
            (i.time - r.time).abs() <= dt,
            "tol {tol}: {} vs {}, bound {dt}",
            i.time,
            r.time
        );
        assert!(
            (i.velocity - r.velocity).abs() <= bound(v_max),
            "tol {tol}: {} vs {}",
            i.velocity,
            r.velocity
        );
        let dx = bound(x_max) + r.horizontal_velocity * dt;
        assert!(
            (i.range - r.range).abs() <= dx,
            "tol {tol}: {} vs {}, bound {dx}",
            i.range,
            r.range
        );
    }
}

/// Dormand–Prince's real stability interval ends at `h|λ| ≈ 3.3`; in the fully-open descent
/// `|λ| ≥ 1.1 /s` (the velocities' damping: the Jacobian's eigenvalues there are ≈ −1.16 and
/// −1.27 /s), so DP5 alone needs at least `630 s · 1.1 / 3.3 = 210` steps (1260 evaluations)
/// for the last 630 s of the 666 s flight. The switched flight does the whole drop in fewer
/// evaluations than that piece alone would cost.
#[test]
fn the_5000m_descent_is_not_held_at_dormand_prince_s_stability_bound() {
    let s = fly(&drop_5000m("dopri5", 1e-6), FlyOptions::default())
        .unwrap()
        .summary;
    assert!(s.impact.time > 660.0);
    assert!(s.solver.rhs_evaluations < 1260, "{:?}", s.solver);
}

/// The descent's Rosenbrock steps are sized by the tolerance, not by `solver.max_step`: with
/// the default (100 s) the 5000 m drop is the same flight, to the last digit, as with 1000 s,
/// while the former default of 10 s holds its steps and costs more.
#[test]
fn the_descent_s_steps_are_sized_by_the_tolerance_not_by_max_step() {
    let with = |max_step: Option<&str>| {
        let mut v = drop_5000m_json("dopri5", 1e-6);
        if let Some(m) = max_step {
            v["solver"]["max_step"] = serde_json::json!(m);
        }
        fly(&Model::from_value(&v).unwrap(), FlyOptions::default())
            .unwrap()
            .summary
    };
    let (default, long, short) = (with(None), with(Some("1000 s")), with(Some("10 s")));
    assert_eq!(default, long);
    assert!(
        short.solver.steps > default.solver.steps + 20,
        "{:?} vs {:?}",
        short.solver,
        default.solver
    );
}
