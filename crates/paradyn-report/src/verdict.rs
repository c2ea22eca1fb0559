//! The verdict: the first page of the report and the top of `summary.json`. It answers the
//! review's questions before any study — the design, each limit at the nominal design with
//! PASS / FAIL and its margin, the minimum firing height nominal and at each stated probability
//! with its confidence bound — and lists in words every finding that should stop the review
//! (a probability target that no height meets, a limit broken at the nominal design, a canopy
//! not fully open at impact, a failed study).
use paradyn_sim::model::Trigger;
use paradyn_sim::{fly, FlyOptions, Model};
use serde::Serialize;
use serde_json::Value;

use crate::spec::{Batch, Kind};
use crate::study::{Status, StudyResult};
use crate::table::{esc, fmt_num, fmt_quantity};

/// PASS or FAIL.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Outcome {
    #[serde(rename = "PASS")]
    Pass,
    #[serde(rename = "FAIL")]
    Fail,
}

impl Outcome {
    fn of(ok: bool) -> Self {
        if ok {
            Outcome::Pass
        } else {
            Outcome::Fail
        }
    }
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Pass => "PASS",
            Outcome::Fail => "FAIL",
        }
    }
}

/// One event of the sequence as designed.
#[derive(Debug, Clone, Serialize)]
pub struct EventLine {
    pub name: String,
    /// In words: "at 9 s after release", "3 s after timer1", "below 300 m".
    pub trigger: String,
    /// What it does, in words: "deploys drag (line stretch 0.5 s later), fires 200 N for 0.1 s".
    pub actions: String,
}

/// One canopy as designed.
#[derive(Debug, Clone, Serialize)]
pub struct CanopyLine {
    pub name: String,
    pub area_m2: f64,
    pub cd: f64,
    pub drag_area_m2: f64,
    pub mass_kg: f64,
}

/// The design under review (the batch's base scenario with its overrides).
#[derive(Debug, Clone, Serialize)]
pub struct Design {
    pub release_altitude_m: f64,
    pub release_speed_m_s: f64,
    pub store_mass_kg: f64,
    pub events: Vec<EventLine>,
    pub parachutes: Vec<CanopyLine>,
}

/// One limit at the nominal design.
#[derive(Debug, Clone, Serialize)]
pub struct LimitLine {
    /// The designer's name of the constraint (`deployment drag`, `full open drag`, …).
    pub constraint: String,
    /// The row's label in the report: the constraint in words, with what a time-before-impact
    /// row measures (`drag starts filling before impact (time from fill start to impact)`).
    pub label: String,
    pub value: Option<f64>,
    pub limit: f64,
    pub unit: String,
    /// How far the value is on the safe side of the limit, in `unit`: positive when the
    /// limit is met with that much room, negative when it is broken by that much (`limit −
    /// value` for a maximum, `value − limit` for a minimum). Every `margin` in `summary.json`
    /// has this sign.
    pub margin: Option<f64>,
    pub result: Outcome,
}

/// A minimum firing height with probability `probability` (a Monte-Carlo study).
#[derive(Debug, Clone, Serialize)]
pub struct ProbabilityLine {
    pub study: String,
    pub probability: f64,
    pub confidence: f64,
    pub estimate_m: Option<f64>,
    pub upper_bound_m: Option<f64>,
    /// Whose limits the study checks: `batch` or `study` (its own).
    pub limits_source: String,
    /// The limits that study checks, in words.
    pub limits: Vec<String>,
    /// Whether some height in the searched range meets the target (with its bound).
    pub result: Outcome,
}

/// The minimum firing height: nominal and at each stated probability.
#[derive(Debug, Clone, Serialize)]
pub struct MinHeight {
    /// From the first `min-altitude` study (else a Monte Carlo's nominal search).
    pub nominal_m: Option<f64>,
    pub nominal_source: Option<String>,
    pub probabilities: Vec<ProbabilityLine>,
}

/// The first page of the report.
#[derive(Debug, Clone, Serialize)]
pub struct Verdict {
    /// FAIL when a requirement is not met or a study failed.
    pub result: Outcome,
    /// Every requirement met: no limit broken at the nominal design, every probability target
    /// reached by some height. (A failed study is not a requirement: see `failed_studies`.)
    pub requirements_met: bool,
    pub failed_studies: Vec<String>,
    pub design: Design,
    pub limits: Vec<LimitLine>,
    pub min_firing_height: MinHeight,
    /// What stops the review, in words (empty: nothing).
    pub findings: Vec<String>,
    /// Other things the board should know, in words.
    pub notes: Vec<String>,
}

/// An event's actions in words, in their order.
fn action_words(model: &paradyn_sim::Model, actions: &[paradyn_sim::model::Action]) -> String {
    use paradyn_sim::model::Action;
    let chute = |i: &usize| model.parachutes().get(*i).map_or("?", |p| p.name.as_str());
    let words: Vec<String> = actions
        .iter()
        .map(|a| match a {
            Action::Deploy {
                parachute,
                line_stretch_delay,
            } if *line_stretch_delay > 0.0 => format!(
                "deploys {} (line stretch {} s later)",
                chute(parachute),
                fmt_num(*line_stretch_delay)
            ),
            Action::Deploy { parachute, .. } => format!("deploys {}", chute(parachute)),
            Action::Release { parachute } => format!("releases {}", chute(parachute)),
            Action::Impulse { force, duration, .. } => {
                format!("fires {} N for {} s", fmt_num(*force), fmt_num(*duration))
            }
        })
        .collect();
    if words.is_empty() {
        "no action".into()
    } else {
        words.join(", ")
    }
}

fn trigger_words(model: &paradyn_sim::Model, t: &Trigger) -> String {
    match t {
        Trigger::Time(s) if *s == 0.0 => "at release".into(),
        Trigger::Time(s) => format!("{} s after release", fmt_num(*s)),
        Trigger::After { event, delay } => format!(
            "{} s after {}",
            fmt_num(*delay),
            model.events().get(*event).map_or("?", |e| e.name.as_str())
        ),
        Trigger::HeightBelow(h) => format!("on descending through {} m", fmt_num(*h)),
    }
}

/// The limits of a constraint set, in words.
pub fn limits_words(c: &paradyn_design::Constraints) -> Vec<String> {
    let mut v = Vec::new();
    if let Some(l) = c.max_impact_velocity {
        v.push(format!(
            "impact velocity ≤ {} m/s ({})",
            fmt_num(l),
            c.impact_velocity.describe()
        ));
    }
    for l in &c.max_opening_load {
        v.push(format!(
            "peak opening load of {} ≤ {} kN",
            l.parachute,
            fmt_num(l.limit / 1000.0)
        ));
    }
    if let Some(l) = c.max_load_factor {
        v.push(format!("load factor ≤ {} g", fmt_num(l)));
    }
    if c.require_deployments {
        v.push("every deployment fires and starts filling before impact".into());
    }
    if c.require_full_open {
        v.push(if c.min_full_open_height > 0.0 {
            format!(
                "every canopy deployed and not released is fully open at or above {} m",
                fmt_num(c.min_full_open_height)
            )
        } else {
            "every canopy deployed and not released is fully open before impact".into()
        });
    }
    v
}

/// The findings and notes of the verdict as it is built, and whether the requirements hold.
struct Findings {
    findings: Vec<String>,
    notes: Vec<String>,
    requirements_met: bool,
}

/// Build the verdict of a batch from its study results. Flies the nominal design once (the
/// batch's base scenario) to check the limits there.
pub fn build(batch: &Batch, results: &[StudyResult]) -> Verdict {
    let m = &batch.base_model;
    let mut acc = Findings {
        findings: Vec::new(),
        notes: Vec::new(),
        requirements_met: true,
    };
    let limits = nominal_limits(batch, &mut acc);
    let mut min = MinHeight {
        nominal_m: None,
        nominal_source: None,
        probabilities: Vec::new(),
    };
    let failed_studies: Vec<String> = results
        .iter()
        .filter(|r| r.status == Status::Failed)
        .map(|r| r.name.clone())
        .collect();
    for r in results {
        if r.status == Status::Failed {
            acc.findings.push(format!(
                "Study {} ({}) failed: {}. Its answer is missing from this review.",
                r.name,
                r.kind,
                r.error.clone().unwrap_or_default()
            ));
            continue;
        }
        if r.failed_items > 0 {
            acc.notes.push(format!(
                "Study {}: {} items (samples or grid points) failed and are left out of its results.",
                r.name, r.failed_items
            ));
        }
        match r.kind.as_str() {
            "min-altitude" if min.nominal_source.is_none() => min_altitude_study(r, &mut min, &mut acc),
            "monte-carlo" => monte_carlo_study(batch, r, &mut min, &mut acc),
            // A redesign under the dispersions answers the board's next question (which design
            // would meet the probability): its finding goes on the first page as a note.
            "robust-optimize" => {
                if let Some(f) = r.findings.first() {
                    acc.notes
                        .push(format!("Redesign under the dispersions (study {}): {f}", r.name));
                }
            }
            _ => {}
        }
    }
    disagreements(&min, &mut acc.findings);
    let Findings {
        findings,
        notes,
        requirements_met,
    } = acc;
    Verdict {
        result: Outcome::of(requirements_met && failed_studies.is_empty()),
        requirements_met,
        failed_studies,
        design: design_of(m),
        limits,
        min_firing_height: min,
        findings,
        notes,
    }
}

/// The nominal design's release, store, events and canopies.
fn design_of(m: &Model) -> Design {
    Design {
        release_altitude_m: m.release().altitude,
        release_speed_m_s: m.release().speed,
        store_mass_kg: m.store().mass,
        events: m
            .events()
            .iter()
            .map(|e| EventLine {
                name: e.name.clone(),
                trigger: trigger_words(m, &e.trigger),
                actions: action_words(m, &e.actions),
            })
            .collect(),
        parachutes: m
            .parachutes()
            .iter()
            .map(|p| CanopyLine {
                name: p.name.clone(),
                area_m2: p.area,
                cd: p.cd,
                drag_area_m2: p.full_drag_area(),
                mass_kg: p.mass,
            })
            .collect(),
    }
}

/// A constraint row's label for a reader: the deployment and full-opening rows are times
/// before impact that must stay positive, which their names alone ("deployment pilot",
/// value 22.72 s, limit 0 s) do not say.
fn limit_label(v: &paradyn_design::ConstraintValue) -> String {
    use paradyn_design::ConstraintKind as K;
    let chute = |prefix: &str| v.name.strip_prefix(prefix).unwrap_or(&v.name).to_string();
    match v.kind {
        K::Deployment => format!(
            "{} starts filling before impact (time from fill start to impact)",
            chute("deployment ")
        ),
        K::FullOpen => format!(
            "{} fully open before impact (time from full open to impact)",
            chute("full open ")
        ),
        K::FullOpenHeight => format!(
            "{} fully open at or above the height (height at full open)",
            chute("full-open height ")
        ),
        _ => v.name.to_string(),
    }
}

/// Fly the nominal design once and check the batch's limits there: one line per limit, a
/// finding per broken limit and per canopy not fully open at impact.
fn nominal_limits(batch: &Batch, acc: &mut Findings) -> Vec<LimitLine> {
    let m = &batch.base_model;
    let mut limits = Vec::new();
    match fly(m, FlyOptions { trajectory: false }) {
        Ok(f) => {
            let s = &f.summary;
            let e = paradyn_design::evaluate(m, s, &batch.limits);
            for v in &e.values {
                limits.push(LimitLine {
                    constraint: v.name.to_string(),
                    label: limit_label(v),
                    value: v.value,
                    limit: v.limit,
                    unit: v.unit.to_string(),
                    margin: v.slack,
                    result: Outcome::of(v.satisfied),
                });
                if !v.satisfied {
                    acc.requirements_met = false;
                    acc.findings.push(format!(
                        "At the nominal design (release at {} m) the limit \"{}\" is broken: {} against {}.",
                        fmt_num(m.release().altitude),
                        v.name,
                        v.value
                            .map_or("no value".to_string(), |x| fmt_quantity(x, v.unit)),
                        fmt_quantity(v.limit, v.unit)
                    ));
                }
            }
            for p in &s.parachutes {
                if p.deploy_time.is_none() || p.release_time.is_some_and(|r| r <= s.impact.time) {
                    continue;
                }
                let open = p.full_open_time.is_some_and(|t| t <= s.impact.time);
                if !open {
                    acc.findings.push(format!(
                        "At the nominal design the canopy {} is not fully open at impact ({}).",
                        p.name,
                        match p.fill_start_time {
                            Some(t) =>
                                format!("filling started {} s before impact", fmt_num(s.impact.time - t)),
                            None => "filling never started".into(),
                        }
                    ));
                    if !batch.limits.require_full_open {
                        // Not a limit of this batch, but it stops the review all the same.
                        acc.requirements_met = false;
                    }
                }
            }
        }
        Err(e) => {
            acc.requirements_met = false;
            acc.findings
                .push(format!("The nominal design could not be flown: {e}."));
        }
    }

    limits
}

/// The first min-altitude study gives the nominal minimum firing height.
fn min_altitude_study(r: &StudyResult, min: &mut MinHeight, acc: &mut Findings) {
    min.nominal_source = Some(r.name.clone());
    match r.summary.get("min_altitude_m").and_then(Value::as_f64) {
        Some(h) => min.nominal_m = Some(h),
        None => {
            acc.requirements_met = false;
            acc.findings.push(format!(
                "Study {}: no release height in the searched range meets every limit at the nominal design.",
                r.name
            ));
        }
    }
}

/// A Monte Carlo study's minimum firing height with its probability: a line of the table, a
/// finding when it is not met, a note when the design's release height is below its bound.
fn monte_carlo_study(batch: &Batch, r: &StudyResult, min: &mut MinHeight, acc: &mut Findings) {
    let m = &batch.base_model;
    let spec = batch.studies.iter().find(|s| s.name == r.name);
    let Some(mh) = r.summary.get("min_height").filter(|v| v.is_object()) else {
        return;
    };
    let f = |k: &str| mh.get(k).and_then(Value::as_f64);
    let q = f("probability").unwrap_or(f64::NAN);
    let conf = f("confidence").unwrap_or(f64::NAN);
    let est = f("estimate_m");
    let bound = f("upper_bound_m");
    let list = spec.map(|s| limits_words(&s.limits)).unwrap_or_default();
    let words = list.join("; ");
    let own = spec.is_some_and(|s| s.limits != batch.limits);
    let range = spec
        .and_then(|s| match &s.kind {
            Kind::MonteCarlo(mc) => mc.min_height.as_ref().map(|h| (h.from, h.to)),
            _ => None,
        })
        .map(|(a, b)| format!("{}..{} m", fmt_num(a), fmt_num(b)))
        .unwrap_or_else(|| "the searched range".into());
    let ok = bound.is_some();
    let too_few = mh.get("rank").is_some_and(Value::is_null) && est.is_some();
    if !ok && too_few {
        acc.requirements_met = false;
        acc.findings.push(format!(
            "Study {}: too few samples to bound the minimum firing height with probability {} at {} % confidence; the target is not demonstrated.",
            r.name,
            fmt_num(q),
            fmt_num(conf * 100.0),
        ));
    } else if !ok {
        acc.requirements_met = false;
        acc.findings.push(format!(
            "Study {}: no release height in {range} meets the limits with probability {}{} ({}limits: {words}). {}",
            r.name,
            fmt_num(q),
            if conf.is_finite() { format!(" at {} % confidence", fmt_num(conf * 100.0)) } else { String::new() },
            if own { "the study's own " } else { "" },
            r.findings.first().cloned().unwrap_or_default()
        ));
    } else if let Some(b) = bound {
        if b > m.release().altitude {
            acc.notes.push(format!(
                "Study {}: the design's release height {} m is below the {} % confidence bound {} m of the minimum firing height with probability {}.",
                r.name,
                fmt_num(m.release().altitude),
                fmt_num(conf * 100.0),
                fmt_num(b),
                fmt_num(q)
            ));
        }
    }
    if min.nominal_m.is_none() && min.nominal_source.is_none() {
        if let Some(h) = f("nominal_m") {
            min.nominal_m = Some(h);
            min.nominal_source = Some(r.name.clone());
        }
    }
    min.probabilities.push(ProbabilityLine {
        study: r.name.clone(),
        probability: q,
        confidence: conf,
        estimate_m: est,
        upper_bound_m: bound,
        limits_source: if own { "study" } else { "batch" }.into(),
        limits: list,
        result: Outcome::of(ok),
    });
}

/// Two Monte Carlo studies of the same probability that disagree on whether it can be met
/// differ only in their limits: say which limit decides.
fn disagreements(min: &MinHeight, findings: &mut Vec<String>) {
    let met: Vec<&ProbabilityLine> = min
        .probabilities
        .iter()
        .filter(|p| p.result == Outcome::Pass)
        .collect();
    for p in min.probabilities.iter().filter(|p| p.result == Outcome::Fail) {
        for o in met.iter().filter(|o| o.probability == p.probability) {
            let only: Vec<&String> = p.limits.iter().filter(|l| !o.limits.contains(l)).collect();
            let other: Vec<&String> = o.limits.iter().filter(|l| !p.limits.contains(l)).collect();
            if only.is_empty() && other.is_empty() {
                continue;
            }
            let join = |v: &[&String]| v.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("; ");
            findings.push(format!(
                "Studies {} and {} disagree on the probability {}: {} reaches it, {} does not. Their limits differ: {}{}. The probability target holds only without {}.",
                p.study,
                o.study,
                fmt_num(p.probability),
                o.study,
                p.study,
                if only.is_empty() { String::new() } else { format!("only {} checks {}", p.study, join(&only)) },
                if other.is_empty() { String::new() } else { format!("{}only {} checks {}", if only.is_empty() { "" } else { "; " }, o.study, join(&other)) },
                if only.is_empty() { "that difference".to_string() } else { join(&only) }
            ));
        }
    }
}

/// Printed under the limits table: the sign of its margins.
const MARGIN_NOTE: &str =
    "Margin: how far the value is on the safe side of the limit — positive: met with that much room; negative: broken by that much.";

fn opt(x: Option<f64>, unit: &str) -> String {
    x.map_or("—".into(), |x| fmt_quantity(x, unit))
}

impl Verdict {
    fn design_lines(&self) -> Vec<String> {
        let d = &self.design;
        let mut v = vec![format!(
            "Release at {} m above ground at {} m/s; store {} kg.",
            fmt_num(d.release_altitude_m),
            fmt_num(d.release_speed_m_s),
            fmt_num(d.store_mass_kg)
        )];
        let ev: Vec<String> = d
            .events
            .iter()
            .map(|e| format!("{} ({}): {}", e.name, e.trigger, e.actions))
            .collect();
        if !ev.is_empty() {
            v.push(format!("Sequence: {}.", ev.join("; ")));
        }
        let ch: Vec<String> = d
            .parachutes
            .iter()
            .map(|p| {
                format!(
                    "{} {} m² (Cd {}, CdS {} m², {} kg)",
                    p.name,
                    fmt_num(p.area_m2),
                    fmt_num(p.cd),
                    fmt_num(p.drag_area_m2),
                    fmt_num(p.mass_kg)
                )
            })
            .collect();
        if !ch.is_empty() {
            v.push(format!("Canopies: {}.", ch.join("; ")));
        }
        v
    }

    fn headline(&self) -> String {
        match (self.result, self.requirements_met) {
            (Outcome::Pass, _) => "PASS — every requirement is met and every study ran.".into(),
            (Outcome::Fail, false) => format!("FAIL — {} finding(s) stop the review.", self.findings.len()),
            (Outcome::Fail, true) => "FAIL — a study failed; its answer is missing.".into(),
        }
    }

    /// The verdict as the first section of `report.md`.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("## Verdict: {}\n\n", self.headline());
        for f in &self.findings {
            s.push_str(&format!("- **{f}**\n"));
        }
        if !self.findings.is_empty() {
            s.push('\n');
        }
        s.push_str("**Design.** ");
        s.push_str(&self.design_lines().join(" "));
        s.push_str("\n\n");
        if !self.limits.is_empty() {
            s.push_str(
                "| limit at the nominal design | value | limit | margin | result |\n|---|---|---|---|---|\n",
            );
            for l in &self.limits {
                s.push_str(&format!(
                    "| {} | {} | {} | {} | {} |\n",
                    l.label,
                    opt(l.value, &l.unit),
                    opt(Some(l.limit), &l.unit),
                    opt(l.margin, &l.unit),
                    l.result.word()
                ));
            }
            s.push_str(&format!("\n{MARGIN_NOTE}\n\n"));
        }
        s.push_str(&format!(
            "**Minimum firing height.** Nominal: {}{}.\n\n",
            opt(self.min_firing_height.nominal_m, "m"),
            self.min_firing_height
                .nominal_source
                .as_ref()
                .map(|n| format!(" (study {n})"))
                .unwrap_or_default()
        ));
        if !self.min_firing_height.probabilities.is_empty() {
            s.push_str("| probability | estimate | upper confidence bound | study | limits (batch's or study's own) | result |\n|---|---|---|---|---|---|\n");
            for p in &self.min_firing_height.probabilities {
                s.push_str(&format!(
                    "| {} | {} | {} ({} % confidence) | {} | {} | {} |\n",
                    fmt_num(p.probability),
                    opt(p.estimate_m, "m"),
                    opt(p.upper_bound_m, "m"),
                    fmt_num(p.confidence * 100.0),
                    p.study,
                    p.limits_source,
                    p.result.word()
                ));
            }
            s.push('\n');
        }
        for n in &self.notes {
            s.push_str(&format!("- {n}\n"));
        }
        if !self.notes.is_empty() {
            s.push('\n');
        }
        s
    }

    /// The verdict as the first `<section>` of `report.html`.
    pub fn to_html(&self) -> String {
        let cls = match self.result {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
        };
        let mut s = format!(
            "<section id=\"verdict\" class=\"verdict {cls}\"><h2>Verdict: {}</h2>\n",
            esc(&self.headline())
        );
        if !self.findings.is_empty() {
            s.push_str("<ul class=\"findings\">");
            for f in &self.findings {
                s.push_str(&format!("<li><b>{}</b></li>", esc(f)));
            }
            s.push_str("</ul>\n");
        }
        s.push_str(&format!(
            "<p><b>Design.</b> {}</p>\n",
            esc(&self.design_lines().join(" "))
        ));
        if !self.limits.is_empty() {
            s.push_str("<table class=\"verdict-limits\"><thead><tr><th>limit at the nominal design</th><th>value</th><th>limit</th><th>margin</th><th>result</th></tr></thead><tbody>");
            for l in &self.limits {
                s.push_str(&format!(
                    "<tr><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"{}\">{}</td></tr>",
                    esc(&l.label),
                    esc(&opt(l.value, &l.unit)),
                    esc(&opt(Some(l.limit), &l.unit)),
                    esc(&opt(l.margin, &l.unit)),
                    if l.result == Outcome::Pass { "pass" } else { "fail" },
                    l.result.word()
                ));
            }
            s.push_str(&format!(
                "</tbody></table>\n<p class=\"note\">{}</p>\n",
                esc(MARGIN_NOTE)
            ));
        }
        s.push_str(&format!(
            "<p><b>Minimum firing height.</b> Nominal: {}{}.</p>\n",
            esc(&opt(self.min_firing_height.nominal_m, "m")),
            esc(&self
                .min_firing_height
                .nominal_source
                .as_ref()
                .map(|n| format!(" (study {n})"))
                .unwrap_or_default())
        ));
        if !self.min_firing_height.probabilities.is_empty() {
            s.push_str("<table class=\"verdict-heights\"><thead><tr><th>probability</th><th>estimate</th><th>upper confidence bound</th><th>study</th><th>limits (batch's or study's own)</th><th>result</th></tr></thead><tbody>");
            for p in &self.min_firing_height.probabilities {
                s.push_str(&format!(
                    "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{} ({} % confidence)</td><td>{}</td><td>{}</td><td class=\"{}\">{}</td></tr>",
                    esc(&fmt_num(p.probability)),
                    esc(&opt(p.estimate_m, "m")),
                    esc(&opt(p.upper_bound_m, "m")),
                    esc(&fmt_num(p.confidence * 100.0)),
                    esc(&p.study),
                    esc(&p.limits_source),
                    if p.result == Outcome::Pass { "pass" } else { "fail" },
                    p.result.word()
                ));
            }
            s.push_str("</tbody></table>\n");
        }
        if !self.notes.is_empty() {
            s.push_str("<ul class=\"notes\">");
            for n in &self.notes {
                s.push_str(&format!("<li>{}</li>", esc(n)));
            }
            s.push_str("</ul>\n");
        }
        s.push_str("</section>\n");
        s
    }
}
