//! Outputs that observe the engine: `dump custom`, thermo, the log.

pub mod dump_custom;
pub mod log;
pub mod thermo;
