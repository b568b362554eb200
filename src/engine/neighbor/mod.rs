//! Neighbor lists (`neighbor`, `neigh_modify`): a half list of sphere pairs
//! within `radi + radj + skin`, built on a cell grid, rebuilt with LAMMPS's
//! policy (every/delay/check on half the skin), carrying each touching
//! pair's shear history across rebuilds by atom ids, as LAMMPS's
//! `fix NEIGH_HISTORY` does.
//!
//! A pair that crosses a periodic boundary is stored as LAMMPS stores it:
//! with `newton off`, once per side (atom i with the periodic image of j,
//! and j with the image of i), each side with its own history and forces
//! applied to its own atom only; with `newton on`, once, its force applied
//! to both atoms (LAMMPS adds the ghost's share back to its owner). Images
//! are made in the order LAMMPS's `Comm::borders` makes ghost atoms on one
//! process.

mod bins;
mod build;
mod candidates;
mod check;
mod history;
#[cfg(test)]
mod tests;

pub use bins::lammps_refuses;
pub use build::build;
pub use candidates::max_d2;
pub use history::PriorHistory;

#[derive(Clone, Debug)]
pub struct NeighborSettings {
    pub skin: f64,
    pub every: i64,
    pub delay: i64,
    pub check: bool,
    pub once: bool,
    /// Most neighbors one atom may have in a build (`neigh_modify one`).
    pub one: usize,
}

impl Default for NeighborSettings {
    /// LAMMPS 29Sep2021 defaults (`si` units skin 0.001 is set by `units`).
    fn default() -> Self {
        Self {
            skin: 0.001,
            every: 1,
            delay: 10,
            check: true,
            once: false,
            one: 2000,
        }
    }
}

/// The 27 image shifts, code = (sx+1) + 3(sy+1) + 9(sz+1); 13 is no shift.
pub fn shift_of(code: u8) -> [i32; 3] {
    let c = code as i32;
    [c % 3 - 1, (c / 3) % 3 - 1, c / 9 - 1]
}

fn code_of(s: [i32; 3]) -> u8 {
    ((s[0] + 1) + 3 * (s[1] + 1) + 9 * (s[2] + 1)) as u8
}

#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct PairList {
    pub i: Vec<u32>,
    pub j: Vec<u32>,
    pub shift: Vec<u8>,
    /// Shear history and touching flag per pair as the build seeded them.
    /// From the first [`PairList::filter_candidates`] on the candidates
    /// hold the history (`cand_shear`, `cand_touch`) and no other pair
    /// has any; these are not kept up to date.
    pub shear: Vec<[f64; 3]>,
    pub touch: Vec<bool>,
    /// Pairs of atom a as i: `i_start[a]..i_start[a+1]`.
    pub i_start: Vec<u32>,
    /// Contact candidates: the pairs within `radsum + delta` when last
    /// filtered (`sub_x`); no other listed pair can touch until an atom has
    /// moved `delta / 2`. Indices into the arrays above, by atom as i
    /// (candidate c of atom a is at `sub_i_start[a] <= c < sub_i_start[a+1]`).
    pub sub_i_start: Vec<u32>,
    pub sub: Vec<u32>,
    /// The candidates' own copies of i, j and image shift, so the force
    /// loop reads them in sequence. While a pair is a candidate its shear
    /// history and touching flag live here (`cand_shear`, `cand_touch`),
    /// not in `shear` / `touch`: [`PairList::filter_candidates`] carries
    /// them over to the new candidates.
    pub cand_i: Vec<u32>,
    pub cand_j: Vec<u32>,
    pub cand_shift: Vec<u8>,
    pub cand_shear: Vec<[f64; 3]>,
    pub cand_touch: Vec<bool>,
    /// Per chunk of atoms (`chunk` atoms, the pair pass's), the candidates
    /// whose i lies in an earlier chunk and whose j lies in this one, in
    /// candidate order: `halo[halo_start[c]..halo_start[c+1]]`.
    pub halo_start: Vec<u32>,
    pub halo: Vec<u32>,
    /// Atoms per chunk of the pair pass, which the next filter lays the
    /// halos out for (0 until set: `MAX_CHUNK`); see [`PairList::atoms_per_chunk`].
    pub chunk: usize,
    pub sub_x: Vec<[f64; 3]>,
    pub delta: f64,
    /// Per pair, whether the last filter kept it (the candidates are the
    /// kept pairs in pair order).
    kept: Vec<bool>,
    /// The candidate arrays the last filter replaced, reused by the next
    /// (candidates are refiltered every few steps, and zeroing fresh
    /// arrays each time is a sizeable part of a filter). Not saved.
    #[serde(skip)]
    spare: Spare,
    /// `newton off`: pairs across a periodic boundary are listed from both
    /// sides, each acting on its i only.
    pub two_sided_images: bool,
}

/// Candidate arrays kept for reuse (contents meaningless).
#[derive(Clone, Debug, Default)]
struct Spare {
    keep: Vec<bool>,
    sub: Vec<u32>,
    shear: Vec<[f64; 3]>,
    touch: Vec<bool>,
    starts: Vec<u32>,
}

/// `v` with `len` elements whatever they hold: for arrays that are then
/// written whole. Within its capacity only the new part is zeroed; a `v`
/// too small is replaced, not grown, since growing copies what the caller
/// overwrites into fresh pages (a settling packing's lists grow a little
/// at most builds: all their history copied and faulted in each time),
/// and the replacement has a quarter more room, so the next few fit.
fn sized<T: Copy + Default>(mut v: Vec<T>, len: usize) -> Vec<T> {
    if len > v.capacity() {
        drop(v);
        v = Vec::with_capacity(len + len / 4);
    }
    v.resize(len, T::default());
    v.truncate(len);
    v
}

impl PairList {
    pub fn len(&self) -> usize {
        self.i.len()
    }

    pub fn is_empty(&self) -> bool {
        self.i.is_empty()
    }

    /// Take over the candidate arrays of the list this one replaces, as
    /// spare room for its own candidates (their contents are not used).
    fn reuse_buffers_of(&mut self, old: PairList) {
        self.spare = Spare {
            keep: old.spare.keep,
            sub: old.sub,
            shear: old.cand_shear,
            touch: old.cand_touch,
            starts: old.sub_i_start,
        };
        self.cand_i = old.cand_i;
        self.cand_j = old.cand_j;
        self.cand_shift = old.cand_shift;
    }

    /// Atoms per chunk of the pair pass the halos are laid out for.
    pub fn atoms_per_chunk(&self) -> usize {
        if self.chunk == 0 {
            super::MAX_CHUNK
        } else {
            self.chunk
        }
    }

    /// Does pair p act on its i only (a newton-off pair across a periodic
    /// boundary, listed from both sides)?
    #[inline]
    pub fn one_sided(&self, p: usize) -> bool {
        acts_on_i_only(self.two_sided_images, self.shift[p])
    }
}

/// Does a pair with image shift `code` act on its i only? With `newton off`
/// (`two_sided` images) a pair across a periodic boundary is listed from
/// both sides, each side acting on its own i.
#[inline]
pub fn acts_on_i_only(two_sided: bool, code: u8) -> bool {
    two_sided && code != 13
}
