//! lmpgran: a LAMMPS-compatible input-script interpreter with its own
//! granular (DEM) engine.
//!
//! - [`input`] reads scripts (lexing, substitution, expressions, commands)
//!   and builds the scene;
//! - [`engine`] runs it (atoms, neighbor lists, integration), with the
//!   contact models in [`pair`], walls and integrators in [`fix`], and
//!   geometry in [`region`];
//! - [`output`] observes the engine: dumps, thermo, the log;
//! - [`diff`] compares two LAMMPS-format dumps;
//! - [`analyze`] turns dumps into the thesis's measurements and figures.

// Loops over the three coordinates index several arrays at once; iterator
// chains would hide the arithmetic that must match LAMMPS's.
#![allow(clippy::needless_range_loop)]
// Every unsafe block says why it is sound; every unsafe fn, its contract.
#![warn(clippy::undocumented_unsafe_blocks, clippy::missing_safety_doc)]

pub mod analyze;
pub mod args;
pub mod cformat;
pub mod checkpoint;
pub mod cli;
pub mod contact;
pub mod diff;
pub mod engine;
pub mod error;
pub mod fix;
#[doc(hidden)]
pub mod fuzz;
pub mod input;
pub mod output;
pub mod pair;
pub mod plot;
pub mod region;
pub mod restart;
pub mod signals;
pub mod sweep;
#[doc(hidden)]
pub mod test_support;
