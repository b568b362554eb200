//! Outputs that observe the engine: `dump custom`, thermo, the log, what
//! a run writes on its due steps ([`outputs`]) and after its end
//! ([`finish`]).

pub mod dump_custom;
pub mod finish;
pub mod log;
pub mod outputs;
pub mod thermo;
