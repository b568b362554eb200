//! One chunk's wall forces: the fast paths, the general contact search and
//! LAMMPS's history bookkeeping.

use super::history::{WallChunk, EXIT_OPENING, EXIT_WALL, MAX_SLOTS};
use super::kernel::{dense_kernel_for, kernel_for, Batch, BATCH};
use super::sieve::WallSieve;
use crate::engine::MAX_CHUNK;
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::{Blocks, Contact, Contacts, Region};

/// What [`WallParams::post_force_chunk`] works in, one per thread: the
/// batch of contacts, a general-path atom's contacts (with room for a
/// union's most), the chunk's classification.
struct WallScratch {
    batch: Box<Batch>,
    general: Contacts,
    sieve: Box<WallSieve>,
}

impl WallScratch {
    fn new() -> Box<Self> {
        Box::new(WallScratch {
            batch: Batch::new(),
            general: Vec::with_capacity(MAX_SLOTS * 2),
            sieve: WallSieve::new(),
        })
    }
}

/// Make this thread's scratch for [`WallParams::post_force_chunk`] if it has none.
pub fn warm_scratch() {
    drop(crate::engine::scratch::take(WallScratch::new));
}

/// The atoms of one chunk, as the wall reads them.
pub struct AtomsChunk<'a> {
    pub x: &'a [[f64; 3]],
    pub v: &'a [[f64; 3]],
    pub omega: &'a [[f64; 3]],
    pub radius: &'a [f64],
    pub rmass: &'a [f64],
}

/// What the wall needs besides its history, borrowed apart from it.
pub struct WallParams<'a> {
    pub(super) model: &'a GranHertzHistory,
    pub(super) region: &'a Region,
    pub(super) blocks: &'a Option<Blocks>,
    pub(super) tmax: usize,
}

impl WallParams<'_> {
    /// Whether [`WallParams::post_force_chunk`] can add a force to every
    /// atom of a chunk before its contacts: a block region's pass over
    /// all the chunk's atoms can, on its way.
    pub fn adds_first(&self) -> bool {
        self.blocks.is_some()
    }

    /// Add wall forces and torques to one chunk of atoms (`fc`, `tc`), in
    /// atom and contact order. `update` is false during run setup. Returns
    /// false when an atom has more contacts than the region allows.
    /// `first`, a force to add to every atom before its wall contacts,
    /// is taken only where [`WallParams::adds_first`] says so.
    #[allow(clippy::too_many_arguments)]
    pub fn post_force_chunk(
        &self,
        a: AtomsChunk,
        h: WallChunk,
        fc: &mut [[f64; 3]],
        tc: &mut [[f64; 3]],
        first: Option<[f64; 3]>,
        dt: f64,
        update: bool,
    ) -> bool {
        let (region, blocks, model, tmax) = (self.region, self.blocks, self.model, self.tmax);
        let kernel = kernel_for(update, model.limit_damping, blocks.is_some());
        let WallChunk {
            ncontact: ncs,
            stride,
            walls,
            shear,
            inside,
            exit,
        } = h;
        let mut ok = true;
        let mut scratch = crate::engine::scratch::take(WallScratch::new);
        let WallScratch {
            batch: b,
            general: generic,
            sieve: sv,
        } = &mut *scratch;
        let (b, generic, sv): (&mut Batch, &mut Contacts, &mut WallSieve) = (b, generic, sv);
        b.n = 0;
        let mut contacts = [Contact::default(); MAX_SLOTS * 2];
        let flush =
            |b: &mut Batch, fc: &mut [[f64; 3]], tc: &mut [[f64; 3]], shear: &mut [[f64; 3]]| {
                kernel(model, b, dt);
                for k in 0..b.n {
                    let i = b.atom[k] as usize;
                    for d in 0..3 {
                        fc[i][d] += b.f[d][k];
                    }
                    let rad = b.radius[k];
                    for d in 0..3 {
                        tc[i][d] -= rad * b.tor[d][k];
                    }
                    shear[b.slot[k] as usize] = [b.h[0][k], b.h[1][k], b.h[2][k]];
                }
                b.n = 0;
            };
        // Fast paths (block regions, see `Blocks::classify`): no face near
        // (no contact), or one face, the same one as last step, so the
        // history keeps slot 0 and needs no bookkeeping. Atoms touch the
        // walls independently, so the fast ones form batches of their own.
        let nslow = match blocks {
            Some(bl) => {
                bl.classify(a.x, a.radius, &mut sv.code, &mut sv.dist);
                let ns = sv.split(bl.members[0].off, ncs, walls, inside);
                assert!(
                    first.is_none() || fc.len() <= MAX_CHUNK,
                    "a chunk the dense pass covers"
                );
                let dense = dense_kernel_for(update, model.limit_damping, first.is_some());
                let add = first.unwrap_or_default();
                dense(model, sv, &a, (&mut *fc, &mut *tc, &mut *shear), add, dt);
                ns
            }
            None => {
                assert!(first.is_none(), "only the dense pass adds a force first");
                for li in 0..fc.len() {
                    sv.slow[li] = li as u32;
                }
                fc.len()
            }
        };
        for s in 0..nslow {
            let li = sv.slow[s] as usize;
            let xi = &a.x[li];
            let nc = match blocks {
                Some(bl) => match bl.contacts(xi, a.radius[li], &mut contacts) {
                    None => {
                        if inside[li] {
                            inside[li] = false;
                            exit[li] = if bl.exits_through_opening(xi) {
                                EXIT_OPENING
                            } else {
                                EXIT_WALL
                            };
                        }
                        continue;
                    }
                    Some(nc) => {
                        inside[li] = true;
                        nc
                    }
                },
                None => {
                    if !region.matches(xi, false) {
                        continue;
                    }
                    generic.clear();
                    let nc = region.surface(xi, a.radius[li], false, generic);
                    for (k, g) in generic.iter().enumerate().take(contacts.len()) {
                        contacts[k] = *g;
                    }
                    nc
                }
            };
            if nc > tmax {
                ok = false;
                continue;
            }
            if nc == 0 {
                ncs[li] = 0;
                continue;
            }
            let cs = &contacts[..nc];
            let mut slots = Slots {
                walls: &mut *walls,
                shear: &mut *shear,
                stride,
                li,
            };
            let mut c2r = [0usize; MAX_SLOTS];
            if nc == 1 {
                let iwall = cs[0].iwall as u8;
                if ncs[li] == 0 {
                    ncs[li] = 1;
                    slots.set(0, iwall, [0.0; 3]);
                } else if ncs[li] > 1 || iwall != slots.wall(0) {
                    update_contacts(&mut ncs[li], &mut slots, cs, &mut c2r);
                }
            } else {
                update_contacts(&mut ncs[li], &mut slots, cs, &mut c2r);
            }
            if b.n + nc > BATCH {
                flush(b, fc, tc, shear);
            }
            for (ic, ct) in cs.iter().enumerate() {
                // LAMMPS indexes history by c2r[contact], so do we.
                let slot = c2r[ic] * stride + li;
                let state = (a.v[li], a.omega[li], shear[slot]);
                b.push((li, slot), ct, state, a.radius[li], a.rmass[li]);
            }
        }
        flush(b, fc, tc, shear);
        ok
    }
}

/// One atom's history slots inside its chunk's slot-major arrays.
pub(super) struct Slots<'a> {
    pub(super) walls: &'a mut [u8],
    pub(super) shear: &'a mut [[f64; 3]],
    /// Slot k at `k * stride + li`.
    pub(super) stride: usize,
    pub(super) li: usize,
}

impl Slots<'_> {
    fn wall(&self, k: usize) -> u8 {
        self.walls[k * self.stride + self.li]
    }
    fn set(&mut self, k: usize, wall: u8, shear: [f64; 3]) {
        self.walls[k * self.stride + self.li] = wall;
        self.shear[k * self.stride + self.li] = shear;
    }
    fn copy(&mut self, to: usize, from: usize) {
        let (t, f) = (to * self.stride + self.li, from * self.stride + self.li);
        self.walls[t] = self.walls[f];
        self.shear[t] = self.shear[f];
    }
}

/// `FixWallGranRegion::update_contacts`: drop slots whose wall is no longer
/// touched (moving the last slot into the gap), add zeroed slots for new
/// walls, and record in `c2r` the slot/contact correspondence.
pub(super) fn update_contacts(
    ncontact: &mut u8,
    slots: &mut Slots,
    contacts: &[Contact],
    c2r: &mut [usize; MAX_SLOTS],
) {
    let mut iold = 0;
    while iold < *ncontact as usize {
        let keep = contacts.iter().any(|c| c.iwall as u8 == slots.wall(iold));
        if !keep {
            let ilast = *ncontact as usize - 1;
            slots.copy(iold, ilast);
            *ncontact -= 1;
        } else {
            iold += 1;
        }
    }
    let nold = *ncontact as usize;
    for (inew, c) in contacts.iter().enumerate() {
        let iwall = c.iwall as u8;
        match (0..nold).find(|&m| slots.wall(m) == iwall) {
            Some(m) => c2r[m] = inew,
            None => {
                let iadd = *ncontact as usize;
                c2r[iadd] = inew;
                slots.set(iadd, iwall, [0.0; 3]);
                *ncontact += 1;
            }
        }
    }
}
