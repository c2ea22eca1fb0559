//! `paradyn design`: the minimum firing height, the latest opening of an event, the
//! optimiser and sensitivities, on one scenario. Physics and searches live in paradyn-design;
//! this file reads flags, merges them with the scenario's `design` section (flags win),
//! prints text or JSON and writes the optional output directory.
//!
//! Exit codes: 0 a feasible answer; 1 a flight or the optimiser failed; 2 bad input (unknown
//! path, bad range, unknown parachute or event); 3 no feasible design in the searched range
//! (the result is still printed and written, then the command exits 3).
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::ArgGroup;
use paradyn_design::quantity::{parse_quantity, parse_range};
use paradyn_design::{
    ConstraintValue, Constraints, DesignError, DesignOption, DesignSection, Evaluation, ImpactVelocityKind,
    LatestOpeningOptions, MinAltitudeOptions, Objective, OpeningLoadLimit, OptimizeOptions, OptimizeResult,
    ScanOptions, SearchReport, SensitivityOptions, Variable,
};
use paradyn_report::table::fmt_num;
use paradyn_sim::units::Dimension;

use crate::cmd::simulate::text_summary;
use crate::error::{CliError, Result};
use crate::output::{self, Format, OutDir};
use crate::scenario_file::{cli_quantity, load, LoadedScenario};

/// Design the sequence: minimum firing height, latest opening, optimisation, sensitivities.
///
/// Constraints come from the flags or from the scenario's optional "design" section (flags
/// win): --max-impact-velocity, --max-opening-load NAME=Q (repeatable), --max-load-factor,
/// --min-full-open-height; by default also that every deployment of the sequence fires and
/// starts filling before impact, and that every canopy deployed and not released before
/// impact is fully open before impact (--allow-partial-open lifts that).
/// Exit codes: 0 feasible answer, 1 failed computation, 2 bad input, 3 no feasible design
/// (the result is still printed).
#[derive(Debug, clap::Args)]
#[command(group(ArgGroup::new("mode").required(true).args(["min_altitude", "latest_opening", "optimize", "sensitivity"])))]
pub struct DesignCommand {
    /// The scenario (JSON).
    pub config: PathBuf,
    /// Override a scenario value by dotted path, as for simulate: --set "parachutes.drag.area=50 m2".
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,

    /// Find the lowest release altitude at which every constraint holds.
    #[arg(long)]
    pub min_altitude: bool,
    /// Find the latest trigger time (or delay; for a height trigger the lowest height) of EVENT
    /// at which the constraints hold at the scenario's altitude.
    #[arg(long, value_name = "EVENT")]
    pub latest_opening: Option<String>,
    /// Optimise the --vary variables for --minimize with argmin (multi-start Nelder–Mead).
    #[arg(long)]
    pub optimize: bool,
    /// Central-difference derivatives of the minimum firing height, impact velocity and
    /// largest peak opening load with respect to PATH. One path per flag; repeat the flag for
    /// more: --sensitivity parachutes.drag.area --sensitivity store.mass.
    #[arg(long, value_name = "PATH", num_args = 1, action = clap::ArgAction::Append)]
    pub sensitivity: Vec<String>,
    /// Release altitude above ground, e.g. "400 m", as simulate --altitude: for
    /// --latest-opening, --optimize and --sensitivity (--min-altitude searches the release
    /// height itself: use --altitude-range).
    #[arg(long, value_name = "HEIGHT")]
    pub altitude: Option<String>,
    /// Text output: also the constraints at the scenario's value, the feasibility changes, the
    /// scan, the optimiser's starts and the full flight at the answer.
    #[arg(long, short = 'v', conflicts_with = "quiet")]
    pub verbose: bool,
    /// Text output: only the answer, on one line (for scripts; one line per path for
    /// --sensitivity).
    #[arg(long, short = 'q')]
    pub quiet: bool,

    /// Largest impact velocity, e.g. "7 m/s" (kind: --impact-velocity).
    #[arg(long, value_name = "SPEED")]
    pub max_impact_velocity: Option<String>,
    /// Which impact velocity is limited [default: ground, the ground-relative speed; or the
    /// scenario's design.impact_velocity].
    #[arg(long, value_enum, value_name = "KIND")]
    pub impact_velocity: Option<ImpactKind>,
    /// Largest peak opening load of a parachute, e.g. "drag=45 kN" (repeatable).
    #[arg(long, value_name = "NAME=FORCE")]
    pub max_opening_load: Vec<String>,
    /// Largest peak load factor |a − g|/g, in g, e.g. 60.
    #[arg(long, value_name = "G")]
    pub max_load_factor: Option<f64>,
    /// Least height above ground at which every canopy deployed and not released before
    /// impact must be fully open, e.g. "50 m" [default: 0 m, or the scenario's
    /// design.min_full_open_height].
    #[arg(long, value_name = "HEIGHT")]
    pub min_full_open_height: Option<String>,
    /// Accept designs in which a canopy is still filling at impact (turns off the default
    /// constraint that every canopy deployed and not released before impact is fully open).
    #[arg(long)]
    pub allow_partial_open: bool,

    /// Release altitudes searched by --min-altitude [default: 10 m..5000 m].
    #[arg(long, value_name = "LO..HI")]
    pub altitude_range: Option<String>,
    /// Values searched by --latest-opening, in the trigger's unit, e.g. "0 s..20 s" [default:
    /// 0 s up to the impact time of the flight in which the event never fires; for a height
    /// trigger the tolerance up to the release altitude].
    #[arg(long, value_name = "LO..HI")]
    pub range: Option<String>,
    /// Bisection tolerance [default: 1 cm for heights, 1 ms for times].
    #[arg(long, value_name = "Q")]
    pub tolerance: Option<String>,
    /// Evenly spaced starting points of the adaptive scan, 2 to --max-flights [default: 51].
    #[arg(long, value_name = "N")]
    pub scan_points: Option<usize>,
    /// Smallest interval the adaptive scan refines to [default: 0.25 m for heights, 5 ms for times].
    #[arg(long, value_name = "Q")]
    pub scan_resolution: Option<String>,
    /// Most flights of one search, 1 to 100000000 [default: 20000].
    #[arg(long, value_name = "N")]
    pub max_flights: Option<usize>,

    /// Objective of --optimize.
    #[arg(long, value_enum, value_name = "OBJECTIVE")]
    pub minimize: Option<ObjectiveArg>,
    /// A variable of --optimize: PATH=LO..HI, e.g. "parachutes.drag.area=30 m2..80 m2" (repeatable).
    #[arg(long = "vary", value_name = "PATH=LO..HI")]
    pub vary: Vec<String>,
    /// Keep canopy masses when their areas vary (default: the mass scales with the area).
    #[arg(long)]
    pub fixed_canopy_mass: bool,
    /// Nelder–Mead starts (1 to 1000): the scenario's design, then Halton points [default: 6].
    #[arg(long, value_name = "N")]
    pub starts: Option<usize>,
    /// Nelder–Mead iterations per start (1 to 1000000) [default: 150].
    #[arg(long, value_name = "N")]
    pub max_iters: Option<u64>,
    /// Offset into the Halton sequence of starts [default: 0].
    #[arg(long, value_name = "N")]
    pub seed: Option<u64>,
    /// Relative central-difference step of --sensitivity (an absolute step in SI when the
    /// value is 0) [default: 0.01].
    #[arg(long, value_name = "STEP")]
    pub sensitivity_step: Option<f64>,

    /// Write result.json and scan.csv (searches) or trace.csv (optimiser) into this new or
    /// empty directory (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Output on stdout.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,

    #[command(flatten)]
    pub robust: crate::cmd::design_robust::RobustArgs,
}

/// Which impact velocity is limited.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImpactKind {
    /// Ground-relative speed |v| (includes drift with the wind).
    Ground,
    /// Vertical component (rate of descent).
    Vertical,
}

/// Objectives of --optimize.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectiveArg {
    /// The minimum firing height of the design (an inner search per candidate).
    MinAltitude,
    /// The sum of the varied canopy areas.
    CanopyArea,
    /// The impact velocity at the scenario's altitude.
    ImpactVelocity,
    /// The largest peak opening load at the scenario's altitude.
    OpeningLoad,
}

/// The flag that sets a field the designer names in its errors (`scan.points`, `starts`).
fn flag_of(field: &str) -> Option<String> {
    let flag = match field {
        "scan.points" => "--scan-points",
        "scan.max_flights" => "--max-flights",
        "scan.resolution" => "--scan-resolution",
        "starts" => "--starts",
        "max_iters" => "--max-iters",
        "relative_step" => "--sensitivity-step",
        "tolerance" => "--tolerance",
        "range" => "--altitude-range or --range",
        "max_impact_velocity" => "--max-impact-velocity",
        "max_load_factor" => "--max-load-factor",
        "min_full_open_height" => "--min-full-open-height",
        "require_full_open" => "--allow-partial-open",
        _ => {
            return field
                .strip_prefix("max_opening_load.")
                .map(|name| format!("--max-opening-load {name}"))
        }
    };
    Some(flag.to_string())
}

/// The flag that sets an option the designer names in its errors.
fn flag_of_option(option: &DesignOption) -> String {
    let flag = match option {
        DesignOption::Vary { path: Some(p), .. } => return format!("--vary {p}"),
        DesignOption::Vary { path: None, .. } => "--vary",
        DesignOption::Minimize => "--minimize",
        DesignOption::Starts => "--starts",
        DesignOption::MaxIters => "--max-iters",
        DesignOption::Event => "--latest-opening",
        DesignOption::RelativeStep => "--sensitivity-step",
        DesignOption::Range => "--altitude-range or --range",
        DesignOption::Tolerance => "--tolerance",
        DesignOption::ScanPoints => "--scan-points",
        DesignOption::ScanResolution => "--scan-resolution",
        DesignOption::MaxFlights => "--max-flights",
        other => return other.to_string(),
    };
    flag.to_string()
}

/// A designer input error with its field named by the flag that sets it.
fn with_flag(e: DesignError) -> DesignError {
    match e {
        DesignError::Invalid { path, message } => match flag_of(&path) {
            Some(flag) => DesignError::Invalid { path: flag, message },
            None => DesignError::Invalid { path, message },
        },
        DesignError::Option { ref option, .. } => DesignError::Invalid {
            path: flag_of_option(option),
            message: e.reason(),
        },
        other => other,
    }
}

fn lib_err(path: &std::path::Path, e: DesignError) -> CliError {
    if e.is_input() {
        CliError::input(format!("{}: {}", path.display(), with_flag(e)))
    } else {
        CliError::failed(format!("{}: {e}", path.display()))
    }
}

/// The designer's default release-height range (10 m..5000 m) clipped to the heights the
/// atmosphere model covers: with high ground the ISA's 20 km top is less than 5 km above it.
fn default_altitude_range(model: &paradyn_sim::Model, (lo, hi): (f64, f64)) -> (f64, f64) {
    let hi = hi.min(model.atmosphere().max_release_height());
    (lo.min(0.5 * hi), hi)
}

fn json<T: serde::Serialize>(v: &T) -> Result<String> {
    crate::output::finite_json(v, "design result")
}

/// The result's JSON when it is printed (`--format json`) or written (`--out`), else empty,
/// and for the text output the text `text` makes. The check that every value is finite (made
/// for the text alone too: the JSON would have made it), the JSON and the text are made side
/// by side on the pool, idle once the search is done: they are most of the work after a
/// search's flights (the main job's check 0.21 M instructions, its text 0.16 M). A
/// non-finite value fails as [`crate::output::finite_json`] does, whatever else was made.
fn json_and_text<T: serde::Serialize + Sync>(
    v: &T,
    format: Format,
    out: Option<&OutDir>,
    text: impl FnOnce() -> String + Send,
) -> Result<(String, Option<String>)> {
    let serialise = format == Format::Json || out.is_some();
    let what = "design result";
    let ((checked, js), text) = rayon::join(
        || {
            rayon::join(
                || crate::output::check_finite(v, what),
                || serialise.then(|| serde_json::to_string_pretty(v)),
            )
        },
        || (format == Format::Text).then(text),
    );
    checked?;
    let js = js
        .transpose()
        .map_err(|e| CliError::failed(format!("{what}: {e}")))?
        .unwrap_or_default();
    Ok((js, text))
}

/// The chosen mode's flag.
fn mode(c: &DesignCommand) -> &'static str {
    if c.min_altitude {
        "--min-altitude"
    } else if c.latest_opening.is_some() {
        "--latest-opening"
    } else if c.optimize {
        "--optimize"
    } else {
        "--sensitivity"
    }
}

/// A flag given for a mode that does not use it is an input error, never ignored.
fn check_mode_flags(c: &DesignCommand) -> Result<()> {
    const SEARCHES: &[&str] = &["--min-altitude", "--latest-opening"];
    const OPT: &[&str] = &["--optimize"];
    let flags: [(&str, bool, &[&str]); 14] = [
        (
            "--altitude",
            c.altitude.is_some(),
            &["--latest-opening", "--optimize", "--sensitivity"],
        ),
        (
            "--altitude-range",
            c.altitude_range.is_some(),
            &["--min-altitude", "--optimize", "--sensitivity"],
        ),
        ("--range", c.range.is_some(), &["--latest-opening"]),
        (
            "--tolerance",
            c.tolerance.is_some(),
            &["--min-altitude", "--latest-opening", "--optimize"],
        ),
        ("--scan-points", c.scan_points.is_some(), SEARCHES),
        ("--scan-resolution", c.scan_resolution.is_some(), SEARCHES),
        (
            "--max-flights",
            c.max_flights.is_some() && c.robust.dispersions.is_none(),
            SEARCHES,
        ),
        ("--minimize", c.minimize.is_some(), OPT),
        ("--vary", !c.vary.is_empty(), OPT),
        ("--fixed-canopy-mass", c.fixed_canopy_mass, OPT),
        ("--starts", c.starts.is_some(), OPT),
        ("--max-iters", c.max_iters.is_some(), OPT),
        ("--seed", c.seed.is_some(), OPT),
        (
            "--sensitivity-step",
            c.sensitivity_step.is_some(),
            &["--sensitivity"],
        ),
    ];
    let m = mode(c);
    for (flag, given, modes) in flags {
        if given && !modes.contains(&m) {
            return Err(CliError::input(format!(
                "{flag} does not apply to {m} (it is used only by {})",
                modes.join(", ")
            )));
        }
    }
    if c.format == Format::Json {
        for (flag, given) in [("--verbose", c.verbose), ("--quiet", c.quiet)] {
            if given {
                return Err(CliError::input(format!(
                    "{flag} applies to the text output only, not to --format json (which is always complete)"
                )));
            }
        }
    }
    Ok(())
}

/// How much text to print.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Detail {
    Quiet,
    Normal,
    Verbose,
}

impl DesignCommand {
    fn detail(&self) -> Detail {
        if self.quiet {
            Detail::Quiet
        } else if self.verbose {
            Detail::Verbose
        } else {
            Detail::Normal
        }
    }
}

/// Everything a mode needs, read and checked before any flight: the scenario (with `--set`
/// and `--altitude`), its `design` section, the merged constraints and the output directory.
struct Prepared {
    sc: LoadedScenario,
    section: DesignSection,
    cons: Constraints,
    out: Option<OutDir>,
    detail: Detail,
}

impl Prepared {
    /// What a mode keeps once its options are read: the scenario, the constraints, the
    /// output directory and the detail of the text.
    fn into_parts(self) -> (LoadedScenario, Constraints, Option<OutDir>, Detail) {
        (self.sc, self.cons, self.out, self.detail)
    }
}

pub fn run(c: &DesignCommand) -> Result<ExitCode> {
    start();
    check_mode_flags(c)?;
    c.robust.check(c.optimize)?;
    let p = prepare(c)?;
    if c.optimize && c.robust.dispersions.is_some() {
        crate::cmd::design_robust::run(c, &p.sc, &p.cons, &p.section, p.out)
    } else if c.min_altitude {
        run_min_altitude(c, p)
    } else if let Some(event) = &c.latest_opening {
        run_latest_opening(c, p, event)
    } else if c.optimize {
        run_optimize(c, p)
    } else {
        run_sensitivity(c, p)
    }
}

/// Start the searches' thread pool and build the atmosphere's pressure table on it
/// ([`paradyn_design::warm_up`]), once per process: `main` calls this before it parses the
/// arguments when the subcommand is `design`, so that the table (0.59 M instructions) is
/// built while clap and the scenario file are read instead of holding up the first flight;
/// [`run`] calls it again (a no-op then).
///
/// The pool is rayon's global pool (one thread per core, or `RAYON_NUM_THREADS`) with this
/// thread as one of its threads: a round of a search then runs on this thread and one thread
/// fewer is started, instead of this thread handing every round to the pool and sleeping
/// until it is done (a wake-up and a sleep per round, a dozen rounds in the main job). The
/// results do not depend on the threads.
pub fn start() {
    static START: std::sync::Once = std::sync::Once::new();
    START.call_once(|| {
        // Fails only when the pool already runs (nothing in this process starts it before
        // this) or cannot start its threads; its threads, or rayon's own error, then serve.
        let _ = rayon::ThreadPoolBuilder::new()
            .use_current_thread()
            .build_global();
        paradyn_design::warm_up();
    });
}

fn input(e: DesignError) -> CliError {
    CliError::input(e.to_string())
}

/// Load the scenario, merge the constraints (flags win over the `design` section) and
/// create the output directory, all before the computation.
fn prepare(c: &DesignCommand) -> Result<Prepared> {
    let mut sc = load(&c.config, &c.set)?;
    if let Some(a) = &c.altitude {
        let h = cli_quantity("--altitude", a, Dimension::Length)?;
        sc.model
            .set(paradyn_sim::Param::RELEASE_ALTITUDE, h)
            .map_err(|e| CliError::input(format!("--altitude: {e}")))?;
    }
    let path = sc.path.clone();
    let section = match sc.doc.get("design") {
        Some(v) if !v.is_null() => DesignSection::from_value(v, &sc.model).map_err(|e| lib_err(&path, e))?,
        _ => DesignSection::default(),
    };
    let cons = constraints(c, &section, &sc)?;
    let out = match &c.out {
        Some(dir) => Some(OutDir::create(dir)?),
        None => None,
    };
    Ok(Prepared {
        sc,
        section,
        cons,
        out,
        detail: c.detail(),
    })
}

/// The constraints of the `design` section with the flags applied over them, checked.
fn constraints(c: &DesignCommand, section: &DesignSection, sc: &LoadedScenario) -> Result<Constraints> {
    let mut cons = section.constraints();
    if let Some(v) = &c.max_impact_velocity {
        cons.max_impact_velocity =
            Some(parse_quantity(v, Dimension::Velocity, "--max-impact-velocity").map_err(input)?);
    }
    if let Some(k) = c.impact_velocity {
        cons.impact_velocity = match k {
            ImpactKind::Ground => ImpactVelocityKind::Ground,
            ImpactKind::Vertical => ImpactVelocityKind::Vertical,
        };
    }
    for spec in &c.max_opening_load {
        let Some((name, q)) = spec.split_once('=') else {
            return Err(CliError::input(format!(
                "--max-opening-load {spec:?}: expected NAME=FORCE, e.g. drag=45 kN"
            )));
        };
        let name = name.trim().to_string();
        let limit =
            parse_quantity(q, Dimension::Force, &format!("--max-opening-load {name}")).map_err(input)?;
        cons.max_opening_load.retain(|l| l.parachute != name);
        cons.max_opening_load.push(OpeningLoadLimit {
            parachute: name,
            limit,
        });
    }
    if let Some(n) = c.max_load_factor {
        cons.max_load_factor = Some(n);
    }
    if let Some(h) = &c.min_full_open_height {
        cons.min_full_open_height =
            parse_quantity(h, Dimension::Length, "--min-full-open-height").map_err(input)?;
    }
    if c.allow_partial_open {
        cons.require_full_open = false;
    }
    cons.check(&sc.model).map_err(|e| lib_err(&sc.path, e))?;
    Ok(cons)
}

/// The release-height range of a search: `--altitude-range`, else the section's, else
/// `default` clipped to the atmosphere ([`default_altitude_range`]).
fn altitude_range(c: &DesignCommand, p: &Prepared, default: (f64, f64)) -> Result<(f64, f64)> {
    if let Some(r) = c.altitude_range.as_deref() {
        parse_range(r, Dimension::Length, "--altitude-range").map_err(input)
    } else if let Some(r) = p.section.altitude_range {
        Ok(r)
    } else {
        Ok(default_altitude_range(&p.sc.model, default))
    }
}

/// The bisection tolerance of a release-height search: `--tolerance`, else the section's.
fn height_tolerance(c: &DesignCommand, p: &Prepared) -> Result<Option<f64>> {
    let flag = c
        .tolerance
        .as_deref()
        .map(|t| parse_quantity(t, Dimension::Length, "--tolerance").map_err(input))
        .transpose()?;
    Ok(flag.or(p.section.tolerance))
}

/// `result.json` plus one more file (`scan.csv`, `trace.csv`) into the output directory.
fn write_out(out: Option<OutDir>, js: &str, extra: Option<(&str, String)>) -> Result<()> {
    if let Some(out) = out {
        out.write("result.json", format!("{js}\n").as_bytes())?;
        if let Some((name, text)) = extra {
            out.write(name, text.as_bytes())?;
        }
        out.commit()?;
    }
    Ok(())
}

/// The result on stdout: its JSON, or the text `text` makes.
fn print_result(format: Format, js: &str, text: impl FnOnce() -> String) -> Result<()> {
    match format {
        Format::Json => output::print(&format!("{js}\n")),
        Format::Text => output::print(&text()),
    }
}

/// The result on stdout: its JSON, or the text [`json_and_text`] made.
fn print_made(format: Format, js: &str, text: Option<String>) -> Result<()> {
    print_result(format, js, || text.unwrap_or_default())
}

fn run_min_altitude(c: &DesignCommand, p: Prepared) -> Result<ExitCode> {
    let mut o = MinAltitudeOptions::default();
    o.range = altitude_range(c, &p, o.range)?;
    if let Some(t) = height_tolerance(c, &p)? {
        o.tolerance = t;
    }
    apply_scan(&mut o.scan, c, Dimension::Length)?;
    let (sc, cons, out, detail) = p.into_parts();
    let r = paradyn_design::min_altitude(&sc.model, &cons, &o).map_err(|e| lib_err(&sc.path, e))?;
    let (js, text) = json_and_text(&r, c.format, out.as_ref(), || {
        search_text(
            &format!("{} — minimum release altitude", sc.model.name()),
            ("minimum altitude", r.min_altitude),
            &r.search,
            (&cons, &sc.model, detail),
        )
    })?;
    // scan.csv is built only for an output directory (it is most of the work after the search).
    let csv = out.as_ref().map(|_| ("scan.csv", scan_csv(&r.search, &sc.model)));
    write_out(out, &js, csv)?;
    print_made(c.format, &js, text)?;
    finish(
        r.min_altitude.is_some(),
        "no release altitude in the range satisfies the constraints",
    )
}

fn run_latest_opening(c: &DesignCommand, p: Prepared, event: &str) -> Result<ExitCode> {
    let (sc, cons, out, detail) = p.into_parts();
    let e = sc.model.event_index(event).ok_or_else(|| {
        let names: Vec<&str> = sc.model.events().iter().map(|e| e.name.as_str()).collect();
        CliError::input(format!(
            "--latest-opening: no event named {event:?} (events: {})",
            names.join(", ")
        ))
    })?;
    let dim = match sc.model.events()[e].trigger {
        paradyn_sim::model::Trigger::HeightBelow(_) => Dimension::Length,
        _ => Dimension::Time,
    };
    let mut o = LatestOpeningOptions {
        range: None,
        tolerance: None,
        scan: None,
    };
    if let Some(r) = c.range.as_deref() {
        o.range = Some(parse_range(r, dim, "--range").map_err(input)?);
    }
    if let Some(t) = c.tolerance.as_deref() {
        o.tolerance = Some(parse_quantity(t, dim, "--tolerance").map_err(input)?);
    }
    let mut scan = if dim == Dimension::Length {
        ScanOptions::for_height()
    } else {
        ScanOptions::for_time()
    };
    apply_scan(&mut scan, c, dim)?;
    o.scan = Some(scan);
    let r = paradyn_design::latest_opening(&sc.model, event, &cons, &o).map_err(|e| lib_err(&sc.path, e))?;
    let what = if dim == Dimension::Length {
        format!("lowest trigger height of {event}")
    } else {
        format!("latest {} of {event}", r.trigger)
    };
    let (js, text) = json_and_text(&r, c.format, out.as_ref(), || {
        search_text(
            &format!(
                "{} — latest opening of {event} at {:.2} m",
                sc.model.name(),
                sc.model.release().altitude
            ),
            (&what, r.latest),
            &r.search,
            (&cons, &sc.model, detail),
        )
    })?;
    // scan.csv is built only for an output directory (it is most of the work after the search).
    let csv = out.as_ref().map(|_| ("scan.csv", scan_csv(&r.search, &sc.model)));
    write_out(out, &js, csv)?;
    print_made(c.format, &js, text)?;
    finish(
        r.latest.is_some(),
        "no value of the trigger in the range satisfies the constraints",
    )
}

fn run_optimize(c: &DesignCommand, p: Prepared) -> Result<ExitCode> {
    let Some(objective) = c.minimize else {
        return Err(CliError::input(
            "--optimize needs --minimize min-altitude|canopy-area|impact-velocity|opening-load",
        ));
    };
    if c.vary.is_empty() {
        return Err(CliError::input(
            "--optimize needs at least one --vary PATH=LO..HI",
        ));
    }
    let vars = c
        .vary
        .iter()
        .map(|s| Variable::parse(&p.sc.model, s))
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| input(with_flag(e)))?;
    let objective = match objective {
        ObjectiveArg::MinAltitude => Objective::MinAltitude,
        ObjectiveArg::CanopyArea => Objective::CanopyArea,
        ObjectiveArg::ImpactVelocity => Objective::ImpactVelocity,
        ObjectiveArg::OpeningLoad => Objective::OpeningLoad,
    };
    let d = OptimizeOptions::default();
    let mut o = OptimizeOptions {
        starts: c.starts.unwrap_or(d.starts),
        max_iters: c.max_iters.unwrap_or(d.max_iters),
        seed: c.seed.unwrap_or(d.seed),
        fixed_canopy_mass: c.fixed_canopy_mass,
        ..d
    };
    o.inner.range = altitude_range(c, &p, o.inner.range)?;
    o.report.range = altitude_range(c, &p, o.report.range)?;
    if let Some(t) = height_tolerance(c, &p)? {
        o.inner.tolerance = t;
        o.report.tolerance = t;
    }
    let (sc, cons, out, detail) = p.into_parts();
    let r =
        paradyn_design::optimize(&sc.model, &cons, &vars, objective, &o).map_err(|e| lib_err(&sc.path, e))?;
    let (js, text) = json_and_text(&r, c.format, out.as_ref(), || {
        optimize_text(sc.model.name(), &r, &cons, detail)
    })?;
    let trace = match &out {
        Some(_) => Some(("trace.csv", trace_csv(&r)?)),
        None => None,
    };
    write_out(out, &js, trace)?;
    print_made(c.format, &js, text)?;
    finish(
        r.feasible,
        "the optimiser found no design that satisfies the constraints",
    )
}

fn run_sensitivity(c: &DesignCommand, p: Prepared) -> Result<ExitCode> {
    let params = c
        .sensitivity
        .iter()
        .map(|q| {
            p.sc.model
                .param(q)
                .map(|param| (q.clone(), param))
                .map_err(|e| CliError::input(format!("--sensitivity {q}: {e}")))
        })
        .collect::<Result<Vec<_>>>()?;
    let d = SensitivityOptions::default();
    let mut o = SensitivityOptions {
        relative_step: c.sensitivity_step.unwrap_or(d.relative_step),
        ..d
    };
    o.min_altitude.range = altitude_range(c, &p, o.min_altitude.range)?;
    let (sc, cons, out, detail) = p.into_parts();
    let r = paradyn_design::sensitivity(&sc.model, &cons, &params, &o).map_err(|e| lib_err(&sc.path, e))?;
    let js = json(&r)?;
    write_out(out, &js, None)?;
    print_result(c.format, &js, || sensitivity_text(sc.model.name(), &r, detail))?;
    Ok(ExitCode::SUCCESS)
}

/// The text of `--sensitivity` (`--quiet`: one line per parameter, the three derivatives).
fn sensitivity_text(name: &str, r: &paradyn_design::SensitivityResult, detail: Detail) -> String {
    let mut s = String::new();
    if detail == Detail::Quiet {
        for row in &r.rows {
            let _ = writeln!(
                s,
                "{} {} {} {}",
                row.path,
                row.d_min_altitude.map_or("—".into(), |d| format!("{d:.6e}")),
                format_args!("{:.6e}", row.d_impact_velocity),
                format_args!("{:.6e}", row.d_peak_load),
            );
        }
        return s;
    }
    let _ = writeln!(
        s,
        "{name} — sensitivities (central differences, step {} × |value|)",
        r.relative_step
    );
    let _ = writeln!(s, "Impact velocity: {}", r.impact_velocity_kind.describe());
    let _ = writeln!(
        s,
        "  {:<40} {:>12} {:>10} {:>14} {:>14} {:>14}",
        "parameter", "value", "step", "dh_min/dp", "dV/dp", "dF_peak/dp"
    );
    for row in &r.rows {
        let _ = writeln!(
            s,
            "  {:<40} {:>12.5} {:>10.3e} {:>14} {:>14.5} {:>14.3}   per {}",
            row.path,
            row.value,
            row.step,
            row.d_min_altitude.map_or("—".into(), |d| format!("{d:.4}")),
            row.d_impact_velocity,
            row.d_peak_load,
            if row.unit.is_empty() { "unit" } else { row.unit }
        );
        if let Some(n) = &row.note {
            let _ = writeln!(s, "    note: {n}");
        }
    }
    let _ = writeln!(s, "Flights: {}", r.flights);
    s
}

fn finish(feasible: bool, why: &str) -> Result<ExitCode> {
    if feasible {
        Ok(ExitCode::SUCCESS)
    } else {
        Err(CliError::Infeasible(format!("infeasible: {why} (exit 3)")))
    }
}

fn apply_scan(s: &mut ScanOptions, c: &DesignCommand, dim: Dimension) -> Result<()> {
    if let Some(n) = c.scan_points {
        s.points = n;
    }
    if let Some(r) = c.scan_resolution.as_deref() {
        s.resolution =
            parse_quantity(r, dim, "--scan-resolution").map_err(|e| CliError::input(e.to_string()))?;
    }
    if let Some(n) = c.max_flights {
        s.max_flights = n;
    }
    Ok(())
}

fn describe_constraints(c: &Constraints) -> String {
    let mut v = Vec::new();
    if let Some(x) = c.max_impact_velocity {
        v.push(format!(
            "impact velocity ({}) ≤ {x} m/s",
            c.impact_velocity.describe()
        ));
    }
    for l in &c.max_opening_load {
        v.push(format!("opening load {} ≤ {} N", l.parachute, l.limit));
    }
    if let Some(n) = c.max_load_factor {
        v.push(format!("load factor ≤ {n} g"));
    }
    if c.require_deployments {
        v.push("every deployment fires and starts filling before impact".into());
    }
    if c.require_full_open {
        if c.min_full_open_height > 0.0 {
            v.push(format!(
                "every canopy deployed and not released is fully open at or above {} m",
                c.min_full_open_height
            ));
        } else {
            v.push("every canopy deployed and not released is fully open before impact".into());
        }
    }
    v.join("; ")
}

fn constraint_table(o: &mut String, e: &Evaluation) {
    let _ = writeln!(
        o,
        "  {:<48} {:>12} {:>12} {:>12} {:>9}",
        "constraint", "value", "limit", "slack", ""
    );
    for v in &e.values {
        let _ = writeln!(o, "{}", constraint_row(v));
    }
}

fn constraint_row(v: &ConstraintValue) -> String {
    let val = v.value.map_or("—".to_string(), |x| format!("{x:.4}"));
    let lim = match v.kind {
        paradyn_design::ConstraintKind::Deployment => "> 0".to_string(),
        paradyn_design::ConstraintKind::FullOpen => "≥ 0".to_string(),
        paradyn_design::ConstraintKind::FullOpenHeight => format!("≥ {:.4}", v.limit),
        _ => format!("{:.4}", v.limit),
    };
    let slack = v.slack.map_or("—".to_string(), |x| format!("{x:.4}"));
    let mark = if !v.satisfied {
        "VIOLATED"
    } else if v.active {
        "active"
    } else {
        ""
    };
    format!(
        "  {:<48} {:>12} {:>12} {:>12} {:>9}  {}",
        v.name, val, lim, slack, mark, v.unit
    )
}

/// A short flight summary for the default text output: impact and each canopy's opening.
fn short_flight(o: &mut String, title: &str, s: &paradyn_sim::Summary) {
    let i = &s.impact;
    let _ = writeln!(
        o,
        "\n{title} (release {:.1} m): impact at {:.3} s, {:.3} m/s ground-relative ({:.3} m/s descent), range {:.1} m",
        s.release_altitude, i.time, i.velocity, i.descent_rate, i.range
    );
    let _ = writeln!(
        o,
        "  {:<10} {:>13} {:>10} {:>13} {:>18}",
        "parachute", "fill start s", "V0 m/s", "peak load N", "fully open at m"
    );
    let opt = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |x| format!("{x:.p$}"));
    for p in &s.parachutes {
        let _ = writeln!(
            o,
            "  {:<10} {:>13} {:>10} {:>13} {:>18}",
            p.name,
            opt(p.fill_start_time, 3),
            opt(p.fill_start_velocity, 2),
            opt(p.peak_load, 0),
            match (p.full_open_time, p.full_open_altitude) {
                (Some(_), Some(h)) => format!("{h:.1}"),
                _ if p.fill_start_time.is_some() => "not before impact".into(),
                _ => "—".into(),
            }
        );
    }
    let _ = writeln!(
        o,
        "  peak load factor {:.2} g at {:.3} s",
        s.peak_load_factor, s.peak_load_factor_time
    );
}

/// Whether the scenario's own value lies outside the searched range.
fn outside_range(r: &SearchReport) -> bool {
    let (lo, hi) = r.range;
    r.scenario_value < lo.min(hi) || r.scenario_value > lo.max(hi)
}

#[allow(clippy::too_many_arguments)]
/// The text of a search: `(what, value)` names the answer (`minimum altitude`, 405.3);
/// the constraints, the model and the detail say how to print it.
fn search_text(
    title: &str,
    (what, value): (&str, Option<f64>),
    r: &SearchReport,
    (cons, model, detail): (&Constraints, &paradyn_sim::Model, Detail),
) -> String {
    let mut o = String::new();
    let u = r.unit;
    if detail == Detail::Quiet {
        match value {
            Some(v) => {
                let _ = writeln!(o, "{v:.3} {u}");
            }
            None => {
                let _ = writeln!(o, "infeasible");
            }
        }
        return o;
    }
    let _ = writeln!(o, "{title}");
    let _ = writeln!(o, "Constraints: {}", describe_constraints(cons));
    let _ = writeln!(o, "Impact velocity: {}", r.impact_velocity_kind.describe());
    search_answer(&mut o, what, value, r);
    if let Some(e) = &r.evaluation {
        let _ = writeln!(o, "\nConstraints at the answer:");
        constraint_table(&mut o, e);
    }
    if detail == Detail::Normal {
        if let Some(s) = &r.summary {
            short_flight(&mut o, "Flight at the answer", s);
        }
    }
    let _ = writeln!(
        o,
        "\nSearched {} over {}..{} {u}, tolerance {} {u}; {} flights{}",
        r.parameter,
        fmt_num(r.range.0),
        fmt_num(r.range.1),
        fmt_num(r.tolerance),
        r.flights,
        if detail == Detail::Normal {
            " (--verbose: the scan and the full flight)"
        } else {
            ""
        }
    );
    if detail != Detail::Verbose {
        return o;
    }
    search_verbose(&mut o, r, model);
    o
}

/// The answer of a search (or the best infeasible value) and the scenario's margin.
fn search_answer(o: &mut String, what: &str, value: Option<f64>, r: &SearchReport) {
    let u = r.unit;
    match value {
        Some(v) => {
            let _ = writeln!(o, "\n{what}: {v:.3} {u}");
            if r.limited_by_range {
                let _ = writeln!(
                    o,
                    "  (the end of the searched range: the constraints hold there already)"
                );
            } else {
                let _ = writeln!(
                    o,
                    "  binding constraint: {}",
                    if r.binding_constraints.is_empty() {
                        "—".into()
                    } else {
                        r.binding_constraints.join(", ")
                    }
                );
            }
        }
        None => {
            let _ = writeln!(o, "\nNo feasible value in the searched range.");
            if let Some(b) = &r.best_infeasible {
                let _ = writeln!(
                    o,
                    "  best value: {:.3} {u} (worst relative slack {:.4}); violated: {}",
                    b.value,
                    b.worst_slack,
                    b.violated.join(", ")
                );
                constraint_table(o, &b.evaluation);
            }
        }
    }
    let outside = outside_range(r);
    match r.margin {
        Some(m) if !outside => {
            let _ = writeln!(
                o,
                "  margin at the scenario's value ({:.3} {u}): {m:.3} {u} ({})",
                r.scenario_value,
                if m >= 0.0 {
                    "on the feasible side"
                } else {
                    "on the infeasible side"
                }
            );
        }
        _ if outside => {
            let _ = writeln!(
                o,
                "  scenario's value {:.3} {u}: outside the searched range {}..{} {u} (no margin; its constraints are listed with --verbose)",
                r.scenario_value, r.range.0, r.range.1
            );
        }
        _ => {
            let _ = writeln!(o, "  scenario's value: {:.3} {u}", r.scenario_value);
        }
    }
}

/// `--verbose`: the constraints at the scenario's value, the crossings, the scan and the
/// full flight at the answer.
fn search_verbose(o: &mut String, r: &SearchReport, model: &paradyn_sim::Model) {
    let u = r.unit;
    let outside = outside_range(r);
    if let Some(e) = &r.at_scenario {
        let _ = writeln!(
            o,
            "\nConstraints at the scenario's value {:.3} {u} ({}{}):",
            r.scenario_value,
            if outside {
                "outside the searched range; "
            } else {
                ""
            },
            if e.feasible { "feasible" } else { "infeasible" }
        );
        constraint_table(o, e);
    }
    if !r.crossings.is_empty() {
        let _ = writeln!(
            o,
            "\nFeasibility changes seen by the scan (bisected to the tolerance):"
        );
        for c in &r.crossings {
            let _ = writeln!(
                o,
                "  {:>12.4} {u}  {:<20} violated on the infeasible side: {}",
                c.feasible_value,
                match c.direction {
                    paradyn_design::Direction::BecomesFeasible => "becomes feasible",
                    paradyn_design::Direction::BecomesInfeasible => "becomes infeasible",
                },
                c.violated.join(", ")
            );
        }
    }
    let _ = writeln!(o, "\nScan ({} points, adaptive)", r.scan.len());
    let names: Vec<&str> = model.parachutes().iter().map(|p| p.name.as_str()).collect();
    let mut head = format!("  {:>12} {:>5} {:>10}", format!("{} {u}", "value"), "ok", "V m/s");
    for n in &names {
        head.push_str(&format!(" {:>12}", format!("{n} N")));
    }
    head.push_str(&format!(" {:>8} {:>8}  violated", "n g", "slack"));
    let _ = writeln!(o, "{head}");
    for row in &r.scan {
        let mut line = format!(
            "  {:>12.3} {:>5} {:>10.3}",
            row.value,
            if row.feasible { "yes" } else { "no" },
            row.impact_velocity
        );
        for l in &row.peak_loads {
            line.push_str(&format!(" {:>12}", l.map_or("—".into(), |x| format!("{x:.0}"))));
        }
        line.push_str(&format!(
            " {:>8.2} {:>8.4}  {}",
            row.load_factor,
            row.worst_slack,
            row.violated.join(", ")
        ));
        let _ = writeln!(o, "{line}");
    }
    if let Some(s) = &r.summary {
        let _ = writeln!(o, "\nFlight at the answer\n");
        o.push_str(&text_summary(s));
    }
}

/// `scan.csv`: the batch report's scan table (one writer, `paradyn_report::table::scan_table`).
fn scan_csv(r: &SearchReport, model: &paradyn_sim::Model) -> String {
    let chutes: Vec<String> = model.parachutes().iter().map(|p| p.name.clone()).collect();
    paradyn_report::table::scan_table("scan", "scan", r, &chutes).to_csv()
}

fn trace_csv(r: &OptimizeResult) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut head = vec!["start".to_string(), "iteration".into(), "best_cost".into()];
    for v in &r.variables {
        let unit = if v.unit.is_empty() { "1" } else { v.unit };
        head.push(format!("{}_{}", v.path, unit.replace('/', "_")));
    }
    w.write_record(&head)
        .map_err(|e| CliError::failed(e.to_string()))?;
    for t in &r.trace {
        let mut rec = vec![
            t.start.to_string(),
            t.iteration.to_string(),
            format!("{}", t.best_cost),
        ];
        rec.extend(t.best.iter().map(|x| format!("{x}")));
        w.write_record(&rec)
            .map_err(|e| CliError::failed(e.to_string()))?;
    }
    let bytes = w.into_inner().map_err(|e| CliError::failed(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| CliError::failed(e.to_string()))
}

fn objective_words(o: Objective) -> &'static str {
    match o {
        Objective::MinAltitude => "the minimum firing height",
        Objective::CanopyArea => "the total varied canopy area",
        Objective::ImpactVelocity => "the impact velocity",
        Objective::OpeningLoad => "the largest peak opening load",
    }
}

fn optimize_text(name: &str, r: &OptimizeResult, cons: &Constraints, detail: Detail) -> String {
    let mut o = String::new();
    if detail == Detail::Quiet {
        optimize_quiet(&mut o, r);
        return o;
    }
    optimize_header(&mut o, name, r, cons);
    optimize_variables(&mut o, r);
    optimize_stops(&mut o, r);
    if detail == Detail::Normal {
        if let Some(s) = &r.optimum.summary {
            short_flight(&mut o, "Flight at the optimum", s);
        }
        let _ = writeln!(
            o,
            "\n(--verbose: the start design's constraints, each start and the full flight)"
        );
        return o;
    }
    optimize_verbose(&mut o, r);
    o
}

/// The one-line quiet result: the objective and each variable's optimum.
fn optimize_quiet(o: &mut String, r: &OptimizeResult) {
    let u = r.objective_unit;
    let vars: Vec<String> = r
        .variables
        .iter()
        .map(|v| format!("{}={:.5} {}", v.path, v.optimum, v.unit))
        .map(|s| s.trim_end().to_string())
        .collect();
    let _ = writeln!(
        o,
        "{}{:.4} {u}; {}",
        if r.feasible { "" } else { "infeasible " },
        r.optimum.objective,
        vars.join("; ")
    );
}

/// The objective, the constraints, the canopy-mass rule and the optimum's objective.
fn optimize_header(o: &mut String, name: &str, r: &OptimizeResult, cons: &Constraints) {
    let u = r.objective_unit;
    let _ = writeln!(
        o,
        "{name} — optimisation: minimise {}",
        objective_words(r.objective)
    );
    let _ = writeln!(o, "Constraints: {}", describe_constraints(cons));
    let _ = writeln!(o, "Impact velocity: {}", cons.impact_velocity.describe());
    let _ = writeln!(
        o,
        "Canopy mass {}",
        if r.fixed_canopy_mass {
            "fixed"
        } else {
            "scales with the canopy area"
        }
    );
    let _ = writeln!(
        o,
        "\n{}: {:.4} {u} (start design {:.4} {u})",
        if r.feasible {
            "Optimum (feasible)"
        } else {
            "No feasible design found; least violating"
        },
        r.optimum.objective,
        r.start.objective
    );
}

/// The variables' table (start, optimum, bounds) and the constraints at the optimum.
fn optimize_variables(o: &mut String, r: &OptimizeResult) {
    let _ = writeln!(
        o,
        "\n  {:<40} {:>12} {:>12} {:>12} {:>12}",
        "variable", "start", "optimum", "lo", "hi"
    );
    for v in &r.variables {
        let _ = writeln!(
            o,
            "  {:<40} {:>12.5} {:>12.5} {:>12.5} {:>12.5} {}{}",
            v.path,
            v.start,
            v.optimum,
            v.lo,
            v.hi,
            v.unit,
            if v.at_bound { "  (at a bound)" } else { "" }
        );
    }
    let _ = writeln!(o, "\nConstraints at the optimum (active: relative slack < 1e-3):");
    constraint_table(o, &r.optimum.evaluation);
}

/// Why the starts stopped, the run's counts and its failed evaluations.
fn optimize_stops(o: &mut String, r: &OptimizeResult) {
    // Why the starts stopped, counted by reason (in the order first seen).
    let mut reasons: Vec<(&str, usize)> = Vec::new();
    for st in &r.starts {
        match reasons.iter_mut().find(|(t, _)| *t == st.termination) {
            Some((_, n)) => *n += 1,
            None => reasons.push((&st.termination, 1)),
        }
    }
    let total = r.starts.len();
    let reasons: Vec<String> = reasons
        .iter()
        .map(|(t, n)| format!("{t} ({n} of {total})"))
        .collect();
    let _ = writeln!(o, "\nWhy the starts stopped: {}", reasons.join("; "));
    let _ = writeln!(
        o,
        "Iterations {}, objective evaluations {}, flights {}",
        r.iterations, r.evaluations, r.flights
    );
    if r.failed_evaluations > 0 {
        let _ = writeln!(
            o,
            "Failed evaluations (treated as infeasible): {}; first: {}",
            r.failed_evaluations,
            r.first_failure.clone().unwrap_or_default()
        );
    }
}

/// The verbose tail: the start design's constraints, each start and the full flight.
fn optimize_verbose(o: &mut String, r: &OptimizeResult) {
    let _ = writeln!(o, "\nConstraints at the start design:");
    constraint_table(o, &r.start.evaluation);
    let _ = writeln!(o, "\nStarts");
    for s in &r.starts {
        let _ = writeln!(
            o,
            "  {} from [{}]: best cost {:.6}{} after {} iterations, {} evaluations; {}",
            s.index,
            s.start
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(", "),
            s.best_cost,
            if s.best_feasible { "" } else { " (infeasible)" },
            s.iterations,
            s.evaluations,
            s.termination
        );
    }
    if let Some(s) = &r.optimum.summary {
        let _ = writeln!(o, "\nFlight at the optimum\n");
        o.push_str(&text_summary(s));
    }
}
