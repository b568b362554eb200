//! Runs that share a settled state: a checkpoint taken before the script
//! reads a variable resumes with any value of it (here the outlet width
//! D0 of scripts/silo.in, read only after the settling run), and the
//! branch writes the bytes a whole run with that value writes; a variable
//! read before the checkpoint must keep its value.

mod common;
use common::*;
use std::path::Path;

/// scripts/silo.in with 600 atoms at the thesis's packing: a scene that
/// settles and drains in a second.
pub fn small_silo() -> String {
    let s = std::fs::read_to_string(root().join("scripts/silo.in")).unwrap();
    edited(
        &s,
        &[
            ("create_atoms 1 random 30000", "create_atoms 1 random 600"),
            ("variable zhhi equal 450 ", "variable zhhi equal 0   "),
        ],
    )
}

fn run(dir: &Path, args: &[&str]) -> std::process::Output {
    let mut a = vec!["-in", "in.lmp", "-screen", "none"];
    a.extend_from_slice(args);
    lmpgran(dir, &a)
}

/// The log without timing figures (as tests/checkpoint.rs compares logs).
fn log_text(dir: &Path) -> String {
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    log.lines()
        .filter(|l| {
            !(l.starts_with("Loop time")
                || l.starts_with("Total wall time")
                || l.contains('%')
                || l.starts_with("Performance")
                || l.starts_with("Section")
                || [
                    "Pair  ", "Neigh  ", "Comm  ", "Output  ", "Modify  ", "Other  ", "---",
                ]
                .iter()
                .any(|p| l.starts_with(p))
                || l.contains("granular engine, up to")
                || l.contains(" CPU = "))
        })
        .map(|l| {
            // Thermo rows (step cpu atoms ke): the CPU column goes.
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() == 4 && w.iter().all(|x| x.parse::<f64>().is_ok()) {
                format!("{} {} {}\n", w[0], w[2], w[3])
            } else {
                format!("{l}\n")
            }
        })
        .collect()
}

const COMMON: &[&str] = &[
    "-var",
    "g",
    "10",
    "-var",
    "settle",
    "4000",
    "-var",
    "dump_every",
    "500",
];

fn with<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut v: Vec<&str> = COMMON.to_vec();
    v.extend_from_slice(extra);
    v
}

#[test]
fn a_branch_from_the_settled_state_is_the_whole_run() {
    let script = small_silo();
    let settle = scratch("branch/settle");
    std::fs::write(settle.join("in.lmp"), &script).unwrap();
    // Settle once: D0 is not given (and not read); the checkpoint is at
    // the settling run's last step, the opening run is empty.
    let out = run(
        &settle,
        &with(&[
            "-var",
            "drain",
            "0",
            "-checkpoint",
            "settled",
            "-checkpoint-every",
            "4000",
        ]),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut dumps = Vec::new();
    for d0 in ["10", "16"] {
        let whole = scratch(&format!("branch/whole{d0}"));
        std::fs::write(whole.join("in.lmp"), &script).unwrap();
        let out = run(&whole, &with(&["-var", "drain", "3000", "-var", "D0", d0]));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let branch = scratch(&format!("branch/branch{d0}"));
        std::fs::write(branch.join("in.lmp"), &script).unwrap();
        for f in ["log.lammps", "silo.dump"] {
            std::fs::copy(settle.join(f), branch.join(f)).unwrap();
        }
        let out = run(
            &branch,
            &with(&[
                "-var",
                "drain",
                "3000",
                "-var",
                "D0",
                d0,
                "-resume",
                "../settle/settled",
            ]),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let (a, b) = (
            std::fs::read(whole.join("silo.dump")).unwrap(),
            std::fs::read(branch.join("silo.dump")).unwrap(),
        );
        assert!(
            a == b,
            "D0 {d0}: the branch's dump differs from the whole run's"
        );
        assert_same_lines(&log_text(&branch), &log_text(&whole), &format!("D0 {d0}"));
        let log = log_text(&whole);
        assert!(log.contains(&format!("variable outlet_lo equal 41.65-{d0}*1/2\n")));
        dumps.push(a);
    }
    // The outlet's width matters: the two branches differ after the opening.
    assert!(dumps[0] != dumps[1]);
}

#[test]
fn a_variable_read_before_the_checkpoint_must_keep_its_value() {
    let script = small_silo();
    let dir = scratch("branch/refused");
    std::fs::write(dir.join("in.lmp"), &script).unwrap();
    let out = run(
        &dir,
        &with(&[
            "-var",
            "drain",
            "0",
            "-checkpoint",
            "settled",
            "-checkpoint-every",
            "4000",
        ]),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let before = std::fs::read(dir.join("log.lammps")).unwrap();
    // g is read while building the scene: another g is another settling.
    let mut args = vec![
        "-var",
        "g",
        "5",
        "-var",
        "settle",
        "4000",
        "-var",
        "dump_every",
        "500",
    ];
    args.extend_from_slice(&["-var", "drain", "100", "-resume", "settled"]);
    let out = run(&dir, &args);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("ERROR: Checkpoint settled was written with -var g 10, this command line has -var g 5: the script had read g before the checkpoint"),
        "{err}"
    );
    // The seed is the script's own (42424) when not given: giving one is refused too.
    let out = run(&dir, &with(&["-var", "seed", "7", "-resume", "settled"]));
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("written with no -var seed"));
    assert_eq!(std::fs::read(dir.join("log.lammps")).unwrap(), before);
    // A checkpoint of the opening run has read D0: its value is fixed.
    let out = run(
        &dir,
        &with(&[
            "-var",
            "drain",
            "2000",
            "-var",
            "D0",
            "12",
            "-checkpoint",
            "open",
            "-checkpoint-every",
            "5000",
        ]),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = run(
        &dir,
        &with(&[
            "-var", "drain", "2000", "-var", "D0", "14", "-resume", "open",
        ]),
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("-var D0 12, this command line has -var D0 14"));
}
