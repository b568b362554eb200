//! `lmpgran sweep plan|run|collect` on a small silo: cells alike but for
//! D0 settle once and branch to the bytes of whole runs; finished cells are
//! skipped; a stopped settle or cell resumes from its checkpoint to the
//! results of a sweep never stopped; a lock keeps a second runner off a
//! cell; --task and --shard pick runs; collect sets Table A.3 beside ours.

mod sweep_scene;
use std::path::Path;
use sweep_scene::*;

const VARS: &[&str] = &["-var", "settle", "8000", "-var", "drain", "40000"];

fn args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["grid.csv", "--script", "small.in", "--out", out];
    a.extend_from_slice(VARS);
    a.extend_from_slice(extra);
    a
}

fn run(dir: &Path, out: &str, extra: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut a = vec!["run"];
    a.extend(args(out, extra));
    sweep(dir, &a, env)
}

fn status(dir: &Path, cell: &str) -> serde_json::Value {
    let f = if cell.starts_with("settle/") {
        "settle.json"
    } else {
        "cell.json"
    };
    let t = std::fs::read_to_string(dir.join(cell).join(f)).unwrap();
    serde_json::from_str(&t).unwrap()
}

#[test]
fn the_plan_lists_settle_runs_then_cells() {
    let dir = setup("sweep/plan");
    let mut a = vec!["plan"];
    a.extend(args("out", &["--ms-per-step", "1"]));
    let out = sweep(&dir, &a, &[]);
    assert!(out.status.success(), "{}", text(&out));
    let t = text(&out);
    for line in [
        "   0  settle  settle/E1e5_g10                 8000  E=1e5 g=10",
        "   5  branch  E1e6_g10_D14                   40000  E=1e6 g=10 D0=14 (from task 1)",
        "6 runs: 2 settle (tasks 0-1), 4 cells (tasks 2-5)",
        "steps: 176000 with shared settling, 192000 with every cell run whole",
        "at 1 ms/step: 0.0 core-hours with shared settling, 0.1 without",
    ] {
        assert!(t.contains(line), "{line:?} not in:\n{t}");
    }
    let env = std::fs::read_to_string(dir.join("out/tasks.env")).unwrap();
    assert_eq!(
        env,
        "SWEEP_SETTLE_TASKS=0-1\nSWEEP_CELL_TASKS=2-5\nSWEEP_TASKS=6\n"
    );
    // Table A.3 itself is a grid: 15 settle runs for its 110 cells.
    let table = root().join("golden/thesis/table_a3.csv");
    let out = sweep(
        &dir,
        &[
            "plan",
            table.to_str().unwrap(),
            "--script",
            "small.in",
            "--out",
            "a3",
            "--ms-per-step",
            "0.9",
        ],
        &[],
    );
    let t = text(&out);
    assert!(
        t.contains("125 runs: 15 settle (tasks 0-14), 110 cells (tasks 15-124)"),
        "{t}"
    );
    assert!(
        t.contains("steps: 559000000 with shared settling, 616000000 with every cell run whole"),
        "{t}"
    );
    assert!(
        t.contains("at 0.9 ms/step: 139.8 core-hours with shared settling, 154.0 without"),
        "{t}"
    );
    // Errors a user can make.
    for (extra, want) in [
        (
            vec!["-var", "E", "1e4"],
            "ERROR: sweep: -var E is also a column of grid grid.csv",
        ),
        (
            vec!["-var", "Q", "1"],
            "ERROR: sweep: -var Q: the script has no index variable Q",
        ),
    ] {
        let mut a = vec!["plan"];
        a.extend(args("out", &extra));
        let out = sweep(&dir, &a, &[]);
        assert_eq!(out.status.code(), Some(1));
        assert!(text(&out).contains(want), "{}", text(&out));
    }
    std::fs::write(dir.join("bad.csv"), "flow,C\n1,2\n").unwrap();
    let out = sweep(
        &dir,
        &["plan", "bad.csv", "--script", "small.in", "--out", "o"],
        &[],
    );
    assert!(
        text(&out).contains("no column names an index variable of the script"),
        "{}",
        text(&out)
    );
    let out = run(&dir, "out", &["--task", "6"], &[]);
    assert!(
        text(&out).contains("--task 6: the plan has tasks 0 to 5"),
        "{}",
        text(&out)
    );
}

#[test]
fn a_sweep_branches_to_the_whole_runs_and_skips_what_is_done() {
    let dir = setup("sweep/whole");
    let out = run(&dir, "out", &["--dump", "--threads", "1"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    let st = status(&dir.join("out"), "E1e5_g10_D14");
    assert_eq!(st["status"], "done");
    assert_eq!(st["kind"], "branch");
    assert!(st["wall_s"].as_f64().unwrap() > 0.0);
    assert!(st["atoms_lost"].as_f64().unwrap() > 100.0, "{st}");
    // The flow, from the log, in half-second bins (this silo drains in 3 s).
    let o = sweep(&dir, &["collect", "out", "--flow-bin", "0.5"], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.join("out/table.csv")).unwrap();
    let row = csv
        .lines()
        .find(|l| l.starts_with("1e5,10,14,done,"))
        .unwrap();
    let atoms_per_s: f64 = row.split(',').nth(6).unwrap().parse().unwrap();
    assert!(atoms_per_s > 50.0, "{row}");
    // The cell, run whole by hand with the same variables.
    let whole = dir.join("whole");
    std::fs::create_dir_all(&whole).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args([
            "-in",
            "../small.in",
            "-screen",
            "none",
            "-var",
            "E",
            "1e5",
            "-var",
            "g",
            "10",
            "-var",
            "D0",
            "14",
        ])
        .args(VARS)
        .current_dir(&whole)
        .output()
        .unwrap();
    assert!(o.status.success());
    let cell = dir.join("out/E1e5_g10_D14");
    assert!(
        std::fs::read(cell.join("silo.dump")).unwrap()
            == std::fs::read(whole.join("silo.dump")).unwrap(),
        "the branched cell's dump differs from the whole run's"
    );
    assert_eq!(
        thermo(&cell.join("log.lammps")),
        thermo(&whole.join("log.lammps"))
    );
    // Again: nothing to do, nothing changed.
    let before = std::fs::read(cell.join("log.lammps")).unwrap();
    let out = run(&dir, "out", &["--dump"], &[]);
    assert!(out.status.success());
    assert_eq!(
        text(&out).matches("done before, skipped").count(),
        6,
        "{}",
        text(&out)
    );
    assert_eq!(std::fs::read(cell.join("log.lammps")).unwrap(), before);
}

#[test]
fn stopped_runs_resume_to_the_results_of_a_sweep_never_stopped() {
    let dir = setup("sweep/resume");
    let out = run(&dir, "ref", &["--threads", "1"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    // The first settle run stops at step 3000 (as on SIGTERM): the runner
    // stops too, 143.
    let out = run(
        &dir,
        "out",
        &["--threads", "1"],
        &[("LMPGRAN_STOP_AT_STEP", "3000")],
    );
    assert_eq!(out.status.code(), Some(143), "{}", text(&out));
    assert!(text(&out).contains("task 0 settle/E1e5_g10: stopped by a signal, checkpointed"));
    assert_eq!(
        status(&dir.join("out"), "settle/E1e5_g10")["status"],
        "interrupted"
    );
    // Then a cell, mid-discharge (the settle runs end at 8000).
    let out = run(
        &dir,
        "out",
        &["--threads", "2"],
        &[("LMPGRAN_STOP_AT_STEP", "15000")],
    );
    assert_eq!(out.status.code(), Some(143), "{}", text(&out));
    let st = status(&dir.join("out"), "settle/E1e5_g10");
    assert_eq!(st["status"], "done");
    assert_eq!(st["resumes"][0]["step"], 3000);
    assert_eq!(
        status(&dir.join("out"), "E1e5_g10_D10")["status"],
        "interrupted"
    );
    let out = run(&dir, "out", &["--threads", "1"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    let st = status(&dir.join("out"), "E1e5_g10_D10");
    assert_eq!(st["resumes"][0]["from"], "cell.ckpt");
    assert_eq!(st["resumes"][0]["step"], 15000);
    assert_eq!(st["starts"], 2);
    for cell in [
        "E1e5_g10_D10",
        "E1e5_g10_D14",
        "E1e6_g10_D10",
        "E1e6_g10_D14",
    ] {
        assert_eq!(
            thermo(&dir.join("out").join(cell).join("log.lammps")),
            thermo(&dir.join("ref").join(cell).join("log.lammps")),
            "{cell}"
        );
    }
    for d in ["out", "ref"] {
        let o = sweep(&dir, &["collect", d, "--flow-bin", "0.5"], &[]);
        assert!(o.status.success(), "{}", text(&o));
    }
    for f in ["table.csv", "table.md"] {
        assert_eq!(
            std::fs::read_to_string(dir.join("out").join(f)).unwrap(),
            std::fs::read_to_string(dir.join("ref").join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn a_lock_keeps_a_second_runner_off_a_cell() {
    let dir = setup("sweep/lock");
    let out = run(&dir, "out", &["--task", "0"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    // A live runner (this test) holds cell task 2.
    let cell = dir.join("out/E1e5_g10_D10");
    std::fs::create_dir_all(&cell).unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    std::fs::write(
        cell.join("lock"),
        format!("{} {}", std::process::id(), host.trim()),
    )
    .unwrap();
    let out = run(&dir, "out", &["--task", "2"], &[]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out).contains(&format!(
            "task 2 E1e5_g10_D10: being run by pid {} on",
            std::process::id()
        )),
        "{}",
        text(&out)
    );
    assert!(!cell.join("cell.json").exists());
    // Its runner died: the lock is stale and taken over.
    std::fs::write(
        cell.join("lock"),
        format!("{} {}", u32::MAX - 7, host.trim()),
    )
    .unwrap();
    let out = run(&dir, "out", &["--task", "2"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(status(&dir.join("out"), "E1e5_g10_D10")["status"], "done");
    assert!(!cell.join("lock").exists());
}

#[test]
fn shards_take_every_nth_cell_with_the_settling_they_need() {
    let dir = setup("sweep/shard");
    let out = run(&dir, "out", &["--shard", "1/2"], &[]);
    assert!(out.status.success(), "{}", text(&out));
    let o = dir.join("out");
    let ran =
        |c: &str| o.join(c).join("cell.json").exists() || o.join(c).join("settle.json").exists();
    assert!(ran("settle/E1e5_g10") && ran("settle/E1e6_g10"));
    assert!(ran("E1e5_g10_D14") && ran("E1e6_g10_D14"));
    assert!(!ran("E1e5_g10_D10") && !ran("E1e6_g10_D10"));
    let out = run(&dir, "out", &["--shard", "2/2"], &[]);
    assert!(text(&out).contains("--shard 2/2: give I/N with 0 <= I < N"));
}

#[test]
fn collect_sets_table_a3_beside_each_cell() {
    let dir = setup("sweep/collect");
    // Table A.3's own rows as the grid (its reference columns come along).
    let rows = "E,g,D0,flow,flow_sd,rho_b,W0,C\n1e5,10,9,714.2315,7.781,5.6965,1276.666863,0.559450175\n1e5,10,11,947.809,8.5394,5.6965,1784.196181,0.531224655\n";
    std::fs::write(dir.join("grid.csv"), rows).unwrap();
    let out = run(&dir, "out", &[], &[]);
    assert!(out.status.success(), "{}", text(&out));
    let o = sweep(&dir, &["collect", "out", "--flow-bin", "0.5"], &[]);
    assert!(o.status.success(), "{}", text(&o));
    let csv = std::fs::read_to_string(dir.join("out/table.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "E,g,D0,status,flow_kg_s,flow_sd_kg_s,flow_atoms_s,window_t0_s,window_t1_s,atoms_lost,table_flow_kg_s,table_flow_sd_kg_s,diff_in_table_sd,rho_b,table_C,C");
    let w: Vec<&str> = lines[1].split(',').collect();
    assert_eq!(&w[..4], ["1e5", "10", "9", "done"]);
    assert_eq!(&w[10..12], ["714.2315", "7.7810"]);
    assert_eq!((w[13], w[14]), ("5.6965", "0.5595"));
    // Δ/σ and C follow from our flow and the table's.
    let ours: f64 = w[4].parse().unwrap();
    let diff: f64 = w[12].parse().unwrap();
    assert!(
        (diff - (ours - 714.2315) / 7.781).abs() < 0.006,
        "{}",
        lines[1]
    );
    let c: f64 = w[15].parse().unwrap();
    assert!((c - ours / 1276.666863).abs() < 6e-5);
    let md = std::fs::read_to_string(dir.join("out/table.md")).unwrap();
    assert!(md.contains("## E = 1e5, g = 10"), "{md}");
    assert!(
        md.contains("Beverloo fit (k = 1) of Table A.3's flows: C = "),
        "{md}"
    );
    // Outside the grid's columns the table is looked up by (E, g, D0).
    std::fs::write(dir.join("grid2.csv"), "E,g,D0\n1e5,10,9\n").unwrap();
    let mut a = vec!["run", "grid2.csv", "--script", "small.in", "--out", "out2"];
    a.extend_from_slice(VARS);
    assert!(sweep(&dir, &a, &[]).status.success());
    assert!(sweep(&dir, &["collect", "out2", "--flow-bin", "0.5"], &[])
        .status
        .success());
    let csv2 = std::fs::read_to_string(dir.join("out2/table.csv")).unwrap();
    assert_eq!(csv2.lines().nth(1), Some(lines[1]));
    let o = sweep(&dir, &["collect", "nowhere"], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("is nowhere a sweep's directory?"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_signal_repeated_within_a_second_is_one_request() {
    // A terminal signals its whole foreground group, Slurm every process of
    // a job, and the runner forwards it too: the run gets it twice, the
    // second while it writes its checkpoint (the whole scene's, 14 MB).
    let dir = setup("sweep/twice");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .args([
            "-in",
            "../../../../scripts/silo.in",
            "-screen",
            "none",
            "-checkpoint",
            "ck",
        ])
        .args([
            "-var",
            "settle",
            "400000",
            "-var",
            "drain",
            "0",
            "-var",
            "dump_every",
            "100000",
        ])
        .current_dir(&dir)
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !dir.join("log.lammps").exists() || thermo(&dir.join("log.lammps")).is_empty() {
        assert!(t0.elapsed().as_secs() < 120, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    for _ in 0..2 {
        let sent = std::process::Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap();
        assert!(sent.success());
        std::thread::sleep(std::time::Duration::from_millis(15));
    }
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(143));
    let log = std::fs::read_to_string(dir.join("log.lammps")).unwrap();
    assert!(
        log.contains("; checkpoint written to ck"),
        "{}",
        &log[log.len() - 300..]
    );
    assert!(lmpgran_checkpoint_is_whole(&dir.join("ck")));
}

fn lmpgran_checkpoint_is_whole(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.starts_with(b"LMPGCKPT") && b.len() > 1_000_000)
}

#[test]
fn a_runner_signalled_while_it_waits_for_a_settle_run_starts_nothing() {
    // Another live runner (this test) holds the settle run that task 2
    // branches from; the waiting runner is signalled and the settle run
    // freed at once: it must stop, not take the settle run over.
    let dir = setup("sweep/signal_waiting");
    let settle = dir.join("out/settle/E1e5_g10");
    std::fs::create_dir_all(&settle).unwrap();
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap();
    let lock = settle.join("lock");
    std::fs::write(&lock, format!("{} {}", std::process::id(), host.trim())).unwrap();
    let mut a = vec!["run"];
    a.extend(args("out", &["--task", "2"]));
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_lmpgran"))
        .arg("sweep")
        .args(&a)
        .current_dir(&dir)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The runner is waiting once it has found the lock held (it polls
    // every 2 s).
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    std::fs::remove_file(&lock).unwrap();
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{err}");
    assert!(
        err.contains("waiting for settle run settle/E1e5_g10"),
        "{err}"
    );
    assert!(!err.contains("FAILED"), "{err}");
    assert!(!settle.join("settle.json").exists(), "{err}");
    assert!(!dir.join("out/E1e5_g10_D10/cell.json").exists(), "{err}");
}
