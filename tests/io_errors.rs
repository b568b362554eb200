//! Interrupted output: a closed screen pipe, a full disk. Never a panic;
//! a failed log or dump ends the run with the file's name and the error.

mod common;
use common::*;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const SCRIPT: &str = "units si\natom_style sphere\nboundary p p f\nregion box block 0 10 0 10 0 10\n\
                      create_box 1 box\ncreate_atoms 1 single 5 5 5\nset type 1 diameter 1 density 1\n\
                      pair_style gran/hertz/history 1000 NULL 0 NULL 0.5 1\npair_coeff * *\n\
                      comm_modify vel yes\nfix 1 all nve/sphere\nthermo 1\n";

/// `lmpgran -in x | head -1`: the run goes on without its screen and
/// writes its log and dump whole (LAMMPS dies of SIGPIPE, exit 141, both
/// cut short).
#[test]
fn closed_screen_pipe_finishes_the_run() {
    let dir = scratch("io_pipe");
    let script = format!("{SCRIPT}dump d all custom 10 x.dump id x y z\nrun 5000\n");
    std::fs::write(dir.join("in.test"), script).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args(["-in", "in.test"])
        .current_dir(&dir)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is dropped here: the pipe closes.
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    assert!(log.contains("Total wall time"), "{log}");
    let dump = std::fs::read_to_string(dir.join("x.dump")).unwrap();
    assert_eq!(dump.matches("ITEM: TIMESTEP").count(), 501);
}

/// A log or dump that cannot be written ends the run naming the file
/// (LAMMPS ignores both errors and runs on); a screen that cannot be
/// written is dropped with one warning on stderr.
#[test]
fn write_errors_are_reported() {
    if !std::path::Path::new("/dev/full").exists() {
        eprintln!("skipped: no /dev/full");
        return;
    }
    let run = |name: &str, script: &str, args: &[&str]| {
        let dir = scratch(name);
        std::fs::write(dir.join("in.test"), script).unwrap();
        let mut all = vec!["-in", "in.test"];
        all.extend_from_slice(args);
        let out = lmpgran(&dir, &all);
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!text.contains("panicked"), "{text}");
        (out.status.code(), text)
    };
    let (code, text) = run(
        "io_dump_full",
        &format!("{SCRIPT}dump d all custom 1 /dev/full id x\nrun 100\n"),
        &["-log", "none"],
    );
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains(
            "ERROR: Error writing dump file /dev/full: No space left on device (in.test:14)"
        ),
        "{text}"
    );
    let (code, text) = run(
        "io_log_full",
        &format!("{SCRIPT}run 2000\n"),
        &["-log", "/dev/full"],
    );
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains(
            "ERROR: Cannot write to logfile /dev/full: No space left on device (in.test:13)"
        ),
        "{text}"
    );
    assert!(!text.contains("Loop time"), "{text}");
    // Written only when the script ends (the log's buffer).
    let (code, text) = run("io_log_full_short", "print hello\n", &["-log", "/dev/full"]);
    assert_eq!(code, Some(1), "{text}");
    assert!(
        text.contains("ERROR: Cannot write to logfile /dev/full: No space left on device"),
        "{text}"
    );
    let (code, text) = run(
        "io_screen_full",
        &format!("{SCRIPT}run 10\n"),
        &["-screen", "/dev/full", "-log", "none"],
    );
    assert_eq!(code, Some(0), "{text}");
    assert_eq!(
        text.matches("WARNING: Cannot write to screen: No space left on device")
            .count(),
        1,
        "{text}"
    );
}

/// The first line of screen and log says which program runs.
#[test]
fn banner_names_lmpgran() {
    let (code, text, dir) = run_script("banner", "print hello\n");
    assert_eq!(code, 0, "{text}");
    let want = format!(
        "lmpgran {} (LAMMPS 29 Sep 2021 - Update 2 compatible)\n",
        env!("CARGO_PKG_VERSION")
    );
    assert!(text.starts_with(&want), "{text}");
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    assert!(log.starts_with(&want), "{log}");
    assert!(!log.contains("LAMMPS ("), "{log}");
}
