//! The README's design jobs on the paper's standard case (configs/sirac.json), shared by the
//! `design` bench and the `design_count` example.
use paradyn_design::{Constraints, OpeningLoadLimit, Variable};
use paradyn_sim::Model;

/// The standard case.
pub fn sirac() -> Model {
    Model::from_json_str(include_str!("../../../../configs/sirac.json")).expect("valid scenario")
}

/// Impact velocity ≤ 7 m/s and the drag chute's peak opening load ≤ `drag` N (the main job:
/// 45 kN; the 3-variable optimisation: 40 kN).
pub fn limits(drag: f64) -> Constraints {
    Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "drag".into(),
            limit: drag,
        }],
        ..Constraints::default()
    }
}

/// The 3-variable optimisation's variables: the timer, the rocket's delay, the drag area.
pub fn three_variables(model: &Model) -> Vec<Variable> {
    [
        "sequence.timer1.trigger.time=3 s..12 s",
        "sequence.rocket.trigger.delay=0.5 s..4 s",
        "parachutes.drag.area=30 m2..80 m2",
    ]
    .iter()
    .map(|s| Variable::parse(model, s).expect("variable"))
    .collect()
}
