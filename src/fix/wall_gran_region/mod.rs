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

/// The wall's hooks.
impl crate::fix::Fix for WallGranRegion {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "wall/gran/region"
    }
    fn describe(&self) -> String {
        let f17 = |v: f64| crate::cformat::fmt_f64("%.17g", v);
        let m = &self.model;
        format!(
            "hertz/history kn {} kt {} gamma_n {} gamma_t {} xmu {} on region {}",
            f17(m.kn),
            f17(m.kt),
            f17(m.gamman),
            f17(m.gammat),
            f17(m.xmu),
            self.region.describe()
        )
    }
    fn setup(&mut self, _step: i64, natoms: usize) {
        self.grow(natoms);
    }
    fn post_force(&mut self) -> Option<crate::fix::PostForce<'_>> {
        let (params, history) = self.parts();
        Some(crate::fix::PostForce::Wall(params, history))
    }
    /// Hertz normal spring energy of each wall contact, 2/5 kn sqrt(r) delta^(5/2).
    fn elastic_terms(&self, a: &crate::engine::atoms::Atoms) -> Vec<Vec<f64>> {
        use crate::region::Contacts;
        crate::engine::energy::in_blocks(a.len(), |i, cs: &mut Contacts, terms| {
            if !self.region.matches(&a.x[i], false) {
                return;
            }
            cs.clear();
            self.region.surface(&a.x[i], a.radius[i], false, cs);
            for c in cs.iter() {
                let delta = a.radius[i] - c.r;
                terms.push(0.4 * self.model.kn * a.radius[i].sqrt() * delta.powf(2.5));
            }
        })
    }
    fn contact_stiffness(&self) -> Option<f64> {
        Some(self.model.kn)
    }
    fn exit_kind(&self, i: usize) -> Option<u8> {
        self.history.exit.get(i).copied()
    }
    fn swap_remove(&mut self, i: usize) {
        WallGranRegion::swap_remove(self, i);
    }
    fn gather(&mut self, order: &[usize]) {
        WallGranRegion::gather(self, order);
    }
    fn set_chunk(&mut self, chunk: usize) {
        WallGranRegion::set_chunk(self, chunk);
    }
}

impl WallGranRegion {
    /// `hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping]
    /// region RID` after `fix ID group wall/gran/region`; `region` looks a
    /// region up by ID.
    pub fn from_args(
        id: &str,
        args: &[&str],
        region: impl Fn(&str) -> Option<crate::region::Region>,
        natoms: usize,
    ) -> Result<Self, String> {
        use crate::args::illegal;
        use crate::pair::gran_hertz_history::{ArgsOf, GranHertzHistory};
        if args.is_empty() {
            return Err(illegal("fix wall/gran"));
        }
        if args[0] != "hertz/history" {
            return match args[0] {
                "hooke" | "hooke/history" | "granular" => Err(format!(
                    "fix wall/gran/region {} is valid in LAMMPS but not supported by lmpgran",
                    args[0]
                )),
                _ => Err("Invalid fix wall/gran interaction style".into()),
            };
        }
        let model = GranHertzHistory::from_args(&args[1..], ArgsOf::FixWallGran)?;
        let k = if model.limit_damping { 8 } else { 7 };
        if args.get(k) == Some(&"region") && args.len() < k + 2 {
            return Err(illegal("fix wall/gran"));
        }
        if args.get(k) != Some(&"region") {
            return Err("fix wall/gran/region needs 'region ID' (wall styles xplane ... are not supported by lmpgran)".into());
        }
        if args.len() > k + 2 {
            return Err(format!(
                "fix wall/gran/region keyword {} is not supported by lmpgran",
                args[k + 2]
            ));
        }
        let region =
            region(args[k + 1]).ok_or("Region ID for fix wall/gran/region does not exist")?;
        WallGranRegion::new(id.to_string(), model, region, natoms)
    }
}
