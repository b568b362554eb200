//! `fix ID group wall/gran/region hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping] region RID`.
//!
//! Each sphere inside the region feels a Hertzian contact with every
//! region surface within one radius, with shear history kept per surface
//! ("wall") exactly as LAMMPS 29Sep2021 keeps it: up to `tmax` slots per
//! atom, matched to the current contacts by wall index, including the
//! slot/contact mapping of `FixWallGranRegion::update_contacts`.

use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::{Contact, Region};
use rayon::prelude::*;

/// Per-atom contact history, moved with the atoms when they are sorted.
#[derive(Clone, Debug)]
pub struct WallHistory {
    pub ncontact: u8,
    pub walls: [u8; MAX_SLOTS],
    pub shear: [[f64; 3]; MAX_SLOTS],
}

/// Enough history slots for a union of four blocks.
pub const MAX_SLOTS: usize = 12;

impl Default for WallHistory {
    fn default() -> Self {
        Self {
            ncontact: 0,
            walls: [0; MAX_SLOTS],
            shear: [[0.0; 3]; MAX_SLOTS],
        }
    }
}

#[derive(Clone, Debug)]
pub struct WallGranRegion {
    pub id: String,
    pub model: GranHertzHistory,
    pub region: Region,
    pub tmax: usize,
    pub history: Vec<WallHistory>,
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
        Ok(Self {
            id,
            model,
            region,
            tmax,
            history: vec![WallHistory::default(); natoms],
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
        let region = &self.region;
        let model = &self.model;
        let tmax = self.tmax;
        let too_many = std::sync::atomic::AtomicBool::new(false);
        self.history
            .par_iter_mut()
            .zip(f.par_iter_mut())
            .zip(torque.par_iter_mut())
            .enumerate()
            .for_each_init(
                || Vec::with_capacity(16),
                |contacts, (i, ((h, fi), ti))| {
                    if !region.matches(&x[i], false) {
                        return;
                    }
                    contacts.clear();
                    let nc = region.surface(&x[i], radius[i], false, contacts);
                    if nc > tmax {
                        too_many.store(true, std::sync::atomic::Ordering::Relaxed);
                        return;
                    }
                    if nc == 0 {
                        h.ncontact = 0;
                        return;
                    }
                    let mut c2r = [0usize; MAX_SLOTS];
                    if nc == 1 {
                        let iwall = contacts[0].iwall as u8;
                        if h.ncontact == 0 {
                            h.ncontact = 1;
                            h.walls[0] = iwall;
                            h.shear[0] = [0.0; 3];
                        } else if h.ncontact > 1 || iwall != h.walls[0] {
                            update_contacts(h, contacts, &mut c2r);
                        }
                    } else {
                        update_contacts(h, contacts, &mut c2r);
                    }
                    for (ic, c) in contacts.iter().enumerate() {
                        // LAMMPS indexes history by c2r[contact], so do we.
                        let slot = c2r[ic];
                        hertz_history(
                            model,
                            c,
                            v[i],
                            omega[i],
                            radius[i],
                            rmass[i],
                            &mut h.shear[slot],
                            fi,
                            ti,
                            dt,
                            update,
                        );
                    }
                },
            );
        if too_many.into_inner() {
            return Err("Too many wall/gran/region contacts for one particle".into());
        }
        Ok(())
    }

    /// Reorder per-atom history with the atoms (new k = old order[k]).
    pub fn gather(&mut self, order: &[usize]) {
        self.history = order.iter().map(|&k| self.history[k].clone()).collect();
    }

    /// New atoms start with no wall contacts.
    pub fn grow(&mut self, n: usize) {
        self.history.resize(n, WallHistory::default());
    }
}

/// `FixWallGranRegion::update_contacts`: drop slots whose wall is no longer
/// touched (moving the last slot into the gap), add zeroed slots for new
/// walls, and record in `c2r` the slot/contact correspondence.
fn update_contacts(h: &mut WallHistory, contacts: &[Contact], c2r: &mut [usize; MAX_SLOTS]) {
    let mut iold = 0;
    while iold < h.ncontact as usize {
        let keep = contacts.iter().any(|c| c.iwall as u8 == h.walls[iold]);
        if !keep {
            let ilast = h.ncontact as usize - 1;
            h.shear[iold] = h.shear[ilast];
            h.walls[iold] = h.walls[ilast];
            h.ncontact -= 1;
        } else {
            iold += 1;
        }
    }
    let nold = h.ncontact as usize;
    for (inew, c) in contacts.iter().enumerate() {
        let iwall = c.iwall as u8;
        match (0..nold).find(|&m| h.walls[m] == iwall) {
            Some(m) => c2r[m] = inew,
            None => {
                let iadd = h.ncontact as usize;
                c2r[iadd] = inew;
                h.shear[iadd] = [0.0; 3];
                h.walls[iadd] = iwall;
                h.ncontact += 1;
            }
        }
    }
}

/// `FixWallGran::hertz_history` for one sphere-surface contact.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn hertz_history(
    p: &GranHertzHistory,
    c: &Contact,
    v: [f64; 3],
    omega: [f64; 3],
    radius: f64,
    meff: f64,
    history: &mut [f64; 3],
    f: &mut [f64; 3],
    torque: &mut [f64; 3],
    dt: f64,
    update: bool,
) {
    let [dx, dy, dz] = c.del;
    let rsq = c.r * c.r;
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;

    // Static walls: the wall velocity is zero.
    let vr1 = v[0];
    let vr2 = v[1];
    let vr3 = v[2];
    let vnnr = vr1 * dx + vr2 * dy + vr3 * dz;
    let vn1 = dx * vnnr / rsq;
    let vn2 = dy * vnnr / rsq;
    let vn3 = dz * vnnr / rsq;
    let vt1 = vr1 - vn1;
    let vt2 = vr2 - vn2;
    let vt3 = vr3 - vn3;

    let wr1 = radius * omega[0] * rinv;
    let wr2 = radius * omega[1] * rinv;
    let wr3 = radius * omega[2] * rinv;

    let damp = meff * p.gamman * vnnr * rsqinv;
    let mut ccel = p.kn * (radius - r) * rinv - damp;
    let polyhertz = if c.radius == 0.0 {
        ((radius - r) * radius).sqrt()
    } else {
        ((radius - r) * radius * c.radius / (c.radius + radius)).sqrt()
    };
    ccel *= polyhertz;
    if p.limit_damping && ccel < 0.0 {
        ccel = 0.0;
    }

    let vtr1 = vt1 - (dz * wr2 - dy * wr3);
    let vtr2 = vt2 - (dx * wr3 - dz * wr1);
    let vtr3 = vt3 - (dy * wr1 - dx * wr2);

    if update {
        history[0] += vtr1 * dt;
        history[1] += vtr2 * dt;
        history[2] += vtr3 * dt;
    }
    let shrmag =
        (history[0] * history[0] + history[1] * history[1] + history[2] * history[2]).sqrt();
    let rsht = (history[0] * dx + history[1] * dy + history[2] * dz) * rsqinv;
    if update {
        history[0] -= rsht * dx;
        history[1] -= rsht * dy;
        history[2] -= rsht * dz;
    }

    let mgt = meff * p.gammat;
    let mut fs1 = -polyhertz * (p.kt * history[0] + mgt * vtr1);
    let mut fs2 = -polyhertz * (p.kt * history[1] + mgt * vtr2);
    let mut fs3 = -polyhertz * (p.kt * history[2] + mgt * vtr3);

    let fs = (fs1 * fs1 + fs2 * fs2 + fs3 * fs3).sqrt();
    let fnn = p.xmu * (ccel * r).abs();
    if fs > fnn {
        if shrmag != 0.0 {
            let s = fnn / fs;
            history[0] = s * (history[0] + mgt * vtr1 / p.kt) - mgt * vtr1 / p.kt;
            history[1] = s * (history[1] + mgt * vtr2 / p.kt) - mgt * vtr2 / p.kt;
            history[2] = s * (history[2] + mgt * vtr3 / p.kt) - mgt * vtr3 / p.kt;
            fs1 *= s;
            fs2 *= s;
            fs3 *= s;
        } else {
            fs1 = 0.0;
            fs2 = 0.0;
            fs3 = 0.0;
        }
    }

    f[0] += dx * ccel + fs1;
    f[1] += dy * ccel + fs2;
    f[2] += dz * ccel + fs3;

    let tor1 = rinv * (dy * fs3 - dz * fs2);
    let tor2 = rinv * (dz * fs1 - dx * fs3);
    let tor3 = rinv * (dx * fs2 - dy * fs1);
    torque[0] -= radius * tor1;
    torque[1] -= radius * tor2;
    torque[2] -= radius * tor3;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resting_sphere_on_flat_wall() {
        let p = GranHertzHistory::new(1.0e4, None, 0.0, None, 0.5, 1, false).unwrap();
        let c = Contact {
            r: 0.45,
            del: [0.0, 0.0, 0.45],
            radius: 0.0,
            iwall: 4,
        };
        let mut f = [0.0; 3];
        let mut t = [0.0; 3];
        let mut h = [0.0; 3];
        hertz_history(
            &p, &c, [0.0; 3], [0.0; 3], 0.5, 1.0, &mut h, &mut f, &mut t, 1e-4, true,
        );
        // F = kn * delta * sqrt(delta * R) for a flat wall.
        let delta: f64 = 0.05;
        let expect = 1.0e4 * delta * (delta * 0.5).sqrt();
        assert!((f[2] - expect).abs() < 1e-12 * expect);
        assert_eq!(t, [0.0; 3]);
    }

    #[test]
    fn slot_bookkeeping_like_lammps() {
        let mut h = WallHistory {
            ncontact: 1,
            ..Default::default()
        };
        h.walls[0] = 4;
        h.shear[0] = [1.0, 2.0, 3.0];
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
        update_contacts(&mut h, &cs, &mut c2r);
        assert_eq!(h.ncontact, 2);
        assert_eq!(&h.walls[..2], &[4, 0]);
        // Contact 0 (wall 0) uses slot c2r[0] = 1, contact 1 (wall 4) slot 0.
        assert_eq!(c2r[0], 1);
        assert_eq!(c2r[1], 0);
        assert_eq!(h.shear[0], [1.0, 2.0, 3.0]);
        assert_eq!(h.shear[1], [0.0; 3]);
    }
}
