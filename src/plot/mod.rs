//! PNG figures: x–y plots, heat maps, coloured scatter plots and disc
//! pseudo-images of a silo frame.

use std::path::Path;

/// How a series is drawn.
pub enum SeriesStyle {
    Line,
    Points,
    LineAndPoints,
}

/// One curve of an [`XYPlot`]; `yerr` (same length as `y`) draws error bars.
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub yerr: Option<Vec<f64>>,
    pub style: SeriesStyle,
}

/// Several series against common axes, each optionally logarithmic.
pub struct XYPlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_x: bool,
    pub log_y: bool,
}

/// Writes `plot` as a `width`×`height` PNG at `path`.
pub fn xy_png(_plot: &XYPlot, _path: &Path, _width: u32, _height: u32) -> Result<(), String> {
    Err("xy_png: not implemented yet".into())
}

/// Regular grid (row-major, ny rows of nx; NaN = no data): spacetime diagrams, contour maps.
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

/// Writes `grid` as a colour map with a colour bar.
pub fn heatmap_png(_grid: &Grid, _path: &Path, _width: u32, _height: u32) -> Result<(), String> {
    Err("heatmap_png: not implemented yet".into())
}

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
    _p: &ColouredPoints,
    _path: &Path,
    _width: u32,
    _height: u32,
) -> Result<(), String> {
    Err("coloured_points_png: not implemented yet".into())
}

/// Discs in a plane coloured by value with a colour bar (a pseudo-image of a silo frame: up to 30000 discs, must be fast).
pub struct Discs {
    pub title: String,
    pub colour_label: String,
    pub centres: Vec<(f64, f64)>,
    pub radii: Vec<f64>,
    pub values: Vec<f64>,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub colour_range: Option<(f64, f64)>,
}

/// Writes the discs as an image `width_px` wide (height from the ranges' aspect).
pub fn discs_png(_d: &Discs, _path: &Path, _width_px: u32) -> Result<(), String> {
    Err("discs_png: not implemented yet".into())
}
