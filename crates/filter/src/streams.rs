//! Deterministic random streams: one per (seed, step, stage, chunk).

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

/// Stages per step in the step coordinate of [`mcl_resample::stream_rng`].
const STAGES: u64 = 8;

/// The random stream of one chunk of one stage of one step:
/// [`mcl_resample::stream_rng`]`(seed, 8·step + stage, chunk)`, the project's one stream
/// derivation. Part of the value-stability promise.
pub fn stream_rng(seed: u64, step: u64, stage: Stage, chunk: u64) -> Xoshiro256PlusPlus {
    mcl_resample::stream_rng(
        seed,
        step.wrapping_mul(STAGES).wrapping_add(stage as u64),
        chunk,
    )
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
