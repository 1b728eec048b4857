//! Seeds and random streams: every random quantity in a simulation comes from
//! a seeded, platform-independent generator, so a scenario and a seed give the
//! same bits on any machine and any number of threads.
//!
//! * [`splitmix64`] is the 64-bit finaliser of Steele, Lea & Flood (2014),
//!   used to turn `(seed, index)` pairs into well-mixed independent seeds.
//! * [`stream_seed`] derives the seed of one named stream (wind, sensors, …)
//!   from a run's seed, so adding a stream never shifts another's numbers.
//! * [`Rng`] is ChaCha8 (`rand_chacha`), seeded by `seed_from_u64`.

use rand::SeedableRng;

/// The generator used everywhere in the simulator: ChaCha8, reproducible
/// across platforms and `rand` patch versions.
pub type Rng = rand_chacha::ChaCha8Rng;

/// The SplitMix64 output function of `x`: a bijection on `u64` that mixes
/// every input bit into every output bit.
#[inline]
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of run `index` of a sweep whose spec has seed `seed`:
/// `splitmix64(splitmix64(seed) ^ index)`.
#[inline]
pub const fn run_seed(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ index)
}

/// Named random streams of one run. Each gets its own generator, seeded by
/// [`stream_seed`], so the streams are independent and stable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Drawing a sweep run's random parameters.
    Parameters,
    /// Turbulence (Dryden) noise.
    Wind,
    /// Sensor noise.
    Sensors,
    /// Process noise of a simulated truth model.
    Process,
    /// Anything else a run needs, numbered by the caller.
    Other(u32),
}

impl Stream {
    const fn tag(self) -> u64 {
        match self {
            Stream::Parameters => 0x5041_5241_4D53_0001,
            Stream::Wind => 0x5749_4E44_0000_0002,
            Stream::Sensors => 0x5345_4E53_4F52_0003,
            Stream::Process => 0x5052_4F43_4553_0004,
            Stream::Other(n) => 0x4F54_4845_0000_0000 | n as u64,
        }
    }
}

/// The seed of `stream` within a run seeded with `seed`.
#[inline]
pub const fn stream_seed(seed: u64, stream: Stream) -> u64 {
    splitmix64(seed ^ splitmix64(stream.tag()))
}

/// A generator for `stream` within a run seeded with `seed`.
#[inline]
pub fn stream_rng(seed: u64, stream: Stream) -> Rng {
    Rng::seed_from_u64(stream_seed(seed, stream))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn splitmix64_reference_values() {
        // First outputs of the SplitMix64 generator seeded with 0 (state
        // advanced by the golden gamma before mixing), as in Vigna's
        // reference `splitmix64.c`.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: u64 = stream_rng(7, Stream::Wind).random();
        let b: u64 = stream_rng(7, Stream::Wind).random();
        let c: u64 = stream_rng(7, Stream::Sensors).random();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(run_seed(1, 0), run_seed(1, 1));
        assert_ne!(run_seed(1, 0), run_seed(2, 0));
    }
}
