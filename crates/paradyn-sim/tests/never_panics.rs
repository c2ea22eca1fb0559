//! Property: random valid scenarios never panic and always land, and what they report is
//! physical (finite, impact at h = 0 after every fired event, loads non-negative where open).
use paradyn_sim::{fly, fly_summary, FlyOptions, Model};
use proptest::prelude::*;
use serde_json::json;

fn chute(name: String, area: f64, cd: f64, a: f64, b: f64, c: f64) -> serde_json::Value {
    json!({"name": name, "mass": 0.05 * area + 0.2, "area": area, "cd": cd,
           "added_mass_coefficient": 0.5, "filling": {"a": a, "b": b, "c": c}})
}

prop_compose! {
    fn scenario()(
        h0 in 30.0f64..3000.0,
        v0 in 0.0f64..120.0,
        angle in -60.0f64..40.0,
        mass in 5.0f64..500.0,
        pilot_area in 0.5f64..5.0,
        main_area in 5.0f64..120.0,
        a in 0.0f64..1.0,
        b in 1.0f64..5.0,
        c in 0.5f64..12.0,
        t_cut in 0.0f64..15.0,
        delay in 0.0f64..5.0,
        lsd in 0.0f64..1.0,
        use_height in any::<bool>(),
        trig_h in 20.0f64..800.0,
        wind in -15.0f64..15.0,
        isa in any::<bool>(),
        dt_temp in -30.0f64..30.0,
        elev in 0.0f64..3000.0,
        force in 0.0f64..2000.0,
        imp_angle in -90.0f64..90.0,
        rate in any::<bool>(),
    ) -> serde_json::Value {
        let main_trigger = if use_height {
            json!({"height_below": trig_h})
        } else {
            json!({"after": "cut", "delay": delay})
        };
        let atmosphere = if isa {
            json!({"model": "isa", "ground_elevation": elev, "temperature_offset": dt_temp})
        } else {
            json!({"model": "constant", "density": 0.9})
        };
        json!({
            "release": {"altitude": h0, "velocity": v0, "angle": format!("{angle} deg")},
            "atmosphere": atmosphere,
            "wind": [{"height": 0.0, "speed": wind * 0.3}, {"height": 300.0, "speed": wind}],
            "store": {"mass": mass, "area": 0.05, "cd": 0.3},
            "parachutes": [chute("pilot".into(), pilot_area, 0.6, 1.0, 2.0, 5.0),
                           chute("main".into(), main_area, 0.8, a, b, c)],
            "sequence": [
                {"name": "go", "trigger": {"time": 0.0}, "actions": [{"deploy": "pilot"}]},
                {"name": "cut", "trigger": {"time": t_cut},
                 "actions": [{"release": "pilot"},
                             {"impulse": {"force": force, "duration": 0.05, "angle": format!("{imp_angle} deg")}}]},
                {"name": "main", "trigger": main_trigger,
                 "actions": [{"deploy": "main", "line_stretch_delay": lsd}]}
            ],
            "model": {"added_mass_rate_term": rate}
        })
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, .. ProptestConfig::default() })]
    #[test]
    fn random_valid_scenarios_land(v in scenario()) {
        let model = Model::from_value(&v).expect("generated scenarios are valid");
        let f = fly(&model, FlyOptions { trajectory: true }).expect("every such flight lands");
        let s = f.summary;
        let rows = f.trajectory.unwrap().rows;
        // Impact at h = 0 (the README promises better than 1 mm; Newton gives 1 nm).
        let last = rows.last().unwrap();
        prop_assert_eq!(last.event.as_deref(), Some("impact"));
        prop_assert!(last.h.abs() < 1e-6, "impact row at h = {}", last.h);
        prop_assert!(rows.iter().all(|r| r.h >= -1e-6), "no row below ground");
        // Risers carry tension only: every load non-negative, 0 where slack.
        for r in &rows {
            for (l, slack) in r.loads.iter().zip(&r.slack) {
                prop_assert!(l.is_finite() && *l >= 0.0, "load {} at {}", l, r.time);
                prop_assert!(!*slack || *l == 0.0);
            }
        }
        prop_assert!(s.impact.time.is_finite() && s.impact.time > 0.0);
        prop_assert!(s.impact.velocity.is_finite() && s.impact.velocity >= 0.0);
        prop_assert!(s.impact.range.is_finite());
        prop_assert!(s.peak_load_factor.is_finite() && s.peak_load_factor >= 0.0);
        for e in s.events.iter().filter(|e| e.fired) {
            prop_assert!(e.time.unwrap() <= s.impact.time);
        }
        for p in &s.parachutes {
            if let Some(f) = p.peak_load {
                prop_assert!(f.is_finite() && f >= 0.0, "{} peak {}", p.name, f);
                prop_assert!(p.fill_start_time.is_some());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, .. ProptestConfig::default() })]
    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,200}") {
        let _ = Model::from_json_str(&s);
    }

    #[test]
    fn mutated_standard_config_never_panics(cut in 0usize..1400, insert in "[\\]\\[{}\",:0-9a-z .-]{0,3}") {
        let base = include_str!("../../../configs/sirac.json");
        let cut = cut.min(base.len());
        let cut = (0..=cut).rev().find(|i| base.is_char_boundary(*i)).unwrap_or(0);
        let text = format!("{}{}{}", &base[..cut], insert, &base[cut..]);
        if let Ok(m) = Model::from_json_str(&text) {
            let _ = fly_summary(&m);
        }
    }
}
