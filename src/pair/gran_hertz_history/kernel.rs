//! The vectorised Hertz kernel: batches of touching pairs as structures
//! of arrays, one lane per pair ([`pair_lane`], the lane form of
//! [`contact::hertz::contact`](crate::contact::hertz::contact)), one
//! instance per history update, `limit_damping` and radii case.

use super::sieve::{Sieve, PICKED_ROOM, SIEVE};
use super::GranHertzHistory;
use crate::contact::hertz::{normal_ccel, tangential};
use crate::engine::all_below;

/// Pairs per batch of the vectorised kernel: small enough that its
/// temporaries stay in L1.
pub(super) const BATCH: usize = 64;

/// Doubles per vector register (AVX-512). The kernels run over whole
/// vectors: a call's lane count is rounded up to a multiple of this, the
/// spare lanes computing on stand-in inputs into the batch's spare room,
/// because a scalar remainder loop costs as much as several vectors.
pub(super) const LANES: usize = 8;

/// A batch's room: its pairs and one vector of spare lanes.
const BATCH_ROOM: usize = BATCH + LANES;

/// `n` rounded up to whole vectors.
pub(super) fn whole_vectors(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// Structure-of-arrays inputs of one batch of overlapping pairs.
pub(super) struct Batch {
    pub(super) n: usize,
    pub(super) idx: [u32; BATCH_ROOM],
    pub(super) del: [[f64; BATCH_ROOM]; 3],
    pub(super) rsq: [f64; BATCH_ROOM],
    pub(super) vr: [[f64; BATCH_ROOM]; 3],
    /// `radi * omega_i + radj * omega_j`, the first step of LAMMPS's `wr`.
    pub(super) wsum: [[f64; BATCH_ROOM]; 3],
    pub(super) radi: [f64; BATCH_ROOM],
    pub(super) radj: [f64; BATCH_ROOM],
    pub(super) mi: [f64; BATCH_ROOM],
    pub(super) mj: [f64; BATCH_ROOM],
    pub(super) shear: [[f64; BATCH_ROOM]; 3],
    pub(super) f: [[f64; BATCH_ROOM]; 3],
    pub(super) tor: [[f64; BATCH_ROOM]; 3],
}

impl Batch {
    pub(super) fn new() -> Box<Self> {
        Box::new(Batch {
            n: 0,
            idx: [0; BATCH_ROOM],
            del: [[0.0; BATCH_ROOM]; 3],
            rsq: [0.0; BATCH_ROOM],
            vr: [[0.0; BATCH_ROOM]; 3],
            wsum: [[0.0; BATCH_ROOM]; 3],
            radi: [0.0; BATCH_ROOM],
            radj: [0.0; BATCH_ROOM],
            mi: [0.0; BATCH_ROOM],
            mj: [0.0; BATCH_ROOM],
            shear: [[0.0; BATCH_ROOM]; 3],
            f: [[0.0; BATCH_ROOM]; 3],
            tor: [[0.0; BATCH_ROOM]; 3],
        })
    }
}

impl Batch {
    /// Lane k's inputs: separation and its square, velocities, spins and
    /// radii of i and j, shear history, and (when not uniform) the masses.
    #[inline(always)]
    pub(super) fn set_lane(
        &mut self,
        k: usize,
        (del, rsq): ([f64; 3], f64),
        (vi, vj): ([f64; 3], [f64; 3]),
        (wi, wj, ri, rj): ([f64; 3], [f64; 3], f64, f64),
        shear: [f64; 3],
        masses: Option<(f64, f64)>,
    ) {
        for d in 0..3 {
            self.del[d][k] = del[d];
            self.vr[d][k] = vi[d] - vj[d];
            self.wsum[d][k] = ri * wi[d] + rj * wj[d];
            self.shear[d][k] = shear[d];
        }
        self.rsq[k] = rsq;
        if let Some((mi, mj)) = masses {
            self.radi[k] = ri;
            self.radj[k] = rj;
            self.mi[k] = mi;
            self.mj[k] = mj;
        }
    }
}

/// Radii and masses the batch kernel may take as constants: when every
/// atom has the same radius and mass, `meff` is one value (the same
/// IEEE operations give the same double) and, when `radsum` is a power of
/// two, dividing by it is exactly multiplying by its reciprocal.
#[derive(Clone, Copy, Debug)]
pub(super) struct Uniform {
    pub(super) rad: f64,
    pub(super) radsum: f64,
    pub(super) radsum_inv: f64,
    pub(super) meff: f64,
}

impl Uniform {
    pub(super) fn new(r0: f64, m0: f64) -> Uniform {
        let radsum = r0 + r0;
        Uniform {
            rad: r0,
            radsum,
            radsum_inv: 1.0 / radsum,
            meff: m0 * m0 / (m0 + m0),
        }
    }

    pub(super) fn radsum_is_power_of_two(&self) -> bool {
        let b = self.radsum.to_bits();
        self.radsum.is_normal() && self.radsum > 0.0 && b & ((1u64 << 52) - 1) == 0
    }
}

/// How the kernel gets radii and masses: per pair (`PER_PAIR`), uniform,
/// or uniform with a power-of-two radius sum.
pub(super) const PER_PAIR: u8 = 0;
pub(super) const UNIFORM: u8 = 1;
pub(super) const UNIFORM_POW2: u8 = 2;

/// The contact formulas of
/// [`contact::hertz::contact`](crate::contact::hertz::contact) over a batch, written branch-free
/// (selects instead of ifs) so the compiler vectorises them. Every lane
/// computes exactly the same IEEE operations as the scalar version, so the
/// results are bitwise identical to it.
#[inline(never)]
pub(super) fn batch_kernel<const UPDATE: bool, const LIMIT: bool, const RADII: u8>(
    p: &GranHertzHistory,
    u: &Uniform,
    b: &mut Batch,
    dt: f64,
) {
    for k in 0..whole_vectors(b.n).min(BATCH_ROOM) {
        let (sh, f, tor) = pair_lane::<UPDATE, LIMIT, RADII>(
            p,
            u,
            ([b.del[0][k], b.del[1][k], b.del[2][k]], b.rsq[k]),
            [b.vr[0][k], b.vr[1][k], b.vr[2][k]],
            [b.wsum[0][k], b.wsum[1][k], b.wsum[2][k]],
            (b.radi[k], b.radj[k], b.mi[k], b.mj[k]),
            [b.shear[0][k], b.shear[1][k], b.shear[2][k]],
            dt,
        );
        for d in 0..3 {
            b.shear[d][k] = sh[d];
            b.f[d][k] = f[d];
            b.tor[d][k] = tor[d];
        }
    }
}

/// One contact: separation and its square, relative velocity `vr`,
/// `wsum = radi omega_i + radj omega_j`, radii and masses (used per pair
/// only), shear history. Returns the new history, the force on i and the
/// torque term. The lane form of [`contact::hertz`](crate::contact::hertz)'s
/// formula, its normal force and tangential part the same inlined
/// functions; the unit tests check it bitwise against the scalar
/// [`contact`](crate::contact::hertz::contact).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_lane<const UPDATE: bool, const LIMIT: bool, const RADII: u8>(
    p: &GranHertzHistory,
    u: &Uniform,
    ([delx, dely, delz], rsq): ([f64; 3], f64),
    [vr1, vr2, vr3]: [f64; 3],
    wsum: [f64; 3],
    (ri, rj, mi, mj): (f64, f64, f64, f64),
    shear: [f64; 3],
    dt: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (kn, gamman) = (p.kn, p.gamman);
    let (radi, radj, radsum) = if RADII == PER_PAIR {
        (ri, rj, ri + rj)
    } else {
        (u.rad, u.rad, u.radsum)
    };
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;
    let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
    let vt1 = vr1 - delx * vnnr * rsqinv;
    let vt2 = vr2 - dely * vnnr * rsqinv;
    let vt3 = vr3 - delz * vnnr * rsqinv;
    let wr1 = wsum[0] * rinv;
    let wr2 = wsum[1] * rinv;
    let wr3 = wsum[2] * rinv;
    let meff = if RADII == PER_PAIR {
        mi * mj / (mi + mj)
    } else {
        u.meff
    };
    let mut ccel = normal_ccel((kn, gamman), radsum, (r, rinv, rsqinv), meff, vnnr);
    let t = (radsum - r) * radi * radj;
    let polyhertz = if RADII == UNIFORM_POW2 {
        (t * u.radsum_inv).sqrt()
    } else {
        (t / radsum).sqrt()
    };
    ccel *= polyhertz;
    tangential::<UPDATE, LIMIT>(
        p,
        [delx, dely, delz],
        r,
        rinv,
        rsqinv,
        [vt1, vt2, vt3],
        [wr1, wr2, wr3],
        shear,
        meff,
        polyhertz,
        ccel,
        dt,
    )
}

/// The kernel fed straight from a sieve block: lanes `at..` of the batch
/// are the block's picked candidates `t0..t0 + len` (compacted by
/// [`Sieve::pick`]), the atoms' velocities and spins gathered here (the
/// same IEEE operations as [`Batch::set_lane`] then [`batch_kernel`]).
/// Writes what the flush reads: separation, its square, history, force,
/// torque term, and the radii and masses when they are per pair.
#[inline(never)]
fn sieve_kernel<const UPDATE: bool, const LIMIT: bool, const RADII: u8>(
    p: &GranHertzHistory,
    u: &Uniform,
    b: &mut Batch,
    (at, sv, t0, len): (usize, &Sieve, usize, usize),
    atoms: &crate::engine::atoms::Atoms,
    shear: &[[f64; 3]],
    dt: f64,
) {
    let (v, w, rad, m) = (&atoms.v, &atoms.omega, &atoms.radius, &atoms.rmass);
    let na = v.len();
    assert!(at + len <= BATCH_ROOM && t0 + len <= PICKED_ROOM);
    assert!(w.len() == na && rad.len() == na && m.len() == na);
    let (pi, pj) = (&sv.pi[t0..t0 + len], &sv.pj[t0..t0 + len]);
    let picked = &sv.picked[t0..t0 + len];
    assert!(all_below(pi, na) && all_below(pj, na));
    assert!(all_below(picked, shear.len().min(SIEVE)));
    for k in 0..len {
        // SAFETY: i and j were checked against the atoms above, the
        // places against the block.
        let (del, rsq, vr, wsum, radii, sh) = unsafe {
            let t = *picked.get_unchecked(k) as usize;
            let (i, j) = (*pi.get_unchecked(k) as usize, *pj.get_unchecked(k) as usize);
            let (vi, vj) = (v.get_unchecked(i), v.get_unchecked(j));
            let (wi, wj) = (w.get_unchecked(i), w.get_unchecked(j));
            // Uniform radii: the same value, without two gathers.
            let radii = if RADII == PER_PAIR {
                (
                    *rad.get_unchecked(i),
                    *rad.get_unchecked(j),
                    *m.get_unchecked(i),
                    *m.get_unchecked(j),
                )
            } else {
                (u.rad, u.rad, 0.0, 0.0)
            };
            let (ri, rj) = (radii.0, radii.1);
            (
                [
                    *sv.del[0].get_unchecked(t),
                    *sv.del[1].get_unchecked(t),
                    *sv.del[2].get_unchecked(t),
                ],
                *sv.rsq.get_unchecked(t),
                [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]],
                [
                    ri * wi[0] + rj * wj[0],
                    ri * wi[1] + rj * wj[1],
                    ri * wi[2] + rj * wj[2],
                ],
                radii,
                *shear.get_unchecked(t),
            )
        };
        let (hs, f, tor) =
            pair_lane::<UPDATE, LIMIT, RADII>(p, u, (del, rsq), vr, wsum, radii, sh, dt);
        let k = at + k;
        // SAFETY: k < at + len <= BATCH_ROOM (asserted above).
        // Unchecked, so that the loop has one exit and no scalar remainder.
        unsafe {
            for d in 0..3 {
                *b.del[d].get_unchecked_mut(k) = del[d];
                *b.shear[d].get_unchecked_mut(k) = hs[d];
                *b.f[d].get_unchecked_mut(k) = f[d];
                *b.tor[d].get_unchecked_mut(k) = tor[d];
            }
            *b.rsq.get_unchecked_mut(k) = rsq;
            if RADII == PER_PAIR {
                *b.radi.get_unchecked_mut(k) = radii.0;
                *b.radj.get_unchecked_mut(k) = radii.1;
                *b.mi.get_unchecked_mut(k) = radii.2;
                *b.mj.get_unchecked_mut(k) = radii.3;
            }
        }
    }
}

/// The instance of kernel `$k::<UPDATE, LIMIT, RADII>` for run-time flags.
macro_rules! monomorphised {
    ($k:ident, $update:expr, $limit:expr, $radii:expr) => {{
        macro_rules! with_radii {
            ($r:expr) => {
                match ($update, $limit) {
                    (true, false) => $k::<true, false, { $r }>,
                    (false, false) => $k::<false, false, { $r }>,
                    (true, true) => $k::<true, true, { $r }>,
                    (false, true) => $k::<false, true, { $r }>,
                }
            };
        }
        match $radii {
            UNIFORM => with_radii!(UNIFORM),
            UNIFORM_POW2 => with_radii!(UNIFORM_POW2),
            _ => with_radii!(PER_PAIR),
        }
    }};
}

pub(super) type SieveKernel = fn(
    &GranHertzHistory,
    &Uniform,
    &mut Batch,
    (usize, &Sieve, usize, usize),
    &crate::engine::atoms::Atoms,
    &[[f64; 3]],
    f64,
);

pub(super) fn sieve_kernel_for(update: bool, limit: bool, radii: u8) -> SieveKernel {
    monomorphised!(sieve_kernel, update, limit, radii)
}

pub(super) type Kernel = fn(&GranHertzHistory, &Uniform, &mut Batch, f64);

pub(super) fn kernel_for(update: bool, limit: bool, radii: u8) -> Kernel {
    monomorphised!(batch_kernel, update, limit, radii)
}
