//! LAMMPS users' log readers read lmpgran's logs as they read LAMMPS's:
//! `lammps-logfile` (PyPI) and pizza.py's log tool give the same runs,
//! columns and rows from lmpgran's log of a script as from Debian LAMMPS's
//! committed log of it, and no lmpgran-only line stands right before or
//! inside a thermo table (scripts/log_readers.py does the reading and the
//! checks). Logs with lmpgran's own warnings in both runs (scripts/silo.in,
//! short), lost atoms (halt, outlet_union, polydisperse, restart), an error
//! mid-run (lost_error) and several runs (viscous).
//!
//! The readers live in a venv made by scripts/log-readers-venv (at
//! target/log-readers-venv, or LMPGRAN_LOG_READERS_VENV). Without it the
//! test says so and passes; with LMPGRAN_REQUIRE_LOG_READERS=1 (CI sets it
//! after making the venv) a missing venv fails.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn venv_python() -> Option<PathBuf> {
    let dir = std::env::var_os("LMPGRAN_LOG_READERS_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join("target/log-readers-venv"));
    let py = dir.join("bin/python");
    py.exists().then_some(py)
}

/// Run lmpgran on `script` in a fresh directory; its log.
fn lmpgran_log(name: &str, script: &Path, vars: &[&str]) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("lmpgran-logreaders-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut args = vec!["-log", "log.lammps", "-screen", "none", "-in"];
    let script = script.to_string_lossy().into_owned();
    args.push(&script);
    for v in vars.chunks(2) {
        args.extend(["-var", v[0], v[1]]);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .current_dir(&dir)
        .args(&args)
        .output()
        .expect("run lmpgran");
    let log = dir.join("log.lammps");
    assert!(
        log.exists(),
        "{name}: no log ({:?}): {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    log
}

#[test]
fn log_readers_read_lmpgran_logs_as_lammps_logs() {
    let Some(py) = venv_python() else {
        let msg = "log readers venv not found (run scripts/log-readers-venv): \
                   tests/log_readers.rs did NOT check lmpgran's logs with lammps-logfile and pizza.py";
        if std::env::var_os("LMPGRAN_REQUIRE_LOG_READERS").is_some() {
            panic!("{msg}");
        }
        eprintln!("SKIPPED: {msg}");
        return;
    };
    let mut pairs: Vec<(String, PathBuf, PathBuf)> = Vec::new();
    let silo = lmpgran_log(
        "silo",
        &root().join("scripts/silo.in"),
        &["settle", "500", "drain", "500", "dump_every", "100000"],
    );
    pairs.push((
        "silo".into(),
        silo,
        root().join("golden/log_readers/silo/log.lammps"),
    ));
    for case in [
        "halt",
        "outlet_union",
        "polydisperse",
        "restart",
        "lost_error",
        "viscous",
    ] {
        let dir = root().join("golden/cases").join(case);
        let log = lmpgran_log(case, &dir.join("in.lmp"), &[]);
        pairs.push((case.into(), log, dir.join("lmp1/log.lammps")));
    }
    let mut cmd = Command::new(&py);
    cmd.arg(root().join("scripts/log_readers.py"));
    for (name, ours, theirs) in &pairs {
        cmd.arg(name).arg(ours).arg(theirs);
    }
    let out = cmd.output().expect("run scripts/log_readers.py");
    let text = String::from_utf8_lossy(&out.stdout);
    eprintln!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "log readers differ:\n{text}");
    // Every log was read, and by both readers.
    for (name, _, _) in &pairs {
        for reader in ["lammps-logfile", "pizza.py log"] {
            assert!(
                text.contains(&format!("{name}: {reader}: same")),
                "{name}/{reader} not compared:\n{text}"
            );
        }
        assert!(
            text.contains(&format!("{name}: layout as LAMMPS")),
            "{text}"
        );
    }
    // The silo's two runs are read as LAMMPS's: 2 rows each of its columns.
    assert!(
        text.contains("silo: lammps-logfile: same (LAMMPS's log: run 0: 2 rows of Step CPU Atoms KinEng; run 1: 2 rows of Step CPU Atoms KinEng)"),
        "{text}"
    );
    for (_, ours, _) in &pairs {
        let _ = std::fs::remove_dir_all(ours.parent().unwrap());
    }
}
