//! Scattered points coloured by a value, with a colour bar.

use super::axes::{
    axis_range, colour_bar, colour_bar_width, drawing, extent, fill_colour_bar, finite, mesh,
    positive, text_px, unit,
};
use super::canvas::{Area, Canvas, PixelRect};
use super::colour::viridis;
use super::font::{self, FAMILY};
use super::xy::Frame;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// Scattered points coloured by value (e.g. temperature over (D0, Γ)).
pub struct ColouredPoints {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub colour_label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub values: Vec<f64>,
    pub log_y: bool,
}

/// Writes the points as markers coloured by value, with a colour bar.
pub fn coloured_points_png(
    p: &ColouredPoints,
    path: &Path,
    width: u32,
    height: u32,
) -> Result<(), String> {
    render(p, width, height)?.0.write_png(path)
}

fn check(p: &ColouredPoints) -> Result<(), String> {
    let what = format!("coloured points '{}'", p.title);
    if p.x.len() != p.y.len() || p.x.len() != p.values.len() {
        return Err(format!(
            "{what}: {} x, {} y and {} values (they must match)",
            p.x.len(),
            p.y.len(),
            p.values.len()
        ));
    }
    if p.x.is_empty() {
        return Err(format!("{what}: no points"));
    }
    finite(&what, "x", &p.x)?;
    finite(&what, "y", &p.y)?;
    finite(&what, "values", &p.values)?;
    if p.log_y {
        positive(&what, "y", &p.y)?;
    }
    Ok(())
}

pub(crate) fn render(
    p: &ColouredPoints,
    width: u32,
    height: u32,
) -> Result<(Canvas, Frame), String> {
    check(p)?;
    font::ensure()?;
    let none = || format!("coloured points '{}': no finite values", p.title);
    let xr = axis_range(p.x.iter().copied(), false).ok_or_else(none)?;
    let yr = axis_range(p.y.iter().copied(), p.log_y).ok_or_else(none)?;
    let crange = extent(p.values.iter().copied()).ok_or_else(none)?;
    let mut canvas = Canvas::new(&format!("coloured points '{}'", p.title), width, height)?;
    let px = text_px(width, height);
    let bar_w = colour_bar_width(width, px);
    let (rect, bar) = canvas.draw(|root| {
        let (main, side) = root.split_horizontally(width - bar_w);
        let (x, y) = (xr.0..xr.1, yr.0..yr.1);
        let rect = if p.log_y {
            draw(&main, p, x, y.log_scale(), crange, px)?
        } else {
            draw(&main, p, x, y, crange, px)?
        };
        let bar = colour_bar(&side, &p.colour_label, crange, (rect.y0, rect.y1), px)?;
        Ok((rect, bar))
    })?;
    fill_colour_bar(&mut canvas, bar);
    let frame = Frame {
        rect,
        x: xr,
        y: yr,
        log_x: false,
        log_y: p.log_y,
    };
    Ok((canvas, frame))
}

fn draw<X, Y>(
    area: &Area,
    p: &ColouredPoints,
    xr: X,
    yr: Y,
    crange: (f64, f64),
    px: f64,
) -> Result<PixelRect, String>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FAMILY, px * 1.3))
        .margin((px * 0.8) as u32)
        .x_label_area_size((px * 3.2) as u32)
        .y_label_area_size((px * 5.5) as u32)
        .build_cartesian_2d(xr, yr)
        .map_err(drawing)?;
    mesh(&mut chart, &p.x_label, &p.y_label, px, true)?;
    let radius = (px / 2.2).ceil() as i32;
    // A dark ring keeps the light end of the map visible on white.
    chart
        .draw_series(
            p.x.iter()
                .zip(&p.y)
                .zip(&p.values)
                .flat_map(|((&x, &y), &v)| {
                    let [r, g, b] = viridis(unit(v, crange));
                    [
                        Circle::new((x, y), radius, RGBColor(r, g, b).filled()),
                        Circle::new((x, y), radius, RGBColor(60, 60, 60).stroke_width(1)),
                    ]
                }),
        )
        .map_err(drawing)?;
    Ok(PixelRect::of(chart.plotting_area()))
}
