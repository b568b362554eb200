//! `lmpgran sweep plan|run|collect`: a grid of cells (a CSV naming the
//! script's index variables) run as one study: cells that differ only in
//! the outlet settle once and branch ([`plan`]); each run in its own
//! directory with a status file, a lock, and resume from checkpoints
//! ([`run`]); their flows beside Table A.3 ([`collect`]). Slurm array
//! tasks are runs by task number (scripts/table-a3.sbatch).

pub mod collect;
pub mod grid;
pub mod lock;
pub mod plan;
pub mod run;

use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::Path;

#[derive(Parser, Debug)]
#[command(
    name = "lmpgran sweep",
    about = "Run a grid of cells of one script (Table A.3's runs), serially, in shards or as Slurm array tasks",
    after_help = "-var NAME VALUE (after the subcommand, repeatable) sets an index variable for every cell."
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// List the cells and the runs they need (settle runs first), and write DIR/plan.json and DIR/tasks.env
    Plan {
        #[command(flatten)]
        grid: GridArgs,
        /// Core-hours for the plan at this cost per step (ms)
        #[arg(long)]
        ms_per_step: Option<f64>,
    },
    /// Run the plan's runs: all, one task (Slurm array task) or a shard
    Run {
        #[command(flatten)]
        grid: GridArgs,
        /// Only this task (a run's number in the plan)
        #[arg(long, conflicts_with = "shard")]
        task: Option<usize>,
        /// Every N-th cell from the I-th (0-based), with the settle runs they need: I/N
        #[arg(long)]
        shard: Option<String>,
        /// Threads per run (RAYON_NUM_THREADS of each lmpgran)
        #[arg(long)]
        threads: Option<usize>,
        /// How often cell runs write their checkpoint (steps, or 30s, 10m, 2h)
        #[arg(long, default_value = "10m")]
        checkpoint_every: String,
    },
    /// Write DIR/table.md, DIR/table.csv and a figure per (E, g) from the cells' results
    Collect {
        /// The sweep's directory (as --out gave it)
        dir: String,
        /// Width of the flow's bins in seconds (the thesis: 1; a small silo
        /// that drains in seconds needs less)
        #[arg(long, default_value_t = 1.0)]
        flow_bin: f64,
    },
}

#[derive(Args, Debug)]
struct GridArgs {
    /// The grid: a CSV whose header names the script's index variables
    grid: String,
    /// The script the cells run
    #[arg(long)]
    script: String,
    /// The sweep's directory: a directory per run, plan.json, tasks.env
    #[arg(long)]
    out: String,
    /// Keep the script's dumps (without: a script's dump_every is set past the run's end)
    #[arg(long)]
    dump: bool,
}

macro_rules! say {
    ($($t:tt)*) => {{
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// `-var NAME VALUE` pairs taken out of the arguments.
fn take_vars(args: &[String]) -> Result<(Vec<String>, grid::Vars), String> {
    let mut rest = Vec::new();
    let mut vars = Vec::new();
    let mut i = 0;
    while i < args.len() {
        if args[i] == "-var" || args[i] == "-v" {
            match (args.get(i + 1), args.get(i + 2)) {
                (Some(n), Some(v)) => vars.push((n.clone(), v.clone())),
                _ => return Err(format!("{} needs a name and one value", args[i])),
            }
            i += 3;
        } else {
            rest.push(args[i].clone());
            i += 1;
        }
    }
    Ok((rest, vars))
}

fn load(g: &GridArgs, common: &[(String, String)]) -> Result<plan::Plan, String> {
    let script = std::fs::read_to_string(&g.script).map_err(|e| {
        format!(
            "Cannot open input script {}: {}",
            g.script,
            crate::error::sys_error(&e)
        )
    })?;
    let text = std::fs::read_to_string(&g.grid).map_err(|e| {
        format!(
            "Cannot open grid {}: {}",
            g.grid,
            crate::error::sys_error(&e)
        )
    })?;
    let grid = grid::parse(&g.grid, &text, &grid::index_variables(&script))?;
    plan::make(&g.script, &script, &g.grid, &grid, common, g.dump)
}

/// plan.json and tasks.env in the sweep's directory, replaced atomically
/// (array tasks write the same content at once).
fn save(p: &plan::Plan, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("Cannot create {}: {e}", out.display()))?;
    let (settle, cells) = p.arrays();
    let env = format!(
        "SWEEP_SETTLE_TASKS={settle}\nSWEEP_CELL_TASKS={cells}\nSWEEP_TASKS={}\n",
        p.runs.len()
    );
    let json = serde_json::to_string_pretty(p).map_err(|e| e.to_string())? + "\n";
    for (name, text) in [("plan.json", json), ("tasks.env", env)] {
        let path = out.join(name);
        if std::fs::read_to_string(&path).is_ok_and(|t| t == text) {
            continue;
        }
        let tmp = out.join(format!("{name}.{}", std::process::id()));
        std::fs::write(&tmp, &text)
            .and_then(|_| std::fs::rename(&tmp, &path))
            .map_err(|e| format!("Cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}

/// Entry point of `lmpgran sweep ...` (`args[0]` is "sweep").
pub fn cli(args: &[String]) -> i32 {
    let (rest, vars) = match take_vars(&args[1..]) {
        Ok(x) => x,
        Err(m) => {
            say!("ERROR: sweep: {m}");
            return 1;
        }
    };
    let cli = match Cli::try_parse_from(std::iter::once("lmpgran sweep".to_string()).chain(rest)) {
        Ok(c) => c,
        Err(e) => return crate::cli::clap_failure(&e, "sweep", 2),
    };
    let r = match cli.cmd {
        Cmd::Plan { grid, ms_per_step } => load(&grid, &vars).and_then(|p| {
            save(&p, Path::new(&grid.out))?;
            let _ = write!(std::io::stdout(), "{}", p.describe(&grid.out, ms_per_step));
            Ok(0)
        }),
        Cmd::Run {
            grid,
            task,
            shard,
            threads,
            checkpoint_every,
        } => (|| {
            crate::checkpoint::Every::parse(&checkpoint_every)?;
            let select = match (task, shard) {
                (Some(t), _) => run::Select::Task(t),
                (None, Some(s)) => {
                    let bad = || format!("--shard {s}: give I/N with 0 <= I < N");
                    let (i, n) = s.split_once('/').ok_or_else(bad)?;
                    let (i, n): (usize, usize) =
                        (i.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
                    if i >= n {
                        return Err(bad());
                    }
                    run::Select::Shard(i, n)
                }
                (None, None) => run::Select::All,
            };
            if threads == Some(0) {
                return Err("--threads must be at least 1".into());
            }
            let p = load(&grid, &vars)?;
            save(&p, Path::new(&grid.out))?;
            let opts = run::Options {
                select,
                threads,
                checkpoint_every,
            };
            Ok(run::run(&p, Path::new(&grid.out), &opts))
        })(),
        Cmd::Collect { dir, flow_bin } => collect::collect(Path::new(&dir), flow_bin).map(|_| 0),
    };
    match r {
        Ok(c) => c,
        Err(m) => {
            say!("ERROR: sweep: {m}");
            1
        }
    }
}
