//! `analyze profile`: the time-averaged vertical velocity across the silo
//! in the measurement box of Fig. 4.1 (25 d tall, from 30 d above the
//! silo's floor), over the steady window (Fig. 4.2).

// `!(x > 0.0)` is meant: NaN must fail these checks too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::{flow, frames, Common};
use clap::Args;

#[derive(Args, Clone, Debug)]
pub struct ProfileArgs {
    #[command(flatten)]
    pub common: Common,
    /// The box's heights above the outlet plane, in diameters (Fig. 4.1: 30 .. 55).
    #[arg(long = "box-z", num_args = 2, value_names = ["LO", "HI"], default_values_t = [30.0, 55.0], allow_hyphen_values = true)]
    pub box_z: Vec<f64>,
    /// Horizontal bin width in diameters (the silo's width is split into whole bins of about this).
    #[arg(long = "bin-y", default_value_t = 1.0)]
    pub bin_y: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Profile {
    pub run: String,
    /// Bin centres, in diameters from the silo's centre.
    pub x_d: Vec<f64>,
    /// Mean vz of the particles in each bin over the window's frames (NaN: none).
    pub vz: Vec<f64>,
    /// Particle-frames behind each mean.
    pub samples: Vec<u64>,
    pub window_s: [f64; 2],
    pub frames: usize,
}

struct PerFrame {
    t: f64,
    remaining: f64,
    sum: Vec<f64>,
    n: Vec<u32>,
}

pub fn profile_of(path: &std::path::Path, a: &ProfileArgs) -> Result<Profile, String> {
    let c = &a.common;
    let s = c.scene(path);
    let (ylo, yhi) = s.silo_y;
    let nb = super::bin_count(yhi - ylo, a.bin_y * s.d, "--silo-y / --bin-y")?;
    let w = (yhi - ylo) / nb as f64;
    let (zlo, zhi) = (s.outlet_z + a.box_z[0] * s.d, s.outlet_z + a.box_z[1] * s.d);
    let mut per: Vec<PerFrame> = Vec::new();
    frames::for_each_frame(
        path,
        "profile",
        &frames::Wanted {
            required: &["y", "z", "vz"],
            optional: &[],
            ..Default::default()
        },
        |f| {
            let (y, z, vz) = (&f.cols[0], &f.cols[1], &f.cols[2]);
            let mut sum = vec![0.0; nb];
            let mut n = vec![0u32; nb];
            let mut rem = 0usize;
            for i in 0..y.len() {
                if z[i] >= s.outlet_z {
                    rem += 1;
                }
                if z[i] >= zlo && z[i] < zhi && y[i] >= ylo && y[i] < yhi {
                    let k = (((y[i] - ylo) / w) as usize).min(nb - 1);
                    sum[k] += vz[i];
                    n[k] += 1;
                }
            }
            PerFrame {
                t: f.step as f64 * s.dt,
                remaining: rem as f64,
                sum,
                n,
            }
        },
        |p| per.push(p),
    )?;
    let series: flow::CountSeries = per.iter().map(|p| (p.t, p.remaining)).collect();
    let (t0, t1) = super::window_or_all(&series, &c.flow_options(), &s.name);
    let mut sum = vec![0.0; nb];
    let mut n = vec![0u64; nb];
    let mut used = 0;
    for p in per.iter().filter(|p| p.t >= t0 && p.t <= t1) {
        used += 1;
        for k in 0..nb {
            sum[k] += p.sum[k];
            n[k] += p.n[k] as u64;
        }
    }
    let yc = s.centre_y();
    Ok(Profile {
        run: s.name.clone(),
        x_d: (0..nb)
            .map(|k| (ylo + (k as f64 + 0.5) * w - yc) / s.d)
            .collect(),
        vz: sum
            .iter()
            .zip(&n)
            .map(|(s, &n)| if n > 0 { s / n as f64 } else { f64::NAN })
            .collect(),
        samples: n,
        window_s: [t0, t1],
        frames: used,
    })
}

pub fn run(a: &ProfileArgs) -> Result<String, String> {
    let c = &a.common;
    c.check()?;
    if a.box_z[1] <= a.box_z[0] || !(a.bin_y > 0.0) {
        return Err("--box-z LO HI needs LO < HI, and --bin-y must be positive".into());
    }
    let mut profiles = Vec::new();
    for p in &c.dumps {
        profiles.push(profile_of(p, a)?);
    }
    let out = c.out_dir()?;
    let mut csv = String::from("run,x_d,vz,samples\n");
    let mut text = String::new();
    for p in &profiles {
        for k in 0..p.x_d.len() {
            csv += &format!("{},{},{},{}\n", p.run, p.x_d[k], p.vz[k], p.samples[k]);
        }
        let centre =
            p.vz.iter()
                .zip(&p.x_d)
                .filter(|(v, x)| x.abs() < 1.0 && v.is_finite())
                .map(|(v, _)| *v)
                .fold(f64::NAN, f64::min);
        let wall = [p.vz.first(), p.vz.last()]
            .iter()
            .flatten()
            .map(|v| **v)
            .filter(|v| v.is_finite())
            .sum::<f64>()
            / 2.0;
        text += &format!(
            "{}: {} frames, t = {:.1} .. {:.1} s; vz at the centre {:.3}, at the walls {:.3} (m/s)\n",
            p.run, p.frames, p.window_s[0], p.window_s[1], centre, wall
        );
    }
    let name = if profiles.len() == 1 {
        format!("profile_{}", profiles[0].run)
    } else {
        "profile".to_string()
    };
    let csv_path = out.join(format!("{name}.csv"));
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    let png = out.join(format!("{name}.png"));
    let plot = crate::plot::XYPlot {
        title: "Velocity profiles over the steady window".into(),
        x_label: "distance from the silo's centre (d)".into(),
        y_label: "mean vz (m/s)".into(),
        series: profiles
            .iter()
            .map(|p| {
                let (x, y): (Vec<f64>, Vec<f64>) = p
                    .x_d
                    .iter()
                    .zip(&p.vz)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(x, v)| (*x, *v))
                    .unzip();
                crate::plot::Series {
                    label: p.run.clone(),
                    x,
                    y,
                    yerr: None,
                    style: crate::plot::SeriesStyle::LineAndPoints,
                }
            })
            .collect(),
        log_x: false,
        log_y: false,
    };
    super::figure(crate::plot::xy_png(&plot, &png, 900, 600), &png);
    text += &format!("  figure {}\n", png.display());
    if c.json {
        let runs = profiles
            .iter()
            .map(|p| serde_json::to_value(p).unwrap_or_default())
            .collect();
        Ok(super::json_runs(runs))
    } else {
        Ok(text)
    }
}
