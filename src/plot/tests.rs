//! Each figure written, decoded and inspected pixel by pixel; every kind of
//! bad input an error, never a panic.

use super::axes::tick_label;
use super::colour::viridis;
use super::*;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

const WHITE: [u8; 3] = [255, 255, 255];

/// Kept under target/ so that the figures can be looked at after a run.
fn out(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/plot-tests");
    std::fs::create_dir_all(&dir).expect("create target/plot-tests");
    dir.join(name)
}

/// The PNG at `path`: width, height, RGB bytes.
fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
    let file = std::fs::File::open(path).expect("open PNG");
    let mut r = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("PNG header");
    let mut buf = vec![0; r.output_buffer_size().expect("buffer size")];
    let info = r.next_frame(&mut buf).expect("PNG data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(info.bit_depth, png::BitDepth::Eight);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn pixel(w: u32, rgb: &[u8], (x, y): (i32, i32)) -> [u8; 3] {
    let o = (y as usize * w as usize + x as usize) * 3;
    [rgb[o], rgb[o + 1], rgb[o + 2]]
}

fn colours(rgb: &[u8]) -> usize {
    rgb.chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect::<HashSet<_>>()
        .len()
}

fn two_series() -> XYPlot {
    XYPlot {
        title: "Flow rate against outlet width".into(),
        x_label: "D0 / d".into(),
        y_label: "W (kg/s)".into(),
        series: vec![
            Series {
                label: "Table A.3".into(),
                x: vec![5.0, 9.0, 13.0, 20.0],
                y: vec![20.0, 80.0, 150.0, 222.0],
                yerr: Some(vec![3.0, 6.0, 9.0, 13.0]),
                style: SeriesStyle::Points,
            },
            Series {
                label: "Beverloo fit".into(),
                x: vec![5.0, 10.0, 15.0, 20.0],
                y: vec![10.0, 60.0, 130.0, 230.0],
                yerr: None,
                style: SeriesStyle::Line,
            },
            Series {
                label: "ours".into(),
                x: vec![7.0, 11.0],
                y: vec![50.0, 100.0],
                yerr: None,
                style: SeriesStyle::LineAndPoints,
            },
        ],
        log_x: false,
        log_y: false,
    }
}

#[test]
fn xy_png_draws_points_error_bars_lines_and_legend() {
    let plot = two_series();
    let path = out("xy.png");
    xy_png(&plot, &path, 800, 600).expect("xy_png");
    let (w, h, rgb) = decode(&path);
    assert_eq!((w, h), (800, 600));
    assert!(colours(&rgb) > 20, "only {} colours", colours(&rgb));
    let (canvas, frame) = xy::render(&plot, 800, 600).expect("render");
    assert_eq!(canvas.rgb, rgb, "the file holds the rendered image");
    // Each point's marker is its series' colour; series 0 is blue, 2 green.
    for (i, s) in [(0, &plot.series[0]), (2, &plot.series[2])] {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            let p = frame.pixel(x, y);
            assert_eq!(
                pixel(w, &rgb, p),
                colour::series(i),
                "series {i} at ({x}, {y}) = {p:?}"
            );
        }
    }
    // The error bar of the last table point reaches 13 above it, capped.
    let (bx, by) = frame.pixel(20.0, 222.0 + 13.0);
    assert_eq!(pixel(w, &rgb, (bx, by)), colour::series(0));
    assert_eq!(pixel(w, &rgb, (bx + 3, by)), colour::series(0), "cap");
    assert_ne!(
        pixel(w, &rgb, (bx + 3, by + 8)),
        colour::series(0),
        "no bar beside"
    );
    // The line passes halfway between its points.
    let (lx, ly) = frame.pixel(12.5, 95.0);
    let near = (-1..=1).any(|d| pixel(w, &rgb, (lx, ly + d)) == colour::series(1));
    assert!(near, "Beverloo line at {:?}", (lx, ly));
    // Outside the plotting area, left of the axis, there is text (dark pixels).
    let dark = (0..frame.rect.x0)
        .flat_map(|x| (0..h as i32).map(move |y| (x, y)))
        .filter(|&p| pixel(w, &rgb, p)[0] < 100)
        .count();
    assert!(
        dark > 200,
        "y tick labels and description: {dark} dark pixels"
    );
}

#[test]
fn xy_png_a_noisy_line_stays_inside_the_plot() {
    // Noise sampled finer than the pixels: a wide polyline's mitred joins
    // at its sharp turns would spike out of the plot.
    let x: Vec<f64> = (0..5601).map(|i| i as f64 * 0.1).collect();
    let y: Vec<f64> = (0..5601u64)
        .map(|i| {
            let s = i
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            220.0 + 26.0 * ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
        })
        .collect();
    let plot = XYPlot {
        title: "W(t)".into(),
        x_label: "t".into(),
        y_label: "W".into(),
        series: vec![Series {
            label: String::new(),
            x,
            y,
            yerr: None,
            style: SeriesStyle::Line,
        }],
        log_x: false,
        log_y: false,
    };
    let (canvas, frame) = xy::render(&plot, 800, 600).expect("render");
    let r = frame.rect;
    let mut inside = 0;
    for y in 0..600 {
        for x in 0..800 {
            if canvas.pixel(x, y) == colour::series(0) {
                let within = x >= r.x0 - 2 && x < r.x1 + 2 && y >= r.y0 - 2 && y < r.y1 + 2;
                assert!(within, "line pixel at ({x}, {y}) outside the plot {r:?}");
                inside += 1;
            }
        }
    }
    assert!(inside > 50000, "{inside} line pixels");
}

#[test]
fn xy_png_a_single_point_gets_a_range_around_it() {
    let plot = XYPlot {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        series: vec![Series {
            label: "one".into(),
            x: vec![3.0],
            y: vec![0.0],
            yerr: None,
            style: SeriesStyle::LineAndPoints,
        }],
        log_x: false,
        log_y: false,
    };
    let (canvas, frame) = xy::render(&plot, 300, 200).expect("render");
    assert_eq!((frame.x.0 + frame.x.1) / 2.0, 3.0);
    assert_eq!((frame.y.0 + frame.y.1) / 2.0, 0.0);
    assert!(frame.y.1 > frame.y.0);
    let (x, y) = frame.pixel(3.0, 0.0);
    assert_eq!(canvas.pixel(x, y), colour::series(0));
}

#[test]
fn xy_png_log_axes() {
    let plot = XYPlot {
        title: "Periodogram".into(),
        x_label: "f (Hz)".into(),
        y_label: "power".into(),
        series: vec![Series {
            label: "slice".into(),
            x: vec![0.1, 1.0, 10.0, 100.0],
            y: vec![1e-4, 1e-1, 1e2, 1.0],
            yerr: Some(vec![5e-5, 0.2, 10.0, 0.5]),
            style: SeriesStyle::LineAndPoints,
        }],
        log_x: true,
        log_y: true,
    };
    let path = out("xy_log.png");
    xy_png(&plot, &path, 640, 480).expect("xy_png log");
    let (w, h, rgb) = decode(&path);
    assert_eq!((w, h), (640, 480));
    let (_, frame) = xy::render(&plot, 640, 480).expect("render");
    // Decades equally spaced: 1 is a third of the way from 0.1 to 100.
    let (x0, _) = frame.pixel(0.1, 1.0);
    let (x1, _) = frame.pixel(1.0, 1.0);
    let (x3, _) = frame.pixel(100.0, 1.0);
    assert!(((x3 - x0) - 3 * (x1 - x0)).abs() <= 2, "{x0} {x1} {x3}");
    for (&x, &y) in plot.series[0].x.iter().zip(&plot.series[0].y) {
        assert_eq!(
            pixel(w, &rgb, frame.pixel(x, y)),
            colour::series(0),
            "({x}, {y})"
        );
    }
}

#[test]
fn heatmap_png_maps_cells_and_leaves_missing_ones_background() {
    // 4 columns x 3 rows, row 0 at the bottom; one cell without data.
    let mut values: Vec<f64> = (0..12).map(|k| k as f64).collect();
    values[5] = f64::NAN; // column 1 of row 1
    let grid = Grid {
        title: "Speed spacetime".into(),
        x_label: "t (s)".into(),
        y_label: "z".into(),
        colour_label: "|v|".into(),
        x_range: (0.0, 4.0),
        y_range: (-20.0, 10.0),
        nx: 4,
        ny: 3,
        values,
    };
    let path = out("heatmap.png");
    heatmap_png(&grid, &path, 700, 500).expect("heatmap_png");
    let (w, h, rgb) = decode(&path);
    assert_eq!((w, h), (700, 500));
    let (canvas, r) = heatmap::render(&grid, 700, 500).expect("render");
    assert_eq!(canvas.rgb, rgb);
    let centre = |i: i32, j: i32| {
        (
            r.x0 + (2 * i + 1) * r.width() / 8,
            r.y1 - 1 - (2 * j + 1) * r.height() / 6,
        )
    };
    assert_eq!(pixel(w, &rgb, centre(0, 0)), viridis(0.0), "lowest value");
    assert_eq!(pixel(w, &rgb, centre(3, 2)), viridis(1.0), "highest value");
    assert_eq!(pixel(w, &rgb, centre(2, 1)), viridis(6.0 / 11.0));
    assert_eq!(
        pixel(w, &rgb, centre(1, 1)),
        WHITE,
        "NaN cell is background"
    );
    // The colour bar runs from viridis(0) at the bottom to viridis(1) at the top.
    let bar: Vec<(i32, i32)> = (r.x1..w as i32)
        .flat_map(|x| (0..h as i32).map(move |y| (x, y)))
        .filter(|&p| pixel(w, &rgb, p) == viridis(1.0))
        .collect();
    assert!(bar.len() > 10, "colour bar's top colour");
    assert!(
        bar.iter().all(|p| p.1 < r.y0 + r.height() / 10),
        "top end at the top"
    );
    assert!(colours(&rgb) > 30);
}

#[test]
fn coloured_points_png_colours_each_point_by_value() {
    let p = ColouredPoints {
        title: "Granular temperature".into(),
        x_label: "D0 / d".into(),
        y_label: "Γ".into(),
        colour_label: "T / g".into(),
        x: vec![5.0, 10.0, 20.0, 15.0],
        y: vec![0.01, 1.0, 100.0, 10.0],
        values: vec![2.0, 4.0, 6.0, 3.0],
        log_y: true,
        contour_levels: 8,
    };
    let path = out("points.png");
    coloured_points_png(&p, &path, 700, 500).expect("coloured_points_png");
    let (w, h, rgb) = decode(&path);
    assert_eq!((w, h), (700, 500));
    let (_, frame) = points::render(&p, 700, 500).expect("render");
    for k in 0..4 {
        let t = (p.values[k] - 2.0) / 4.0;
        let at = frame.pixel(p.x[k], p.y[k]);
        assert_eq!(pixel(w, &rgb, at), viridis(t), "point {k} at {at:?}");
    }
    assert!(colours(&rgb) > 20);
}

#[test]
fn a_grid_of_points_gets_a_filled_contour_map_beneath_them() {
    // D0 in {6, 10, 20} x Gamma in {1e-3, 1e-2, 1e-1}, the value rising
    // with D0: bands run up the plot, the points sit on them.
    let (mut x, mut y, mut v) = (vec![], vec![], vec![]);
    for &g in &[1e-3, 1e-2, 1e-1] {
        for &d in &[6.0, 10.0, 20.0] {
            x.push(d);
            y.push(g);
            v.push(d);
        }
    }
    let p = ColouredPoints {
        title: "T".into(),
        x_label: "D0".into(),
        y_label: "Gamma".into(),
        colour_label: "T/g".into(),
        x,
        y,
        values: v,
        log_y: true,
        contour_levels: 7,
    };
    let path = out("contour.png");
    coloured_points_png(&p, &path, 700, 500).expect("contour");
    let (w, _, rgb) = decode(&path);
    let (_, frame) = points::render(&p, 700, 500).expect("render");
    // Between the points: the band of the interpolated value, the same at
    // two heights (the value does not depend on Gamma).
    for d0 in [7.0, 13.0, 17.5] {
        let t = ((((d0 - 6.0) / 14.0) * 7.0f64).floor() + 0.5) / 7.0;
        for g in [2e-3, 5e-2] {
            let at = frame.pixel(d0, g);
            assert_eq!(
                pixel(w, &rgb, at),
                viridis(t),
                "D0 {d0}, Gamma {g} at {at:?}"
            );
        }
    }
    // A dark band edge where D0 = 8 (the band 1 | 2 boundary).
    let (cx, cy) = frame.pixel(8.0, 1e-2);
    let dark = (cx - 2..=cx + 2).any(|x| pixel(w, &rgb, (x, cy)) == [40, 40, 40]);
    assert!(dark, "no band edge near D0 = 8");
    // The points drawn on top in their own colour.
    let at = frame.pixel(20.0, 1e-2);
    assert_eq!(pixel(w, &rgb, at), viridis(1.0));
}

fn silo_discs(n: usize) -> Discs {
    // A packing of columns in a 63.3 x 90 box, values varying with height.
    let per_row = 63;
    let centres: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (r, c) = (i / per_row, i % per_row);
            let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
            (10.5 + c as f64 + shift, -19.5 + r as f64 * 0.87)
        })
        .collect();
    let values = centres.iter().map(|c| (c.1 * 0.3).sin() * c.0).collect();
    Discs {
        title: "Frame 100".into(),
        colour_label: "vz".into(),
        radii: vec![0.5; n],
        centres,
        values,
        x_range: (10.0, 73.3),
        y_range: (-20.0, 450.0),
        colour_range: None,
    }
}

#[test]
fn discs_png_fills_discs_with_their_colour_and_keeps_the_aspect() {
    let d = Discs {
        title: "Two discs".into(),
        colour_label: "vz".into(),
        centres: vec![(20.0, 10.0), (50.0, 60.0)],
        radii: vec![3.0, 5.0],
        values: vec![-1.0, 2.0],
        x_range: (10.0, 73.3),
        y_range: (-20.0, 80.0),
        colour_range: Some((-1.0, 1.0)),
    };
    let path = out("discs_two.png");
    discs_png(&d, &path, 600).expect("discs_png");
    let (w, h, rgb) = decode(&path);
    assert_eq!(w, 600);
    let (canvas, r) = discs::render(&d, 600).expect("render");
    assert_eq!(canvas.rgb, rgb);
    assert_eq!(h, canvas.height);
    let aspect = r.height() as f64 / r.width() as f64;
    assert!((aspect - 100.0 / 63.3).abs() < 0.01, "aspect {aspect}");
    let at = |x: f64, y: f64| {
        (
            r.x0 + ((x - 10.0) / 63.3 * r.width() as f64) as i32,
            r.y0 + ((80.0 - y) / 100.0 * r.height() as f64) as i32,
        )
    };
    assert_eq!(pixel(w, &rgb, at(20.0, 10.0)), viridis(0.0));
    // Above the colour range: its top colour.
    assert_eq!(pixel(w, &rgb, at(50.0, 60.0)), viridis(1.0));
    assert_eq!(pixel(w, &rgb, at(30.0, 40.0)), WHITE, "between discs");
    assert_eq!(
        pixel(w, &rgb, at(20.0, 13.5)),
        WHITE,
        "just outside the first disc"
    );
    assert_ne!(pixel(w, &rgb, at(20.0, 12.8)), WHITE, "just inside it");
}

#[test]
fn discs_png_a_silo_frame_is_the_same_on_any_number_of_threads() {
    let d = silo_discs(30000);
    let path = out("discs_silo.png");
    discs_png(&d, &path, 500).expect("discs_png");
    let (w, _, rgb) = decode(&path);
    assert_eq!(w, 500);
    assert!(colours(&rgb) > 100);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let serial = one.install(|| discs::render(&d, 500)).expect("render").0;
    assert_eq!(serial.rgb, rgb);
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let ok = |r: Result<(), String>, what: &str| {
        let e = r.expect_err(what);
        assert!(!e.is_empty());
        e
    };
    let dir = out("");
    // Unwritable paths: a directory, and a file in a missing directory.
    let plot = two_series();
    let e = ok(xy_png(&plot, &dir, 400, 300), "directory");
    assert!(e.contains("cannot write"), "{e}");
    let missing = dir.join("no/such/dir/x.png");
    ok(xy_png(&plot, &missing, 400, 300), "missing directory");
    ok(xy_png(&plot, &out("bad.png"), 10, 300), "too small");
    ok(xy_png(&plot, &out("bad.png"), 400, 100_000), "too large");

    let mut p = two_series();
    p.series.clear();
    assert!(ok(xy_png(&p, &out("bad.png"), 400, 300), "no series").contains("no series"));
    let mut p = two_series();
    p.series[1].x.clear();
    p.series[1].y.clear();
    ok(xy_png(&p, &out("bad.png"), 400, 300), "empty series");
    let mut p = two_series();
    p.series[0].y.pop();
    ok(xy_png(&p, &out("bad.png"), 400, 300), "lengths");
    let mut p = two_series();
    p.series[0].yerr = Some(vec![1.0]);
    ok(xy_png(&p, &out("bad.png"), 400, 300), "yerr length");
    let mut p = two_series();
    p.series[0].yerr = Some(vec![1.0, -1.0, 1.0, 1.0]);
    ok(xy_png(&p, &out("bad.png"), 400, 300), "negative yerr");
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut p = two_series();
        p.series[2].y[1] = bad;
        let e = ok(xy_png(&p, &out("bad.png"), 400, 300), "non-finite y");
        assert!(e.contains("y[1]") && e.contains("ours"), "{e}");
        let mut p = two_series();
        p.series[0].x[0] = bad;
        ok(xy_png(&p, &out("bad.png"), 400, 300), "non-finite x");
    }
    let mut p = two_series();
    p.log_y = true;
    p.series[0].y[0] = 0.0;
    assert!(ok(xy_png(&p, &out("bad.png"), 400, 300), "log of 0").contains("logarithmic"));

    let grid = |nx, ny, values: Vec<f64>| Grid {
        title: "g".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        colour_label: "c".into(),
        x_range: (0.0, 1.0),
        y_range: (0.0, 1.0),
        nx,
        ny,
        values,
    };
    let hp = |g: &Grid| heatmap_png(g, &out("bad.png"), 400, 300);
    ok(hp(&grid(0, 0, vec![])), "empty grid");
    ok(hp(&grid(2, 2, vec![1.0; 3])), "grid lengths");
    ok(hp(&grid(2, 1, vec![f64::NAN; 2])), "all NaN");
    ok(hp(&grid(2, 1, vec![1.0, f64::INFINITY])), "inf cell");
    let mut g = grid(1, 1, vec![1.0]);
    g.x_range = (1.0, 1.0);
    ok(hp(&g), "empty x range");
    g.x_range = (0.0, f64::NAN);
    ok(hp(&g), "NaN x range");
    ok(
        heatmap_png(&grid(1, 1, vec![1.0]), &dir, 400, 300),
        "unwritable",
    );

    let pts = |x: Vec<f64>, y: Vec<f64>, v: Vec<f64>| ColouredPoints {
        title: "p".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        colour_label: "c".into(),
        x,
        y,
        values: v,
        log_y: false,
        contour_levels: 0,
    };
    let cp = |p: &ColouredPoints| coloured_points_png(p, &out("bad.png"), 400, 300);
    ok(cp(&pts(vec![], vec![], vec![])), "no points");
    ok(cp(&pts(vec![1.0], vec![1.0, 2.0], vec![1.0])), "lengths");
    ok(cp(&pts(vec![1.0], vec![1.0], vec![f64::NAN])), "NaN value");
    ok(cp(&pts(vec![f64::INFINITY], vec![1.0], vec![1.0])), "inf x");
    let mut p = pts(vec![1.0], vec![-1.0], vec![1.0]);
    p.log_y = true;
    ok(cp(&p), "log of negative");
    ok(
        coloured_points_png(&pts(vec![1.0], vec![1.0], vec![1.0]), &dir, 400, 300),
        "unwritable",
    );

    let dp = |d: &Discs| discs_png(d, &out("bad.png"), 400);
    let mut d = silo_discs(10);
    d.centres.clear();
    d.radii.clear();
    d.values.clear();
    ok(dp(&d), "no discs");
    let mut d = silo_discs(10);
    d.radii.pop();
    ok(dp(&d), "lengths");
    let mut d = silo_discs(10);
    d.values[3] = f64::NAN;
    ok(dp(&d), "NaN value");
    let mut d = silo_discs(10);
    d.centres[3].1 = f64::INFINITY;
    ok(dp(&d), "inf centre");
    let mut d = silo_discs(10);
    d.radii[0] = 0.0;
    ok(dp(&d), "zero radius");
    let mut d = silo_discs(10);
    d.colour_range = Some((1.0, 0.0));
    ok(dp(&d), "reversed colour range");
    let mut d = silo_discs(10);
    d.y_range = (0.0, 1e6);
    assert!(ok(dp(&d), "too tall").contains("narrower"));
    ok(discs_png(&silo_discs(10), &dir, 400), "unwritable");
}

#[test]
fn viridis_runs_dark_to_light_through_its_anchors() {
    assert_eq!(viridis(0.0), [0x44, 0x01, 0x54]);
    assert_eq!(viridis(0.5), [0x21, 0x90, 0x8c]);
    assert_eq!(viridis(1.0), [0xfd, 0xe7, 0x25]);
    assert_eq!(viridis(-3.0), viridis(0.0));
    assert_eq!(viridis(7.0), viridis(1.0));
    // Halfway between two anchors: their mean.
    assert_eq!(viridis(1.0 / 16.0), [0x46, 0x17, 0x68]);
    // Lightness (Rec. 709 luma) rises from anchor to anchor, and between
    // them within the rounding to 8 bits (at most one level).
    let luma = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
    let anchors: Vec<f64> = (0..=8).map(|k| luma(viridis(k as f64 / 8.0))).collect();
    assert!(
        anchors.windows(2).all(|w| w[1] > w[0] + 10.0),
        "{anchors:?}"
    );
    let l: Vec<f64> = (0..=256).map(|k| luma(viridis(k as f64 / 256.0))).collect();
    assert!(l.windows(2).all(|w| w[1] > w[0] - 1.0), "{l:?}");
}

#[test]
fn tick_labels_are_short() {
    assert_eq!(tick_label(0.0), "0");
    assert_eq!(tick_label(0.1 + 0.2), "0.3");
    assert_eq!(tick_label(250.0), "250");
    assert_eq!(tick_label(-2.5), "-2.5");
    assert_eq!(tick_label(1e-4), "1e-4");
    assert_eq!(tick_label(1.5e6), "1.5e6");
    assert_eq!(tick_label(123456.0), "123456");
}

#[test]
fn a_missing_font_is_a_clear_error() {
    let e = font::find(Some(Path::new("/no/such/font.ttf")), &[]).expect_err("explicit");
    assert!(e.contains("LMPGRAN_FONT=/no/such/font.ttf"), "{e}");
    let e = font::find(None, &["/no/such/a.ttf", "/no/such/b.ttf"]).expect_err("none");
    assert!(
        e.contains("fonts-dejavu-core") && e.contains("/no/such/b.ttf"),
        "{e}"
    );
    // Figures need one of the system fonts (Debian: fonts-dejavu-core).
    let (p, bytes) = font::find(None, font::SYSTEM_FONTS)
        .expect("a system TrueType font: apt-get install fonts-dejavu-core");
    assert!(font::SYSTEM_FONTS.iter().any(|c| Path::new(c) == p));
    assert_eq!(
        &bytes[..4],
        &[0, 1, 0, 0],
        "{}: a TrueType file",
        p.display()
    );
}
