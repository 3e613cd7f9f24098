//! The charts of the report and the analyses, drawn by plotters into SVG text: training
//! curves, horizontal bars per task (grouped or stacked), and a labelled scatter.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::ReportError;

/// Colours of the series, in order (colour-blind-safe Tableau 10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(78, 121, 167),
    RGBColor(242, 142, 43),
    RGBColor(225, 87, 89),
    RGBColor(118, 183, 178),
    RGBColor(89, 161, 79),
    RGBColor(237, 201, 72),
    RGBColor(176, 122, 161),
    RGBColor(255, 157, 167),
    RGBColor(156, 117, 95),
    RGBColor(186, 176, 172),
];

/// The `i`-th colour of the palette (it wraps).
pub fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn plot_err(e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot(e.to_string())
}

fn svg(
    width: u32,
    height: u32,
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), ReportError>,
) -> Result<String, ReportError> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        draw(&root)?;
        root.present().map_err(plot_err)?;
    }
    Ok(out)
}

/// Lines `(name, points)` over a shared x axis.
pub fn lines(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, ReportError> {
    let pts = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return Err(ReportError::Plot(format!("{title}: no points")));
    }
    let y0 = y0.min(0.0);
    let (x1, y1) = (if x1 > x0 { x1 } else { x0 + 1.0 }, if y1 > y0 { y1 * 1.05 } else { y0 + 1.0 });
    svg(640, 360, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(plot_err)?;
        for (i, (name, p)) in series.iter().enumerate() {
            let c = colour(i);
            chart
                .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
            chart.draw_series(p.iter().map(|&(x, y)| Circle::new((x, y), 3, c.filled()))).map_err(plot_err)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    })
}

/// A chart with `rows` as labelled horizontal rows (the first at the top) over `x`.
fn row_chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    x_desc: &str,
    rows: &[String],
) -> Result<ChartContext<'a, SVGBackend<'b>, Xy>, ReportError> {
    let n = rows.len();
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(300)
        .build_cartesian_2d(x, 0.0..n as f64)
        .map_err(plot_err)?;
    let labels: Vec<String> = rows.iter().map(|r| short(r, 44)).collect();
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(n * 2 + 1)
        .y_label_formatter(&|y| {
            let i = y.floor();
            if (y - i - 0.5).abs() < 0.01 && i >= 0.0 && (i as usize) < n {
                labels[n - 1 - i as usize].clone()
            } else {
                String::new()
            }
        })
        .x_desc(x_desc)
        .draw()
        .map_err(plot_err)?;
    Ok(chart)
}

/// The coordinates of every chart here.
type Xy = Cartesian2d<RangedCoordf64, RangedCoordf64>;

/// Draws the series' legend at `position`.
fn legend<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Xy>,
    position: SeriesLabelPosition,
) -> Result<(), ReportError> {
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .draw()
        .map_err(plot_err)
}

/// Height of a chart with `n` rows of horizontal bars.
fn bar_height(n: usize) -> u32 {
    (90 + 26 * n as u32).max(160)
}

fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n { s.to_string() } else { s.chars().take(n - 1).collect::<String>() + "…" }
}

/// Horizontal bars, one group per row label, one bar per series (`None`: no bar), on a 0–100 %
/// axis.
pub fn grouped_bars(
    title: &str,
    rows: &[String],
    series: &[(String, Vec<Option<f64>>)],
) -> Result<String, ReportError> {
    if rows.is_empty() || series.is_empty() {
        return Err(ReportError::Plot(format!("{title}: nothing to draw")));
    }
    let n = rows.len();
    let k = series.len() as f64;
    svg(760, bar_height(n) + 20 * series.len() as u32, |root| {
        let mut chart = row_chart(root, title, 0.0..100.0, "success, %", rows)?;
        for (si, (name, vals)) in series.iter().enumerate() {
            let c = colour(si);
            let bars = vals.iter().enumerate().take(n).filter_map(|(ri, v)| {
                let v = (*v)?;
                let row = (n - 1 - ri) as f64;
                let lo = row + 0.1 + 0.8 * si as f64 / k;
                let hi = row + 0.1 + 0.8 * (si as f64 + 1.0) / k;
                Some(Rectangle::new([(0.0, lo), (v.clamp(0.0, 100.0), hi)], c.filled()))
            });
            chart
                .draw_series(bars)
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    })
}

/// Horizontal stacked bars: per row, the counts of each part (`parts[j].1[row]`), on a count axis.
pub fn stacked_bars(
    title: &str,
    x_desc: &str,
    rows: &[String],
    parts: &[(String, Vec<f64>)],
) -> Result<String, ReportError> {
    if rows.is_empty() || parts.is_empty() {
        return Err(ReportError::Plot(format!("{title}: nothing to draw")));
    }
    let n = rows.len();
    let total =
        (0..n).map(|r| parts.iter().map(|(_, v)| v.get(r).copied().unwrap_or(0.0)).sum::<f64>()).fold(1.0, f64::max);
    svg(760, bar_height(n) + 20 * parts.len() as u32, |root| {
        let mut chart = row_chart(root, title, 0.0..total * 1.05, x_desc, rows)?;
        let mut start = vec![0.0; n];
        for (pi, (name, vals)) in parts.iter().enumerate() {
            let c = colour(pi);
            let mut bars = Vec::new();
            for (ri, s) in start.iter_mut().enumerate().take(n) {
                let v = vals.get(ri).copied().unwrap_or(0.0);
                if v > 0.0 {
                    let row = (n - 1 - ri) as f64;
                    bars.push(Rectangle::new([(*s, row + 0.15), (*s + v, row + 0.85)], c.filled()));
                }
                *s += v;
            }
            chart
                .draw_series(bars)
                .map_err(plot_err)?
                .label(name.as_str())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], c.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::LowerRight)
    })
}

/// Points `(x, y, group)` coloured by group, with the groups' names in the legend.
pub fn scatter(title: &str, points: &[(f64, f64, usize)], groups: &[String]) -> Result<String, ReportError> {
    if points.is_empty() {
        return Err(ReportError::Plot(format!("{title}: no points")));
    }
    let span = |f: fn(&(f64, f64, usize)) -> f64| {
        let lo = points.iter().map(f).fold(f64::MAX, f64::min);
        let hi = points.iter().map(f).fold(f64::MIN, f64::max);
        let pad = ((hi - lo) * 0.08).max(0.05);
        (lo - pad)..(hi + pad)
    };
    let (xr, yr) = (span(|p| p.0), span(|p| p.1));
    svg(640, 520, |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(xr, yr)
            .map_err(plot_err)?;
        chart.configure_mesh().x_desc("MDS 1").y_desc("MDS 2").draw().map_err(plot_err)?;
        for (gi, g) in groups.iter().enumerate() {
            let c = colour(gi);
            chart
                .draw_series(points.iter().filter(|p| p.2 == gi).map(|&(x, y, _)| Circle::new((x, y), 5, c.filled())))
                .map_err(plot_err)?
                .label(short(g, 40))
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, c.filled()));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)
    })
}
