//! Scattered points coloured by a value, with a colour bar; over a
//! rectilinear grid of points, a filled contour map beneath them.

use super::axes::{
    axis_range, colour_bar, colour_bar_width, drawing, extent, fill_colour_bar, finite, mesh,
    positive, text_px, unit,
};
use super::canvas::{Area, Canvas, PixelRect};
use super::colour::viridis;
use super::contour::{band, Rectilinear};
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
    /// Bands of a filled contour map under the points, when they lie on a
    /// rectilinear grid with a complete cell (0: points only).
    pub contour_levels: usize,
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
    let axis_y = |y: f64| if p.log_y { y.ln() } else { y };
    let map = if p.contour_levels > 0 {
        let ys: Vec<f64> = p.y.iter().map(|&y| axis_y(y)).collect();
        Rectilinear::from_points(&p.x, &ys, &p.values)
    } else {
        None
    };
    let markers = map.is_none();
    let (rect, bar) = canvas.draw(|root| {
        let (main, side) = root.split_horizontally(width - bar_w);
        let (x, y) = (xr.0..xr.1, yr.0..yr.1);
        let rect = if p.log_y {
            draw(&main, p, x, y.log_scale(), crange, px, markers)?
        } else {
            draw(&main, p, x, y, crange, px, markers)?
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
    if let Some(map) = map {
        fill_contour(&mut canvas, &frame, &map, crange, p.contour_levels);
        // The runs themselves, as small dark-ringed markers on the map.
        let r = (px / 3.0).ceil() as i32;
        for ((&x, &y), &v) in p.x.iter().zip(&p.y).zip(&p.values) {
            let (cx, cy) = frame.pixel(x, y);
            let c = viridis(unit(v, crange));
            let around = PixelRect {
                x0: cx - r - 1,
                y0: cy - r - 1,
                x1: cx + r + 2,
                y1: cy + r + 2,
            };
            canvas.fill(around, |x, y| {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                if d2 <= (r - 1).pow(2) {
                    Some(c)
                } else if d2 <= (r + 1).pow(2) {
                    Some([40, 40, 40])
                } else {
                    None
                }
            });
        }
    }
    Ok((canvas, frame))
}

/// The map's bands in the plotting area, a dark line where neighbouring
/// pixels fall in different bands.
fn fill_contour(
    canvas: &mut Canvas,
    frame: &Frame,
    map: &Rectilinear,
    crange: (f64, f64),
    levels: usize,
) {
    let r = frame.rect;
    let (w, h) = (r.width().max(2), r.height().max(2));
    let data = |i: i32, j: i32| -> (f64, f64) {
        let tx = i as f64 / (w - 1) as f64;
        let ty = (h - 1 - j) as f64 / (h - 1) as f64;
        let x = frame.x.0 + tx * (frame.x.1 - frame.x.0);
        let y = if frame.log_y {
            frame.y.0.ln() + ty * (frame.y.1.ln() - frame.y.0.ln())
        } else {
            frame.y.0 + ty * (frame.y.1 - frame.y.0)
        };
        (x, y)
    };
    let bands: Vec<Option<usize>> = (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let (x, y) = data(i, j);
            map.at(x, y).map(|v| band(v, crange, levels))
        })
        .collect();
    let at = |i: i32, j: i32| -> Option<usize> {
        if i < 0 || j < 0 || i >= w || j >= h {
            None
        } else {
            bands[(j * w + i) as usize]
        }
    };
    canvas.fill(r, |x, y| {
        let (i, j) = (x - r.x0, y - r.y0);
        let b = at(i, j)?;
        let edge = [(1, 0), (0, 1)]
            .iter()
            .any(|&(di, dj)| at(i + di, j + dj).is_some_and(|n| n != b));
        if edge {
            return Some([40, 40, 40]);
        }
        // The band's middle value gives its colour.
        let t = (b as f64 + 0.5) / levels as f64;
        Some(viridis(t))
    });
}

fn draw<X, Y>(
    area: &Area,
    p: &ColouredPoints,
    xr: X,
    yr: Y,
    crange: (f64, f64),
    px: f64,
    markers: bool,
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
    if !markers {
        return Ok(PixelRect::of(chart.plotting_area()));
    }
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
