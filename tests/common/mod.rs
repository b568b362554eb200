//! Helpers shared by the integration tests: run the lmpgran binary in a
//! scratch directory, find the shared inputs and the golden files.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn shared_inputs() -> PathBuf {
    root().join("..").join("shared").join("inputs")
}

pub fn golden(case: &str) -> PathBuf {
    root().join("golden").join(case)
}

/// A fresh empty directory under target/ for one test.
pub fn scratch(name: &str) -> PathBuf {
    let d = root().join("target").join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run lmpgran with `args` in `dir`.
pub fn lmpgran(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run lmpgran")
}

/// Run golden case `case` (its in.lmp, as it is) in scratch directory
/// `name`; the run must succeed. Returns (case directory, run directory).
pub fn run_golden(case: &str, name: &str) -> (PathBuf, PathBuf) {
    let case = golden(case);
    let dir = scratch(name);
    std::fs::copy(case.join("in.lmp"), dir.join("in.lmp")).unwrap();
    let out = lmpgran(&dir, &["-in", "in.lmp", "-screen", "none"]);
    assert!(
        out.status.success(),
        "lmpgran failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    (case, dir)
}

/// Run a script given as text; returns (exit code, stdout + stderr).
pub fn run_script(name: &str, script: &str) -> (i32, String, PathBuf) {
    let dir = scratch(name);
    std::fs::write(dir.join("in.test"), script).unwrap();
    let out = lmpgran(&dir, &["-in", "in.test", "-echo", "none"]);
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code().unwrap_or(-1), text, dir)
}

/// Thermo rows (as whitespace-split words) of every run in a log.
pub fn thermo_rows(log: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    let mut inside = false;
    for l in log.lines() {
        if l.starts_with("Step ") {
            inside = true;
            continue;
        }
        if l.starts_with("Loop time") || l.starts_with("ERROR") {
            inside = false;
            continue;
        }
        // Warnings may interrupt a thermo table, as in LAMMPS's logs.
        if l.starts_with("WARNING") {
            continue;
        }
        if inside {
            // LAMMPS names its source line in messages (fix halt's); lmpgran does not.
            let l = l.split(" (src/").next().unwrap_or(l);
            rows.push(l.split_whitespace().map(String::from).collect());
        }
    }
    rows
}

/// `script` with each `(from, to)` edit made, each `from` found exactly
/// once (an edit that matches nothing, or several places, is a test bug).
pub fn edited(script: &str, edits: &[(&str, &str)]) -> String {
    let mut s = script.to_string();
    for (from, to) in edits {
        assert_eq!(
            s.matches(from).count(),
            1,
            "the edit of {from:?} must match exactly one place"
        );
        s = s.replacen(from, to, 1);
    }
    s
}

/// Two logs are the same line for line (the first difference is named).
pub fn assert_same_lines(got: &str, want: &str, what: &str) {
    for (k, (g, w)) in got.lines().zip(want.lines()).enumerate() {
        assert_eq!(g, w, "{what}: log line {} differs", k + 1);
    }
    assert_eq!(
        got.lines().count(),
        want.lines().count(),
        "{what}: log lengths differ"
    );
}
