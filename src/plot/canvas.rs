//! The RGB image a figure is drawn in: plotters draws axes and text into
//! it, dense content (cells, discs) is written straight into its pixels,
//! and it is saved as PNG.

use plotters::coord::{CoordTranslate, Shift};
use plotters::prelude::*;
use rayon::prelude::*;
use std::path::Path;

/// Largest side accepted, in pixels (a bound on memory, not on taste).
pub(crate) const MAX_SIDE: u32 = 20000;

/// Pixels `x0..x1` × `y0..y1` of the image (ends exclusive, y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PixelRect {
    pub x0: i32,
    pub y0: i32,
    pub x1: i32,
    pub y1: i32,
}

impl PixelRect {
    /// The plotting area of a plotters drawing area.
    pub fn of<DB: DrawingBackend, CT: CoordTranslate>(area: &DrawingArea<DB, CT>) -> Self {
        let (x, y) = area.get_pixel_range();
        PixelRect {
            x0: x.start,
            y0: y.start,
            x1: x.end,
            y1: y.end,
        }
    }
    pub fn width(&self) -> i32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> i32 {
        self.y1 - self.y0
    }
}

pub(crate) struct Canvas {
    pub width: u32,
    pub height: u32,
    /// Row-major RGB, 3 bytes a pixel.
    pub rgb: Vec<u8>,
}

pub(crate) type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

impl Canvas {
    /// A white image; `what` names the figure in errors.
    pub fn new(what: &str, width: u32, height: u32) -> Result<Self, String> {
        if width < 64 || height < 64 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(format!(
                "{what}: image size {width}x{height} pixels is outside 64..{MAX_SIDE} on a side"
            ));
        }
        Ok(Canvas {
            width,
            height,
            rgb: vec![255; width as usize * height as usize * 3],
        })
    }

    /// Runs plotters drawing on the image.
    pub fn draw<R>(&mut self, f: impl FnOnce(&Area) -> Result<R, String>) -> Result<R, String> {
        let root = BitMapBackend::with_buffer(&mut self.rgb, (self.width, self.height))
            .into_drawing_area();
        let r = f(&root)?;
        root.present().map_err(|e| format!("drawing: {e}"))?;
        Ok(r)
    }

    /// Sets each pixel of `rect` (clipped to the image) to `colour(x, y)`
    /// where it is `Some`; rows in parallel.
    pub fn fill(&mut self, rect: PixelRect, colour: impl Fn(i32, i32) -> Option<[u8; 3]> + Sync) {
        let (w, h) = (self.width as i32, self.height as i32);
        let (x0, x1) = (rect.x0.clamp(0, w), rect.x1.clamp(0, w));
        let (y0, y1) = (rect.y0.clamp(0, h), rect.y1.clamp(0, h));
        if x0 >= x1 || y0 >= y1 {
            return;
        }
        let stride = w as usize * 3;
        self.rgb[y0 as usize * stride..y1 as usize * stride]
            .par_chunks_mut(stride)
            .enumerate()
            .for_each(|(j, row)| {
                let y = y0 + j as i32;
                for x in x0..x1 {
                    if let Some(c) = colour(x, y) {
                        row[x as usize * 3..x as usize * 3 + 3].copy_from_slice(&c);
                    }
                }
            });
    }

    /// Copies a `w`-pixel-wide RGB block to the image with its top left at
    /// (x, y), clipped to the image.
    pub fn blit(&mut self, x: i32, y: i32, w: usize, block: &[[u8; 3]]) {
        if w == 0 {
            return;
        }
        let stride = self.width as usize * 3;
        for (j, src) in block.chunks(w).enumerate() {
            let yy = y + j as i32;
            if yy < 0 || yy >= self.height as i32 {
                continue;
            }
            for (i, c) in src.iter().enumerate() {
                let xx = x + i as i32;
                if xx >= 0 && xx < self.width as i32 {
                    let o = yy as usize * stride + xx as usize * 3;
                    self.rgb[o..o + 3].copy_from_slice(c);
                }
            }
        }
    }

    /// The pixel at (x, y).
    #[cfg(test)]
    pub fn pixel(&self, x: i32, y: i32) -> [u8; 3] {
        let o = (y as usize * self.width as usize + x as usize) * 3;
        [self.rgb[o], self.rgb[o + 1], self.rgb[o + 2]]
    }

    pub fn write_png(&self, path: &Path) -> Result<(), String> {
        let err = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
        let file = std::fs::File::create(path).map_err(|e| err(&e))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Figures are mostly flat colour: fast compression is already small.
        enc.set_compression(png::Compression::Fast);
        let mut w = enc.write_header().map_err(|e| err(&e))?;
        w.write_image_data(&self.rgb).map_err(|e| err(&e))?;
        w.finish().map_err(|e| err(&e))
    }
}
