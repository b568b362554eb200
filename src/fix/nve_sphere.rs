//! `fix ID group nve/sphere`: velocity-Verlet for translation and rotation
//! of solid spheres (moment of inertia 0.4 m r^2), as `FixNVESphere`.
//!
//! The half-steps work on one chunk of atoms at a time, so the run loop can
//! do them in the same sweep as the wall forces; they also do the per-step
//! checks that would otherwise sweep the atoms again: the fastest speed (a
//! bound on how far atoms have moved, for the neighbor-list triggers) and
//! whether anything has gone non-finite.

use super::Fix;
use crate::args::illegal;
use crate::engine::atoms::Atoms;
use crate::engine::MAX_CHUNK;
use rayon::prelude::*;

#[derive(Clone, Debug)]
pub struct NveSphere {
    pub id: String,
}

const INERTIA: f64 = 0.4;

impl NveSphere {
    /// `fix ID group nve/sphere [disc]` (3d only; no dipole updates).
    pub fn from_args(id: &str, args: &[&str]) -> Result<Self, String> {
        match args {
            [] => Ok(NveSphere { id: id.to_string() }),
            ["disc"] => Err("Fix nve/sphere disc requires 2d simulation".into()),
            ["update", "dipole"] | ["update", "dipole/dlm"] => {
                Err("fix nve/sphere update dipole is not supported by lmpgran".into())
            }
            _ => Err(illegal("fix nve/sphere")),
        }
    }
}

impl Fix for NveSphere {
    fn id(&self) -> &str {
        &self.id
    }
    fn style(&self) -> &'static str {
        "nve/sphere"
    }
    fn describe(&self) -> String {
        "velocity Verlet, solid spheres".into()
    }
    fn init(&self, atoms: &Atoms) -> Result<(), String> {
        if atoms.radius.contains(&0.0) {
            return Err("Fix nve/sphere requires extended particles".into());
        }
        Ok(())
    }
    fn integrates_spheres(&self) -> bool {
        true
    }
}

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

/// What a first half-step saw: the largest squared speed after the kick,
/// or a bound of it no more than three times as large (each atom moved by
/// at most `dt` times that speed), and whether a position became
/// non-finite.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

/// `y + a x` per component: a kick (velocity or spin by force or torque)
/// or a drift (position by velocity), in LAMMPS's operation order.
#[inline(always)]
fn step(y: [f64; 3], a: f64, x: [f64; 3]) -> [f64; 3] {
    [y[0] + a * x[0], y[1] + a * x[1], y[2] + a * x[2]]
}

/// Whether every component is finite.
#[inline(always)]
fn finite(c: &[f64; 3]) -> bool {
    c[0].is_finite() & c[1].is_finite() & c[2].is_finite()
}

/// First half-step of one chunk: kick, drift, spin kick.
pub fn initial_chunk(h: &HalfStep, (x, v, w): State, (f, torque, radius, rmass): Inputs) -> Moved {
    let (mut vmax2, mut bad) = (0.0f64, false);
    for k in 0..x.len() {
        // Locals, written back whole: reading back halves of just-stored
        // vectors would stall store forwarding.
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        let (fk, tk) = (f[k], torque[k]);
        let vn = step(v[k], dtfm, fk);
        let xn = step(x[k], h.dtv, vn);
        w[k] = step(w[k], dtirotate, tk);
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
        if !(finite(&fk) & finite(&vk)) {
            bad = true;
            continue;
        }
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        v[k] = step(vk, dtfm, fk);
        w[k] = step(w[k], dtirotate, tk);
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
    let n = [
        v.len(),
        w.len(),
        f.len(),
        torque.len(),
        radius.len(),
        rmass.len(),
    ]
    .into_iter()
    .fold(x.len(), usize::min);
    let mut out = Fused::default();
    let done = match h.uniform {
        Some(factors) => {
            let nb = n / BLOCK * BLOCK;
            let (xs, vs, ws) = (&mut x[..nb], &mut v[..nb], &mut w[..nb]);
            let inputs = (&f[..nb], &torque[..nb], &radius[..nb], &rmass[..nb]);
            uniform_blocks(h, factors, (xs, vs, ws), inputs, &mut out);
            nb
        }
        None => 0,
    };
    let r = done..n;
    final_then_initial_atoms(
        h,
        (&mut x[r.clone()], &mut v[r.clone()], &mut w[r.clone()]),
        (
            &f[r.clone()],
            &torque[r.clone()],
            &radius[r.clone()],
            &rmass[r],
        ),
        &mut out,
    );
    (
        out.bad,
        Moved {
            vmax2: out.vmax2,
            nonfinite: out.nonfinite,
        },
    )
}

/// Atoms per block of the uniform fused half-steps: 24 doubles of each
/// array, whole vectors.
const BLOCK: usize = 8;

/// What the fused half-steps found so far.
#[derive(Default)]
struct Fused {
    bad: bool,
    vmax2: f64,
    nonfinite: bool,
}

/// The fused half-steps atom by atom, with per-atom factors.
fn final_then_initial_atoms(
    h: &HalfStep,
    (x, v, w): State,
    (f, torque, radius, rmass): Inputs,
    out: &mut Fused,
) {
    let n = x.len();
    let (v, w, f, torque) = (&mut v[..n], &mut w[..n], &f[..n], &torque[..n]);
    let (radius, rmass) = (&radius[..n], &rmass[..n]);
    for k in 0..n {
        let (fk, tk, vk) = (f[k], torque[k], v[k]);
        // Branch-free (selects), so the loop vectorises: an atom with a
        // force or velocity that is not finite keeps its state.
        let ok = finite(&fk) & finite(&vk);
        let (dtfm, dtirotate) = h.factors(radius[k], rmass[k]);
        // The second half-step, then the next first one.
        let vn = step(step(vk, dtfm, fk), dtfm, fk);
        let (xk, wk) = (x[k], w[k]);
        let xn = step(xk, h.dtv, vn);
        let wn = step(step(wk, dtirotate, tk), dtirotate, tk);
        w[k] = if ok { wn } else { wk };
        v[k] = if ok { vn } else { vk };
        x[k] = if ok { xn } else { xk };
        out.bad |= !ok;
        let s = vn[0] * vn[0] + vn[1] * vn[1] + vn[2] * vn[2];
        out.vmax2 = if ok & (s > out.vmax2) { s } else { out.vmax2 };
        out.nonfinite |= ok & !(xn[0] + xn[1] + xn[2]).is_finite();
    }
}

/// The fused half-steps for atoms that all share one mass and radius, a
/// block of [`BLOCK`] atoms at a time: the factors are then the same for
/// every component, so each array is one run of doubles with the same
/// operation on each, which vectorises whole. A block with a force or
/// velocity that is not finite goes atom by atom instead (the run then
/// stops). Same operations in the same order as atom by atom, so the same
/// bits; the top speed is bounded by the largest square of each velocity
/// component, summed.
fn uniform_blocks(
    h: &HalfStep,
    (dtfm, dtirotate): (f64, f64),
    (x, v, w): State,
    (f, torque, radius, rmass): Inputs,
    out: &mut Fused,
) {
    const D: usize = 3 * BLOCK;
    let dtv = h.dtv;
    // Per place in the block (atom and component), kept across blocks:
    // the largest squared velocity component, and a non-finite position.
    let (mut top, mut far) = ([0.0f64; D], [false; D]);
    let blocks = x
        .as_flattened_mut()
        .as_chunks_mut::<D>()
        .0
        .iter_mut()
        .zip(v.as_flattened_mut().as_chunks_mut::<D>().0)
        .zip(w.as_flattened_mut().as_chunks_mut::<D>().0)
        .zip(f.as_flattened().as_chunks::<D>().0)
        .zip(torque.as_flattened().as_chunks::<D>().0);
    for (b, ((((xb, vb), wb), fb), tb)) in blocks.enumerate() {
        let mut ok = true;
        for k in 0..D {
            ok &= fb[k].is_finite() & vb[k].is_finite();
        }
        if !ok {
            let r = b * BLOCK..(b + 1) * BLOCK;
            final_then_initial_atoms(
                h,
                (
                    xb.as_chunks_mut::<3>().0,
                    vb.as_chunks_mut::<3>().0,
                    wb.as_chunks_mut::<3>().0,
                ),
                (
                    fb.as_chunks::<3>().0,
                    tb.as_chunks::<3>().0,
                    &radius[r.clone()],
                    &rmass[r],
                ),
                out,
            );
            continue;
        }
        for k in 0..D {
            let vn = (vb[k] + dtfm * fb[k]) + dtfm * fb[k];
            xb[k] += dtv * vn;
            vb[k] = vn;
            wb[k] = (wb[k] + dtirotate * tb[k]) + dtirotate * tb[k];
            // Lane-wise selects vectorise; one running maximum would be
            // a chain of them.
            let s = vn * vn;
            top[k] = if s > top[k] { s } else { top[k] };
            far[k] |= !xb[k].is_finite();
        }
    }
    // The top speed's bound: the largest square of each component, summed
    // (at least every atom's own sum of squares, rounding included, and at
    // most three times the largest). Summing each atom's squares first
    // needs its three components brought into one lane, which took as long
    // as the half-steps themselves.
    let mut comp = [0.0f64; 3];
    for (k, &t) in top.iter().enumerate() {
        comp[k % 3] = comp[k % 3].max(t);
    }
    let bound = comp[0] + comp[1] + comp[2];
    out.vmax2 = if bound > out.vmax2 { bound } else { out.vmax2 };
    out.nonfinite |= far.iter().any(|&f| f);
}

/// First half-step (`FixNVESphere::initial_integrate`) of all atoms, as
/// its own sweep (the run loop otherwise does it chunk by chunk, with
/// [`final_chunk`], in the sweep after the pair pass).
#[allow(clippy::too_many_arguments)]
pub fn initial_integrate(
    h: &HalfStep,
    x: &mut [[f64; 3]],
    v: &mut [[f64; 3]],
    omega: &mut [[f64; 3]],
    f: &[[f64; 3]],
    torque: &[[f64; 3]],
    radius: &[f64],
    rmass: &[f64],
) -> Moved {
    x.par_chunks_mut(MAX_CHUNK)
        .zip(v.par_chunks_mut(MAX_CHUNK))
        .zip(omega.par_chunks_mut(MAX_CHUNK))
        .enumerate()
        .map(|(c, ((xc, vc), wc))| {
            let r = c * MAX_CHUNK..c * MAX_CHUNK + xc.len();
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fused_half_steps_are_the_two_half_steps() {
        let mut rnd = crate::test_support::centred_uniform(31);
        let n = 37;
        let mut v3 = |s: f64| -> Vec<[f64; 3]> {
            (0..n).map(|_| [s * rnd(), s * rnd(), s * rnd()]).collect()
        };
        let (x0, v0, w0) = (v3(10.0), v3(2.0), v3(5.0));
        let (mut f, t) = (v3(300.0), v3(40.0));
        // One atom with a force that is not finite: left as it is, reported.
        f[11][1] = f64::NAN;
        let radius: Vec<f64> = (0..n).map(|_| 0.5 + 0.1 * rnd()).collect();
        let rmass: Vec<f64> = (0..n).map(|_| 0.5 + 0.2 * rnd()).collect();
        for h in [HalfStep::new(1e-4), HalfStep::uniform(1e-4, (0.5, 0.52))] {
            let (mut x1, mut v1, mut w1) = (x0.clone(), v0.clone(), w0.clone());
            let inputs = (&f[..], &t[..], &radius[..], &rmass[..]);
            let bad1 = final_chunk(&h, (&mut v1, &mut w1), inputs);
            // initial_chunk of the good atoms (the bad one stays put).
            let (mut x2, mut v2, mut w2) = (x0.clone(), v0.clone(), w0.clone());
            let (bad2, moved2) = final_then_initial_chunk(&h, (&mut x2, &mut v2, &mut w2), inputs);
            let mut vmax2 = 0.0f64;
            for k in 0..n {
                if k == 11 {
                    assert_eq!(
                        (x2[k], v2[k], w2[k]),
                        (x0[k], v0[k], w0[k]),
                        "bad atom kept"
                    );
                    continue;
                }
                let m = initial_chunk(
                    &h,
                    (&mut x1[k..k + 1], &mut v1[k..k + 1], &mut w1[k..k + 1]),
                    (
                        &f[k..k + 1],
                        &t[k..k + 1],
                        &radius[k..k + 1],
                        &rmass[k..k + 1],
                    ),
                );
                vmax2 = vmax2.max(m.vmax2);
                for d in 0..3 {
                    assert_eq!(x1[k][d].to_bits(), x2[k][d].to_bits(), "x {k} {d}");
                    assert_eq!(v1[k][d].to_bits(), v2[k][d].to_bits(), "v {k} {d}");
                    assert_eq!(w1[k][d].to_bits(), w2[k][d].to_bits(), "w {k} {d}");
                }
            }
            assert!(bad1 && bad2, "the non-finite force is reported");
            if h.uniform.is_some() {
                // Blocks bound it by each component's largest square.
                assert!(
                    moved2.vmax2 >= vmax2 && moved2.vmax2 <= 3.0 * vmax2,
                    "top speed bound"
                );
            } else {
                assert_eq!(moved2.vmax2.to_bits(), vmax2.to_bits(), "top speed");
            }
            assert!(!moved2.nonfinite);
        }
    }
}
