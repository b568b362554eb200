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
