//! x–y plots: lines, points and error bars on linear or logarithmic axes.

use super::axes::{axis_range, drawing, finite, mesh, positive, text_px};
use super::canvas::{Area, Canvas, PixelRect};
use super::colour;
use super::font::{self, FAMILY};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
pub enum SeriesStyle {
    Line,
    Points,
    LineAndPoints,
}

/// One curve of an [`XYPlot`]; `yerr` (one ± half-width per point) draws
/// error bars; an empty `label` keeps the series out of the legend.
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub yerr: Option<Vec<f64>>,
    pub style: SeriesStyle,
}

/// Several series against common axes, each axis optionally logarithmic.
pub struct XYPlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
}

/// Where data lands in the image: the plotting area and its axis ranges.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frame {
    pub rect: PixelRect,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub log_x: bool,
    pub log_y: bool,
}

impl Frame {
    /// The pixel of data point (x, y), as plotters maps it (within a pixel).
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let t = |v: f64, (lo, hi): (f64, f64), log: bool| {
            if log {
                (v.ln() - lo.ln()) / (hi.ln() - lo.ln())
            } else {
                (v - lo) / (hi - lo)
            }
        };
        let r = self.rect;
        (
            r.x0 + (t(x, self.x, self.log_x) * (r.width() - 1) as f64).round() as i32,
            r.y1 - 1 - (t(y, self.y, self.log_y) * (r.height() - 1) as f64).round() as i32,
        )
    }
}

/// Writes `plot` as a `width`×`height` PNG at `path`.
pub fn xy_png(plot: &XYPlot, path: &Path, width: u32, height: u32) -> Result<(), String> {
    render(plot, width, height)?.0.write_png(path)
}

fn check(plot: &XYPlot) -> Result<(), String> {
    let what = format!("plot '{}'", plot.title);
    if plot.series.is_empty() {
        return Err(format!("{what}: no series to draw"));
    }
    for s in &plot.series {
        let what = format!("{what}, series '{}'", s.label);
        if s.x.len() != s.y.len() {
            return Err(format!(
                "{what}: {} x values but {} y values",
                s.x.len(),
                s.y.len()
            ));
        }
        if s.x.is_empty() {
            return Err(format!("{what}: no points"));
        }
        finite(&what, "x", &s.x)?;
        finite(&what, "y", &s.y)?;
        if plot.log_x {
            positive(&what, "x", &s.x)?;
        }
        if plot.log_y {
            positive(&what, "y", &s.y)?;
        }
        if let Some(e) = &s.yerr {
            if e.len() != s.y.len() {
                return Err(format!(
                    "{what}: {} error bars for {} points",
                    e.len(),
                    s.y.len()
                ));
            }
            finite(&what, "yerr", e)?;
            if let Some(i) = e.iter().position(|&v| v < 0.0) {
                return Err(format!("{what}: yerr[{i}] = {} is negative", e[i]));
            }
        }
    }
    Ok(())
}

pub(crate) fn render(plot: &XYPlot, width: u32, height: u32) -> Result<(Canvas, Frame), String> {
    check(plot)?;
    font::ensure()?;
    let xs = plot.series.iter().flat_map(|s| s.x.iter().copied());
    let ys = plot.series.iter().flat_map(|s| {
        let e = s.yerr.as_deref();
        s.y.iter().enumerate().flat_map(move |(i, &y)| {
            let d = e.map_or(0.0, |e| e[i]);
            [y - d, y + d]
        })
    });
    let what = |a: &str| format!("plot '{}': no finite {a} values", plot.title);
    let xr = axis_range(xs, plot.log_x).ok_or_else(|| what("x"))?;
    let yr = axis_range(ys, plot.log_y).ok_or_else(|| what("y"))?;
    let mut canvas = Canvas::new(&format!("plot '{}'", plot.title), width, height)?;
    let px = text_px(width, height);
    let rect = canvas.draw(|root| {
        let (x, y) = (xr.0..xr.1, yr.0..yr.1);
        match (plot.log_x, plot.log_y) {
            (false, false) => draw(root, plot, x, y, yr, px),
            (true, false) => draw(root, plot, x.log_scale(), y, yr, px),
            (false, true) => draw(root, plot, x, y.log_scale(), yr, px),
            (true, true) => draw(root, plot, x.log_scale(), y.log_scale(), yr, px),
        }
    })?;
    let frame = Frame {
        rect,
        x: xr,
        y: yr,
        log_x: plot.log_x,
        log_y: plot.log_y,
    };
    Ok((canvas, frame))
}

fn draw<X, Y>(
    root: &Area,
    plot: &XYPlot,
    xr: X,
    yr: Y,
    y_lim: (f64, f64),
    px: f64,
) -> Result<PixelRect, String>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, (FAMILY, px * 1.3))
        .margin((px * 0.8) as u32)
        .x_label_area_size((px * 3.2) as u32)
        .y_label_area_size((px * 5.5) as u32)
        .build_cartesian_2d(xr, yr)
        .map_err(drawing)?;
    mesh(&mut chart, &plot.x_label, &plot.y_label, px, true)?;
    let line_w = (px / 8.0).ceil() as u32;
    let radius = (px / 3.5).ceil() as i32;
    let cap = radius + 1;
    for (i, s) in plot.series.iter().enumerate() {
        let [r, g, b] = colour::series(i);
        let c = RGBColor(r, g, b);
        let pts: Vec<(f64, f64)> = s.x.iter().copied().zip(s.y.iter().copied()).collect();
        if let Some(e) = &s.yerr {
            // Error bars reaching below a logarithmic axis end at its bottom.
            let lo = |v: f64| if v <= y_lim.0 { y_lim.0 } else { v };
            let stroke = c.stroke_width(line_w);
            chart
                .draw_series(pts.iter().zip(e).map(|(&(x, y), &e)| {
                    PathElement::new(vec![(x, lo(y - e)), (x, y + e)], stroke)
                }))
                .map_err(drawing)?;
            let ends = pts
                .iter()
                .zip(e)
                .flat_map(|(&(x, y), &e)| [(x, lo(y - e)), (x, y + e)]);
            chart
                .draw_series(ends.map(|p| {
                    EmptyElement::at(p) + PathElement::new(vec![(-cap, 0), (cap, 0)], stroke)
                }))
                .map_err(drawing)?;
        }
        let line = matches!(s.style, SeriesStyle::Line | SeriesStyle::LineAndPoints);
        let points = matches!(s.style, SeriesStyle::Points | SeriesStyle::LineAndPoints);
        if line {
            // Thin when denser than every other pixel column, where width hides
            // the shape and costs time.
            let line_w = if 2 * pts.len() > root.dim_in_pixel().0 as usize {
                1
            } else {
                line_w
            };
            // Segment by segment: plotters joins a wide polyline with mitres,
            // which spike far out of the plot at the sharp turns of noisy data.
            chart
                .draw_series(
                    pts.windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], c.stroke_width(line_w))),
                )
                .map_err(drawing)?;
        }
        if points {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, radius, c.filled())))
                .map_err(drawing)?;
        }
        // The legend entry: one invisible element carries the label.
        if !s.label.is_empty() {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(drawing)?
                .label(s.label.as_str())
                .legend(move |(x, y)| {
                    let len = 3 * cap;
                    let stroke = if line {
                        c.stroke_width(line_w)
                    } else {
                        c.mix(0.0).stroke_width(0)
                    };
                    EmptyElement::at((x, y))
                        + PathElement::new(vec![(0, 0), (len, 0)], stroke)
                        + Circle::new((len / 2, 0), if points { radius } else { 0 }, c.filled())
                });
        }
    }
    if plot.series.iter().any(|s| !s.label.is_empty()) {
        let corner = legend_corner(plot, &chart);
        chart
            .configure_series_labels()
            .position(corner)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .label_font((FAMILY, px))
            .legend_area_size((3 * cap + 6) as u32)
            .draw()
            .map_err(drawing)?;
    }
    Ok(PixelRect::of(chart.plotting_area()))
}

/// The corner of the plot with the fewest points, for the legend.
fn legend_corner<X, Y>(
    plot: &XYPlot,
    chart: &ChartContext<'_, BitMapBackend<'_>, Cartesian2d<X, Y>>,
) -> SeriesLabelPosition
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let r = PixelRect::of(chart.plotting_area());
    let (qx, qy) = (r.width() * 2 / 5, r.height() * 2 / 5);
    let mut count = [0usize; 4]; // upper right, upper left, lower right, lower left
    for s in &plot.series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            let (px, py) = chart.backend_coord(&(x, y));
            let right = px >= r.x1 - qx;
            let left = px < r.x0 + qx;
            let upper = py < r.y0 + qy;
            let lower = py >= r.y1 - qy;
            count[0] += (upper && right) as usize;
            count[1] += (upper && left) as usize;
            count[2] += (lower && right) as usize;
            count[3] += (lower && left) as usize;
        }
    }
    let best = (0..4).min_by_key(|&i| count[i]).unwrap_or(0);
    match best {
        1 => SeriesLabelPosition::UpperLeft,
        2 => SeriesLabelPosition::LowerRight,
        3 => SeriesLabelPosition::LowerLeft,
        _ => SeriesLabelPosition::UpperRight,
    }
}
