//! Pair styles: particle-particle contact forces.

pub mod gran_hertz_history;
