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
use crate::fix::{Fix, FixState, PostForce};
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::{Blocks, Region};

/// The wall's parameters; each atom's contact history is the run's state
/// ([`WallHistory`], made by [`crate::fix::Fix::new_state`]).
#[derive(Clone, Debug)]
pub struct WallGranRegion {
    pub id: String,
    pub model: GranHertzHistory,
    pub region: Region,
    pub tmax: usize,
    /// The region as blocks, when it is one (the fast paths).
    blocks: Option<Blocks>,
}

impl WallGranRegion {
    pub fn new(id: String, model: GranHertzHistory, region: Region) -> Result<Self, String> {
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
            blocks,
        })
    }

    /// What the wall's pass needs besides the history.
    pub fn params(&self) -> WallParams<'_> {
        WallParams {
            model: &self.model,
            region: &self.region,
            blocks: &self.blocks,
            tmax: self.tmax,
        }
    }

    /// A history for `natoms` atoms, none touching the wall.
    pub fn new_history(&self, natoms: usize) -> WallHistory {
        WallHistory::new(self.tmax, natoms, MAX_CHUNK)
    }
}

/// The wall's hooks.
impl Fix for WallGranRegion {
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
    fn new_state(&self, natoms: usize) -> FixState {
        FixState::Wall(self.new_history(natoms))
    }
    /// LAMMPS's `unpack_restart`: each atom's contacts (wall index and
    /// history) into this fix's slots, whatever region the file's fix had.
    fn restore_state(&self, saved: FixState, natoms: usize) -> FixState {
        match saved {
            FixState::Wall(old) => FixState::Wall(old.with_slots(self.tmax, natoms)),
            _ => self.new_state(natoms),
        }
    }
    /// The region's ID, style and member count, as `FixWallGranRegion`
    /// writes them (`Region::write_restart`).
    fn restart_info(&self) -> Option<String> {
        let members = match &self.region.shape {
            crate::region::Shape::Union(u) => u.members.len(),
            _ => 0,
        };
        Some(format!(
            "{} {} {members}",
            self.region.id,
            self.region.style()
        ))
    }
    /// `FixWallGranRegion::init` after `restart()` found the saved region
    /// unlike this one.
    fn restart_info_mismatch(&self, saved: Option<&str>) -> Option<String> {
        (saved != self.restart_info().as_deref()).then(|| {
            format!(
                "Region properties for region {} are inconsistent with restart file, resetting its motion",
                self.region.id
            )
        })
    }
    fn post_force<'a>(&'a self, state: &'a mut FixState) -> Option<PostForce<'a>> {
        match state {
            FixState::Wall(history) => Some(PostForce::Wall(self.params(), history)),
            _ => None,
        }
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
}

impl WallGranRegion {
    /// `hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping]
    /// region RID` after `fix ID group wall/gran/region`; `region` looks a
    /// region up by ID.
    pub fn from_args(
        id: &str,
        args: &[&str],
        region: impl Fn(&str) -> Option<crate::region::Region>,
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
        WallGranRegion::new(id.to_string(), model, region)
    }
}
