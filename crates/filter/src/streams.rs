//! Deterministic random streams: one per (seed, step, stage, chunk).

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The stage of a step that draws random numbers. Each stage has its own streams, so adding
/// draws to one stage never shifts another's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u64)]
pub enum Stage {
    /// Drawing the initial particle set.
    Init = 0,
    /// The motion update.
    Predict = 1,
    /// The resampler.
    Resample = 2,
    /// Augmented MCL's injection.
    Inject = 3,
    /// KLD-sampling's adaptive draw.
    Kld = 4,
}

/// SplitMix64's finaliser: a bijection of u64 with full avalanche.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random stream of one chunk of one stage of one step.
///
/// The four coordinates are chained through SplitMix64's finaliser and the result seeds a
/// `Xoshiro256PlusPlus` (whose `seed_from_u64` expands it with SplitMix64 again). The mapping is
/// part of the value-stability promise: changing it is a value-breaking change.
pub fn stream_rng(seed: u64, step: u64, stage: Stage, chunk: u64) -> Xoshiro256PlusPlus {
    let mut h = mix(seed ^ 0x6d63_6c5f_7374_726d); // "mcl_strm"
    h = mix(h ^ step);
    h = mix(h ^ stage as u64);
    h = mix(h ^ chunk);
    Xoshiro256PlusPlus::seed_from_u64(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_in_every_coordinate() {
        let first = |r: &mut Xoshiro256PlusPlus| r.random::<u64>();
        let base = first(&mut stream_rng(1, 2, Stage::Predict, 3));
        assert_ne!(base, first(&mut stream_rng(2, 2, Stage::Predict, 3)));
        assert_ne!(base, first(&mut stream_rng(1, 3, Stage::Predict, 3)));
        assert_ne!(base, first(&mut stream_rng(1, 2, Stage::Resample, 3)));
        assert_ne!(base, first(&mut stream_rng(1, 2, Stage::Predict, 4)));
        assert_eq!(base, first(&mut stream_rng(1, 2, Stage::Predict, 3)));
    }
}
