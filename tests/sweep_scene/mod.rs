//! The small scene the sweep tests run: scripts/silo.in with 600 atoms in
//! a silo 23.3 diameters wide, created just above its floor, so that it
//! settles in 8000 steps at 10 g and drains in a few ten thousand.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn small_silo() -> String {
    let s = std::fs::read_to_string(root().join("scripts/silo.in")).unwrap();
    let mut out = s.clone();
    for (from, to) in [
        ("create_atoms 1 random 30000", "create_atoms 1 random 600"),
        ("variable yhi equal 73.3", "variable yhi equal 33.3"),
        ("variable zhhi equal 450 ", "variable zhhi equal 5   "),
        ("variable zllo equal -10 ", "variable zllo equal -19.5 "),
    ] {
        assert_eq!(out.matches(from).count(), 1, "{from}");
        out = out.replacen(from, to, 1);
    }
    out
}

pub const GRID: &str = "E,g,D0\n1e5,10,10\n1e5,10,14\n1e6,10,10\n1e6,10,14\n";

/// A scratch directory with the small scene (small.in) and the grid (grid.csv).
pub fn setup(name: &str) -> PathBuf {
    let d = root().join("target").join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("small.in"), small_silo()).unwrap();
    std::fs::write(d.join("grid.csv"), GRID).unwrap();
    d
}

/// `lmpgran sweep ARGS` in `dir`, with extra environment.
pub fn sweep(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lmpgran"));
    c.arg("sweep").args(args).current_dir(dir);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run lmpgran sweep")
}

pub fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The thermo rows of a log (step, atoms, ke: the CPU column goes).
pub fn thermo(log: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(log).unwrap();
    text.lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 4 && w.iter().all(|x| x.parse::<f64>().is_ok()))
                .then(|| format!("{} {} {}", w[0], w[2], w[3]))
        })
        .collect()
}
