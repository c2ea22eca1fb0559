//! The samples table: one row per sample — its drawn values, its outcome, its own minimum
//! height and its error. Library callers get it as a [`Table`] of cells; under a
//! [`TableSink`] (the batch) each chunk's rows are written as CSV text as the chunk comes in
//! and only their number is kept, so a study's memory does not grow with its rows (the CSV
//! text is the same bytes [`Table::to_csv`] writes).
use rayon::prelude::*;

use super::csv_row::{push_f64, push_text};
use super::record::Sample;
use crate::spec::MonteCarloSpec;
use crate::study::{failed_cells, outcome_cells, outcome_columns, TableSink, TableStream};
use crate::table::{Cell, Table, MAX_INLINE_ROWS};

/// Samples whose CSV text one task formats (the rows of a chunk are formatted in parallel).
const ROWS_PER_TASK: usize = 64;
/// Room reserved per row of CSV text (the review's rows take up to about 390 bytes).
const ROW_BYTES: usize = 400;
/// Bytes of CSV text gathered before they are handed to the stream.
const PIECE: usize = 1 << 20;

/// The samples table's name and title.
fn name(study: &str) -> String {
    format!("{study}-samples")
}
const TITLE: &str = "Every sample (dispersed values in SI)";

/// The column names: `sample`, each dispersion's path, the outcome columns, `min_height_m`
/// when the study asks for minimum heights, `error`.
fn columns(spec: &MonteCarloSpec, chutes: &[String]) -> Vec<String> {
    let mut names: Vec<String> = vec!["sample".into()];
    names.extend(spec.dispersions.iter().map(|d| d.path.clone()));
    names.extend(outcome_columns(chutes));
    if spec.min_height.is_some() {
        names.push("min_height_m".into());
    }
    names.push("error".into());
    names
}

/// The row of sample `i`.
fn row(i: usize, s: &Sample, chutes: usize) -> Vec<Cell> {
    let mut row: Vec<Cell> = vec![i.into()];
    row.extend(s.values.iter().map(|v| Cell::from(*v)));
    let mut err = Cell::Empty;
    match &s.flight {
        Ok(f) => row.extend(outcome_cells(f)),
        Err(e) => {
            row.extend(failed_cells(chutes));
            err = e.as_str().into();
        }
    }
    if let Some(h) = &s.min_height {
        row.push(h.as_ref().ok().copied().filter(|h| h.is_finite()).into());
    }
    row.push(err);
    row
}

/// Append the CSV record of sample `i` to `out`: the bytes [`csv_text`] writes for
/// [`row`]`(i, s, chutes)`, without its cells (numbers in one reused buffer, no `String`
/// per cell).
fn push_row(out: &mut Vec<u8>, i: usize, s: &Sample, chutes: usize) {
    // Empty cells are empty fields: only the commas.
    let num = |out: &mut Vec<u8>, x: f64| {
        if x.is_finite() {
            push_f64(out, x);
        }
    };
    num(out, i as f64);
    for v in &s.values {
        out.push(b',');
        num(out, *v);
    }
    out.push(b',');
    match &s.flight {
        Ok(f) => {
            out.extend_from_slice(b"ok");
            for x in [f.impact_velocity, f.descent_rate, f.time_of_flight, f.range] {
                out.push(b',');
                num(out, x);
            }
            for p in &f.peak_loads {
                out.push(b',');
                num(out, p.unwrap_or(f64::NAN));
            }
            out.push(b',');
            num(out, f.peak_load_factor);
            out.extend_from_slice(if f.feasible { b",yes" } else { b",no" });
        }
        Err(_) => {
            out.extend_from_slice(b"failed");
            // The other outcome columns: four numbers, a load per parachute, the load
            // factor and the verdict.
            out.resize(out.len() + 4 + chutes + 2, b',');
        }
    }
    if let Some(h) = &s.min_height {
        out.push(b',');
        num(out, h.as_ref().ok().copied().unwrap_or(f64::NAN));
    }
    out.push(b',');
    if let Err(e) = &s.flight {
        push_text(out, e);
    }
    out.push(b'\n');
}

/// The CSV records of `rows` (no header).
fn csv_text(rows: &[Vec<Cell>]) -> Vec<u8> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        // Writing into a Vec cannot fail (as in `Table::to_csv`).
        let _ = w.write_record(r.iter().map(Cell::csv));
    }
    w.into_inner().unwrap_or_default()
}

/// Where the rows go: kept as cells, or streamed as CSV text (the first few rows kept as
/// cells too, for a table short enough to show inline).
enum Rows<'a> {
    Cells(Vec<Vec<Cell>>),
    Stream {
        out: Box<dyn TableStream + 'a>,
        text: Vec<u8>,
        rows: usize,
        head: Vec<Vec<Cell>>,
    },
}

/// The samples table as the samples come in, chunk by chunk, in order.
pub(super) struct SamplesTable<'a> {
    name: String,
    columns: Vec<String>,
    chutes: usize,
    rows: Rows<'a>,
}

impl<'a> SamplesTable<'a> {
    /// The table of study `study`, streamed to `sink` when there is one.
    pub(super) fn new(
        study: &str,
        spec: &MonteCarloSpec,
        chutes: &[String],
        sink: Option<&'a dyn TableSink>,
    ) -> Self {
        let (name, columns) = (name(study), columns(spec, chutes));
        let rows = match sink {
            None => Rows::Cells(Vec::with_capacity(spec.samples)),
            Some(sink) => {
                let mut out = sink.open(study, &name);
                out.append(&csv_text(&[columns
                    .iter()
                    .map(|c| Cell::Text(c.clone()))
                    .collect()]));
                Rows::Stream {
                    out,
                    text: Vec::new(),
                    rows: 0,
                    head: Vec::new(),
                }
            }
        };
        Self {
            name,
            columns,
            chutes: chutes.len(),
            rows,
        }
    }

    /// Add the rows of `samples`, the samples `first..` of the study.
    pub(super) fn push(&mut self, first: usize, samples: &[Sample]) {
        let chutes = self.chutes;
        let cells = |(j, s): (usize, &Sample)| row(first + j, s, chutes);
        match &mut self.rows {
            Rows::Cells(rows) => rows.extend(samples.iter().enumerate().map(cells)),
            Rows::Stream {
                out,
                text,
                rows,
                head,
            } => {
                let pieces: Vec<Vec<u8>> = samples
                    .par_chunks(ROWS_PER_TASK)
                    .enumerate()
                    .map(|(t, c)| {
                        let mut piece = Vec::with_capacity(c.len() * ROW_BYTES);
                        for (j, s) in c.iter().enumerate() {
                            push_row(&mut piece, first + t * ROWS_PER_TASK + j, s, chutes);
                        }
                        piece
                    })
                    .collect();
                pieces.iter().for_each(|p| text.extend_from_slice(p));
                let room = (MAX_INLINE_ROWS + 1)
                    .saturating_sub(head.len())
                    .min(samples.len());
                head.extend(samples[..room].iter().enumerate().map(cells));
                *rows += samples.len();
                if text.len() >= PIECE {
                    out.append(text);
                    text.clear();
                }
            }
        }
    }

    /// The finished table (rows not kept when they were streamed and too many to show
    /// inline) and the stream to finish once the study has succeeded.
    pub(super) fn finish(self) -> (Table, Option<Box<dyn TableStream + 'a>>) {
        let (rows, streamed, out) = match self.rows {
            Rows::Cells(rows) => (rows, None, None),
            Rows::Stream {
                mut out,
                text,
                rows,
                head,
            } => {
                out.append(&text);
                let kept = if rows <= MAX_INLINE_ROWS { head } else { Vec::new() };
                (kept, Some(rows), Some(out))
            }
        };
        let table = Table {
            name: self.name,
            title: TITLE.into(),
            columns: self.columns,
            rows,
            note: None,
            streamed,
        };
        (table, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::Flown;
    use rand::{RngExt, SeedableRng};

    /// A number as the samples produce them, now and then not finite (an empty cell).
    fn number(rng: &mut impl rand::Rng) -> f64 {
        match rng.random_range(0..20) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -0.0,
            3 => f64::from(rng.random_range(0..100_000u32)),
            _ => f64::from_bits(rng.random::<u64>()),
        }
    }

    fn sample(rng: &mut impl rand::Rng, dispersions: usize, chutes: usize) -> Sample {
        let messages = [
            "the flight failed: t = 1.5 s",
            "store.mass = -1: must be positive, \"kg\"",
            "a\nb",
            "",
        ];
        let flight = if rng.random_range(0..4) == 0 {
            Err(messages[rng.random_range(0..messages.len())].to_string())
        } else {
            Ok(Flown {
                impact_velocity: number(rng),
                descent_rate: number(rng),
                time_of_flight: number(rng),
                range: number(rng),
                downrange: number(rng),
                crossrange: number(rng),
                horizontal_velocity: number(rng),
                peak_loads: (0..chutes)
                    .map(|_| (rng.random_range(0..3) > 0).then(|| number(rng)))
                    .collect(),
                peak_load_factor: number(rng),
                feasible: rng.random(),
                constraints: Vec::new(),
            })
        };
        let min_height = match rng.random_range(0..4) {
            0 => None,
            1 => Some(Err(messages[1].to_string())),
            _ => Some(Ok(number(rng))),
        };
        Sample {
            values: (0..dispersions).map(|_| number(rng)).collect(),
            flight,
            min_height,
        }
    }

    /// The streamed record of a sample is byte for byte the CSV writer's text of its cells
    /// (numbers of every kind, failed flights, error messages that need quoting, with and
    /// without minimum heights).
    #[test]
    fn streamed_rows_are_the_csv_of_the_rows_cells() {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(12);
        for (dispersions, chutes) in [(0, 0), (1, 1), (11, 2), (3, 4)] {
            for k in 0..2000 {
                let s = sample(&mut rng, dispersions, chutes);
                let i = [k, 1 << 40, usize::MAX][k % 3];
                let mut text = Vec::new();
                push_row(&mut text, i, &s, chutes);
                let want = csv_text(&[row(i, &s, chutes)]);
                assert_eq!(
                    String::from_utf8_lossy(&text),
                    String::from_utf8_lossy(&want),
                    "{s:?}"
                );
            }
        }
    }
}
