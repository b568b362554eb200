//! Discs in a plane coloured by a value: the pseudo-image of a silo frame
//! (each sphere a disc in the y–z plane).

use super::axes::{
    colour_bar, colour_bar_width, drawing, extent, fill_colour_bar, finite, increasing, mesh,
    text_px, unit,
};
use super::canvas::{Canvas, PixelRect, MAX_SIDE};
use super::colour::viridis;
use super::font::{self, FAMILY};
use plotters::prelude::*;
use rayon::prelude::*;
use std::path::Path;

/// Discs in a plane coloured by value with a colour bar (a pseudo-image of a silo frame: up to 30000 discs, must be fast).
///
/// Values outside `colour_range` (default: the values' extent) take the
/// colour of its nearer end; discs overlapping draw in order, the last on top.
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

/// Writes the discs as an image `width_px` wide, its height set by the
/// ranges' aspect so that discs stay round.
pub fn discs_png(d: &Discs, path: &Path, width_px: u32) -> Result<(), String> {
    render(d, width_px)?.0.write_png(path)
}

fn check(d: &Discs) -> Result<(f64, f64), String> {
    let what = format!("discs '{}'", d.title);
    let n = d.centres.len();
    if d.radii.len() != n || d.values.len() != n {
        return Err(format!(
            "{what}: {n} centres, {} radii and {} values (they must match)",
            d.radii.len(),
            d.values.len()
        ));
    }
    if n == 0 {
        return Err(format!("{what}: no discs"));
    }
    increasing(&what, "x_range", d.x_range)?;
    increasing(&what, "y_range", d.y_range)?;
    if let Some(i) = d
        .centres
        .iter()
        .position(|c| !(c.0.is_finite() && c.1.is_finite()))
    {
        return Err(format!(
            "{what}: centres[{i}] = ({}, {}) is not finite",
            d.centres[i].0, d.centres[i].1
        ));
    }
    finite(&what, "radii", &d.radii)?;
    if let Some(i) = d.radii.iter().position(|&r| r <= 0.0) {
        return Err(format!(
            "{what}: radii[{i}] = {} is not positive",
            d.radii[i]
        ));
    }
    finite(&what, "values", &d.values)?;
    match d.colour_range {
        Some(r) => increasing(&what, "colour_range", r).map(|_| r),
        None => extent(d.values.iter().copied()).ok_or_else(|| format!("{what}: no values")),
    }
}

/// The image and the frame's pixels.
pub(crate) fn render(d: &Discs, width: u32) -> Result<(Canvas, PixelRect), String> {
    let crange = check(d)?;
    font::ensure()?;
    let what = format!("discs '{}'", d.title);
    let px = text_px(width, width);
    let bar_w = colour_bar_width(width, px);
    // The axes' frame around the picture is fixed in pixels: measured on a
    // square image, it sets the height that keeps the picture's aspect.
    let mut probe = Canvas::new(&what, width, 1000)?;
    let r = probe.draw(|root| frame(root, d, crange, bar_w, px))?.0;
    if r.width() < 16 {
        return Err(format!(
            "{what}: {width} pixels leave no room for the picture beside its axes and colour bar"
        ));
    }
    let aspect = (d.y_range.1 - d.y_range.0) / (d.x_range.1 - d.x_range.0);
    let fw = r.width().max(1) as usize;
    let fh = (fw as f64 * aspect).round().max(1.0);
    let height = probe.height as f64 - r.height() as f64 + fh;
    if height > MAX_SIDE as f64 {
        return Err(format!(
            "{what}: a {width}-pixel-wide picture of these ranges would be {height:.0} pixels tall \
             (at most {MAX_SIDE}): ask for a narrower one"
        ));
    }
    let mut canvas = Canvas::new(&what, width, (height as u32).max(64))?;
    let (rect, bar) = canvas.draw(|root| frame(root, d, crange, bar_w, px))?;
    let picture = rasterise(
        d,
        crange,
        rect.width().max(1) as usize,
        rect.height().max(1) as usize,
    );
    canvas.blit(rect.x0, rect.y0, rect.width().max(1) as usize, &picture);
    fill_colour_bar(&mut canvas, bar);
    Ok((canvas, rect))
}

/// Title, tick-labelled axes and the colour bar's axis; returns the
/// picture's pixels and the colour bar's.
fn frame(
    root: &super::canvas::Area,
    d: &Discs,
    crange: (f64, f64),
    bar_w: u32,
    px: f64,
) -> Result<(PixelRect, PixelRect), String> {
    let (w, _) = root.dim_in_pixel();
    let (main, side) = root.split_horizontally(w - bar_w);
    let mut chart = ChartBuilder::on(&main)
        .caption(&d.title, (FAMILY, px * 1.3))
        .margin((px * 0.8) as u32)
        .x_label_area_size((px * 2.2) as u32)
        .y_label_area_size((px * 4.0) as u32)
        .build_cartesian_2d(d.x_range.0..d.x_range.1, d.y_range.0..d.y_range.1)
        .map_err(drawing)?;
    mesh(&mut chart, "", "", px, false)?;
    let rect = PixelRect::of(chart.plotting_area());
    let bar = colour_bar(&side, &d.colour_label, crange, (rect.y0, rect.y1), px)?;
    Ok((rect, bar))
}

/// Rows of the picture handled together: the unit of parallel work.
const BAND: usize = 16;

/// The discs drawn into an `fw`×`fh` white picture, top row first. Each disc
/// is listed in the bands of rows it touches, and bands are drawn in
/// parallel, each in disc order, so the result does not depend on threads.
fn rasterise(d: &Discs, crange: (f64, f64), fw: usize, fh: usize) -> Vec<[u8; 3]> {
    let sx = fw as f64 / (d.x_range.1 - d.x_range.0);
    let sy = fh as f64 / (d.y_range.1 - d.y_range.0);
    // Centre (column, row) and radius in pixels (rows from the top).
    let disc = |i: usize| {
        let (x, y) = d.centres[i];
        (
            (x - d.x_range.0) * sx,
            (d.y_range.1 - y) * sy,
            d.radii[i] * sx,
        )
    };
    let nb = fh.div_ceil(BAND);
    let mut bands: Vec<Vec<u32>> = vec![Vec::new(); nb];
    for i in 0..d.centres.len() {
        let (cx, cy, r) = disc(i);
        if cx + r < 0.0 || cx - r > fw as f64 || cy + r < 0.0 || cy - r > fh as f64 {
            continue;
        }
        let top = (cy - r).floor().max(0.0) as usize;
        let bottom = ((cy + r).ceil().max(0.0) as usize).min(fh - 1);
        for band in &mut bands[top / BAND..=bottom / BAND] {
            band.push(i as u32);
        }
    }
    let colours: Vec<([u8; 3], [u8; 3])> = d
        .values
        .par_iter()
        .map(|&v| {
            let c = viridis(unit(v, crange));
            // The rim a shade darker, so that touching discs stay apart.
            (c, c.map(|k| (k as f64 * 0.6) as u8))
        })
        .collect();
    let mut img = vec![[255u8; 3]; fw * fh];
    img.par_chunks_mut(BAND * fw)
        .zip(bands.par_iter())
        .enumerate()
        .for_each(|(b, (chunk, list))| {
            let row0 = (b * BAND) as f64;
            let rows = chunk.len() / fw;
            for &i in list {
                let (cx, cy, r) = disc(i as usize);
                let (fill, rim) = colours[i as usize];
                let r2 = r * r;
                let inner2 = if r >= 3.0 { (r - 1.0) * (r - 1.0) } else { r2 };
                let ya = ((cy - r).floor() - row0).max(0.0) as usize;
                let yb = (((cy + r).ceil() - row0).max(0.0) as usize).min(rows - 1);
                for yy in ya..=yb {
                    let dy = row0 + yy as f64 + 0.5 - cy;
                    let rem = r2 - dy * dy;
                    if rem < 0.0 {
                        continue;
                    }
                    let half = rem.sqrt();
                    let xa = (cx - half - 0.5).ceil().max(0.0) as usize;
                    let xb = (cx + half - 0.5).floor();
                    if xb < 0.0 {
                        continue;
                    }
                    let xb = (xb as usize).min(fw - 1);
                    let row = &mut chunk[yy * fw..(yy + 1) * fw];
                    for (x, p) in row.iter_mut().enumerate().take(xb + 1).skip(xa) {
                        let dx = x as f64 + 0.5 - cx;
                        *p = if dx * dx + dy * dy > inner2 {
                            rim
                        } else {
                            fill
                        };
                    }
                }
            }
        });
    img
}
