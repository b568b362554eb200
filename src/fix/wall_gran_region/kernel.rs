//! The Hertz contact arithmetic over batches of wall contacts, and its
//! monomorphised variants.

use super::pass::AtomsChunk;
use super::sieve::WallSieve;
use crate::contact::hertz::normal_ccel;
use crate::contact::hertz::tangential;
use crate::engine::MAX_CHUNK;
use crate::pair::gran_hertz_history::GranHertzHistory;
use crate::region::Contact;

/// Contacts per batch of the vectorised kernel.
pub(super) const BATCH: usize = 64;

/// Structure-of-arrays inputs and outputs of one batch of wall contacts.
pub(super) struct Batch {
    pub(super) n: usize,
    pub(super) atom: [u32; BATCH],
    pub(super) slot: [u32; BATCH],
    pub(super) del: [[f64; BATCH]; 3],
    pub(super) r: [f64; BATCH],
    pub(super) crad: [f64; BATCH],
    pub(super) v: [[f64; BATCH]; 3],
    pub(super) w: [[f64; BATCH]; 3],
    pub(super) radius: [f64; BATCH],
    pub(super) meff: [f64; BATCH],
    pub(super) h: [[f64; BATCH]; 3],
    pub(super) f: [[f64; BATCH]; 3],
    pub(super) tor: [[f64; BATCH]; 3],
}

impl Batch {
    pub(super) fn new() -> Box<Self> {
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

impl Batch {
    /// The next lane: atom (chunk-local), history slot, the contact, the
    /// atom's velocity and spin, the slot's history, radius and mass.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn push(
        &mut self,
        (atom, slot): (usize, usize),
        ct: &Contact,
        (v, w, h): ([f64; 3], [f64; 3], [f64; 3]),
        radius: f64,
        rmass: f64,
    ) {
        let k = self.n;
        self.atom[k] = atom as u32;
        self.slot[k] = slot as u32;
        for d in 0..3 {
            self.del[d][k] = ct.del[d];
            self.v[d][k] = v[d];
            self.w[d][k] = w[d];
            self.h[d][k] = h[d];
        }
        self.r[k] = ct.r;
        self.crad[k] = ct.radius;
        self.radius[k] = radius;
        self.meff[k] = rmass;
        self.n += 1;
    }
}

/// `FixWallGran::hertz_history` over a batch, branch-free so it vectorises;
/// every lane does the IEEE operations of LAMMPS's scalar code, in its
/// order. With `AXIS` every contact is with a flat face normal to an axis
/// (block regions): `del` then has one non-zero component, so the two
/// vanishing `del_k * vnnr / rsq` are `del_k * vnnr` exactly and the
/// curved-surface factor is never needed, nor the square root of `r * r`
/// (see [`lane`]).
#[inline(never)]
pub(super) fn batch_kernel<const UPDATE: bool, const LIMIT: bool, const AXIS: bool>(
    p: &GranHertzHistory,
    b: &mut Batch,
    dt: f64,
) {
    for k in 0..b.n {
        let (h, f, tor) = lane::<UPDATE, LIMIT, AXIS>(
            p,
            ([b.del[0][k], b.del[1][k], b.del[2][k]], b.r[k], b.crad[k]),
            (
                [b.v[0][k], b.v[1][k], b.v[2][k]],
                [b.w[0][k], b.w[1][k], b.w[2][k]],
            ),
            (b.radius[k], b.meff[k]),
            [b.h[0][k], b.h[1][k], b.h[2][k]],
            dt,
        );
        for d in 0..3 {
            b.h[d][k] = h[d];
            b.f[d][k] = f[d];
            b.tor[d][k] = tor[d];
        }
    }
}

/// One wall contact (`del`, its length `r`, surface curvature radius
/// `crad`) of a sphere with velocity `v`, spin `w`, radius and mass, and
/// its history `h`: the new history, the force and the torque term.
/// The lane form of [`contact::hertz::wall_contact`](crate::contact::hertz::wall_contact):
/// the normal force and the tangential part are the pair's inlined
/// functions; the rest is the wall's own in LAMMPS (`vn` divided by `rsq`,
/// not times `rsqinv`; one sphere's spin; flat or curved `polyhertz`).
/// `kernels_are_bitwise_the_reference_wall_contact` checks it bit for bit.
#[inline(always)]
fn lane<const UPDATE: bool, const LIMIT: bool, const AXIS: bool>(
    p: &GranHertzHistory,
    (del, r0, crad): ([f64; 3], f64, f64),
    (v, w): ([f64; 3], [f64; 3]),
    (radius, meff): (f64, f64),
    h: [f64; 3],
    dt: f64,
) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let [dx, dy, dz] = del;
    let rsq = r0 * r0;
    // AXIS relies on IEEE-754 here: the correctly rounded sqrt of the
    // rounded r0 * r0 is r0 exactly (round to nearest, no overflow or
    // underflow, true of any contact distance), so r0 is LAMMPS's r.
    let r = if AXIS { r0 } else { rsq.sqrt() };
    let rinv = 1.0 / r;
    let rsqinv = 1.0 / rsq;
    let [vr1, vr2, vr3] = v;
    let vnnr = vr1 * dx + vr2 * dy + vr3 * dz;
    let (vt1, vt2, vt3) = if AXIS {
        let dn = (dx + dy + dz) * vnnr / rsq;
        let vn = |d: f64| if d == 0.0 { d * vnnr } else { dn };
        (vr1 - vn(dx), vr2 - vn(dy), vr3 - vn(dz))
    } else {
        (
            vr1 - dx * vnnr / rsq,
            vr2 - dy * vnnr / rsq,
            vr3 - dz * vnnr / rsq,
        )
    };
    let wr1 = radius * w[0] * rinv;
    let wr2 = radius * w[1] * rinv;
    let wr3 = radius * w[2] * rinv;
    // LAMMPS's wall spring is kn (radius - r) / r: the pair's, radsum the sphere's radius.
    let mut ccel = normal_ccel((p.kn, p.gamman), radius, (r, rinv, rsqinv), meff, vnnr);
    let flat = ((radius - r) * radius).sqrt();
    let polyhertz = if AXIS {
        flat
    } else {
        let curved = ((radius - r) * radius * crad / (crad + radius)).sqrt();
        if crad == 0.0 {
            flat
        } else {
            curved
        }
    };
    ccel *= polyhertz;
    tangential::<UPDATE, LIMIT>(
        p,
        [dx, dy, dz],
        r,
        rinv,
        rsqinv,
        [vt1, vt2, vt3],
        [wr1, wr2, wr3],
        h,
        meff,
        polyhertz,
        ccel,
        dt,
    )
}

/// The fast-path contacts of a chunk (`sv.fast`: one face of a block,
/// continuing last step's only contact, history in slot 0), computed for
/// every atom of the chunk in one vectorised loop straight from the atom
/// arrays and kept only where `fast` is set (selects: the other lanes'
/// results are dropped, and their forces stay bit for bit as they were).
/// With `FIRST`, every atom's force first gets `first` (a fix before the
/// wall adding one vector to all: gravity on equal masses), the wall's
/// contact then, so the sums are the ones the two passes would make.
#[inline(never)]
pub(super) fn single_faces_dense<const UPDATE: bool, const LIMIT: bool, const FIRST: bool>(
    p: &GranHertzHistory,
    sv: &WallSieve,
    a: &AtomsChunk,
    (fc, tc, shear): ForceTorqueShear,
    first: [f64; 3],
    dt: f64,
) {
    let n = fc.len().min(MAX_CHUNK);
    let (fc, tc, shear) = (&mut fc[..n], &mut tc[..n], &mut shear[..n]);
    let (v, w, rad, m) = (&a.v[..n], &a.omega[..n], &a.radius[..n], &a.rmass[..n]);
    for li in 0..n {
        let fast = sv.fast[li];
        let code = sv.code[li];
        let (dim, lower) = (code / 2, code.is_multiple_of(2));
        // Lanes off the fast path get a harmless stand-in distance.
        let delta = if fast { sv.dist[li] } else { 0.5 * rad[li] };
        let signed = if lower { delta } else { -delta };
        let del = [
            if dim == 0 { signed } else { 0.0 },
            if dim == 1 { signed } else { 0.0 },
            if dim == 2 { signed } else { 0.0 },
        ];
        let (h, f, tor) = lane::<UPDATE, LIMIT, true>(
            p,
            (del, delta, 0.0),
            (v[li], w[li]),
            (rad[li], m[li]),
            shear[li],
            dt,
        );
        let (mut f0, t0, h0) = (fc[li], tc[li], shear[li]);
        if FIRST {
            f0 = [f0[0] + first[0], f0[1] + first[1], f0[2] + first[2]];
        }
        let radius = rad[li];
        fc[li] = [
            if fast { f0[0] + f[0] } else { f0[0] },
            if fast { f0[1] + f[1] } else { f0[1] },
            if fast { f0[2] + f[2] } else { f0[2] },
        ];
        tc[li] = [
            if fast { t0[0] - radius * tor[0] } else { t0[0] },
            if fast { t0[1] - radius * tor[1] } else { t0[1] },
            if fast { t0[2] - radius * tor[2] } else { t0[2] },
        ];
        shear[li] = [
            if fast { h[0] } else { h0[0] },
            if fast { h[1] } else { h0[1] },
            if fast { h[2] } else { h0[2] },
        ];
    }
}

/// A chunk's forces, torques and slot-0 histories, as the dense kernel updates them.
pub(super) type ForceTorqueShear<'a> = (&'a mut [[f64; 3]], &'a mut [[f64; 3]], &'a mut [[f64; 3]]);

/// The chunk's fast contacts, from [`WallSieve::split`]'s marks.
type DenseKernel = fn(&GranHertzHistory, &WallSieve, &AtomsChunk, ForceTorqueShear, [f64; 3], f64);

/// `$f::<A, B, C>` for the values of three flags: the kernel
/// monomorphised for that combination.
macro_rules! for_flags {
    ($f:ident, $a:expr, $b:expr, $c:expr) => {
        match ($a, $b, $c) {
            (false, false, false) => $f::<false, false, false>,
            (true, false, false) => $f::<true, false, false>,
            (false, true, false) => $f::<false, true, false>,
            (true, true, false) => $f::<true, true, false>,
            (false, false, true) => $f::<false, false, true>,
            (true, false, true) => $f::<true, false, true>,
            (false, true, true) => $f::<false, true, true>,
            (true, true, true) => $f::<true, true, true>,
        }
    };
}

pub(super) fn dense_kernel_for(update: bool, limit: bool, first: bool) -> DenseKernel {
    for_flags!(single_faces_dense, update, limit, first)
}

type Kernel = fn(&GranHertzHistory, &mut Batch, f64);

pub(super) fn kernel_for(update: bool, limit: bool, axis: bool) -> Kernel {
    for_flags!(batch_kernel, update, limit, axis)
}
