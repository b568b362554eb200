//! Contact laws shared by the pair styles and the granular walls.

pub mod hertz;
