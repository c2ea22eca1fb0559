//! `paradyn design CONFIG --optimize --dispersions FILE ...`: design under uncertainty
//! (issue 13). The search itself is `paradyn_report::study::robust`; this file reads the
//! flags and the dispersion file, runs it on `--jobs` threads with a progress bar (on a
//! terminal only), and prints or writes the result.
//!
//! Exit codes: 0 a design whose verified bound is finite; 1 the run failed or its flight
//! budget (`--max-flights`) ran out; 2 bad input; 3 no height up to the range's top meets the
//! limits with the probability asked (the result is still printed).
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::PathBuf;
use std::process::ExitCode;

use paradyn_design::quantity::{parse_quantity, parse_range};
use paradyn_design::{Constraints, DesignSection, Variable};
use paradyn_report::study::robust::study::{no_bound_words, nominal_height_words};
use paradyn_report::study::robust::{self, Progress, RobustObjective, RobustOptions, RobustResult};
use paradyn_report::table::fmt_num;
use paradyn_sim::units::Dimension;

use crate::cmd::design::{DesignCommand, ObjectiveArg};
use crate::error::{CliError, Result};
use crate::output::{self, Format, OutDir};
use crate::scenario_file::{read_text, LoadedScenario};

/// Flags of the robust optimiser (`--optimize` with `--dispersions`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct RobustArgs {
    /// Robust --optimize: the dispersions of the samples, a JSON file holding a list of
    /// dispersions (as a monte-carlo study's "dispersions"), an object with a "dispersions"
    /// field, or a batch file whose first monte-carlo study gives them.
    #[arg(long, value_name = "FILE")]
    pub dispersions: Option<PathBuf>,
    /// Robust --optimize: the probability q with which the limits must hold [default: 0.99].
    #[arg(long, value_name = "Q")]
    pub probability: Option<f64>,
    /// Robust --optimize: one-sided confidence of the bound on the q-quantile [default: 0.95].
    #[arg(long, value_name = "C")]
    pub confidence: Option<f64>,
    /// Robust --optimize: samples of the refinement and of the verification [default: 1000].
    #[arg(long, value_name = "N")]
    pub samples: Option<usize>,
    /// Robust --optimize: samples of the first, locating stage [default: 200].
    #[arg(long, value_name = "N")]
    pub search_samples: Option<usize>,
    /// Robust --optimize: threads [default: all cores]; the result does not depend on it.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

impl RobustArgs {
    /// The robust-only flags given without `--optimize --dispersions` are errors.
    pub fn check(&self, optimize: bool) -> Result<()> {
        if optimize && self.dispersions.is_some() {
            return Ok(());
        }
        let given = [
            ("--dispersions", self.dispersions.is_some()),
            ("--probability", self.probability.is_some()),
            ("--confidence", self.confidence.is_some()),
            ("--samples", self.samples.is_some()),
            ("--search-samples", self.search_samples.is_some()),
            ("--jobs", self.jobs.is_some()),
        ];
        match given.iter().find(|g| g.1) {
            Some((flag, _)) => Err(CliError::input(format!(
                "{flag} does not apply here (it is used only by the robust optimiser, --optimize --dispersions FILE)"
            ))),
            None => Ok(()),
        }
    }
}

/// The flag that sets a field the robust optimiser names in its errors.
fn flag_of(field: &str) -> String {
    match field {
        "probability" | "confidence" | "samples" | "starts" | "tolerance" | "vary" => format!("--{field}"),
        "search_samples" => "--search-samples".into(),
        "max_iters" => "--max-iters".into(),
        "refine_iters" => "refine_iters".into(),
        "max_flights" => "--max-flights".into(),
        "range" => "--altitude-range".into(),
        other => other.into(),
    }
}

fn report_err(e: paradyn_report::Error) -> CliError {
    match e {
        paradyn_report::Error::Invalid { path, message } => {
            CliError::input(format!("{}: {message}", flag_of(&path)))
        }
        e if e.is_input() => CliError::input(e.to_string()),
        e => CliError::failed(e.to_string()),
    }
}

/// Read the `--dispersions` file; errors name the file and the field path in it.
fn dispersions(path: &std::path::Path, sc: &LoadedScenario) -> Result<Vec<paradyn_report::spec::Dispersion>> {
    let text = read_text(path, "dispersion file")?;
    let v = paradyn_sim::scenario::parse_json(&text)
        .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
    robust::study::dispersions_of_file(&v, &sc.model)
        .map_err(|e| CliError::input(format!("--dispersions {}: {e}", path.display())))
}

fn options(c: &DesignCommand, sc: &LoadedScenario, section: &DesignSection) -> Result<RobustOptions> {
    let input = |e: paradyn_design::DesignError| CliError::input(e.to_string());
    let d = RobustOptions::default();
    let objective = match c.minimize {
        None | Some(ObjectiveArg::MinAltitude) => RobustObjective::MinAltitude,
        Some(ObjectiveArg::OpeningLoad) => RobustObjective::OpeningLoad,
        Some(ObjectiveArg::ImpactVelocity) => RobustObjective::ImpactVelocity,
        Some(ObjectiveArg::CanopyArea) => {
            return Err(CliError::input(
                "--minimize canopy-area is not a robust objective (min-altitude, opening-load or impact-velocity)",
            ))
        }
    };
    let range = match (c.altitude_range.as_deref(), section.altitude_range) {
        (Some(r), _) => parse_range(r, Dimension::Length, "--altitude-range").map_err(input)?,
        (None, Some(r)) => r,
        (None, None) => (
            d.range.0,
            d.range.1.min(sc.model.atmosphere().max_release_height()),
        ),
    };
    let tolerance = match c.tolerance.as_deref() {
        Some(t) => parse_quantity(t, Dimension::Length, "--tolerance").map_err(input)?,
        None => section.tolerance.unwrap_or(d.tolerance),
    };
    let r = &c.robust;
    Ok(RobustOptions {
        objective,
        probability: r.probability.unwrap_or(d.probability),
        confidence: r.confidence.unwrap_or(d.confidence),
        samples: r.samples.unwrap_or(d.samples),
        search_samples: r.search_samples.unwrap_or(d.search_samples),
        seed: c.seed.unwrap_or(d.seed),
        range,
        tolerance,
        starts: c.starts.unwrap_or(d.starts),
        max_iters: c.max_iters.unwrap_or(d.max_iters),
        max_flights: c.max_flights.map_or(d.max_flights, |n| n as u64),
        fixed_canopy_mass: c.fixed_canopy_mass,
        ..d
    })
}

/// Run the robust optimiser (the caller has checked the mode and built the constraints).
pub fn run(
    c: &DesignCommand,
    sc: &LoadedScenario,
    cons: &Constraints,
    section: &DesignSection,
    out: Option<OutDir>,
) -> Result<ExitCode> {
    let Some(file) = &c.robust.dispersions else {
        return Err(CliError::input("the robust optimiser needs --dispersions FILE"));
    };
    if c.vary.is_empty() {
        return Err(CliError::input(
            "--optimize needs at least one --vary PATH=LO..HI",
        ));
    }
    if c.robust.jobs == Some(0) {
        return Err(CliError::input("--jobs: must be at least 1"));
    }
    let vars = c
        .vary
        .iter()
        .map(|s| Variable::parse(&sc.model, s))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| CliError::input(e.to_string()))?;
    let disp = dispersions(file, sc)?;
    let o = options(c, sc, section)?;
    o.check().map_err(report_err)?;
    let problem = robust::Problem {
        model: &sc.model,
        limits: cons,
        variables: &vars,
        dispersions: &disp,
        options: &o,
    };
    let bar = progress_bar(o.max_flights);
    let progress = |p: &Progress| {
        bar.set_position(p.flights);
        bar.set_message(match p.best {
            Some(b) => format!("{}: best bound {} {}", p.stage, fmt_num(b), o.objective.unit()),
            None => p.stage.to_string(),
        });
    };
    let r = paradyn_report::with_jobs(c.robust.jobs, || robust::optimize(&problem, &progress))
        .map_err(report_err)?;
    bar.finish_and_clear();
    let r = r.map_err(report_err)?;
    let js = output::finite_json(&r, "robust optimisation result")?;
    if let Some(out) = out {
        out.write("result.json", format!("{js}\n").as_bytes())?;
        out.commit()?;
    }
    match c.format {
        Format::Json => output::print(&format!("{js}\n"))?,
        Format::Text if c.quiet => output::print(&format!("{}\n", bound_text(r.verification.optimum.bound)))?,
        Format::Text => output::print(&text(sc.model.name(), &r))?,
    }
    if r.verification.optimum.bound.is_finite() {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(CliError::Infeasible(format!(
            "infeasible: no release height up to {} m meets the limits with probability {} (exit 3)",
            fmt_num(o.range.1),
            o.probability
        )))
    }
}

fn progress_bar(max: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let pb = indicatif::ProgressBar::new(max);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{spinner} [{elapsed_precise}] {pos} flights (at most {len}) {msg}",
    ) {
        pb.set_style(style);
    }
    pb
}

fn bound_text(b: f64) -> String {
    if b.is_finite() {
        fmt_num(b)
    } else {
        "none".into()
    }
}

/// `; q-quantile estimate 197.8 m` when the estimate exists without a bound, else nothing.
fn estimate_words(e: &robust::Evaluated, u: &str) -> String {
    if e.estimate.is_finite() {
        format!("; q-quantile estimate {} {u}", fmt_num(e.estimate))
    } else {
        String::new()
    }
}

/// The text report.
fn text(name: &str, r: &RobustResult) -> String {
    let v = &r.verification;
    let u = r.unit;
    let what = match r.objective {
        RobustObjective::MinAltitude => "minimum firing height",
        RobustObjective::OpeningLoad => "largest peak opening load",
        RobustObjective::ImpactVelocity => "impact velocity",
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{name} — robust optimisation: the {what} met with probability {} ({} % confidence)",
        r.probability,
        r.confidence * 100.0
    );
    let _ = writeln!(s, "\nOptimum (start → optimum):");
    for x in &r.variables {
        let _ = writeln!(
            s,
            "  {} = {} {}  (start {}; box {}..{})",
            x.path,
            fmt_num(x.optimum),
            x.unit,
            fmt_num(x.start),
            fmt_num(x.lo),
            fmt_num(x.hi)
        );
    }
    let _ = writeln!(
        s,
        "\nVerification: {} fresh samples (seed {}, the search used seed {}):",
        v.samples, v.seed, r.options.seed
    );
    if v.optimum.bound.is_finite() {
        let _ = writeln!(
            s,
            "  q-quantile estimate {} {u}; upper {} % bound H_(r) {} {u} (r = {})",
            fmt_num(v.optimum.estimate),
            r.confidence * 100.0,
            fmt_num(v.optimum.bound),
            v.optimum.rank
        );
    } else {
        let _ = writeln!(
            s,
            "  {}{}",
            no_bound_words(&v.optimum, r),
            estimate_words(&v.optimum, u)
        );
    }
    if v.start.bound.is_finite() {
        let _ = writeln!(
            s,
            "  starting design: estimate {} {u}, bound {} {u}",
            fmt_num(v.start.estimate),
            fmt_num(v.start.bound)
        );
    } else {
        let _ = writeln!(
            s,
            "  starting design: {}{}",
            no_bound_words(&v.start, r),
            estimate_words(&v.start, u)
        );
    }
    if let (Some(h), Some(k), Some((lo, hi))) = (v.release_height, v.broken, v.wilson) {
        let _ = writeln!(
            s,
            "  released at {} m: {k} of {} samples break a limit (P = {:.4}, Wilson {:.4}..{:.4}; target ≤ {:.4})",
            fmt_num(h),
            v.samples,
            k as f64 / v.samples as f64,
            lo,
            hi,
            1.0 - r.probability
        );
    }
    if let Some(h) = v.nominal_min_height {
        let _ = writeln!(
            s,
            "  nominal (undispersed) minimum firing height of the optimum: {}",
            nominal_height_words(h, v.nominal_min_height_at_range_bottom)
        );
    }
    for (label, st) in [("search", &r.search), ("refinement", &r.refine)] {
        let _ = writeln!(
            s,
            "\n{label}: {} samples (seed {}), {} candidates, {} flights ({:.2} per sample), best bound {}",
            st.samples,
            st.seed,
            st.candidates,
            st.flights,
            st.mean_flights_per_sample,
            if st.best.bound.is_finite() {
                format!("{} {u}", fmt_num(st.best.bound))
            } else {
                format!("none ({})", no_bound_words(&st.best, r))
            }
        );
    }
    let _ = writeln!(
        s,
        "verification: {} flights ({:.2} per sample and design); whole run {} flights (at most {})",
        v.flights,
        v.optimum.flights as f64 / v.samples as f64,
        r.flights,
        r.options.max_flights
    );
    s
}
