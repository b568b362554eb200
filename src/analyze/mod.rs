//! `lmpgran analyze`: the thesis's measurements (chapters 4-5) from LAMMPS
//! dumps, streamed: discharge rate, Beverloo fit, velocity profiles,
//! granular temperature, pressure waves, rendered frames. Definitions and
//! defaults are in docs/ANALYSIS.md.

pub mod beverloo;
pub mod beverloo_cli;
pub mod flow;
pub mod frames;
pub mod profile;
pub mod render;
pub mod scan;
pub mod temperature;
pub mod waves;

use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Gravity unit of scripts/silo.in (`-var g` multiplies it).
pub const G0: f64 = 9.80665;

#[derive(Parser)]
#[command(
    name = "lmpgran analyze",
    about = "The thesis's measurements from LAMMPS dumps (text or .gz): numbers (text or --json) and PNG figures in -o OUT"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Sub,
}

#[derive(Subcommand)]
enum Sub {
    /// Discharge rate over the steady window (thesis 4.3.1, Fig. 4.9); a DUMP may also be a log.lammps.
    Flow(Common),
    /// Beverloo fit W = C rho_b sqrt(g) (D0 - k d)^1.5 of a CSV of (D0, flow[, flow_sd]) or of Table A.3's columns.
    Beverloo(beverloo_cli::BeverlooArgs),
    /// Time-averaged vertical velocity across the silo in the measurement box (Figs. 4.1-4.2).
    Profile(profile::ProfileArgs),
    /// Granular temperature T_gx = <dv_y^2> / g in the box over the outlet (4.2, Fig. 4.8).
    Temperature(temperature::TemperatureArgs),
    /// Speed spacetime diagram, wave frequency, speed and wavelength, periodograms (chapter 5).
    Waves(waves::WavesArgs),
    /// One frame (or every N-th) as discs in the y-z plane coloured by a column (Figs. 2.5, 5.1).
    Render(render::RenderArgs),
}

/// Options every dump subcommand shares; geometry defaults are the thesis
/// scene (scripts/silo.in with its defaults, appendix A.1).
#[derive(Args, Clone, Debug)]
pub struct Common {
    /// Dumps (text or .gz), one run each.
    #[arg(required = true)]
    pub dumps: Vec<PathBuf>,
    /// Print the numbers as JSON.
    #[arg(long)]
    pub json: bool,
    /// Directory for figures and CSV files.
    #[arg(short = 'o', long = "out", default_value = ".")]
    pub out: PathBuf,
    /// Timestep (s): frame time = step × dt.
    #[arg(long, default_value_t = 1e-4)]
    pub dt: f64,
    /// Height of the outlet plane (the silo floor).
    #[arg(long = "outlet-z", default_value_t = -20.0, allow_hyphen_values = true)]
    pub outlet_z: f64,
    /// Horizontal extent of the outlet (default: D0 diameters centred on the silo).
    #[arg(long = "outlet-y", num_args = 2, value_names = ["LO", "HI"], allow_hyphen_values = true)]
    pub outlet_y: Option<Vec<f64>>,
    /// Horizontal extent of the silo between its walls.
    #[arg(long = "silo-y", num_args = 2, value_names = ["LO", "HI"], default_values_t = [10.0, 73.3], allow_hyphen_values = true)]
    pub silo_y: Vec<f64>,
    /// Particle diameter.
    #[arg(long, default_value_t = 1.0)]
    pub d: f64,
    /// Mass per particle for kg/s (Table A.3's 4.188 = 4/3 π; see docs/ANALYSIS.md).
    #[arg(long, default_value_t = 4.0 / 3.0 * std::f64::consts::PI)]
    pub mass: f64,
    /// Mass of one of the script's spheres (density 1, diameter 1: π/6).
    #[arg(long = "true-mass", default_value_t = std::f64::consts::PI / 6.0)]
    pub true_mass: f64,
    /// Steady window T0 T1 (s) instead of the one found from the flow.
    #[arg(long, num_args = 2, value_names = ["T0", "T1"])]
    pub window: Option<Vec<f64>>,
    /// The steady window ends when this fraction of the particles is left.
    #[arg(long = "end-fraction", default_value_t = 0.23)]
    pub end_fraction: f64,
    /// Width of a W(t) bin (s): the thesis adds 10 frames of 0.1 s.
    #[arg(long = "bin", default_value_t = 1.0)]
    pub bin_s: f64,
    /// A run stopped before its pile ran low: end the window at its last frame.
    #[arg(long = "to-end")]
    pub to_end: bool,
    /// Gravity in multiples of 9.80665 m/s² (default: from a directory named like E1e4_g0.1_D20, else 0.1).
    #[arg(long)]
    pub g: Option<f64>,
    /// Young's modulus in Pa (default: from the directory name, else 1e4).
    #[arg(long = "E")]
    pub e: Option<f64>,
    /// Outlet width in diameters (default: from --outlet-y, the directory name, else 20).
    #[arg(long)]
    pub d0: Option<f64>,
}

/// The scene of one run: the options, completed from the run's directory
/// name (E<E>_g<g>_D<D0>, as the sweep lays its runs out) and the thesis's.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub dt: f64,
    pub outlet_z: f64,
    pub outlet_y: (f64, f64),
    pub silo_y: (f64, f64),
    pub d: f64,
    pub d0: f64,
    pub g_scale: f64,
    pub e: f64,
}

impl Scene {
    pub fn g(&self) -> f64 {
        self.g_scale * G0
    }
    pub fn centre_y(&self) -> f64 {
        0.5 * (self.outlet_y.0 + self.outlet_y.1)
    }
    /// Γ = ρ g / (d E) with the script's density 1 (eq. 3.12).
    pub fn gamma(&self) -> f64 {
        beverloo::gamma(1.0, self.g(), self.d, self.e)
    }
}

/// Run name: the dump's directory (runs are laid out one per directory),
/// else the file's stem.
pub fn run_name(path: &Path) -> String {
    let parent = path.canonicalize().ok().and_then(|p| {
        p.parent()
            .and_then(|d| d.file_name())
            .map(|s| s.to_string_lossy().into_owned())
    });
    match parent {
        Some(p) if !p.is_empty() => p,
        _ => path
            .file_stem()
            .map_or("run".into(), |s| s.to_string_lossy().into_owned()),
    }
}

/// E, g, D0 from a name like `E1e4_g0.1_D20`.
pub fn params_from_name(name: &str) -> (Option<f64>, Option<f64>, Option<f64>) {
    let (mut e, mut g, mut d0) = (None, None, None);
    for part in name.split('_') {
        let num = |s: &str| s.parse::<f64>().ok();
        if let Some(v) = part.strip_prefix('E').and_then(num) {
            e = Some(v);
        } else if let Some(v) = part.strip_prefix('g').and_then(num) {
            g = Some(v);
        } else if let Some(v) = part.strip_prefix('D').and_then(num) {
            d0 = Some(v);
        }
    }
    (e, g, d0)
}

/// How many bins of `width` cover `extent` (at least one), or why the
/// options that gave them cannot make a figure.
pub fn bin_count(extent: f64, width: f64, what: &str) -> Result<usize, String> {
    let n = (extent / width).round();
    if !(width > 0.0 && width.is_finite() && n.is_finite() && n <= 1e6) {
        return Err(format!(
            "{what}: {extent:?} / {width:?} is not a number of bins from 1 to 1000000"
        ));
    }
    Ok((n as usize).max(1))
}

impl Common {
    pub fn check(&self) -> Result<(), String> {
        let pos = |v: f64, what: &str| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(format!("{what} must be positive, not {v}"))
            }
        };
        pos(self.dt, "--dt")?;
        pos(self.d, "--d")?;
        pos(self.bin_s, "--bin")?;
        pos(self.mass, "--mass")?;
        pos(self.true_mass, "--true-mass")?;
        if !(self.end_fraction > 0.0 && self.end_fraction < 1.0) {
            return Err(format!(
                "--end-fraction must lie between 0 and 1, not {}",
                self.end_fraction
            ));
        }
        if self.silo_y[1] <= self.silo_y[0] {
            return Err("--silo-y: LO must be below HI".into());
        }
        if let Some(o) = &self.outlet_y {
            if o[1] <= o[0] {
                return Err("--outlet-y: LO must be below HI".into());
            }
        }
        if let Some(w) = &self.window {
            if w[1] <= w[0] {
                return Err("--window: T0 must be before T1".into());
            }
        }
        Ok(())
    }

    pub fn scene(&self, path: &Path) -> Scene {
        let name = run_name(path);
        let (ne, ng, nd) = params_from_name(&name);
        let silo_y = (self.silo_y[0], self.silo_y[1]);
        let yc = 0.5 * (silo_y.0 + silo_y.1);
        let (outlet_y, d0) = match (&self.outlet_y, self.d0.or(nd)) {
            (Some(o), _) => ((o[0], o[1]), self.d0.unwrap_or((o[1] - o[0]) / self.d)),
            (None, d0) => {
                let d0 = d0.unwrap_or(20.0);
                ((yc - 0.5 * d0 * self.d, yc + 0.5 * d0 * self.d), d0)
            }
        };
        Scene {
            name,
            dt: self.dt,
            outlet_z: self.outlet_z,
            outlet_y,
            silo_y,
            d: self.d,
            d0,
            g_scale: self.g.or(ng).unwrap_or(0.1),
            e: self.e.or(ne).unwrap_or(1e4),
        }
    }

    pub fn flow_options(&self) -> flow::FlowOptions {
        flow::FlowOptions {
            window: self.window.as_ref().map(|w| (w[0], w[1])),
            kg_per_particle: self.mass,
            true_mass: self.true_mass,
            bin_s: self.bin_s,
            end_fraction: self.end_fraction,
            open_end: self.to_end,
            ..flow::FlowOptions::default()
        }
    }

    pub fn out_dir(&self) -> Result<&Path, String> {
        std::fs::create_dir_all(&self.out)
            .map_err(|e| format!("cannot create {}: {e}", self.out.display()))?;
        Ok(&self.out)
    }
}

/// The steady window of a run from its count series, or the whole series
/// (with a warning) when the run never reaches a steady flow.
pub fn window_or_all(
    series: &flow::CountSeries,
    opts: &flow::FlowOptions,
    name: &str,
) -> (f64, f64) {
    if let (Some(w), Some(&first), Some(&last)) = (opts.window, series.t.first(), series.t.last()) {
        // A window given past the dump's ends means its ends.
        return (w.0.max(first), w.1.min(last));
    }
    match flow::steady_window(series, opts) {
        Ok(w) => w,
        Err(e) => {
            let t0 = series.t.first().copied().unwrap_or(0.0);
            let t1 = series.t.last().copied().unwrap_or(0.0);
            eprintln!(
                "WARNING: {name}: no steady window ({e}); using every frame, t = {t0} .. {t1} s"
            );
            (t0, t1)
        }
    }
}

/// Entry point of `lmpgran analyze ...` (`args[0]` is "analyze").
pub fn cli(args: &[String]) -> i32 {
    let argv = std::iter::once("lmpgran analyze".to_string()).chain(args.iter().skip(1).cloned());
    let cli = match Cli::try_parse_from(argv) {
        Ok(c) => c,
        Err(e) => return crate::cli::clap_failure(&e, "analyze", 1),
    };
    let r = match &cli.cmd {
        Sub::Flow(c) => run_flow(c),
        Sub::Beverloo(a) => beverloo_cli::run(a),
        Sub::Profile(c) => profile::run(c),
        Sub::Temperature(a) => temperature::run(a),
        Sub::Waves(a) => waves::run(a),
        Sub::Render(a) => render::run(a),
    };
    match r {
        Ok(text) => {
            let mut out = std::io::stdout().lock();
            let _ = out.write_all(text.as_bytes());
            let _ = out.flush();
            0
        }
        Err(e) => {
            let _ = writeln!(std::io::stderr(), "ERROR: analyze: {e}");
            1
        }
    }
}

/// A figure that cannot be drawn is a warning: the numbers still count.
pub fn figure(r: Result<(), String>, path: &Path) -> bool {
    match r {
        Ok(()) => true,
        Err(e) => {
            eprintln!("WARNING: figure {}: {e}", path.display());
            false
        }
    }
}

/// JSON of one run, or an array of several.
pub fn json_runs(mut runs: Vec<serde_json::Value>) -> String {
    let v = if runs.len() == 1 {
        runs.remove(0)
    } else {
        serde_json::Value::Array(runs)
    };
    serde_json::to_string_pretty(&v).unwrap_or_default() + "\n"
}

/// Particles above the outlet plane in each frame of a dump.
pub fn count_series_from_dump(path: &Path, scene: &Scene) -> Result<flow::CountSeries, String> {
    let mut s = flow::CountSeries::default();
    let z0 = scene.outlet_z;
    frames::for_each_frame(
        path,
        "flow",
        &frames::Wanted {
            count_at_or_above: Some(("z", z0)),
            ..Default::default()
        },
        |f| (f.step, f.count),
        |(step, n)| {
            s.t.push(step as f64 * scene.dt);
            s.remaining.push(n as f64);
        },
    )?;
    Ok(s)
}

/// Whether `path` is a dump (else a log.lammps). A pipe is taken for a
/// dump: what is read of it to tell would be gone for the reader.
fn is_dump(path: &Path) -> Result<bool, String> {
    use std::io::Read;
    let mut f =
        std::fs::File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
    if f.metadata().is_ok_and(|m| !m.is_file()) {
        return Ok(true);
    }
    let mut head = [0u8; 4096];
    let n = f
        .read(&mut head)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    // A dump may begin with blank lines (the dump readers allow it).
    Ok(head[..n].starts_with(&[0x1f, 0x8b]) || head[..n].trim_ascii_start().starts_with(b"ITEM:"))
}

fn run_flow(c: &Common) -> Result<String, String> {
    c.check()?;
    let opts = c.flow_options();
    let mut text = String::new();
    let mut runs = Vec::new();
    for path in &c.dumps {
        let scene = c.scene(path);
        let from_log = !is_dump(path)?;
        let series = if from_log {
            flow::count_series_from_log(path, c.dt)?
        } else {
            count_series_from_dump(path, &scene)?
        };
        let r =
            flow::steady_flow(&series, &opts).map_err(|e| format!("{}: {e}", path.display()))?;
        let out = c.out_dir()?;
        let png = out.join(format!("flow_{}.png", scene.name));
        let csv = out.join(format!("flow_{}.csv", scene.name));
        let mut body = String::from("t_s,kg_per_s\n");
        for [t, w] in &r.w_t {
            body += &format!("{t},{w}\n");
        }
        std::fs::write(&csv, body).map_err(|e| format!("{}: {e}", csv.display()))?;
        // Fig. 4.9 shows the discharge: the figure starts 5 bins before the
        // window (the CSV and JSON keep every bin, settling included).
        let from = r.window_s[0] - 5.0 * c.bin_s;
        let (ts, ws): (Vec<f64>, Vec<f64>) = r
            .w_t
            .iter()
            .filter(|p| p[0] >= from)
            .map(|p| (p[0], p[1]))
            .unzip();
        let plot = crate::plot::XYPlot {
            title: format!(
                "{}: {:.1} ± {:.1} kg/s",
                scene.name, r.kg_per_s, r.sigma_kg_per_s
            ),
            x_label: "time (s)".into(),
            y_label: "mass flow (kg/s)".into(),
            series: vec![
                crate::plot::Series {
                    label: "W(t)".into(),
                    x: ts,
                    y: ws,
                    yerr: None,
                    style: crate::plot::SeriesStyle::Line,
                },
                crate::plot::Series {
                    label: "steady mean".into(),
                    x: vec![r.window_s[0], r.window_s[1]],
                    y: vec![r.kg_per_s; 2],
                    yerr: None,
                    style: crate::plot::SeriesStyle::Line,
                },
            ],
            log_x: false,
            log_y: false,
        };
        figure(crate::plot::xy_png(&plot, &png, 900, 500), &png);
        text += &format!(
            "{}: W = {:.2} ± {:.2} kg/s ({:.3} particles/s; {:.2} kg/s with the spheres' own mass {:.4} kg) over t = {:.1} .. {:.1} s ({} bins of {} s){}\n  figure {}\n",
            scene.name,
            r.kg_per_s,
            r.sigma_kg_per_s,
            r.atoms_per_s,
            r.kg_per_s_true_mass,
            c.true_mass,
            r.window_s[0],
            r.window_s[1],
            r.bins,
            c.bin_s,
            if from_log { " [from the log's Atoms column]" } else { "" },
            png.display()
        );
        let mut v = serde_json::to_value(&r).map_err(|e| e.to_string())?;
        if let Some(o) = v.as_object_mut() {
            o.insert("run".into(), scene.name.clone().into());
            o.insert("source".into(), path.display().to_string().into());
            o.insert("figure".into(), png.display().to_string().into());
        }
        runs.push(v);
    }
    Ok(if c.json { json_runs(runs) } else { text })
}
