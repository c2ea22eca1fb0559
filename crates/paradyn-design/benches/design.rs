//! Benchmarks of the designer on the paper's standard case (configs/sirac.json).
use criterion::{criterion_group, criterion_main, Criterion};
use paradyn_design::{min_altitude, optimize, MinAltitudeOptions, Objective, OptimizeOptions};

mod jobs;

fn bench(c: &mut Criterion) {
    let model = jobs::sirac();
    let cons = jobs::limits(45_000.0);
    // Issue 12's target: the README's main job (the search itself; the process adds its start).
    let mut g = c.benchmark_group("min-altitude");
    g.bench_function("sirac_7_m_s_45_kN", |b| {
        b.iter(|| min_altitude(&model, &cons, &MinAltitudeOptions::default()).expect("search"))
    });
    g.finish();
    let vars = jobs::three_variables(&model);
    let cons40 = jobs::limits(40_000.0);
    // Issue 12's target: the README's 3-variable optimisation.
    let mut g = c.benchmark_group("optimisation");
    g.sample_size(10);
    g.bench_function("sirac_min_altitude_3_vars_40_kN", |b| {
        b.iter(|| {
            optimize(
                &model,
                &cons40,
                &vars,
                Objective::MinAltitude,
                &OptimizeOptions::default(),
            )
            .expect("optimize")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
