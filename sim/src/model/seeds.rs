//! Independent, reproducible random streams derived from one master seed.
//!
//! Each noise source asks for its own stream by name (`"roll_sensor"`,
//! `"pixel_noise"`, ...), so adding a sensor never changes another sensor's
//! noise. Streams are ChaCha8 generators seeded by SplitMix64 over the master
//! seed and an FNV-1a hash of the name (Steele et al., "Fast splittable
//! pseudorandom number generators", OOPSLA 2014). No global state.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// One SplitMix64 step: a well-mixed 64-bit function of `x`.
pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 64-bit FNV-1a hash of `bytes` (Fowler, Noll, Vo): the one stable
/// hash of names and texts (stream names here, campaign run ids, the
/// recording's layout ids).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// The 64-bit seed of stream `name` under `master`, further split by `index`
/// (e.g. the frame number), so per-frame noise needs no shared state.
pub fn stream_seed(master: u64, name: &str, index: u64) -> u64 {
    splitmix64(splitmix64(master ^ fnv1a(name.as_bytes())) ^ splitmix64(index.wrapping_add(1)))
}

/// A generator for stream `name` of `master`.
pub fn stream(master: u64, name: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(stream_seed(master, name, 0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(7, "roll_sensor").random();
        let b: u64 = stream(7, "roll_sensor").random();
        let c: u64 = stream(7, "pitch_sensor").random();
        let d: u64 = stream(8, "roll_sensor").random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
        assert_ne!(stream_seed(7, "x", 0), stream_seed(7, "x", 1));
    }
}
