//! `analyze temperature`: granular temperature T_gx = ⟨δv_y²⟩ (thesis 4.2;
//! the thesis's horizontal axis is the script's y) in a box centred on the
//! outlet, D0 + 10 d wide and 50 d tall, over the frames from the end of
//! the opening transient while the pile is taller than the box; normalised
//! by g. Several runs give the (D0, Γ) map of Fig. 4.8.

use super::{flow, frames, Common};
use clap::Args;

#[derive(Args, Clone, Debug)]
pub struct TemperatureArgs {
    #[command(flatten)]
    pub common: Common,
    /// Height of the box above the outlet plane, in diameters.
    #[arg(long = "box-height", default_value_t = 50.0)]
    pub box_height: f64,
    /// The box is D0 + this many diameters wide.
    #[arg(long = "box-extra", default_value_t = 10.0)]
    pub box_extra: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Temperature {
    pub run: String,
    pub e: f64,
    pub g: f64,
    pub d0: f64,
    pub gamma: f64,
    /// Mean over the frames of the variance of vy in the box (m²/s²).
    pub t_gx: f64,
    /// T_gx / g (m).
    pub t_gx_over_g: f64,
    /// Standard deviation of the per-frame values, / g.
    pub sd_over_g: f64,
    pub window_s: [f64; 2],
    pub frames: usize,
}

struct PerFrame {
    t: f64,
    remaining: f64,
    n: usize,
    var: f64,
    top: f64,
}

/// Height of the pile: the 10th highest particle above the outlet, so a
/// few particles thrown up do not count.
fn pile_top(z: &[f64], outlet: f64) -> f64 {
    let mut above: Vec<f64> = z.iter().copied().filter(|&z| z >= outlet).collect();
    if above.is_empty() {
        return f64::NEG_INFINITY;
    }
    let k = 9.min(above.len() - 1);
    let (_, v, _) = above.select_nth_unstable_by(k, |a, b| b.total_cmp(a));
    *v
}

pub fn temperature_of(path: &std::path::Path, a: &TemperatureArgs) -> Result<Temperature, String> {
    let c = &a.common;
    let s = c.scene(path);
    let half = 0.5 * (s.d0 + a.box_extra) * s.d;
    let yc = s.centre_y();
    let (zlo, zhi) = (s.outlet_z, s.outlet_z + a.box_height * s.d);
    let mut per = Vec::new();
    frames::for_each_frame(
        path,
        "temperature",
        &frames::Wanted {
            required: &["y", "z", "vy"],
            optional: &[],
            ..Default::default()
        },
        |f| {
            let (y, z, vy) = (&f.cols[0], &f.cols[1], &f.cols[2]);
            let (mut n, mut s1) = (0usize, 0.0);
            let mut rem = 0usize;
            for i in 0..y.len() {
                if z[i] >= s.outlet_z {
                    rem += 1;
                }
                if z[i] >= zlo && z[i] < zhi && (y[i] - yc).abs() <= half {
                    n += 1;
                    s1 += vy[i];
                }
            }
            // Two passes over the box: the mean first, then the spread,
            // so large mean velocities cost no precision.
            let mean = if n > 0 { s1 / n as f64 } else { 0.0 };
            let mut s2 = 0.0;
            for i in 0..y.len() {
                if z[i] >= zlo && z[i] < zhi && (y[i] - yc).abs() <= half {
                    s2 += (vy[i] - mean).powi(2);
                }
            }
            PerFrame {
                t: f.step as f64 * s.dt,
                remaining: rem as f64,
                n,
                var: if n > 0 { s2 / n as f64 } else { 0.0 },
                top: pile_top(z, s.outlet_z),
            }
        },
        |p| per.push(p),
    )?;
    let series: flow::CountSeries = per.iter().map(|p| (p.t, p.remaining)).collect();
    let opts = c.flow_options();
    let (t0, t1) = match opts.window {
        Some(_) => super::window_or_all(&series, &opts, &s.name),
        None => {
            let (t0, _) = super::window_or_all(&series, &opts, &s.name);
            // From the end of the transient while the pile stays taller
            // than the box.
            let t1 = per
                .iter()
                .filter(|p| p.t >= t0)
                .take_while(|p| p.top > zhi)
                .map(|p| p.t)
                .last()
                .unwrap_or(t0);
            (t0, t1)
        }
    };
    let vals: Vec<f64> = per
        .iter()
        .filter(|p| p.t >= t0 && p.t <= t1 && p.top > zhi && p.n > 1)
        .map(|p| p.var)
        .collect();
    if vals.is_empty() {
        return Err(format!(
            "{}: no frame in t = {t0} .. {t1} s with the pile taller than the {} d box and particles in it",
            path.display(),
            a.box_height
        ));
    }
    let m = vals.len() as f64;
    let mean = vals.iter().sum::<f64>() / m;
    let sd = (vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0).max(1.0)).sqrt();
    Ok(Temperature {
        run: s.name.clone(),
        e: s.e,
        g: s.g_scale,
        d0: s.d0,
        gamma: s.gamma(),
        t_gx: mean,
        t_gx_over_g: mean / s.g(),
        sd_over_g: sd / s.g(),
        window_s: [t0, t1],
        frames: vals.len(),
    })
}

pub fn run(a: &TemperatureArgs) -> Result<String, String> {
    let c = &a.common;
    c.check()?;
    if !(a.box_height > 0.0 && a.box_extra >= 0.0) {
        return Err("--box-height must be positive and --box-extra not negative".into());
    }
    let mut all = Vec::new();
    for p in &c.dumps {
        all.push(temperature_of(p, a)?);
    }
    let out = c.out_dir()?;
    let mut csv = String::from("run,E,g,D0,Gamma,T_gx,T_gx_over_g,sd_over_g,frames\n");
    let mut text = String::new();
    for t in &all {
        csv += &format!(
            "{},{},{},{},{},{},{},{},{}\n",
            t.run, t.e, t.g, t.d0, t.gamma, t.t_gx, t.t_gx_over_g, t.sd_over_g, t.frames
        );
        text += &format!(
            "{}: T_gx = {:.5} m²/s², T_gx/g = {:.5} ± {:.5} m (E = {:e} Pa, g = {} g, D0 = {}, Gamma = {:.3e}; {} frames, t = {:.1} .. {:.1} s)\n",
            t.run, t.t_gx, t.t_gx_over_g, t.sd_over_g, t.e, t.g, t.d0, t.gamma, t.frames, t.window_s[0], t.window_s[1]
        );
    }
    let csv_path = out.join("temperature.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let png = out.join("temperature.png");
    let pts = crate::plot::ColouredPoints {
        title: "Granular temperature T_gx / g".into(),
        x_label: "D0 (d)".into(),
        y_label: "Gamma = rho g / (d E)".into(),
        colour_label: "T_gx / g (m)".into(),
        x: all.iter().map(|t| t.d0).collect(),
        y: all.iter().map(|t| t.gamma).collect(),
        values: all.iter().map(|t| t.t_gx_over_g).collect(),
        log_y: true,
        // Fig. 4.8 is a filled contour of the sweep's runs.
        contour_levels: 10,
    };
    super::figure(crate::plot::coloured_points_png(&pts, &png, 800, 600), &png);
    text += &format!("  figure {}\n", png.display());
    if c.json {
        Ok(super::json_runs(
            all.iter()
                .map(|t| serde_json::to_value(t).unwrap_or_default())
                .collect(),
        ))
    } else {
        Ok(text)
    }
}
