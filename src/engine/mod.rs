//! The granular engine: atoms, neighbor lists, contact models, walls and
//! integrators. It runs a scene the input layer has built and knows
//! nothing about script text.

pub mod atoms;
pub mod create_atoms;
pub mod domain;
pub mod energy;
pub mod error;
pub mod integrity;
pub mod neighbor;
pub mod pool;
pub mod random_park;
pub mod rebuild;
pub mod reuse;
pub mod run;
pub mod schedule;
pub mod scratch;
pub mod stability;
pub mod sweep;
pub mod system;

pub use system::System;

/// Most atoms per parallel task (chunk) in the force and integration
/// sweeps: the size of the kernels' per-chunk scratch arrays. A power of
/// two, so that index masks bound those arrays.
pub const MAX_CHUNK: usize = 2048;
const _: () = assert!(MAX_CHUNK.is_power_of_two());

/// Fewest atoms per chunk (below it a task's fixed costs dominate).
pub const MIN_CHUNK: usize = 256;

/// Atoms per chunk for `n` atoms on `threads` threads: as few chunks as
/// `MAX_CHUNK` allows, their number a multiple of the thread count and
/// their sizes equal (to a multiple of 16, the vector lanes), so that the
/// threads finish a sweep together. (With 6400 atoms on two threads fixed
/// chunks of 2048 made four tasks of 2048, 2048, 2048 and 256, and two
/// threads were no faster than one.) Every sum is formed in the same order
/// whatever the chunks (the pair pass recomputes pairs across chunk
/// borders), so the choice never changes results.
pub fn chunk_size(n: usize, threads: usize) -> usize {
    let threads = threads.max(1);
    let per_thread = n.div_ceil(threads * MAX_CHUNK).max(1);
    let size = n.div_ceil(threads * per_thread).div_ceil(16) * 16;
    size.clamp(MIN_CHUNK, MAX_CHUNK)
}

/// Whether every index in `v` is below `n` (true for none): the check
/// before unchecked indexing, as a maximum (a reduction without exits, so
/// it vectorises, where a short-circuiting scan would not).
pub fn all_below<T: Copy + Ord + Into<u64>>(v: &[T], n: usize) -> bool {
    v.iter().copied().max().is_none_or(|m| m.into() < n as u64)
}

/// Whether this CPU runs the AVX-512 paths (F, BW and VL: compress and
/// masked loads). Those paths give the same results as the scalar ones,
/// which every other CPU takes.
#[cfg(target_arch = "x86_64")]
pub fn avx512() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512vl")
}

#[cfg(test)]
mod tests {
    #[test]
    fn chunks_are_equal_and_a_multiple_of_the_threads() {
        use super::chunk_size;
        // 30000 atoms: 16 chunks (of 1888, the last 1680) on two threads, 15 on one.
        assert_eq!(chunk_size(30000, 2), 1888);
        assert_eq!(chunk_size(30000, 1), 2000);
        // The case fixed chunks balanced worst: 6399 atoms, two threads.
        assert_eq!(chunk_size(6399, 2), 1600);
        assert_eq!(chunk_size(2000, 2), 1008);
        // Bounds: never above the scratch size, never tiny.
        assert_eq!(chunk_size(10_000_000, 2), super::MAX_CHUNK);
        assert_eq!(chunk_size(100, 2), super::MIN_CHUNK);
        assert_eq!(chunk_size(0, 0), super::MIN_CHUNK);
    }

    #[test]
    fn all_below_is_a_strict_bound_on_every_index() {
        assert!(super::all_below::<u32>(&[], 0));
        assert!(super::all_below(&[3u32, 0, 9], 10));
        assert!(!super::all_below(&[3u32, 10, 9], 10));
        assert!(!super::all_below(&[0u32], 0));
        assert!(super::all_below(&[26u8, 13], 27) && !super::all_below(&[27u8], 27));
    }
}
