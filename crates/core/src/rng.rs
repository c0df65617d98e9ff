//! Deterministic random streams. Every pixel (and every grid generator) draws from a
//! stream whose seed depends only on the scene seed and the pixel's own coordinates,
//! so images do not depend on the thread count or the order of work.

use rand::SeedableRng;

/// The generator used everywhere: PCG-XSH-RR 64/32 (O'Neill 2014).
pub type Rng = rand_pcg::Pcg32;

/// SplitMix64 finaliser: a bijective mix of 64 bits.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A stream keyed by the scene seed and any number of integer keys (pixel x, y, frame…).
pub fn stream(seed: u64, keys: &[u64]) -> Rng {
    let mut h = mix64(seed ^ 0x9e37_79b9_7f4a_7c15);
    for &k in keys {
        h = mix64(h ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    }
    Rng::seed_from_u64(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u32 = stream(7, &[1, 2]).gen();
        let b: u32 = stream(7, &[1, 2]).gen();
        let c: u32 = stream(7, &[2, 1]).gen();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
