//! Time to write each kind of figure at the sizes the analysis uses:
//! `cargo bench --bench figures` (figures kept in target/figures-bench/).

use lmpgran::plot::*;
use std::path::PathBuf;
use std::time::Instant;

/// Median wall time of `f` over `n` runs, in milliseconds.
fn median_ms(n: usize, mut f: impl FnMut()) -> f64 {
    let mut t: Vec<f64> = (0..n)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(|a, b| a.total_cmp(b));
    t[n / 2]
}

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/figures-bench");
    std::fs::create_dir_all(&dir).expect("create target/figures-bench");

    // A silo frame: 30000 discs of diameter 1 packed in the 63.3-wide silo.
    let n = 30000;
    let centres: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let (r, c) = (i / 63, i % 63);
            let shift = if r % 2 == 1 { 0.5 } else { 0.0 };
            (10.5 + c as f64 + shift, -19.5 + r as f64 * 0.87)
        })
        .collect();
    let discs = Discs {
        title: "30000 discs".into(),
        colour_label: "vz".into(),
        values: centres.iter().map(|c| (c.1 * 0.05).sin() * c.0).collect(),
        radii: vec![0.5; n],
        centres,
        x_range: (10.0, 73.3),
        y_range: (-20.0, 450.0),
        colour_range: None,
    };
    for w in [400, 800] {
        let path = dir.join(format!("discs_{w}.png"));
        let ms = median_ms(5, || discs_png(&discs, &path, w).expect("discs_png"));
        println!("discs_png   30000 discs, {w} px wide: {ms:.1} ms");
    }

    // A speed spacetime diagram: 5601 frames x 100 height bins.
    let (nx, ny) = (5601, 100);
    let values = (0..nx * ny)
        .map(|k| {
            let (i, j) = ((k % nx) as f64, (k / nx) as f64);
            (0.05 * i - 0.3 * j).sin().abs() * (1.0 + j / 100.0)
        })
        .collect();
    let grid = Grid {
        title: "Speed".into(),
        x_label: "t (s)".into(),
        y_label: "z".into(),
        colour_label: "|v|".into(),
        x_range: (0.0, 560.0),
        y_range: (-20.0, 400.0),
        nx,
        ny,
        values,
    };
    let path = dir.join("spacetime.png");
    let ms = median_ms(5, || {
        heatmap_png(&grid, &path, 1200, 800).expect("heatmap_png")
    });
    println!("heatmap_png 5601 x 100 cells, 1200 x 800: {ms:.1} ms");

    // W(t) over 5601 frames.
    let t: Vec<f64> = (0..5601).map(|i| i as f64 * 0.1).collect();
    let plot = XYPlot {
        title: "Flow rate".into(),
        x_label: "t (s)".into(),
        y_label: "W (kg/s)".into(),
        series: vec![Series {
            label: "W".into(),
            // Steady flow with frame-to-frame scatter (a fixed pseudo-random sequence).
            y: (0..t.len())
                .scan(12345u64, |s, _| {
                    *s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    Some(220.0 + 26.0 * ((*s >> 11) as f64 / (1u64 << 53) as f64 - 0.5))
                })
                .collect(),
            x: t,
            yerr: None,
            style: SeriesStyle::Line,
        }],
        log_x: false,
        log_y: false,
    };
    let path = dir.join("flow.png");
    let ms = median_ms(5, || xy_png(&plot, &path, 1000, 700).expect("xy_png"));
    println!("xy_png      5601 points, 1000 x 700: {ms:.1} ms");
}
