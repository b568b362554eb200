//! Building the half list, as LAMMPS's `npair half/size/bin/newtoff` finds
//! it (with `newton on`, each pair once): owned atoms and their periodic
//! images binned on a cell grid, each atom's neighbors found in the cells
//! around it and put in LAMMPS's order.

use super::bins::LammpsBins;
use super::{code_of, shift_of, sized, PairList, PriorHistory};
use crate::engine::atoms::Atoms;
use crate::engine::domain::Domain;
use rayon::prelude::*;

/// One chunk's neighbors, (j, image shift) flat, and its per-atom counts.
type ChunkNeighbors = (Vec<(u32, u8, [f64; 3])>, Vec<u32>);

/// The binned points in cell order, one array per field: position, the
/// radius of the atom, its index in the point list (`q`), the atom
/// (`k`), the image code and the LAMMPS bin.
pub(super) struct CellPoints {
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) r: Vec<f64>,
    pub(super) q: Vec<u32>,
    pub(super) k: Vec<u32>,
    pub(super) code: Vec<u8>,
    pub(super) bin: Vec<[i64; 3]>,
}

/// The atom a search is for: its position, radius and index, and the
/// list's skin and newton setting.
pub(super) struct Probe {
    pub(super) x: [f64; 3],
    pub(super) r: f64,
    pub(super) i: usize,
    pub(super) skin: f64,
    pub(super) newton: bool,
}

impl CellPoints {
    /// Append to `out` the places in the runs `a..b` of the points that
    /// are `p`'s neighbors: within `radi + radj + skin`, and listed from
    /// this side (owned atoms after i; images, with newton off every one, a
    /// ghost atom in LAMMPS, whose index follows all owned ones, so the pair
    /// is listed from both sides; with newton on once, from the lower index).
    /// With AVX-512 eight points at a time, else one at a time: the same.
    pub(super) fn scan(&self, runs: &[(usize, usize)], p: &Probe, out: &mut Vec<u64>) {
        #[cfg(target_arch = "x86_64")]
        if crate::engine::avx512() {
            // SAFETY: the CPU has the features the function is built for.
            unsafe { self.scan_avx512(runs, p, out) };
            return;
        }
        for &run in runs {
            self.scan_scalar(run, p, out);
        }
    }

    pub(super) fn scan_scalar(&self, (a, b): (usize, usize), p: &Probe, out: &mut Vec<u64>) {
        // Branch-free: every point is written to the next slot, only
        // neighbors advance the count (whether a point is one follows no
        // pattern).
        let mut m = out.len();
        out.resize(m + (b - a), 0);
        let (px, py, pz) = (&self.x[a..b], &self.y[a..b], &self.z[a..b]);
        let (pr, pk, pc) = (&self.r[a..b], &self.k[a..b], &self.code[a..b]);
        let (xi, i) = (p.x, p.i);
        for s in 0..b - a {
            let (k, code) = (pk[s] as usize, pc[s]);
            let skip = (code == 13 || p.newton) && (k < i || (k == i && code <= 13));
            let delx = xi[0] - px[s];
            let dely = xi[1] - py[s];
            let delz = xi[2] - pz[s];
            let rsq = delx * delx + dely * dely + delz * delz;
            let radsum = p.r + pr[s];
            let cutsq = (radsum + p.skin) * (radsum + p.skin);
            out[m] = (a + s) as u64;
            m += (!skip && rsq <= cutsq) as usize;
        }
        out.truncate(m);
    }

    /// [`CellPoints::scan`] eight points at a time: masked loads (a run is
    /// a few points), the same IEEE operations in the same order as the
    /// scalar test, the hits' places compressed into `out`.
    ///
    /// # Safety
    ///
    /// The CPU must have AVX-512 F, BW and VL ([`crate::engine::avx512`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx512vl")]
    pub(super) unsafe fn scan_avx512(
        &self,
        runs: &[(usize, usize)],
        p: &Probe,
        out: &mut Vec<u64>,
    ) {
        use std::arch::x86_64::*;
        assert!(
            runs.iter().all(|&(a, b)| a <= b && b <= self.x.len())
                && [&self.y, &self.z, &self.r]
                    .iter()
                    .all(|v| v.len() == self.x.len())
        );
        assert!(self.k.len() == self.x.len() && self.code.len() == self.x.len());
        let xi = [
            _mm512_set1_pd(p.x[0]),
            _mm512_set1_pd(p.x[1]),
            _mm512_set1_pd(p.x[2]),
        ];
        let (ri, skin) = (_mm512_set1_pd(p.r), _mm512_set1_pd(p.skin));
        let (iv, thirteen) = (_mm256_set1_epi32(p.i as i32), _mm256_set1_epi32(13));
        let lanes = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
        // Room for every point and one vector's spare lanes, reserved up
        // front: a possible call inside the loop would make the compiler
        // keep its vectors on the stack around it.
        out.reserve(runs.iter().map(|&(a, b)| b - a).sum::<usize>() + 8);
        for &(a, b) in runs {
            let mut s = a;
            while s < b {
                let len = (b - s).min(8);
                let live: __mmask8 = (0xffu16 >> (8 - len)) as u8;
                // SAFETY: lanes past b are masked off (never read); s < b is
                // within every array (checked above); `out` has room for the
                // eight lanes stored at its end.
                unsafe {
                    let load = |v: &[f64]| _mm512_maskz_loadu_pd(live, v.as_ptr().add(s));
                    let (px, py, pz, pr) =
                        (load(&self.x), load(&self.y), load(&self.z), load(&self.r));
                    let k = _mm256_maskz_loadu_epi32(live, self.k.as_ptr().add(s) as *const i32);
                    let code8 =
                        _mm_maskz_loadu_epi8(live as u16, self.code.as_ptr().add(s) as *const i8);
                    let code = _mm256_cvtepu8_epi32(code8);
                    let dx = _mm512_sub_pd(xi[0], px);
                    let dy = _mm512_sub_pd(xi[1], py);
                    let dz = _mm512_sub_pd(xi[2], pz);
                    let rsq = _mm512_add_pd(
                        _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                        _mm512_mul_pd(dz, dz),
                    );
                    let t = _mm512_add_pd(_mm512_add_pd(ri, pr), skin);
                    let near = _mm512_cmp_pd_mask::<_CMP_LE_OQ>(rsq, _mm512_mul_pd(t, t));
                    let owned = _mm256_cmpeq_epi32_mask(code, thirteen);
                    let either = if p.newton { 0xff } else { owned };
                    let before = _mm256_cmplt_epu32_mask(k, iv)
                        | (_mm256_cmpeq_epi32_mask(k, iv)
                            & _mm256_cmple_epu32_mask(code, thirteen));
                    let hit = near & !(either & before) & live;
                    let places = _mm512_add_epi64(_mm512_set1_epi64(s as i64), lanes);
                    let end = out.len();
                    _mm512_storeu_si512(
                        out.as_mut_ptr().add(end) as *mut __m512i,
                        _mm512_maskz_compress_epi64(hit, places),
                    );
                    out.set_len(end + hit.count_ones() as usize);
                }
                s += 8;
            }
        }
    }

    fn of(pts: &[([f64; 3], u32, u8)], order: &[u32], rad: &[f64], lb: &LammpsBins) -> Self {
        let n = order.len();
        let mut c = Self {
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![0.0; n],
            r: vec![0.0; n],
            q: order.to_vec(),
            k: vec![0; n],
            code: vec![0; n],
            bin: vec![[0; 3]; n],
        };
        // One pass over the points in blocks, each block filling its part
        // of every field.
        const BLOCK: usize = 4096;
        c.x.par_chunks_mut(BLOCK)
            .zip(c.y.par_chunks_mut(BLOCK))
            .zip(c.z.par_chunks_mut(BLOCK))
            .zip(c.r.par_chunks_mut(BLOCK))
            .zip(c.k.par_chunks_mut(BLOCK))
            .zip(c.code.par_chunks_mut(BLOCK))
            .zip(c.bin.par_chunks_mut(BLOCK))
            .zip(order.par_chunks(BLOCK))
            .for_each(|(((((((x, y), z), r), k), code), bin), order)| {
                for (s, &q) in order.iter().enumerate() {
                    let (p, atom, image) = pts[q as usize];
                    (x[s], y[s], z[s]) = (p[0], p[1], p[2]);
                    r[s] = rad[atom as usize];
                    k[s] = atom;
                    code[s] = image;
                    bin[s] = lb.bin(&p);
                }
            });
        c
    }
}

/// `s` cut into consecutive pieces of the given lengths: each chunk's
/// share of an array, for the chunks to fill in parallel.
pub(super) fn pieces<'a, T>(mut s: &'a mut [T], lens: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(lens.len());
    for &len in lens {
        let (piece, rest) = std::mem::take(&mut s).split_at_mut(len);
        out.push(piece);
        s = rest;
    }
    out
}

/// Sort a handful of distinct keys (an atom's few neighbors): each key's
/// place is the number of keys below it, counted without a branch (which
/// key is below which follows no pattern: insertion's exits mispredict).
fn sort_few(v: &mut [u64]) {
    const FEW: usize = 32;
    if v.len() > FEW {
        v.sort_unstable();
        return;
    }
    let mut keys = [0u64; FEW];
    keys[..v.len()].copy_from_slice(v);
    let keys = &keys[..v.len()];
    for &k in keys {
        let place: usize = keys.iter().map(|&o| (o < k) as usize).sum();
        v[place] = k;
    }
}

/// Build the half list for the current positions. `history` (from the
/// previous list) seeds the shear of pairs that were touching. The list
/// is laid out in the arrays of `recycled`, the list it replaces (their
/// contents are not read; a rebuild every few dozen steps otherwise
/// zeroes fresh megabytes each time); `PairList::default()` for none.
/// `one`: the most neighbors an atom may have; more is LAMMPS's "Neighbor
/// list overflow" (found before the list is laid out, so that a cutoff
/// far beyond the atoms' spacing cannot take all memory first).
pub fn build(
    atoms: &Atoms,
    domain: &Domain,
    (skin, cutneighmax): (f64, f64),
    history: &PriorHistory,
    newton: bool,
    one: usize,
    mut recycled: PairList,
) -> Result<PairList, &'static str> {
    let n = atoms.len();
    let x = &atoms.x;
    let rad = &atoms.radius;
    let prd = [domain.prd(0), domain.prd(1), domain.prd(2)];

    // Points to bin: owned atoms, then periodic images near the faces.
    // (The steps up to the search run in parallel where they are a pass
    // over all points: serial, they were a large share of a build.)
    let mut pts: Vec<([f64; 3], u32, u8)> = (0..n)
        .into_par_iter()
        .map(|k| (x[k], k as u32, 13u8))
        .collect();
    // As `CommBrick::borders` on one process: per dimension, first the
    // points within the cutoff of the lower face, shifted up a box length,
    // then (from the same points) those near the upper face, shifted down.
    for d in 0..3 {
        if !domain.periodic(d) {
            continue;
        }
        let m = pts.len();
        for (up, side) in [(true, 1i32), (false, -1i32)] {
            // In point order (rayon's collect keeps it), as the serial loop.
            let images: Vec<([f64; 3], u32, u8)> = pts[..m]
                .par_iter()
                .filter(|(p, _, _)| {
                    if up {
                        p[d] >= domain.lo[d] && p[d] <= domain.lo[d] + cutneighmax
                    } else {
                        p[d] >= domain.hi[d] - cutneighmax && p[d] <= domain.hi[d]
                    }
                })
                .map(|&(p, k, code)| {
                    let mut s = shift_of(code);
                    let mut pp = p;
                    pp[d] += side as f64 * prd[d];
                    s[d] += side;
                    (pp, k, code_of(s))
                })
                .collect();
            pts.extend(images);
        }
    }

    // Cell grid over the points' bounding box, cells no smaller than the cutoff.
    let (lo, hi) = pts
        .par_iter()
        .fold(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(mut lo, mut hi), (p, _, _)| {
                for d in 0..3 {
                    lo[d] = lo[d].min(p[d]);
                    hi[d] = hi[d].max(p[d]);
                }
                (lo, hi)
            },
        )
        .reduce(
            || ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
            |(l1, h1), (l2, h2)| {
                (
                    [l1[0].min(l2[0]), l1[1].min(l2[1]), l1[2].min(l2[2])],
                    [h1[0].max(h2[0]), h1[1].max(h2[1]), h1[2].max(h2[2])],
                )
            },
        );
    let cell = cutneighmax.max(1e-300);
    let mut nc = [1usize; 3];
    for d in 0..3 {
        if pts.is_empty() {
            break;
        }
        nc[d] = (((hi[d] - lo[d]) / cell) as usize).clamp(1, 1 << 20);
    }
    // Points spread thinly over a large box (three atoms at the corners of
    // a 1e9 box, a cutoff of 1) would ask for up to 2^60 cells: larger
    // cells keep the grid to a few per point, and cell numbers within u32.
    // (Any grid of cells no smaller than the cutoff finds the same
    // neighbors; their order comes from LAMMPS's bins below.)
    let max_cells = (8 * pts.len()).clamp(1 << 20, u32::MAX as usize - 1);
    while nc
        .iter()
        .try_fold(1usize, |a, &c| a.checked_mul(c))
        .is_none_or(|p| p > max_cells)
    {
        let d = (0..3).max_by_key(|&d| nc[d]).unwrap();
        nc[d] = nc[d].div_ceil(2);
    }
    let inv = [
        nc[0] as f64 / (hi[0] - lo[0]).max(cell),
        nc[1] as f64 / (hi[1] - lo[1]).max(cell),
        nc[2] as f64 / (hi[2] - lo[2]).max(cell),
    ];
    let cell_of = |p: &[f64; 3]| -> [usize; 3] {
        let mut c = [0usize; 3];
        for d in 0..3 {
            c[d] = (((p[d] - lo[d]) * inv[d]) as usize).min(nc[d] - 1);
        }
        c
    };
    let ncell = nc[0] * nc[1] * nc[2];
    let flat = |c: [usize; 3]| c[0] + nc[0] * (c[1] + nc[1] * c[2]);
    let mut count = vec![0u32; ncell + 1];
    let pcell: Vec<u32> = pts
        .par_iter()
        .map(|(p, _, _)| flat(cell_of(p)) as u32)
        .collect();
    for &c in &pcell {
        count[c as usize + 1] += 1;
    }
    for c in 0..ncell {
        count[c + 1] += count[c];
    }
    let mut fill = count.clone();
    let mut order = vec![0u32; pts.len()];
    for (q, &c) in pcell.iter().enumerate() {
        order[fill[c as usize] as usize] = q as u32;
        fill[c as usize] += 1;
    }

    let lb = LammpsBins::new(domain, cutneighmax, (lo, hi));
    // The points in cell order, structure of arrays: a cell's points, and
    // a row of cells along x, are contiguous, so the search reads runs.
    let sorted = CellPoints::of(&pts, &order, rad, &lb);
    // Neighbors of each atom, built in chunks of atoms (one flat vector
    // and the per-atom counts per chunk, not one allocation per atom),
    // each pair's shear seeded from the old list: i's own record of j
    // first, else j's record of i negated (the j side of a pair inside the box).
    let old = history.old_indices(&atoms.id);
    const CHUNK: usize = 1024;
    let overflow = std::sync::atomic::AtomicBool::new(false);
    let chunks: Vec<ChunkNeighbors> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut nbrs = Vec::with_capacity(CHUNK * 4);
            let mut counts = Vec::with_capacity(CHUNK);
            let mut out: Vec<u64> = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(n) {
                let xi = x[i];
                let ri = rad[i];
                let ci = cell_of(&xi);
                // The 3x3x3 cells around i as runs of points: a row of
                // cells is one run, rows that meet are merged (when the
                // rows span the grid's width, a plane's rows are one run).
                let mut runs = [(0usize, 0usize); 9];
                let mut nruns = 0;
                let (x0, x1) = (ci[0].saturating_sub(1), (ci[0] + 1).min(nc[0] - 1));
                let (y0, y1) = (ci[1].saturating_sub(1), (ci[1] + 1).min(nc[1] - 1));
                let whole_rows = x0 == 0 && x1 == nc[0] - 1;
                for cz in ci[2].saturating_sub(1)..=(ci[2] + 1).min(nc[2] - 1) {
                    let mut ya = y0;
                    loop {
                        let yb = if whole_rows { y1 } else { ya };
                        let a = count[flat([x0, ya, cz])] as usize;
                        let b = count[flat([x1, yb, cz]) + 1] as usize;
                        if nruns > 0 && runs[nruns - 1].1 == a {
                            runs[nruns - 1].1 = b;
                        } else {
                            runs[nruns] = (a, b);
                            nruns += 1;
                        }
                        if yb >= y1 {
                            break;
                        }
                        ya = yb + 1;
                    }
                }
                out.clear();
                let probe = Probe {
                    x: xi,
                    r: ri,
                    i,
                    skin,
                    newton,
                };
                sorted.scan(&runs[..nruns], &probe, &mut out);
                if out.len() > one {
                    overflow.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                if overflow.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                let bi = lb.bin(&xi);
                for key in out.iter_mut() {
                    // One integer key: stencil rank, then point index.
                    let s = *key as usize;
                    let r = lb.rank_of(bi, sorted.bin[s]);
                    *key = ((r as u64) << 32) | sorted.q[s] as u64;
                }
                // LAMMPS's order: stencil bin, then index (owned atoms before images).
                sort_few(&mut out);
                let a = old[i];
                nbrs.extend(out.iter().map(|&key| {
                    let (_, k, code) = pts[(key & 0xffff_ffff) as usize];
                    let b = old[k as usize];
                    let shear = if a == u32::MAX || b == u32::MAX {
                        [0.0; 3]
                    } else {
                        history.carried(a, b)
                    };
                    (k, code, shear)
                }));
                counts.push(out.len() as u32);
            }
            (nbrs, counts)
        })
        .collect();
    if overflow.into_inner() {
        return Err("Neighbor list overflow, boost neigh_modify one");
    }

    // The chunks' lists laid end to end, each chunk copying its own share.
    let mut offsets = vec![0usize; chunks.len() + 1];
    for (c, ch) in chunks.iter().enumerate() {
        offsets[c + 1] = offsets[c] + ch.0.len();
    }
    let total = offsets[chunks.len()];
    // (Every element is written below, `i_start[0]` here.)
    let mut list = PairList {
        i: sized(std::mem::take(&mut recycled.i), total),
        j: sized(std::mem::take(&mut recycled.j), total),
        shift: sized(std::mem::take(&mut recycled.shift), total),
        shear: sized(std::mem::take(&mut recycled.shear), total),
        touch: sized(std::mem::take(&mut recycled.touch), total),
        i_start: sized(std::mem::take(&mut recycled.i_start), n + 1),
        two_sided_images: !newton,
        ..Default::default()
    };
    list.i_start[0] = 0;
    list.reuse_buffers_of(recycled);
    let lens: Vec<usize> = chunks.iter().map(|ch| ch.0.len()).collect();
    let atoms_in: Vec<usize> = chunks.iter().map(|ch| ch.1.len()).collect();
    let shares: Vec<_> = pieces(&mut list.i, &lens)
        .into_iter()
        .zip(pieces(&mut list.j, &lens))
        .zip(pieces(&mut list.shift, &lens))
        .zip(pieces(&mut list.shear, &lens))
        .zip(pieces(&mut list.touch, &lens))
        .zip(pieces(&mut list.i_start[1..], &atoms_in))
        .enumerate()
        .map(|(c, (((((li, lj), ls), lh), lt), starts))| (c, (li, lj, ls, lh, lt, starts)))
        .collect();
    shares
        .into_par_iter()
        .for_each(|(c, (li, lj, ls, lh, lt, starts))| {
            let (flat, counts) = &chunks[c];
            // (Zipped, so that no store is bounds-checked.)
            let fields = lj
                .iter_mut()
                .zip(ls.iter_mut())
                .zip(lh.iter_mut().zip(lt.iter_mut()));
            for (((j, s), (h, t)), &(k, code, shear)) in fields.zip(flat) {
                *j = k;
                *s = code;
                *h = shear;
                *t = shear[0] != 0.0 || shear[1] != 0.0 || shear[2] != 0.0;
            }
            let mut at = 0;
            for (a, &cnt) in counts.iter().enumerate() {
                let end = at + cnt as usize;
                li[at..end].fill((c * CHUNK + a) as u32);
                at = end;
                starts[a] = (offsets[c] + at) as u32;
            }
        });

    Ok(list)
}
