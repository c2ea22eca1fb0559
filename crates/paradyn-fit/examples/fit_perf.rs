//! One fit of the benchmark's record (10 runs × 2000 samples, the bench `fit 10 runs x 2000
//! samples`), for instruction counts under callgrind and for comparing builds: prints the
//! constants, the intervals and the evaluation count at full precision.
//!
//!     cargo build --release -p paradyn-fit --example fit_perf
//!     valgrind --tool=callgrind target/release/examples/fit_perf fitted
//!     valgrind --tool=callgrind target/release/examples/fit_perf given
use paradyn_fit::{fit, synth, SearchOptions};

fn main() -> std::process::ExitCode {
    let given = match std::env::args().nth(1).as_deref() {
        Some("fitted") | None => false,
        Some("given") => true,
        Some(other) => {
            eprintln!("fit_perf: expected `fitted` or `given`, got `{other}`");
            return std::process::ExitCode::from(2);
        }
    };
    let speeds: Vec<f64> = (0..10).map(|k| 20.0 + 5.0 * f64::from(k)).collect();
    let specs = synth::drag_chute_runs(&speeds, 2000, 1.5, 0.3);
    let record = synth::record(&specs, 1.0, 3.0, 2.0, 20_261_213, given);
    match fit(&record, &SearchOptions::default()) {
        Ok(r) => {
            println!("A {:.12e} B {:.12e} C {:.12e} rss {:.12e}", r.a, r.b, r.c, r.rss);
            let c = r.confidence_95;
            println!("ci95 A {:?} B {:?} C {:?}", c.a, c.b, c.c);
            let p = r.confidence_95_profile;
            println!("profile A {:?} B {:?} C {:?}", p.a, p.b, p.c);
            println!("se {:?}", r.standard_error);
            let d: Vec<f64> = r.runs.iter().map(|x| x.full_drag_area).collect();
            println!("full {d:?}");
            println!("search evaluations {}", r.search.evaluations);
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fit_perf: {e}");
            std::process::ExitCode::from(1)
        }
    }
}
