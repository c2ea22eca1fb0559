//! Synthetic wind-tunnel records with known constants, for tests, benches and the example
//! data: the model curve `(CdS)₀·S*(τ)` plus Gaussian noise from a fixed-seed generator
//! (SplitMix64 with Box–Muller), so every output is reproducible bit for bit.
use paradyn_sim::filling::s_star;

use crate::record::{Record, Run};

/// A small deterministic random source (SplitMix64).
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// How to make one synthetic run.
#[derive(Debug, Clone)]
pub struct RunSpec {
    pub name: String,
    /// m/s
    pub velocity: f64,
    /// m²
    pub canopy_area: f64,
    /// True fully open drag area, m².
    pub full_drag_area: f64,
    /// Number of samples, evenly spaced from 0 to `span` × the fill time.
    pub samples: usize,
    /// Record length in fill times (> 1 records some time after full opening).
    pub span: f64,
    /// Standard deviation of the additive noise on the drag area, m².
    pub noise: f64,
}

/// Runs at the given speeds with the paper's drag chute (S = 40.5 m², Cd 0.75).
pub fn drag_chute_runs(speeds: &[f64], samples: usize, span: f64, noise: f64) -> Vec<RunSpec> {
    speeds
        .iter()
        .map(|&v| RunSpec {
            name: format!("v{v:.0}"),
            velocity: v,
            canopy_area: 40.5,
            full_drag_area: 0.75 * 40.5,
            samples,
            span,
            noise,
        })
        .collect()
}

/// `runs` runs of the paper's drag chute at 20–65 m/s (cycling in steps of 5 m/s), named
/// `r0001`, `r0002`, …, `samples` samples each to 1.5 fill times, noise 0.3 m²: the
/// many-runs performance case.
pub fn many_runs(runs: usize, samples: usize) -> Vec<RunSpec> {
    (0..runs)
        .map(|k| RunSpec {
            name: format!("r{:04}", k + 1),
            velocity: 20.0 + 5.0 * (k % 10) as f64,
            canopy_area: 40.5,
            full_drag_area: 0.75 * 40.5,
            samples,
            span: 1.5,
            noise: 0.3,
        })
        .collect()
}

/// A record from `shape(τ)` (use `s_star` for the model's own family) with noise.
/// `give_full` puts each run's true (CdS)₀ into the record.
pub fn record_with_shape(
    specs: &[RunSpec],
    c: f64,
    shape: impl Fn(f64) -> f64,
    seed: u64,
    give_full: bool,
) -> Record {
    let mut rng = SplitMix64::new(seed);
    let runs = specs
        .iter()
        .map(|s| {
            let fill_time = c * s.canopy_area.sqrt() / s.velocity;
            let n = s.samples.max(2);
            let mut run = Run {
                name: s.name.clone(),
                velocity: s.velocity,
                canopy_area: s.canopy_area,
                full_drag_area: give_full.then_some(s.full_drag_area),
                time: Vec::with_capacity(n),
                drag_area: Vec::with_capacity(n),
                lines: Vec::with_capacity(n),
            };
            for i in 0..n {
                let t = s.span * fill_time * i as f64 / (n - 1) as f64;
                let y = s.full_drag_area * shape(t / fill_time) + s.noise * rng.normal();
                run.time.push(t);
                run.drag_area.push(y);
                run.lines.push(0);
            }
            run
        })
        .collect();
    let mut record = Record {
        runs,
        measured: "drag_area",
    };
    let mut line = 2;
    for run in &mut record.runs {
        for l in &mut run.lines {
            *l = line;
            line += 1;
        }
    }
    record
}

/// A record of the model's own family with constants `a, b, c`.
pub fn record(specs: &[RunSpec], a: f64, b: f64, c: f64, seed: u64, give_full: bool) -> Record {
    record_with_shape(specs, c, |tau| s_star(a, b, tau), seed, give_full)
}

/// The record as CSV text (`drag_area` form, or `force` and `dynamic_pressure` with
/// sea-level air at the run's speed when `force_form`).
pub fn to_csv(record: &Record, force_form: bool) -> String {
    let mut out = String::new();
    let full = record.full_drag_area_given();
    out += if force_form {
        "run,time,force,dynamic_pressure,velocity,canopy_area"
    } else {
        "run,time,drag_area,velocity,canopy_area"
    };
    out += if full { ",full_drag_area\n" } else { "\n" };
    for run in &record.runs {
        let q = 0.5 * 1.225 * run.velocity * run.velocity;
        for (t, y) in run.time.iter().zip(&run.drag_area) {
            if force_form {
                out += &format!(
                    "{},{t:.6},{:.6},{q:.6},{},{}",
                    run.name,
                    y * q,
                    run.velocity,
                    run.canopy_area
                );
            } else {
                out += &format!("{},{t:.6},{y:.6},{},{}", run.name, run.velocity, run.canopy_area);
            }
            if let (true, Some(f)) = (full, run.full_drag_area) {
                out += &format!(",{f}");
            }
            out.push('\n');
        }
    }
    out
}
