//! `analyze beverloo`: Beverloo fits of flow tables (a CSV with D0, flow
//! and optionally flow_sd, rho_b, E, g columns; Table A.3's layout is
//! golden/thesis/table_a3.csv), ρ_b optionally measured from a dump.

use super::beverloo::{self, G_TABLE};
use super::frames;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Args, Clone, Debug)]
pub struct BeverlooArgs {
    /// CSV with a header naming D0, flow (or W) and optionally flow_sd, rho_b, E, g.
    pub table: PathBuf,
    /// Bulk density (kg/m², per area of the y-z plane) when the table has no rho_b column.
    #[arg(long = "rho-b")]
    pub rho_b: Option<f64>,
    /// Measure ρ_b from this dump: the particles in the packing before the outlet opens.
    #[arg(long = "rho-b-from")]
    pub rho_b_from: Option<PathBuf>,
    /// Gravity in multiples of g when the table has no g column (Table A.3: 9.81 m/s² per g).
    #[arg(long, default_value_t = 1.0)]
    pub g: f64,
    /// Particle diameter.
    #[arg(long, default_value_t = 1.0)]
    pub d: f64,
    /// Fit k too (else k = 1, as the thesis).
    #[arg(long = "fit-k")]
    pub fit_k: bool,
    /// Weigh the points by 1/flow_sd² (else equally, as the thesis's per-row C).
    #[arg(long)]
    pub weighted: bool,
    /// Mass per particle for ρ_b (Table A.3's 4.188).
    #[arg(long, default_value_t = 4.0 / 3.0 * std::f64::consts::PI)]
    pub mass: f64,
    /// Height of the outlet plane (for --rho-b-from).
    #[arg(long = "outlet-z", default_value_t = -20.0, allow_hyphen_values = true)]
    pub outlet_z: f64,
    /// Silo walls (for --rho-b-from).
    #[arg(long = "silo-y", num_args = 2, value_names = ["LO", "HI"], default_values_t = [10.0, 73.3], allow_hyphen_values = true)]
    pub silo_y: Vec<f64>,
    /// Print the numbers as JSON.
    #[arg(long)]
    pub json: bool,
    /// Directory for the figure and CSV.
    #[arg(short = 'o', long = "out", default_value = ".")]
    pub out: PathBuf,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Row {
    pub e: Option<f64>,
    pub g: f64,
    pub d0: f64,
    pub flow: Option<f64>,
    pub flow_sd: f64,
    pub rho_b: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct GroupFit {
    pub e: Option<f64>,
    pub g: f64,
    pub rho_b: f64,
    pub gamma: Option<f64>,
    pub fit: beverloo::BeverlooFit,
    pub d0: Vec<f64>,
    pub flow: Vec<f64>,
    /// W / W0 of every row (Table A.3's C column).
    pub c_rows: Vec<f64>,
    /// Their mean: the thesis's C of a run ("fitting each simulation run
    /// ... individually, then taking the average C").
    pub c_rows_mean: f64,
}

/// Reads a flow table; rows with an empty flow are kept with `flow: None`.
pub fn read_table(path: &Path, rho_b: Option<f64>, g_default: f64) -> Result<Vec<Row>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text
        .lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| format!("{}: empty table", path.display()))?
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    let col = |names: &[&str]| header.iter().position(|h| names.contains(&h.as_str()));
    let d0c = col(&["d0"]).ok_or_else(|| {
        format!(
            "{}: no D0 column (header: {})",
            path.display(),
            header.join(",")
        )
    })?;
    let wc = col(&["flow", "w"]).ok_or_else(|| {
        format!(
            "{}: no flow column (header: {})",
            path.display(),
            header.join(",")
        )
    })?;
    let (sdc, rc, ec, gc) = (
        col(&["flow_sd", "sigma", "sd"]),
        col(&["rho_b"]),
        col(&["e"]),
        col(&["g"]),
    );
    let mut rows = Vec::new();
    for (i, l) in lines.enumerate() {
        let f: Vec<&str> = l.split(',').map(|s| s.trim()).collect();
        let num = |c: Option<usize>| -> Result<Option<f64>, String> {
            match c.and_then(|c| f.get(c)).copied() {
                None | Some("") => Ok(None),
                Some(s) => s.parse::<f64>().map(Some).map_err(|_| {
                    format!("{}: row {}: '{s}' is not a number", path.display(), i + 2)
                }),
            }
        };
        let d0 =
            num(Some(d0c))?.ok_or_else(|| format!("{}: row {}: no D0", path.display(), i + 2))?;
        let rho = match (num(rc)?, rho_b) {
            (Some(r), _) | (None, Some(r)) => r,
            (None, None) => {
                return Err("no rho_b column in the table: give --rho-b or --rho-b-from".into())
            }
        };
        rows.push(Row {
            e: num(ec)?,
            g: num(gc)?.unwrap_or(g_default),
            d0,
            flow: num(Some(wc))?,
            flow_sd: num(sdc)?.unwrap_or(0.0),
            rho_b: rho,
        });
    }
    Ok(rows)
}

/// One fit per (E, g) run of the table, in the table's order.
pub fn fit_groups(
    rows: &[Row],
    d: f64,
    fit_k: bool,
    weighted: bool,
) -> Result<Vec<GroupFit>, String> {
    let mut keys: Vec<(Option<f64>, f64)> = Vec::new();
    for r in rows {
        if !keys.iter().any(|k| k.0 == r.e && k.1 == r.g) {
            keys.push((r.e, r.g));
        }
    }
    let mut out = Vec::new();
    for (e, g) in keys {
        let mine: Vec<&Row> = rows
            .iter()
            .filter(|r| r.e == e && r.g == g && r.flow.is_some())
            .collect();
        if mine.is_empty() {
            continue;
        }
        let rho_b = mine[0].rho_b;
        let pts: Vec<(f64, f64, f64)> = mine
            .iter()
            .map(|r| {
                (
                    r.d0,
                    r.flow.unwrap_or(0.0),
                    if weighted { r.flow_sd } else { 0.0 },
                )
            })
            .collect();
        let fit = beverloo::fit(&pts, g * G_TABLE, rho_b, d, fit_k)
            .map_err(|e2| format!("E = {e:?}, g = {g}: {e2}"))?;
        let c_rows: Vec<f64> = pts.iter().zip(&fit.w0).map(|(p, w0)| p.1 / w0).collect();
        let c_rows_mean = c_rows.iter().sum::<f64>() / c_rows.len() as f64;
        out.push(GroupFit {
            e,
            g,
            rho_b,
            gamma: e.map(|e| beverloo::gamma(1.0, g * G_TABLE, d, e)),
            d0: pts.iter().map(|p| p.0).collect(),
            flow: pts.iter().map(|p| p.1).collect(),
            c_rows,
            c_rows_mean,
            fit,
        });
    }
    Ok(out)
}

/// ρ_b of the settled packing: Table A.3's mass per particle × particles
/// per unit area (y-z plane) in the silo's width between 5 and 55 diameters
/// above the outlet, in the last frame before any particle is below the
/// outlet.
pub fn rho_b_from_dump(path: &Path, a: &BeverlooArgs) -> Result<f64, String> {
    let (ylo, yhi) = (a.silo_y[0], a.silo_y[1]);
    let (zlo, zhi) = (a.outlet_z + 5.0 * a.d, a.outlet_z + 55.0 * a.d);
    let mut best: Option<f64> = None;
    let mut flowing = false;
    frames::for_each_frame(
        path,
        "beverloo",
        &frames::Wanted {
            required: &["y", "z"],
            optional: &[],
            ..Default::default()
        },
        |f| {
            let (y, z) = (&f.cols[0], &f.cols[1]);
            let below = z.iter().any(|&z| z < a.outlet_z);
            let n = y
                .iter()
                .zip(z)
                .filter(|(&y, &z)| y >= ylo && y < yhi && z >= zlo && z < zhi)
                .count();
            (below, n)
        },
        |(below, n)| {
            if below {
                flowing = true;
            }
            if !flowing {
                best = Some(n as f64);
            }
        },
    )?;
    let n = best.ok_or_else(|| {
        format!(
            "{}: particles are below the outlet from the first frame: no packing to measure",
            path.display()
        )
    })?;
    Ok(a.mass * n / ((yhi - ylo) * (zhi - zlo)))
}

pub fn run(a: &BeverlooArgs) -> Result<String, String> {
    if !(a.d > 0.0 && a.g > 0.0 && a.mass > 0.0) {
        return Err("--d, --g and --mass must be positive".into());
    }
    let rho = match (&a.rho_b_from, a.rho_b) {
        (Some(p), _) => Some(rho_b_from_dump(p, a)?),
        (None, r) => r,
    };
    let rows = read_table(&a.table, rho, a.g)?;
    let groups = fit_groups(&rows, a.d, a.fit_k, a.weighted)?;
    if groups.is_empty() {
        return Err(format!("{}: no row with a flow", a.table.display()));
    }
    std::fs::create_dir_all(&a.out)
        .map_err(|e| format!("cannot create {}: {e}", a.out.display()))?;
    let mut csv = String::from("E,g,D0,flow,rho_b,W0,C_row,C_fit,k\n");
    let mut text = String::new();
    let mut series = Vec::new();
    for gf in &groups {
        let e = gf.e.map_or(String::new(), |e| format!("{e:e}"));
        for i in 0..gf.d0.len() {
            csv += &format!(
                "{e},{},{},{},{},{},{},{},{}\n",
                gf.g,
                gf.d0[i],
                gf.flow[i],
                gf.rho_b,
                gf.fit.w0[i],
                gf.c_rows[i],
                gf.fit.c,
                gf.fit.k
            );
        }
        text += &format!(
            "E = {} Pa, g = {} g, rho_b = {}: C = {:.4} ± {:.4}, k = {:.3}{}{}; mean of the rows' W/W0 {:.4}\n",
            if e.is_empty() { "?".into() } else { e.clone() },
            gf.g,
            gf.rho_b,
            gf.fit.c,
            gf.fit.c_stderr,
            gf.fit.k,
            gf.fit
                .k_stderr
                .map_or(String::new(), |s| format!(" ± {s:.3}")),
            gf.gamma
                .map_or(String::new(), |g| format!(", Gamma = {g:.3e}")),
            gf.c_rows_mean
        );
        let sg = (gf.g * G_TABLE).sqrt();
        // One legend entry per run (the fit's line unlabelled).
        let label = format!("E={e} g={} C={:.3}", gf.g, gf.fit.c);
        series.push(crate::plot::Series {
            label: label.clone(),
            x: gf.d0.clone(),
            y: gf.flow.iter().map(|w| w / sg).collect(),
            yerr: None,
            style: crate::plot::SeriesStyle::Points,
        });
        let xs: Vec<f64> = (0..50)
            .map(|i| gf.d0[0].min(5.0) + i as f64 * 0.35)
            .collect();
        series.push(crate::plot::Series {
            label: String::new(),
            y: xs
                .iter()
                .map(|&x| gf.fit.c * beverloo::w0(x, gf.g * G_TABLE, gf.rho_b, a.d, gf.fit.k) / sg)
                .collect(),
            x: xs,
            yerr: None,
            style: crate::plot::SeriesStyle::Line,
        });
    }
    let csv_path = a.out.join("beverloo.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let png = a.out.join("beverloo.png");
    let plot = crate::plot::XYPlot {
        title: "Beverloo fits".into(),
        x_label: "D0 (d)".into(),
        y_label: "W / sqrt(g) (kg s^-1 / (m s^-2)^0.5)".into(),
        series,
        log_x: false,
        log_y: false,
    };
    super::figure(crate::plot::xy_png(&plot, &png, 900, 600), &png);
    if a.json {
        let v = serde_json::json!({ "rho_b": rho, "runs": groups });
        Ok(serde_json::to_string_pretty(&v).unwrap_or_default() + "\n")
    } else {
        Ok(text)
    }
}
