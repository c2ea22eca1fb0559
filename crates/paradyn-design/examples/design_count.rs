//! Run the README's main job (the `--min-altitude` search) or its 3-variable optimisation N
//! times and print the answer, the flights and the time per run (for instruction counts, e.g.
//! `valgrind --tool=callgrind target/release/examples/design_count main 10`, minus `main 0`).
//! Usage: `cargo run --release -p paradyn-design --example design_count -- [main|early|optimize] [N]`
//! (`early`: the main job's search without the full report, as the optimiser's inner search).
use paradyn_design::{min_altitude, optimize, MinAltitudeOptions, Objective, OptimizeOptions};

#[path = "../benches/jobs/mod.rs"]
mod jobs;
use jobs::limits;

fn main() {
    let model = jobs::sirac();
    let what = std::env::args().nth(1).unwrap_or_else(|| "main".into());
    let n: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let t = std::time::Instant::now();
    let mut line = String::new();
    for _ in 0..n {
        line = match what.as_str() {
            "main" | "early" => {
                // early: the search without the full report (the optimiser's inner search).
                let o = MinAltitudeOptions {
                    full_report: what == "main",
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
                let vars = jobs::three_variables(&model);
                let o = OptimizeOptions::default();
                let r =
                    optimize(&model, &limits(40_000.0), &vars, Objective::MinAltitude, &o).expect("optimize");
                let per_start: Vec<usize> = r.starts.iter().map(|s| s.evaluations).collect();
                format!(
                    "{:?} m at {:?}, {} flights, {} evaluations (per start {per_start:?})",
                    r.optimum.objective, r.optimum.values, r.flights, r.evaluations
                )
            }
            other => panic!("unknown job {other:?}: main, early or optimize"),
        };
    }
    println!(
        "{what} x{n}: {line}; {:.3} ms per run",
        t.elapsed().as_secs_f64() * 1e3 / n.max(1) as f64
    );
}
