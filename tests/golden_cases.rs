//! Small golden cases against Debian LAMMPS (golden/cases/*): each isolates
//! one feature. Few-particle dumps must agree to round-off at every frame,
//! thermo rows exactly, and warnings/errors must be LAMMPS's.

mod common;
use common::*;
use lmpgran::diff::read_dump;
use std::path::Path;

/// Log lines that legitimately differ between LAMMPS and lmpgran.
fn comparable_log(log: &str) -> Vec<String> {
    log.lines()
        .filter(|l| {
            !(l.starts_with("LAMMPS (")
                || l.starts_with("  granular engine")
                || l.starts_with("lmpgran")
                || l.starts_with("  ")
                || l.starts_with("OMP_NUM_THREADS")
                || l.starts_with("Total wall time"))
        })
        .map(|l| l.split(" (src/").next().unwrap().to_string())
        .collect()
}

fn run_case(name: &str) -> (std::path::PathBuf, std::path::PathBuf, bool) {
    let case = golden(&format!("cases/{name}"));
    let dir = scratch(&format!("case_{name}"));
    std::fs::copy(case.join("in.lmp"), dir.join("in.lmp")).unwrap();
    let out = lmpgran(&dir, &["-in", "in.lmp", "-screen", "none"]);
    let expect_error = case.join("expect_error").exists();
    assert_eq!(
        out.status.code(),
        Some(if expect_error { 1 } else { 0 }),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (case, dir, expect_error)
}

/// Every numeric column of every frame within `rel` of LAMMPS, relative to
/// the column's largest magnitude in that frame.
fn assert_dumps_match(case: &Path, dir: &Path, file: &str, rel: f64) {
    assert_dumps_match_run(case, "lmp1", dir, file, rel)
}

/// The same against LAMMPS's outputs in `case/run`.
fn assert_dumps_match_run(case: &Path, run: &str, dir: &Path, file: &str, rel: f64) {
    let ours = read_dump(dir.join(file).to_str().unwrap()).unwrap();
    let theirs = read_dump(case.join(run).join(format!("{file}.gz")).to_str().unwrap()).unwrap();
    assert_eq!(ours.len(), theirs.len(), "{file}: frame count");
    for (a, b) in ours.iter().zip(&theirs) {
        assert_eq!(a.step, b.step);
        assert_eq!(a.columns, b.columns);
        assert_eq!(a.rows.len(), b.rows.len(), "step {}: atom count", a.step);
        let id = a.col("id").unwrap();
        let mut ra = a.rows.clone();
        let mut rb = b.rows.clone();
        ra.sort_by(|p, q| p[id].total_cmp(&q[id]));
        rb.sort_by(|p, q| p[id].total_cmp(&q[id]));
        for c in 0..a.columns.len() {
            let scale = rb.iter().map(|r| r[c].abs()).fold(0.0, f64::max);
            for (x, y) in ra.iter().zip(&rb) {
                let err = (x[c] - y[c]).abs();
                assert!(
                    err <= rel * scale || err == 0.0,
                    "{file} step {} atom {} column {}: {} vs LAMMPS {} (scale {scale})",
                    a.step,
                    y[id],
                    a.columns[c],
                    x[c],
                    y[c]
                );
            }
        }
    }
}

fn assert_logs_match(case: &Path, dir: &Path) {
    let ours = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let theirs = std::fs::read_to_string(case.join("lmp1/log.lammps")).unwrap();
    let (r, g) = (thermo_rows(&ours), thermo_rows(&theirs));
    assert_eq!(r.len(), g.len(), "thermo row count");
    for (a, b) in r.iter().zip(&g) {
        assert_eq!(a, b, "thermo row");
    }
    for w in theirs
        .lines()
        .filter(|l| l.starts_with("WARNING: Lost") || l.starts_with("ERROR"))
    {
        let w = w.split(" (src/").next().unwrap();
        assert!(ours.contains(w), "missing '{w}' in our log");
    }
}

#[test]
fn variables_and_substitution_print_like_lammps() {
    let (case, dir, _) = run_case("variables");
    let ours = comparable_log(&std::fs::read_to_string(dir.join("log.lammps")).unwrap());
    let theirs = comparable_log(&std::fs::read_to_string(case.join("lmp1/log.lammps")).unwrap());
    assert_eq!(ours, theirs);
}

#[test]
fn two_spheres_soft() {
    let (case, dir, _) = run_case("two_spheres_soft");
    assert_dumps_match(&case, &dir, "fine.dump", 1e-12);
    assert_logs_match(&case, &dir);
}

#[test]
fn two_spheres_stiff() {
    let (case, dir, _) = run_case("two_spheres_stiff");
    assert_dumps_match(&case, &dir, "fine.dump", 1e-12);
    assert_logs_match(&case, &dir);
}

#[test]
fn sphere_on_walls_edges_and_corners() {
    let (case, dir, _) = run_case("sphere_walls");
    assert_dumps_match(&case, &dir, "fine.dump", 1e-12);
    assert_logs_match(&case, &dir);
}

#[test]
fn spheres_through_union_outlet_are_lost_with_warning() {
    let (case, dir, _) = run_case("outlet_union");
    assert_dumps_match(&case, &dir, "fine.dump", 1e-12);
    assert_logs_match(&case, &dir);
}

#[test]
fn periodic_wrap_in_x_and_y() {
    let (case, dir, _) = run_case("periodic_wrap");
    assert_dumps_match(&case, &dir, "fine.dump", 1e-12);
    assert_logs_match(&case, &dir);
}

#[test]
fn lost_atoms_default_error() {
    let (case, dir, expect_error) = run_case("lost_error");
    assert!(expect_error);
    assert_logs_match(&case, &dir);
}

#[test]
fn create_atoms_random_seeds_and_regions_bit_for_bit() {
    let (case, dir, _) = run_case("create_atoms_random");
    assert_dumps_match(&case, &dir, "fine.dump", 0.0);
}

/// Two sizes and two densities: the contacts' and walls' per-pair radii
/// and masses (every other case has one size), pairs across a periodic
/// boundary, lost atoms; bit for bit as LAMMPS serial, far inside the
/// noise floor of its 1-rank vs 2-rank runs (up to 5e-10 here).
#[test]
fn two_sizes_and_densities_bit_for_bit() {
    let (case, dir, _) = run_case("polydisperse");
    assert_dumps_match(&case, &dir, "fine.dump", 0.0);
    assert_logs_match(&case, &dir);
}

/// fix viscous (f -= gamma v) on 37 spheres falling into a silo under
/// gravity, in three fix orders (drag after the wall with gravity folded
/// into the wall's pass; gravity re-created last; wall re-created last
/// with fresh history, the drag before it): bit for bit as LAMMPS serial.
#[test]
fn viscous_drag_bit_for_bit() {
    let (case, dir, _) = run_case("viscous");
    assert_dumps_match(&case, &dir, "fine.dump", 0.0);
    assert_logs_match(&case, &dir);
}

/// fix halt on a silo draining through an outlet: `error continue` ends
/// the first run when 8 atoms have gone and the next run goes on; the
/// default (soft) ends it below 30 atoms, the run after it is skipped and
/// the script goes on. Each message where LAMMPS prints it (before the
/// step's thermo row, none added on the halted step), its loop summary's
/// step count, and the trajectory bit for bit, with never-met tlimit and
/// diskfree checks unfusing steps.
#[test]
fn halt_ends_runs_as_lammps_does() {
    let (case, dir, _) = run_case("halt");
    assert_dumps_match(&case, &dir, "fine.dump", 0.0);
    assert_logs_match(&case, &dir);
    let ours = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let theirs = std::fs::read_to_string(case.join("lmp1/log.lammps")).unwrap();
    let pick = |log: &str| -> Vec<String> {
        log.lines()
            .filter(|l| {
                l.starts_with("Fix halt")
                    || l.starts_with("Loop time")
                    || l.starts_with("after the halt")
                    || l.starts_with("Step ")
            })
            .map(|l| {
                let l = l.split(" (src/").next().unwrap();
                match l.find(" on 1 procs") {
                    Some(k) => l[k..].to_string(),
                    None => l.to_string(),
                }
            })
            .collect()
    };
    assert_eq!(pick(&ours), pick(&theirs));
    assert_eq!(pick(&ours).len(), 7, "{:?}", pick(&ours));
}

/// Many-particle rule: at every frame the largest position error is at
/// most 10x LAMMPS's own 1-rank vs 2-rank divergence (floor 1e-12).
fn assert_within_noise_floor(case: &Path, dir: &Path) {
    use lmpgran::diff::compare;
    let fa = read_dump(dir.join("fine.dump").to_str().unwrap()).unwrap();
    let fb = read_dump(case.join("lmp1/fine.dump.gz").to_str().unwrap()).unwrap();
    let d = compare(&fa, &fb, false, 1.0).unwrap();
    let text = std::fs::read_to_string(case.join("divergence.json")).unwrap();
    let noise: Vec<f64> = text
        .split("\"max_pos\":")
        .skip(1)
        .map(|s| s[..s.find(',').unwrap()].parse().unwrap())
        .collect();
    assert_eq!(d.len(), noise.len());
    for (f, n) in d.iter().zip(&noise) {
        assert_eq!(f.only_a + f.only_b, 0, "step {}: different atoms", f.step);
        assert!(
            f.max_pos <= 10.0 * n.max(1e-12),
            "step {}: {:e} vs noise {:e}",
            f.step,
            f.max_pos,
            n
        );
    }
}

#[test]
fn softest_corner_e1e4_at_10g_within_noise_floor() {
    let (case, dir, _) = run_case("corner_soft_10g");
    assert_within_noise_floor(&case, &dir);
    assert_logs_match(&case, &dir);
}

#[test]
fn stiffest_corner_e1e7_at_01g_within_noise_floor() {
    let (case, dir, _) = run_case("corner_stiff_01g");
    assert_within_noise_floor(&case, &dir);
    assert_logs_match(&case, &dir);
}

#[test]
fn gz_dump_is_the_text_dump_compressed() {
    use std::io::Read;
    let script = "units si\natom_style sphere\nboundary p p f\nregion box block 0 10 0 10 0 10\ncreate_box 1 box\n\
                  create_atoms 1 random 50 7 NULL\nset type 1 diameter 1 density 1\n\
                  dump a all custom 1 plain.dump id x y z radius\ndump b all custom 1 packed.dump.gz id x y z radius\nrun 0\n";
    let (code, text, dir) = run_script("gz", script);
    assert_eq!(code, 0, "{text}");
    let plain = std::fs::read_to_string(dir.join("plain.dump")).unwrap();
    let mut unpacked = String::new();
    flate2::read::GzDecoder::new(std::fs::File::open(dir.join("packed.dump.gz")).unwrap())
        .read_to_string(&mut unpacked)
        .unwrap();
    assert_eq!(plain, unpacked);
    assert_eq!(plain.lines().count(), 9 + 50);
}

/// The restart case run in one process (settle, periodic restart files
/// forcing list rebuilds as in LAMMPS, a new wall, drain): bit for bit.
#[test]
fn restart_case_in_one_process_bit_for_bit() {
    let (case, dir, _) = run_case("restart");
    assert_dumps_match(&case, &dir, "fine.dump", 0.0);
    assert_logs_match(&case, &dir);
    for f in [
        "every.4000.restart",
        "every.8000.restart",
        "every.12000.restart",
        "a.restart",
        "b.restart",
    ] {
        assert!(
            dir.join(f).exists(),
            "periodic restart file {f} not written"
        );
    }
}

/// The same scene as two scripts through `write_restart`/`read_restart`:
/// lmpgran's second script runs as LAMMPS's does from LAMMPS's restart
/// file, bit for bit. (Both depart from the run in one process, as the
/// restored pair style limits its damping: restart_vs_continuation.json.)
#[test]
fn restart_file_carries_the_run_on_as_lammps_does() {
    let case = golden("cases/restart");
    let dir = scratch("case_restart_two_scripts");
    for f in ["in.settle.lmp", "in.drain.lmp"] {
        std::fs::copy(case.join(f), dir.join(f)).unwrap();
    }
    for (script, log) in [
        ("in.settle.lmp", "settle.log"),
        ("in.drain.lmp", "log.lammps"),
    ] {
        let out = lmpgran(&dir, &["-in", script, "-log", log, "-screen", "none"]);
        assert!(
            out.status.success(),
            "{script}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let drain = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    assert!(drain.contains("Reading restart file ...\n") && drain.contains("  1992 atoms\n"));
    assert_dumps_match_run(&case, "lmp_restart", &dir, "fine.dump", 0.0);
    for (ours, theirs) in [("settle.log", "settle.log"), ("log.lammps", "log.lammps")] {
        let a = thermo_rows(&std::fs::read_to_string(dir.join(ours)).unwrap());
        let b =
            thermo_rows(&std::fs::read_to_string(case.join("lmp_restart").join(theirs)).unwrap());
        assert_eq!(a, b, "{ours}: thermo rows");
    }
}
