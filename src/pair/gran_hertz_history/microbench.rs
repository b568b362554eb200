//! The pair pass's three inner loops timed alone, their data in L1: the
//! separation sieve, the Hertz kernel and the flush, each the fastest of
//! many repeats. Whole runs on a shared machine drift far more than these
//! do, so they tell a change to one loop from the noise, and how far the
//! loops run in a real pass from their speed in the cache
//! (`cargo bench --bench kernels`). Not part of the engine's interface.

use super::flush::flush;
use super::kernel::{sieve_kernel_for, Batch, Uniform, BATCH, UNIFORM_POW2};
use super::pass::ChunkOut;
use super::sieve::{Sieve, SIEVE};
use super::GranHertzHistory;
use crate::engine::atoms::Atoms;
use crate::test_support::centred_uniform;
use std::hint::black_box;
use std::time::Instant;

/// The fastest of `rounds` timings of `reps` calls, in ns per item.
fn best_ns(rounds: usize, reps: usize, items: usize, mut call: impl FnMut()) -> f64 {
    let mut best = f64::MAX;
    for _ in 0..rounds {
        let t = Instant::now();
        for _ in 0..reps {
            call();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / (reps * items) as f64);
    }
    best
}

/// The core clock in GHz: a chain of dependent integer additions, one
/// per cycle.
pub fn clock_ghz() -> f64 {
    let n = 200_000_000u64;
    best_ns(5, 1, 1, || {
        let mut x = 0u64;
        for _ in 0..n {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: one register addition, no memory.
            unsafe {
                std::arch::asm!("add {0}, 1", inout(reg) x, options(nomem, nostack));
            }
            #[cfg(not(target_arch = "x86_64"))]
            {
                x = black_box(x) + 1;
            }
        }
        black_box(x);
    })
    .recip()
        * n as f64
}

/// A row of spheres along y, pairs (2k, 2k + 1) overlapping by about 7 %
/// of a diameter, random velocities, spins and shear history: the
/// thesis's material (E = 1e4 Pa, unit diameters). (The kernel is
/// branch-free, so its time does not depend on which lanes slide.)
fn touching_row() -> (GranHertzHistory, Atoms, Vec<u32>, Vec<u32>, Vec<[f64; 3]>) {
    let p = GranHertzHistory::new(7259.26, Some(9074.07), 15.3, None, 0.5, 1, false)
        .expect("valid model");
    let mut a = Atoms::default();
    let mut rnd = centred_uniform(4242);
    for k in 0..600 {
        a.push_default(k + 1, 1, [0.05 * rnd(), 0.93 * k as f64, 0.05 * rnd()]);
        let k = k as usize;
        a.v[k] = [rnd(), 2.0 * rnd(), rnd()];
        a.omega[k] = [3.0 * rnd(), rnd(), rnd()];
        a.radius[k] = 0.5;
        a.rmass[k] = 0.52;
    }
    let bi: Vec<u32> = (0..SIEVE as u32 - 1).map(|i| 2 * i).collect();
    let bj: Vec<u32> = bi.iter().map(|i| i + 1).collect();
    let shear = (0..bi.len())
        .map(|_| [0.02 * rnd(), 0.02 * rnd(), 0.02 * rnd()])
        .collect();
    (p, a, bi, bj, shear)
}

/// The Hertz kernel fed by the sieve (history update, uniform radii whose
/// sum is a power of two, as in the thesis scene), in calls of 64 pairs:
/// ns per pair.
pub fn kernel_ns_per_pair() -> f64 {
    let (p, a, bi, bj, mut shear) = touching_row();
    let u = Uniform::new(0.5, 0.52);
    let mut sv = Sieve::new();
    let bs = vec![13u8; bi.len()];
    sv.separations(
        &a.x,
        &a.radius,
        (&bi, &bj, &bs),
        &[[0.0; 3]; 27],
        Some(u.rad),
    );
    let mut touch = vec![false; bi.len()];
    let nt = sv.pick(&mut touch, &mut shear, (&bi, &bj));
    assert_eq!(nt, bi.len(), "every pair of the row touches");
    let kernel = sieve_kernel_for(true, false, UNIFORM_POW2);
    let mut b = Batch::new();
    let mut call = 0;
    best_ns(20, 20_000, BATCH, || {
        let t0 = call % 3 * BATCH;
        call += 1;
        kernel(
            &p,
            &u,
            &mut b,
            (0, &sv, t0, BATCH),
            &a,
            black_box(&shear),
            1e-4,
        );
    })
}

/// The separation sieve over a block of 256 candidates (two or three per
/// i, j up to 300 atoms on), with one radius or per-atom radii: ns per
/// candidate.
pub fn separations_ns_per_candidate(uniform: bool) -> f64 {
    let mut rnd = centred_uniform(77);
    let n = 4000;
    let x: Vec<[f64; 3]> = (0..n)
        .map(|_| [10.0 * rnd(), 10.0 * rnd(), 10.0 * rnd()])
        .collect();
    let rad = vec![0.5; n];
    let (mut bi, mut bj) = (vec![], vec![]);
    let mut i = 100u32;
    while bi.len() < SIEVE {
        for q in 0..2 + bi.len() as u32 % 2 {
            bi.push(i);
            bj.push(i + 1 + q * 97 % 300);
        }
        i += 1;
    }
    bi.truncate(SIEVE);
    bj.truncate(SIEVE);
    let bs = vec![13u8; SIEVE];
    let mut sv = Sieve::new();
    let r0 = uniform.then_some(0.5);
    best_ns(20, 20_000, SIEVE, || {
        sv.separations(black_box(&x), &rad, (&bi, &bj, &bs), &[[0.0; 3]; 27], r0);
    })
}

/// How the flush's pairs meet their atoms.
#[derive(Clone, Copy, Debug)]
pub enum FlushCase {
    /// Runs of this many pairs per i, j up to 300 atoms after i.
    Runs(usize),
    /// Runs of two, every j in a later chunk (no j share here).
    LaterChunk,
}

/// The flush of one batch of 64 pairs into a chunk of 2048 atoms (uniform
/// radii, no virial): ns per pair.
pub fn flush_ns_per_pair(case: FlushCase) -> f64 {
    let mut rnd = centred_uniform(99);
    let mut b = Batch::new();
    let (mut owner, mut jof) = ([0u32; BATCH], [0u32; BATCH]);
    let a0 = 1000u32;
    let run = match case {
        FlushCase::Runs(r) => r.max(1),
        FlushCase::LaterChunk => 2,
    };
    for k in 0..BATCH {
        let i = a0 + 1 + (k / run) as u32;
        owner[k] = i;
        jof[k] = match case {
            FlushCase::Runs(_) => i + 1 + ((rnd() + 0.5) * 300.0) as u32,
            FlushCase::LaterChunk => a0 + 5000,
        };
        for d in 0..3 {
            b.f[d][k] = rnd();
            b.tor[d][k] = rnd();
            b.shear[d][k] = rnd();
            b.del[d][k] = 0.5 * rnd();
        }
        // Touching, not deeply.
        b.rsq[k] = 0.99;
        b.idx[k] = k as u32;
    }
    b.n = BATCH;
    let (mut shear, mut f, mut t) = (
        vec![[0.0; 3]; SIEVE],
        vec![[0.0; 3]; 2048],
        vec![[0.0; 3]; 2048],
    );
    let u = Uniform::new(0.5, 0.52);
    let mut res = ChunkOut::default();
    let sides = [false; BATCH];
    let span = (a0 as usize, a0 as usize + 2048);
    best_ns(30, 20_000, BATCH, || {
        let lanes = (&owner, &jof, &sides);
        let deep = flush::<false, true>(
            black_box(&b),
            lanes,
            (&mut shear, &mut f, &mut t),
            span,
            u,
            &mut res,
        );
        black_box(deep.n);
    })
}
