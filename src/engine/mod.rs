//! The granular engine: atoms, neighbor lists, contact models, walls and
//! integrators. It runs a scene the input layer has built and knows
//! nothing about script text.

pub mod atoms;
pub mod create_atoms;
pub mod domain;
pub mod energy;
pub mod neighbor;
pub mod random_park;
pub mod run;
pub mod schedule;
pub mod scratch;
pub mod stability;
pub mod system;

pub use system::System;

/// Atoms per parallel task in the force and integration sweeps. Fixed, not
/// derived from the thread count, so that every sum is formed in the same
/// order on any number of threads.
/// A power of two, so that index masks bound per-chunk buffers.
pub const CHUNK: usize = 2048;
const _: () = assert!(CHUNK.is_power_of_two());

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
    fn all_below_is_a_strict_bound_on_every_index() {
        assert!(super::all_below::<u32>(&[], 0));
        assert!(super::all_below(&[3u32, 0, 9], 10));
        assert!(!super::all_below(&[3u32, 10, 9], 10));
        assert!(!super::all_below(&[0u32], 0));
        assert!(super::all_below(&[26u8, 13], 27) && !super::all_below(&[27u8], 27));
    }
}
