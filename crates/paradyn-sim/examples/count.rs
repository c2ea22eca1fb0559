//! Fly the standard case N times and print the time per flight (for profiling, e.g.
//! `valgrind --tool=callgrind target/release/examples/count 50`).
//! Usage: `cargo run --release -p paradyn-sim --example count -- [N] [TOLERANCE] [ALTITUDE]`
//! (`TOLERANCE` `-` keeps the default; `ALTITUDE` is the release altitude, e.g. `"5000 m"`;
//! a fourth argument names the method, e.g. `dop853`).
fn main() {
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../../configs/sirac.json")).expect("standard config is JSON");
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    if let Some(tol) = std::env::args().nth(2).and_then(|s| s.parse::<f64>().ok()) {
        v["solver"] = serde_json::json!({"rtol": tol, "atol": tol});
    }
    if let Some(altitude) = std::env::args().nth(3).filter(|a| a != "-") {
        v["release"]["altitude"] = serde_json::json!(altitude);
    }
    if let Some(method) = std::env::args().nth(4) {
        v["solver"]["method"] = serde_json::json!(method);
    }
    let m = paradyn_sim::Model::from_value(&v).expect("standard config is valid");
    let mut acc = 0.0;
    let t = std::time::Instant::now();
    for _ in 0..n {
        acc += paradyn_sim::fly_summary(&m).expect("flight lands").impact.time;
    }
    println!(
        "{n} flights, mean impact time {:.6} s, {:.2} µs/flight",
        acc / n as f64,
        t.elapsed().as_secs_f64() * 1e6 / n as f64
    );
}
