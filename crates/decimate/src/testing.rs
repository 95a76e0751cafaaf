//! The seeded pseudo-random numbers of this crate's tests: one 64-bit linear congruential
//! generator (Knuth's MMIX constants), so that every test's inputs are fixed by its seed.

/// The generator's successive states after `seed`.
pub(crate) fn lcg(seed: u64) -> impl FnMut() -> u64 {
    let mut state = seed;
    move || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        state
    }
}

/// The number in `[0, 1)` of a state's top 53 bits.
pub(crate) fn unit(state: u64) -> f64 {
    (state >> 11) as f64 / (1u64 << 53) as f64
}

/// Uniform numbers in `[0, 1)` from [`lcg`]'s states.
pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
    let mut next = lcg(seed);
    move || unit(next())
}
