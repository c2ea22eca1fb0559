//! The per-sample record: a sample flown ([`Sample`], the item of a [`Part`]) and the
//! columns the statistics keep of every sample ([`Columns`]).
use paradyn_design::Evaluator;
use serde::{Deserialize, Serialize};

use super::min_height::min_height_of;
use super::sampling::{sample_values, settings};
use crate::spec::MonteCarloSpec;
use crate::study::{Chunk, Flown, MAX_FAILURE_EXAMPLES};

/// One sample flown: the drawn values, the flight (or why it failed) and, when the study asks
/// for it, the sample's own minimum firing height. Serialisable: the items of a [`Part`]
/// (errors are kept as their messages, the text of the samples table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    pub values: Vec<f64>,
    pub flight: std::result::Result<Flown, String>,
    /// The sample's own minimum firing height: Some(Ok(h)), Some(Err) when none in range or failed.
    pub min_height: Option<std::result::Result<f64, String>>,
}

/// Samples `start..end` of a Monte Carlo, identical to those samples of the whole run.
pub type Part = Chunk<Sample>;

/// Fly sample `i` (and search its minimum height); `progress` is told of each unit of work.
pub fn fly_sample(
    ev: &Evaluator<'_>,
    spec: &MonteCarloSpec,
    guess: Option<f64>,
    i: u64,
    progress: &(dyn Fn(u64) + Sync),
) -> Sample {
    let values = sample_values(spec, i);
    let model = ev.variant(&settings(spec, &values, None));
    let flight = match &model {
        Ok(m) => ev
            .assess(m, || format!("sample {i}"))
            .map(|a| Flown::new(&a.summary, &a.evaluation))
            .map_err(crate::study::failure_text),
        Err(e) => Err(e.to_string()),
    };
    progress(1);
    let min_height = spec.min_height.as_ref().map(|mh| {
        let r = match &model {
            Ok(m) => min_height_of(ev, m, mh, guess).map_err(|e| e.to_string()),
            Err(e) => Err(e.to_string()),
        };
        progress(1);
        r
    });
    Sample {
        values,
        flight,
        min_height,
    }
}

/// What the statistics and figures keep of one successful flight: seven numbers (the landing
/// point as downrange and crossrange among them) and a flag (64 bytes; the peak loads are in
/// [`Columns::peak_loads`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Outcome {
    pub(super) impact_velocity: f64,
    pub(super) descent_rate: f64,
    pub(super) time_of_flight: f64,
    pub(super) range: f64,
    pub(super) downrange: f64,
    pub(super) crossrange: f64,
    pub(super) peak_load_factor: f64,
    pub(super) feasible: bool,
}

/// The samples of a study as the statistics need them, in columns: per sample its `k` drawn
/// values (8k bytes), per successful flight an [`Outcome`] (64 bytes) and one peak load per
/// parachute (8 bytes each, NaN where the canopy carried none), per sample its own minimum
/// height when asked (8 bytes); the failures only their number and the first few messages
/// (every message is in the samples table), the constraint rows only their counts. For the
/// committed review (11 dispersions, 2 parachutes, minimum heights) that is
/// 88 + 64 + 16 + 8 = [`Columns::bytes_per_sample`] = 176 bytes per sample, against about
/// 3.2 KB for the flown [`Sample`]s kept before issue 12. The samples table is not kept here:
/// its rows are streamed to the batch's table sink as the chunks come in (or, for library
/// callers without one, kept as the table's cells).
pub struct Columns {
    pub(super) samples: usize,
    pub(super) values: Vec<f64>,
    pub(super) ok: Vec<Outcome>,
    pub(super) peak_loads: Vec<f64>,
    /// How many samples failed (the model rejected their values or their flight failed).
    pub(super) failed: usize,
    /// (sample, message) of the first [`MAX_FAILURE_EXAMPLES`] of them, in sample order.
    pub(super) failures: Vec<(usize, String)>,
    pub(super) min_height: Vec<f64>,
    /// Why samples have no minimum height: (reason, count), in the order first seen.
    pub(super) no_height_why: Vec<(String, usize)>,
    /// The constraint rows (of the first successful flight) and how often each broke.
    pub(super) constraint_names: Vec<String>,
    pub(super) broken: Vec<usize>,
}

impl Columns {
    /// Room for `spec.samples` samples of a model with `chutes` parachutes.
    pub fn new(spec: &MonteCarloSpec, chutes: usize) -> Self {
        let n = spec.samples;
        Self {
            samples: 0,
            values: Vec::with_capacity(n * spec.dispersions.len()),
            ok: Vec::with_capacity(n),
            peak_loads: Vec::with_capacity(n * chutes),
            failed: 0,
            failures: Vec::new(),
            min_height: Vec::with_capacity(if spec.min_height.is_some() { n } else { 0 }),
            no_height_why: Vec::new(),
            constraint_names: Vec::new(),
            broken: Vec::new(),
        }
    }

    /// The bytes kept per sample when every flight succeeds (see the type's doc).
    pub fn bytes_per_sample(dispersions: usize, chutes: usize, min_height: bool) -> usize {
        8 * dispersions + std::mem::size_of::<Outcome>() + 8 * chutes + if min_height { 8 } else { 0 }
    }

    /// Add the next sample (samples come in order).
    pub fn push(&mut self, s: Sample) {
        let i = self.samples;
        self.samples += 1;
        self.values.extend(&s.values);
        match s.flight {
            Ok(f) => self.push_flight(f),
            Err(e) => {
                self.failed += 1;
                if self.failures.len() < MAX_FAILURE_EXAMPLES {
                    self.failures.push((i, e));
                }
            }
        }
        match s.min_height {
            Some(Ok(h)) => self.min_height.push(h),
            Some(Err(e)) => {
                self.min_height.push(f64::INFINITY);
                let key = e.split_once("breaks: ").map_or(e.as_str(), |(_, w)| w);
                match self.no_height_why.iter_mut().find(|(k, _)| k == key) {
                    Some((_, n)) => *n += 1,
                    None => self.no_height_why.push((key.to_string(), 1)),
                }
            }
            None => {}
        }
    }

    fn push_flight(&mut self, f: Flown) {
        if self.ok.is_empty() {
            self.constraint_names = f.constraints.iter().map(|(n, _)| n.to_string()).collect();
            self.broken = vec![0; self.constraint_names.len()];
        }
        for (b, (_, held)) in self.broken.iter_mut().zip(&f.constraints) {
            *b += usize::from(!held);
        }
        self.peak_loads
            .extend(f.peak_loads.iter().map(|p| p.unwrap_or(f64::NAN)));
        self.ok.push(Outcome {
            impact_velocity: f.impact_velocity,
            descent_rate: f.descent_rate,
            time_of_flight: f.time_of_flight,
            range: f.range,
            downrange: f.downrange,
            crossrange: f.crossrange,
            peak_load_factor: f.peak_load_factor,
            feasible: f.feasible,
        });
    }

    /// Peak loads of parachute `c` over the successful flights that loaded it.
    pub(super) fn loads(&self, c: usize, chutes: usize) -> impl Iterator<Item = f64> + '_ {
        self.peak_loads
            .iter()
            .skip(c)
            .step_by(chutes.max(1))
            .copied()
            .filter(|x| !x.is_nan())
    }
}
