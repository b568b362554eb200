//! Runs that survive being stopped: a run stopped after any step, by a
//! signal or at a chosen step, then resumed from its checkpoint, writes
//! the same dump bytes and thermo rows as a run never stopped, on either
//! thread count; a damaged or foreign checkpoint changes nothing.

mod common;
use common::*;
use std::io::Read;
use std::path::Path;
use std::process::Command;

fn lmpgran_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_lmpgran"));
    c.args(args).current_dir(dir);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("run lmpgran")
}

/// The log without what timing changes: the loop's and the breakdown's
/// times, the run summary's statistics of the machine.
fn log_without_timing(dir: &Path) -> String {
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    log.lines()
        .filter(|l| {
            !(l.starts_with("Loop time")
                || l.starts_with("Total wall time")
                || l.contains('%')
                || l.starts_with("Performance")
                || l.starts_with("Section")
                || l.starts_with("Pair  ")
                || l.starts_with("Neigh  ")
                || l.starts_with("Comm  ")
                || l.starts_with("Output  ")
                || l.starts_with("Modify  ")
                || l.starts_with("Other  ")
                || l.starts_with("---")
                || l.contains("granular engine, up to")
                || l.contains(" CPU = "))
        })
        .map(|l| format!("{l}\n"))
        .collect()
}

/// A file's bytes; a gzip file's decompressed stream (its members read as one).
fn contents(path: &Path) -> Vec<u8> {
    let raw = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if path.extension().is_some_and(|e| e == "gz") {
        let mut out = Vec::new();
        flate2::read::MultiGzDecoder::new(&raw[..])
            .read_to_end(&mut out)
            .unwrap();
        out
    } else {
        raw
    }
}

/// Run `script` whole in `name/whole`, then stopped after each of `stops`
/// and resumed, each in its own directory, on the given thread counts;
/// every output file must match the whole run's.
fn stop_and_resume(name: &str, script: &str, files: &[&str], stops: &[(i64, &str, &str)]) {
    let whole = scratch(&format!("{name}/whole"));
    std::fs::write(whole.join("in.lmp"), script).unwrap();
    let out = lmpgran(&whole, &["-in", "in.lmp", "-screen", "none"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference = log_without_timing(&whole);
    for &(stop, threads_before, threads_after) in stops {
        let dir = scratch(&format!("{name}/stop{stop}"));
        std::fs::write(dir.join("in.lmp"), script).unwrap();
        let stop_s = stop.to_string();
        let first = lmpgran_env(
            &dir,
            &["-in", "in.lmp", "-screen", "none", "-checkpoint", "ck"],
            &[
                ("LMPGRAN_STOP_AT_STEP", &stop_s),
                ("RAYON_NUM_THREADS", threads_before),
            ],
        );
        assert_eq!(
            first.status.code(),
            Some(143),
            "stop {stop}: {}",
            String::from_utf8_lossy(&first.stderr)
        );
        let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
        assert!(
            log.contains(&format!(
                "WARNING: Stopped by SIGTERM at step {stop}; checkpoint written to ck"
            )),
            "stop {stop}: {}",
            &log[log.len().saturating_sub(400)..]
        );
        let second = lmpgran_env(
            &dir,
            &["-in", "in.lmp", "-screen", "none", "-resume", "ck"],
            &[("RAYON_NUM_THREADS", threads_after)],
        );
        assert!(
            second.status.success(),
            "resume {stop}: {}",
            String::from_utf8_lossy(&second.stderr)
        );
        for f in files {
            assert!(
                contents(&dir.join(f)) == contents(&whole.join(f)),
                "stop {stop}: {f} differs from the run never stopped"
            );
        }
        assert_same_lines(
            &log_without_timing(&dir),
            &reference,
            &format!("stop {stop}"),
        );
    }
}

#[test]
fn stopped_anywhere_a_run_resumes_to_the_same_bytes() {
    // Three runs with walls and fixes redefined between them: stops in the
    // first step, mid-run, on a run's last step and right after it.
    let script = std::fs::read_to_string(golden("cases/viscous").join("in.lmp")).unwrap();
    stop_and_resume(
        "ck_viscous",
        &script,
        &["fine.dump"],
        &[
            (1, "2", "1"),
            (2500, "1", "2"),
            (5000, "2", "2"),
            (5001, "2", "1"),
            (7777, "1", "1"),
        ],
    );
}

#[test]
fn resumes_across_fix_halt() {
    // Stops mid-run, on the step a continue halt ends run 1 (the run is
    // then over when resumed), on run 2's first step, and on the step the
    // soft halt ends run 2: resumed, the next run is still skipped.
    let script = std::fs::read_to_string(golden("cases/halt").join("in.lmp")).unwrap();
    stop_and_resume(
        "ck_halt",
        &script,
        &["fine.dump"],
        &[
            (5000, "2", "1"),
            (9700, "1", "2"),
            (9701, "2", "2"),
            (21600, "1", "1"),
        ],
    );
}

#[test]
fn resumes_after_a_list_rebuild_and_mid_discharge() {
    // The small silo: settled, then drained through its opened outlet, with
    // a text and a gzip dump; lists rebuilt every 25 steps so that a stop
    // falls on a rebuild step and right after one.
    let src = std::fs::read_to_string(golden("silo_small/seed1").join("in.lmp")).unwrap();
    let script = edited(
        &src,
        &[
            ("neighbor 0.5 bin\n", "neighbor 0.5 bin\nneigh_modify delay 0 every 25 check no\n"),
            ("run 25000", "dump t all custom 250 t.dump id x y z vx vy vz omegax\ndump_modify t format float %.17g\ndump z all custom 500 z.dump.gz id x y z fx fy fz\nrun 3000"),
            ("run 40000", "run 3000"),
        ],
    );
    stop_and_resume(
        "ck_silo",
        &script,
        &["t.dump", "z.dump.gz"],
        &[(1500, "2", "1"), (1501, "1", "2"), (4321, "2", "2")],
    );
}

#[test]
fn sigterm_stops_the_run_cleanly_and_it_resumes() {
    let src = std::fs::read_to_string(golden("silo_small/seed1").join("in.lmp")).unwrap();
    let script = edited(
        &src,
        &[
            ("run 25000", "dump t all custom 1000 t.dump id x y z vx vy vz\ndump_modify t format float %.17g\nrun 20000"),
            ("run 40000", "run 20000"),
        ],
    );
    let whole = scratch("ck_signal/whole");
    std::fs::write(whole.join("in.lmp"), &script).unwrap();
    assert!(lmpgran(&whole, &["-in", "in.lmp", "-screen", "none"])
        .status
        .success());
    let dir = scratch("ck_signal/stopped");
    std::fs::write(dir.join("in.lmp"), &script).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args(["-in", "in.lmp", "-screen", "none", "-checkpoint", "ck"])
        .current_dir(&dir)
        .spawn()
        .unwrap();
    // Once the run has written its first dump frames, stop it.
    let t0 = std::time::Instant::now();
    while std::fs::metadata(dir.join("t.dump")).map_or(0, |m| m.len()) < 200_000 {
        assert!(t0.elapsed().as_secs() < 60, "the run never got going");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143), "exit status after SIGTERM");
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    let last = log
        .lines()
        .rev()
        .find(|l| l.starts_with("WARNING: Stopped"))
        .expect("stop warning");
    assert!(
        last.starts_with("WARNING: Stopped by SIGTERM at step ")
            && last.ends_with("; checkpoint written to ck"),
        "{last}"
    );
    // Every thermo row written before the stop is in the log, whole.
    let numeric = |log: &str| {
        let mut rows = thermo_rows(log);
        rows.retain(|r| r[0].parse::<i64>().is_ok());
        rows
    };
    let rows = numeric(&log);
    let whole_rows = numeric(&std::fs::read_to_string(whole.join("log.lammps")).unwrap());
    assert!(!rows.is_empty() && rows[..] == whole_rows[..rows.len()]);
    let resumed = lmpgran(&dir, &["-in", "in.lmp", "-screen", "none", "-resume", "ck"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert!(
        contents(&dir.join("t.dump")) == contents(&whole.join("t.dump")),
        "dump differs"
    );
    assert_same_lines(
        &log_without_timing(&dir),
        &log_without_timing(&whole),
        "after SIGTERM",
    );
}

#[test]
fn a_damaged_or_foreign_checkpoint_changes_nothing() {
    let script = std::fs::read_to_string(golden("cases/viscous").join("in.lmp")).unwrap();
    let dir = scratch("ck_damaged");
    std::fs::write(dir.join("in.lmp"), &script).unwrap();
    let out = lmpgran_env(
        &dir,
        &["-in", "in.lmp", "-screen", "none", "-checkpoint", "ck"],
        &[("LMPGRAN_STOP_AT_STEP", "3000")],
    );
    assert_eq!(out.status.code(), Some(143));
    let good = std::fs::read(dir.join("ck")).unwrap();
    let files = |d: &Path| {
        (
            std::fs::read(d.join("log.lammps")).unwrap(),
            std::fs::read(d.join("fine.dump")).unwrap(),
        )
    };
    let before = files(&dir);
    let try_resume = |ck: &[u8], extra: &[&str]| {
        std::fs::write(dir.join("bad"), ck).unwrap();
        let mut args = vec!["-in", "in.lmp", "-screen", "none", "-resume", "bad"];
        args.extend_from_slice(extra);
        let out = lmpgran(&dir, &args);
        assert_eq!(out.status.code(), Some(1));
        assert_eq!(
            files(&dir),
            before,
            "a refused checkpoint changed the outputs"
        );
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    assert!(try_resume(&flipped, &[]).contains("is corrupted: its checksum does not match"));
    assert!(try_resume(&good[..good.len() / 3], &[]).contains("is truncated"));
    let mut version = good.clone();
    version[8] = 99;
    assert!(try_resume(&version, &[]).contains("format version 99"));
    // The script changed after the checkpoint: refused at the run, still
    // before anything is written.
    std::fs::write(
        dir.join("other.lmp"),
        script.replace("fix v all viscous 1.7", "fix v all viscous 1.8"),
    )
    .unwrap();
    std::fs::write(dir.join("bad"), &good).unwrap();
    let out = lmpgran(
        &dir,
        &["-in", "other.lmp", "-screen", "none", "-resume", "bad"],
    );
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another script"));
    assert_eq!(files(&dir), before);
}
