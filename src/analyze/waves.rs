//! `analyze waves`: pressure waves (thesis chapter 5). The speed spacetime
//! diagram (mean particle speed across the silo per height bin and frame,
//! Fig. 5.4); a slice at one height with its peaks (minimum prominence, as
//! MATLAB's findpeaks) gives the frequency from the mean peak spacing; the
//! lag of the cross-correlation of two slices gives the speed; λ = c/f;
//! periodograms of the slice and of the flow-rate fluctuations (Fig. 5.14).

use super::{flow, frames, Common};
use clap::Args;
use rayon::prelude::*;
use rustfft::{num_complex::Complex, FftPlanner};

/// Particles binned at a time (their bins and speeds stay in L1).
const CHUNK: usize = 512;
static ZEROS: [f64; CHUNK] = [0.0; CHUNK];

#[derive(Args, Clone, Debug)]
pub struct WavesArgs {
    #[command(flatten)]
    pub common: Common,
    /// Top of the spacetime diagram, in diameters above the outlet plane.
    #[arg(long, default_value_t = 450.0)]
    pub height: f64,
    /// Height bin of the diagram, in diameters.
    #[arg(long = "bin-height", default_value_t = 1.0)]
    pub bin_height: f64,
    /// Height of the slice, in diameters above the outlet (Fig. 5.6: 100).
    #[arg(long, default_value_t = 100.0)]
    pub slice: f64,
    /// The second slice for the speed is this many diameters higher.
    #[arg(long, default_value_t = 20.0, allow_hyphen_values = true)]
    pub gap: f64,
    /// Colour scale of the spacetime diagram LO HI (m/s; default: up to the 99.5th percentile).
    #[arg(long, num_args = 2, value_names = ["LO", "HI"], allow_hyphen_values = true)]
    pub range: Option<Vec<f64>>,
    /// Minimum peak prominence (m/s); default: the slice's standard deviation.
    #[arg(long)]
    pub prominence: Option<f64>,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Waves {
    pub run: String,
    pub frequency_hz: Option<f64>,
    /// Positive: the waves travel up the silo.
    pub speed_m_per_s: Option<f64>,
    pub wavelength_m: Option<f64>,
    pub lag_s: Option<f64>,
    pub peaks: usize,
    pub peak_times_s: Vec<f64>,
    pub prominence: f64,
    pub slice_height_d: f64,
    pub gap_d: f64,
    pub window_s: [f64; 2],
    pub frames: usize,
    /// Frequency of the largest periodogram value of the slice and of the flow rate.
    pub slice_peak_hz: Option<f64>,
    pub flow_peak_hz: Option<f64>,
}

/// Indices of the local maxima of `x` whose prominence (height above the
/// higher of the two lowest points between it and the nearest higher
/// samples on either side, or the ends) is at least `min_prominence`.
/// A plateau counts once, at its first sample.
pub fn find_peaks(x: &[f64], min_prominence: f64) -> Vec<usize> {
    let n = x.len();
    let mut out = Vec::new();
    let mut i = 1;
    while i + 1 < n {
        if x[i] > x[i - 1] {
            let mut j = i;
            while j + 1 < n && x[j + 1] == x[i] {
                j += 1;
            }
            if j + 1 < n && x[j + 1] < x[i] {
                let mut lmin = x[i];
                let mut k = i;
                while k > 0 {
                    k -= 1;
                    if x[k] > x[i] {
                        break;
                    }
                    lmin = lmin.min(x[k]);
                }
                let mut rmin = x[i];
                let mut k = j;
                while k + 1 < n {
                    k += 1;
                    if x[k] > x[i] {
                        break;
                    }
                    rmin = rmin.min(x[k]);
                }
                if x[i] - lmin.max(rmin) >= min_prominence {
                    out.push(i);
                }
            }
            i = j + 1;
        } else {
            i += 1;
        }
    }
    out
}

/// Lag of `b` behind `a` (in samples, sub-sample by a parabola through the
/// best lag and its neighbours) maximising their normalised
/// cross-correlation within ±max_lag.
pub fn xcorr_lag(a: &[f64], b: &[f64], max_lag: usize) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    let ma = a[..n].iter().sum::<f64>() / n as f64;
    let mb = b[..n].iter().sum::<f64>() / n as f64;
    let m = max_lag.min(n - 2) as isize;
    let r = |l: isize| -> f64 {
        let mut s = 0.0;
        let mut c = 0usize;
        for i in 0..n as isize {
            let j = i + l;
            if j >= 0 && j < n as isize {
                s += (a[i as usize] - ma) * (b[j as usize] - mb);
                c += 1;
            }
        }
        if c > 0 {
            s / c as f64
        } else {
            f64::NEG_INFINITY
        }
    };
    let vals: Vec<f64> = (-m..=m).map(r).collect();
    let (best, _) = vals.iter().enumerate().max_by(|x, y| x.1.total_cmp(y.1))?;
    let mut lag = best as f64 - m as f64;
    if best > 0 && best + 1 < vals.len() {
        let (y0, y1, y2) = (vals[best - 1], vals[best], vals[best + 1]);
        let den = y0 - 2.0 * y1 + y2;
        if den < 0.0 {
            lag += 0.5 * (y0 - y2) / den;
        }
    }
    Some(lag)
}

/// One-sided periodogram (power spectral density) of `x` sampled every
/// `dt`, its mean removed: `(frequencies, psd)` without the zero frequency.
pub fn periodogram(x: &[f64], dt: f64) -> (Vec<f64>, Vec<f64>) {
    let n = x.len();
    if n < 4 {
        return (Vec::new(), Vec::new());
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v - mean, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let (mut f, mut p) = (Vec::new(), Vec::new());
    for k in 1..=n / 2 {
        let both = if 2 * k == n { 1.0 } else { 2.0 };
        f.push(k as f64 / (n as f64 * dt));
        p.push(both * buf[k].norm_sqr() * dt / n as f64);
    }
    (f, p)
}

/// The height bins of the spacetime diagram: `count` bins of `height`
/// from the outlet plane up, across the silo. `height` must be positive
/// and finite (else a height over it may be NaN, which is not counted).
pub struct Bins {
    pub outlet_z: f64,
    pub height: f64,
    pub count: usize,
    pub silo_y: (f64, f64),
}

/// How a frame's speeds are summed into their bins; every way sums each
/// bin's particles in particle order, bit for bit the plain `sum[k] += v`.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Summing {
    /// One running bin at a time.
    OneRun,
    /// Particles split by bin parity (AVX-512 compress), two running bins
    /// side by side.
    #[cfg(target_arch = "x86_64")]
    ByParity,
}

impl Summing {
    fn best() -> Summing {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Summing::ByParity;
        }
        Summing::OneRun
    }
}

/// The run of particles of one bin being summed, in registers: its bin
/// (slot nb before the first), sum and count.
#[derive(Clone, Copy)]
struct Run {
    bin: usize,
    acc: f64,
    cnt: u32,
}

impl Run {
    /// Adds a particle of bin `k` (any bin when not `counted`) of speed
    /// `v`, without a branch: particles come in runs of one height bin
    /// (LAMMPS sorts atoms in space), a third of them starting a new run.
    /// `sum` and `n` are nb + 1 long, `self.bin` and `k` below that.
    #[inline(always)]
    unsafe fn add(&mut self, k: usize, counted: bool, v: f64, sum: &mut [f64], n: &mut [u32]) {
        use std::hint::select_unpredictable as pick;
        let nb = sum.len() - 1;
        let k = pick(counted, k, self.bin);
        let new = k != self.bin;
        // A run ends: its sums go back (else into slot nb).
        let to = pick(new, self.bin, nb);
        // SAFETY: the caller's: to and k index sum and n.
        let (s0, n0) = unsafe {
            *sum.get_unchecked_mut(to) = self.acc;
            *n.get_unchecked_mut(to) = self.cnt;
            (*sum.get_unchecked(k), *n.get_unchecked(k))
        };
        self.bin = k;
        // Speeds are >= 0 (or NaN): acc + 0 is acc.
        self.acc = pick(new, s0, self.acc) + pick(counted, v, 0.0);
        self.cnt = pick(new, n0, self.cnt) + counted as u32;
    }

    fn end(&self, sum: &mut [f64], n: &mut [u32]) {
        sum[self.bin] = self.acc;
        n[self.bin] = self.cnt;
    }
}

impl Bins {
    /// Mean speed per bin (NaN where none is counted; vx absent counts as
    /// 0), summed in particle order, and the number of particles at or
    /// above the outlet plane.
    pub fn mean_speeds(
        &self,
        y: &[f64],
        z: &[f64],
        vy: &[f64],
        vz: &[f64],
        vx: Option<&[f64]>,
    ) -> (Vec<f32>, usize) {
        let (sum, n, rem) = self.sums(y, z, vy, vz, vx, Summing::best());
        let speed = sum
            .iter()
            .zip(&n)
            .map(|(s, &n)| {
                if n > 0 {
                    (s / n as f64) as f32
                } else {
                    f32::NAN
                }
            })
            .collect::<Vec<f32>>();
        (speed, rem)
    }

    /// Per bin the sum of the speeds in particle order and their count,
    /// and the particles at or above the outlet plane.
    fn sums(
        &self,
        y: &[f64],
        z: &[f64],
        vy: &[f64],
        vz: &[f64],
        vx: Option<&[f64]>,
        how: Summing,
    ) -> (Vec<f64>, Vec<u32>, usize) {
        let (nb, bh, (ylo, yhi)) = (self.count, self.height, self.silo_y);
        let m = y.len().min(z.len()).min(vy.len()).min(vz.len());
        // A vx shorter than the other columns (absent: empty) counts as 0.
        let vx = vx.filter(|v| v.len() >= m);
        // Slot nb: the running bin before the first counted particle.
        let mut sum = vec![0.0f64; nb + 1];
        let mut n = vec![0u32; nb + 1];
        // Heights in bins below this convert to i32 exactly.
        let nbf = (nb as f64).min(i32::MAX as f64);
        // A power of two's reciprocal is exact, and a product by it is the
        // quotient: no division a particle (as for the default 1 d bins).
        let inv = (bh.is_normal() && bh.to_bits() & ((1u64 << 52) - 1) == 0).then(|| 1.0 / bh);
        let mut rem = 0usize;
        let mut runs = [Run {
            bin: nb,
            acc: 0.0,
            cnt: 0,
        }; 2];
        let (mut bins, mut speeds) = ([-1i32; CHUNK], [0f64; CHUNK]);
        #[cfg(target_arch = "x86_64")]
        let mut lists = by_parity::Lists::new();
        for c0 in (0..m).step_by(CHUNK) {
            let c1 = (c0 + CHUNK).min(m);
            let vxs = vx.map_or(&ZEROS[..c1 - c0], |v| &v[c0..c1]);
            // Each particle's height in bins (-1: not counted) and speed, a
            // chunk at a time in a vector loop that stays in L1.
            let cols = (&y[c0..c1], &z[c0..c1], &vy[c0..c1], &vz[c0..c1], vxs);
            let bounds = (self.outlet_z, ylo, yhi, nbf);
            rem += match inv {
                Some(inv) => heights::<true>(&mut bins, &mut speeds, cols, bounds, inv),
                None => heights::<false>(&mut bins, &mut speeds, cols, bounds, bh),
            };
            let len = c1 - c0;
            match how {
                Summing::OneRun => {
                    for (&k, &v) in bins[..len].iter().zip(&speeds) {
                        // SAFETY: bins are -1 or below nbf <= nb.
                        unsafe { runs[0].add(k as usize, k >= 0, v, &mut sum, &mut n) };
                    }
                }
                #[cfg(target_arch = "x86_64")]
                Summing::ByParity => {
                    // The last chunk's tail is not counted.
                    bins[len..].fill(-1);
                    // SAFETY: Summing::best() found AVX-512 F; bins are -1
                    // or below nbf <= nb.
                    unsafe { lists.sum(&bins, &speeds, &mut runs, &mut sum, &mut n) };
                }
            }
        }
        // Bins of either parity: the runs end in distinct bins (or slot nb).
        for r in &runs {
            r.end(&mut sum, &mut n);
        }
        sum.truncate(nb);
        n.truncate(nb);
        (sum, n, rem)
    }
}

/// The columns of a chunk: y, z, vy, vz, vx (zeros when absent).
type Chunk<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64], &'a [f64]);

/// Each particle's height in bins (-1: not counted) and speed, of a chunk
/// whose particles are `bounds` = (outlet z, silo y low and high, bins);
/// a height in bins is `h * by` for a power-of-two bin height (`by` its
/// reciprocal: `EXACT`), else `h / by`. Returns the particles at or above
/// the outlet.
#[inline(always)]
fn heights<const EXACT: bool>(
    bins: &mut [i32; CHUNK],
    speeds: &mut [f64; CHUNK],
    (y, z, vy, vz, vx): Chunk,
    (outlet_z, ylo, yhi, nbf): (f64, f64, f64, f64),
    by: f64,
) -> usize {
    let mut rem = 0usize;
    for (((b, sp), (&y, &z)), ((&vy, &vz), &vx)) in bins
        .iter_mut()
        .zip(speeds.iter_mut())
        .zip(y.iter().zip(z))
        .zip(vy.iter().zip(vz).zip(vx))
    {
        let h = z - outlet_z;
        let q = if EXACT { h * by } else { h / by };
        rem += (h >= 0.0) as usize;
        // `&`, not `&&`: no branch, no masked loads.
        let inside = (h >= 0.0) & (y >= ylo) & (y < yhi) & (q < nbf);
        let q = if inside { q } else { -1.0 };
        // SAFETY: q is -1 or in [0, nbf), nbf <= i32::MAX: a vector
        // conversion without the saturating one's checks.
        *b = unsafe { q.to_int_unchecked::<i32>() };
        // vx absent: 0 + vy² + vz² is vy² + vz² exactly.
        *sp = (vx * vx + vy * vy + vz * vz).sqrt();
    }
    rem
}

/// A chunk's counted particles split by the parity of their bin, then
/// summed by two runs side by side, one per parity: each bin still gets
/// its particles in order, and neighbouring bins, which alternate often
/// (a run coming back to the bin it left), no longer wait for each other.
/// Reading and binning a frame took 12.1 ns a line instead of 12.5, the
/// binning 0.9 ns instead of 1.3 (benches/scan.rs, alternating runs).
#[cfg(target_arch = "x86_64")]
mod by_parity {
    use super::{Run, CHUNK};
    use std::arch::x86_64::*;

    /// A chunk's bins and speeds by parity, made once a frame (not zeroed
    /// again for every chunk). A full vector is stored at each list's
    /// end: 16 slots to spare.
    pub struct Lists {
        ks: [[i32; CHUNK + 16]; 2],
        vs: [[f64; CHUNK + 16]; 2],
    }

    impl Lists {
        pub fn new() -> Lists {
            Lists {
                ks: [[0; CHUNK + 16]; 2],
                vs: [[0.0; CHUNK + 16]; 2],
            }
        }

        #[target_feature(enable = "avx512f,popcnt")]
        pub unsafe fn sum(
            &mut self,
            bins: &[i32; CHUNK],
            speeds: &[f64; CHUNK],
            runs: &mut [Run; 2],
            sum: &mut [f64],
            n: &mut [u32],
        ) {
            let (ks, vs) = (&mut self.ks, &mut self.vs);
            let mut len = [0usize; 2];
            let (zero, one) = (_mm512_setzero_si512(), _mm512_set1_epi32(1));
            for i in (0..CHUNK).step_by(16) {
                let k = _mm512_loadu_si512(bins.as_ptr().add(i) as *const _);
                let v = [
                    _mm512_loadu_pd(speeds.as_ptr().add(i)),
                    _mm512_loadu_pd(speeds.as_ptr().add(i + 8)),
                ];
                let counted = _mm512_cmpge_epi32_mask(k, zero);
                let odd = _mm512_test_epi32_mask(k, one);
                for (p, mask) in [counted & !odd, counted & odd].into_iter().enumerate() {
                    let at = len[p];
                    _mm512_storeu_si512(
                        ks[p].as_mut_ptr().add(at) as *mut _,
                        _mm512_maskz_compress_epi32(mask, k),
                    );
                    let (lo, hi) = (mask as u8, (mask >> 8) as u8);
                    let vp = vs[p].as_mut_ptr().add(at);
                    _mm512_storeu_pd(vp, _mm512_maskz_compress_pd(lo, v[0]));
                    _mm512_storeu_pd(
                        vp.add(lo.count_ones() as usize),
                        _mm512_maskz_compress_pd(hi, v[1]),
                    );
                    len[p] = at + mask.count_ones() as usize;
                }
            }
            let [even, odd] = runs;
            let both = len[0].min(len[1]);
            for j in 0..both {
                even.add(ks[0][j] as usize, true, vs[0][j], sum, n);
                odd.add(ks[1][j] as usize, true, vs[1][j], sum, n);
            }
            for j in both..len[0] {
                even.add(ks[0][j] as usize, true, vs[0][j], sum, n);
            }
            for j in both..len[1] {
                odd.add(ks[1][j] as usize, true, vs[1][j], sum, n);
            }
        }
    }
}

struct PerFrame {
    t: f64,
    remaining: f64,
    speed: Vec<f32>,
}

/// The 99.5th percentile of the diagram's finite speeds, None without any.
fn top_speed(shown: &[&PerFrame]) -> Option<f64> {
    let mut finite: Vec<f32> = shown
        .iter()
        .flat_map(|p| p.speed.iter().copied())
        .filter(|v| v.is_finite())
        .collect();
    if finite.is_empty() {
        return None;
    }
    let k = ((finite.len() - 1) as f64 * 0.995) as usize;
    let (_, v, _) = finite.select_nth_unstable_by(k, |x, y| x.total_cmp(y));
    Some(*v as f64)
}

pub fn run(a: &WavesArgs) -> Result<String, String> {
    let c = &a.common;
    c.check()?;
    if !(a.height > 0.0
        && a.bin_height > 0.0
        && a.slice >= 0.0
        && a.slice < a.height
        && a.slice + a.gap < a.height
        && a.gap != 0.0)
    {
        return Err("--height, --bin-height must be positive, --slice and --slice + --gap below --height, --gap not 0".into());
    }
    if let Some(r) = &a.range {
        if r[1] <= r[0] {
            return Err("--range: LO must be below HI".into());
        }
    }
    let out = c.out_dir()?;
    let mut text = String::new();
    let mut runs = Vec::new();
    for path in &c.dumps {
        let s = c.scene(path);
        let nb = super::bin_count(a.height, a.bin_height, "--height / --bin-height")?;
        let bh = a.bin_height * s.d;
        if !(bh > 0.0 && bh.is_finite()) {
            return Err(format!(
                "--bin-height {:?} times --d {:?} is not a length the bins can have ({bh:?})",
                a.bin_height, s.d
            ));
        }
        let bins = Bins {
            outlet_z: s.outlet_z,
            height: bh,
            count: nb,
            silo_y: s.silo_y,
        };
        let mut per: Vec<PerFrame> = Vec::new();
        frames::for_each_frame(
            path,
            "waves",
            &frames::Wanted {
                required: &["y", "z", "vy", "vz"],
                optional: &["vx"],
                ..Default::default()
            },
            |f| {
                let (y, z, vy, vz, vx) =
                    (&f.cols[0], &f.cols[1], &f.cols[2], &f.cols[3], &f.cols[4]);
                // An absent vx column is empty: mean_speeds leaves it out.
                let (speed, rem) = bins.mean_speeds(y, z, vy, vz, Some(vx));
                PerFrame {
                    t: f.step as f64 * s.dt,
                    remaining: rem as f64,
                    speed,
                }
            },
            |p| per.push(p),
        )?;
        let series: flow::CountSeries = per.iter().map(|p| (p.t, p.remaining)).collect();
        let (t0, t1) = super::window_or_all(&series, &c.flow_options(), &s.name);
        let nf = per.len();
        let dtf = if nf > 1 {
            (per[nf - 1].t - per[0].t) / (nf - 1) as f64
        } else {
            s.dt
        };
        // Spacetime diagram over the window, heights up the rows; speeds
        // above --range's HI (default: the 99.5th percentile) are drawn at
        // HI, so the few particles thrown about do not wash the waves out.
        let shown: Vec<&PerFrame> = per.iter().filter(|p| p.t >= t0 && p.t <= t1).collect();
        let shown = if shown.len() >= 2 {
            shown
        } else {
            per.iter().collect()
        };
        // The diagram's cells, heights up the rows, beside the colour
        // scale's top (each a pass over every cell: 2 to 3 % of the run).
        let (nx, percentile) = (shown.len(), a.range.is_none());
        let (mut cells, top) = rayon::join(
            || {
                let mut cells = vec![0.0f64; nb * nx];
                cells.par_chunks_mut(nx).enumerate().for_each(|(j, row)| {
                    for (c, p) in row.iter_mut().zip(&shown) {
                        *c = p.speed[j] as f64;
                    }
                });
                cells
            },
            || percentile.then(|| top_speed(&shown)).flatten(),
        );
        let (lo, hi) = match (&a.range, top) {
            (Some(r), _) => (r[0], r[1]),
            (None, Some(v)) => (f64::NEG_INFINITY, v),
            (None, None) => (f64::NEG_INFINITY, f64::INFINITY),
        };
        cells.par_iter_mut().for_each(|v| {
            if v.is_finite() {
                *v = v.clamp(lo, hi);
            }
        });
        let grid = crate::plot::Grid {
            title: format!("{}: mean speed", s.name),
            x_label: "time (s)".into(),
            y_label: "height above the outlet (d)".into(),
            colour_label: "speed (m/s)".into(),
            x_range: (shown[0].t, shown[nx - 1].t),
            y_range: (0.0, a.height),
            nx,
            ny: nb,
            values: cells,
        };
        let st_png = out.join(format!("waves_spacetime_{}.png", s.name));
        // Slices over the window, while both heights are inside the pile.
        let k1 = ((a.slice / a.bin_height) as usize).min(nb - 1);
        let k2 = (((a.slice + a.gap) / a.bin_height) as usize).min(nb - 1);
        let in_win: Vec<&PerFrame> = per
            .iter()
            .filter(|p| p.t >= t0 && p.t <= t1)
            .take_while(|p| p.speed[k1].is_finite() && p.speed[k2].is_finite())
            .collect();
        let ts: Vec<f64> = in_win.iter().map(|p| p.t).collect();
        let s1: Vec<f64> = in_win.iter().map(|p| p.speed[k1] as f64).collect();
        let s2: Vec<f64> = in_win.iter().map(|p| p.speed[k2] as f64).collect();
        if s1.len() < 4 {
            super::figure(crate::plot::heatmap_png(&grid, &st_png, 1000, 600), &st_png);
            return Err(format!(
                "{}: fewer than 4 frames in t = {t0} .. {t1} s with particles at {} and {} d above the outlet",
                path.display(),
                a.slice,
                a.slice + a.gap
            ));
        }
        let m = s1.len() as f64;
        let mean = s1.iter().sum::<f64>() / m;
        let sd = (s1.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / m).sqrt();
        let prom = a.prominence.unwrap_or(sd);
        let pk = find_peaks(&s1, prom);
        let peak_t: Vec<f64> = pk.iter().map(|&i| ts[i]).collect();
        let freq = if peak_t.len() >= 2 {
            Some((peak_t.len() - 1) as f64 / (peak_t[peak_t.len() - 1] - peak_t[0]))
        } else {
            None
        };
        // Search lags within half a period so the next wave is not taken.
        let max_lag = match freq {
            Some(f) => ((0.5 / (f * dtf)).floor() as usize).max(1),
            None => s1.len() / 4,
        };
        let lag = xcorr_lag(&s1, &s2, max_lag).map(|l| l * dtf);
        let speed = lag
            .filter(|l| l.abs() > 1e-9 * dtf)
            .map(|l| a.gap * s.d / l);
        if let Some(l) = lag.filter(|l| l.abs() < 0.5 * dtf && l.abs() > 1e-9 * dtf) {
            eprintln!(
                "WARNING: {}: the waves cross the {} d gap in {:.3} s, under half a frame ({} s): the speed rests on interpolation; a larger --gap (below half a wavelength) measures it",
                s.name, a.gap, l.abs(), dtf
            );
        }
        if lag.is_some() && speed.is_none() {
            eprintln!("WARNING: {}: the two slices peak in the same frame: the waves cross {} d in less than a frame; try a larger --gap", s.name, a.gap);
        }
        let wavelength = match (speed, freq) {
            (Some(c), Some(f)) => Some(c.abs() / f),
            _ => None,
        };
        // Periodograms of the slice and of the flow-rate fluctuations.
        let (fs, ps) = periodogram(&s1, dtf);
        let q: Vec<f64> = in_win
            .windows(2)
            .map(|w| (w[0].remaining - w[1].remaining) / (w[1].t - w[0].t))
            .collect();
        let (fq, pq) = periodogram(&q, dtf);
        let argmax = |f: &[f64], p: &[f64]| {
            p.iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, _)| f[i])
        };
        let norm = |p: &[f64]| {
            let mx = p.iter().cloned().fold(0.0, f64::max);
            p.iter()
                .map(|v| (v / mx.max(1e-300)).max(1e-12))
                .collect::<Vec<_>>()
        };
        let slice_png = out.join(format!("waves_slice_{}.png", s.name));
        let slice_plot = crate::plot::XYPlot {
            title: format!("{}: speed at {} d, {} peaks", s.name, a.slice, pk.len()),
            x_label: "time (s)".into(),
            y_label: "mean speed (m/s)".into(),
            series: vec![
                crate::plot::Series {
                    label: format!("{} d", a.slice),
                    x: ts.clone(),
                    y: s1.clone(),
                    yerr: None,
                    style: crate::plot::SeriesStyle::Line,
                },
                crate::plot::Series {
                    label: "peaks".into(),
                    x: peak_t.clone(),
                    y: pk.iter().map(|&i| s1[i]).collect(),
                    yerr: None,
                    style: crate::plot::SeriesStyle::Points,
                },
            ],
            log_x: false,
            log_y: false,
        };
        let psd_png = out.join(format!("waves_periodogram_{}.png", s.name));
        let psd_plot = crate::plot::XYPlot {
            title: format!("{}: periodograms", s.name),
            x_label: "frequency (Hz)".into(),
            y_label: "PSD / its maximum".into(),
            series: vec![
                crate::plot::Series {
                    label: "speed slice".into(),
                    x: fs.clone(),
                    y: norm(&ps),
                    yerr: None,
                    style: crate::plot::SeriesStyle::Line,
                },
                crate::plot::Series {
                    label: "flow rate".into(),
                    x: fq.clone(),
                    y: norm(&pq),
                    yerr: None,
                    style: crate::plot::SeriesStyle::Line,
                },
            ],
            log_x: false,
            log_y: true,
        };
        // The diagram takes as long to draw as the other two together.
        let (st, (slice, psd)) = rayon::join(
            || crate::plot::heatmap_png(&grid, &st_png, 1000, 600),
            || {
                rayon::join(
                    || crate::plot::xy_png(&slice_plot, &slice_png, 1000, 450),
                    || crate::plot::xy_png(&psd_plot, &psd_png, 900, 500),
                )
            },
        );
        super::figure(st, &st_png);
        super::figure(slice, &slice_png);
        super::figure(psd, &psd_png);
        let w = Waves {
            run: s.name.clone(),
            frequency_hz: freq,
            speed_m_per_s: speed,
            wavelength_m: wavelength,
            lag_s: lag,
            peaks: pk.len(),
            peak_times_s: peak_t,
            prominence: prom,
            slice_height_d: a.slice,
            gap_d: a.gap,
            window_s: [ts[0], ts[ts.len() - 1]],
            frames: ts.len(),
            slice_peak_hz: argmax(&fs, &ps),
            flow_peak_hz: argmax(&fq, &pq),
        };
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
        text += &format!(
            "{}: f = {} Hz ({} peaks of prominence >= {:.4} m/s at {} d), c = {} m/s (lag {} s over {} d), lambda = {} m; t = {:.1} .. {:.1} s\n  figures {} {} {}\n",
            w.run,
            opt(w.frequency_hz),
            w.peaks,
            w.prominence,
            a.slice,
            opt(w.speed_m_per_s),
            opt(w.lag_s),
            a.gap,
            opt(w.wavelength_m),
            w.window_s[0],
            w.window_s[1],
            st_png.display(),
            slice_png.display(),
            psd_png.display()
        );
        runs.push(serde_json::to_value(&w).unwrap_or_default());
    }
    Ok(if c.json { super::json_runs(runs) } else { text })
}

#[cfg(test)]
mod tests {
    use super::{Bins, Summing};

    /// The bins as plainly as they can be written: `sum[k] += speed`; the
    /// means, and the sums and counts.
    #[allow(clippy::type_complexity)]
    fn plain(
        b: &Bins,
        c: &[Vec<f64>; 5],
        with_vx: bool,
    ) -> ((Vec<f32>, usize), (Vec<f64>, Vec<u32>)) {
        let (mut sum, mut n, mut rem) = (vec![0.0f64; b.count], vec![0u32; b.count], 0);
        for i in 0..c[0].len() {
            let (y, h) = (c[0][i], c[1][i] - b.outlet_z);
            let vx = if with_vx { c[4][i] } else { 0.0 };
            let speed = (vx * vx + c[2][i] * c[2][i] + c[3][i] * c[3][i]).sqrt();
            rem += (h >= 0.0) as usize;
            if h >= 0.0 && y >= b.silo_y.0 && y < b.silo_y.1 {
                let k = (h / b.height) as usize;
                if k < b.count {
                    sum[k] += speed;
                    n[k] += 1;
                }
            }
        }
        let mean = sum
            .iter()
            .zip(&n)
            .map(|(s, &n)| {
                if n > 0 {
                    (s / n as f64) as f32
                } else {
                    f32::NAN
                }
            })
            .collect();
        ((mean, rem), (sum, n))
    }

    #[test]
    fn mean_speeds_are_the_plain_sums_bit_for_bit() {
        let mut r = 99u64;
        let mut next = || {
            r = r
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (r >> 11) as f64 / (1u64 << 53) as f64
        };
        let here = Summing::best();
        if here == Summing::OneRun {
            eprintln!("WARNING: no AVX-512 here: the bins are summed one run at a time only");
        }
        // Powers of two (a product in place of the division) and not.
        for (m, height) in [0, 1, 15, 16, 17, 511, 512, 513, 3001, 20000]
            .into_iter()
            .flat_map(|m| [(m, 0.7), (m, 1.0), (m, 0.5), (m, 0.3), (m, 4.0)])
        {
            let b = Bins {
                outlet_z: -20.0,
                height,
                count: 60,
                silo_y: (10.0, 73.3),
            };
            let mut c: [Vec<f64>; 5] = Default::default();
            let mut z = 0.0;
            for i in 0..m {
                // Runs of nearby heights, some below the outlet or above
                // the top, some beside the silo, a few NaN; in the largest
                // frame, stretches where two or three neighbouring bins
                // alternate particle by particle.
                if next() < 0.3 {
                    z = -25.0 + 75.0 * next();
                }
                let alternating = m == 20000 && (i / 1000) % 2 == 1;
                // Heights on the bins' edges and a float either side: where
                // a product by the reciprocal would not be the quotient.
                let edge = (-20.0 + (i / 3) as f64 * height).to_bits() + i as u64 % 3;
                let zi = if m == 3001 && i < 300 {
                    f64::from_bits(edge - 1)
                } else if alternating {
                    5.0 + 0.7 * (i % (2 + i / 2000 % 2)) as f64 + 0.3 * next()
                } else {
                    z + 0.01 * next()
                };
                let y = if next() < 0.1 {
                    80.0 * next()
                } else {
                    10.0 + 63.3 * next()
                };
                let nan = i % 97 == 5;
                c[0].push(if nan && i % 2 == 0 { f64::NAN } else { y });
                c[1].push(if nan && i % 2 == 1 { f64::NAN } else { zi });
                c[2].push(next() - 0.5);
                c[3].push(if i % 211 == 7 {
                    f64::NAN
                } else {
                    -3.0 * next()
                });
                c[4].push(0.1 * next());
            }
            for with_vx in [false, true] {
                let vx = with_vx.then_some(&c[4][..]);
                let ((want, want_rem), (want_sum, want_n)) = plain(&b, &c, with_vx);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                for how in [Summing::OneRun, here] {
                    let (sum, n, rem) = b.sums(&c[0], &c[1], &c[2], &c[3], vx, how);
                    assert_eq!(rem, want_rem, "m = {m}, {how:?}");
                    assert_eq!(n, want_n, "m = {m}, vx {with_vx}, {how:?}");
                    assert_eq!(
                        bits(&sum),
                        bits(&want_sum),
                        "m = {m}, vx {with_vx}, {how:?}"
                    );
                }
                let (got, rem) = b.mean_speeds(&c[0], &c[1], &c[2], &c[3], vx);
                assert_eq!(rem, want_rem, "m = {m}");
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "m = {m}, vx {with_vx}");
                if m == 3001 && height == 0.7 {
                    assert!(got.iter().filter(|v| v.is_finite()).count() > 40);
                    assert!(got.iter().any(|v| v.is_nan()));
                }
            }
        }
    }
}
