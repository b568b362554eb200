//! `lmpgran sweep collect DIR`: each cell's flow beside Table A.3's, in
//! DIR/table.md and DIR/table.csv, and a figure per (E, g) series of
//! outlets (W against D0: the table's points, ours, the Beverloo fits).
//!
//! Flows are computed afresh from each cell's log.lammps (so that they
//! follow the flow's definition, and `--flow-bin`), as the thesis's
//! (4.3.1, [`crate::analyze::flow`]): kg/s with
//! Table A.3's mass per sphere (4.188), atoms/s, the steady window and the
//! deviation of its one-second bins. The reference values come from the
//! grid's own columns when it has them (Table A.3's CSV as a grid), else
//! from golden/thesis/table_a3.csv by (E, g, D0).

use super::plan::Plan;
use super::run::{read_status, status_file, Status};
use crate::analyze::beverloo;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

const TABLE_A3: &str = include_str!("../../golden/thesis/table_a3.csv");

/// Table A.3's values for one cell.
#[derive(Clone, Debug, Default, PartialEq)]
struct Reference {
    flow: Option<f64>,
    flow_sd: Option<f64>,
    rho_b: Option<f64>,
    w0: Option<f64>,
    c: Option<f64>,
}

fn num(m: &BTreeMap<String, String>, k: &str) -> Option<f64> {
    m.get(k).and_then(|v| v.trim().parse::<f64>().ok())
}

fn reference_of(m: &BTreeMap<String, String>) -> Reference {
    Reference {
        flow: num(m, "flow"),
        flow_sd: num(m, "flow_sd"),
        rho_b: num(m, "rho_b"),
        w0: num(m, "W0"),
        c: num(m, "C"),
    }
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The table's row of (E, g, D0), if it has one.
fn table_row(e: f64, g: f64, d0: f64) -> Option<Reference> {
    let mut lines = TABLE_A3.lines();
    let cols: Vec<&str> = lines.next()?.split(',').collect();
    for l in lines {
        let m: BTreeMap<String, String> = cols
            .iter()
            .zip(l.split(','))
            .map(|(c, v)| (c.to_string(), v.to_string()))
            .collect();
        if let (Some(a), Some(b), Some(c)) = (num(&m, "E"), num(&m, "g"), num(&m, "D0")) {
            if same(a, e) && same(b, g) && same(c, d0) {
                return Some(reference_of(&m));
            }
        }
    }
    None
}

struct Row {
    vars: Vec<(String, String)>,
    st: Option<Status>,
    r: Reference,
}

impl Row {
    fn var(&self, name: &str) -> Option<f64> {
        self.vars
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, v)| v.parse().ok())
    }
    fn flow(&self) -> Option<&super::run::Flow> {
        self.st.as_ref().and_then(|s| s.flow.as_ref())
    }
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}")).unwrap_or_default()
}

/// The Beverloo fit (k = 1, d = 1) of (D0, W, σ) points: C and its error.
fn fit(points: &[(f64, f64, f64)], g: f64, rho_b: f64) -> Option<beverloo::BeverlooFit> {
    let all_sigma = points.iter().all(|p| p.2 > 0.0);
    let pts: Vec<(f64, f64, f64)> = points
        .iter()
        .map(|&(d, w, s)| (d, w, if all_sigma { s } else { 0.0 }))
        .collect();
    beverloo::fit(&pts, g * beverloo::G_TABLE, rho_b, 1.0, false).ok()
}

/// The flow of a finished cell from its log (None with the reason when
/// it has none).
fn flow_of(log: &Path, dt: f64, bin_s: f64) -> Result<super::run::Flow, String> {
    use crate::analyze::flow;
    let series = flow::count_series_from_log(log, dt)?;
    let opts = flow::FlowOptions {
        bin_s,
        ..Default::default()
    };
    let f = flow::steady_flow(&series, &opts)?;
    Ok(super::run::Flow {
        atoms_per_s: f.atoms_per_s,
        kg_per_s: f.kg_per_s,
        sigma_kg_per_s: f.sigma_kg_per_s,
        window_s: f.window_s,
    })
}

pub fn collect(dir: &Path, flow_bin: f64) -> Result<(), String> {
    if !(flow_bin > 0.0 && flow_bin.is_finite()) {
        return Err(format!("--flow-bin {flow_bin}: give a width in seconds"));
    }
    let plan_path = dir.join("plan.json");
    let text = std::fs::read_to_string(&plan_path).map_err(|e| {
        format!(
            "Cannot open {}: {e} (is {} a sweep's directory?)",
            plan_path.display(),
            dir.display()
        )
    })?;
    let plan: Plan = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a sweep plan: {e}", plan_path.display()))?;
    let mut rows = Vec::new();
    for c in &plan.cells {
        let run = &plan.runs[c.run];
        let mut st = read_status(&dir.join(&run.dir).join(status_file(run)));
        if let Some(s) = st.as_mut().filter(|s| s.status == "done") {
            let log = dir.join(&run.dir).join("log.lammps");
            match flow_of(&log, run.dt.unwrap_or(1.0), flow_bin) {
                Ok(f) => (s.flow, s.flow_error) = (Some(f), None),
                Err(m) => (s.flow, s.flow_error) = (None, Some(m)),
            }
        }
        let mut r = reference_of(&c.reference);
        let row_vars = Row {
            vars: c.vars.clone(),
            st: None,
            r: Reference::default(),
        };
        if r.flow.is_none() && r.rho_b.is_none() {
            if let (Some(e), Some(g), Some(d0)) =
                (row_vars.var("E"), row_vars.var("g"), row_vars.var("D0"))
            {
                r = table_row(e, g, d0).unwrap_or_default();
            }
        }
        rows.push(Row {
            vars: c.vars.clone(),
            st,
            r,
        });
    }
    // Series: cells alike but for D0, in first-seen order.
    let key = |r: &Row| -> Vec<(String, String)> {
        r.vars.iter().filter(|(n, _)| n != "D0").cloned().collect()
    };
    let mut series: Vec<(super::grid::Vars, Vec<usize>)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let k = key(r);
        match series.iter_mut().find(|(s, _)| *s == k) {
            Some((_, v)) => v.push(i),
            None => series.push((k, vec![i])),
        }
    }

    let mut csv = String::new();
    let names: Vec<&str> = plan.variables.iter().map(String::as_str).collect();
    csv.push_str(&names.join(","));
    csv.push_str(",status,flow_kg_s,flow_sd_kg_s,flow_atoms_s,window_t0_s,window_t1_s,atoms_lost,table_flow_kg_s,table_flow_sd_kg_s,diff_in_table_sd,rho_b,table_C,C\n");
    let mut md = format!(
        "# Sweep results beside Table A.3\n\nScript {}, grid {}.\nFlow in kg/s with Table A.3's mass per sphere (4.188), in the steady window; ± is the deviation of its {flow_bin} s bins. Δ/σ is (ours − table) in units of the table's deviation; C = W / W0 with the table's W0.\n",
        Path::new(&plan.script).file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
        Path::new(&plan.grid).file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default(),
    );
    for (k, idx) in &series {
        let title = if k.is_empty() {
            "all cells".to_string()
        } else {
            k.iter()
                .map(|(n, v)| format!("{n} = {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let _ = write!(
            md,
            "\n## {title}\n\n| {} | status | W (kg/s) | ± σ | atoms/s | window (s) | lost | Table A.3 W | ± σ | Δ/σ | ρ_b | C table | C |\n|{}\n",
            if names.contains(&"D0") { "D0" } else { "cell" },
            "---|".repeat(13)
        );
        let mut ours = Vec::new();
        let mut theirs = Vec::new();
        for &i in idx {
            let r = &rows[i];
            let f = r.flow();
            let status = r.st.as_ref().map_or("not run", |s| s.status.as_str());
            let lost = r.st.as_ref().and_then(|s| s.atoms_lost);
            let diff = match (f, r.r.flow, r.r.flow_sd) {
                (Some(f), Some(w), Some(s)) if s > 0.0 => Some((f.kg_per_s - w) / s),
                _ => None,
            };
            let c = match (f, r.r.w0) {
                (Some(f), Some(w0)) if w0 > 0.0 => Some(f.kg_per_s / w0),
                _ => None,
            };
            let vals: Vec<&str> = r
                .vars
                .iter()
                .filter(|(n, _)| names.contains(&n.as_str()))
                .map(|(_, v)| v.as_str())
                .collect();
            let _ = writeln!(
                csv,
                "{},{status},{},{},{},{},{},{},{},{},{},{},{},{}",
                vals.join(","),
                opt(f.map(|f| f.kg_per_s), 4),
                opt(f.map(|f| f.sigma_kg_per_s), 4),
                opt(f.map(|f| f.atoms_per_s), 3),
                opt(f.map(|f| f.window_s[0]), 2),
                opt(f.map(|f| f.window_s[1]), 2),
                opt(lost, 0),
                opt(r.r.flow, 4),
                opt(r.r.flow_sd, 4),
                opt(diff, 2),
                opt(r.r.rho_b, 4),
                opt(r.r.c, 4),
                opt(c, 4),
            );
            let label = r
                .vars
                .iter()
                .find(|(n, _)| n == "D0")
                .map(|(_, v)| v.clone())
                .unwrap_or_else(|| vals.join(" "));
            let window = f
                .map(|f| format!("{:.1}–{:.1}", f.window_s[0], f.window_s[1]))
                .unwrap_or_default();
            let _ = writeln!(
                md,
                "| {label} | {status} | {} | {} | {} | {window} | {} | {} | {} | {} | {} | {} | {} |",
                opt(f.map(|f| f.kg_per_s), 2),
                opt(f.map(|f| f.sigma_kg_per_s), 2),
                opt(f.map(|f| f.atoms_per_s), 2),
                opt(lost, 0),
                opt(r.r.flow, 2),
                opt(r.r.flow_sd, 2),
                opt(diff, 2),
                opt(r.r.rho_b, 4),
                opt(r.r.c, 3),
                opt(c, 3),
            );
            if let (Some(d0), Some(f)) = (r.var("D0"), f) {
                ours.push((d0, f.kg_per_s, f.sigma_kg_per_s));
            }
            if let (Some(d0), Some(w), Some(s)) = (r.var("D0"), r.r.flow, r.r.flow_sd) {
                theirs.push((d0, w, s));
            }
        }
        let g = idx.first().and_then(|&i| rows[i].var("g"));
        let rho_b = idx.iter().find_map(|&i| rows[i].r.rho_b);
        let mut fits = Vec::new();
        if let (Some(g), Some(rho_b)) = (g, rho_b) {
            for (who, pts) in [("ours", &ours), ("Table A.3's flows", &theirs)] {
                if let Some(b) = (pts.len() >= 2).then(|| fit(pts, g, rho_b)).flatten() {
                    let _ = writeln!(
                        md,
                        "\nBeverloo fit (k = 1) of {who}: C = {:.4} ± {:.4} over {} outlets.",
                        b.c,
                        b.c_stderr,
                        pts.len()
                    );
                    fits.push((who, b.c));
                }
            }
        }
        if !ours.is_empty() || !theirs.is_empty() {
            let name = if k.is_empty() {
                "all".to_string()
            } else {
                super::grid::name_of(k)
            };
            let png = dir.join(format!("W_{name}.png"));
            if let Err(m) = figure(&title, &ours, &theirs, g, rho_b, &fits, &png) {
                let _ = std::io::Write::write_fmt(
                    &mut std::io::stderr(),
                    format_args!("sweep collect: {} not drawn: {m}\n", png.display()),
                );
            }
        }
    }
    for (name, text) in [("table.csv", csv), ("table.md", md)] {
        let p = dir.join(name);
        std::fs::write(&p, text).map_err(|e| format!("Cannot write {}: {e}", p.display()))?;
    }
    let _ = std::io::Write::write_fmt(
        &mut std::io::stdout(),
        format_args!(
            "sweep collect: {} cells, {} done: {}/table.md, {}/table.csv\n",
            rows.len(),
            rows.iter()
                .filter(|r| r.st.as_ref().is_some_and(|s| s.status == "done"))
                .count(),
            dir.display(),
            dir.display()
        ),
    );
    Ok(())
}

/// W against D0: both sets of points with their σ, and each Beverloo fit.
fn figure(
    title: &str,
    ours: &[(f64, f64, f64)],
    theirs: &[(f64, f64, f64)],
    g: Option<f64>,
    rho_b: Option<f64>,
    fits: &[(&str, f64)],
    path: &Path,
) -> Result<(), String> {
    use crate::plot::{xy_png, Series, SeriesStyle, XYPlot};
    let pts = |p: &[(f64, f64, f64)], label: &str| Series {
        label: label.into(),
        x: p.iter().map(|q| q.0).collect(),
        y: p.iter().map(|q| q.1).collect(),
        yerr: Some(p.iter().map(|q| q.2).collect()),
        style: SeriesStyle::Points,
    };
    let mut series = Vec::new();
    if !theirs.is_empty() {
        series.push(pts(theirs, "Table A.3"));
    }
    if !ours.is_empty() {
        series.push(pts(ours, "lmpgran"));
    }
    if let (Some(g), Some(rho_b)) = (g, rho_b) {
        let all: Vec<f64> = ours.iter().chain(theirs).map(|p| p.0).collect();
        let lo = all.iter().cloned().fold(f64::INFINITY, f64::min).min(2.0);
        let hi = all.iter().cloned().fold(0.0, f64::max);
        let x: Vec<f64> = (0..=60).map(|k| lo + (hi - lo) * k as f64 / 60.0).collect();
        for (who, c) in fits {
            series.push(Series {
                label: format!("Beverloo fit of {who}, C = {c:.3}"),
                y: x.iter()
                    .map(|&d| c * beverloo::w0(d, g * beverloo::G_TABLE, rho_b, 1.0, 1.0))
                    .collect(),
                x: x.clone(),
                yerr: None,
                style: SeriesStyle::Line,
            });
        }
    }
    let plot = XYPlot {
        title: format!("Flow against outlet width: {title}"),
        x_label: "D0 (diameters)".into(),
        y_label: "W (kg/s, Table A.3's mass)".into(),
        series,
        log_x: false,
        log_y: false,
    };
    xy_png(&plot, path, 900, 600)
}
