//! The report: from a batch and its study results, every output file as a name and its
//! contents — `report.html` (self-contained: inline SVG and CSS, one small inline script that
//! checks the figures were drawn, no network), `report.md`, `figures/*.svg`, `data/*.csv`,
//! `summary.json` and the resolved inputs. Writing them is the binary's job.
use serde_json::{json, Value};

use crate::figure;
use crate::spec::Batch;
use crate::study::{Status, StudyResult};
use crate::table::{esc, Table};
use crate::verdict::{self, Verdict};

/// What the binary knows about the run, recorded so the report can be reproduced.
#[derive(Debug, Clone)]
pub struct RunInfo {
    pub tool_version: String,
    /// The batch file as given on the command line, and its text.
    pub batch_path: String,
    pub batch_text: String,
    /// The base scenario's path (as resolved) and its text.
    pub scenario_path: String,
    pub scenario_text: String,
    /// The command line, for the record.
    pub command: String,
}

/// One output file.
#[derive(Debug, Clone, PartialEq)]
pub struct File {
    /// Relative to the output directory, `/`-separated.
    pub name: String,
    pub contents: Vec<u8>,
}

/// A file of the report whose rows a study streamed while it ran ([`Table::streamed`]):
/// the binary puts the table's stored CSV at `name`.
#[derive(Debug, Clone, PartialEq)]
pub struct Linked {
    /// Relative to the output directory, `/`-separated (`data/NAME.csv`).
    pub name: String,
    /// The table's name, as the study gave it to its [`crate::study::TableSink`].
    pub table: String,
}

/// Every file of a report.
#[derive(Debug, Clone)]
pub struct Report {
    pub files: Vec<File>,
    /// The files of the streamed tables (not in `files`).
    pub linked: Vec<Linked>,
    /// The first page: the answer of the review (also `verdict` in `summary.json`).
    pub verdict: Verdict,
    /// Figures that could not be drawn (the report says so too).
    pub figure_errors: Vec<String>,
}

impl Report {
    pub fn get(&self, name: &str) -> Option<&[u8]> {
        self.files
            .iter()
            .find(|f| f.name == name)
            .map(|f| f.contents.as_slice())
    }
}

/// The model's value for a comparison: `STUDY:/pointer` into a study's summary.
fn lookup(results: &[StudyResult], spec: &str) -> Option<f64> {
    let (study, ptr) = spec.split_once(':')?;
    let r = results.iter().find(|r| r.name == study)?;
    r.summary.pointer(ptr)?.as_f64()
}

/// The text of the method notes for a study kind.
fn method(kind: &str) -> Option<&'static str> {
    match kind {
        "monte-carlo" => Some(
            "Method. Sample i draws from its own Xoshiro256++ generator seeded with SplitMix64(SplitMix64(seed) + i), \
             so the samples do not depend on --jobs or on the order they run in. Each dispersion adds a normal (sd), \
             uniform (± half width) or symmetric triangular (± half width) deviate to the nominal value; a percentage is \
             of the nominal value. A sample the model rejects, or whose flight fails, is recorded with its error and left \
             out of the statistics. Percentiles: linear interpolation between order statistics (type 7). Probabilities of \
             breaking a limit: Wilson score intervals. Minimum firing height with probability q: for each sample, a bisection \
             of the release height on that sample's model (feasibility by the designer's constraint evaluation) gives the \
             sample's own lowest release height meeting every limit (+∞ if none in the range); the estimate is the empirical q-quantile, and the upper confidence bound \
             is the order statistic of the smallest rank r with P(Binomial(N, q) ≤ r − 1) ≥ confidence (distribution \
             free). Every sample is then flown again at that bound and the fraction breaking a limit is reported with \
             its Wilson interval, which checks the claim without assuming that feasibility is monotone in height.",
        ),
        "sweep" => Some("One flight per grid point; a point whose values the model rejects or whose flight fails is recorded with its error."),
        "flight" => Some(
            "The base flight with its trajectory at a fixed interval plus a row at each event. Opening figures: \
             drag area of store and deployed canopies, added mass (eq. 8) and opening load (eq. 5) from just before \
             filling starts until after the canopy is fully open.",
        ),
        _ => None,
    }
}

/// A study's wall-clock time for reading: to 0.01 s, and "under 0.01 s" rather than "0.00 s".
fn run_time_words(seconds: f64) -> String {
    if seconds < 0.005 {
        "Run time: under 0.01 s.".into()
    } else {
        format!("Run time: {seconds:.2} s.")
    }
}

/// `summary.json`: the verdict first, then the rest (keys in order).
#[derive(serde::Serialize)]
struct Summary<'a> {
    verdict: &'a Verdict,
    #[serde(flatten)]
    rest: Value,
}

/// Build every output file.
pub fn build(batch: &Batch, results: &[StudyResult], info: &RunInfo) -> Report {
    let mut rep = Report {
        files: Vec::new(),
        linked: Vec::new(),
        verdict: verdict::build(batch, results),
        figure_errors: Vec::new(),
    };
    let drawn = draw_figures_and_tables(&mut rep, results);
    let (comparisons, cmp_table) = comparisons(batch, results);
    if !batch.comparisons.is_empty() {
        rep.files.push(File {
            name: "data/comparison-paper.csv".into(),
            contents: cmp_table.to_csv().into_bytes(),
        });
    }
    push_summary(&mut rep, batch, results, info, comparisons);
    push_inputs(&mut rep, batch, info);
    let doc = Doc::new(
        &rep.verdict,
        batch,
        results,
        info,
        &cmp_table,
        &drawn,
        &rep.figure_errors,
    );
    let (md, html) = (doc.render(Markdown::default()), doc.render(Html::default()));
    rep.files.push(File {
        name: "report.md".into(),
        contents: md.into_bytes(),
    });
    rep.files.push(File {
        name: "report.html".into(),
        contents: html.into_bytes(),
    });
    rep
}

/// Each study's figures drawn once — the SVG files, returned for inline use in the HTML
/// (`None`: the figure could not be drawn; the report says so) — and its tables as CSV files.
fn draw_figures_and_tables(rep: &mut Report, results: &[StudyResult]) -> Vec<Vec<Option<String>>> {
    let mut drawn: Vec<Vec<Option<String>>> = Vec::with_capacity(results.len());
    for r in results {
        let mut svgs = Vec::with_capacity(r.figures.len());
        for f in &r.figures {
            match figure::render(f) {
                Ok(svg) => {
                    rep.files.push(File {
                        name: format!("figures/{}.svg", f.name),
                        contents: svg.clone().into_bytes(),
                    });
                    svgs.push(Some(svg));
                }
                Err(e) => {
                    rep.figure_errors.push(e.to_string());
                    svgs.push(None);
                }
            }
        }
        drawn.push(svgs);
        for t in &r.tables {
            let name = format!("data/{}.csv", t.name);
            if t.streamed.is_some() {
                rep.linked.push(Linked {
                    name,
                    table: t.name.clone(),
                });
            } else {
                rep.files.push(File {
                    name,
                    contents: t.to_csv().into_bytes(),
                });
            }
        }
    }
    drawn
}

/// The batch's comparisons with the paper: as JSON for `summary.json` and as a table.
fn comparisons(batch: &Batch, results: &[StudyResult]) -> (Vec<Value>, Table) {
    let comparisons: Vec<Value> = batch
        .comparisons
        .iter()
        .map(|c| {
            let m = lookup(results, &c.model);
            json!({"what": c.what, "paper": c.paper, "model": m, "unit": c.unit,
                   "difference_percent": m.map(|m| (m - c.paper) / c.paper * 100.0), "note": c.note})
        })
        .collect();
    let mut cmp_table = Table::new(
        "comparison-paper",
        "The paper's numbers against the model's",
        &["quantity", "paper", "model", "unit", "difference_%", "note"],
    );
    for (c, v) in batch.comparisons.iter().zip(&comparisons) {
        cmp_table.rows.push(vec![
            c.what.as_str().into(),
            c.paper.into(),
            v["model"].as_f64().into(),
            c.unit.as_str().into(),
            v["difference_percent"].as_f64().into(),
            c.note
                .clone()
                .map_or(crate::table::Cell::Empty, crate::table::Cell::Text),
        ]);
    }
    (comparisons, cmp_table)
}

/// Pretty JSON with a final newline.
fn pretty_json<T: serde::Serialize>(v: &T) -> Vec<u8> {
    format!("{}\n", serde_json::to_string_pretty(v).unwrap_or_default()).into_bytes()
}

/// `summary.json`: the verdict, then the run, the limits and every study's headline.
fn push_summary(
    rep: &mut Report,
    batch: &Batch,
    results: &[StudyResult],
    info: &RunInfo,
    comparisons: Vec<Value>,
) {
    let summary = json!({
        "tool": "paradyn",
        "version": info.tool_version,
        "batch": info.batch_path,
        "scenario": info.scenario_path,
        "name": batch.name,
        "overrides": batch.overrides.iter().map(|(p, v)| json!({"path": p, "value": v})).collect::<Vec<_>>(),
        "limits": batch.limits,
        "limits_source": batch.limits_source,
        "studies": results.iter().map(|r| json!({
            "name": r.name, "kind": r.kind, "status": r.status, "error": r.error,
            "failed_items": r.failed_items, "failure_examples": r.failure_examples,
            "findings": r.findings, "summary": r.summary,
            "tables": r.tables.iter().map(|t| format!("data/{}.csv", t.name)).collect::<Vec<_>>(),
            "figures": r.figures.iter().map(|f| format!("figures/{}.svg", f.name)).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "comparisons": comparisons,
        "figure_errors": rep.figure_errors,
    });
    let contents = pretty_json(&Summary {
        verdict: &rep.verdict,
        rest: summary,
    });
    rep.files.push(File {
        name: "summary.json".into(),
        contents,
    });
}

/// `inputs/`: the batch and scenario as read, the resolved scenario and the run manifest.
fn push_inputs(rep: &mut Report, batch: &Batch, info: &RunInfo) {
    rep.files.push(File {
        name: "inputs/batch.json".into(),
        contents: info.batch_text.clone().into_bytes(),
    });
    rep.files.push(File {
        name: "inputs/scenario.json".into(),
        contents: info.scenario_text.clone().into_bytes(),
    });
    rep.files.push(File {
        name: "inputs/resolved-scenario.json".into(),
        contents: pretty_json(&batch.base_doc),
    });
    let manifest = json!({
        "tool": "paradyn", "version": info.tool_version, "command": info.command,
        "batch": info.batch_path, "scenario": info.scenario_path,
        "overrides": batch.overrides.iter().map(|(p, v)| json!({"path": p, "value": v})).collect::<Vec<_>>(),
        "reproduce": format!("paradyn batch inputs/batch.json --out NEW_DIR  (with inputs/scenario.json at the batch's \"scenario\" path)"),
    });
    rep.files.push(File {
        name: "inputs/manifest.json".into(),
        contents: pretty_json(&manifest),
    });
}

/// The report as one document, built once from the batch and its results: the title and
/// verdict, where it came from, the limits, what failed, the notes and one section per
/// study. [`Markdown`] and [`Html`] render it; [`Doc::render`] is the one walk over it.
struct Doc<'a> {
    title: &'a str,
    verdict: &'a Verdict,
    info: &'a RunInfo,
    /// `(path, value)` of each override, the value as JSON text.
    overrides: Vec<(&'a str, String)>,
    /// `Limits (SOURCE): LIMIT; LIMIT.`
    limits: String,
    failed: Vec<&'a StudyResult>,
    figure_errors: &'a [String],
    notes: &'a [String],
    comparison: &'a Table,
    sections: Vec<Section<'a>>,
}

/// One study's section.
struct Section<'a> {
    result: &'a StudyResult,
    method: Option<&'static str>,
    /// Each figure with its drawing (`None`: it could not be drawn).
    figures: Vec<(&'a figure::Figure, Option<&'a str>)>,
}

/// The blocks of the document, each rendered by both formats.
trait Render {
    fn head(&mut self, doc: &Doc<'_>);
    fn provenance(&mut self, info: &RunInfo);
    fn overrides(&mut self, overrides: &[(&str, String)]);
    fn paragraph(&mut self, text: &str);
    fn failures(&mut self, failed: &[&StudyResult], figure_errors: &[String]);
    /// A table of contents (HTML only).
    fn contents(&mut self, _doc: &Doc<'_>) {}
    fn notes_heading(&mut self);
    fn study_heading(&mut self, r: &StudyResult);
    fn study_failed(&mut self, error: &str);
    fn findings(&mut self, r: &StudyResult);
    fn method(&mut self, text: &str);
    fn figure(&mut self, f: &figure::Figure, svg: Option<&str>);
    fn table(&mut self, t: &Table);
    fn run_time(&mut self, seconds: f64);
    fn finish(self) -> String;
}

impl<'a> Doc<'a> {
    fn new(
        verdict: &'a Verdict,
        batch: &'a Batch,
        results: &'a [StudyResult],
        info: &'a RunInfo,
        comparison: &'a Table,
        drawn: &'a [Vec<Option<String>>],
        figure_errors: &'a [String],
    ) -> Self {
        let sections = results
            .iter()
            .zip(drawn)
            .map(|(r, svgs)| Section {
                result: r,
                method: method(&r.kind),
                figures: r.figures.iter().zip(svgs.iter().map(Option::as_deref)).collect(),
            })
            .collect();
        Doc {
            title: &batch.name,
            verdict,
            info,
            overrides: batch
                .overrides
                .iter()
                .map(|(p, v)| (p.as_str(), v.to_string()))
                .collect(),
            limits: format!(
                "Limits ({}): {}.",
                batch.limits_source,
                verdict::limits_words(&batch.limits).join("; ")
            ),
            failed: results.iter().filter(|r| r.status == Status::Failed).collect(),
            figure_errors,
            notes: &batch.notes,
            comparison,
            sections,
        }
    }

    fn has_notes(&self) -> bool {
        !self.notes.is_empty() || !self.comparison.rows.is_empty()
    }

    fn render(&self, mut out: impl Render) -> String {
        out.head(self);
        out.provenance(self.info);
        if !self.overrides.is_empty() {
            out.overrides(&self.overrides);
        }
        out.paragraph(&self.limits);
        out.failures(&self.failed, self.figure_errors);
        out.contents(self);
        if self.has_notes() {
            out.notes_heading();
            for n in self.notes {
                out.paragraph(n);
            }
            if !self.comparison.rows.is_empty() {
                out.table(self.comparison);
            }
        }
        for s in &self.sections {
            let r = s.result;
            out.study_heading(r);
            if let Some(e) = &r.error {
                out.study_failed(e);
                continue;
            }
            out.findings(r);
            if let Some(m) = s.method {
                out.method(m);
            }
            for (f, svg) in &s.figures {
                out.figure(f, *svg);
            }
            for t in &r.tables {
                out.table(t);
            }
            out.run_time(r.elapsed_s);
        }
        out.finish()
    }
}

/// `report.md`.
#[derive(Default)]
struct Markdown(String);

impl Render for Markdown {
    fn head(&mut self, doc: &Doc<'_>) {
        self.0.push_str(&format!("# {}\n\n", doc.title));
        self.0.push_str(&doc.verdict.to_markdown());
    }
    fn provenance(&mut self, info: &RunInfo) {
        self.0.push_str(&format!(
            "paradyn {} — batch `{}`, base scenario `{}`. Inputs as run: `inputs/`.\n\n",
            info.tool_version, info.batch_path, info.scenario_path
        ));
    }
    fn overrides(&mut self, overrides: &[(&str, String)]) {
        let o: Vec<String> = overrides.iter().map(|(p, v)| format!("`{p} = {v}`")).collect();
        self.0.push_str(&format!("Overrides: {}\n\n", o.join(", ")));
    }
    fn paragraph(&mut self, text: &str) {
        self.0.push_str(&format!("{text}\n\n"));
    }
    fn failures(&mut self, failed: &[&StudyResult], figure_errors: &[String]) {
        if !failed.is_empty() {
            self.0.push_str("**Failed studies:**\n\n");
            for r in failed {
                self.0.push_str(&format!(
                    "- {} ({}): {}\n",
                    r.name,
                    r.kind,
                    r.error.clone().unwrap_or_default()
                ));
            }
            self.0.push('\n');
        }
        for e in figure_errors {
            self.0.push_str(&format!("**Figure not drawn:** {e}\n\n"));
        }
    }
    fn notes_heading(&mut self) {
        self.0.push_str("## Notes\n\n");
    }
    fn study_heading(&mut self, r: &StudyResult) {
        self.0.push_str(&format!("## {} ({})\n\n", r.name, r.kind));
    }
    fn study_failed(&mut self, error: &str) {
        self.0.push_str(&format!("**Failed:** {error}\n\n"));
    }
    fn findings(&mut self, r: &StudyResult) {
        for f in &r.findings {
            self.0.push_str(&format!("- {f}\n"));
        }
        if r.failed_items > 0 {
            self.0
                .push_str(&format!("- {} items failed, e.g.:\n", r.failed_items));
            for e in &r.failure_examples {
                self.0.push_str(&format!("  - {e}\n"));
            }
        }
        self.0.push('\n');
    }
    fn method(&mut self, text: &str) {
        self.paragraph(text);
    }
    fn figure(&mut self, f: &figure::Figure, _svg: Option<&str>) {
        self.0
            .push_str(&format!("![{}](figures/{}.svg)\n\n", f.title, f.name));
        if !f.caption.is_empty() {
            self.0.push_str(&format!("*{}*\n\n", f.caption));
        }
    }
    fn table(&mut self, t: &Table) {
        self.0.push_str(&t.to_markdown());
    }
    fn run_time(&mut self, seconds: f64) {
        self.0.push_str(&format!("{}\n\n", run_time_words(seconds)));
    }
    fn finish(self) -> String {
        self.0
    }
}

/// `report.html`: self-contained (inline CSS and SVG, one small script).
#[derive(Default)]
struct Html(String);

impl Render for Html {
    fn head(&mut self, doc: &Doc<'_>) {
        self.0
            .push_str("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">");
        self.0.push_str(&format!(
            "<title>{}</title><style>{CSS}</style></head><body>\n",
            esc(doc.title)
        ));
        self.0.push_str(&format!("<h1>{}</h1>\n", esc(doc.title)));
        self.0.push_str(&doc.verdict.to_html());
    }
    fn provenance(&mut self, info: &RunInfo) {
        self.0.push_str(&format!(
            "<p>paradyn {} — batch <code>{}</code>, base scenario <code>{}</code>. Inputs as run: <a href=\"inputs/manifest.json\">inputs/</a>; all numbers: <a href=\"summary.json\">summary.json</a>.</p>\n",
            esc(&info.tool_version),
            esc(&info.batch_path),
            esc(&info.scenario_path)
        ));
    }
    fn overrides(&mut self, overrides: &[(&str, String)]) {
        let o: Vec<String> = overrides
            .iter()
            .map(|(p, v)| format!("<code>{} = {}</code>", esc(p), esc(v)))
            .collect();
        self.0.push_str(&format!("<p>Overrides: {}</p>\n", o.join(", ")));
    }
    fn paragraph(&mut self, text: &str) {
        self.0.push_str(&format!("<p>{}</p>\n", esc(text)));
    }
    fn failures(&mut self, failed: &[&StudyResult], figure_errors: &[String]) {
        if failed.is_empty() && figure_errors.is_empty() {
            return;
        }
        self.0.push_str("<div class=\"failed\"><b>Failed:</b><ul>");
        for r in failed {
            self.0.push_str(&format!(
                "<li>{} ({}): {}</li>",
                esc(&r.name),
                esc(&r.kind),
                esc(&r.error.clone().unwrap_or_default())
            ));
        }
        for e in figure_errors {
            self.0.push_str(&format!("<li>{}</li>", esc(e)));
        }
        self.0.push_str("</ul></div>\n");
    }
    fn contents(&mut self, doc: &Doc<'_>) {
        self.0.push_str("<h2>Contents</h2><ul>");
        if doc.has_notes() {
            self.0.push_str("<li><a href=\"#notes\">Notes</a></li>");
        }
        for s in &doc.sections {
            let r = s.result;
            self.0.push_str(&format!(
                "<li><a href=\"#study-{0}\">{0}</a> ({1}){2}</li>",
                esc(&r.name),
                esc(&r.kind),
                if r.status == Status::Failed {
                    " — failed"
                } else {
                    ""
                }
            ));
        }
        self.0.push_str("</ul>\n");
    }
    fn notes_heading(&mut self) {
        self.0.push_str("<h2 id=\"notes\">Notes</h2>\n");
    }
    fn study_heading(&mut self, r: &StudyResult) {
        self.0.push_str(&format!(
            "<h2 id=\"study-{0}\">{0} <small>({1})</small></h2>\n",
            esc(&r.name),
            esc(&r.kind)
        ));
    }
    fn study_failed(&mut self, error: &str) {
        self.0.push_str(&format!(
            "<p class=\"failed\"><b>Failed:</b> {}</p>\n",
            esc(error)
        ));
    }
    fn findings(&mut self, r: &StudyResult) {
        self.0.push_str("<ul>");
        for f in &r.findings {
            self.0.push_str(&format!("<li>{}</li>", esc(f)));
        }
        if r.failed_items > 0 {
            self.0
                .push_str(&format!("<li>{} items failed, e.g.:<ul>", r.failed_items));
            for e in &r.failure_examples {
                self.0.push_str(&format!("<li>{}</li>", esc(e)));
            }
            self.0.push_str("</ul></li>");
        }
        self.0.push_str("</ul>\n");
    }
    fn method(&mut self, text: &str) {
        self.0
            .push_str(&format!("<p class=\"method\">{}</p>\n", esc(text)));
    }
    fn figure(&mut self, f: &figure::Figure, svg: Option<&str>) {
        // A figure that could not be drawn is listed under "Failed" at the top.
        let Some(svg) = svg else { return };
        self.0.push_str(&format!(
            "<figure id=\"fig-{}\">{}<figcaption>{} <a href=\"figures/{}.svg\">figures/{}.svg</a></figcaption></figure>\n",
            esc(&f.name),
            strip_xml_decl(svg),
            esc(&f.caption),
            esc(&f.name),
            esc(&f.name)
        ));
    }
    fn table(&mut self, t: &Table) {
        self.0.push_str(&t.to_html());
    }
    fn run_time(&mut self, seconds: f64) {
        self.0
            .push_str(&format!("<p class=\"note\">{}</p>\n", run_time_words(seconds)));
    }
    fn finish(mut self) -> String {
        self.0
            .push_str(&format!("<script>{SCRIPT}</script>\n</body></html>\n"));
        self.0
    }
}

const CSS: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{font-size:1.7em}h2{margin-top:2em;border-bottom:1px solid #ccc}\
.table{overflow-x:auto}table{border-collapse:collapse;font-size:.85em;margin:.5em 0}th,td{border:1px solid #ccc;padding:2px 6px}th{background:#f3f3f3}\
td.n{text-align:right;font-variant-numeric:tabular-nums}.caption{margin-bottom:0}.note{font-size:.85em;color:#555}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.85em;color:#555}\
.failed{background:#fee;border:1px solid #c33;padding:.5em}.method{font-size:.9em;color:#333;background:#f8f8f8;padding:.5em}\
.verdict{border:2px solid #888;padding:.3em 1em;margin:1em 0}.verdict.fail{border-color:#c33;background:#fff6f6}.verdict.pass{border-color:#393;background:#f5fff5}\
.verdict h2{margin-top:.3em;border:none}td.fail{color:#c33;font-weight:bold}td.pass{color:#393;font-weight:bold}\
@page{margin:12mm}\
@media print{body{max-width:none;margin:0;padding:0;font-size:10pt}.table{overflow:visible}\
table{width:100%;table-layout:fixed;font-size:7pt}th,td{overflow-wrap:anywhere;word-break:break-word;padding:1px 3px}\
tr,figure,.verdict li{break-inside:avoid}h2{break-after:avoid}figure svg{max-height:120mm;width:auto}}";

/// Checks every inline figure has a size and drawn content, and records the result on <body>
/// (`data-figures="ok"`, `data-figures-count`), for the headless-browser test.
const SCRIPT: &str = "(function(){var s=document.querySelectorAll('figure svg');var bad=0;\
for(var i=0;i<s.length;i++){var r=s[i].getBoundingClientRect();var k=s[i].querySelectorAll('path,polyline,line,circle,rect,text').length;\
if(!(r.width>0&&r.height>0&&k>0)){bad++;s[i].setAttribute('data-drawn','no');}else{s[i].setAttribute('data-drawn','yes');}}\
document.body.setAttribute('data-figures',bad===0?'ok':'bad');document.body.setAttribute('data-figures-count',String(s.length));\
document.body.setAttribute('data-figures-bad',String(bad));\
var v=document.querySelector('section');var h=v&&v.querySelector('h2');if(v&&h){var b=h.getBoundingClientRect();\
document.body.setAttribute('data-first-section',v.id);document.body.setAttribute('data-first-section-heading-bottom',String(Math.ceil(b.bottom+window.scrollY)));\
document.body.setAttribute('data-viewport',window.innerWidth+'x'+window.innerHeight);}})();";

fn strip_xml_decl(svg: &str) -> &str {
    match svg.find("<svg") {
        Some(i) => &svg[i..],
        None => svg,
    }
}
