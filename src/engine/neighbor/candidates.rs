//! The contact candidates: the listed pairs within `radsum + delta`, refiltered
//! every few steps so that the force loop visits only pairs that can touch
//! before an atom has moved `delta / 2`; and LAMMPS's displacement check
//! (`Neighbor::check_distance`) that decides a rebuild.

use super::build::pieces;
use super::{acts_on_i_only, shift_of, sized, PairList};
use crate::engine::atoms::Atoms;
use rayon::prelude::*;

impl PairList {
    /// Refilter the contact candidates at the current positions. Pairs
    /// left out are not touching now, so their history is cleared exactly
    /// as the force loop would clear it. (`shear` and `touch` keep the
    /// seeds of the build: from the first filter on the candidates hold
    /// the history, and no other pair has any.)
    pub fn filter_candidates(&mut self, atoms: &Atoms, prd: [f64; 3], delta: f64) {
        let n = atoms.len();
        let x = &atoms.x;
        let rad = &atoms.radius;
        let shifts: Vec<[f64; 3]> = (0..27u8)
            .map(|c| {
                let t = shift_of(c);
                [
                    t[0] as f64 * prd[0],
                    t[1] as f64 * prd[1],
                    t[2] as f64 * prd[2],
                ]
            })
            .collect();
        let chunk = self.atoms_per_chunk();
        let nchunks = n.div_ceil(chunk);
        let np = self.len();
        // First, per chunk of atoms as i, in parallel: which pairs are
        // within reach. Each chunk owns its pairs' range.
        let old_start = std::mem::take(&mut self.sub_i_start);
        let old = (
            std::mem::take(&mut self.sub),
            std::mem::take(&mut self.cand_shear),
            std::mem::take(&mut self.cand_touch),
        );
        let held = old_start.len() == n + 1;
        let mut spare = std::mem::take(&mut self.spare);
        let mut keep = sized(std::mem::take(&mut spare.keep), np);
        let atoms_of = |c: usize| c * chunk..((c + 1) * chunk).min(n);
        let pairs_per: Vec<usize> = (0..nchunks)
            .map(|c| {
                let a = atoms_of(c);
                (self.i_start[a.end] - self.i_start[a.start]) as usize
            })
            .collect();
        let ranges: Vec<(usize, &mut [bool])> = pieces(&mut keep, &pairs_per)
            .into_iter()
            .enumerate()
            .map(|(c, k)| (atoms_of(c).start, k))
            .collect();
        let (li, lj, ls, is) = (&self.i, &self.j, &self.shift, &self.i_start);
        assert!(lj.len() == np && ls.len() == np && li.len() == np);
        assert!(x.len() == n && rad.len() == n && shifts.len() == 27);
        let counts: Vec<usize> = ranges
            .into_par_iter()
            // One chunk per task: tasks cost alike only roughly, so idle
            // threads must be able to take single chunks.
            .with_max_len(1)
            .map(|(a0, keep)| {
                let base = is[a0] as usize;
                let pairs = base..base + keep.len();
                assert!(
                    crate::engine::all_below(&li[pairs.clone()], n)
                        && crate::engine::all_below(&lj[pairs.clone()], n)
                        && crate::engine::all_below(&ls[pairs], 27)
                );
                // No exits in this loop, so it vectorises (gathers).
                for (q, k) in keep.iter_mut().enumerate() {
                    let p = base + q;
                    // SAFETY: i, j and the shift code were checked just above.
                    let (xi, xj, s, ri, rj) = unsafe {
                        let (i, j) = (*li.get_unchecked(p) as usize, *lj.get_unchecked(p) as usize);
                        (
                            x.get_unchecked(i),
                            x.get_unchecked(j),
                            shifts.get_unchecked(*ls.get_unchecked(p) as usize),
                            *rad.get_unchecked(i),
                            *rad.get_unchecked(j),
                        )
                    };
                    let dx = xi[0] - (xj[0] + s[0]);
                    let dy = xi[1] - (xj[1] + s[1]);
                    let dz = xi[2] - (xj[2] + s[2]);
                    let cut = ri + rj + delta;
                    *k = dx * dx + dy * dy + dz * dz <= cut * cut;
                }
                keep.iter().filter(|&&k| k).count()
            })
            .collect();
        // Then the candidates, each chunk writing its own share in place.
        // (Every element of these is written below.)
        let total: usize = counts.iter().sum();
        self.sub = sized(std::mem::take(&mut spare.sub), total);
        self.cand_i = sized(std::mem::take(&mut self.cand_i), total);
        self.cand_j = sized(std::mem::take(&mut self.cand_j), total);
        self.cand_shift = sized(std::mem::take(&mut self.cand_shift), total);
        self.cand_shear = sized(std::mem::take(&mut spare.shear), total);
        self.cand_touch = sized(std::mem::take(&mut spare.touch), total);
        self.sub_i_start = sized(std::mem::take(&mut spare.starts), n + 1);
        self.sub_i_start[0] = 0;
        let halo_parts: Vec<Vec<(u32, u32)>>;
        {
            let atoms_per: Vec<usize> = (0..nchunks).map(|c| atoms_of(c).len()).collect();
            let mut offsets = Vec::with_capacity(nchunks);
            let mut off = 0;
            for &cnt in &counts {
                offsets.push(off);
                off += cnt;
            }
            let outs: Vec<_> = pieces(&mut self.sub, &counts)
                .into_iter()
                .zip(pieces(&mut self.cand_i, &counts))
                .zip(pieces(&mut self.cand_j, &counts))
                .zip(pieces(&mut self.cand_shift, &counts))
                .zip(pieces(&mut self.cand_shear, &counts))
                .zip(pieces(&mut self.cand_touch, &counts))
                .zip(pieces(&mut self.sub_i_start[1..], &atoms_per))
                .enumerate()
                .map(|(c, ((((((sub, ci), cj), cs), csh), ct), starts))| {
                    let a = atoms_of(c);
                    (
                        a.start,
                        a.end,
                        offsets[c],
                        (sub, ci, cj, cs, csh, ct, starts),
                    )
                })
                .collect();
            // A kept pair's history: the old candidates hold it (the
            // pairs the last filter kept, in pair order); any other
            // pair has none, it was cleared when it left them (a pair out
            // of reach does not touch: the force loop would clear it).
            // Right after a build, the list's own seeds.
            let (shear, touch, kept) = (&self.shear, &self.touch, &self.kept);
            let two_sided = self.two_sided_images;
            halo_parts = outs
                .into_par_iter()
                .with_max_len(1)
                .map(|(a0, a1, off, (sub, ci, cj, cs, csh, ct, starts))| {
                    let count = sub.len();
                    let (p0, p1) = (is[a0] as usize, is[a1] as usize);
                    // One branch-free walk over the chunk's pairs up to its
                    // last kept one: every pair is written to the next
                    // slot, only kept ones advance (keeping follows no
                    // pattern), so no write passes the chunk's share. The
                    // old candidates are the pairs the last filter kept,
                    // in pair order: counting them along gives each kept
                    // pair's old slot. Each pair also writes the count so
                    // far as its i's end, which the last pair of i leaves.
                    let last = keep[p0..p1]
                        .iter()
                        .rposition(|&k| k)
                        .map_or(p0, |q| p0 + q + 1);
                    let (mut m, mut c) = (0usize, if held { old_start[a0] as usize } else { 0 });
                    // Plain slices, so that the loop keeps their pointers
                    // in registers.
                    let (li, lj, ls, keep) =
                        (&li[p0..last], &lj[p0..last], &ls[p0..last], &keep[p0..last]);
                    let (sub, ci, cj, cs, csh, ct) = (
                        &mut sub[..],
                        &mut ci[..],
                        &mut cj[..],
                        &mut cs[..],
                        &mut csh[..],
                        &mut ct[..],
                    );
                    let starts = &mut starts[..];
                    if held && !old.0.is_empty() {
                        let (kept, old_sh, old_t) = (&kept[p0..last], &old.1[..], &old.2[..]);
                        let top = old_sh.len().min(old_t.len()) - 1;
                        for q in 0..li.len() {
                            let i = li[q];
                            // The old slot (clamped: read only while valid),
                            // its history zeroed unless the pair was kept
                            // (a mask, not a branch: kept follows no pattern).
                            let was = kept[q];
                            let at = c.min(top);
                            let mask = (was as u64).wrapping_neg();
                            let h = old_sh[at].map(|v| f64::from_bits(v.to_bits() & mask));
                            let t = was & old_t[at];
                            sub[m] = (p0 + q) as u32;
                            ci[m] = i;
                            cj[m] = lj[q];
                            cs[m] = ls[q];
                            csh[m] = h;
                            ct[m] = t;
                            c += was as usize;
                            m += keep[q] as usize;
                            starts[i as usize - a0] = (off + m) as u32;
                        }
                    } else {
                        let (shear, touch) = (&shear[p0..last], &touch[p0..last]);
                        for q in 0..li.len() {
                            let i = li[q];
                            sub[m] = (p0 + q) as u32;
                            ci[m] = i;
                            cj[m] = lj[q];
                            cs[m] = ls[q];
                            csh[m] = if held { [0.0; 3] } else { shear[q] };
                            ct[m] = !held && touch[q];
                            m += keep[q] as usize;
                            starts[i as usize - a0] = (off + m) as u32;
                        }
                    }
                    carry_ends(starts, is, a0, last, off as u32);
                    // This chunk's candidates whose j lies in another
                    // chunk: (that chunk, candidate), in candidate order.
                    // (A one-sided pair has no share for j.)
                    // (j is in this chunk when a0 <= j < a1: no division.)
                    let mut halo = Vec::new();
                    for m in 0..count {
                        let j = cj[m] as usize;
                        if (j < a0 || j >= a1) && !acts_on_i_only(two_sided, cs[m]) {
                            halo.push(((j / chunk) as u32, (off + m) as u32));
                        }
                    }
                    halo
                })
                .collect();
        }
        spare.keep = std::mem::replace(&mut self.kept, keep);
        (spare.sub, spare.shear, spare.touch) = old;
        spare.starts = old_start;
        self.spare = spare;
        // Halo of each chunk: candidates from other chunks with j in it,
        // in candidate order (the parts come in chunk order).
        let mut per: Vec<Vec<u32>> = vec![Vec::new(); nchunks];
        for (cj, c) in halo_parts.into_iter().flatten() {
            per[cj as usize].push(c);
        }
        self.halo_start.clear();
        self.halo_start.push(0);
        self.halo.clear();
        for h in per {
            self.halo.extend(h);
            self.halo_start.push(self.halo.len() as u32);
        }
        self.sub_x.clone_from(x);
        self.delta = delta;
    }

    /// Largest distance at which every left-out pair is still apart.
    pub fn stale_distance(&self) -> f64 {
        0.5 * self.delta
    }
}

/// Largest squared displacement of any atom from `reference`, computed as
/// `Neighbor::check_distance` does (infinite when the lengths differ).
pub fn max_d2(x: &[[f64; 3]], reference: &[[f64; 3]]) -> f64 {
    if x.len() != reference.len() {
        return f64::INFINITY;
    }
    x.par_iter()
        .zip(reference.par_iter())
        .with_min_len(4096)
        .map(|(a, b)| {
            let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
            d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        })
        .reduce(|| 0.0, f64::max)
}

/// The end of each of a run of atoms (from `a0`) after a branch-free walk
/// over their items (`first[a]..first[a + 1]` are atom a's) up to `last`,
/// each walked item having written the count so far as its atom's end: an
/// atom none of whose items was walked ends where the atom before it does
/// (the first such, at `end`).
pub(super) fn carry_ends(ends: &mut [u32], first: &[u32], a0: usize, last: usize, mut end: u32) {
    for (a, e) in (a0..).zip(ends.iter_mut()) {
        let walked = first[a] < first[a + 1] && (first[a] as usize) < last;
        *e = if walked { *e } else { end };
        end = *e;
    }
}
