//! The shear history carried across rebuilds, as LAMMPS's `fix NEIGH_HISTORY`
//! carries it: taken from the old list by atom ids, looked up by the new one.

use super::build::pieces;
use super::candidates::carry_ends;
use super::PairList;
use rayon::prelude::*;

/// The touching pairs' shear history of a list about to be replaced, as
/// `FixNeighHistory` keeps it: per atom (by its index in that list, with
/// the atoms' ids then), its partners and the shear as it sees it, in list
/// order. A pair inside the box is stored from its i side only (its j side
/// is the negated value); a pair across a periodic boundary is stored from
/// both sides, each with its own history.
#[derive(Clone, Debug, Default)]
pub struct PriorHistory {
    ids: Vec<i64>,
    start: Vec<u32>,
    partner: Vec<u32>,
    shear: Vec<[f64; 3]>,
    /// Per old atom, whether a record of it may name a lower index: a
    /// pair inside the box is listed from its lower index only, so only
    /// a pair with a periodic image can (empty: any may).
    names_lower: Vec<bool>,
}

impl PriorHistory {
    /// From explicit records (old i, old j, shear), for atoms with `ids`.
    pub fn from_records(ids: Vec<i64>, records: &[(u32, u32, [f64; 3])]) -> Self {
        let n = ids.len();
        let mut start = vec![0u32; n + 1];
        for &(i, _, _) in records {
            start[i as usize + 1] += 1;
        }
        for a in 0..n {
            start[a + 1] += start[a];
        }
        let mut fill = start.clone();
        let mut partner = vec![0u32; records.len()];
        let mut shear = vec![[0.0; 3]; records.len()];
        for &(i, j, s) in records {
            let k = fill[i as usize] as usize;
            partner[k] = j;
            shear[k] = s;
            fill[i as usize] += 1;
        }
        Self {
            ids,
            start,
            partner,
            shear,
            names_lower: Vec::new(),
        }
    }

    /// The shear a pair of old atoms a (as i) and b (as j) carries over:
    /// a's record of b, else b's record of a negated, else none. A record
    /// that would name a lower index than its own is looked for only where
    /// one can exist (half the lookups of a rebuild, nearly all of them
    /// for pairs that do not touch).
    pub(super) fn carried(&self, a: u32, b: u32) -> [f64; 3] {
        let may_name = |from: u32, to: u32| {
            from < to || self.names_lower.get(from as usize).is_none_or(|&l| l)
        };
        if may_name(a, b) {
            if let Some(s) = self.record(a, b) {
                return s;
            }
        }
        if may_name(b, a) {
            if let Some(s) = self.record(b, a) {
                return [-s[0], -s[1], -s[2]];
            }
        }
        [0.0; 3]
    }

    /// Old atom a's record of old atom b, if any (the first, in list order).
    pub(super) fn record(&self, a: u32, b: u32) -> Option<[f64; 3]> {
        let r = self.start[a as usize] as usize..self.start[a as usize + 1] as usize;
        self.partner[r.clone()]
            .iter()
            .position(|&p| p == b)
            .map(|k| self.shear[r.start + k])
    }

    /// For each atom with id in `ids`, its index in the old list, if it was there.
    pub(super) fn old_indices(&self, ids: &[i64]) -> Vec<u32> {
        let maxid = self.ids.iter().copied().max().unwrap_or(-1);
        // Ids are dense in practice; otherwise search a sorted copy.
        if maxid >= 0 && (maxid as usize) <= 4 * self.ids.len() + 1024 {
            let mut at = vec![u32::MAX; maxid as usize + 1];
            for (k, &id) in self.ids.iter().enumerate() {
                if id >= 0 {
                    at[id as usize] = k as u32;
                }
            }
            ids.par_iter()
                .map(|&id| {
                    if id >= 0 && (id as usize) < at.len() {
                        at[id as usize]
                    } else {
                        u32::MAX
                    }
                })
                .collect()
        } else {
            let mut sorted: Vec<(i64, u32)> = self
                .ids
                .iter()
                .enumerate()
                .map(|(k, &id)| (id, k as u32))
                .collect();
            sorted.sort_unstable();
            ids.par_iter()
                .map(|id| match sorted.binary_search_by_key(id, |e| e.0) {
                    Ok(k) => sorted[k].1,
                    Err(_) => u32::MAX,
                })
                .collect()
        }
    }
}

impl PairList {
    /// Touching pairs' history, taken before atoms move in memory (`ids`:
    /// the atoms' ids now). Only candidates can touch, and they hold it.
    pub fn prior_history(&self, ids: &[i64]) -> PriorHistory {
        let n = ids.len();
        let mut start = vec![0u32; n + 1];
        let mut names_lower = vec![false; n];
        let held = self.sub_i_start.len() == n + 1;
        if !held {
            return PriorHistory {
                ids: ids.to_vec(),
                start,
                names_lower,
                ..Default::default()
            };
        }
        let nc = self.cand_touch.len();
        let (ci, cj, csh, ct, cs) = (
            &self.cand_i[..nc],
            &self.cand_j[..nc],
            &self.cand_shear[..nc],
            &self.cand_touch[..nc],
            &self.sub_i_start,
        );
        // In blocks of atoms, in parallel: first each block's touching
        // candidates counted, then each block writes its share.
        const BLOCK: usize = 4096;
        let cands_of = |a0: usize| cs[a0] as usize..(cs[(a0 + BLOCK).min(n)] as usize).min(nc);
        let counts: Vec<usize> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| ct[cands_of(b * BLOCK)].iter().filter(|&&t| t).count())
            .collect();
        let total = counts.iter().sum();
        let (mut partner, mut shear) = (vec![0u32; total], vec![[0.0f64; 3]; total]);
        let mut offsets = Vec::with_capacity(counts.len());
        let mut off = 0;
        for &c in &counts {
            offsets.push(off);
            off += c;
        }
        let lens: Vec<usize> = (0..counts.len())
            .map(|b| (n - b * BLOCK).min(BLOCK))
            .collect();
        pieces(&mut partner, &counts)
            .into_par_iter()
            .zip(pieces(&mut shear, &counts))
            .zip(pieces(&mut start[1..], &lens))
            .zip(pieces(&mut names_lower, &lens))
            .enumerate()
            .for_each(|(b, (((partner, shear), start), names_lower))| {
                // Branch-free (which candidates touch follows no pattern):
                // each candidate up to the block's last touching one is
                // written to the next slot, only touching ones advance, and
                // each writes the count so far as its i's end.
                let a0 = b * BLOCK;
                let range = cands_of(a0);
                let last = ct[range.clone()]
                    .iter()
                    .rposition(|&t| t)
                    .map_or(range.start, |q| range.start + q + 1);
                let mut m = 0;
                for c in range.start..last {
                    let (i, j, t) = (ci[c] as usize, cj[c], ct[c]);
                    partner[m] = j;
                    shear[m] = csh[c];
                    names_lower[i - a0] |= t && (j as usize) <= i;
                    m += t as usize;
                    start[i - a0] = (offsets[b] + m) as u32;
                }
                carry_ends(start, cs, a0, last, offsets[b] as u32);
            });
        PriorHistory {
            ids: ids.to_vec(),
            start,
            partner,
            shear,
            names_lower,
        }
    }
}
