//! `lmpgran sweep run`: each run of the plan in its own directory, as a
//! child lmpgran (`-in SCRIPT -var ...`), with a status file (`cell.json`,
//! `settle.json` for settle runs): parameters, status, wall time, atoms
//! lost, flow. Finished runs are skipped; interrupted ones resume from
//! their checkpoint; a branch starts from its settle run's checkpoint with
//! that run's log and dumps. A signal reaches the child (directly from a
//! terminal or a scheduler, or forwarded), which checkpoints and stops;
//! the runner then records the run as interrupted and exits 128 + signal.

use super::lock::{Holder, Lock};
use super::plan::{Kind, Plan, Run};
use serde::{Deserialize, Serialize};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// Which runs a runner takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Select {
    All,
    /// One run by task number (a Slurm array task).
    Task(usize),
    /// Every N-th cell from the I-th, with the settle runs they need.
    Shard(usize, usize),
}

pub struct Options {
    pub select: Select,
    pub threads: Option<usize>,
    /// `-checkpoint-every` of cell runs.
    pub checkpoint_every: String,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Resumed {
    pub from: String,
    pub step: i64,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Flow {
    pub atoms_per_s: f64,
    pub kg_per_s: f64,
    pub sigma_kg_per_s: f64,
    pub window_s: [f64; 2],
}

/// A run's status file.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Status {
    pub name: String,
    pub kind: String,
    pub vars: Vec<(String, String)>,
    /// running, interrupted, done or failed.
    pub status: String,
    /// Wall time of all its starts, seconds.
    pub wall_s: f64,
    pub starts: u32,
    /// Each time it went on from its own checkpoint.
    pub resumes: Vec<Resumed>,
    /// Atoms when the last run began and at its end, and the difference.
    pub atoms_start: Option<f64>,
    pub atoms_end: Option<f64>,
    pub atoms_lost: Option<f64>,
    pub flow: Option<Flow>,
    pub flow_error: Option<String>,
    pub error: Option<String>,
}

pub fn status_file(run: &Run) -> &'static str {
    match run.kind {
        Kind::Settle => "settle.json",
        _ => "cell.json",
    }
}

fn checkpoint_file(run: &Run) -> &'static str {
    match run.kind {
        Kind::Settle => "settled.ckpt",
        _ => "cell.ckpt",
    }
}

pub fn read_status(path: &Path) -> Option<Status> {
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str(&text).ok()
}

fn write_status(path: &Path, st: &Status) -> Result<(), String> {
    let text = serde_json::to_string_pretty(st).map_err(|e| e.to_string())?;
    let tmp = path.with_extension(format!("json.{}", std::process::id()));
    std::fs::write(&tmp, text + "\n")
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("Cannot write {}: {e}", path.display()))
}

enum Outcome {
    Done { skipped: bool },
    Held(Holder),
    Interrupted(i32),
    Failed(String),
}

/// The order runs are taken in: each settle run before its branches.
fn selection(plan: &Plan, select: Select) -> Result<Vec<usize>, String> {
    let n = plan.runs.len();
    Ok(match select {
        Select::Task(i) if i >= n => {
            return Err(format!(
                "--task {i}: the plan has tasks 0 to {} (lmpgran sweep plan lists them)",
                n - 1
            ))
        }
        Select::Task(i) => vec![i],
        Select::All | Select::Shard(..) => {
            let cells: Vec<usize> = (0..n)
                .filter(|&i| plan.runs[i].kind != Kind::Settle)
                .enumerate()
                .filter(|(k, _)| match select {
                    Select::Shard(i, m) => k % m == i,
                    _ => true,
                })
                .map(|(_, i)| i)
                .collect();
            let mut order = Vec::new();
            for &c in &cells {
                if let Some(s) = plan.runs[c].settle {
                    if !order.contains(&s) {
                        order.push(s);
                    }
                }
                order.push(c);
            }
            order
        }
    })
}

fn hms(s: f64) -> String {
    let s = s.max(0.0) as u64;
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

/// Run the selected runs of `plan` under `out`; the exit code.
pub fn run(plan: &Plan, out: &Path, opts: &Options) -> i32 {
    crate::signals::install();
    let order = match selection(plan, opts.select) {
        Ok(o) => o,
        Err(m) => {
            say!("ERROR: {m}");
            return 1;
        }
    };
    let tty = std::io::stderr().is_terminal();
    let done = |i: usize| {
        let r = &plan.runs[i];
        read_status(&out.join(&r.dir).join(status_file(r))).is_some_and(|s| s.status == "done")
    };
    let mut left: i64 = order
        .iter()
        .filter(|&&i| !done(i))
        .map(|&i| plan.runs[i].steps)
        .sum();
    let (mut steps_done, mut secs) = (0i64, 0.0f64);
    let (mut failed, mut held) = (0, 0);
    let total = order.len();
    for (k, &i) in order.iter().enumerate() {
        let r = &plan.runs[i];
        // A signal stops the sweep: no further run is started (it would be
        // handed the same signal at once).
        if let Some(sig) = crate::signals::received() {
            say!("sweep: stopped by a signal before task {i} {}", r.dir);
            return 128 + sig;
        }
        if tty {
            let eta = if steps_done > 0 {
                format!(
                    ", sweep ETA {}",
                    hms(left as f64 * secs / steps_done as f64)
                )
            } else {
                String::new()
            };
            say!(
                "sweep: [{}/{total}] task {i} {} {} ({} steps){eta}",
                k + 1,
                r.kind.word(),
                r.dir,
                r.steps
            );
        }
        let t = Instant::now();
        let outcome = match run_one(plan, out, i, opts) {
            Ok(o) => o,
            Err(m) => Outcome::Failed(m),
        };
        let dt = t.elapsed().as_secs_f64();
        match outcome {
            Outcome::Done { skipped } => {
                left -= r.steps;
                if skipped {
                    say!("sweep: task {i} {}: done before, skipped", r.dir);
                    continue;
                }
                steps_done += r.steps;
                secs += dt;
                let st = read_status(&out.join(&r.dir).join(status_file(r))).unwrap_or_default();
                let lost = st
                    .atoms_lost
                    .map(|l| format!(", {l} atoms lost"))
                    .unwrap_or_default();
                let flow = st
                    .flow
                    .map(|f| {
                        format!(
                            ", flow {:.4} kg/s ({:.2} atoms/s)",
                            f.kg_per_s, f.atoms_per_s
                        )
                    })
                    .unwrap_or_default();
                say!("sweep: task {i} {}: done in {dt:.1} s{lost}{flow}", r.dir);
            }
            Outcome::Held(h) => {
                held += 1;
                say!(
                    "sweep: task {i} {}: being run by pid {} on {}: left to it",
                    r.dir,
                    h.pid,
                    h.host
                );
            }
            Outcome::Interrupted(code) => {
                say!(
                    "sweep: task {i} {}: stopped by a signal, checkpointed; run the same command again to resume",
                    r.dir
                );
                return code;
            }
            Outcome::Failed(m) => {
                failed += 1;
                say!("sweep: task {i} {}: FAILED: {m}", r.dir);
            }
        }
    }
    if failed + held > 0 {
        say!("sweep: {failed} runs failed, {held} held by other runners");
        return 1;
    }
    0
}

/// The settle run `s` is done, run here if no other runner has it (and
/// waited for if one has).
fn ensure_settled(plan: &Plan, out: &Path, s: usize, opts: &Options) -> Result<(), Outcome> {
    let mut said = false;
    loop {
        if let Some(sig) = crate::signals::received() {
            return Err(Outcome::Interrupted(128 + sig));
        }
        match run_one(plan, out, s, opts) {
            Ok(Outcome::Done { .. }) => return Ok(()),
            Ok(Outcome::Held(h)) => {
                if !said {
                    say!(
                        "sweep: waiting for settle run {} (pid {} on {})",
                        plan.runs[s].dir,
                        h.pid,
                        h.host
                    );
                    said = true;
                }
                std::thread::sleep(Duration::from_secs(2));
            }
            Ok(o) => return Err(o),
            Err(m) => {
                return Err(Outcome::Failed(format!(
                    "its settle run {}: {m}",
                    plan.runs[s].dir
                )))
            }
        }
    }
}

/// Files a branch takes from its settle run: its log and dumps.
fn settle_outputs(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut v = Vec::new();
    let rd = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        let skip = name == "lock"
            || name.ends_with(".ckpt")
            || name.contains(".json")
            || name.ends_with(".tmp");
        if p.is_file() && !skip {
            v.push(p);
        }
    }
    v.sort();
    Ok(v)
}

fn run_one(plan: &Plan, out: &Path, i: usize, opts: &Options) -> Result<Outcome, String> {
    let r = &plan.runs[i];
    let dir = out.join(&r.dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("Cannot create {}: {e}", dir.display()))?;
    let lock = match Lock::take(&dir)? {
        Ok(l) => l,
        Err(h) => return Ok(Outcome::Held(h)),
    };
    let status_path = dir.join(status_file(r));
    let mut st = read_status(&status_path).unwrap_or_default();
    if st.status == "done" {
        return Ok(Outcome::Done { skipped: true });
    }
    st.name = r.dir.clone();
    st.kind = r.kind.word().into();
    st.vars = r.vars.clone();
    let ckpt = checkpoint_file(r);
    let own = dir.join(ckpt);
    let mut args: Vec<String> = vec![
        "-in".into(),
        plan.script.clone(),
        "-screen".into(),
        "none".into(),
        "-log".into(),
        "log.lammps".into(),
    ];
    for (n, v) in &r.vars {
        args.extend(["-var".into(), n.clone(), v.clone()]);
    }
    let began = !st.status.is_empty();
    if own.exists() && began {
        let step = crate::checkpoint::read(&own.display().to_string())
            .map(|c| c.state.step)
            .map_err(|m| {
                format!(
                    "{m} (delete it and {} to start the run afresh)",
                    status_path.display()
                )
            })?;
        st.resumes.push(Resumed {
            from: ckpt.into(),
            step,
        });
        args.extend(["-resume".into(), ckpt.into()]);
    } else if r.kind == Kind::Branch {
        let s = r.settle.ok_or("a branch without a settle run")?;
        if let Err(o) = ensure_settled(plan, out, s, opts) {
            return Ok(o);
        }
        let sdir = out.join(&plan.runs[s].dir);
        for f in settle_outputs(&sdir)? {
            let to = dir.join(f.file_name().unwrap_or_default());
            std::fs::copy(&f, &to)
                .map_err(|e| format!("Cannot copy {} to {}: {e}", f.display(), to.display()))?;
        }
        let from = std::fs::canonicalize(sdir.join("settled.ckpt"))
            .map_err(|e| format!("{}/settled.ckpt: {e}", sdir.display()))?;
        args.extend(["-resume".into(), from.display().to_string()]);
    } else {
        let _ = std::fs::remove_file(&own);
    }
    let every = match r.kind {
        Kind::Settle => r.settle_steps.to_string(),
        _ => opts.checkpoint_every.clone(),
    };
    args.extend([
        "-checkpoint".into(),
        ckpt.into(),
        "-checkpoint-every".into(),
        every,
    ]);
    st.status = "running".into();
    st.starts += 1;
    st.error = None;
    write_status(&status_path, &st)?;

    let exe = std::env::current_exe().map_err(|e| format!("Cannot find lmpgran itself: {e}"))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.args(&args)
        .current_dir(&dir)
        .stdin(std::process::Stdio::null());
    if let Some(t) = opts.threads {
        cmd.env("RAYON_NUM_THREADS", t.to_string());
    }
    let t0 = Instant::now();
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("Cannot start lmpgran: {e}"))?;
    let mut forwarded = false;
    let mut touched = Instant::now();
    let code = loop {
        match child.try_wait() {
            Ok(Some(s)) => break s.code(),
            Ok(None) => {}
            Err(e) => return Err(format!("Cannot wait for lmpgran: {e}")),
        }
        if let (Some(sig), false) = (crate::signals::received(), forwarded) {
            // The child may have had it too: a repeat within a second is
            // one request to it.
            crate::signals::send(child.id(), sig);
            forwarded = true;
        }
        if touched.elapsed() > Duration::from_secs(60) {
            lock.touch();
            touched = Instant::now();
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    st.wall_s += t0.elapsed().as_secs_f64();
    let log = dir.join("log.lammps");
    let outcome = match code {
        Some(0) => {
            st.status = "done".into();
            measure(&mut st, r, &log);
            Outcome::Done { skipped: false }
        }
        Some(c @ (130 | 143)) => {
            st.status = "interrupted".into();
            Outcome::Interrupted(c)
        }
        other => {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            let m = text
                .lines()
                .rev()
                .find(|l| l.starts_with("ERROR"))
                .map(str::to_string)
                .unwrap_or_else(|| match other {
                    Some(c) => format!("lmpgran exited with code {c}"),
                    None => "lmpgran was killed".to_string(),
                });
            st.status = "failed".into();
            st.error = Some(m.clone());
            Outcome::Failed(m)
        }
    };
    write_status(&status_path, &st)?;
    drop(lock);
    Ok(outcome)
}

/// Atoms at the start and end of the last run, and a cell's flow, from
/// its log.
fn measure(st: &mut Status, r: &Run, log: &Path) {
    use crate::analyze::flow;
    let dt = r.dt.unwrap_or(1.0);
    let series = match flow::count_series_from_log(log, dt) {
        Ok(s) => s,
        Err(m) => {
            st.flow_error = Some(m);
            return;
        }
    };
    let t_open = r.settle_steps as f64 * dt;
    let start = match r.kind {
        Kind::Settle => series.remaining.first(),
        _ => series
            .t
            .iter()
            .position(|&t| t >= t_open)
            .map(|k| &series.remaining[k]),
    };
    st.atoms_start = start.copied();
    st.atoms_end = series.remaining.last().copied();
    st.atoms_lost = match (st.atoms_start, st.atoms_end) {
        (Some(a), Some(b)) => Some(a - b),
        _ => None,
    };
    if r.kind == Kind::Settle {
        return;
    }
    match flow::steady_flow(&series, &flow::FlowOptions::default()) {
        Ok(f) => {
            st.flow = Some(Flow {
                atoms_per_s: f.atoms_per_s,
                kg_per_s: f.kg_per_s,
                sigma_kg_per_s: f.sigma_kg_per_s,
                window_s: f.window_s,
            });
            st.flow_error = None;
        }
        Err(m) => {
            st.flow = None;
            st.flow_error = Some(m);
        }
    }
}
