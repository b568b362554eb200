//! The pair pass: the neighbor list's candidates in fixed chunks of
//! atoms, in parallel, each chunk sieved, its touching pairs computed a
//! batch at a time and flushed into its atoms' sums in LAMMPS's order.

use super::deep::{check_deep, DeepContact};
use super::flush::flush;
use super::kernel::{
    kernel_for, sieve_kernel_for, whole_vectors, Batch, Kernel, SieveKernel, Uniform, BATCH, LANES,
    PER_PAIR, UNIFORM, UNIFORM_POW2,
};
use super::sieve::{Sieve, SIEVE};
use super::GranHertzHistory;
use crate::engine::neighbor::acts_on_i_only;

/// What one chunk's force loop hands back: its virial sum and the first
/// pair found passing through each other.
#[derive(Clone, Debug, Default)]
pub(super) struct ChunkOut {
    pub(super) virial: f64,
    pub(super) deep: Option<DeepContact>,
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

/// Make this thread's scratch for the chunks' force loop if it has none.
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
