//! What a pair list read from a file (restart, checkpoint) must satisfy
//! before a run indexes atoms and pairs through it.

use super::PairList;

/// `start` delimits `len` entries over `n` atoms: n + 1 offsets, from 0,
/// never decreasing, ending at `len` (or no offsets at all).
fn offsets(name: &str, start: &[u32], n: usize, len: usize) -> Result<(), String> {
    if start.is_empty() {
        return Ok(());
    }
    let ok = start.len() == n + 1
        && start[0] == 0
        && start.windows(2).all(|w| w[0] <= w[1])
        && start[n] as usize == len;
    if ok {
        Ok(())
    } else {
        Err(format!("its pair list's {name} offsets are inconsistent"))
    }
}

fn same_len(name: &str, lens: &[usize]) -> Result<(), String> {
    if lens.windows(2).all(|w| w[0] == w[1]) {
        Ok(())
    } else {
        Err(format!("its pair list's {name} arrays differ in length"))
    }
}

/// Image shift codes are 0..27 (three offsets per dimension).
const SHIFTS: u8 = 27;

impl PairList {
    /// Indices within `n` atoms and the list's own arrays, offsets
    /// consistent: what the kernels' bounds assertions rely on.
    pub fn check(&self, n: usize) -> Result<(), String> {
        let p = self.i.len();
        same_len(
            "pair",
            &[
                p,
                self.j.len(),
                self.shift.len(),
                self.shear.len(),
                self.touch.len(),
            ],
        )?;
        if !self.kept.is_empty() && self.kept.len() != p {
            return Err("its pair list's filter flags differ in length".into());
        }
        let in_atoms = |v: &[u32]| v.iter().all(|&a| (a as usize) < n);
        if !in_atoms(&self.i) || !in_atoms(&self.j) || self.shift.iter().any(|&s| s >= SHIFTS) {
            return Err("its pair list names atoms or images that do not exist".into());
        }
        offsets("pair", &self.i_start, n, p)?;
        if !self.i_start.is_empty() {
            for a in 0..n {
                let r = self.i_start[a] as usize..self.i_start[a + 1] as usize;
                if self.i[r].iter().any(|&i| i as usize != a) {
                    return Err("its pair list's pairs are not grouped by atom".into());
                }
            }
        }
        let c = self.sub.len();
        same_len(
            "candidate",
            &[
                c,
                self.cand_i.len(),
                self.cand_j.len(),
                self.cand_shift.len(),
                self.cand_shear.len(),
                self.cand_touch.len(),
            ],
        )?;
        if self.sub.iter().any(|&k| k as usize >= p)
            || !in_atoms(&self.cand_i)
            || !in_atoms(&self.cand_j)
            || self.cand_shift.iter().any(|&s| s >= SHIFTS)
        {
            return Err("its pair list's candidates name pairs that do not exist".into());
        }
        offsets("candidate", &self.sub_i_start, n, c)?;
        if !self.sub_i_start.is_empty() {
            for a in 0..n {
                let r = self.sub_i_start[a] as usize..self.sub_i_start[a + 1] as usize;
                if self.cand_i[r].iter().any(|&i| i as usize != a) {
                    return Err("its pair list's candidates are not grouped by atom".into());
                }
            }
        }
        if let Some(&last) = self.halo_start.last() {
            let ok = self.halo_start[0] == 0
                && self.halo_start.windows(2).all(|w| w[0] <= w[1])
                && last as usize == self.halo.len()
                && self.halo.iter().all(|&k| (k as usize) < c);
            if !ok {
                return Err("its pair list's chunk halos are inconsistent".into());
            }
        }
        let chunk_ok = self.chunk == 0
            || (self.chunk.is_multiple_of(16)
                && (crate::engine::MIN_CHUNK..=crate::engine::MAX_CHUNK).contains(&self.chunk));
        if !chunk_ok
            || !(self.sub_x.is_empty() || self.sub_x.len() == n)
            || !(self.delta.is_finite() && self.delta >= 0.0)
        {
            return Err("its pair list's layout is inconsistent".into());
        }
        Ok(())
    }
}
