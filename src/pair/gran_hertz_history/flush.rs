//! The flush: a computed batch's forces and torque terms added to its
//! atoms in LAMMPS's order, its histories stored.

use super::deep::{deep_lanes, DeepLanes};
use super::kernel::{Batch, Uniform, BATCH};
use super::pass::ChunkOut;
use crate::engine::all_below;

/// A chunk's candidate histories, forces and torques, as a flush updates them.
type ShearForceTorque<'a> = (&'a mut [[f64; 3]], &'a mut [[f64; 3]], &'a mut [[f64; 3]]);

/// Add a batch's forces and torque terms to its atoms in LAMMPS's order
/// (`f[i] += f`, `torque[i] -= radi tor`, then the same for j when j is in
/// this chunk and the pair acts on both) and store its histories. Lanes
/// overlapping beyond [`MAX_APPROACH_OVERLAP`](super::MAX_APPROACH_OVERLAP)
/// are only listed here, for [`check_deep`](super::deep::check_deep) after
/// the loop: their test calls `powf`, and a call in this loop made the
/// compiler keep its values on the stack. With `UNIFORM` every radius is
/// `u.rad` (one product serves i and j); one instance per case, because
/// the loop is short and a run-time test of the radii in it is a sizeable
/// part of it.
#[inline(never)]
pub(super) fn flush<const VIRIAL: bool, const UNIFORM: bool>(
    b: &Batch,
    (owner, jof, one_sided): (&[u32; BATCH], &[u32; BATCH], &[bool; BATCH]),
    (shear, f, tsum): ShearForceTorque,
    (a0, a1): (usize, usize),
    u: Uniform,
    res: &mut ChunkOut,
) -> DeepLanes {
    let n = b.n.min(BATCH);
    let deep = deep_lanes::<UNIFORM>(b, n, u);
    // Every index is checked once, up front (folds that vectorise), so the
    // loop below has no bounds checks: i and j (when used) in this chunk's
    // rows, the history places in its slice.
    let rows = f.len().min(tsum.len());
    let span = (a1 - a0).min(rows);
    let owned = owner[..n]
        .iter()
        .fold(true, |ok, &o| ok & ((o as usize).wrapping_sub(a0) < rows));
    assert!(owned && all_below(&b.idx[..n], shear.len()));
    // Most batches have no pair across a periodic boundary: their loop
    // does not look at the flags.
    let sided = one_sided[..n].iter().fold(false, |any, &o| any | o);
    let lanes = (owner, jof, one_sided);
    // SAFETY: i and the history places were checked just above, and
    // span is within the rows.
    unsafe {
        if sided {
            add_batch::<VIRIAL, UNIFORM, true>(b, lanes, (shear, f, tsum), (a0, span), u, res);
        } else {
            add_batch::<VIRIAL, UNIFORM, false>(b, lanes, (shear, f, tsum), (a0, span), u, res);
        }
    }
    deep
}

/// [`flush`]'s loop over the batch's `b.n` pairs (at most `BATCH`), j
/// added when below `a0 + span`; with `SIDED` some pairs may act on i only.
///
/// # Safety
/// Every pair's `owner - a0` must be below `f.len()` and `tsum.len()`, its
/// `b.idx` below `shear.len()`, and `span` at most `f.len()` and `tsum.len()`.
#[inline(always)]
unsafe fn add_batch<const VIRIAL: bool, const UNIFORM: bool, const SIDED: bool>(
    b: &Batch,
    (owner, jof, one_sided): (&[u32; BATCH], &[u32; BATCH], &[bool; BATCH]),
    (shear, f, tsum): ShearForceTorque,
    (a0, span): (usize, usize),
    u: Uniform,
    res: &mut ChunkOut,
) {
    let n = b.n.min(BATCH);
    for k in 0..n {
        // SAFETY: k < n <= BATCH; i and the history place as the caller
        // promises, jl by the branch's own test.
        unsafe {
            let pf = [
                *b.f[0].get_unchecked(k),
                *b.f[1].get_unchecked(k),
                *b.f[2].get_unchecked(k),
            ];
            let tor = [
                *b.tor[0].get_unchecked(k),
                *b.tor[1].get_unchecked(k),
                *b.tor[2].get_unchecked(k),
            ];
            if VIRIAL {
                // Half from each side for a pair stored on both, as LAMMPS tallies.
                let del = [b.del[0][k], b.del[1][k], b.del[2][k]];
                let w = del[0] * pf[0] + del[1] * pf[1] + del[2] * pf[2];
                res.virial += if one_sided[k] { 0.5 * w } else { w };
            }
            let ri = if UNIFORM {
                u.rad
            } else {
                *b.radi.get_unchecked(k)
            };
            let ti = [ri * tor[0], ri * tor[1], ri * tor[2]];
            // LAMMPS's order of operations: f[i] += f, torque[i] -= radi tor,
            // then the same for j. (Straight into memory: keeping i's sums
            // in registers costs a mispredicted branch whenever i changes.)
            let i = *owner.get_unchecked(k) as usize - a0;
            let (fi, qi) = (f.get_unchecked_mut(i), tsum.get_unchecked_mut(i));
            for d in 0..3 {
                fi[d] += pf[d];
            }
            for d in 0..3 {
                qi[d] -= ti[d];
            }
            let jl = (*jof.get_unchecked(k) as usize).wrapping_sub(a0);
            if jl < span && !(SIDED && *one_sided.get_unchecked(k)) {
                // Uniform radii: radj tor is radi tor, the same product.
                let tj = if UNIFORM {
                    ti
                } else {
                    let rj = *b.radj.get_unchecked(k);
                    [rj * tor[0], rj * tor[1], rj * tor[2]]
                };
                let (fj, qj) = (f.get_unchecked_mut(jl), tsum.get_unchecked_mut(jl));
                for d in 0..3 {
                    fj[d] -= pf[d];
                }
                for d in 0..3 {
                    qj[d] -= tj[d];
                }
            }
            // (j in a later chunk: that chunk adds this share, as halo;
            // a one-sided pair has no share for j.)
            *shear.get_unchecked_mut(*b.idx.get_unchecked(k) as usize) = [
                *b.shear[0].get_unchecked(k),
                *b.shear[1].get_unchecked(k),
                *b.shear[2].get_unchecked(k),
            ];
        }
    }
}
