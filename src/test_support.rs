//! Reproducible pseudo-random inputs for the unit tests and the
//! microbenchmarks: one generator, so that every test draws from the same
//! kind of stream. Compiled in every build, because the microbenchmarks
//! (`pair::gran_hertz_history::microbench`, run by `cargo bench`) use it
//! too. Not part of the engine's interface.

/// Uniform numbers in [-0.5, 0.5) from a 64-bit linear congruential
/// generator (its top 53 bits), the same sequence for a seed.
pub fn centred_uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    }
}

/// The soft contact of the golden two-sphere cases (E = 1e4 Pa, as the
/// thesis's softest; friction 0.5), for kernel tests.
pub fn thesis_model() -> crate::pair::gran_hertz_history::GranHertzHistory {
    crate::pair::gran_hertz_history::GranHertzHistory::new(
        7259.25925925926,
        None,
        19.0984514538869,
        None,
        0.5,
        1,
        false,
    )
    .expect("valid parameters")
}
