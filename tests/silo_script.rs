//! scripts/silo.in, the thesis's silo with Table A.3's parameters as index
//! variables: with its defaults it is appendix A.1 (thesis_a1.in), dump
//! for dump, through the settling, the opening and the discharge; and
//! Debian's LAMMPS runs it unchanged, writing the dump lmpgran writes.

mod common;
use common::*;
use std::io::Write;
use std::path::Path;

/// Both scripts with the same scene edits (600 atoms created just above
/// the floor, so that the pile is on the floor when the outlet opens).
fn small(script: &str, zhhi: &str, zllo: &str) -> String {
    edited(
        script,
        &[
            ("create_atoms 1 random 30000", "create_atoms 1 random 600"),
            (zhhi, "variable zhhi equal -10 "),
            (zllo, "variable zllo equal -19.5 "),
        ],
    )
}

fn last_frame_lowest_z(dump: &[u8]) -> f64 {
    let text = String::from_utf8_lossy(dump);
    let start = text.rfind("ITEM: ATOMS").unwrap();
    text[start..]
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().nth(2)?.parse::<f64>().ok())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn with_its_defaults_silo_in_is_appendix_a1() {
    let a1 = std::fs::read_to_string(shared_inputs().join("thesis_a1.in")).unwrap();
    let a1 = small(&a1, "variable zhhi equal 450", "variable zllo equal -10");
    let a1 = edited(
        &a1,
        &[("run 600000", "run 12000"), ("run 5000000", "run 13000")],
    );
    let silo = std::fs::read_to_string(root().join("scripts/silo.in")).unwrap();
    let silo = small(
        &silo,
        "variable zhhi equal 450 ",
        "variable zllo equal -10 ",
    );
    let (da, ds) = (scratch("silo_script/a1"), scratch("silo_script/silo"));
    std::fs::write(da.join("in.lmp"), a1).unwrap();
    std::fs::write(ds.join("in.lmp"), silo).unwrap();
    let run = |d: &Path, extra: &[&str]| {
        let mut args = vec!["-in", "in.lmp", "-screen", "none"];
        args.extend_from_slice(extra);
        let out = lmpgran(d, &args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    };
    run(&da, &[]);
    // Only the run lengths are given: everything else is silo.in's default.
    run(&ds, &["-var", "settle", "12000", "-var", "drain", "13000"]);
    let a = std::fs::read(da.join("CAbox_pour20d.dump")).unwrap();
    let s = std::fs::read(ds.join("silo.dump")).unwrap();
    // 26 frames: the settling, past A.1's list rebuild at 10000 (fix
    // balance), the opening at 12000 and the discharge.
    assert_eq!(
        String::from_utf8_lossy(&s)
            .matches("ITEM: TIMESTEP")
            .count(),
        26
    );
    assert!(a == s, "silo.in's dump differs from thesis_a1.in's");
    // The outlet opened: spheres have fallen through the floor (z = -20).
    assert!(last_frame_lowest_z(&s) < -21.0);
}

fn lammps() -> Option<&'static str> {
    let found = std::process::Command::new("lmp")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    if found {
        return Some("lmp");
    }
    let require = std::env::var("LMPGRAN_REQUIRE_LAMMPS").is_ok_and(|v| v == "1");
    // Written to stderr itself, not through the test harness's capture:
    // a skip shows in every run.
    let _ = writeln!(
        std::io::stderr(),
        "\n*** SKIPPED: Debian's LAMMPS (lmp) is not installed, so silo.in is not checked on it \
         (apt-get install lammps; LMPGRAN_REQUIRE_LAMMPS=1 makes this a failure) ***\n"
    );
    assert!(
        !require,
        "LMPGRAN_REQUIRE_LAMMPS=1 but lmp is not installed"
    );
    None
}

#[test]
fn debian_lammps_runs_silo_in_to_the_same_dump() {
    let Some(lmp) = lammps() else { return };
    let dir = scratch("silo_script/lammps");
    let script = root().join("scripts/silo.in");
    let script = script.to_str().unwrap();
    // The whole scene, ten steps settling and ten draining.
    let vars = [
        "-var",
        "settle",
        "10",
        "-var",
        "drain",
        "10",
        "-var",
        "dump_every",
        "10",
    ];
    let out = std::process::Command::new(lmp)
        .args(["-in", script, "-log", "log.lmp", "-var", "name", "lmp"])
        .args(vars)
        .current_dir(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "lmp refused silo.in:\n{text}");
    assert!(text.contains("Created 30000 atoms"), "{text}");
    assert!(!text.contains("ERROR"), "{text}");
    let mut args = vec!["-in", script, "-screen", "none", "-var", "name", "ours"];
    args.extend_from_slice(&vars);
    let ours = lmpgran(&dir, &args);
    assert!(
        ours.status.success(),
        "{}",
        String::from_utf8_lossy(&ours.stderr)
    );
    let (a, b) = (
        std::fs::read(dir.join("lmp.dump")).unwrap(),
        std::fs::read(dir.join("ours.dump")).unwrap(),
    );
    assert_eq!(
        String::from_utf8_lossy(&a)
            .matches("ITEM: TIMESTEP")
            .count(),
        3
    );
    assert!(a == b, "lmpgran's dump of silo.in differs from LAMMPS's");
}
