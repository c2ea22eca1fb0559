//! `paradyn fit`: fit the filling constants A, B, C to a wind-tunnel CSV, print a table and a
//! verdict (or JSON), optionally write `fit.json`, the residuals and SVG figures into an
//! atomic output directory, and put the constants into a scenario's `filling` block.
use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use paradyn_fit::{FitResult, Record, SearchOptions};
use plotters::prelude::*;

use crate::error::{CliError, Result};
use crate::output::{self, Format, OutDir};

/// Fit filling constants A, B, C to wind-tunnel records.
///
/// The CSV has a header and one row per sample: `run, time, drag_area, velocity,
/// canopy_area` (SI; `time` since line stretch), or `force` and `dynamic_pressure` instead of
/// `drag_area`, and optionally `full_drag_area` per run.
#[derive(Debug, clap::Args)]
pub struct FitCommand {
    /// The wind-tunnel CSV.
    pub csv: PathBuf,
    /// Output on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Write fit.json, residuals.csv and SVG figures into this new (or empty) directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the fitted `filling` block into this scenario JSON (needs --parachute).
    #[arg(long, value_name = "FILE", requires = "parachute")]
    pub write_config: Option<PathBuf>,
    /// The parachute (its `name` in the scenario's `parachutes`) whose `filling` is written.
    #[arg(long, value_name = "NAME", requires = "write_config")]
    pub parachute: Option<String>,
}

/// Points of one run drawn in a figure at most (the residual CSV keeps them all).
const PLOT_POINTS: usize = 400;

pub fn run(c: &FitCommand) -> Result<ExitCode> {
    let csv_name = c.csv.display().to_string();
    let file =
        fs::File::open(&c.csv).map_err(|e| CliError::input(format!("{csv_name}: cannot open: {e}")))?;
    let record = paradyn_fit::parse_csv(std::io::BufReader::new(file))
        .map_err(|e| CliError::input(format!("{csv_name}: {e}")))?;

    // Check the scenario before fitting, so a bad --write-config fails fast and writes nothing.
    let config = match (&c.write_config, &c.parachute) {
        (Some(path), Some(name)) => {
            let text = fs::read_to_string(path)
                .map_err(|e| CliError::input(format!("{}: cannot read: {e}", path.display())))?;
            paradyn_fit::config_edit::set_filling(&text, name, 1.0, 2.0, 3.0)
                .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
            Some((path.clone(), name.clone(), text))
        }
        _ => None,
    };
    let out = c.out.as_deref().map(OutDir::create).transpose()?;

    let result = paradyn_fit::fit(&record, &SearchOptions::default())
        .map_err(|e| CliError::failed(format!("{csv_name}: fit failed: {e}")))?;
    let json = serde_json::to_string_pretty(&JsonOut {
        file: &csv_name,
        fit: &result,
    })
    .map_err(|e| CliError::failed(format!("cannot encode the result: {e}")))?;

    if let Some(out) = &out {
        out.write("fit.json", format!("{json}\n").as_bytes())?;
        out.write("residuals.csv", residuals_csv(&result, &record).as_bytes())?;
        out.write("fit-runs.svg", figure_runs(&result, &record)?.as_bytes())?;
        out.write("fit-collapse.svg", figure_collapse(&result, &record)?.as_bytes())?;
        out.write(
            "fit-residuals.svg",
            figure_residuals(&result, &record)?.as_bytes(),
        )?;
    }
    if let Some((path, name, text)) = &config {
        let edited = paradyn_fit::config_edit::set_filling(text, name, result.a, result.b, result.c)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        write_atomic(path, &edited)?;
    }
    if let Some(out) = out {
        out.commit()?;
    }
    match c.format {
        Format::Json => output::print(&format!("{json}\n"))?,
        Format::Text => output::print(&text_report(&csv_name, &result))?,
    }
    Ok(ExitCode::SUCCESS)
}

#[derive(serde::Serialize)]
struct JsonOut<'a> {
    file: &'a str,
    #[serde(flatten)]
    fit: &'a FitResult,
}

/// Temp file beside the target, then rename: the scenario is never half written.
fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let name = path
        .file_name()
        .map_or_else(|| "scenario".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    fs::write(&tmp, text).map_err(|e| CliError::failed(format!("cannot write {}: {e}", tmp.display())))?;
    fs::rename(&tmp, path).map_err(|e| {
        let _ = fs::remove_file(&tmp);
        CliError::failed(format!("cannot replace {}: {e}", path.display()))
    })
}

fn interval(ci: [f64; 2]) -> String {
    format!("[{:.4}, {:.4}]", ci[0], ci[1])
}

fn text_report(file: &str, r: &FitResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "fit of {file}: {} runs, {} samples, {} parameters",
        r.runs.len(),
        r.samples,
        r.parameters
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "constant      value     95 % interval           std. error");
    let rows = [
        ("A", r.a, r.confidence_95.a, r.standard_error[0]),
        ("B", r.b, r.confidence_95.b, r.standard_error[1]),
        ("C", r.c, r.confidence_95.c, r.standard_error[2]),
    ];
    for (n, v, ci, se) in rows {
        let _ = writeln!(s, "{n:<8} {v:>10.4}     {:<22}  {se:.4}", interval(ci));
    }
    let _ = writeln!(s);
    let _ = writeln!(s, "correlation      A        B        C");
    for (i, n) in ["A", "B", "C"].iter().enumerate() {
        let c = r.correlation[i];
        let _ = writeln!(s, "{n:<10} {:>+8.4} {:>+8.4} {:>+8.4}", c[0], c[1], c[2]);
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "run            V (m/s)  S (m²)  (CdS)0 (m²)          t_f (s)  samples  rms (m²)   R²"
    );
    for run in &r.runs {
        let d = if run.full_drag_area_fitted {
            format!("{:.4} fitted", run.full_drag_area)
        } else {
            format!("{:.4} given", run.full_drag_area)
        };
        let _ = writeln!(
            s,
            "{:<14} {:>7.2} {:>7.2}  {:<20} {:>7.4}  {:>7}  {:>8.4}  {:>7.5}",
            run.run, run.velocity, run.canopy_area, d, run.fill_time, run.samples, run.rms, run.r_squared
        );
    }
    let _ = writeln!(
        s,
        "{:<14} {:>7} {:>7}  {:<20} {:>7}  {:>7}  {:>8.4}  {:>7.5}",
        "all", "", "", "", "", r.samples, r.rms, r.r_squared
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "verdict:");
    for v in &r.verdict {
        let _ = writeln!(s, "  - {v}");
    }
    s
}

fn residuals_csv(r: &FitResult, record: &Record) -> String {
    let mut s = String::from("run,line,time_s,tau,drag_area_m2,fitted_m2,residual_m2\n");
    for row in r.residuals(record) {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            csv_field(&row.run),
            row.line,
            row.time,
            row.tau,
            row.drag_area,
            row.fitted,
            row.residual
        );
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn plot_err(e: impl std::fmt::Display) -> CliError {
    CliError::failed(format!("cannot draw figure: {e}"))
}

/// Indices of at most PLOT_POINTS evenly spread samples.
fn thin(n: usize) -> impl Iterator<Item = usize> {
    let step = n.div_ceil(PLOT_POINTS).max(1);
    (0..n).step_by(step)
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

fn figure_runs(r: &FitResult, record: &Record) -> Result<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (x0, x1) = range(record.runs.iter().flat_map(|run| run.time.iter().copied()));
        let (y0, y1) = range(record.runs.iter().flat_map(|run| run.drag_area.iter().copied()));
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "Drag area against time: data and fit (A = {:.3}, B = {:.3}, C = {:.3})",
                    r.a, r.b, r.c
                ),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("time since line stretch t (s)")
            .y_desc("drag area CdS (m²)")
            .draw()
            .map_err(plot_err)?;
        for (i, (run, fit)) in record.runs.iter().zip(&r.runs).enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(
                    thin(run.time.len())
                        .map(|k| Circle::new((run.time[k], run.drag_area[k]), 2, color.filled())),
                )
                .map_err(plot_err)?
                .label(format!("{} data ({:.0} m/s)", run.name, run.velocity))
                .legend(move |(x, y)| Circle::new((x, y), 3, color.filled()));
            let tmax = run.time.last().copied().unwrap_or(0.0);
            let rate = run.rate();
            let curve = (0..=300).map(|k| {
                let t = tmax * f64::from(k) / 300.0;
                (
                    t,
                    fit.full_drag_area * paradyn_sim::filling::s_star(r.a, r.b, t * rate / r.c),
                )
            });
            chart
                .draw_series(LineSeries::new(curve, color.stroke_width(2)))
                .map_err(plot_err)?
                .label(format!("{} fit", run.name))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(buf)
}

fn figure_collapse(r: &FitResult, record: &Record) -> Result<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 600)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let pts: Vec<Vec<(f64, f64)>> = record
            .runs
            .iter()
            .zip(&r.runs)
            .map(|(run, fit)| {
                let rate = run.rate();
                thin(run.time.len())
                    .map(|k| (run.time[k] * rate / r.c, run.drag_area[k] / fit.full_drag_area))
                    .collect()
            })
            .collect();
        let (x0, x1) = range(pts.iter().flatten().map(|p| p.0));
        let (y0, y1) = range(pts.iter().flatten().map(|p| p.1).chain([0.0, 1.0]));
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "All runs collapsed: CdS/(CdS)₀ against τ = t·V/(C√S)",
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("dimensionless time τ (–)")
            .y_desc("area ratio S* = CdS/(CdS)₀ (–)")
            .draw()
            .map_err(plot_err)?;
        for (i, (run, p)) in record.runs.iter().zip(&pts).enumerate() {
            let color = Palette99::pick(i).to_rgba();
            chart
                .draw_series(p.iter().map(|&xy| Circle::new(xy, 2, color.filled())))
                .map_err(plot_err)?
                .label(format!("{} ({:.0} m/s)", run.name, run.velocity))
                .legend(move |(x, y)| Circle::new((x, y), 3, color.filled()));
        }
        let top = x1.max(1.0);
        let curve = (0..=400).map(|k| {
            let tau = top * f64::from(k) / 400.0;
            (tau, paradyn_sim::filling::s_star(r.a, r.b, tau))
        });
        chart
            .draw_series(LineSeries::new(curve, BLACK.stroke_width(2)))
            .map_err(plot_err)?
            .label(format!("S*(τ), A = {:.3}, B = {:.3}", r.a, r.b))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(buf)
}

fn figure_residuals(r: &FitResult, record: &Record) -> Result<String> {
    let res = r.residuals(record);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let (x0, x1) = range(res.iter().map(|p| p.tau));
        let (y0, y1) = range(res.iter().map(|p| p.residual).chain([0.0]));
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("Residuals (overall rms {:.4} m², R² = {:.5})", r.rms, r.r_squared),
                ("sans-serif", 18),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0.max(0.0)..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("dimensionless time τ (–)")
            .y_desc("residual CdS − fit (m²)")
            .draw()
            .map_err(plot_err)?;
        let mut start = 0;
        for (i, run) in record.runs.iter().enumerate() {
            let color = Palette99::pick(i).to_rgba();
            let n = run.time.len();
            let rows = &res[start..start + n];
            start += n;
            chart
                .draw_series(thin(n).map(|k| Circle::new((rows[k].tau, rows[k].residual), 2, color.filled())))
                .map_err(plot_err)?
                .label(run.name.clone())
                .legend(move |(x, y)| Circle::new((x, y), 3, color.filled()));
        }
        chart
            .draw_series(LineSeries::new([(x0.max(0.0), 0.0), (x1, 0.0)], BLACK))
            .map_err(plot_err)?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(buf)
}
