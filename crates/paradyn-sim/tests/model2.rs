//! Model 2 (MODEL.md): the exact identities of issue 10's "Verification" and closed forms for
//! clusters, reefed stages and the distance law. Each expected value is an identity of the
//! equations (the same flight seen from another frame or written another way) or a closed
//! form written out here; flights compared with each other run at rtol = atol = 1e-10, so
//! they agree to about 1e-8 relative whatever their step sequences.
use paradyn_sim::{fly_summary, Model, Summary};
use serde_json::{json, Value};

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12)
}

fn sirac() -> Value {
    serde_json::from_str(include_str!("../../../configs/sirac.json")).unwrap()
}

/// The standard drop at a tight tolerance.
fn tight(mut v: Value) -> Value {
    v["solver"] = json!({"rtol": 1e-10, "atol": 1e-10});
    v
}

fn fly(v: &Value) -> Summary {
    fly_summary(&Model::from_value(v).unwrap_or_else(|e| panic!("{e}: {v}"))).unwrap()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * b.abs().max(1.0), "{what}: {a} vs {b}");
}

/// Impact time, speed, peak loads and load factor agree.
fn same_flight(a: &Summary, b: &Summary, tol: f64) {
    close(a.impact.time, b.impact.time, tol, "impact time");
    close(a.impact.descent_rate, b.impact.descent_rate, tol, "descent rate");
    close(a.peak_load_factor, b.peak_load_factor, tol, "load factor");
    for (p, q) in a.parachutes.iter().zip(&b.parachutes) {
        close(p.peak_load.unwrap(), q.peak_load.unwrap(), tol, &p.name);
    }
}

#[test]
fn galilean_invariance_a_constant_wind_is_the_calm_flight_shifted_by_w_t() {
    // Constant tailwind w (model-1 form), release at v0 (41.15 m/s level). In the air's
    // frame that is a calm flight released at v0 − w: same air-relative motion, ground
    // position shifted by w·t.
    let w = 7.5;
    let mut windy = tight(sirac());
    windy["wind"] = json!([{"height": "0 m", "speed": format!("{w} m/s")}]);
    let mut calm = tight(sirac());
    calm["release"]["velocity"] = json!(format!("{} m/s", 41.15 - w));
    let (a, b) = (fly(&windy), fly(&calm));
    same_flight(&a, &b, 1e-8);
    close(
        a.impact.downrange,
        b.impact.downrange + w * b.impact.time,
        1e-8,
        "downrange",
    );
    close(
        a.impact.horizontal_velocity,
        b.impact.horizontal_velocity + w,
        1e-8,
        "vx",
    );
    close(a.impact.air_speed, b.impact.air_speed, 1e-8, "air speed");
    // The same across the track (3-D): a wind from 270° (the left of a northbound track)
    // blows toward +y at w. In the air's frame the release velocity is (41.15, −w, 0): a
    // calm flight at speed √(41.15² + w²) along a track turned by α = atan2(−w, 41.15),
    // landing at distance D along it; on the ground, R(α)·(D, 0) + (0, w·T).
    let mut cross = tight(sirac());
    cross["wind"] = json!([{"height": "0 m", "speed": format!("{w} m/s"), "direction": "270 deg"}]);
    let c = fly(&cross);
    let mut turned = tight(sirac());
    turned["release"]["velocity"] = json!(41.15_f64.hypot(w));
    let d = fly(&turned);
    let alpha = (-w).atan2(41.15);
    same_flight(&c, &d, 1e-8);
    close(
        c.impact.downrange,
        d.impact.downrange * alpha.cos(),
        1e-8,
        "downrange across",
    );
    close(
        c.impact.crossrange,
        d.impact.downrange * alpha.sin() + w * d.impact.time,
        1e-8,
        "crossrange across",
    );
}

/// A veering direction-form table: every row's `direction − heading` is `rel[i]`.
fn veering(heading_deg: f64, rel: &[f64]) -> Value {
    let mut v = tight(sirac());
    v["release"]["heading"] = json!(format!("{heading_deg} deg"));
    let rows: Vec<Value> = [(0.0, 4.0), (150.0, 7.0), (500.0, 11.0)]
        .iter()
        .zip(rel)
        .map(|(&(h, s), r)| {
            let d = (r + heading_deg).rem_euclid(360.0);
            json!({"height": format!("{h} m"), "speed": format!("{s} m/s"), "direction": format!("{d} deg")})
        })
        .collect();
    v["wind"] = Value::Array(rows);
    v
}

#[test]
fn heading_invariance_the_same_wind_relative_to_the_track_lands_at_the_same_track_point() {
    let rel_dirs = [300.0, 320.0, 350.0];
    let base = fly(&veering(0.0, &rel_dirs));
    assert!(
        base.impact.crossrange.abs() > 10.0,
        "the crosswind moves the landing point"
    );
    for psi in [37.0_f64, 90.0, 211.0] {
        let s = fly(&veering(psi, &rel_dirs));
        close(s.impact.downrange, base.impact.downrange, 1e-8, "downrange");
        close(s.impact.crossrange, base.impact.crossrange, 1e-8, "crossrange");
        same_flight(&s, &base, 1e-8);
        // east/north: the track point rotated by ψ (MODEL.md, *Frame and state*).
        let (x, y, p) = (base.impact.downrange, base.impact.crossrange, psi.to_radians());
        close(s.impact.east, x * p.sin() + y * p.cos(), 1e-8, "east");
        close(s.impact.north, x * p.cos() - y * p.sin(), 1e-8, "north");
        let bearing = s.impact.east.atan2(s.impact.north).to_degrees().rem_euclid(360.0);
        close(s.impact.bearing.unwrap(), bearing, 1e-12, "bearing");
        close(s.impact.range, x.hypot(y), 1e-8, "range");
    }
}

#[test]
fn a_direction_form_table_blowing_along_the_track_equals_the_model_1_table() {
    // Heading 30°: a wind from 210° blows along the track (a tailwind) — the model-1 row.
    let speeds = [(0.0, 3.0), (200.0, 9.0), (400.0, 5.0)];
    let mut m1 = tight(sirac());
    m1["release"]["heading"] = json!("30 deg");
    m1["wind"] = speeds
        .iter()
        .map(|(h, s)| json!({"height": format!("{h} m"), "speed": format!("{s} m/s")}))
        .collect();
    let mut m2 = m1.clone();
    m2["wind"] = speeds
        .iter()
        .map(
            |(h, s)| json!({"height": format!("{h} m"), "speed": format!("{s} m/s"), "direction": "210 deg"}),
        )
        .collect();
    let (a, b) = (fly(&m1), fly(&m2));
    assert!(b.impact.crossrange.abs() < 1e-9, "|y| = {}", b.impact.crossrange);
    assert_eq!(a.impact.crossrange, 0.0);
    same_flight(&b, &a, 1e-8);
    close(b.impact.downrange, a.impact.downrange, 1e-8, "downrange");
}

#[test]
fn a_cluster_of_n_canopies_s_over_n_equals_one_canopy_of_s() {
    // N canopies of area S/N, mass m/N and constant C·√N, no added mass (k = 0): the same
    // drag N·Cd·(S/N)·f = Cd·S·f, the same fill time C√N·√(S/N)/V0 = C√S/V0, the same mass.
    let n = 3.0_f64;
    let mut one = tight(sirac());
    one["parachutes"][1]["added_mass_coefficient"] = json!(0.0);
    let mut cluster = one.clone();
    let d = &mut cluster["parachutes"][1];
    d["count"] = json!(n);
    d["area"] = json!(40.5 / n);
    d["mass"] = json!(3.6 / n);
    d["filling"]["c"] = json!(2.0 * n.sqrt());
    let (a, b) = (fly(&one), fly(&cluster));
    close(b.impact.time, a.impact.time, 1e-8, "impact time");
    close(b.impact.descent_rate, a.impact.descent_rate, 1e-8, "descent rate");
    close(b.peak_load_factor, a.peak_load_factor, 1e-8, "load factor");
    let (pa, pb) = (&a.parachutes[1], &b.parachutes[1]);
    close(pb.fill_time.unwrap(), pa.fill_time.unwrap(), 1e-8, "fill time");
    // Each canopy carries a third of the load; the confluence carries all of it.
    close(
        pb.peak_load.unwrap() * n,
        pa.peak_load.unwrap(),
        1e-8,
        "per-canopy load",
    );
    close(
        pb.peak_cluster_load.unwrap(),
        pa.peak_load.unwrap(),
        1e-8,
        "cluster load",
    );
    assert_eq!(pb.count, 3);
    assert!(pa.peak_cluster_load.is_none(), "no cluster load for one canopy");
}

/// A drop at constant density 1.2 kg/m³ from 3000 m under one reefed canopy (no pilot, no
/// impulses) whose cutter fires `disreef` s after line stretch.
fn reefed_drop(ratio: f64, disreef: f64) -> Value {
    json!({
        "name": "reefed drop",
        "release": {"altitude": "3000 m", "velocity": "40 m/s"},
        "atmosphere": {"model": "constant", "density": 1.2},
        "store": {"mass": "70 kg", "area": "0.037 m2", "cd": 0.2},
        "parachutes": [{"name": "main", "mass": "3.6 kg", "area": "40.5 m2", "cd": 0.75,
                        "added_mass_coefficient": 0.66, "filling": {"a": 1, "b": 3, "c": 2},
                        "count": 2,
                        "reefing": [{"drag_area_ratio": ratio, "disreef_after": format!("{disreef} s")}]}],
        "sequence": [{"name": "open", "trigger": {"time": "1 s"},
                      "actions": [{"deploy": "main", "line_stretch_delay": "0.5 s"}]}]
    })
}

#[test]
fn a_disreef_after_the_flight_holds_the_reefed_drag_area_to_the_ground() {
    let (r, n) = (0.08, 2.0);
    let s = fly(&reefed_drop(r, 10_000.0));
    // V_t = sqrt(2 m g / (ρ [(CdS)_s + N·Cd·S·r])), m = m_s + N·m_i.
    let m = 70.0 + n * 3.6;
    let cds = 0.2 * 0.037 + n * 0.75 * 40.5 * r;
    let vt = (2.0 * m * 9.80665 / (1.2 * cds)).sqrt();
    assert!(rel(s.impact.velocity, vt) < 1e-6, "{} vs {vt}", s.impact.velocity);
    let st = s.stages.last().unwrap();
    assert!(
        rel(st.terminal_velocity, vt) < 1e-12,
        "stage V_t {}",
        st.terminal_velocity
    );
    assert!(st.configuration.contains("reefed 0.08"), "{}", st.configuration);
    let p = &s.parachutes[0];
    assert_eq!(p.stages.len(), 1, "the full stage never started");
    assert!(p.stages[0].full_time.is_some() && p.full_open_time.is_none());
}

#[test]
fn a_cutter_firing_before_its_stage_is_full_starts_the_next_stage_from_the_fraction_reached() {
    // Stage 0 toward r0 = 0.3 takes t_f,0 = C√S·√r0/V0 ≈ 2·6.364·0.548/43 ≈ 0.16 s; the
    // cutter fires at 0.05 s, mid-fill.
    let (r0, d0) = (0.3, 0.05);
    let s = fly(&tight(reefed_drop(r0, d0)));
    let p = &s.parachutes[0];
    assert_eq!(p.stages.len(), 2);
    let (s0, s1) = (&p.stages[0], &p.stages[1]);
    assert!(
        s0.fill_time.is_none() && s0.full_time.is_none(),
        "stage 0 never got full"
    );
    close(
        s1.start_time,
        s0.start_time + d0,
        1e-12,
        "stage 1 starts at t_s + d_0",
    );
    // The fraction reached: f1 = r0·S*(τ), τ = d0/t_f,0, S* = τ³ (A = 1, B = 3).
    let c_sqrt_s = 2.0 * 40.5_f64.sqrt();
    let tf0 = c_sqrt_s * r0.sqrt() / s0.start_velocity;
    assert!(d0 < tf0, "the cutter fires mid-fill");
    let f1 = r0 * (d0 / tf0).powi(3);
    // Stage 1 fills over ℓ_1 = C√S(1 − √f1) at its start speed (time law).
    let tf1 = c_sqrt_s * (1.0 - f1.sqrt()) / s1.start_velocity;
    close(s1.fill_time.unwrap(), tf1, 1e-9, "stage 1 fill time");
    close(s1.full_time.unwrap(), s1.start_time + tf1, 1e-12, "stage 1 full");
    close(
        p.full_open_time.unwrap(),
        s1.full_time.unwrap(),
        0.0,
        "fully open",
    );
    // The per-canopy peak is the larger of the stage peaks.
    let top = s0.peak_load.unwrap().max(s1.peak_load.unwrap());
    assert_eq!(p.peak_load.unwrap(), top);
}

#[test]
fn the_distance_law_reproduces_the_time_law_at_constant_air_speed() {
    // A store falling straight down at its own terminal velocity V (constant density), a
    // canopy with a negligible drag (Cd 1e-6) and no added mass: Va stays V, so
    // s = V·(t − t_s) and τ = s/ℓ = (t − t_s)·V/ℓ — the time law's τ exactly.
    let (rho, cds_s, v) = (1.2, 100.0, 50.0);
    // The system mass (store + 1 g canopy) whose terminal velocity is V.
    let mass = v * v * rho * cds_s / (2.0 * 9.80665) - 0.001;
    let base = |law: &str| {
        json!({
            "name": "steady fall",
            "release": {"altitude": "2000 m", "velocity": format!("{v} m/s"), "angle": "-90 deg"},
            "atmosphere": {"model": "constant", "density": rho},
            "store": {"mass": format!("{mass} kg"), "area": "100 m2", "cd": 1.0},
            "parachutes": [{"name": "probe", "mass": "0.001 kg", "area": "4 m2", "cd": 1e-6,
                            "added_mass_coefficient": 0.0,
                            "filling": {"a": 0.5, "b": 2, "c": 3, "law": law}}],
            "sequence": [{"name": "open", "trigger": {"time": "1 s"}, "actions": [{"deploy": "probe"}]}],
            "solver": {"rtol": 1e-10, "atol": 1e-10}
        })
    };
    let (t, d) = (fly(&base("time")), fly(&base("distance")));
    let (pt, pd) = (&t.parachutes[0], &d.parachutes[0]);
    // t_f = C√S/V = 3·2/50 = 0.12 s.
    close(pt.fill_time.unwrap(), 0.12, 1e-9, "time law");
    close(pd.fill_time.unwrap(), 0.12, 1e-7, "distance law");
    close(
        pd.stages[0].fill_time.unwrap(),
        0.12,
        1e-7,
        "distance-law stage fill time",
    );
    close(pd.full_open_time.unwrap(), 1.12, 1e-7, "distance-law full");
}

#[test]
fn the_distance_law_takes_longer_for_a_canopy_that_slows() {
    let mut time = sirac();
    let mut dist = sirac();
    dist["parachutes"][1]["filling"]["law"] = json!("distance");
    time["solver"] = json!({"rtol": 1e-8});
    dist["solver"] = json!({"rtol": 1e-8});
    let (a, b) = (fly(&time), fly(&dist));
    let (pa, pb) = (&a.parachutes[1], &b.parachutes[1]);
    assert!(
        pb.fill_time.unwrap() > pa.fill_time.unwrap(),
        "{:?} vs {:?}",
        pb.fill_time,
        pa.fill_time
    );
    // Its fill distance is ℓ = C√S whatever the speed: the air path flown over the fill.
    assert!(b.impact.crossrange == 0.0 && b.impact.time > 0.0);
}

#[test]
fn new_paths_work_in_set_and_bad_values_name_their_field() {
    let mut v = reefed_drop(0.1, 2.0);
    v["wind"] = json!([{"height": "0 m", "speed": "5 m/s", "direction": "90 deg"}]);
    let mut m = Model::from_value(&v).unwrap();
    for (path, value) in [
        ("parachutes.main.reefing.0.drag_area_ratio", json!(0.2)),
        ("parachutes.main.reefing.0.disreef_after", json!("3 s")),
        ("parachutes.main.count", json!(3)),
        ("release.heading", json!("45 deg")),
        ("wind.direction_offset", json!("10 deg")),
    ] {
        m.set_override(path, &value)
            .unwrap_or_else(|e| panic!("{path}: {e}"));
    }
    assert_eq!(m.parachutes()[0].reefing[0].drag_area_ratio, 0.2);
    assert_eq!(m.parachutes()[0].reefing[0].disreef_after, 3.0);
    assert_eq!(m.parachutes()[0].count, 3.0);
    assert!((m.release().heading - 45f64.to_radians()).abs() < 1e-15);
    assert!((m.wind().direction_offset - 10f64.to_radians()).abs() < 1e-15);
    for (path, value, field) in [
        (
            "parachutes.main.reefing.0.drag_area_ratio",
            json!(1.0),
            "parachutes[0].reefing[0].drag_area_ratio",
        ),
        (
            "parachutes.main.reefing.0.drag_area_ratio",
            json!(0.0),
            "parachutes[0].reefing[0].drag_area_ratio",
        ),
        (
            "parachutes.main.reefing.0.disreef_after",
            json!("-1 s"),
            "parachutes[0].reefing[0].disreef_after",
        ),
        ("parachutes.main.count", json!(0), "parachutes[0].count"),
        ("parachutes.main.count", json!(1.5), "parachutes[0].count"),
    ] {
        let e = m.set_override(path, &value).unwrap_err().to_string();
        assert!(e.contains(field), "{path}={value}: {e}");
    }
    // wind.direction_offset on a model-1 table is an error naming it.
    let mut m1 = Model::from_value(&reefed_drop(0.1, 2.0)).unwrap();
    let e = m1
        .set_override("wind.direction_offset", &json!("10 deg"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("wind.direction_offset"), "{e}");
}

#[test]
fn bad_model_2_input_is_refused_naming_the_field() {
    type Edit = Box<dyn Fn(&mut Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|v| {
                v["wind"] =
                    json!([{"height": 0, "speed": 3, "direction": "10 deg"}, {"height": 100, "speed": 4}])
            }),
            "wind[1].direction",
        ),
        (
            Box::new(|v| v["parachutes"][0]["filling"]["law"] = json!("speed")),
            "parachutes[0].filling.law",
        ),
        (
            Box::new(|v| v["parachutes"][0]["count"] = json!("two")),
            "parachutes[0].count",
        ),
        (
            Box::new(|v| v["parachutes"][0]["count"] = json!(2.5)),
            "parachutes[0].count",
        ),
        (
            Box::new(|v| {
                v["parachutes"][0]["reefing"] = json!([{"drag_area_ratio": 0.3, "disreef_after": "2 s"},
                                                        {"drag_area_ratio": 0.2, "disreef_after": "3 s"}])
            }),
            "parachutes[0].reefing[1].drag_area_ratio",
        ),
        (
            Box::new(|v| {
                v["parachutes"][0]["reefing"] = json!([{"drag_area_ratio": 0.1, "disreef_after": "2 s"},
                                                        {"drag_area_ratio": 0.2, "disreef_after": "2 s"}])
            }),
            "parachutes[0].reefing[1].disreef_after",
        ),
        (
            Box::new(|v| {
                v["parachutes"][0]["reefing"] =
                    json!([{"drag_area_ratio": 0.1, "disreef_after": "2 s", "filling": {"b": 0.5}}])
            }),
            "parachutes[0].reefing[0].filling.b",
        ),
        (
            Box::new(|v| {
                v["parachutes"][0]["reefing"] = json!([{"drag_area_ratio": 0.1, "disreef_after": 0}])
            }),
            "parachutes[0].reefing[0].disreef_after",
        ),
        (
            Box::new(|v| v["release"]["heading"] = json!("10 m")),
            "release.heading",
        ),
    ];
    for (edit, field) in cases {
        let mut v = reefed_drop(0.1, 2.0);
        v["parachutes"][0].as_object_mut().unwrap().remove("reefing");
        edit(&mut v);
        let e = Model::from_value(&v).unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
}

/// A store released `dz` below the ISA's top (20 km, ground at sea level) at `speed` and
/// `angle`, with no parachute.
fn near_the_top(dz: f64, speed: f64, angle: f64) -> Value {
    let mut v = sirac();
    v["release"] = json!({
        "altitude": format!("{} m", 20_000.0 - dz),
        "velocity": format!("{speed} m/s"),
        "angle": format!("{angle} deg"),
    });
    v["parachutes"] = json!([]);
    v["sequence"] = json!([]);
    v
}

#[test]
fn a_store_climbing_out_of_the_atmosphere_is_an_error_where_it_leaves() {
    // 400 m/s straight up from 19 km: in vacuum it would climb v²/2g ≈ 8.2 km; the drag
    // (≈ 60 N against a 686 N weight) cannot hold it below the top, reached after
    // t ≈ (v − √(v² − 2g·1000 m))/g ≈ 2.55 s (vacuum; the drag makes it a little later).
    let v = near_the_top(1000.0, 400.0, 90.0);
    let m = Model::from_value(&v).unwrap();
    match fly_summary(&m) {
        Err(paradyn_sim::Error::OutOfAtmosphere { time, altitude }) => {
            assert!((2.5..2.7).contains(&time), "left at t = {time} s");
            assert!((19_990.0..=20_000.0).contains(&altitude), "left at {altitude} m");
        }
        other => panic!("expected OutOfAtmosphere, got {other:?}"),
    }
}

#[test]
fn a_trial_stage_above_the_top_is_a_rejected_step_not_an_error() {
    // Released 0.5 m below the top climbing at 3 m/s (apex 3²/2g = 0.459 m higher in vacuum,
    // lower with drag): the store never leaves the atmosphere, but a step's trial stages
    // may probe above it.
    for tol in [1e-3, 1e-6, 1e-10] {
        let mut v = near_the_top(0.5, 3.0, 90.0);
        v["solver"] = json!({"rtol": tol, "atol": tol});
        let s = fly(&v);
        // Longer than a vacuum fall from the release height (it climbs first; drag slows it).
        assert!(
            s.impact.time > (2.0 * 19_999.5 / 9.80665f64).sqrt(),
            "{tol}: {:?}",
            s.impact
        );
    }
}

#[test]
fn a_breakpoint_in_the_steady_descent_costs_one_step() {
    // An event with no action at 18 s, in the fully-open descent where the steps are about a
    // second long: the next piece starts with the step the last one proposed, so the split
    // costs one step (the step that reached 18 s is cut there; the rest go on as before), six
    // evaluations of Dormand–Prince 5(4), and no starting-step estimate (one evaluation and
    // steps growing again from its guess: two more steps, 13 more evaluations, before).
    let plain = sirac();
    let mut split = sirac();
    split["sequence"]
        .as_array_mut()
        .unwrap()
        .push(json!({"name": "nothing", "trigger": {"time": "18 s"}, "actions": []}));
    let (a, b) = (fly(&plain), fly(&split));
    assert_eq!(b.solver.segments, a.solver.segments + 1);
    let (sa, sb) = (&a.solver, &b.solver);
    assert!(
        sb.steps <= sa.steps + 1 && sb.rhs_evaluations <= sa.rhs_evaluations + 6,
        "with the breakpoint {} steps, {} evaluations; without {}, {}",
        sb.steps,
        sb.rhs_evaluations,
        sa.steps,
        sa.rhs_evaluations
    );
    // Both at the default tolerance 1e-6: they agree to a few times it.
    close(b.impact.time, a.impact.time, 1e-5, "impact time");
}
