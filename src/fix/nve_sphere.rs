//! `fix ID group nve/sphere`: velocity-Verlet for translation and rotation
//! of solid spheres (moment of inertia 0.4 m r^2), as `FixNVESphere`.
//!
//! The half-steps work on one chunk of atoms at a time, so the run loop can
//! do them in the same sweep as the wall forces; they also do the per-step
//! checks that would otherwise sweep the atoms again: the fastest speed (a
//! bound on how far atoms have moved, for the neighbor-list triggers) and
//! whether anything has gone non-finite.

use crate::engine::CHUNK;
use rayon::prelude::*;

#[derive(Clone, Debug)]
pub struct NveSphere {
    pub id: String,
}

const INERTIA: f64 = 0.4;

/// The step factors of `FixNVESphere::init`.
#[derive(Clone, Copy, Debug)]
pub struct HalfStep {
    dtv: f64,
    dtf: f64,
    dtfrotate: f64,
    /// `dtf / m` and `dtfrotate / (r^2 m)` when every atom has the same
    /// radius and mass: the same divisions give the same doubles, once.
    uniform: Option<(f64, f64)>,
}

impl HalfStep {
    pub fn new(dt: f64) -> Self {
        let dtf = 0.5 * dt;
        Self {
            dtv: dt,
            dtf,
            dtfrotate: dtf / INERTIA,
            uniform: None,
        }
    }

    /// The same, for atoms that all have radius `r0` and mass `m0`.
    pub fn uniform(dt: f64, (r0, m0): (f64, f64)) -> Self {
        let h = Self::new(dt);
        Self {
            uniform: Some((h.dtf / m0, h.dtfrotate / (r0 * r0 * m0))),
            ..h
        }
    }

    #[inline(always)]
    fn factors(&self, radius: f64, rmass: f64) -> (f64, f64) {
        match self.uniform {
            Some(u) => u,
            None => (self.dtf / rmass, self.dtfrotate / (radius * radius * rmass)),
        }
    }
}

/// What a first half-step saw: the largest squared speed after the kick
/// (each atom moved by at most `dt` times that speed) and whether a
/// position became non-finite.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Moved {
    pub vmax2: f64,
    pub nonfinite: bool,
}

impl Moved {
    pub fn merge(a: Moved, b: Moved) -> Moved {
        Moved {
            vmax2: a.vmax2.max(b.vmax2),
            nonfinite: a.nonfinite || b.nonfinite,
        }
    }
}

/// Per-atom state a first half-step advances: position, velocity, spin.
pub type State<'a> = (&'a mut [[f64; 3]], &'a mut [[f64; 3]], &'a mut [[f64; 3]]);

/// Per-atom inputs of a half-step: force, torque, radius, mass.
pub type Inputs<'a> = (&'a [[f64; 3]], &'a [[f64; 3]], &'a [f64], &'a [f64]);

/// First half-step of one chunk: kick, drift, spin kick.
pub fn initial_chunk(h: &HalfStep, (x, v, w): State, (f, torque, radius, rmass): Inputs) -> Moved {
    let (mut vmax2, mut bad) = (0.0f64, false);
    for k in 0..x.len() {
        // Locals, written back whole: reading back halves of just-stored
        // vectors would stall store forwarding.
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        let (fk, tk) = (f[k], torque[k]);
        let vk = v[k];
        let vn = [
            vk[0] + dtfm * fk[0],
            vk[1] + dtfm * fk[1],
            vk[2] + dtfm * fk[2],
        ];
        let xk = x[k];
        let xn = [
            xk[0] + h.dtv * vn[0],
            xk[1] + h.dtv * vn[1],
            xk[2] + h.dtv * vn[2],
        ];
        let wk = w[k];
        w[k] = [
            wk[0] + dtirotate * tk[0],
            wk[1] + dtirotate * tk[1],
            wk[2] + dtirotate * tk[2],
        ];
        v[k] = vn;
        x[k] = xn;
        // A plain compare (not f64::max) keeps the loop-carried chain
        // short; a NaN speed is caught by the position test below.
        let s = vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2];
        vmax2 = if s > vmax2 { s } else { vmax2 };
        bad |= !(xn[0] + xn[1] + xn[2]).is_finite();
    }
    Moved {
        vmax2,
        nonfinite: bad,
    }
}

/// Second half-step of one chunk. An atom whose force or velocity is not
/// finite is left as it is, so that the error report sees what went wrong;
/// returns whether there was one.
pub fn final_chunk(
    h: &HalfStep,
    (v, w): (&mut [[f64; 3]], &mut [[f64; 3]]),
    (f, torque, radius, rmass): Inputs,
) -> bool {
    let mut bad = false;
    for k in 0..v.len() {
        let (fk, tk, vk) = (f[k], torque[k], v[k]);
        // A finite sum proves every term finite; only then is the full test needed.
        let ok = (fk[0] + fk[1] + fk[2] + vk[0] + vk[1] + vk[2]).is_finite()
            || fk.iter().chain(vk.iter()).all(|c| c.is_finite());
        if !ok {
            bad = true;
            continue;
        }
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        v[k] = [
            vk[0] + dtfm * fk[0],
            vk[1] + dtfm * fk[1],
            vk[2] + dtfm * fk[2],
        ];
        let wk = w[k];
        w[k] = [
            wk[0] + dtirotate * tk[0],
            wk[1] + dtirotate * tk[1],
            wk[2] + dtirotate * tk[2],
        ];
    }
    bad
}

/// [`final_chunk`] then [`initial_chunk`] of one chunk in one pass, atom
/// by atom (the same operations, so the same bits, with the chunk read
/// once). An atom whose force or velocity is not finite is left as it is
/// and reported, as `final_chunk` does (the run then stops).
pub fn final_then_initial_chunk(
    h: &HalfStep,
    (x, v, w): State,
    (f, torque, radius, rmass): Inputs,
) -> (bool, Moved) {
    let (mut vmax2, mut bad, mut nonfinite) = (0.0f64, false, false);
    for k in 0..x.len() {
        let (fk, tk, vk) = (f[k], torque[k], v[k]);
        let ok = (fk[0] + fk[1] + fk[2] + vk[0] + vk[1] + vk[2]).is_finite()
            || fk.iter().chain(vk.iter()).all(|c| c.is_finite());
        if !ok {
            bad = true;
            continue;
        }
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        let vh = [
            vk[0] + dtfm * fk[0],
            vk[1] + dtfm * fk[1],
            vk[2] + dtfm * fk[2],
        ];
        let vn = [
            vh[0] + dtfm * fk[0],
            vh[1] + dtfm * fk[1],
            vh[2] + dtfm * fk[2],
        ];
        let xk = x[k];
        let xn = [
            xk[0] + h.dtv * vn[0],
            xk[1] + h.dtv * vn[1],
            xk[2] + h.dtv * vn[2],
        ];
        let wk = w[k];
        let wh = [
            wk[0] + dtirotate * tk[0],
            wk[1] + dtirotate * tk[1],
            wk[2] + dtirotate * tk[2],
        ];
        w[k] = [
            wh[0] + dtirotate * tk[0],
            wh[1] + dtirotate * tk[1],
            wh[2] + dtirotate * tk[2],
        ];
        v[k] = vn;
        x[k] = xn;
        let s = vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2];
        vmax2 = if s > vmax2 { s } else { vmax2 };
        nonfinite |= !(xn[0] + xn[1] + xn[2]).is_finite();
    }
    (bad, Moved { vmax2, nonfinite })
}

impl NveSphere {
    /// First half-step (`FixNVESphere::initial_integrate`) of all atoms, as
    /// its own sweep (the run loop otherwise does it chunk by chunk, with
    /// [`final_chunk`], in the sweep after the pair pass).
    #[allow(clippy::too_many_arguments)]
    pub fn initial_integrate(
        &self,
        h: &HalfStep,
        x: &mut [[f64; 3]],
        v: &mut [[f64; 3]],
        omega: &mut [[f64; 3]],
        f: &[[f64; 3]],
        torque: &[[f64; 3]],
        radius: &[f64],
        rmass: &[f64],
    ) -> Moved {
        x.par_chunks_mut(CHUNK)
            .zip(v.par_chunks_mut(CHUNK))
            .zip(omega.par_chunks_mut(CHUNK))
            .enumerate()
            .map(|(c, ((xc, vc), wc))| {
                let r = c * CHUNK..c * CHUNK + xc.len();
                initial_chunk(
                    h,
                    (xc, vc, wc),
                    (
                        &f[r.clone()],
                        &torque[r.clone()],
                        &radius[r.clone()],
                        &rmass[r],
                    ),
                )
            })
            .reduce(Moved::default, Moved::merge)
    }
}
