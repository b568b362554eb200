//! Colour maps of a regular grid: spacetime diagrams, maps over two
//! parameters.

use super::axes::{
    colour_bar, colour_bar_width, drawing, extent, fill_colour_bar, increasing, mesh, text_px, unit,
};
use super::canvas::{Canvas, PixelRect};
use super::colour::viridis;
use super::font::{self, FAMILY};
use plotters::prelude::*;
use std::path::Path;

/// Regular grid (row-major, ny rows of nx; NaN = no data): spacetime diagrams, contour maps.
///
/// Cell (i, j) is `values[j * nx + i]`; it covers the i-th of nx equal
/// slices of `x_range` and the j-th of ny of `y_range`, row 0 at the
/// bottom (`y_range.0`).
pub struct Grid {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub colour_label: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub nx: usize,
    pub ny: usize,
    pub values: Vec<f64>,
}

/// Writes `grid` as a colour map with a colour bar; cells without data
/// stay background.
pub fn heatmap_png(grid: &Grid, path: &Path, width: u32, height: u32) -> Result<(), String> {
    render(grid, width, height)?.0.write_png(path)
}

/// The colour range of the grid's values (NaN = no data, other
/// non-finite values are errors).
fn check(grid: &Grid) -> Result<(f64, f64), String> {
    let what = format!("heat map '{}'", grid.title);
    increasing(&what, "x_range", grid.x_range)?;
    increasing(&what, "y_range", grid.y_range)?;
    if grid.nx == 0 || grid.ny == 0 {
        return Err(format!("{what}: empty grid ({} x {})", grid.nx, grid.ny));
    }
    if grid.nx.checked_mul(grid.ny) != Some(grid.values.len()) {
        return Err(format!(
            "{what}: {} values for a grid of {} x {}",
            grid.values.len(),
            grid.nx,
            grid.ny
        ));
    }
    if let Some(i) = grid.values.iter().position(|v| v.is_infinite()) {
        return Err(format!(
            "{what}: values[{i}] is {} (values must be finite, or NaN for no data)",
            grid.values[i]
        ));
    }
    extent(grid.values.iter().copied()).ok_or_else(|| format!("{what}: no cell has data"))
}

/// The image, the plotting area and the colour bar's pixels.
pub(crate) fn render(grid: &Grid, width: u32, height: u32) -> Result<(Canvas, PixelRect), String> {
    let crange = check(grid)?;
    font::ensure()?;
    let mut canvas = Canvas::new(&format!("heat map '{}'", grid.title), width, height)?;
    let px = text_px(width, height);
    let bar_w = colour_bar_width(width, px);
    let (plot, bar) = canvas.draw(|root| {
        let (main, side) = root.split_horizontally(width - bar_w);
        let mut chart = ChartBuilder::on(&main)
            .caption(&grid.title, (FAMILY, px * 1.3))
            .margin((px * 0.8) as u32)
            .x_label_area_size((px * 3.2) as u32)
            .y_label_area_size((px * 5.5) as u32)
            .build_cartesian_2d(
                grid.x_range.0..grid.x_range.1,
                grid.y_range.0..grid.y_range.1,
            )
            .map_err(drawing)?;
        mesh(&mut chart, &grid.x_label, &grid.y_label, px, false)?;
        let plot = PixelRect::of(chart.plotting_area());
        let bar = colour_bar(&side, &grid.colour_label, crange, (plot.y0, plot.y1), px)?;
        Ok((plot, bar))
    })?;
    // Each pixel takes the cell under its centre.
    let (nx, ny) = (grid.nx, grid.ny);
    let (w, h) = (plot.width() as f64, plot.height() as f64);
    canvas.fill(plot, |x, y| {
        let i = (((x - plot.x0) as f64 + 0.5) / w * nx as f64) as usize;
        let j = (((plot.y1 - 1 - y) as f64 + 0.5) / h * ny as f64) as usize;
        let v = grid.values[j.min(ny - 1) * nx + i.min(nx - 1)];
        (!v.is_nan()).then(|| viridis(unit(v, crange)))
    });
    fill_colour_bar(&mut canvas, bar);
    Ok((canvas, plot))
}
