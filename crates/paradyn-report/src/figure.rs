//! Figures: a study describes a figure as data ([`Figure`]: series, markers, axis labels with
//! units) and this module draws it as SVG with plotters' SVG backend. Keeping the description
//! as data lets `--resume` redraw the figures of stored studies, and keeps the studies free of
//! drawing code. Text is written as SVG `<text>` (no font files are read).
use plotters::coord::Shift;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Style {
    Line,
    Dashed,
    /// Small filled circles (a scatter).
    Dots,
    /// Larger hollow circles with the label written beside each point (stage markers).
    Markers,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Series {
    /// Legend entry; empty for none.
    pub label: String,
    pub style: Style,
    /// Index into the palette.
    pub color: usize,
    pub points: Vec<(f64, f64)>,
    /// Per-point labels for `Markers`.
    #[serde(default)]
    pub point_labels: Vec<String>,
}

/// A vertical (`x`) or horizontal (`y`) reference line with a label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rule {
    pub at: f64,
    pub label: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// File name without extension: `figures/NAME.svg`.
    pub name: String,
    pub title: String,
    /// Axis labels with units: `"time (s)"`.
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    #[serde(default)]
    pub x_rules: Vec<Rule>,
    #[serde(default)]
    pub y_rules: Vec<Rule>,
    /// Caption under the figure in the report.
    #[serde(default)]
    pub caption: String,
    /// Start the y axis at zero when the data are positive.
    #[serde(default)]
    pub y_from_zero: bool,
}

impl Figure {
    pub fn new(name: impl Into<String>, title: impl Into<String>, x_label: &str, y_label: &str) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            x_rules: Vec::new(),
            y_rules: Vec::new(),
            caption: String::new(),
            y_from_zero: false,
        }
    }

    pub fn line(mut self, label: &str, color: usize, points: Vec<(f64, f64)>) -> Self {
        self.series.push(Series {
            label: label.into(),
            style: Style::Line,
            color,
            points,
            point_labels: Vec::new(),
        });
        self
    }

    pub fn push(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
}

/// Colour-blind-safe palette (Okabe–Ito), then greys.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(120, 120, 120),
    RGBColor(0, 0, 0),
];

pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Width and height of every figure (px).
pub const SIZE: (u32, u32) = (820, 480);

fn plot_err<E: std::fmt::Debug>(name: &str) -> impl Fn(E) -> Error + '_ {
    move |e| Error::Plot {
        figure: name.to_string(),
        message: format!("{e:?}"),
    }
}

/// Data range with a margin; a degenerate range is widened so the axis can be drawn.
fn range(values: impl Iterator<Item = f64>, from_zero: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if from_zero && lo > 0.0 {
        lo = 0.0;
    }
    if hi - lo <= 1e-12 * hi.abs().max(1.0) {
        let w = hi.abs().max(1.0) * 0.05;
        return (lo - w, hi + w);
    }
    let pad = (hi - lo) * 0.04;
    let lo2 = if from_zero && lo >= 0.0 { lo } else { lo - pad };
    (lo2, hi + pad)
}

/// Draw `fig` as an SVG document.
pub fn render(fig: &Figure) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        draw(fig, &root)?;
        root.present().map_err(plot_err(&fig.name))?;
    }
    Ok(svg)
}

fn draw(fig: &Figure, root: &DrawingArea<SVGBackend<'_>, Shift>) -> Result<()> {
    let e = plot_err(&fig.name);
    root.fill(&WHITE).map_err(&e)?;
    let xs = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.0))
        .chain(fig.x_rules.iter().map(|r| r.at));
    let ys = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(fig.y_rules.iter().map(|r| r.at));
    let (x0, mut x1) = range(xs, false);
    // Room on the right for the labels of markers.
    if fig
        .series
        .iter()
        .any(|s| s.style == Style::Markers && !s.point_labels.is_empty())
    {
        x1 += (x1 - x0) * 0.1;
    }
    let (y0, y1) = range(ys, fig.y_from_zero);
    let mut chart = ChartBuilder::on(root)
        .caption(&fig.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .axis_desc_style(("sans-serif", 15))
        .label_style(("sans-serif", 13))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .map_err(&e)?;
    let grey = RGBColor(110, 110, 110);
    for r in &fig.x_rules {
        chart
            .draw_series(DashedLineSeries::new(
                vec![(r.at, y0), (r.at, y1)],
                6,
                4,
                grey.stroke_width(1),
            ))
            .map_err(&e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                r.label.clone(),
                (r.at, y1),
                ("sans-serif", 12).into_font().color(&grey),
            )))
            .map_err(&e)?;
    }
    for r in &fig.y_rules {
        let red = RGBColor(200, 30, 30);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(x0, r.at), (x1, r.at)],
                8,
                4,
                red.stroke_width(1),
            ))
            .map_err(&e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                r.label.clone(),
                (x0, r.at),
                ("sans-serif", 12).into_font().color(&red),
            )))
            .map_err(&e)?;
    }
    let mut any_label = false;
    for s in &fig.series {
        let c = color(s.color);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let anno = match s.style {
            Style::Line => chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(&e)?,
            Style::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, c.stroke_width(2)))
                .map_err(&e)?,
            Style::Dots => chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 2, c.mix(0.5).filled())))
                .map_err(&e)?,
            Style::Markers => {
                for (p, l) in pts.iter().zip(&s.point_labels) {
                    chart
                        .plotting_area()
                        .draw(
                            &(EmptyElement::at(*p)
                                + Text::new(l.clone(), (8, -14), ("sans-serif", 12).into_font().color(&c))),
                        )
                        .map_err(&e)?;
                }
                chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 5, c.stroke_width(2))))
                    .map_err(&e)?
            }
        };
        if !s.label.is_empty() {
            any_label = true;
            match s.style {
                Style::Dots | Style::Markers => {
                    anno.label(s.label.clone())
                        .legend(move |(x, y)| Circle::new((x + 10, y), 4, c.filled()));
                }
                _ => {
                    anno.label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
                }
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(&e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_parseable_svg_with_labels() {
        let fig = Figure::new("f", "Speed & time", "time (s)", "speed (m/s)")
            .line(
                "speed",
                0,
                (0..50).map(|i| (i as f64, (i as f64).sqrt())).collect(),
            )
            .push(Series {
                label: "events".into(),
                style: Style::Markers,
                color: 1,
                points: vec![(9.0, 3.0)],
                point_labels: vec!["timer1 <9 s>".into()],
            });
        let mut fig = fig;
        fig.x_rules.push(Rule {
            at: 12.0,
            label: "rocket".into(),
        });
        fig.y_rules.push(Rule {
            at: 5.0,
            label: "limit".into(),
        });
        let svg = render(&fig).unwrap();
        let doc = roxmltree::Document::parse(&svg).unwrap();
        assert_eq!(doc.root_element().tag_name().name(), "svg");
        assert!(svg.contains("time (s)") && svg.contains("speed (m/s)"));
        assert!(svg.contains("Speed &amp; time"));
    }

    #[test]
    fn empty_and_degenerate_data_still_draw() {
        let fig = Figure::new("e", "empty", "x", "y");
        roxmltree::Document::parse(&render(&fig).unwrap()).unwrap();
        let fig = Figure::new("d", "one point", "x", "y").line("", 0, vec![(1.0, 1.0), (1.0, 1.0)]);
        roxmltree::Document::parse(&render(&fig).unwrap()).unwrap();
    }
}
