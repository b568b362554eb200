//! `analyze render`: a frame as a pseudo-image (Figs. 2.5, 5.1): every
//! sphere a disc in the y-z plane coloured by a column, with a colour bar;
//! `--every N` writes a PNG sequence.

use super::{frames, Common};
use clap::Args;

#[derive(Args, Clone, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub common: Common,
    /// Column that colours the discs.
    #[arg(long, default_value = "vz")]
    pub column: String,
    /// Frame index (from 0); default: the last frame.
    #[arg(long)]
    pub frame: Option<usize>,
    /// The first frame at or after this time (s).
    #[arg(long)]
    pub time: Option<f64>,
    /// Every N-th frame (from frame 0) as a sequence.
    #[arg(long)]
    pub every: Option<usize>,
    /// Colour scale LO HI (default: the frame's 1st to 99th percentile).
    #[arg(long, num_args = 2, value_names = ["LO", "HI"], allow_hyphen_values = true)]
    pub range: Option<Vec<f64>>,
    /// Image width in pixels.
    #[arg(long, default_value_t = 500)]
    pub width: u32,
}

struct Picked {
    index: usize,
    t: f64,
    centres: Vec<(f64, f64)>,
    radii: Vec<f64>,
    values: Vec<f64>,
}

/// The `q` quantile of `v` (reordered); NaN when empty.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let k = ((v.len() - 1) as f64 * q).round() as usize;
    let (_, x, _) = v.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    *x
}

pub fn run(a: &RenderArgs) -> Result<String, String> {
    let c = &a.common;
    c.check()?;
    if a.every == Some(0) || a.width < 16 {
        return Err("--every must be at least 1 and --width at least 16".into());
    }
    if let Some(r) = &a.range {
        if r[1] <= r[0] {
            return Err("--range: LO must be below HI".into());
        }
    }
    let out = c.out_dir()?;
    let mut text = String::new();
    let mut written = Vec::new();
    for path in &c.dumps {
        let s = c.scene(path);
        let col = a.column.as_str();
        // y and z are read anyway: colour by them without a second slot.
        let (required, vslot): (Vec<&str>, usize) = match col {
            "y" => (vec!["y", "z"], 0),
            "z" => (vec!["y", "z"], 1),
            _ => (vec!["y", "z", col], 2),
        };
        // Frames are parsed in parallel, before their index is known: the
        // time is checked there, the index in file order.
        let by_time = |t: f64| match (a.every, a.frame, a.time) {
            (None, None, Some(t0)) => t >= t0 - 1e-9 * s.dt,
            _ => true,
        };
        let by_index = |index: usize| match (a.every, a.frame) {
            (Some(n), _) => index.is_multiple_of(n),
            (None, Some(k)) => index == k,
            _ => true,
        };
        let mut index = 0usize;
        let mut last: Option<Picked> = None;
        let mut err: Option<String> = None;
        let mut n_written = 0usize;
        let draw = |p: &Picked| -> Result<std::path::PathBuf, String> {
            let png = if a.every.is_some() {
                out.join(format!("render_{}_{:05}.png", s.name, p.index))
            } else {
                out.join(format!("render_{}.png", s.name))
            };
            // The pile's top and the colour scale leave out the few
            // particles thrown far from the rest.
            let mut zs: Vec<f64> = p.centres.iter().map(|c| c.1).collect();
            let top = quantile(&mut zs, 0.9995).max(s.outlet_z + 10.0 * s.d) + 2.0 * s.d;
            let mut vs: Vec<f64> = p.values.iter().copied().filter(|v| v.is_finite()).collect();
            let auto = (quantile(&mut vs, 0.01), quantile(&mut vs, 0.99));
            let auto = if auto.1 > auto.0 { Some(auto) } else { None };
            let discs = crate::plot::Discs {
                title: format!("{} t = {:.1} s: {}", s.name, p.t, a.column),
                colour_label: a.column.clone(),
                centres: p.centres.clone(),
                radii: p.radii.clone(),
                values: p.values.clone(),
                x_range: (s.silo_y.0 - s.d, s.silo_y.1 + s.d),
                y_range: (s.outlet_z - 10.0 * s.d, top),
                colour_range: a.range.as_ref().map(|r| (r[0], r[1])).or(auto),
            };
            crate::plot::discs_png(&discs, &png, a.width)?;
            Ok(png)
        };
        frames::for_each_frame_while(
            path,
            "render",
            &frames::Wanted {
                required: &required,
                optional: &["radius", "diameter"],
                ..Default::default()
            },
            |f| {
                let t = f.step as f64 * s.dt;
                if !by_time(t) {
                    return None;
                }
                let (y, z) = (&f.cols[0], &f.cols[1]);
                let nreq = required.len();
                let radii = if !f.cols[nreq].is_empty() {
                    f.cols[nreq].clone()
                } else if !f.cols[nreq + 1].is_empty() {
                    f.cols[nreq + 1].iter().map(|d| 0.5 * d).collect()
                } else {
                    vec![0.5 * s.d; y.len()]
                };
                Some(Picked {
                    index: 0,
                    t,
                    centres: y.iter().copied().zip(z.iter().copied()).collect(),
                    radii,
                    values: f.cols[vslot].clone(),
                })
            },
            |p| {
                index += 1;
                let Some(mut p) = p else { return true };
                if !by_index(index - 1) {
                    return true;
                }
                p.index = index - 1;
                if a.every.is_some() {
                    match draw(&p) {
                        Ok(png) => {
                            n_written += 1;
                            written.push(png.display().to_string());
                            true
                        }
                        Err(e) => {
                            err = Some(e);
                            false
                        }
                    }
                } else {
                    // --frame and --time take the first match; default the last.
                    last = Some(p);
                    a.frame.is_none() && a.time.is_none()
                }
            },
        )?;
        if let Some(e) = err {
            return Err(e);
        }
        if a.every.is_none() {
            let p =
                last.ok_or_else(|| format!("{}: no frame matches --frame/--time", path.display()))?;
            let png = draw(&p)?;
            n_written += 1;
            written.push(png.display().to_string());
        }
        text += &format!(
            "{}: {} picture(s) in {}\n",
            s.name,
            n_written,
            out.display()
        );
    }
    if c.json {
        Ok(
            serde_json::to_string_pretty(&serde_json::json!({ "figures": written }))
                .unwrap_or_default()
                + "\n",
        )
    } else {
        Ok(text)
    }
}
