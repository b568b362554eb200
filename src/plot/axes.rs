//! What every figure shares: input checks, axis ranges, tick labels, the
//! mesh, and the colour bar.

use super::canvas::{Area, PixelRect};
use super::colour::viridis;
use super::font::FAMILY;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;

/// Text height in pixels for an image of this size.
pub(crate) fn text_px(width: u32, height: u32) -> f64 {
    (width.min(height) as f64 / 36.0).clamp(11.0, 26.0)
}

/// plotters' errors as text.
pub(crate) fn drawing<E: std::fmt::Display>(e: E) -> String {
    format!("drawing: {e}")
}

/// Every value finite: the first that is not, named.
pub(crate) fn finite(what: &str, name: &str, v: &[f64]) -> Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!(
            "{what}: {name}[{i}] is {} (values must be finite)",
            v[i]
        )),
        None => Ok(()),
    }
}

/// Every value > 0, for a logarithmic axis.
pub(crate) fn positive(what: &str, name: &str, v: &[f64]) -> Result<(), String> {
    match v.iter().position(|&x| x <= 0.0) {
        Some(i) => Err(format!(
            "{what}: {name}[{i}] = {} cannot be drawn on a logarithmic axis",
            v[i]
        )),
        None => Ok(()),
    }
}

/// A range that is finite and increasing.
pub(crate) fn increasing(what: &str, name: &str, r: (f64, f64)) -> Result<(), String> {
    if !(r.0.is_finite() && r.1.is_finite() && r.0 < r.1) {
        return Err(format!(
            "{what}: {name} ({}, {}) must be finite and increasing",
            r.0, r.1
        ));
    }
    Ok(())
}

/// The extent of finite values, widened when it is a single value.
pub(crate) fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return None;
    }
    if lo == hi {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return Some((lo - d, hi + d));
    }
    Some((lo, hi))
}

/// An axis range holding `values` with a margin (5 % of the span, or of
/// the decades on a logarithmic axis, where only values > 0 count).
pub(crate) fn axis_range(values: impl Iterator<Item = f64>, log: bool) -> Option<(f64, f64)> {
    if log {
        let (lo, hi) = extent(values.filter(|&v| v > 0.0).map(f64::log10))?;
        let pad = 0.05 * (hi - lo);
        Some((10f64.powf(lo - pad), 10f64.powf(hi + pad)))
    } else {
        let (lo, hi) = extent(values)?;
        let pad = 0.05 * (hi - lo);
        Some((lo - pad, hi + pad))
    }
}

/// A tick label: at most six significant digits, no trailing zeros,
/// exponent notation for very large and very small magnitudes.
pub(crate) fn tick_label(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { format!("{v}") };
    }
    let mag = v.abs().log10().floor();
    if !(-3.0..6.0).contains(&mag) {
        let s = format!("{:.4e}", v);
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = trim_zeros(m);
        return format!("{m}e{e}");
    }
    let decimals = (5.0 - mag).clamp(0.0, 9.0) as usize;
    trim_zeros(&format!("{:.*}", decimals, v))
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Axes with ticks, tick labels and descriptions; grid lines if `grid`.
pub(crate) fn mesh<X, Y>(
    chart: &mut ChartContext<'_, BitMapBackend<'_>, Cartesian2d<X, Y>>,
    x_label: &str,
    y_label: &str,
    px: f64,
    grid: bool,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let fmt = |v: &f64| tick_label(*v);
    let mut m = chart.configure_mesh();
    m.x_desc(x_label)
        .y_desc(y_label)
        .label_style((FAMILY, px))
        .axis_desc_style((FAMILY, px * 1.1))
        .x_label_formatter(&fmt)
        .y_label_formatter(&fmt)
        .x_labels(8)
        .y_labels(8)
        .set_all_tick_mark_size((px * 0.4) as u32)
        .bold_line_style(RGBColor(215, 215, 215))
        .light_line_style(RGBColor(240, 240, 240));
    if !grid {
        m.disable_mesh();
    }
    m.draw().map_err(drawing)
}

/// Width of the colour bar's column for an image `width` wide.
pub(crate) fn colour_bar_width(width: u32, px: f64) -> u32 {
    ((px * 8.0) as u32).min(width / 3)
}

/// The colour bar's axes in `area` (its values `range` upwards, `label`
/// beside it), its top and bottom level with the plot's `rows`; returns the
/// pixels to fill with [`fill_colour_bar`].
pub(crate) fn colour_bar(
    area: &Area,
    label: &str,
    range: (f64, f64),
    rows: (i32, i32),
    px: f64,
) -> Result<PixelRect, String> {
    let (_, ys) = area.get_pixel_range();
    let mut chart = ChartBuilder::on(area)
        .margin_top((rows.0 - ys.start).max(0) as u32)
        .margin_bottom((ys.end - rows.1).max(0) as u32)
        .margin_left((px * 0.6) as u32)
        .margin_right((px * 0.9) as u32)
        .right_y_label_area_size((px * 5.0) as u32)
        .build_cartesian_2d(0f64..1f64, range.0..range.1)
        .map_err(drawing)?;
    let fmt = |v: &f64| tick_label(*v);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(label)
        .label_style((FAMILY, px))
        .axis_desc_style((FAMILY, px * 1.1))
        .y_label_formatter(&fmt)
        .y_labels(6)
        .set_all_tick_mark_size((px * 0.4) as u32)
        .draw()
        .map_err(drawing)?;
    chart
        .plotting_area()
        .draw(&Rectangle::new(
            [(0.0, range.0), (1.0, range.1)],
            BLACK.stroke_width(1),
        ))
        .map_err(drawing)?;
    Ok(PixelRect::of(chart.plotting_area()))
}

/// The gradient inside the colour bar's frame, low values at the bottom.
pub(crate) fn fill_colour_bar(canvas: &mut super::canvas::Canvas, bar: PixelRect) {
    let inner = PixelRect {
        x0: bar.x0 + 1,
        y0: bar.y0 + 1,
        x1: bar.x1 - 1,
        y1: bar.y1 - 1,
    };
    let h = (inner.height() - 1).max(1) as f64;
    canvas.fill(inner, |_, y| Some(viridis((inner.y1 - 1 - y) as f64 / h)));
}

/// The position of `t` in [0, 1] of a colour range.
pub(crate) fn unit(v: f64, range: (f64, f64)) -> f64 {
    ((v - range.0) / (range.1 - range.0)).clamp(0.0, 1.0)
}
