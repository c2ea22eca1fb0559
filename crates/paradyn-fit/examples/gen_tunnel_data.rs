//! Deterministic generator of the example wind-tunnel record `tests/data/drag-chute-tunnel.csv`:
//! the paper's drag chute (S = 40.5 m², (CdS)₀ = 0.75·40.5 = 30.375 m², A = 1, B = 3, C = 2)
//! opened at 20, 30, 40, 50 and 60 m/s, 80 samples per run from line stretch to 1.5 fill
//! times (so the record shows the fully open canopy too), Gaussian noise of 0.3 m² (1 % of
//! (CdS)₀), fixed seed.
//!
//!     cargo run -p paradyn-fit --example gen_tunnel_data -- tests/data
//!     cargo run -p paradyn-fit --example gen_tunnel_data -- --large /tmp/tunnel-10x2000.csv
//!
//!     cargo run -p paradyn-fit --example gen_tunnel_data -- --runs 1000 /tmp/tunnel-1000x100.csv
//!
//! `--large` writes the performance case instead: 10 runs (20–65 m/s) × 2000 samples;
//! `--runs N` writes the many-runs case: N runs (20–65 m/s, cycling) × 100 samples.
use paradyn_fit::synth;

/// The seed of the committed data; change it and the file changes.
const SEED: u64 = 20_261_213;

fn main() -> std::process::ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (path, text) = match args.as_slice() {
        [flag, path] if flag == "--large" => {
            let speeds: Vec<f64> = (0..10).map(|k| 20.0 + 5.0 * f64::from(k)).collect();
            let specs = synth::drag_chute_runs(&speeds, 2000, 1.5, 0.3);
            (
                std::path::PathBuf::from(path),
                synth::to_csv(&synth::record(&specs, 1.0, 3.0, 2.0, SEED, false), false),
            )
        }
        [flag, n, path] if flag == "--runs" => {
            let Ok(n) = n.parse::<usize>() else {
                eprintln!("--runs needs a count, not {n:?}");
                return std::process::ExitCode::from(2);
            };
            (
                std::path::PathBuf::from(path),
                synth::to_csv(
                    &synth::record(&synth::many_runs(n, 100), 1.0, 3.0, 2.0, SEED, false),
                    false,
                ),
            )
        }
        [dir] => {
            let specs = synth::drag_chute_runs(&[20.0, 30.0, 40.0, 50.0, 60.0], 80, 1.5, 0.3);
            let rec = synth::record(&specs, 1.0, 3.0, 2.0, SEED, false);
            (
                std::path::Path::new(dir).join("drag-chute-tunnel.csv"),
                synth::to_csv(&rec, false),
            )
        }
        _ => {
            eprintln!(
                "usage: gen_tunnel_data DIR | gen_tunnel_data --large FILE | gen_tunnel_data --runs N FILE"
            );
            return std::process::ExitCode::from(2);
        }
    };
    match std::fs::write(&path, text) {
        Ok(()) => {
            eprintln!("wrote {}", path.display());
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cannot write {}: {e}", path.display());
            std::process::ExitCode::FAILURE
        }
    }
}
