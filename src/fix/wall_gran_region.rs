//! `fix ID group wall/gran/region hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping] region RID`.
//!
//! Each sphere inside the region feels a Hertzian contact with every
//! region surface within one radius, with shear history kept per surface
//! ("wall") exactly as LAMMPS 29Sep2021 keeps it: up to `tmax` slots per
//! atom, matched to the current contacts by wall index, including the
//! slot/contact mapping of `FixWallGranRegion::update_contacts`.

use crate::pair::gran_hertz_history::{tangential, GranHertzHistory};
use crate::region::{Contact, Region, Shape};
use rayon::prelude::*;

/// Per-atom contact history with `tmax` slots per atom, moved with the
/// atoms when they are sorted. Flat arrays: slot k of atom i is `i*tmax+k`.
#[derive(Clone, Debug, Default)]
pub struct WallHistory {
    pub tmax: usize,
    pub ncontact: Vec<u8>,
    pub walls: Vec<u8>,
    pub shear: Vec<[f64; 3]>,
    /// How each atom last left the region: 0 never (or still inside),
    /// EXIT_OPENING through an opening of a union, EXIT_WALL through a wall.
    pub exit: Vec<u8>,
    /// Was the atom inside the region at the last evaluation?
    pub inside: Vec<bool>,
}

pub const EXIT_OPENING: u8 = 1;
pub const EXIT_WALL: u8 = 2;

/// Most history slots per atom this engine keeps (a union of eight blocks).
pub const MAX_SLOTS: usize = 24;

impl WallHistory {
    fn new(tmax: usize, n: usize) -> Self {
        Self {
            tmax,
            ncontact: vec![0; n],
            walls: vec![0; n * tmax],
            shear: vec![[0.0; 3]; n * tmax],
            exit: vec![0; n],
            inside: vec![false; n],
        }
    }
}

/// The region as flat blocks, when it is a block or a union of blocks, all
/// `side in` (the thesis's silo): contacts are then found without the
/// general region machinery.
#[derive(Clone, Debug)]
struct Blocks {
    /// (lo, hi, wall index offset) per member.
    members: Vec<([f64; 3], [f64; 3], usize)>,
}

impl Blocks {
    fn of(region: &Region) -> Option<Blocks> {
        if !region.interior {
            return None;
        }
        match &region.shape {
            Shape::Block(b) => Some(Blocks {
                members: vec![(b.lo, b.hi, 0)],
            }),
            Shape::Union(u) => {
                let mut members = Vec::new();
                let mut off = 0;
                for m in &u.members {
                    match &m.shape {
                        Shape::Block(b) if m.interior => members.push((b.lo, b.hi, off)),
                        _ => return None,
                    }
                    off += m.cmax();
                }
                Some(Blocks { members })
            }
        }
    }

    /// How a point just outside the region left it: through the member
    /// surface nearest to it, an opening if another member covers that
    /// surface point, else a wall.
    fn exit_kind(&self, x: &[f64; 3]) -> u8 {
        let mut best = (f64::INFINITY, [0.0; 3], 0usize);
        for (m, (lo, hi, _)) in self.members.iter().enumerate() {
            let p = [
                x[0].clamp(lo[0], hi[0]),
                x[1].clamp(lo[1], hi[1]),
                x[2].clamp(lo[2], hi[2]),
            ];
            let d = (0..3).map(|k| (x[k] - p[k]).powi(2)).sum::<f64>();
            if d < best.0 {
                best = (d, p, m);
            }
        }
        let (_, p, m) = best;
        let covered = self
            .members
            .iter()
            .enumerate()
            .any(|(o, (l, h, _))| o != m && Self::inside(l, h, &p));
        if covered {
            EXIT_OPENING
        } else {
            EXIT_WALL
        }
    }

    #[inline]
    fn inside(lo: &[f64; 3], hi: &[f64; 3], x: &[f64; 3]) -> bool {
        x[0] >= lo[0]
            && x[0] <= hi[0]
            && x[1] >= lo[1]
            && x[1] <= hi[1]
            && x[2] >= lo[2]
            && x[2] <= hi[2]
    }

    /// `Region::match` then `Region::surface`, as the block and union
    /// styles compute them; None when the point is outside the region.
    #[inline]
    fn contacts(
        &self,
        x: &[f64; 3],
        cutoff: f64,
        out: &mut [Contact; MAX_SLOTS * 2],
    ) -> Option<usize> {
        if !self
            .members
            .iter()
            .any(|(lo, hi, _)| Self::inside(lo, hi, x))
        {
            return None;
        }
        let single = self.members.len() == 1;
        let mut n = 0;
        for (mi, (lo, hi, off)) in self.members.iter().enumerate() {
            if !Self::inside(lo, hi, x) {
                continue;
            }
            for d in 0..3 {
                for side in 0..2 {
                    let delta = if side == 0 {
                        x[d] - lo[d]
                    } else {
                        hi[d] - x[d]
                    };
                    if delta >= cutoff {
                        continue;
                    }
                    let mut del = [0.0; 3];
                    del[d] = if side == 0 { delta } else { -delta };
                    if !single {
                        let s = [x[0] - del[0], x[1] - del[1], x[2] - del[2]];
                        let covered = self
                            .members
                            .iter()
                            .enumerate()
                            .any(|(mj, (l, h, _))| mj != mi && Self::inside(l, h, &s));
                        if covered {
                            continue;
                        }
                    }
                    if n < out.len() {
                        out[n] = Contact {
                            r: delta,
                            del,
                            radius: 0.0,
                            iwall: off + 2 * d + side,
                        };
                    }
                    n += 1;
                }
            }
        }
        Some(n)
    }
}

#[derive(Clone, Debug)]
pub struct WallGranRegion {
    pub id: String,
    pub model: GranHertzHistory,
    pub region: Region,
    pub tmax: usize,
    pub history: WallHistory,
    blocks: Option<Blocks>,
}

/// Atoms per task: fixed, so results do not depend on the thread count.
const ATOMS_PER_CHUNK: usize = 2048;
/// Contacts per batch of the vectorised kernel.
const BATCH: usize = 64;

/// Structure-of-arrays inputs and outputs of one batch of wall contacts.
struct Batch {
    n: usize,
    atom: [u32; BATCH],
    slot: [u32; BATCH],
    del: [[f64; BATCH]; 3],
    r: [f64; BATCH],
    crad: [f64; BATCH],
    v: [[f64; BATCH]; 3],
    w: [[f64; BATCH]; 3],
    radius: [f64; BATCH],
    meff: [f64; BATCH],
    h: [[f64; BATCH]; 3],
    f: [[f64; BATCH]; 3],
    tor: [[f64; BATCH]; 3],
}

impl Batch {
    fn new() -> Box<Self> {
        Box::new(Batch {
            n: 0,
            atom: [0; BATCH],
            slot: [0; BATCH],
            del: [[0.0; BATCH]; 3],
            r: [0.0; BATCH],
            crad: [0.0; BATCH],
            v: [[0.0; BATCH]; 3],
            w: [[0.0; BATCH]; 3],
            radius: [0.0; BATCH],
            meff: [0.0; BATCH],
            h: [[0.0; BATCH]; 3],
            f: [[0.0; BATCH]; 3],
            tor: [[0.0; BATCH]; 3],
        })
    }
}

/// `FixWallGran::hertz_history` over a batch, branch-free so it vectorises; every lane
/// does the IEEE operations of LAMMPS's scalar code, in its order.
#[inline(never)]
fn batch_kernel<const UPDATE: bool, const LIMIT: bool>(
    p: &GranHertzHistory,
    b: &mut Batch,
    dt: f64,
) {
    let (kn, gamman) = (p.kn, p.gamman);
    for k in 0..b.n {
        let (dx, dy, dz) = (b.del[0][k], b.del[1][k], b.del[2][k]);
        let rsq = b.r[k] * b.r[k];
        let r = rsq.sqrt();
        let rinv = 1.0 / r;
        let rsqinv = 1.0 / rsq;
        let (vr1, vr2, vr3) = (b.v[0][k], b.v[1][k], b.v[2][k]);
        let vnnr = vr1 * dx + vr2 * dy + vr3 * dz;
        let vt1 = vr1 - dx * vnnr / rsq;
        let vt2 = vr2 - dy * vnnr / rsq;
        let vt3 = vr3 - dz * vnnr / rsq;
        let radius = b.radius[k];
        let wr1 = radius * b.w[0][k] * rinv;
        let wr2 = radius * b.w[1][k] * rinv;
        let wr3 = radius * b.w[2][k] * rinv;
        let meff = b.meff[k];
        let damp = meff * gamman * vnnr * rsqinv;
        let mut ccel = kn * (radius - r) * rinv - damp;
        let crad = b.crad[k];
        let flat = ((radius - r) * radius).sqrt();
        let curved = ((radius - r) * radius * crad / (crad + radius)).sqrt();
        let polyhertz = if crad == 0.0 { flat } else { curved };
        ccel *= polyhertz;
        let (h, f, tor) = tangential::<UPDATE, LIMIT>(
            p,
            [dx, dy, dz],
            r,
            rinv,
            rsqinv,
            [vt1, vt2, vt3],
            [wr1, wr2, wr3],
            [b.h[0][k], b.h[1][k], b.h[2][k]],
            meff,
            polyhertz,
            ccel,
            dt,
        );
        for d in 0..3 {
            b.h[d][k] = h[d];
            b.f[d][k] = f[d];
            b.tor[d][k] = tor[d];
        }
    }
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
            history: WallHistory::new(tmax, natoms),
            blocks,
        })
    }

    /// Add wall forces and torques. `update` is false during run setup.
    #[allow(clippy::too_many_arguments)]
    pub fn post_force(
        &mut self,
        x: &[[f64; 3]],
        v: &[[f64; 3]],
        omega: &[[f64; 3]],
        radius: &[f64],
        rmass: &[f64],
        f: &mut [[f64; 3]],
        torque: &mut [[f64; 3]],
        dt: f64,
        update: bool,
    ) -> Result<(), String> {
        let (region, blocks, model, tmax) = (&self.region, &self.blocks, &self.model, self.tmax);
        let kernel = match (update, model.limit_damping) {
            (true, false) => batch_kernel::<true, false>,
            (false, false) => batch_kernel::<false, false>,
            (true, true) => batch_kernel::<true, true>,
            (false, true) => batch_kernel::<false, true>,
        };
        let h = &mut self.history;
        let too_many = std::sync::atomic::AtomicBool::new(false);
        let c = ATOMS_PER_CHUNK;
        f.par_chunks_mut(c)
            .zip(torque.par_chunks_mut(c))
            .zip(h.ncontact.par_chunks_mut(c))
            .zip(h.walls.par_chunks_mut(c * tmax))
            .zip(h.shear.par_chunks_mut(c * tmax))
            .zip(h.inside.par_chunks_mut(c))
            .zip(h.exit.par_chunks_mut(c))
            .enumerate()
            .for_each(
                |(chunk, ((((((fc, tc), ncs), walls), shear), inside), exit))| {
                    let a0 = chunk * c;
                    let mut b = Batch::new();
                    let mut contacts = [Contact::default(); MAX_SLOTS * 2];
                    let mut generic = Vec::new();
                    let flush = |b: &mut Batch,
                                 fc: &mut [[f64; 3]],
                                 tc: &mut [[f64; 3]],
                                 shear: &mut [[f64; 3]]| {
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
                    for li in 0..fc.len() {
                        let i = a0 + li;
                        let nc = match blocks {
                            Some(bl) => match bl.contacts(&x[i], radius[i], &mut contacts) {
                                None => {
                                    if inside[li] {
                                        inside[li] = false;
                                        exit[li] = bl.exit_kind(&x[i]);
                                    }
                                    continue;
                                }
                                Some(nc) => {
                                    inside[li] = true;
                                    nc
                                }
                            },
                            None => {
                                if !region.matches(&x[i], false) {
                                    continue;
                                }
                                generic.clear();
                                let nc = region.surface(&x[i], radius[i], false, &mut generic);
                                for (k, g) in generic.iter().enumerate().take(contacts.len()) {
                                    contacts[k] = *g;
                                }
                                nc
                            }
                        };
                        if nc > tmax {
                            too_many.store(true, std::sync::atomic::Ordering::Relaxed);
                            continue;
                        }
                        if nc == 0 {
                            ncs[li] = 0;
                            continue;
                        }
                        let cs = &contacts[..nc];
                        let hw = &mut walls[li * tmax..(li + 1) * tmax];
                        let hs = &mut shear[li * tmax..(li + 1) * tmax];
                        let mut c2r = [0usize; MAX_SLOTS];
                        if nc == 1 {
                            let iwall = cs[0].iwall as u8;
                            if ncs[li] == 0 {
                                ncs[li] = 1;
                                hw[0] = iwall;
                                hs[0] = [0.0; 3];
                            } else if ncs[li] > 1 || iwall != hw[0] {
                                update_contacts(&mut ncs[li], hw, hs, cs, &mut c2r);
                            }
                        } else {
                            update_contacts(&mut ncs[li], hw, hs, cs, &mut c2r);
                        }
                        if b.n + nc > BATCH {
                            flush(&mut b, fc, tc, shear);
                        }
                        for (ic, ct) in cs.iter().enumerate() {
                            // LAMMPS indexes history by c2r[contact], so do we.
                            let slot = li * tmax + c2r[ic];
                            let k = b.n;
                            b.atom[k] = li as u32;
                            b.slot[k] = slot as u32;
                            for d in 0..3 {
                                b.del[d][k] = ct.del[d];
                                b.v[d][k] = v[i][d];
                                b.w[d][k] = omega[i][d];
                                b.h[d][k] = shear[slot][d];
                            }
                            b.r[k] = ct.r;
                            b.crad[k] = ct.radius;
                            b.radius[k] = radius[i];
                            b.meff[k] = rmass[i];
                            b.n += 1;
                        }
                    }
                    flush(&mut b, fc, tc, shear);
                },
            );
        if too_many.into_inner() {
            return Err("Too many wall/gran/region contacts for one particle".into());
        }
        Ok(())
    }

    /// Reorder per-atom history with the atoms (new k = old order[k]).
    pub fn gather(&mut self, order: &[usize]) {
        let t = self.tmax;
        let h = &self.history;
        let mut n = WallHistory::new(t, order.len());
        for (k, &o) in order.iter().enumerate() {
            n.ncontact[k] = h.ncontact[o];
            n.walls[k * t..(k + 1) * t].copy_from_slice(&h.walls[o * t..(o + 1) * t]);
            n.shear[k * t..(k + 1) * t].copy_from_slice(&h.shear[o * t..(o + 1) * t]);
            n.exit[k] = h.exit[o];
            n.inside[k] = h.inside[o];
        }
        self.history = n;
    }

    /// Atoms created since the fix was defined start with no wall contacts.
    pub fn grow(&mut self, n: usize) {
        let t = self.tmax;
        let h = &mut self.history;
        h.ncontact.resize(n, 0);
        h.walls.resize(n * t, 0);
        h.shear.resize(n * t, [0.0; 3]);
        h.exit.resize(n, 0);
        h.inside.resize(n, false);
    }
}

/// `FixWallGranRegion::update_contacts`: drop slots whose wall is no longer
/// touched (moving the last slot into the gap), add zeroed slots for new
/// walls, and record in `c2r` the slot/contact correspondence.
fn update_contacts(
    ncontact: &mut u8,
    walls: &mut [u8],
    shear: &mut [[f64; 3]],
    contacts: &[Contact],
    c2r: &mut [usize; MAX_SLOTS],
) {
    let mut iold = 0;
    while iold < *ncontact as usize {
        let keep = contacts.iter().any(|c| c.iwall as u8 == walls[iold]);
        if !keep {
            let ilast = *ncontact as usize - 1;
            shear[iold] = shear[ilast];
            walls[iold] = walls[ilast];
            *ncontact -= 1;
        } else {
            iold += 1;
        }
    }
    let nold = *ncontact as usize;
    for (inew, c) in contacts.iter().enumerate() {
        let iwall = c.iwall as u8;
        match (0..nold).find(|&m| walls[m] == iwall) {
            Some(m) => c2r[m] = inew,
            None => {
                let iadd = *ncontact as usize;
                c2r[iadd] = inew;
                shear[iadd] = [0.0; 3];
                walls[iadd] = iwall;
                *ncontact += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resting_sphere_on_flat_wall() {
        let p = GranHertzHistory::new(1.0e4, None, 0.0, None, 0.5, 1, false).unwrap();
        let mut b = Batch::new();
        b.n = 1;
        b.del[2][0] = 0.45;
        b.r[0] = 0.45;
        b.radius[0] = 0.5;
        b.meff[0] = 1.0;
        batch_kernel::<true, false>(&p, &mut b, 1e-4);
        // F = kn * delta * sqrt(delta * R) for a flat wall.
        let delta: f64 = 0.05;
        let expect = 1.0e4 * delta * (delta * 0.5).sqrt();
        assert!((b.f[2][0] - expect).abs() < 1e-12 * expect);
        assert_eq!([b.f[0][0], b.f[1][0]], [0.0; 2]);
        assert_eq!([b.tor[0][0], b.tor[1][0], b.tor[2][0]], [0.0; 3]);
    }

    #[test]
    fn spinning_sphere_on_wall_feels_friction_against_its_spin() {
        // A sphere on a floor (del = +z) spinning with omega_y = 2: its
        // bottom point moves at omega x r = (-1, 0, 0). Friction opposes
        // that slip (force along +x, capped at mu |Fn|) and its torque
        // opposes the spin.
        let p = GranHertzHistory::new(1.0e4, None, 10.0, None, 0.5, 1, false).unwrap();
        let mut b = Batch::new();
        b.n = 1;
        b.del[2][0] = 0.45;
        b.r[0] = 0.45;
        b.radius[0] = 0.5;
        b.meff[0] = 0.52;
        b.w[1][0] = 2.0;
        for _ in 0..100 {
            batch_kernel::<true, false>(&p, &mut b, 1e-4);
        }
        let fnormal = b.f[2][0];
        let ft = b.f[0][0].hypot(b.f[1][0]);
        assert!(
            ft > 0.0 && ft <= 0.5 * fnormal * (1.0 + 1e-12),
            "{ft} vs {fnormal}"
        );
        assert!(b.f[0][0] > 0.0);
        // The fix applies torque -= radius * tor, so tor_y > 0 slows omega_y.
        assert!(b.tor[1][0] > 0.0);
    }

    #[test]
    fn slot_bookkeeping_like_lammps() {
        let mut nc = 1u8;
        let mut walls = [4u8, 0, 0];
        let mut shear = [[1.0, 2.0, 3.0], [0.0; 3], [0.0; 3]];
        let cs = [
            Contact {
                r: 0.4,
                del: [0.4, 0.0, 0.0],
                radius: 0.0,
                iwall: 0,
            },
            Contact {
                r: 0.4,
                del: [0.0, 0.0, 0.4],
                radius: 0.0,
                iwall: 4,
            },
        ];
        let mut c2r = [0; MAX_SLOTS];
        update_contacts(&mut nc, &mut walls, &mut shear, &cs, &mut c2r);
        assert_eq!(nc, 2);
        assert_eq!(&walls[..2], &[4, 0]);
        // Contact 0 (wall 0) uses slot c2r[0] = 1, contact 1 (wall 4) slot 0.
        assert_eq!(c2r[0], 1);
        assert_eq!(c2r[1], 0);
        assert_eq!(shear[0], [1.0, 2.0, 3.0]);
        assert_eq!(shear[1], [0.0; 3]);
    }
}
