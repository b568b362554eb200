//! Discharge rate (thesis 4.3.1): particles leaving the silo per second,
//! binned as the thesis does (10 frames of 0.1 s added into one second),
//! averaged over the steady window.

// `!(x > 0.0)` is meant: NaN must fail these checks too.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use serde::Serialize;
use std::path::Path;

/// Particles still above the outlet (or in the box) at each sample time.
#[derive(Debug, Clone, Default, Serialize)]
pub struct CountSeries {
    pub t: Vec<f64>,
    pub remaining: Vec<f64>,
}

/// From `(time, particles remaining)` samples in time order.
impl FromIterator<(f64, f64)> for CountSeries {
    fn from_iter<I: IntoIterator<Item = (f64, f64)>>(samples: I) -> Self {
        let (t, remaining) = samples.into_iter().unzip();
        CountSeries { t, remaining }
    }
}

#[derive(Debug, Clone)]
pub struct FlowOptions {
    /// Steady window `[t0, t1]` in seconds; `None`: found from the series
    /// (see [`steady_window`]).
    pub window: Option<(f64, f64)>,
    /// Mass per particle of Table A.3 (4.188 = 4/3 π 1³: the thesis's
    /// m = ρV with the diameter taken as the radius).
    pub kg_per_particle: f64,
    /// Mass of the spheres the script creates: density 1 × π/6 × 1³.
    pub true_mass: f64,
    /// Width of one W(t) bin in seconds.
    pub bin_s: f64,
    /// The window ends when this fraction of the initial particles is left
    /// (the thesis: about 7000 of 30000).
    pub end_fraction: f64,
    /// The window starts with the first bin whose flow reaches this
    /// fraction of the running level (the median bin of the flowing part).
    pub rise_fraction: f64,
    /// A run stopped before its pile fell to `end_fraction` (a drain
    /// shorter than the thesis's): the window ends at the last sample
    /// instead of being an error.
    pub open_end: bool,
}

impl Default for FlowOptions {
    fn default() -> Self {
        FlowOptions {
            window: None,
            kg_per_particle: 4.0 / 3.0 * std::f64::consts::PI,
            true_mass: std::f64::consts::PI / 6.0,
            bin_s: 1.0,
            end_fraction: 0.23,
            rise_fraction: 0.9,
            open_end: false,
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct FlowResult {
    pub atoms_per_s: f64,
    pub kg_per_s: f64,
    /// Standard deviation of the steady bins (Table A.3's "flow deviation").
    pub sigma_kg_per_s: f64,
    pub kg_per_s_true_mass: f64,
    pub window_s: [f64; 2],
    /// Number of whole bins inside the window.
    pub bins: usize,
    /// Every bin: `[bin centre (s), mass flow (kg/s, Table A.3's mass)]`.
    pub w_t: Vec<[f64; 2]>,
}

/// Per-bin flow (particles per second) of a count series: whole bins of
/// `bin_s` starting at the first sample; a sample interval belongs to the
/// bin that holds its end. Returns `(bin start times, atoms/s)`.
pub fn binned(series: &CountSeries, bin_s: f64) -> (Vec<f64>, Vec<f64>) {
    let n = series.t.len();
    if n < 2 || bin_s <= 0.0 {
        return (Vec::new(), Vec::new());
    }
    let t_first = series.t[0];
    let span = series.t[n - 1] - t_first;
    // A tiny tolerance keeps a sample that lands on a bin edge (0.1 s frames
    // adding up to 1.0 s with rounding) in the bin it ends.
    let eps = 1e-9 * bin_s;
    // Whole bins only: a last bin the series stops inside would read low.
    let nbins = ((span + eps) / bin_s).floor().max(0.0) as usize;
    let mut counts = vec![0.0; nbins];
    for i in 1..n {
        let k = (((series.t[i] - t_first - eps) / bin_s).floor().max(0.0)) as usize;
        if k < nbins {
            counts[k] += series.remaining[i - 1] - series.remaining[i];
        }
    }
    let starts = (0..nbins).map(|k| t_first + k as f64 * bin_s).collect();
    let rates = counts.into_iter().map(|c| c / bin_s).collect();
    (starts, rates)
}

/// Bins in a row that must reach the running level for the window to start.
pub const SUSTAIN_BINS: usize = 3;

/// The steady window of a series: from the start of the first of
/// [`SUSTAIN_BINS`] bins in a row whose flow reaches `rise_fraction` of the
/// running level, to the first time at
/// which `end_fraction` of the initial particles (the first sample) is left.
/// The running level is the median of the bins that end before the pile
/// falls to `end_fraction` and reach half the 90th percentile of those with
/// any flow (so a long trickle of losses while settling does not count).
pub fn steady_window(series: &CountSeries, opts: &FlowOptions) -> Result<(f64, f64), String> {
    let n0 = *series.remaining.first().ok_or("no samples")?;
    let target = opts.end_fraction * n0;
    let t_end = series
        .t
        .iter()
        .zip(&series.remaining)
        .find(|(_, &r)| r <= target)
        .map(|(&t, _)| t)
        .or_else(|| opts.open_end.then(|| series.t.last().copied()).flatten())
        .ok_or_else(|| {
            format!(
                "the pile never falls to {:.0} % of its {n0} particles (the last sample has {}); the run may still be going: give --window T0 T1 or --to-end",
                opts.end_fraction * 100.0,
                series.remaining.last().copied().unwrap_or(0.0)
            )
        })?;
    let (starts, rates) = binned(series, opts.bin_s);
    let mut flowing: Vec<f64> = starts
        .iter()
        .zip(&rates)
        .filter(|(&s, &w)| w > 0.0 && s + opts.bin_s <= t_end)
        .map(|(_, &w)| w)
        .collect();
    if flowing.is_empty() {
        return Err("no flow before the pile runs low".into());
    }
    flowing.sort_by(|a, b| a.total_cmp(b));
    // The discharge's bins, not the trickle of particles lost while the
    // pile settles: those above half the 90th percentile.
    let p90 = flowing[(flowing.len() - 1) * 9 / 10];
    let high: Vec<f64> = flowing
        .iter()
        .copied()
        .filter(|&w| w >= 0.5 * p90)
        .collect();
    // The lower median: a silo that drains in a few bins has no plateau.
    let level = high[(high.len() - 1) / 2];
    // The first of SUSTAIN_BINS bins in a row at the level (or of all the
    // bins left before the end): losses while the pile settles (particles
    // thrown out of the box) come in bursts that do not last. Failing
    // that, the first bin at the level.
    let at_level: Vec<bool> = rates
        .iter()
        .map(|&w| w >= opts.rise_fraction * level)
        .collect();
    let before_end = starts
        .iter()
        .take_while(|&&s| s + opts.bin_s <= t_end + 1e-9 * opts.bin_s)
        .count();
    let t0 = (0..before_end)
        .find(|&k| {
            at_level[k..before_end]
                .iter()
                .take(SUSTAIN_BINS)
                .all(|&b| b)
        })
        .or_else(|| at_level.iter().position(|&b| b))
        .map(|k| starts[k])
        .ok_or("the flow never reaches its running level")?;
    if t0 >= t_end {
        return Err("the flow reaches its running level only after the pile runs low".into());
    }
    Ok((t0, t_end))
}

/// Mean flow and its spread over the steady window (thesis 4.3.1, Fig. 4.9).
pub fn steady_flow(series: &CountSeries, opts: &FlowOptions) -> Result<FlowResult, String> {
    if series.t.len() != series.remaining.len() {
        return Err("count series: t and remaining differ in length".into());
    }
    if series.t.len() < 2 {
        return Err("a flow needs at least two samples".into());
    }
    if !(opts.bin_s > 0.0) {
        return Err("the bin width must be positive".into());
    }
    let (t0, t1) = match opts.window {
        // A window given past the series' ends means its ends.
        Some((a, b)) => (a.max(series.t[0]), b.min(series.t[series.t.len() - 1])),
        None => steady_window(series, opts)?,
    };
    if !(t1 > t0) {
        return Err(format!("empty window {t0} .. {t1}"));
    }
    let (starts, rates) = binned(series, opts.bin_s);
    let eps = 1e-9 * opts.bin_s;
    let inside: Vec<f64> = starts
        .iter()
        .zip(&rates)
        .filter(|(&s, _)| s >= t0 - eps && s + opts.bin_s <= t1 + eps)
        .map(|(_, &w)| w)
        .collect();
    if inside.is_empty() {
        return Err(format!(
            "the window {t0} .. {t1} s holds no whole bin of {} s",
            opts.bin_s
        ));
    }
    let m = inside.len() as f64;
    let mean = inside.iter().sum::<f64>() / m;
    let var = if inside.len() > 1 {
        inside.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / (m - 1.0)
    } else {
        0.0
    };
    let w_t = starts
        .iter()
        .zip(&rates)
        .map(|(&s, &w)| [s + 0.5 * opts.bin_s, w * opts.kg_per_particle])
        .collect();
    Ok(FlowResult {
        atoms_per_s: mean,
        kg_per_s: mean * opts.kg_per_particle,
        sigma_kg_per_s: var.sqrt() * opts.kg_per_particle,
        kg_per_s_true_mass: mean * opts.true_mass,
        window_s: [t0, t1],
        bins: inside.len(),
        w_t,
    })
}

/// From a LAMMPS/lmpgran log.lammps: the `Step` and `Atoms` columns of every
/// thermo block (time = step × dt).
pub fn count_series_from_log(path: &Path, dt: f64) -> Result<CountSeries, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = CountSeries::default();
    let mut cols: Option<(usize, usize, usize)> = None; // step, atoms, width
    for line in text.lines() {
        let words: Vec<&str> = line.split_whitespace().collect();
        if words.first() == Some(&"Step") {
            let atoms = words.iter().position(|w| w.eq_ignore_ascii_case("Atoms"));
            cols = atoms.map(|a| (0, a, words.len()));
            continue;
        }
        let Some((s, a, width)) = cols else { continue };
        if line.starts_with("Loop time") || line.starts_with("ERROR") {
            cols = None;
            continue;
        }
        // WARNING lines and the like may interrupt a thermo block.
        if words.len() != width {
            continue;
        }
        match (words[s].parse::<f64>(), words[a].parse::<f64>()) {
            (Ok(step), Ok(atoms)) => {
                let t = step * dt;
                // A run's first row repeats the previous run's last one.
                if out.t.last() == Some(&t) {
                    *out.remaining.last_mut().expect("same length as t") = atoms;
                } else {
                    out.t.push(t);
                    out.remaining.push(atoms);
                }
            }
            _ => continue,
        }
    }
    if out.t.is_empty() {
        return Err(format!(
            "{}: no thermo block with Step and Atoms columns (thermo_style custom step atoms ...)",
            path.display()
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1000 particles, none leaving for 5 s, then 10 per second until the
    /// run stops at 20 s with 850 left: far above 23 %.
    fn cut_short() -> CountSeries {
        let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.1).collect();
        let remaining = t
            .iter()
            .map(|&t| 1000.0 - (10.0 * (t - 5.0)).max(0.0).round())
            .collect();
        CountSeries { t, remaining }
    }

    #[test]
    fn a_run_cut_short_has_a_window_only_when_asked_to_end_with_it() {
        let s = cut_short();
        let err = steady_flow(&s, &FlowOptions::default()).unwrap_err();
        assert!(err.contains("never falls to 23 %"), "{err}");
        let opts = FlowOptions {
            open_end: true,
            ..Default::default()
        };
        let f = steady_flow(&s, &opts).unwrap();
        assert_eq!(f.window_s[0], 5.0);
        assert!((f.window_s[1] - 20.0).abs() < 1e-9, "{:?}", f.window_s);
        assert!((f.atoms_per_s - 10.0).abs() < 1e-9, "{}", f.atoms_per_s);
        assert!(f.sigma_kg_per_s.abs() < 1e-9);
    }
}
