//! `pair_style gran/hertz/history Kn Kt gamma_n gamma_t xmu dampflag [limit_damping]`.
//!
//! Hertzian normal force with velocity damping, tangential spring with
//! shear history and damping, capped by Coulomb friction — the formulas of
//! LAMMPS 29Sep2021 `PairGranHertzHistory::compute`, in its operation order
//! so that results agree to round-off.

#[derive(Clone, Debug, PartialEq)]
pub struct GranHertzHistory {
    pub kn: f64,
    pub kt: f64,
    pub gamman: f64,
    pub gammat: f64,
    pub xmu: f64,
    pub dampflag: bool,
    pub limit_damping: bool,
}

impl GranHertzHistory {
    /// Parameters as `PairGranHertzHistory::settings` resolves them: `NULL`
    /// kt is 2/7 kn, `NULL` gamma_t is gamma_n/2, dampflag 0 zeroes gamma_t.
    /// (In every unit system this engine supports, nktv2p is 1.)
    pub fn new(
        kn: f64,
        kt: Option<f64>,
        gamman: f64,
        gammat: Option<f64>,
        xmu: f64,
        dampflag: i64,
        limit_damping: bool,
    ) -> Result<Self, String> {
        let kt = kt.unwrap_or(kn * 2.0 / 7.0);
        let mut gammat = gammat.unwrap_or(0.5 * gamman);
        if dampflag == 0 {
            gammat = 0.0;
        }
        if kn < 0.0
            || kt < 0.0
            || gamman < 0.0
            || gammat < 0.0
            || !(0.0..=10000.0).contains(&xmu)
            || !(0..=1).contains(&dampflag)
        {
            return Err("Illegal pair_style command".into());
        }
        Ok(Self {
            kn,
            kt,
            gamman,
            gammat,
            xmu,
            dampflag: dampflag == 1,
            limit_damping,
        })
    }
}

/// Force on i and the torque terms of one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on atom i (atom j gets the opposite).
    pub f: [f64; 3],
    /// `rinv * (del x fs)`: atom k's torque changes by `-radius_k * tor`.
    pub tor: [f64; 3],
}

/// One i-j contact. `del = x_i - x_j` (j at its periodic image),
/// `shear` is the pair's history, advanced when `update` is set (not during
/// setup). Returns None when the spheres do not overlap (the caller then
/// clears the history, as LAMMPS does for non-touching neighbors).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn contact(
    p: &GranHertzHistory,
    del: [f64; 3],
    vi: [f64; 3],
    vj: [f64; 3],
    wi: [f64; 3],
    wj: [f64; 3],
    radi: f64,
    radj: f64,
    mi: f64,
    mj: f64,
    shear: &mut [f64; 3],
    dt: f64,
    update: bool,
) -> Option<PairForce> {
    let [delx, dely, delz] = del;
    let rsq = delx * delx + dely * dely + delz * delz;
    let radsum = radi + radj;
    if rsq >= radsum * radsum {
        return None;
    }
    let r = rsq.sqrt();
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;

    let vr1 = vi[0] - vj[0];
    let vr2 = vi[1] - vj[1];
    let vr3 = vi[2] - vj[2];
    let vnnr = vr1 * delx + vr2 * dely + vr3 * delz;
    let vn1 = delx * vnnr * rsqinv;
    let vn2 = dely * vnnr * rsqinv;
    let vn3 = delz * vnnr * rsqinv;
    let vt1 = vr1 - vn1;
    let vt2 = vr2 - vn2;
    let vt3 = vr3 - vn3;

    let wr1 = (radi * wi[0] + radj * wj[0]) * rinv;
    let wr2 = (radi * wi[1] + radj * wj[1]) * rinv;
    let wr3 = (radi * wi[2] + radj * wj[2]) * rinv;

    let meff = mi * mj / (mi + mj);

    let damp = meff * p.gamman * vnnr * rsqinv;
    let mut ccel = p.kn * (radsum - r) * rinv - damp;
    let polyhertz = ((radsum - r) * radi * radj / radsum).sqrt();
    ccel *= polyhertz;
    if p.limit_damping && ccel < 0.0 {
        ccel = 0.0;
    }

    let vtr1 = vt1 - (delz * wr2 - dely * wr3);
    let vtr2 = vt2 - (delx * wr3 - delz * wr1);
    let vtr3 = vt3 - (dely * wr1 - delx * wr2);

    if update {
        shear[0] += vtr1 * dt;
        shear[1] += vtr2 * dt;
        shear[2] += vtr3 * dt;
    }
    let shrmag = (shear[0] * shear[0] + shear[1] * shear[1] + shear[2] * shear[2]).sqrt();
    let rsht = (shear[0] * delx + shear[1] * dely + shear[2] * delz) * rsqinv;
    if update {
        shear[0] -= rsht * delx;
        shear[1] -= rsht * dely;
        shear[2] -= rsht * delz;
    }

    let mgt = meff * p.gammat;
    let mut fs1 = -polyhertz * (p.kt * shear[0] + mgt * vtr1);
    let mut fs2 = -polyhertz * (p.kt * shear[1] + mgt * vtr2);
    let mut fs3 = -polyhertz * (p.kt * shear[2] + mgt * vtr3);

    let fs = (fs1 * fs1 + fs2 * fs2 + fs3 * fs3).sqrt();
    let fnn = p.xmu * (ccel * r).abs();
    if fs > fnn {
        if shrmag != 0.0 {
            let s = fnn / fs;
            shear[0] = s * (shear[0] + mgt * vtr1 / p.kt) - mgt * vtr1 / p.kt;
            shear[1] = s * (shear[1] + mgt * vtr2 / p.kt) - mgt * vtr2 / p.kt;
            shear[2] = s * (shear[2] + mgt * vtr3 / p.kt) - mgt * vtr3 / p.kt;
            fs1 *= s;
            fs2 *= s;
            fs3 *= s;
        } else {
            fs1 = 0.0;
            fs2 = 0.0;
            fs3 = 0.0;
        }
    }

    Some(PairForce {
        f: [delx * ccel + fs1, dely * ccel + fs2, delz * ccel + fs3],
        tor: [
            rinv * (dely * fs3 - delz * fs2),
            rinv * (delz * fs1 - delx * fs3),
            rinv * (delx * fs2 - dely * fs1),
        ],
    })
}

/// Pairs per batch of the vectorised kernel: small enough that its
/// temporaries stay in L1.
const BATCH: usize = 64;

/// Doubles per vector register (AVX-512). The kernels run over whole
/// vectors: a call's lane count is rounded up to a multiple of this, the
/// spare lanes computing on stand-in inputs into the batch's spare room,
/// because a scalar remainder loop costs as much as several vectors.
const LANES: usize = 8;

/// A batch's room: its pairs and one vector of spare lanes.
const BATCH_ROOM: usize = BATCH + LANES;

/// `n` rounded up to whole vectors.
fn whole_vectors(n: usize) -> usize {
    n.div_ceil(LANES) * LANES
}

/// Structure-of-arrays inputs of one batch of overlapping pairs.
struct Batch {
    n: usize,
    idx: [u32; BATCH_ROOM],
    del: [[f64; BATCH_ROOM]; 3],
    rsq: [f64; BATCH_ROOM],
    vr: [[f64; BATCH_ROOM]; 3],
    /// `radi * omega_i + radj * omega_j`, the first step of LAMMPS's `wr`.
    wsum: [[f64; BATCH_ROOM]; 3],
    radi: [f64; BATCH_ROOM],
    radj: [f64; BATCH_ROOM],
    mi: [f64; BATCH_ROOM],
    mj: [f64; BATCH_ROOM],
    shear: [[f64; BATCH_ROOM]; 3],
    f: [[f64; BATCH_ROOM]; 3],
    tor: [[f64; BATCH_ROOM]; 3],
}

impl Batch {
    fn new() -> Box<Self> {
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
    fn set_lane(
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

/// What LAMMPS's pair and wall `hertz_history` share once the normal force
/// `ccel` (Hertz spring and damping, times `polyhertz`) is known: the
/// `limit_damping` clamp, the relative velocity at the contact
/// `vt - del x wr`, shear history advanced and rotated into the tangent
/// plane, spring plus damping force, Coulomb cap rescaling the history; then
/// the total force and the torque term `rinv * (del x fs)`. Branch-free
/// (selects), so batch loops that inline it vectorise; the same IEEE
/// operations as [`contact`].
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tangential<const UPDATE: bool, const LIMIT: bool>(
    p: &GranHertzHistory,
    del: [f64; 3],
    r: f64,
    rinv: f64,
    rsqinv: f64,
    vt: [f64; 3],
    wr: [f64; 3],
    shear: [f64; 3],
    meff: f64,
    polyhertz: f64,
    mut ccel: f64,
    dt: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let (kt, gammat, xmu) = (p.kt, p.gammat, p.xmu);
    let [delx, dely, delz] = del;
    if LIMIT {
        ccel = if ccel < 0.0 { 0.0 } else { ccel };
    }
    let [wr1, wr2, wr3] = wr;
    let vtr1 = vt[0] - (delz * wr2 - dely * wr3);
    let vtr2 = vt[1] - (delx * wr3 - delz * wr1);
    let vtr3 = vt[2] - (dely * wr1 - delx * wr2);
    let [mut s1, mut s2, mut s3] = shear;
    if UPDATE {
        s1 += vtr1 * dt;
        s2 += vtr2 * dt;
        s3 += vtr3 * dt;
    }
    // LAMMPS tests `shrmag != 0` with shrmag = sqrt(|s|^2); the square
    // root is non-zero exactly when its argument is, so it is not taken.
    let shr2 = s1 * s1 + s2 * s2 + s3 * s3;
    let rsht = (s1 * delx + s2 * dely + s3 * delz) * rsqinv;
    if UPDATE {
        s1 -= rsht * delx;
        s2 -= rsht * dely;
        s3 -= rsht * delz;
    }
    let mgt = meff * gammat;
    let fs1 = -polyhertz * (kt * s1 + mgt * vtr1);
    let fs2 = -polyhertz * (kt * s2 + mgt * vtr2);
    let fs3 = -polyhertz * (kt * s3 + mgt * vtr3);
    let fs = (fs1 * fs1 + fs2 * fs2 + fs3 * fs3).sqrt();
    let fnn = xmu * (ccel * r).abs();
    let slide = fs > fnn;
    let rescale = slide && shr2 != 0.0;
    let sc = fnn / fs;
    let d1 = mgt * vtr1 / kt;
    let d2 = mgt * vtr2 / kt;
    let d3 = mgt * vtr3 / kt;
    let sh = [
        if rescale { sc * (s1 + d1) - d1 } else { s1 },
        if rescale { sc * (s2 + d2) - d2 } else { s2 },
        if rescale { sc * (s3 + d3) - d3 } else { s3 },
    ];
    let cap = |fsk: f64| {
        if rescale {
            fsk * sc
        } else if slide {
            0.0
        } else {
            fsk
        }
    };
    let (g1, g2, g3) = (cap(fs1), cap(fs2), cap(fs3));
    let f = [delx * ccel + g1, dely * ccel + g2, delz * ccel + g3];
    let tor = [
        rinv * (dely * g3 - delz * g2),
        rinv * (delz * g1 - delx * g3),
        rinv * (delx * g2 - dely * g1),
    ];
    (sh, f, tor)
}

/// Radii and masses the batch kernel may take as constants: when every
/// atom has the same radius and mass, `meff` is one value (the same
/// IEEE operations give the same double) and, when `radsum` is a power of
/// two, dividing by it is exactly multiplying by its reciprocal.
#[derive(Clone, Copy, Debug)]
struct Uniform {
    rad: f64,
    radsum: f64,
    radsum_inv: f64,
    meff: f64,
}

impl Uniform {
    fn new(r0: f64, m0: f64) -> Uniform {
        let radsum = r0 + r0;
        Uniform {
            rad: r0,
            radsum,
            radsum_inv: 1.0 / radsum,
            meff: m0 * m0 / (m0 + m0),
        }
    }

    fn radsum_is_power_of_two(&self) -> bool {
        let b = self.radsum.to_bits();
        self.radsum.is_normal() && self.radsum > 0.0 && b & ((1u64 << 52) - 1) == 0
    }
}

/// How the kernel gets radii and masses: per pair (`PER_PAIR`), uniform,
/// or uniform with a power-of-two radius sum.
const PER_PAIR: u8 = 0;
const UNIFORM: u8 = 1;
const UNIFORM_POW2: u8 = 2;

/// The contact formulas of [`contact`] over a batch, written branch-free
/// (selects instead of ifs) so the compiler vectorises them. Every lane
/// computes exactly the same IEEE operations as the scalar version, so the
/// results are bitwise identical to it.
#[inline(never)]
fn batch_kernel<const UPDATE: bool, const LIMIT: bool, const RADII: u8>(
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
/// torque term.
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
    let damp = meff * gamman * vnnr * rsqinv;
    let mut ccel = kn * (radsum - r) * rinv - damp;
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

type SieveKernel = fn(
    &GranHertzHistory,
    &Uniform,
    &mut Batch,
    (usize, &Sieve, usize, usize),
    &crate::engine::atoms::Atoms,
    &[[f64; 3]],
    f64,
);

fn sieve_kernel_for(update: bool, limit: bool, radii: u8) -> SieveKernel {
    monomorphised!(sieve_kernel, update, limit, radii)
}

type Kernel = fn(&GranHertzHistory, &Uniform, &mut Batch, f64);

fn kernel_for(update: bool, limit: bool, radii: u8) -> Kernel {
    monomorphised!(batch_kernel, update, limit, radii)
}

use crate::engine::all_below;
use crate::engine::neighbor::acts_on_i_only;

/// Overlap (in units of the smaller radius) beyond which an approaching
/// pair is reported: the Hertz model no longer holds.
pub const MAX_APPROACH_OVERLAP: f64 = 1.0;

/// A pair found approaching with an overlap beyond the limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeepContact {
    pub i: usize,
    pub j: usize,
    pub overlap: f64,
    /// Closing speed along the line of centres.
    pub speed: f64,
    /// Its closing kinetic energy exceeds what the Hertz spring can still
    /// absorb before the centres meet, 2/5 kn sqrt(reff) (R^5/2 - delta^5/2)
    /// with R = ri + rj: the spheres will pass through each other. A deep
    /// contact closing slower is being squeezed (a dense random start
    /// relaxing), not hit.
    pub passing: bool,
}

impl DeepContact {
    /// The pair if it approaches with an overlap beyond the limit.
    fn check(
        kn: f64,
        (i, j): (usize, usize),
        (ri, rj, meff): (f64, f64, f64),
        rsq: f64,
        vnnr: f64,
    ) -> Option<DeepContact> {
        let radsum = ri + rj;
        let r = rsq.sqrt();
        let delta = radsum - r;
        let overlap = delta / ri.min(rj);
        if vnnr >= 0.0 || overlap <= MAX_APPROACH_OVERLAP {
            return None;
        }
        let speed = -vnnr / r;
        let reff = ri * rj / radsum;
        let spring_left = 0.4 * kn * reff.sqrt() * (radsum.powf(2.5) - delta.powf(2.5));
        Some(DeepContact {
            i,
            j,
            overlap,
            speed,
            passing: 0.5 * meff * speed * speed > spring_left,
        })
    }

    /// Keep the first pair passing through, else the first deep one.
    fn keep_first(slot: &mut Option<DeepContact>, found: DeepContact) {
        match slot {
            None => *slot = Some(found),
            Some(d) if found.passing && !d.passing => *slot = Some(found),
            _ => {}
        }
    }
}

/// What one chunk's force loop hands back: its virial sum and the first
/// pair found passing through each other.
#[derive(Clone, Debug, Default)]
struct ChunkOut {
    virial: f64,
    deep: Option<DeepContact>,
}

/// The lanes of a batch that overlap deeply, listed by [`flush`].
struct DeepLanes {
    lanes: [u8; BATCH],
    n: usize,
}

/// Candidates per block of the separation sieve.
const SIEVE: usize = 256;

/// One block of candidates: separations `x_i - (x_j + shift)`, their
/// squares, whether the spheres touch, and the touching ones' places, i
/// and j, compacted in order (the kernel and the batch's bookkeeping read
/// i and j contiguously, not through the places).
struct Sieve {
    del: [[f64; SIEVE]; 3],
    rsq: [f64; SIEVE],
    touching: [bool; SIEVE],
    /// The touching candidates' places in the block, and their i and j;
    /// each with room for one vector store past the last.
    picked: [u32; PICKED_ROOM],
    pi: [u32; PICKED_ROOM],
    pj: [u32; PICKED_ROOM],
}

/// Candidates one vector compaction handles (16 indices of 32 bits).
const PICK_LANES: usize = 16;

/// Room of the compacted arrays: a block and one compaction's stores.
const PICKED_ROOM: usize = SIEVE + PICK_LANES;

impl Sieve {
    fn new() -> Box<Self> {
        Box::new(Sieve {
            del: [[0.0; SIEVE]; 3],
            rsq: [0.0; SIEVE],
            touching: [false; SIEVE],
            picked: [0; PICKED_ROOM],
            pi: [0; PICKED_ROOM],
            pj: [0; PICKED_ROOM],
        })
    }

    /// Separations of the block's candidates (i, j, image shift), with
    /// every radius `uniform_rad` when given. Indices are checked once up
    /// front, so the loop has no exits and vectorises (gathers). A block
    /// with no pair across a periodic boundary (most) adds the zero shift
    /// as a constant instead of gathering it: the same IEEE operations.
    /// Returns whether any pair of the block is across a boundary.
    fn separations(
        &mut self,
        x: &[[f64; 3]],
        rad: &[f64],
        (bi, bj, bs): (&[u32], &[u32], &[u8]),
        shifts: &[[f64; 3]; 27],
        uniform_rad: Option<f64>,
    ) -> bool {
        // (Folded without an early exit, so that it vectorises.)
        let shifted = bs.iter().fold(0, |acc, &c| acc | (c ^ 13)) != 0;
        if shifted {
            self.separations_of::<true>(x, rad, (bi, bj, bs), shifts, uniform_rad);
        } else {
            self.separations_of::<false>(x, rad, (bi, bj, bs), shifts, uniform_rad);
        }
        shifted
    }

    #[inline(never)]
    fn separations_of<const SHIFTED: bool>(
        &mut self,
        x: &[[f64; 3]],
        rad: &[f64],
        (bi, bj, bs): (&[u32], &[u32], &[u8]),
        shifts: &[[f64; 3]; 27],
        uniform_rad: Option<f64>,
    ) {
        let m = bi.len();
        assert!(m <= SIEVE && bj.len() == m && bs.len() == m && rad.len() == x.len());
        let n = x.len();
        assert!(all_below(bi, n) && all_below(bj, n) && all_below(bs, 27));
        for t in 0..m {
            // SAFETY: every index was checked against its slice above.
            let (i, j, s) = unsafe {
                (
                    *bi.get_unchecked(t) as usize,
                    *bj.get_unchecked(t) as usize,
                    if SHIFTED {
                        *shifts.get_unchecked(*bs.get_unchecked(t) as usize)
                    } else {
                        [0.0; 3]
                    },
                )
            };
            let (xi, xj) = unsafe { (x.get_unchecked(i), x.get_unchecked(j)) };
            // j's image position computed as LAMMPS's ghost atoms are: x_j + shift.
            let delx = xi[0] - (xj[0] + s[0]);
            let dely = xi[1] - (xj[1] + s[1]);
            let delz = xi[2] - (xj[2] + s[2]);
            let rsq = delx * delx + dely * dely + delz * delz;
            let radsum = match uniform_rad {
                Some(r0) => r0 + r0,
                None => unsafe { rad.get_unchecked(i) + rad.get_unchecked(j) },
            };
            self.del[0][t] = delx;
            self.del[1][t] = dely;
            self.del[2][t] = delz;
            self.rsq[t] = rsq;
            self.touching[t] = rsq < radsum * radsum;
        }
    }
}

impl Sieve {
    /// Record which of the block's candidates touch (`touch`), clear the
    /// history of those that stopped touching, and compact the touching
    /// ones' places, i and j (from `bi`, `bj`) in order; returns how many.
    /// With AVX-512 sixteen at a time (compresses), else one at a time:
    /// the same result.
    fn pick(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        let nt = self.pick_touching(touch, shear, (bi, bj));
        // One vector of stand-ins past the last, copies of the first: the
        // kernel's spare lanes compute on them (there is one whenever a
        // kernel call is made).
        for s in nt..nt + LANES {
            self.picked[s] = self.picked[0];
            self.pi[s] = self.pi[0];
            self.pj[s] = self.pj[0];
        }
        nt
    }

    /// The picking itself, by the widest path the CPU has.
    fn pick_touching(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        #[cfg(target_arch = "x86_64")]
        if crate::engine::avx512() {
            // SAFETY: the CPU has the features the function is built for.
            return unsafe { self.pick_avx512(touch, shear, (bi, bj)) };
        }
        self.pick_scalar(touch, shear, (bi, bj), 0, 0)
    }

    /// [`Sieve::pick`] from candidate `t0` on, `nt` picked so far. (Its
    /// own function, so that the count stays in a register.)
    #[inline(never)]
    fn pick_scalar(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
        t0: usize,
        mut nt: usize,
    ) -> usize {
        let m = block_len(touch, shear, (bi, bj));
        for t in t0..m {
            let touching = self.touching[t];
            // A pair that stopped touching loses its history, as in LAMMPS
            // (rare, so this branch predicts well).
            if touch[t] & !touching {
                shear[t] = [0.0; 3];
            }
            touch[t] = touching;
            // Every candidate written at the next place, the touching ones
            // advancing it (nt <= t < SIEVE).
            let s = nt % SIEVE;
            self.picked[s] = t as u32;
            self.pi[s] = bi[t];
            self.pj[s] = bj[t];
            nt += touching as usize;
        }
        nt
    }

    /// [`Sieve::pick`] sixteen candidates at a time: their flags as a bit
    /// mask, the touching ones' places, i and j compressed by one vector
    /// each, stored whole (the room past the end takes the spare lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512bw,avx512vl")]
    #[inline(never)]
    unsafe fn pick_avx512(
        &mut self,
        touch: &mut [bool],
        shear: &mut [[f64; 3]],
        (bi, bj): (&[u32], &[u32]),
    ) -> usize {
        use std::arch::x86_64::*;
        let m = block_len(touch, shear, (bi, bj));
        let mut nt = 0;
        let mut t = 0;
        let mut places = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let step = _mm512_set1_epi32(PICK_LANES as i32);
        while t + PICK_LANES <= m {
            // SAFETY: t + 16 <= m, within every input slice; nt <= t, so
            // the 16 lanes stored at nt stay within PICKED_ROOM.
            unsafe {
                let now = _mm_loadu_si128(self.touching.as_ptr().add(t) as *const __m128i);
                let was = _mm_loadu_si128(touch.as_ptr().add(t) as *const __m128i);
                let now_mask = _mm_test_epi8_mask(now, now);
                let stopped = _mm_test_epi8_mask(was, was) & !now_mask;
                // Rare: pairs that stopped touching lose their history.
                if stopped != 0 {
                    for l in 0..PICK_LANES {
                        if stopped >> l & 1 == 1 {
                            shear[t + l] = [0.0; 3];
                        }
                    }
                }
                _mm_storeu_si128(touch.as_mut_ptr().add(t) as *mut __m128i, now);
                // The touching lanes of `v`, compressed, stored at nt.
                macro_rules! store16 {
                    ($dst:expr, $v:expr) => {
                        _mm512_storeu_si512(
                            $dst.as_mut_ptr().add(nt) as *mut __m512i,
                            _mm512_maskz_compress_epi32(now_mask, $v),
                        )
                    };
                }
                store16!(self.picked, places);
                store16!(
                    self.pi,
                    _mm512_loadu_si512(bi.as_ptr().add(t) as *const __m512i)
                );
                store16!(
                    self.pj,
                    _mm512_loadu_si512(bj.as_ptr().add(t) as *const __m512i)
                );
                nt += now_mask.count_ones() as usize;
                places = _mm512_add_epi32(places, step);
            }
            t += PICK_LANES;
        }
        self.pick_scalar(touch, shear, (bi, bj), t, nt)
    }
}

/// Candidates a pick covers: what all its slices hold, at most a block.
fn block_len(touch: &[bool], shear: &[[f64; 3]], (bi, bj): (&[u32], &[u32])) -> usize {
    [shear.len(), bi.len(), bj.len(), SIEVE]
        .into_iter()
        .fold(touch.len(), usize::min)
}

/// A chunk's candidate histories, forces and torques, as a flush updates them.
type ShearForceTorque<'a> = (&'a mut [[f64; 3]], &'a mut [[f64; 3]], &'a mut [[f64; 3]]);

/// Add a batch's forces and torque terms to its atoms in LAMMPS's order
/// (`f[i] += f`, `torque[i] -= radi tor`, then the same for j when j is in
/// this chunk and the pair acts on both) and store its histories. Lanes
/// overlapping beyond [`MAX_APPROACH_OVERLAP`] are only listed here, for
/// [`check_deep`] after the loop: their test calls `powf`, and a call in
/// this loop made the compiler keep its values on the stack. With
/// `UNIFORM` every radius is `u.rad` (one product serves i and j); one
/// instance per case, because the loop is about 50 instructions per pair
/// and a run-time test of the radii in it cost a sixth of them.
#[inline(never)]
fn flush<const VIRIAL: bool, const UNIFORM: bool>(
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

/// The batch's lanes overlapping beyond [`MAX_APPROACH_OVERLAP`], listed
/// for [`check_deep`]: rare, so a vector test of all lanes comes first.
#[inline(always)]
fn deep_lanes<const UNIFORM: bool>(b: &Batch, n: usize, u: Uniform) -> DeepLanes {
    let mut deep = DeepLanes {
        lanes: [0; BATCH],
        n: 0,
    };
    let threshold = |k: usize| {
        let thr = if UNIFORM {
            u.rad + u.rad - MAX_APPROACH_OVERLAP * u.rad
        } else {
            let (ri, rj) = (b.radi[k], b.radj[k]);
            ri + rj - MAX_APPROACH_OVERLAP * ri.min(rj)
        };
        thr * thr
    };
    let any = (0..n).fold(false, |any, k| any | (b.rsq[k] < threshold(k)));
    if any {
        for k in 0..n {
            deep.lanes[deep.n] = k as u8;
            deep.n += (b.rsq[k] < threshold(k)) as usize;
        }
    }
    deep
}

/// The batch's lanes [`flush`] listed as overlapping deeply: each one that
/// approaches is recorded, the first passing through kept.
#[cold]
#[inline(never)]
fn check_deep(
    p: &GranHertzHistory,
    b: &Batch,
    (owner, jof, _): (&[u32; BATCH], &[u32; BATCH], &[bool; BATCH]),
    v: &[[f64; 3]],
    uniform: Option<Uniform>,
    deep: &DeepLanes,
    res: &mut ChunkOut,
) {
    for &k in &deep.lanes[..deep.n] {
        if res.deep.is_some_and(|d| d.passing) {
            break;
        }
        let k = k as usize;
        let del = [b.del[0][k], b.del[1][k], b.del[2][k]];
        let (vi, vj) = (v[owner[k] as usize], v[jof[k] as usize]);
        let vr = [vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]];
        let vnnr = vr[0] * del[0] + vr[1] * del[1] + vr[2] * del[2];
        let (ri, rj, meff) = match uniform {
            Some(u) => (u.rad, u.rad, u.meff),
            None => {
                let (mi, mj) = (b.mi[k], b.mj[k]);
                (b.radi[k], b.radj[k], mi * mj / (mi + mj))
            }
        };
        let ij = (owner[k] as usize, jof[k] as usize);
        if let Some(d) = DeepContact::check(p.kn, ij, (ri, rj, meff), b.rsq[k], vnnr) {
            DeepContact::keep_first(&mut res.deep, d);
        }
    }
}

/// One chunk of atoms a0..a1 with its candidates c0.. (their history
/// slices) and forces, and its halo: the candidates (i in an earlier
/// chunk, j in this one) with their shear history as it was before this
/// pass.
struct Chunk<'a> {
    a0: usize,
    a1: usize,
    c0: usize,
    shear: &'a mut [[f64; 3]],
    touch: &'a mut [bool],
    f: &'a mut [[f64; 3]],
    torque: &'a mut [[f64; 3]],
    /// `f` and `torque` are already all zero.
    zeroed: bool,
    halo: &'a [u32],
    halo_shear: &'a [[f64; 3]],
}

/// The candidates' i, j and image shift.
type ListArrays<'a> = (&'a [u32], &'a [u32], &'a [u8]);

/// Contacts of one chunk's atoms, summed in place in exactly LAMMPS's
/// order. LAMMPS's loop over i adds each pair to i and subtracts it from j
/// as it goes, so an atom first receives its shares as j from lower i,
/// then its own pairs. Shares from atoms of earlier chunks therefore come
/// first: the chunk computes those halo pairs itself (the same operations
/// on the same inputs as the owning chunk, so the same bits), keeping only
/// their j side; the owning chunk keeps their history and i side.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn chunk_forces(
    p: &GranHertzHistory,
    (kernel, skernel, uniform): (Kernel, SieveKernel, Option<Uniform>),
    (dt, virial): (f64, bool),
    atoms: &crate::engine::atoms::Atoms,
    (list, two_sided): (ListArrays, bool),
    shifts: &[[f64; 3]; 27],
    c: Chunk,
) -> ChunkOut {
    let (x, v, w, rad, m) = (
        &atoms.x,
        &atoms.v,
        &atoms.omega,
        &atoms.radius,
        &atoms.rmass,
    );
    let (ci, cj, cs) = list;
    let Chunk {
        a0,
        a1,
        c0,
        shear,
        touch,
        f,
        torque: tsum,
        zeroed,
        halo,
        halo_shear,
    } = c;
    let (cj_own, cs_own) = (&cj[c0..c0 + shear.len()], &cs[c0..c0 + shear.len()]);
    if !zeroed {
        f.as_flattened_mut().fill(0.0);
        tsum.as_flattened_mut().fill(0.0);
    }
    let u = uniform.unwrap_or(Uniform {
        rad: 0.0,
        radsum: 0.0,
        radsum_inv: 0.0,
        meff: 0.0,
    });
    let per_pair = uniform.is_none();
    let mut res = ChunkOut::default();
    let mut scratch = crate::engine::scratch::take(ChunkScratch::new);
    let ChunkScratch {
        batch: b,
        halo: b_halo,
        sieve: sv,
    } = &mut *scratch;
    let (b, b_halo, sv): (&mut Batch, &mut Batch, &mut Sieve) = (b, b_halo, sv);
    b.n = 0;
    let mut owner = [0u32; BATCH];
    let mut jof = [0u32; BATCH];
    // Pairs across a periodic boundary: stored once per side, as in
    // LAMMPS's newton-off lists, each acting on its own i only.
    let mut one_sided = [false; BATCH];
    let flush_for = match (virial, uniform.is_some()) {
        (true, true) => flush::<true, true>,
        (true, false) => flush::<true, false>,
        (false, true) => flush::<false, true>,
        (false, false) => flush::<false, false>,
    };
    let flush = |b: &mut Batch,
                 lanes: (&[u32; BATCH], &[u32; BATCH], &[bool; BATCH]),
                 shear: &mut [[f64; 3]],
                 f: &mut [[f64; 3]],
                 tsum: &mut [[f64; 3]],
                 res: &mut ChunkOut| {
        let deep = flush_for(b, lanes, (shear, f, tsum), (a0, a1), u, res);
        if deep.n > 0 {
            check_deep(p, b, lanes, v, uniform, &deep, res);
        }
        b.n = 0;
    };
    // The halo first: j-side shares from atoms of earlier chunks.
    b_halo.n = 0;
    let mut jh = [0u32; BATCH];
    let mut rjh = [0f64; BATCH];
    let flush_halo = |b: &mut Batch,
                      jh: &[u32; BATCH],
                      rjh: &[f64; BATCH],
                      f: &mut [[f64; 3]],
                      tsum: &mut [[f64; 3]]| {
        kernel(p, &u, b, dt);
        for k in 0..b.n {
            let jl = jh[k] as usize - a0;
            for d in 0..3 {
                f[jl][d] -= b.f[d][k];
            }
            for d in 0..3 {
                tsum[jl][d] -= rjh[k] * b.tor[d][k];
            }
        }
        b.n = 0;
    };
    for (&c, &sq) in halo.iter().zip(halo_shear) {
        let (i, j) = (ci[c as usize] as usize, cj[c as usize] as usize);
        let s = &shifts[cs[c as usize] as usize];
        let (xi, xj) = (x[i], x[j]);
        let delx = xi[0] - (xj[0] + s[0]);
        let dely = xi[1] - (xj[1] + s[1]);
        let delz = xi[2] - (xj[2] + s[2]);
        let rsq = delx * delx + dely * dely + delz * delz;
        let radsum = rad[i] + rad[j];
        if rsq >= radsum * radsum {
            continue;
        }
        let b = &mut *b_halo;
        let k = b.n;
        jh[k] = j as u32;
        rjh[k] = rad[j];
        let ms = per_pair.then(|| (m[i], m[j]));
        let ws = (w[i], w[j], rad[i], rad[j]);
        b.set_lane(k, ([delx, dely, delz], rsq), (v[i], v[j]), ws, sq, ms);
        b.n += 1;
        if b.n == BATCH {
            flush_halo(b, &jh, &rjh, f, tsum);
        }
    }
    flush_halo(b_halo, &jh, &rjh, f, tsum);
    // The chunk's own candidates, a block at a time: separations of all
    // (vectorised), then the touching ones picked out in order, then the
    // kernel, which gathers their inputs itself, a batch at a time.
    let ci_own = &ci[c0..c0 + shear.len()];
    let mut n = 0usize;
    let mut q0 = 0;
    while q0 < shear.len() {
        let q1 = (q0 + SIEVE).min(shear.len());
        let (bi, bj, bs) = (&ci_own[q0..q1], &cj_own[q0..q1], &cs_own[q0..q1]);
        let shifted = sv.separations(x, rad, (bi, bj, bs), shifts, uniform.map(|u| u.rad));
        let nt = sv.pick(&mut touch[q0..q1], &mut shear[q0..q1], (bi, bj));
        let mut t0 = 0;
        while t0 < nt {
            // Whole vectors while the batch limits the call: the kernel
            // computes whole vectors, and lanes cut off here would be
            // computed twice. (Only a block's last call rounds up.)
            let take = ((BATCH - n) / LANES * LANES).min(nt - t0);
            let (from, to) = (t0..t0 + take, n..n + take);
            owner[to.clone()].copy_from_slice(&sv.pi[from.clone()]);
            jof[to.clone()].copy_from_slice(&sv.pj[from.clone()]);
            let places = &sv.picked[from];
            for (q, &t) in b.idx[to.clone()].iter_mut().zip(places) {
                *q = q0 as u32 + t;
            }
            if shifted {
                for (o, &t) in one_sided[to].iter_mut().zip(places) {
                    *o = acts_on_i_only(two_sided, bs[t as usize]);
                }
            } else {
                one_sided[to].fill(false);
            }
            skernel(
                p,
                &u,
                b,
                (n, sv, t0, whole_vectors(take)),
                atoms,
                &shear[q0..q1],
                dt,
            );
            n += take;
            t0 += take;
            if BATCH - n < LANES {
                b.n = n;
                flush(b, (&owner, &jof, &one_sided), shear, f, tsum, &mut res);
                n = 0;
            }
        }
        q0 = q1;
    }
    b.n = n;
    flush(b, (&owner, &jof, &one_sided), shear, f, tsum, &mut res);
    res
}

/// What [`chunk_forces`] works in, one per thread: the batch of its own
/// pairs, the batch of its halo's, the separation sieve.
struct ChunkScratch {
    batch: Box<Batch>,
    halo: Box<Batch>,
    sieve: Box<Sieve>,
}

impl ChunkScratch {
    fn new() -> Box<Self> {
        Box::new(ChunkScratch {
            batch: Batch::new(),
            halo: Batch::new(),
            sieve: Sieve::new(),
        })
    }
}

/// Make this thread's scratch for [`chunk_forces`] if it has none.
pub fn warm_scratch() {
    drop(crate::engine::scratch::take(ChunkScratch::new));
}

/// What the pair pass keeps from step to step, so that it allocates
/// nothing: its chunks' job list, the halo histories, the chunks' results.
#[derive(Clone, Debug, Default)]
pub struct PairPassMemory {
    chunks: crate::engine::reuse::Reused,
    halo_shear: Vec<[f64; 3]>,
    results: Vec<ChunkOut>,
    pass: crate::engine::schedule::PassMemory,
}

/// The result of the pair sweep: the pair virial (sum of del . f, for
/// pressure) and the first pair found passing through each other, if any.
pub struct PairPass {
    pub virial: f64,
    pub deep: Option<DeepContact>,
}

/// Pair forces for the whole neighbor list, written into `f` and `torque`
/// (which need no clearing). Atoms are processed in fixed chunks in
/// parallel; overlapping pairs are gathered into batches for the
/// vectorised kernel. Every atom's sums are formed in LAMMPS's order, so
/// the result depends neither on the number of threads nor on the chunks.
/// The virial is summed only when asked for (0 otherwise); with
/// `uniform_atoms` (every radius and mass the same) the kernels take them
/// as constants. Chunks run as `engine::schedule` places them.
#[allow(clippy::too_many_arguments)]
pub fn compute(
    p: &GranHertzHistory,
    list: &mut crate::engine::neighbor::PairList,
    atoms: &crate::engine::atoms::Atoms,
    prd: [f64; 3],
    (dt, virial): (f64, bool),
    update: bool,
    uniform_atoms: Option<(f64, f64)>,
    (f, torque, zeroed): (&mut [[f64; 3]], &mut [[f64; 3]], bool),
    memory: &mut PairPassMemory,
) -> PairPass {
    use crate::engine::neighbor::shift_of;
    let mut shifts = [[0.0f64; 3]; 27];
    for (c, s) in shifts.iter_mut().enumerate() {
        let t = shift_of(c as u8);
        *s = [
            t[0] as f64 * prd[0],
            t[1] as f64 * prd[1],
            t[2] as f64 * prd[2],
        ];
    }
    let uniform = uniform_atoms.map(|(r0, m0)| Uniform::new(r0, m0));
    let radii = match uniform {
        Some(u) if u.radsum_is_power_of_two() => UNIFORM_POW2,
        Some(_) => UNIFORM,
        None => PER_PAIR,
    };
    let kernel = (
        kernel_for(update, p.limit_damping, radii),
        sieve_kernel_for(update, p.limit_damping, radii),
        uniform,
    );
    let n = atoms.len();
    // Halo history as it is before this pass (the owning chunks update it).
    let PairPassMemory {
        chunks: chunks_memory,
        halo_shear,
        results,
        pass,
    } = memory;
    halo_shear.clear();
    halo_shear.extend(list.halo.iter().map(|&c| list.cand_shear[c as usize]));
    let halo_shear = &halo_shear[..];
    let (hs, halo) = (&list.halo_start, &list.halo);
    let sis = &list.sub_i_start;
    // The chunks the candidates' halos were laid out for.
    let per_chunk = list.atoms_per_chunk();
    let mut chunks: Vec<Chunk> = chunks_memory.take();
    {
        let (mut shear, mut touch) = (&mut list.cand_shear[..], &mut list.cand_touch[..]);
        let (mut fr, mut tr) = (&mut f[..], &mut torque[..]);
        let mut a0 = 0usize;
        while a0 < n {
            let a1 = (a0 + per_chunk).min(n);
            let np = (sis[a1] - sis[a0]) as usize;
            let (s0, s1) = shear.split_at_mut(np);
            let (t0, t1) = touch.split_at_mut(np);
            let (f0, f1) = fr.split_at_mut(a1 - a0);
            let (q0, q1) = tr.split_at_mut(a1 - a0);
            let c = a0 / per_chunk;
            let h = hs[c] as usize..hs[c + 1] as usize;
            chunks.push(Chunk {
                a0,
                a1,
                c0: sis[a0] as usize,
                shear: s0,
                touch: t0,
                f: f0,
                torque: q0,
                zeroed,
                halo: &halo[h.clone()],
                halo_shear: &halo_shear[h],
            });
            (shear, touch, fr, tr) = (s1, t1, f1, q1);
            a0 = a1;
        }
    }
    let lists = (
        (&list.cand_i[..], &list.cand_j[..], &list.cand_shift[..]),
        list.two_sided_images,
    );
    crate::engine::schedule::from_both_ends(&mut chunks, results, pass, |c| {
        chunk_forces(p, kernel, (dt, virial), atoms, lists, &shifts, c)
    });
    chunks_memory.put(chunks);
    PairPass {
        virial: results.iter().map(|r| r.virial).sum(),
        deep: results.iter().fold(None, |mut slot, r| {
            if let Some(d) = r.deep {
                DeepContact::keep_first(&mut slot, d);
            }
            slot
        }),
    }
}

#[doc(hidden)]
pub mod microbench;

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A reproducible stream of uniform numbers in [-0.5, 0.5) for test
    /// inputs (the benchmarks' generator).
    pub(crate) fn centred_uniform(seed: u64) -> impl FnMut() -> f64 {
        super::microbench::uniform_noise(seed)
    }

    /// Lane `k` of a computed batch is bitwise the scalar contact: force,
    /// torque term and new shear history.
    fn assert_lane_is(b: &Batch, k: usize, pf: &PairForce, sh: &[f64; 3], what: &str) {
        for d in 0..3 {
            assert_eq!(pf.f[d].to_bits(), b.f[d][k].to_bits(), "{what} force {d}");
            assert_eq!(
                pf.tor[d].to_bits(),
                b.tor[d][k].to_bits(),
                "{what} torque {d}"
            );
            assert_eq!(sh[d].to_bits(), b.shear[d][k].to_bits(), "{what} shear {d}");
        }
    }

    #[test]
    fn deep_contact_passes_through_when_faster_than_its_spring_can_stop() {
        // Unit spheres of mass 0.5236 (meff 0.2618) overlapping by 0.6 = 1.2
        // radii: the spring can still absorb 0.4 kn sqrt(0.25) (1 - 0.6^2.5)
        // = 1047.2 J (kn = 7259.26), i.e. stop a closing speed of
        // sqrt(2 * 1047.2 / 0.2618) = 89.44 m/s.
        let (kn, r, meff) = (7259.26, 0.4f64, 0.2618);
        let at = |speed: f64| DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), r * r, -speed * r);
        let slow = at(89.0).unwrap();
        assert!(!slow.passing);
        assert!((slow.overlap - 1.2).abs() < 1e-12 && (slow.speed - 89.0).abs() < 1e-12);
        assert!(at(90.0).unwrap().passing);
        // Separating, or not deeper than the limit: nothing to report.
        assert_eq!(
            DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), r * r, 1.0),
            None
        );
        let shallow = 0.55f64; // overlap 0.9 radii
        assert_eq!(
            DeepContact::check(kn, (3, 7), (0.5, 0.5, meff), shallow * shallow, -1e3),
            None
        );
        // The first pair passing through wins over an earlier deep one.
        let mut slot = None;
        DeepContact::keep_first(&mut slot, slow);
        DeepContact::keep_first(&mut slot, at(100.0).unwrap());
        DeepContact::keep_first(&mut slot, at(200.0).unwrap());
        assert_eq!(slot.map(|d| d.speed), Some(100.0));
    }

    fn model() -> GranHertzHistory {
        GranHertzHistory::new(1.0e4, None, 10.0, None, 0.5, 1, false).unwrap()
    }

    #[test]
    fn head_on_static_overlap_is_hertz() {
        // Two unit-diameter spheres 0.9 apart: overlap 0.1 along x.
        // F = kn * delta * sqrt(delta * R*R/(2R)) with R = 0.5.
        let p = model();
        let mut sh = [0.0; 3];
        let m = 4.0 * std::f64::consts::PI / 3.0 * 0.125;
        let f = contact(
            &p,
            [0.9, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        let delta: f64 = 0.1;
        let expect = 1.0e4 * delta * (delta * 0.25).sqrt();
        assert!(
            (f.f[0] - expect).abs() < 1e-12 * expect,
            "{} vs {expect}",
            f.f[0]
        );
        assert_eq!(f.f[1], 0.0);
        assert_eq!(sh, [0.0; 3]);
        assert!(contact(
            &p,
            [1.0, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true
        )
        .is_none());
    }

    #[test]
    fn normal_damping_opposes_approach() {
        let p = model();
        let m = 1.0;
        let mut sh = [0.0; 3];
        // i at +x moving towards j: vnnr < 0, damping adds repulsion.
        let f = contact(
            &p,
            [0.95, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        let r: f64 = 0.95;
        let ph = ((1.0 - r) * 0.25f64).sqrt();
        let meff = 0.5;
        let ccel = (1.0e4 * (1.0 - r) / r - meff * 10.0 * (-r) / (r * r)) * ph;
        assert!((f.f[0] - r * ccel).abs() < 1e-12 * f.f[0].abs());
    }

    #[test]
    fn sliding_contact_caps_at_coulomb() {
        // Tangential velocity large enough to slide: |Ft| = mu |Fn|.
        let p = model();
        let m = 1.0;
        let mut sh = [0.0; 3];
        for _ in 0..200 {
            let f = contact(
                &p,
                [0.9, 0.0, 0.0],
                [0.0, 50.0, 0.0],
                [0.0; 3],
                [0.0; 3],
                [0.0; 3],
                0.5,
                0.5,
                m,
                m,
                &mut sh,
                1e-4,
                true,
            )
            .unwrap();
            let ft = (f.f[1] * f.f[1] + f.f[2] * f.f[2]).sqrt();
            assert!(ft <= 0.5 * f.f[0].abs() * (1.0 + 1e-12));
        }
        let f = contact(
            &p,
            [0.9, 0.0, 0.0],
            [0.0, 50.0, 0.0],
            [0.0; 3],
            [0.0; 3],
            [0.0; 3],
            0.5,
            0.5,
            m,
            m,
            &mut sh,
            1e-4,
            true,
        )
        .unwrap();
        assert!((f.f[1].abs() - 0.5 * f.f[0]).abs() < 1e-9 * f.f[0]);
        assert!(f.f[1] < 0.0, "friction opposes sliding");
        // Torque on i: -radi * tor, about z for a y-force at -x contact offset.
        assert!(f.tor[2] != 0.0);
    }

    #[test]
    fn batched_kernel_is_bitwise_the_scalar_formulas() {
        // Pseudo-random overlapping pairs, some sliding, some not.
        let p = GranHertzHistory::new(
            7259.25925925926,
            None,
            19.0984514538869,
            None,
            0.5,
            1,
            false,
        )
        .unwrap();
        let mut b = Batch::new();
        let mut rnd = crate::pair::gran_hertz_history::tests::centred_uniform(12345);
        let mut cases = Vec::new();
        for k in 0..BATCH {
            let del = [0.8 + 0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd()];
            let vi = [rnd(), 3.0 * rnd(), rnd()];
            let vj = [rnd(), rnd(), 2.0 * rnd()];
            let wi = [rnd(), 5.0 * rnd(), rnd()];
            let wj = [rnd(), rnd(), rnd()];
            let sh = if k % 3 == 0 {
                [0.0; 3]
            } else {
                [0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()]
            };
            let (ri, rj, mi, mj) = (0.5, 0.5 + 0.01 * rnd(), 0.52 + 0.1 * rnd(), 0.52);
            cases.push((del, vi, vj, wi, wj, sh, ri, rj, mi, mj));
            b.idx[k] = k as u32;
            let rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
            b.set_lane(
                k,
                (del, rsq),
                (vi, vj),
                (wi, wj, ri, rj),
                sh,
                Some((mi, mj)),
            );
        }
        b.n = BATCH;
        batch_kernel::<true, false, PER_PAIR>(&p, &Uniform::new(0.5, 1.0), &mut b, 1e-4);
        let mut slid = 0;
        for (k, c) in cases.iter().enumerate() {
            let (del, vi, vj, wi, wj, mut sh, ri, rj, mi, mj) = *c;
            let before = sh;
            let pf = contact(&p, del, vi, vj, wi, wj, ri, rj, mi, mj, &mut sh, 1e-4, true).unwrap();
            assert_lane_is(&b, k, &pf, &sh, &format!("pair {k}"));
            let fs = (pf.f[1].powi(2) + pf.f[2].powi(2)).sqrt();
            if before != [0.0; 3] && fs > 0.0 && (sh[0] - before[0]).abs() > 1e-3 {
                slid += 1;
            }
        }
        assert!(
            slid > 0,
            "some cases slide (the Coulomb rescale is exercised)"
        );
    }

    #[test]
    fn uniform_kernels_are_bitwise_the_scalar_formulas() {
        // Same radius and mass everywhere: radsum 1.0 (a power of two, the
        // division becomes a product) and 1.2 (it stays a division).
        let p = GranHertzHistory::new(
            7259.25925925926,
            None,
            19.0984514538869,
            None,
            0.5,
            1,
            false,
        )
        .unwrap();
        for (r0, m0, radii) in [(0.5, 0.52, UNIFORM_POW2), (0.6, 0.9, UNIFORM)] {
            let u = Uniform::new(r0, m0);
            assert_eq!(u.radsum_is_power_of_two(), radii == UNIFORM_POW2);
            let mut b = Batch::new();
            let mut rnd = crate::pair::gran_hertz_history::tests::centred_uniform(777);
            let mut cases = Vec::new();
            for k in 0..BATCH {
                let del = [2.0 * r0 * (0.85 + 0.2 * rnd()), 0.3 * rnd(), 0.3 * rnd()];
                let (vi, vj) = ([rnd(), 3.0 * rnd(), rnd()], [rnd(), rnd(), 2.0 * rnd()]);
                let (wi, wj) = ([rnd(), 5.0 * rnd(), rnd()], [rnd(), rnd(), rnd()]);
                let sh = [0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd()];
                cases.push((del, vi, vj, wi, wj, sh));
                let rsq = del[0] * del[0] + del[1] * del[1] + del[2] * del[2];
                b.set_lane(k, (del, rsq), (vi, vj), (wi, wj, r0, r0), sh, None);
            }
            b.n = BATCH;
            kernel_for(true, false, radii)(&p, &u, &mut b, 1e-4);
            for (k, &(del, vi, vj, wi, wj, mut sh)) in cases.iter().enumerate() {
                let pf = contact(&p, del, vi, vj, wi, wj, r0, r0, m0, m0, &mut sh, 1e-4, true)
                    .expect("overlapping");
                assert_lane_is(&b, k, &pf, &sh, &format!("r0 {r0} pair {k}"));
            }
        }
    }

    #[test]
    fn sieve_fed_kernel_is_bitwise_the_scalar_formulas() {
        // A row of touching spheres (and one far pair): separations by the
        // sieve, the touching ones picked, the kernel gathering their
        // inputs itself; per pair radii and masses, and uniform ones.
        let p = GranHertzHistory::new(7259.26, None, 15.3, None, 0.5, 1, false).unwrap();
        for per_pair in [true, false] {
            let mut a = crate::engine::atoms::Atoms::default();
            let mut rnd = crate::pair::gran_hertz_history::tests::centred_uniform(4242);
            for k in 0..12 {
                let x = [0.3 * rnd(), 0.9 * k as f64, 0.2 * rnd()];
                a.push_default(k + 1, 1, x);
                let k = k as usize;
                a.v[k] = [rnd(), 2.0 * rnd(), rnd()];
                a.omega[k] = [3.0 * rnd(), rnd(), rnd()];
                a.radius[k] = if per_pair { 0.5 + 0.02 * rnd() } else { 0.5 };
                a.rmass[k] = if per_pair { 0.52 + 0.1 * rnd() } else { 0.52 };
            }
            let pairs: Vec<(u32, u32)> = (0..11).map(|i| (i, i + 1)).chain([(0, 11)]).collect();
            let bi: Vec<u32> = pairs.iter().map(|q| q.0).collect();
            let bj: Vec<u32> = pairs.iter().map(|q| q.1).collect();
            let bs = vec![13u8; pairs.len()];
            let shear: Vec<[f64; 3]> = (0..pairs.len())
                .map(|_| [0.02 * rnd(), 0.02 * rnd(), 0.02 * rnd()])
                .collect();
            let uniform = (!per_pair).then(|| Uniform::new(0.5, 0.52));
            let mut sv = Sieve::new();
            let shifts = [[0.0; 3]; 27];
            sv.separations(
                &a.x,
                &a.radius,
                (&bi, &bj, &bs),
                &shifts,
                uniform.map(|u| u.rad),
            );
            let mut touch = vec![false; pairs.len()];
            let mut hist = shear.clone();
            let nt = sv.pick(&mut touch, &mut hist, (&bi, &bj));
            assert_eq!(nt, 11, "the far pair is not touching");
            let radii = match uniform {
                Some(u) if u.radsum_is_power_of_two() => UNIFORM_POW2,
                Some(_) => UNIFORM,
                None => PER_PAIR,
            };
            let u = uniform.unwrap_or(Uniform::new(0.0, 0.0));
            // As chunk_forces calls it: the picks rounded up to whole
            // vectors (the spare lanes on copies of the first pick, which
            // the pick leaves after the last), from a lane offset into the
            // batch.
            let at = 5;
            let mut b = Batch::new();
            let len = whole_vectors(nt);
            assert_eq!(len, 16);
            assert!(sv.picked[nt..len].iter().all(|&t| t == sv.picked[0]));
            assert!(sv.pi[nt..len].iter().all(|&i| i == sv.pi[0]));
            assert!(sv.pj[nt..len].iter().all(|&j| j == sv.pj[0]));
            sieve_kernel_for(true, false, radii)(
                &p,
                &u,
                &mut b,
                (at, &sv, 0, len),
                &a,
                &hist,
                1e-4,
            );
            let picked = &sv.picked[..nt];
            for (k, &t) in picked.iter().enumerate() {
                assert_eq!((sv.pi[k], sv.pj[k]), (bi[t as usize], bj[t as usize]));
            }
            for (k, &t) in picked.iter().enumerate() {
                let (i, j) = (bi[t as usize] as usize, bj[t as usize] as usize);
                let del = [
                    a.x[i][0] - a.x[j][0],
                    a.x[i][1] - a.x[j][1],
                    a.x[i][2] - a.x[j][2],
                ];
                let mut sh = shear[t as usize];
                let (ri, rj, mi, mj) = (a.radius[i], a.radius[j], a.rmass[i], a.rmass[j]);
                let pf = contact(
                    &p, del, a.v[i], a.v[j], a.omega[i], a.omega[j], ri, rj, mi, mj, &mut sh, 1e-4,
                    true,
                )
                .expect("overlapping");
                assert_lane_is(&b, at + k, &pf, &sh, &format!("pair {k}"));
            }
        }
    }

    #[test]
    fn flush_adds_in_lammps_order_and_stores_the_history() {
        // Three pairs of atom 10 (with j = 11, 12, 11): i's sum is order
        // sensitive ((1e16 + 1) - 1e16 is 0, not 1), j takes the negated
        // forces, torque terms are scaled by the radius, and each pair's
        // new history lands in its place.
        let mut b = Batch::new();
        b.n = 3;
        for d in 0..3 {
            b.f[d][..3].copy_from_slice(&[1e16, 1.0, -1e16]);
            b.tor[d][..3].copy_from_slice(&[4.0, 8.0, 16.0]);
            b.shear[d][..3].copy_from_slice(&[0.1, 0.2, 0.3]);
        }
        b.rsq[..3].copy_from_slice(&[0.99; 3]);
        b.idx[..3].copy_from_slice(&[2, 0, 1]);
        let (mut owner, mut jof) = ([0u32; BATCH], [0u32; BATCH]);
        owner[..3].copy_from_slice(&[10; 3]);
        jof[..3].copy_from_slice(&[11, 12, 11]);
        let mut shear = vec![[0.0; 3]; 4];
        let (mut f, mut t) = (vec![[0.0; 3]; 16], vec![[0.0; 3]; 16]);
        let u = Uniform::new(0.5, 0.52);
        let mut res = ChunkOut::default();
        let lanes = (&owner, &jof, &[false; BATCH]);
        let deep = flush::<false, true>(
            &b,
            lanes,
            (&mut shear, &mut f, &mut t),
            (0, 16),
            u,
            &mut res,
        );
        assert_eq!(deep.n, 0);
        assert_eq!((f[10], f[11], f[12]), ([0.0; 3], [0.0; 3], [-1.0; 3]));
        assert_eq!((t[10], t[11], t[12]), ([-14.0; 3], [-10.0; 3], [-4.0; 3]));
        assert_eq!(shear[..3], [[0.2; 3], [0.3; 3], [0.1; 3]]);
        assert_eq!(shear[3], [0.0; 3]);
    }

    #[test]
    fn vector_pick_is_the_scalar_pick() {
        #[cfg(target_arch = "x86_64")]
        {
            if !crate::engine::avx512() {
                eprintln!("no AVX-512 here: the vector pick is not exercised");
                return;
            }
            let mut rnd = centred_uniform(7);
            // Block lengths around the vector width, and touching fractions
            // from none to all (and pairs that stop touching).
            for m in [0, 1, 15, 16, 17, 31, 100, 255, 256] {
                for frac in [-0.6, -0.2, 0.0, 0.3, 0.6] {
                    let mut sv = Sieve::new();
                    let mut touch = vec![false; m];
                    let mut shear = vec![[0.0; 3]; m];
                    let bi: Vec<u32> = (0..m as u32).map(|t| 7 * t + 3).collect();
                    let bj: Vec<u32> = (0..m as u32).map(|t| 5 * t + 1000).collect();
                    for t in 0..m {
                        sv.touching[t] = rnd() < frac;
                        touch[t] = rnd() < 0.0;
                        shear[t] = [rnd(), rnd(), rnd()];
                    }
                    let mut sv2 = Sieve::new();
                    sv2.touching = sv.touching;
                    let (mut touch2, mut shear2) = (touch.clone(), shear.clone());
                    let n = unsafe { sv.pick_avx512(&mut touch, &mut shear, (&bi, &bj)) };
                    let n2 = sv2.pick_scalar(&mut touch2, &mut shear2, (&bi, &bj), 0, 0);
                    assert_eq!(n, n2, "count, m = {m}");
                    assert_eq!(sv.picked[..n], sv2.picked[..n2], "places, m = {m}");
                    assert_eq!(sv.pi[..n], sv2.pi[..n2], "i, m = {m}");
                    assert_eq!(sv.pj[..n], sv2.pj[..n2], "j, m = {m}");
                    for (k, &t) in sv.picked[..n].iter().enumerate() {
                        assert_eq!((sv.pi[k], sv.pj[k]), (bi[t as usize], bj[t as usize]));
                    }
                    assert_eq!(touch, touch2, "flags, m = {m}");
                    assert_eq!(shear, shear2, "history, m = {m}");
                    let expect = sv.touching[..m].iter().filter(|&&t| t).count();
                    assert_eq!(n, expect, "every touching candidate picked");
                }
            }
        }
    }
}
