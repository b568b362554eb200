//! The dump line kernels alone, on atom lines in memory, one thread, frame
//! by frame as `lmpgran analyze` reads them: `cargo bench --bench scan --
//! [DUMP]`. Lines are the 9-column atom lines of SCAN_MB megabytes (env;
//! default 64) of DUMP from byte DUMP_OFFSET on (default 3e9, the middle of
//! the A.1 run), or generated %g lines when no dump is given. SCAN_ONLY=TEXT
//! keeps the rows whose plan and kernel name contain TEXT. A last row adds
//! `analyze waves`' binning (`Bins::mean_speeds`) to the fastest kernel's
//! reading, frame by frame.

use lmpgran::analyze::scan::{atom_lines, Field, Kernel, LinePlan, Out};
use lmpgran::analyze::waves::Bins;
use std::time::Instant;

const FRAME: usize = 20_000;

fn generated() -> Vec<u8> {
    let mut s = String::new();
    let mut r = 12345u64;
    let mut next = || {
        r = r.wrapping_mul(6364136223846793005).wrapping_add(1);
        (r >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..900_000 {
        let y = 10.0 + 63.0 * next();
        let z = 400.0 * next();
        let (vy, vz) = (0.2 * next() - 0.1, -next());
        s += &format!(
            "{:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} 138.6 {}\n",
            10.5 + next() * 0.2,
            y,
            z,
            vy,
            vz,
            next() - 0.5,
            next() - 0.5,
            i + 1
        );
    }
    s.into_bytes()
}

/// Seconds of the fastest of 8 passes over the frames (`frames`: their
/// starts in `text`): each frame's lines read by `kernel` into columns
/// reused as analyze does (they stay in cache), then handed to `then`.
fn fastest_pass(
    frames: &[usize],
    text: &[u8],
    kernel: Kernel,
    plan: &LinePlan,
    mut then: impl FnMut(&[Vec<f64>]),
) -> f64 {
    let mut cols = vec![vec![0f64; FRAME]; 4];
    let mut best = f64::INFINITY;
    for _ in 0..8 {
        let t = Instant::now();
        for w in frames.windows(2) {
            cols.iter_mut().for_each(Vec::clear);
            let mut out = Out {
                cols: &mut cols,
                count: 0,
            };
            atom_lines(kernel, text, w[0], FRAME, plan, &mut out).expect("the lines read");
            then(&cols);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    best
}

fn main() {
    let path = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let text = match &path {
        Some(p) => {
            let off: u64 = std::env::var("DUMP_OFFSET")
                .ok()
                .and_then(|s| s.parse::<f64>().ok())
                .map_or(3_000_000_000, |x| x as u64);
            use std::io::{Read, Seek};
            let mut f = std::fs::File::open(p).expect("cannot open the dump");
            f.seek(std::io::SeekFrom::Start(off)).expect("seek");
            let mb: usize = std::env::var("SCAN_MB")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(64);
            let mut buf = vec![0u8; mb << 20];
            let n = f.read(&mut buf).expect("read");
            buf.truncate(n);
            let mut lines = Vec::new();
            for l in buf.split(|&b| b == b'\n').skip(1) {
                if l.split(|&b| b == b' ').filter(|t| !t.is_empty()).count() == 9 {
                    lines.extend_from_slice(l);
                    lines.push(b'\n');
                }
            }
            lines
        }
        None => generated(),
    };
    // Frames of FRAME lines (the A.1 run's are 3800 to 30000).
    let mut frames = vec![0];
    let mut lines = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            lines += 1;
            if lines % FRAME == 0 {
                frames.push(i + 1);
            }
        }
    }
    let n = lines - lines % FRAME;
    let names: Vec<String> = ["x", "y", "z", "vy", "vz", "fy", "fz", "v_timecopy", "id"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let plans: [(&str, Vec<Field>); 3] = [
        (
            "flow (count z)",
            vec![Field::Skip, Field::Skip, Field::CountAtOrAbove],
        ),
        (
            "waves (y z vy vz)",
            vec![
                Field::Skip,
                Field::Value(0),
                Field::Value(1),
                Field::Value(2),
                Field::Value(3),
            ],
        ),
        (
            "profile (y z)",
            vec![Field::Skip, Field::Value(0), Field::Value(1)],
        ),
    ];
    println!(
        "{n} lines in frames of {FRAME}, {:.1} bytes a line ({}); fastest of 8, one thread",
        text.len() as f64 / n as f64,
        path.as_deref().unwrap_or("generated")
    );
    for (what, fields) in &plans {
        let plan = LinePlan {
            fields,
            threshold: -20.0,
            names: &names,
        };
        for k in Kernel::here() {
            // SCAN_ONLY=TEXT: only the rows whose plan and kernel contain TEXT.
            if let Ok(only) = std::env::var("SCAN_ONLY") {
                if !format!("{what} {k:?}").contains(&only) {
                    continue;
                }
            }
            let best = fastest_pass(&frames, &text, k, &plan, |cols| {
                std::hint::black_box(cols);
            });
            println!(
                "{what:<20} {k:<8?} {:6.2} ns a line  {:6.2} GB/s",
                best * 1e9 / n as f64,
                frames[frames.len() - 1] as f64 / best / 1e9
            );
        }
    }
    if std::env::var("SCAN_ONLY").is_ok_and(|o| !"waves + binning".contains(&o)) {
        return;
    }
    // Each frame read by the fastest kernel and binned at once, as
    // `analyze waves` does by default (1 d bins from the outlet up, in the
    // silo), its columns still in cache: less the `waves` row above, the
    // binning's cost.
    let plan = LinePlan {
        fields: &plans[1].1,
        threshold: -20.0,
        names: &names,
    };
    let bins = Bins {
        outlet_z: -20.0,
        height: 1.0,
        count: 400,
        silo_y: (10.0, 73.3),
    };
    let best = fastest_pass(&frames, &text, Kernel::best(), &plan, |c| {
        std::hint::black_box(bins.mean_speeds(&c[0], &c[1], &c[2], &c[3], None));
    });
    println!(
        "{:<29} {:6.2} ns a line",
        "waves + binning",
        best * 1e9 / n as f64
    );
}
