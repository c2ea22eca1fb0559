//! Benchmarks of the designer on the paper's standard case (configs/sirac.json).
use criterion::{criterion_group, criterion_main, Criterion};
use paradyn_design::{min_altitude, Constraints, MinAltitudeOptions};
use paradyn_sim::Model;

fn sirac() -> Model {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../configs/sirac.json"))
        .expect("configs/sirac.json");
    Model::from_json_str(&text).expect("valid scenario")
}

fn bench(c: &mut Criterion) {
    let model = sirac();
    let cons = Constraints {
        max_impact_velocity: Some(7.0),
        ..Constraints::default()
    };
    c.bench_function("min_altitude_sirac", |b| {
        b.iter(|| min_altitude(&model, &cons, &MinAltitudeOptions::default()).expect("search"))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
