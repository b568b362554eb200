//! `fix ID group wall/gran/region hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping] region RID`.
//!
//! Each sphere inside the region feels a Hertzian contact with every
//! region surface within one radius, with shear history kept per surface
//! ("wall") exactly as LAMMPS 29Sep2021 keeps it: up to `tmax` slots per
//! atom, matched to the current contacts by wall index, including the
//! slot/contact mapping of `FixWallGranRegion::update_contacts`.
//!
//! Forces are computed a chunk of atoms at a time (`pass`): the chunk is
//! split between a one-face fast path and the general contact search
//! (`sieve`), and the contacts go through the Hertz arithmetic in batches
//! (`kernel`); `history` keeps the slots. The region's geometry is
//! [`crate::region`]'s.

mod history;
mod kernel;
mod pass;
mod sieve;
#[cfg(test)]
mod tests;

pub use history::{WallChunk, WallHistory, EXIT_OPENING, EXIT_WALL, MAX_SLOTS};
pub use pass::{warm_scratch, AtomsChunk, WallParams};

use crate::engine::MAX_CHUNK;
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::{Blocks, Region};
use history::padded_slots;

#[derive(Clone, Debug)]
pub struct WallGranRegion {
    pub id: String,
    pub model: GranHertzHistory,
    pub region: Region,
    pub tmax: usize,
    pub history: WallHistory,
    /// The region as blocks, when it is one (the fast paths).
    blocks: Option<Blocks>,
}

impl WallGranRegion {
    pub fn new(
        id: String,
        model: GranHertzHistory,
        region: Region,
        natoms: usize,
    ) -> Result<Self, String> {
        let tmax = region.tmax();
        if tmax > MAX_SLOTS {
            return Err(format!(
                "Region {} has {} history slots per atom; this engine supports {}",
                region.id, tmax, MAX_SLOTS
            ));
        }
        let blocks = Blocks::of(&region);
        Ok(Self {
            id,
            model,
            region,
            tmax,
            history: WallHistory::new(tmax, natoms, MAX_CHUNK),
            blocks,
        })
    }

    /// The parameters and the history, borrowed separately.
    pub fn parts(&mut self) -> (WallParams<'_>, &mut WallHistory) {
        (
            WallParams {
                model: &self.model,
                region: &self.region,
                blocks: &self.blocks,
                tmax: self.tmax,
            },
            &mut self.history,
        )
    }

    /// Reorder per-atom history with the atoms (new k = old `order[k]`).
    pub fn gather(&mut self, order: &[usize]) {
        self.history = self.history.relaid(order, self.history.chunk);
    }

    /// Atom i leaves; the last atom takes its place.
    pub fn swap_remove(&mut self, i: usize) {
        self.history.swap_remove(i);
    }

    /// Lay the history out for chunks of `chunk` atoms (the sweep's).
    pub fn set_chunk(&mut self, chunk: usize) {
        if chunk != self.history.chunk {
            let order: Vec<usize> = (0..self.history.ncontact.len()).collect();
            self.history = self.history.relaid(&order, chunk);
        }
    }

    /// Atoms created since the fix was defined start with no wall contacts.
    /// (A slot's place depends only on the atom index, so this only extends.)
    pub fn grow(&mut self, n: usize) {
        let h = &mut self.history;
        h.ncontact.resize(n, 0);
        h.exit.resize(n, 0);
        h.inside.resize(n, false);
        let padded = padded_slots(n, h.chunk, h.tmax);
        h.walls.resize(padded, 0);
        h.shear.resize(padded, [0.0; 3]);
    }
}
