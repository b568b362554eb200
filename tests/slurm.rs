//! A real Slurm (scripts/slurm-local up: one node on localhost): the
//! 4-cell grid of the small silo submitted with scripts/table-a3.sbatch
//! (settle array, then the cells after it, sbatch --wait); one cell task
//! requeued mid-run (scontrol requeue) checkpoints, and the requeued task
//! resumes from its checkpoint; another gets the time-limit warning
//! (SIGTERM to its batch shell only, as --signal=B:TERM@120 sends it),
//! checkpoints, requeues itself and resumes; the collected table equals a serial
//! `sweep run` of the same grid byte for byte. Skipped, loudly, when no
//! Slurm answers; a failure then under LMPGRAN_REQUIRE_SLURM=1.

mod sweep_scene;
use std::io::Write;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use sweep_scene::*;

const LOCAL_CONF: &str = "/tmp/lmpgran-slurm/slurm.conf";

/// SLURM_CONF for the Slurm commands, when a Slurm answers.
fn slurm() -> Option<String> {
    let conf = std::env::var("SLURM_CONF").unwrap_or_else(|_| LOCAL_CONF.to_string());
    // sinfo retries a controller that is down for a minute: 10 s is enough.
    let up = Command::new("timeout")
        .args(["10", "sinfo", "-h", "-o", "%T"])
        .env("SLURM_CONF", &conf)
        .output()
        .is_ok_and(|o| {
            let t = String::from_utf8_lossy(&o.stdout);
            o.status.success() && (t.contains("idle") || t.contains("mix") || t.contains("alloc"))
        });
    if up {
        return Some(conf);
    }
    let require = std::env::var("LMPGRAN_REQUIRE_SLURM").is_ok_and(|v| v == "1");
    // Written to stderr itself, not through the test harness's capture:
    // a skip shows in every run.
    let _ = writeln!(
        std::io::stderr(),
        "\n*** SKIPPED: no Slurm answers (sinfo with SLURM_CONF={conf}); \
         scripts/slurm-local install && scripts/slurm-local up starts one; \
         LMPGRAN_REQUIRE_SLURM=1 makes this a failure ***\n"
    );
    assert!(!require, "LMPGRAN_REQUIRE_SLURM=1 but no Slurm answers");
    None
}

fn slurm_cmd(conf: &str, cmd: &str, args: &[&str]) -> String {
    let o = Command::new(cmd)
        .args(args)
        .env("SLURM_CONF", conf)
        .output()
        .unwrap_or_else(|e| panic!("{cmd}: {e}"));
    String::from_utf8_lossy(&o.stdout).to_string()
}

/// The last thermo step of a log so far.
fn last_step(log: &Path) -> i64 {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            (w.len() == 4).then(|| w[0].parse::<i64>().ok()).flatten()
        })
        .next_back()
        .unwrap_or(0)
}

/// The batch shell of array task `task` of this test (the parent of its
/// `lmpgran sweep run --task` runner), if it runs.
fn batch_shell(task: usize, script: &Path) -> Option<i32> {
    let script = script.to_str()?;
    for e in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).to_string())
            .collect();
        let has = |w: &str| args.iter().any(|a| a == w);
        let task_s = task.to_string();
        let at = args.iter().position(|a| a == "--task");
        if has("sweep") && has(script) && at.is_some_and(|k| args.get(k + 1) == Some(&task_s)) {
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            // pid (comm) state ppid ...: the comm may hold spaces.
            let after = &stat[stat.rfind(')')? + 2..];
            return after.split_whitespace().nth(1)?.parse().ok();
        }
    }
    None
}

fn cell_status(cell: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(cell.join("cell.json")).unwrap()).unwrap()
}

/// Cancels this test's jobs if it ends early.
struct Cancel<'a>(&'a str);
impl Drop for Cancel<'_> {
    fn drop(&mut self) {
        for n in ["lmpgran-settle", "lmpgran-cells"] {
            let _ = Command::new("scancel")
                .args(["-n", n])
                .env("SLURM_CONF", self.0)
                .status();
        }
    }
}

#[test]
fn an_array_on_slurm_survives_a_requeue_and_equals_a_serial_sweep() {
    let Some(conf) = slurm() else { return };
    let _cancel = Cancel(&conf);
    let dir = setup("slurm");
    let vars = "-var settle 8000 -var drain 100000";
    let mut submit = Command::new("bash")
        .arg(root().join("scripts/table-a3.sbatch"))
        .args(["grid.csv", "out"])
        .current_dir(&dir)
        .env("SLURM_CONF", &conf)
        .env("SWEEP_WAIT", "1")
        .env("LMPGRAN", env!("CARGO_BIN_EXE_lmpgran"))
        .env("SCRIPT", dir.join("small.in"))
        .env("SWEEP_VARS", vars)
        .env("SWEEP_TIME", "00:10:00")
        .stdout(std::fs::File::create(dir.join("submit.txt")).unwrap())
        .stderr(std::process::Stdio::inherit())
        .spawn()
        .unwrap();
    // Task 2 (E1e5_g10_D10) requeued once its discharge is under way.
    let cell = dir.join("out/E1e5_g10_D10");
    let t0 = Instant::now();
    let requeued = loop {
        assert!(
            t0.elapsed() < Duration::from_secs(180),
            "task 2 never ran far enough"
        );
        if last_step(&cell.join("log.lammps")) >= 20000 {
            let q = slurm_cmd(
                &conf,
                "squeue",
                &["-h", "-r", "-n", "lmpgran-cells", "-o", "%i %T"],
            );
            let task = q
                .lines()
                .find(|l| {
                    l.split_whitespace()
                        .next()
                        .is_some_and(|id| id.ends_with("_2"))
                        && l.ends_with("RUNNING")
                })
                .map(|l| l.split_whitespace().next().unwrap_or("").to_string());
            if let Some(id) = task {
                let ok = Command::new("scontrol")
                    .args(["requeue", &id])
                    .env("SLURM_CONF", &conf)
                    .status()
                    .unwrap();
                assert!(ok.success(), "scontrol requeue {id}");
                break last_step(&cell.join("log.lammps"));
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    // Task 4 (E1e6_g10_D10): the time-limit warning, to its batch shell.
    let warned_cell = dir.join("out/E1e6_g10_D10");
    let t2 = Instant::now();
    let warned = loop {
        assert!(
            t2.elapsed() < Duration::from_secs(180),
            "task 4 never ran far enough"
        );
        if last_step(&warned_cell.join("log.lammps")) >= 20000 {
            if let Some(shell) = batch_shell(4, &dir.join("small.in")) {
                let ok = Command::new("kill")
                    .args(["-TERM", &shell.to_string()])
                    .status()
                    .unwrap();
                assert!(ok.success());
                break last_step(&warned_cell.join("log.lammps"));
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let t1 = Instant::now();
    let status = loop {
        if let Some(s) = submit.try_wait().unwrap() {
            break s;
        }
        assert!(
            t1.elapsed() < Duration::from_secs(300),
            "the array did not finish in 5 minutes"
        );
        std::thread::sleep(Duration::from_millis(500));
    };
    let submitted = std::fs::read_to_string(dir.join("submit.txt")).unwrap();
    assert!(status.success(), "sbatch --wait failed:\n{submitted}");
    assert!(
        submitted.contains("table-a3: settle runs: job"),
        "{submitted}"
    );
    let st = cell_status(&cell);
    assert_eq!(st["status"], "done", "{st}");
    assert_eq!(st["starts"], 2, "{st}");
    assert_eq!(st["resumes"][0]["from"], "cell.ckpt", "{st}");
    let step = st["resumes"][0]["step"].as_i64().unwrap();
    assert!(
        step >= requeued && step < 108000,
        "resumed at {step}, requeued at {requeued}"
    );
    let task_out = |task: &str| {
        let outs: Vec<String> = std::fs::read_dir(dir.join("out"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with("slurm-") && n.ends_with(&format!("_{task}.out")))
            .collect();
        std::fs::read_to_string(dir.join("out").join(&outs[0])).unwrap()
    };
    let stopped_at =
        |step: i64| format!("Stopped by SIGTERM at step {step}; checkpoint written to cell.ckpt");
    let out2 = task_out("2");
    assert!(out2.contains("DUE TO JOB REQUEUE"), "{out2}");
    assert!(out2.contains(&stopped_at(step)), "{out2}");
    // The warned task requeued itself and went on from its checkpoint.
    let st = cell_status(&warned_cell);
    assert_eq!(st["status"], "done", "{st}");
    assert_eq!(st["starts"], 2, "{st}");
    assert_eq!(st["resumes"][0]["from"], "cell.ckpt", "{st}");
    let step = st["resumes"][0]["step"].as_i64().unwrap();
    assert!(
        step >= warned && step < 108000,
        "resumed at {step}, warned at {warned}"
    );
    let out4 = task_out("4");
    assert!(out4.contains(&stopped_at(step)), "{out4}");

    // The same grid run serially, here.
    let mut a = vec![
        "run",
        "grid.csv",
        "--script",
        "small.in",
        "--out",
        "serial",
        "--threads",
        "1",
    ];
    a.extend(vars.split(' '));
    let o = sweep(&dir, &a, &[]);
    assert!(o.status.success(), "{}", text(&o));
    for d in ["out", "serial"] {
        let o = sweep(&dir, &["collect", d, "--flow-bin", "0.5"], &[]);
        assert!(o.status.success(), "{}", text(&o));
    }
    for f in ["table.csv", "table.md"] {
        let (a, b) = (
            std::fs::read(dir.join("out").join(f)).unwrap(),
            std::fs::read(dir.join("serial").join(f)).unwrap(),
        );
        assert!(a == b, "{f}: Slurm's differs from the serial sweep's");
    }
    let csv = std::fs::read_to_string(dir.join("out/table.csv")).unwrap();
    assert_eq!(
        csv.lines().filter(|l| l.contains(",done,")).count(),
        4,
        "{csv}"
    );
    for c in [
        "E1e5_g10_D10",
        "E1e5_g10_D14",
        "E1e6_g10_D10",
        "E1e6_g10_D14",
    ] {
        assert_eq!(
            thermo(&dir.join("out").join(c).join("log.lammps")),
            thermo(&dir.join("serial").join(c).join("log.lammps")),
            "{c}"
        );
    }
}
