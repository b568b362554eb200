//! Every input that ever crashed `lmpgran fuzz` (tests/fuzz_regressions/
//! TARGET/FILE) replayed through the target it crashed, in a worker
//! process of the real executable: it must end in a LAMMPS-style error or
//! a clean exit, never a panic, an abort, a hang or runaway memory. The
//! scripts are also given to the command line itself (`--plan`).

use std::path::{Path, PathBuf};
use std::process::Command;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_lmpgran")
}

fn inputs(target: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    // A target with no crash found yet has no directory (git keeps no
    // empty ones).
    if !dir.exists() {
        return Vec::new();
    }
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    v.sort();
    v
}

/// Replay a target's files; each line of the answer is `FILE: OUTCOME`.
fn replay(target: &str, min_files: usize) {
    let files = inputs(target);
    assert!(
        files.len() >= min_files,
        "{target}: {} regression inputs, expected at least {min_files}",
        files.len()
    );
    let out = Command::new(exe())
        .args(["fuzz", "--replay", target])
        .args(&files)
        .output()
        .expect("run lmpgran fuzz --replay");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{target}: replay failed ({:?}):\n{text}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines.len(),
        files.len(),
        "{target}: one line per file:\n{text}"
    );
    for (f, l) in files.iter().zip(&lines) {
        let outcome = l
            .strip_prefix(&format!("{}: ", f.display()))
            .unwrap_or_else(|| panic!("{target}: unexpected line {l}"));
        let ok = outcome.starts_with("ERROR: ")
            || outcome.starts_with("clean exit")
            || (target == "dump" && outcome.contains(" frames compared"));
        assert!(ok, "{target}: {} ended as: {outcome}", f.display());
    }
}

#[test]
fn plan_inputs_end_cleanly() {
    replay("plan", 9);
}

#[test]
fn run_inputs_end_cleanly() {
    replay("run", 4);
}

#[test]
fn dump_inputs_end_cleanly() {
    replay("dump", 2);
}

#[test]
fn restart_inputs_are_refused() {
    replay("restart", 7);
    // Each of these was a hostile file that passed its checksum: the
    // integrity check, not the decoder, must be what refuses it.
    let files = inputs("restart");
    let out = Command::new(exe())
        .args(["fuzz", "--replay", "restart"])
        .args(&files)
        .output()
        .expect("replay");
    let text = String::from_utf8_lossy(&out.stdout);
    for l in text.lines() {
        assert!(
            l.contains("ERROR: Restart file in.restart is corrupted: its ")
                || l.contains("ERROR: Restart file in.restart is corrupted: an atom"),
            "not refused by the integrity check: {l}"
        );
    }
}

#[test]
fn checkpoint_inputs_end_cleanly() {
    // None found so far: the directory must exist for the fuzzer's seeds.
    replay("checkpoint", 0);
}

/// The command line, as a user runs it: exit 0, or exit 1 with an error
/// naming the script line; within 10 s.
#[test]
fn scripts_through_the_command_line() {
    let dir = std::env::temp_dir().join(format!("lmpgran-fuzzreg-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in inputs("plan").into_iter().chain(inputs("run")) {
        let t0 = std::time::Instant::now();
        let out = Command::new(exe())
            .current_dir(&dir)
            .args(["-log", "none", "-screen", "none", "--plan", "-in"])
            .arg(&f)
            .output()
            .expect("run lmpgran");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            t0.elapsed().as_secs() < 10,
            "{}: took {:?}",
            f.display(),
            t0.elapsed()
        );
        match out.status.code() {
            Some(0) => {}
            Some(1) => assert!(
                err.starts_with("ERROR: ") && !err.contains("panicked"),
                "{}: {err}",
                f.display()
            ),
            c => panic!("{}: exit {c:?}: {err}", f.display()),
        }
        // Script errors name the file and line; only a file the command
        // line cannot read is refused before any line.
        if out.status.code() == Some(1) && !err.contains("Cannot open input script") {
            let first = err.lines().next().unwrap_or("");
            assert!(
                first.contains(&format!("({}:", f.display())),
                "{}: no line number in {first}",
                f.display()
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The issue's four scripts, their exact errors (the fourth, neighbor bins
/// over a box far smaller than the cutoff, is LAMMPS's wording).
#[test]
fn issue_scripts_give_errors_with_lines() {
    let dir = std::env::temp_dir().join(format!("lmpgran-fuzziss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    let cases = [
        ("plan/nesting-200000.in", "nesting"),
        ("plan/create-atoms-1e11.in", "create_atoms would need"),
        ("plan/circular-variables.in", "circular dependency"),
        // v0 = v_v1+1, ... 8000 deep: a stack overflow once; each
        // reference counts as four formula levels (LAMMPS evaluates 12000,
        // and crashes at 20000).
        (
            "plan/variable-chain-8000.in",
            "Variable v500: Variable formula nested more than 2000 levels deep",
        ),
    ];
    for (f, words) in cases {
        let p = root.join(f);
        let out = Command::new(exe())
            .current_dir(&dir)
            .args(["-log", "none", "-screen", "none", "-in"])
            .arg(&p)
            .output()
            .expect("run lmpgran");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{f}: {err}");
        let first = err.lines().next().unwrap_or("");
        assert!(
            first.starts_with("ERROR: ") && first.contains(words) && first.contains(".in:"),
            "{f}: {first}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
