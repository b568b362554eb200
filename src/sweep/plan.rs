//! A sweep's plan: the runs its cells need. Cells that agree in every
//! variable but the outlet width `D0` and the discharge length `drain`
//! (both read by scripts/silo.in only after its settling run) settle once:
//! a settle run stops at the settling run's last step with a checkpoint,
//! and each cell branches from it (`-resume`), writing the bytes a whole
//! run of the cell would write. The checkpoint names the variables read
//! before it, so a script that read D0 earlier is refused, never branched
//! wrongly. A script without an index variable `settle` runs each cell whole.

use super::grid::{self, Grid};
use serde::{Deserialize, Serialize};

/// Variables a settle run does not read: the cells' branches differ in them.
pub const BRANCH_VARS: [&str; 2] = ["D0", "drain"];

/// What a run does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    /// The settling run shared by cells, checkpointed at its last step.
    Settle,
    /// A cell that goes on from a settle run's checkpoint.
    Branch,
    /// A cell run from the start.
    Whole,
}

impl Kind {
    pub fn word(self) -> &'static str {
        match self {
            Kind::Settle => "settle",
            Kind::Branch => "branch",
            Kind::Whole => "whole",
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Run {
    pub kind: Kind,
    /// Its directory, under the sweep's.
    pub dir: String,
    /// The `-var` values it is run with.
    pub vars: Vec<(String, String)>,
    /// Steps it runs (0: not known from the variables).
    pub steps: i64,
    /// A branch's settle run (its task number).
    pub settle: Option<usize>,
    /// Steps of the settling run (where a settle run's checkpoint is).
    pub settle_steps: i64,
    /// The cell it is (its index among the plan's cells).
    pub cell: Option<usize>,
    /// Its timestep, when its `dt` variable gives it (for flows in seconds).
    pub dt: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PlanCell {
    pub name: String,
    /// The grid's variables of the cell.
    pub vars: Vec<(String, String)>,
    /// The grid's other columns.
    pub reference: std::collections::BTreeMap<String, String>,
    /// Its run (task number).
    pub run: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Plan {
    /// The script, as an absolute path.
    pub script: String,
    pub grid: String,
    pub variables: Vec<String>,
    pub reference: Vec<String>,
    /// `-var` values given for every cell.
    pub common: Vec<(String, String)>,
    pub cells: Vec<PlanCell>,
    /// Settle runs first, then the cells': their indices are task numbers.
    pub runs: Vec<Run>,
}

fn value<'a>(
    vars: &'a [(String, String)],
    defaults: &'a [(String, String)],
    name: &str,
) -> Option<&'a str> {
    vars.iter()
        .chain(defaults)
        .find(|(n, _)| n == name)
        .map(|(_, v)| v.as_str())
}

/// The plan for `grid` run with `script` (its text and path) and the
/// sweep-wide variables `common`. Without `dump`, a script with an index
/// variable `dump_every` writes only its first frame.
pub fn make(
    script_path: &str,
    script: &str,
    grid_path: &str,
    grid: &Grid,
    common: &[(String, String)],
    dump: bool,
) -> Result<Plan, String> {
    let defaults = grid::index_variables(script);
    for (n, _) in common {
        if grid.variables.contains(n) {
            return Err(format!("-var {n} is also a column of grid {grid_path}"));
        }
        if !defaults.iter().any(|(d, _)| d == n) {
            return Err(format!(
                "-var {n}: the script has no index variable {n} (a sweep sets only those)"
            ));
        }
    }
    let mut common = common.to_vec();
    let sets =
        |n: &str| grid.variables.iter().any(|v| v == n) || common.iter().any(|(c, _)| c == n);
    if !dump && defaults.iter().any(|(n, _)| n == "dump_every") && !sets("dump_every") {
        // Past any run's end: the dump keeps its first frame only.
        common.push(("dump_every".into(), "1000000000".into()));
    }
    let dt_of = |vars: &[(String, String)]| {
        value(vars, &defaults, "dt").and_then(|v| v.parse::<f64>().ok())
    };
    let steps_of = |vars: &[(String, String)], name: &str| -> Option<i64> {
        value(vars, &defaults, name).and_then(|v| v.parse::<i64>().ok())
    };
    let shared = defaults.iter().any(|(n, _)| n == "settle");
    let mut settles: Vec<Run> = Vec::new();
    let mut branches: Vec<(Run, usize)> = Vec::new();
    for (k, cell) in grid.cells.iter().enumerate() {
        let mut vars = cell.vars.clone();
        vars.extend(common.iter().cloned());
        let settle_steps = steps_of(&vars, "settle");
        let drain = steps_of(&vars, "drain");
        let dir = cell.name();
        match settle_steps.filter(|s| shared && *s > 0) {
            Some(ss) => {
                let key: Vec<(String, String)> = vars
                    .iter()
                    .filter(|(n, _)| !BRANCH_VARS.contains(&n.as_str()))
                    .cloned()
                    .collect();
                let named: Vec<(String, String)> = cell
                    .vars
                    .iter()
                    .filter(|(n, _)| !BRANCH_VARS.contains(&n.as_str()))
                    .cloned()
                    .collect();
                let mut svars = key.clone();
                svars.push(("drain".into(), "0".into()));
                let s = match settles.iter().position(|r| r.vars == svars) {
                    Some(s) => s,
                    None => {
                        let name = if named.is_empty() {
                            "all".to_string()
                        } else {
                            grid::name_of(&named)
                        };
                        let dt = dt_of(&svars);
                        settles.push(Run {
                            kind: Kind::Settle,
                            dir: format!("settle/{name}"),
                            dt,
                            vars: svars,
                            steps: ss,
                            settle: None,
                            settle_steps: ss,
                            cell: None,
                        });
                        settles.len() - 1
                    }
                };
                branches.push((
                    Run {
                        kind: Kind::Branch,
                        dir,
                        dt: dt_of(&vars),
                        vars,
                        steps: drain.unwrap_or(0),
                        settle: Some(s),
                        settle_steps: ss,
                        cell: Some(k),
                    },
                    k,
                ));
            }
            None => branches.push((
                Run {
                    kind: Kind::Whole,
                    dir,
                    dt: dt_of(&vars),
                    vars,
                    steps: settle_steps.unwrap_or(0) + drain.unwrap_or(0),
                    settle: None,
                    settle_steps: settle_steps.unwrap_or(0),
                    cell: Some(k),
                },
                k,
            )),
        }
    }
    let nsettle = settles.len();
    let mut cells = Vec::new();
    let mut runs = settles;
    for (j, (run, k)) in branches.into_iter().enumerate() {
        let c = &grid.cells[k];
        cells.push(PlanCell {
            name: c.name(),
            vars: c.vars.clone(),
            reference: c.reference.clone(),
            run: nsettle + j,
        });
        runs.push(run);
    }
    let script_abs = std::fs::canonicalize(script_path)
        .map(|p| p.display().to_string())
        .unwrap_or_else(|_| script_path.to_string());
    Ok(Plan {
        script: script_abs,
        grid: grid_path.to_string(),
        variables: grid.variables.clone(),
        reference: grid.reference.clone(),
        common,
        cells,
        runs,
    })
}

impl Plan {
    /// Task numbers of the settle runs and of the cells, as Slurm array
    /// ranges (`0-14`, `15-124`; empty when none).
    pub fn arrays(&self) -> (String, String) {
        let n = self.runs.iter().filter(|r| r.kind == Kind::Settle).count();
        let range = |a: usize, b: usize| {
            if b > a {
                format!("{a}-{}", b - 1)
            } else {
                String::new()
            }
        };
        (range(0, n), range(n, self.runs.len()))
    }

    /// Steps with shared settling and with every cell run whole.
    pub fn total_steps(&self) -> (i64, i64) {
        let shared: i64 = self.runs.iter().map(|r| r.steps).sum();
        let whole: i64 = self
            .runs
            .iter()
            .filter(|r| r.kind != Kind::Settle)
            .map(|r| match r.kind {
                Kind::Branch => r.settle_steps + r.steps,
                _ => r.steps,
            })
            .sum();
        (shared, whole)
    }

    /// What `sweep plan` prints.
    pub fn describe(&self, out: &str, ms_per_step: Option<f64>) -> String {
        let mut s = format!(
            "sweep plan: {} cells of {} in {out} (grid {}: variables {}",
            self.cells.len(),
            self.script,
            self.grid,
            self.variables.join(", ")
        );
        if !self.reference.is_empty() {
            s.push_str(&format!(
                "; reference columns {}",
                self.reference.join(", ")
            ));
        }
        s.push_str(")\n");
        if !self.common.is_empty() {
            let c: Vec<String> = self
                .common
                .iter()
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            s.push_str(&format!("every cell: {}\n", c.join(" ")));
        }
        s.push_str("task  run     directory                     steps  variables\n");
        for (i, r) in self.runs.iter().enumerate() {
            let from = r
                .settle
                .map(|k| format!(" (from task {k})"))
                .unwrap_or_default();
            let vars: Vec<String> = r
                .vars
                .iter()
                .filter(|(n, _)| !self.common.iter().any(|(c, _)| c == n))
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            s.push_str(&format!(
                "{i:>4}  {:<6}  {:<28} {:>7}  {}{from}\n",
                r.kind.word(),
                r.dir,
                if r.steps > 0 {
                    r.steps.to_string()
                } else {
                    "?".into()
                },
                vars.join(" ")
            ));
        }
        let (settle, cells) = self.arrays();
        let nsettle = self.runs.iter().filter(|r| r.kind == Kind::Settle).count();
        let (shared, whole) = self.total_steps();
        s.push_str(&format!(
            "{} runs: {nsettle} settle (tasks {}), {} cells (tasks {})\n",
            self.runs.len(),
            if settle.is_empty() { "none" } else { &settle },
            self.cells.len(),
            if cells.is_empty() { "none" } else { &cells }
        ));
        s.push_str(&format!(
            "steps: {shared} with shared settling, {whole} with every cell run whole\n"
        ));
        if let Some(ms) = ms_per_step {
            let h = |n: i64| n as f64 * ms / 1e3 / 3600.0;
            s.push_str(&format!(
                "at {ms} ms/step: {:.1} core-hours with shared settling, {:.1} without\n",
                h(shared),
                h(whole)
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCRIPT: &str = "variable E index 1e4\nvariable g index 0.1\nvariable D0 index 20\nvariable settle index 600\nvariable drain index 5000\nvariable dump_every index 100\n";

    fn plan(grid: &str, common: &[(&str, &str)]) -> Result<Plan, String> {
        let vars = grid::index_variables(SCRIPT);
        let g = grid::parse("g.csv", grid, &vars)?;
        let common: Vec<(String, String)> = common
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        make("none.in", SCRIPT, "g.csv", &g, &common, false)
    }

    #[test]
    fn cells_equal_but_for_d0_settle_once() {
        let p = plan("E,g,D0\n1e4,1,7\n1e4,1,9\n1e5,1,7\n1e4,1,20\n", &[]).unwrap();
        let dirs: Vec<(&str, &str)> = p
            .runs
            .iter()
            .map(|r| (r.kind.word(), r.dir.as_str()))
            .collect();
        assert_eq!(
            dirs,
            [
                ("settle", "settle/E1e4_g1"),
                ("settle", "settle/E1e5_g1"),
                ("branch", "E1e4_g1_D7"),
                ("branch", "E1e4_g1_D9"),
                ("branch", "E1e5_g1_D7"),
                ("branch", "E1e4_g1_D20"),
            ]
        );
        let settles: Vec<Option<usize>> = p.runs.iter().map(|r| r.settle).collect();
        assert_eq!(settles, [None, None, Some(0), Some(0), Some(1), Some(0)]);
        let v = |r: &Run| {
            r.vars
                .iter()
                .map(|(n, v)| format!("{n}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        assert_eq!(v(&p.runs[0]), "E=1e4 g=1 dump_every=1000000000 drain=0");
        assert_eq!(v(&p.runs[3]), "E=1e4 g=1 D0=9 dump_every=1000000000");
        assert_eq!((p.runs[0].steps, p.runs[3].steps), (600, 5000));
        assert_eq!(p.arrays(), ("0-1".to_string(), "2-5".to_string()));
        assert_eq!(p.total_steps(), (2 * 600 + 4 * 5000, 4 * 5600));
        assert_eq!(p.cells[3].run, 5);
    }

    #[test]
    fn variables_for_every_cell_and_their_errors() {
        let p = plan(
            "E,D0\n1e4,7\n1e4,9\n",
            &[("settle", "100"), ("drain", "50")],
        )
        .unwrap();
        assert_eq!(p.runs[0].dir, "settle/E1e4");
        assert_eq!(p.total_steps(), (100 + 2 * 50, 2 * 150));
        // settle 0: nothing to share, each cell whole.
        let p = plan("E,D0\n1e4,7\n1e4,9\n", &[("settle", "0")]).unwrap();
        assert!(p.runs.iter().all(|r| r.kind == Kind::Whole));
        assert_eq!(p.arrays(), (String::new(), "0-1".to_string()));
        assert!(plan("E,D0\n1e4,7\n", &[("E", "1e5")])
            .unwrap_err()
            .contains("also a column"));
        assert!(plan("E,D0\n1e4,7\n", &[("Q", "1")])
            .unwrap_err()
            .contains("no index variable Q"));
    }
}
