//! Run the README's main job (the `--min-altitude` search) or its 3-variable optimisation N
//! times and print the answer, the flights and the time per run (for instruction counts, e.g.
//! `valgrind --tool=callgrind target/release/examples/design_count main 10`, minus `main 0`).
//! Usage: `cargo run --release -p paradyn-design --example design_count -- [main|optimize] [N]`.
use paradyn_design::{
    min_altitude, optimize, Constraints, MinAltitudeOptions, Objective, OpeningLoadLimit, OptimizeOptions,
    Variable,
};
use paradyn_sim::Model;

fn limits(drag: f64) -> Constraints {
    Constraints {
        max_impact_velocity: Some(7.0),
        max_opening_load: vec![OpeningLoadLimit {
            parachute: "drag".into(),
            limit: drag,
        }],
        ..Constraints::default()
    }
}

fn main() {
    let model = Model::from_json_str(include_str!("../../../configs/sirac.json")).expect("valid scenario");
    let what = std::env::args().nth(1).unwrap_or_else(|| "main".into());
    let n: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let t = std::time::Instant::now();
    let mut line = String::new();
    for _ in 0..n {
        line = match what.as_str() {
            "main" => {
                let r =
                    min_altitude(&model, &limits(45_000.0), &MinAltitudeOptions::default()).expect("search");
                format!(
                    "{:?} m, {} flights",
                    r.min_altitude.unwrap_or(f64::NAN),
                    r.search.flights
                )
            }
            "early" => {
                let o = MinAltitudeOptions {
                    full_report: false,
                    ..MinAltitudeOptions::default()
                };
                let r = min_altitude(&model, &limits(45_000.0), &o).expect("search");
                format!(
                    "{:?} m, {} flights",
                    r.min_altitude.unwrap_or(f64::NAN),
                    r.search.flights
                )
            }
            "optimize" => {
                let vars: Vec<Variable> = [
                    "sequence.timer1.trigger.time=3 s..12 s",
                    "sequence.rocket.trigger.delay=0.5 s..4 s",
                    "parachutes.drag.area=30 m2..80 m2",
                ]
                .iter()
                .map(|s| Variable::parse(&model, s).expect("variable"))
                .collect();
                let o = OptimizeOptions::default();
                let r =
                    optimize(&model, &limits(40_000.0), &vars, Objective::MinAltitude, &o).expect("optimize");
                let per_start: Vec<usize> = r.starts.iter().map(|s| s.evaluations).collect();
                format!(
                    "{:?} m at {:?}, {} flights, {} evaluations (per start {per_start:?})",
                    r.optimum.objective, r.optimum.values, r.flights, r.evaluations
                )
            }
            other => panic!("unknown job {other:?}: main or optimize"),
        };
    }
    println!(
        "{what} x{n}: {line}; {:.3} ms per run",
        t.elapsed().as_secs_f64() * 1e3 / n.max(1) as f64
    );
}
