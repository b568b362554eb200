//! `lmpgran diff A.dump B.dump`: compare two LAMMPS-format dumps frame by
//! frame — position and velocity errors of matched atoms.

use clap::Parser;
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};

/// One dump frame: its step and per-atom columns by name.
#[derive(Clone, Debug)]
pub struct Frame {
    pub step: i64,
    pub columns: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl Frame {
    pub fn col(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// Read every frame of a text dump (gzip if the name ends in `.gz`).
pub fn read_dump(path: &str) -> Result<Vec<Frame>, String> {
    let f = std::fs::File::open(path).map_err(|e| format!("Cannot open dump {path}: {e}"))?;
    let r: Box<dyn Read> = if path.ends_with(".gz") {
        Box::new(flate2::read::MultiGzDecoder::new(f))
    } else {
        Box::new(f)
    };
    let mut lines = BufReader::with_capacity(1 << 20, r).lines();
    let mut frames = Vec::new();
    let bad = |what: &str| format!("{path}: not a LAMMPS dump ({what})");
    let next =
        |lines: &mut std::io::Lines<BufReader<Box<dyn Read>>>| -> Result<Option<String>, String> {
            match lines.next() {
                None => Ok(None),
                Some(Ok(l)) => Ok(Some(l)),
                Some(Err(e)) => Err(format!("{path}: {e}")),
            }
        };
    while let Some(l) = next(&mut lines)? {
        if l.trim().is_empty() {
            continue;
        }
        if l.trim() != "ITEM: TIMESTEP" {
            return Err(bad(&format!("expected ITEM: TIMESTEP, found '{l}'")));
        }
        let step: i64 = next(&mut lines)?
            .ok_or_else(|| bad("truncated"))?
            .trim()
            .parse()
            .map_err(|_| bad("step"))?;
        let mut n: Option<usize> = None;
        let columns: Vec<String>;
        loop {
            let l = next(&mut lines)?.ok_or_else(|| bad("truncated header"))?;
            if l.starts_with("ITEM: NUMBER OF ATOMS") {
                n = Some(
                    next(&mut lines)?
                        .ok_or_else(|| bad("truncated"))?
                        .trim()
                        .parse()
                        .map_err(|_| bad("count"))?,
                );
            } else if l.starts_with("ITEM: BOX BOUNDS") {
                for _ in 0..3 {
                    next(&mut lines)?;
                }
            } else if let Some(c) = l.strip_prefix("ITEM: ATOMS") {
                columns = c.split_whitespace().map(String::from).collect();
                break;
            } else if l.starts_with("ITEM:") {
                next(&mut lines)?;
            } else {
                return Err(bad(&format!("unexpected line '{l}'")));
            }
        }
        let n = n.ok_or_else(|| bad("no NUMBER OF ATOMS"))?;
        // The count is the file's word: rows are reserved up to a bound
        // and grow as they are read.
        let mut rows = Vec::with_capacity(n.min(1 << 16));
        for _ in 0..n {
            let l = next(&mut lines)?.ok_or_else(|| bad("truncated atoms"))?;
            let row: Vec<f64> = l
                .split_whitespace()
                .map(|t| t.parse().unwrap_or(f64::NAN))
                .collect();
            if row.len() != columns.len() {
                return Err(bad(&format!(
                    "atom line with {} values for {} columns",
                    row.len(),
                    columns.len()
                )));
            }
            rows.push(row);
        }
        frames.push(Frame {
            step,
            columns,
            rows,
        });
    }
    Ok(frames)
}

/// Errors of one common frame.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameDiff {
    pub step: i64,
    pub matched: usize,
    pub only_a: usize,
    pub only_b: usize,
    pub max_pos: f64,
    pub rms_pos: f64,
    pub max_vel: Option<f64>,
}

fn pos_cols(f: &Frame) -> Option<[usize; 3]> {
    for names in [["x", "y", "z"], ["xu", "yu", "zu"]] {
        if let (Some(a), Some(b), Some(c)) = (f.col(names[0]), f.col(names[1]), f.col(names[2])) {
            return Some([a, b, c]);
        }
    }
    None
}

/// Compare two dumps. Atoms are matched by id, or, with `by_position`,
/// B's ids are mapped to A's through identical first-frame positions
/// (for runs that number atoms differently). Errors are in units of
/// `diameter`.
pub fn compare(
    a: &[Frame],
    b: &[Frame],
    by_position: bool,
    diameter: f64,
) -> Result<Vec<FrameDiff>, String> {
    let (fa, fb) = (
        a.first().ok_or("first dump has no frames")?,
        b.first().ok_or("second dump has no frames")?,
    );
    let ida = fa.col("id").ok_or("first dump has no id column")?;
    let idb = fb.col("id").ok_or("second dump has no id column")?;
    let pa = pos_cols(fa).ok_or("first dump has no x y z columns")?;
    let pb = pos_cols(fb).ok_or("second dump has no x y z columns")?;
    let mut remap: HashMap<i64, i64> = HashMap::new();
    if by_position {
        // Positions agree to round-off, not bit for bit: pair each B atom
        // with the A atom nearest to it, within 1e-6 length units.
        const CELL: f64 = 1e-4;
        let cell = |r: &Vec<f64>, p: [usize; 3]| {
            [
                (r[p[0]] / CELL).floor() as i64,
                (r[p[1]] / CELL).floor() as i64,
                (r[p[2]] / CELL).floor() as i64,
            ]
        };
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (k, r) in fa.rows.iter().enumerate() {
            grid.entry(cell(r, pa)).or_default().push(k);
        }
        for r in &fb.rows {
            let c = cell(r, pb);
            let mut best: Option<(f64, usize)> = None;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(v) = grid.get(&[c[0] + dx, c[1] + dy, c[2] + dz]) else {
                            continue;
                        };
                        for &k in v {
                            let q = &fa.rows[k];
                            let d2: f64 = (0..3).map(|m| (q[pa[m]] - r[pb[m]]).powi(2)).sum();
                            if best.is_none_or(|b| d2 < b.0) {
                                best = Some((d2, k));
                            }
                        }
                    }
                }
            }
            if let Some((d2, k)) = best {
                if d2.sqrt() <= 1e-6 {
                    remap.insert(r[idb] as i64, fa.rows[k][ida] as i64);
                }
            }
        }
        if remap.is_empty() {
            return Err("--match-positions: no atom of the second dump's first frame is near a position of the first's".into());
        }
    }
    let mut out = Vec::new();
    let bsteps: HashMap<i64, &Frame> = b.iter().map(|f| (f.step, f)).collect();
    for f in a {
        let Some(g) = bsteps.get(&f.step) else {
            continue;
        };
        let va = [f.col("vx"), f.col("vy"), f.col("vz")];
        let vb = [g.col("vx"), g.col("vy"), g.col("vz")];
        let has_v = va.iter().chain(vb.iter()).all(|c| c.is_some());
        let amap: HashMap<i64, &Vec<f64>> = f.rows.iter().map(|r| (r[ida] as i64, r)).collect();
        let (mut matched, mut max_pos, mut sum2, mut max_vel) = (0usize, 0.0f64, 0.0f64, 0.0f64);
        let mut seen = 0usize;
        for r in &g.rows {
            let raw = r[idb] as i64;
            let id = if by_position {
                match remap.get(&raw) {
                    Some(&i) => i,
                    None => continue,
                }
            } else {
                raw
            };
            let Some(ra) = amap.get(&id) else { continue };
            seen += 1;
            matched += 1;
            let mut d2 = 0.0;
            for k in 0..3 {
                let d = ra[pa[k]] - r[pb[k]];
                d2 += d * d;
            }
            max_pos = max_pos.max(d2.sqrt());
            sum2 += d2;
            if has_v {
                let mut v2 = 0.0;
                for k in 0..3 {
                    let d = ra[va[k].unwrap()] - r[vb[k].unwrap()];
                    v2 += d * d;
                }
                max_vel = max_vel.max(v2.sqrt());
            }
        }
        out.push(FrameDiff {
            step: f.step,
            matched,
            only_a: f.rows.len() - seen,
            only_b: g.rows.len() - seen,
            max_pos: max_pos / diameter,
            rms_pos: if matched > 0 {
                (sum2 / matched as f64).sqrt() / diameter
            } else {
                0.0
            },
            max_vel: if has_v { Some(max_vel) } else { None },
        });
    }
    if out.is_empty() {
        return Err("the two dumps have no timestep in common".into());
    }
    Ok(out)
}

#[derive(Parser, Debug)]
#[command(
    name = "lmpgran diff",
    about = "Compare two LAMMPS-format dump files frame by frame"
)]
struct DiffArgs {
    a: String,
    b: String,
    /// Match atoms through identical positions in the first frame instead of by id.
    #[arg(long)]
    match_positions: bool,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Timestep size, to print simulated time (a dump holds only steps).
    #[arg(long, default_value_t = 0.0)]
    dt: f64,
    /// Particle diameter, the unit of position errors.
    #[arg(long, default_value_t = 1.0)]
    diameter: f64,
}

pub fn cli(args: &[String]) -> i32 {
    let a = match DiffArgs::try_parse_from(args) {
        Ok(a) => a,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    let run = || -> Result<Vec<FrameDiff>, String> {
        let fa = read_dump(&a.a)?;
        let fb = read_dump(&a.b)?;
        compare(&fa, &fb, a.match_positions, a.diameter)
    };
    match run() {
        Ok(d) => {
            if a.json {
                let rows: Vec<String> = d
                    .iter()
                    .map(|r| {
                        format!(
                            "{{\"step\":{},\"time\":{},\"matched\":{},\"only_a\":{},\"only_b\":{},\"max_pos\":{:e},\"rms_pos\":{:e},\"max_vel\":{}}}",
                            r.step,
                            if a.dt > 0.0 { format!("{:e}", r.step as f64 * a.dt) } else { "null".into() },
                            r.matched,
                            r.only_a,
                            r.only_b,
                            r.max_pos,
                            r.rms_pos,
                            r.max_vel.map(|v| format!("{v:e}")).unwrap_or("null".into())
                        )
                    })
                    .collect();
                println!("[{}]", rows.join(",\n "));
            } else {
                println!(
                    "{:>10} {:>12} {:>8} {:>7} {:>7} {:>12} {:>12} {:>12}",
                    "step",
                    "time",
                    "matched",
                    "only_A",
                    "only_B",
                    "max_pos/d",
                    "rms_pos/d",
                    "max_vel"
                );
                for r in &d {
                    println!(
                        "{:>10} {:>12} {:>8} {:>7} {:>7} {:>12.4e} {:>12.4e} {:>12}",
                        r.step,
                        if a.dt > 0.0 {
                            format!("{:.6e}", r.step as f64 * a.dt)
                        } else {
                            "-".into()
                        },
                        r.matched,
                        r.only_a,
                        r.only_b,
                        r.max_pos,
                        r.rms_pos,
                        r.max_vel.map(|v| format!("{v:.4e}")).unwrap_or("-".into())
                    );
                }
            }
            0
        }
        Err(e) => {
            eprintln!("ERROR: {e}");
            1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(step: i64, cols: &[&str], rows: Vec<Vec<f64>>) -> Frame {
        Frame {
            step,
            columns: cols.iter().map(|s| s.to_string()).collect(),
            rows,
        }
    }

    #[test]
    fn errors_by_id_and_by_position() {
        let a = vec![
            frame(
                0,
                &["id", "x", "y", "z"],
                vec![vec![1.0, 0.0, 0.0, 0.0], vec![2.0, 1.0, 0.0, 0.0]],
            ),
            frame(
                10,
                &["id", "x", "y", "z"],
                vec![vec![1.0, 0.5, 0.0, 0.0], vec![2.0, 1.0, 0.0, 0.0]],
            ),
        ];
        // Same atoms numbered the other way round, one moved by 1e-3 at step 10.
        let b = vec![
            frame(
                0,
                &["id", "x", "y", "z"],
                vec![vec![7.0, 1.0, 0.0, 0.0], vec![9.0, 0.0, 0.0, 1e-9]],
            ),
            frame(
                10,
                &["id", "x", "y", "z"],
                vec![vec![7.0, 1.0, 0.0, 0.0], vec![9.0, 0.501, 0.0, 0.0]],
            ),
        ];
        let d = compare(&a, &b, true, 2.0).unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!(d[1].matched, 2);
        assert!((d[1].max_pos - 0.0005).abs() < 1e-12, "{}", d[1].max_pos);
        // By id nothing matches: every atom is only in A or only in B.
        let d = compare(&a, &b, false, 1.0).unwrap();
        assert_eq!((d[0].matched, d[0].only_a, d[0].only_b), (0, 2, 2));
    }

    #[test]
    fn incomparable_dumps_are_errors() {
        let a = vec![frame(
            0,
            &["id", "x", "y", "z"],
            vec![vec![1.0, 0.0, 0.0, 0.0]],
        )];
        let b = vec![frame(
            5,
            &["id", "x", "y", "z"],
            vec![vec![1.0, 0.0, 0.0, 0.0]],
        )];
        assert!(compare(&a, &b, false, 1.0)
            .unwrap_err()
            .contains("no timestep in common"));
        let c = vec![frame(0, &["id", "vx"], vec![vec![1.0, 0.0]])];
        assert!(compare(&a, &c, false, 1.0)
            .unwrap_err()
            .contains("no x y z"));
        let e = vec![frame(0, &["x", "y", "z"], vec![vec![0.0, 0.0, 0.0]])];
        assert!(compare(&a, &e, false, 1.0)
            .unwrap_err()
            .contains("no id column"));
        assert!(read_dump("/nonexistent.dump").is_err());
    }
}
