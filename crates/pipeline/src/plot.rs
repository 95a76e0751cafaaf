//! SVG figures of timings (plotters, SVG backend): lines with min-max bands, scattered samples,
//! and a legend in its own column to the right of the axes, so that it never covers data.

use plotters::prelude::*;

/// One series of a figure.
#[derive(Debug, Clone, Default)]
pub(crate) struct Series {
    /// Legend text.
    pub label: String,
    /// The line, in x order.
    pub line: Vec<(f64, f64)>,
    /// A shaded band `(x, low, high)`, in x order (empty for none).
    pub band: Vec<(f64, f64, f64)>,
    /// Samples drawn as dots.
    pub dots: Vec<(f64, f64)>,
    /// Thin line (a secondary series).
    pub thin: bool,
}

/// A figure: a title, axis labels and series.
#[derive(Debug, Clone)]
pub(crate) struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

/// Width of the whole figure and of the legend column, pixels.
const SIZE: (u32, u32) = (1000, 560);
const LEGEND_WIDTH: u32 = 300;

/// Renders the figure as SVG text. A figure with nothing to draw gives a minimal SVG saying so.
pub(crate) fn svg(figure: &Figure) -> String {
    let mut text = String::new();
    let drawn = draw(&mut text, figure);
    if drawn.is_err() || text.is_empty() {
        return "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"400\" height=\"40\"><text x=\"10\" y=\"25\">no timings to plot</text></svg>\n".to_owned();
    }
    text
}

fn draw(text: &mut String, fig: &Figure) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<std::io::Error>| e.to_string();
    let xs = || {
        fig.series.iter().flat_map(|s| {
            s.line.iter().map(|p| p.0).chain(s.band.iter().map(|b| b.0)).chain(s.dots.iter().map(|p| p.0))
        })
    };
    let ys = || {
        fig.series.iter().flat_map(|s| {
            s.line.iter().map(|p| p.1).chain(s.band.iter().map(|b| b.2)).chain(s.dots.iter().map(|p| p.1))
        })
    };
    let (mut x0, mut x1) = xs().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !x0.is_finite() {
        return Err("no data".to_owned());
    }
    if x1 <= x0 {
        x0 -= 0.5;
        x1 += 0.5;
    }
    let pad = 0.03 * (x1 - x0);
    let y1 = ys().fold(0.0f64, f64::max);
    let y1 = if y1 > 0.0 { y1 * 1.08 } else { 1.0 };
    let root = SVGBackend::with_string(text, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let (plot, legend) = root.split_horizontally(SIZE.0 - LEGEND_WIDTH);
    let mut chart = ChartBuilder::on(&plot)
        .caption(&fig.title, ("sans-serif", 20))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d((x0 - pad)..(x1 + pad), 0.0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(&fig.x_label)
        .y_desc(&fig.y_label)
        .x_label_formatter(&|x| tick(*x))
        .axis_desc_style(("sans-serif", 16))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    for (i, s) in fig.series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        if !s.band.is_empty() {
            let outline: Vec<(f64, f64)> =
                s.band.iter().map(|b| (b.0, b.2)).chain(s.band.iter().rev().map(|b| (b.0, b.1))).collect();
            chart.draw_series(std::iter::once(Polygon::new(outline, color.mix(0.18).filled()))).map_err(e)?;
        }
        let stroke = ShapeStyle { color, filled: false, stroke_width: if s.thin { 1 } else { 2 } };
        chart.draw_series(LineSeries::new(s.line.iter().copied(), stroke)).map_err(e)?;
        chart.draw_series(s.dots.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(e)?;
        let y = 40 + 24 * i as i32;
        legend.draw(&PathElement::new(vec![(8, y), (32, y)], stroke)).map_err(e)?;
        legend.draw(&Text::new(s.label.clone(), (40, y - 7), ("sans-serif", 14))).map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

/// An axis tick to six decimals, trailing zeros dropped: `5000`, not `5000.0`, and `0.6`,
/// not the `0.6000000000000001` that stepping by 0.2 gives.
fn tick(x: f64) -> String {
    let text = format!("{x:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_owned() } else { text.to_owned() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn legend_sits_right_of_the_axes_and_bands_are_drawn() {
        let fig = Figure {
            title: "t".into(),
            x_label: "faces".into(),
            y_label: "seconds".into(),
            series: vec![Series {
                label: "decimate".into(),
                line: vec![(0.0, 1.0), (1.0, 2.0)],
                band: vec![(0.0, 0.5, 1.5), (1.0, 1.5, 2.5)],
                dots: vec![(0.5, 1.2)],
                thin: false,
            }],
        };
        let text = svg(&fig);
        assert!(text.contains("polygon") && text.contains("circle") && text.contains("polyline"), "{text}");
        // The legend's text starts at x >= the plot's width: outside every axis.
        let at = text.find("\ndecimate\n").unwrap();
        let tag = &text[text[..at].rfind("<text").unwrap()..at];
        let x: f64 = tag.split("x=\"").nth(1).unwrap().split('"').next().unwrap().parse().unwrap();
        assert!(x >= f64::from(SIZE.0 - LEGEND_WIDTH), "{tag}");
        assert!(svg(&Figure { series: Vec::new(), ..fig }).contains("no timings"));
        assert_eq!(
            [tick(5000.0), tick(0.6000000000000001), tick(-0.0), tick(2.5e-4)],
            ["5000", "0.6", "0", "0.00025"]
        );
    }
}
