//! The study's SVG plot: median cold time of each stage, and the median warm total, against
//! the first swept key (plotters, SVG backend, line series).

use plotters::prelude::*;

use crate::Stage;
use crate::study::{StudyReport, median, numeric};

/// One line of the plot.
struct Line {
    label: String,
    points: Vec<(f64, f64)>,
    dashed: bool,
}

/// The lines: for each x value of the first swept key, the median over every sample at that
/// x (so a stage that does not depend on the other keys is one clean curve).
fn lines(report: &StudyReport) -> (String, Vec<Line>) {
    let xkey = report.sweeps.first().map_or_else(String::new, |s| s.key.clone());
    let xs: Vec<(String, f64)> = report
        .sweeps
        .first()
        .map(|s| {
            s.values
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    let t = crate::study::value_text_pub(v);
                    let x = numeric(&t).unwrap_or(i as f64);
                    (t, x)
                })
                .collect()
        })
        .unwrap_or_default();
    let mut out = Vec::new();
    let series = Stage::ALL.iter().map(|s| (s.name().to_owned(), "cold", false)).chain([(
        "total".to_owned(),
        "warm",
        true,
    )]);
    for (stage, pass, dashed) in series {
        let mut points = Vec::new();
        for (text, x) in &xs {
            let samples: Vec<f64> = report
                .rows
                .iter()
                .filter(|r| r.stage == stage && r.pass == pass && r.values.first() == Some(text))
                .filter(|r| {
                    pass == "warm" || matches!(r.cache.as_str(), "miss" | "forced" | "recovered" | "-")
                })
                .map(|r| r.wall_s)
                .collect();
            if let Some(m) = median(samples) {
                points.push((*x, m));
            }
        }
        if !points.is_empty() {
            let label = if pass == "warm" { "warm total".to_owned() } else { format!("{stage} (cold)") };
            out.push(Line { label, points, dashed });
        }
    }
    (xkey, out)
}

/// Renders the plot as SVG text. A failure to draw (which the SVG backend only reports for
/// empty data) gives a minimal SVG saying so.
pub fn svg(report: &StudyReport) -> String {
    let mut text = String::new();
    let (xkey, lines) = lines(report);
    let drawn = draw(&mut text, &xkey, &lines);
    if drawn.is_err() || text.is_empty() {
        return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"400\" height=\"40\"><text x=\"10\" y=\"25\">no timings to plot</text></svg>\n".to_owned();
    }
    text
}

fn draw(text: &mut String, xkey: &str, lines: &[Line]) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    let all = || lines.iter().flat_map(|l| l.points.iter());
    let (mut x0, mut x1) =
        all().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let y1 = all().fold(0.0f64, |a, p| a.max(p.1));
    if !x0.is_finite() {
        return Err("no data".to_owned());
    }
    if x1 <= x0 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    let y1 = if y1 > 0.0 { y1 * 1.1 } else { 1.0 };
    let root = SVGBackend::with_string(text, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("time per stage against {xkey}"), ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(e)?;
    chart.configure_mesh().x_desc(xkey).y_desc("seconds (median)").draw().map_err(e)?;
    for (i, l) in lines.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        let style = ShapeStyle { color, filled: false, stroke_width: if l.dashed { 1 } else { 2 } };
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), style))
            .map_err(e)?
            .label(l.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw().map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
