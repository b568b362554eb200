//! The thesis scene (appendix A.1, runs shortened) against Debian LAMMPS:
//! the step-0 frame line by line, positions over 4000 steps against
//! LAMMPS's own 1-vs-2-rank divergence, the thermo table, and (stronger
//! than the criteria) both dumps byte for byte.

mod common;
use common::*;
use lmpgran::diff::{compare, read_dump};

#[test]
fn thesis_first_4000_steps_match_lammps() {
    let (case, dir) = run_golden("thesis/a1_3000", "thesis_golden");

    // 1. Step 0 of the thesis's own dump, default formats: every line equal
    //    when sorted by id, except at most 0.1% differing in a force's last digit.
    let ours = read_text_frames(&dir.join("CAbox_pour20d.dump"));
    let theirs = read_text_frames_gz(&case.join("lmp1/CAbox_pour20d.dump.gz"));
    let (h0, mut a0) = ours[0].clone();
    let (g0, mut b0) = theirs[0].clone();
    assert_eq!(h0, g0, "dump header");
    let id = |l: &String| l.split_whitespace().last().unwrap().parse::<i64>().unwrap();
    a0.sort_by_key(id);
    b0.sort_by_key(id);
    assert_eq!(a0.len(), 30000);
    let mut differing = 0;
    for (a, b) in a0.iter().zip(&b0) {
        if a != b {
            differing += 1;
            let (wa, wb): (Vec<&str>, Vec<&str>) = (
                a.split_whitespace().collect(),
                b.split_whitespace().collect(),
            );
            for k in 0..wa.len() {
                if wa[k] != wb[k] {
                    assert!(k == 5 || k == 6, "only fy, fz may differ: {a} vs {b}");
                }
            }
        }
    }
    assert!(
        differing * 1000 <= a0.len(),
        "{differing} lines differ at step 0"
    );

    // 2. Positions with 17 digits: error at most 10x LAMMPS 1-vs-2-rank.
    let fa = read_dump(dir.join("fine.dump").to_str().unwrap()).unwrap();
    let fb = read_dump(case.join("lmp1/fine.dump.gz").to_str().unwrap()).unwrap();
    let ours_vs_lammps = compare(&fa, &fb, false, 1.0).unwrap();
    let floor = divergence(&case);
    assert_eq!(ours_vs_lammps.len(), floor.len());
    for (d, (step, noise)) in ours_vs_lammps.iter().zip(&floor) {
        assert_eq!(d.step, *step);
        assert_eq!(d.matched, 30000);
        let limit = 10.0 * noise.max(1e-12);
        println!(
            "step {:5}: lmpgran vs LAMMPS {:.3e}, LAMMPS 1 vs 2 ranks {:.3e}",
            d.step, d.max_pos, noise
        );
        assert!(
            d.max_pos <= limit,
            "step {}: error {:e} > 10 x {:e}",
            d.step,
            d.max_pos,
            noise
        );
    }

    // 3. Thermo rows: step, atoms and kinetic energy printed identically.
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let ref_log = std::fs::read_to_string(case.join("lmp1/log.lammps")).unwrap();
    let (r, g) = (thermo_rows(&log), thermo_rows(&ref_log));
    assert_eq!(r.len(), g.len());
    for (a, b) in r.iter().zip(&g) {
        assert_eq!((&a[0], &a[2], &a[3]), (&b[0], &b[2], &b[3]), "thermo row");
    }

    // 4. Beyond the criteria: every force is summed in LAMMPS's order, so
    //    both dumps, every frame (30000 atoms, through the outlet opening),
    //    are LAMMPS's byte for byte.
    for name in ["CAbox_pour20d.dump", "fine.dump"] {
        let ours = std::fs::read_to_string(dir.join(name)).unwrap();
        let theirs = gunzip(&case.join(format!("lmp1/{name}.gz")));
        let first = ours.lines().zip(theirs.lines()).position(|(a, b)| a != b);
        assert_eq!(first, None, "{name}: first differing line (0-based)");
        assert_eq!(ours.len(), theirs.len(), "{name}: length");
    }
}

/// Longer, where chaos would amplify any difference in the last bit: the
/// first 15000 steps of the dense random start, with spheres flung out of
/// the silo and across the periodic x boundary (pairs LAMMPS's newton-off
/// lists keep from both sides). Positions and velocities at 17 digits are
/// LAMMPS's byte for byte.
#[test]
fn thesis_first_15000_steps_are_lammps_byte_for_byte() {
    let (case, dir) = run_golden("thesis/a1_15000", "thesis_golden_15000");
    let ours = std::fs::read_to_string(dir.join("fine.dump")).unwrap();
    let theirs = gunzip(&case.join("lmp1/fine.dump.gz"));
    let frames = ours.lines().filter(|l| *l == "ITEM: TIMESTEP").count();
    assert_eq!(frames, 4, "frames at steps 0, 5000, 10000, 15000");
    let first = ours.lines().zip(theirs.lines()).position(|(a, b)| a != b);
    assert_eq!(first, None, "first differing line (0-based)");
    assert_eq!(ours.len(), theirs.len());
}

fn divergence(case: &std::path::Path) -> Vec<(i64, f64)> {
    let text = std::fs::read_to_string(case.join("divergence.json")).unwrap();
    text.split('{')
        .skip(1)
        .map(|obj| {
            let field = |k: &str| {
                let s = &obj[obj.find(&format!("\"{k}\":")).unwrap() + k.len() + 3..];
                s[..s.find([',', '}']).unwrap()].to_string()
            };
            (
                field("step").parse().unwrap(),
                field("max_pos").parse().unwrap(),
            )
        })
        .collect()
}

type TextFrame = (Vec<String>, Vec<String>);

fn split_frames(text: &str) -> Vec<TextFrame> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let n: usize = lines[i + 3].parse().unwrap();
        let head = lines[i..i + 9].iter().map(|s| s.to_string()).collect();
        let body = lines[i + 9..i + 9 + n]
            .iter()
            .map(|s| s.to_string())
            .collect();
        out.push((head, body));
        i += 9 + n;
    }
    out
}

fn read_text_frames(p: &std::path::Path) -> Vec<TextFrame> {
    split_frames(&std::fs::read_to_string(p).unwrap())
}

fn gunzip(p: &std::path::Path) -> String {
    use std::io::Read;
    let mut s = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(p).unwrap())
        .read_to_string(&mut s)
        .unwrap();
    s
}

fn read_text_frames_gz(p: &std::path::Path) -> Vec<TextFrame> {
    split_frames(&gunzip(p))
}
