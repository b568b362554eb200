//! PNG figures: x–y plots, heat maps, coloured scatter plots and disc
//! pseudo-images of a silo frame.
//!
//! Axes and text are drawn with plotters into an RGB buffer; dense content
//! (grid cells, tens of thousands of discs) is written straight into the
//! pixels, in parallel. Figure text needs a TrueType font, read from the
//! system at first use ($LMPGRAN_FONT, else DejaVu Sans or Liberation Sans
//! where distributions install them); without one every function returns an
//! error saying which package to install.

mod axes;
mod canvas;
mod colour;
mod contour;
mod discs;
mod font;
mod heatmap;
mod points;
mod xy;

#[cfg(test)]
mod tests;

pub use discs::{discs_png, Discs};
pub use heatmap::{heatmap_png, Grid};
pub use points::{coloured_points_png, ColouredPoints};
pub use xy::{xy_png, Series, SeriesStyle, XYPlot};
