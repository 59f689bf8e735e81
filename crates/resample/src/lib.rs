//! Resampling for `mcl`: log-weights, log-sum-exp normalisation, ESS, four resamplers on one
//! inverse-CDF merge core, in-place gather of structure-of-arrays particles, and resampling
//! policies. Deterministic and rayon-parallel.
//!
//! # The pieces
//! * [`LogWeights`]: accumulate log-likelihoods, [`normalize`](LogWeights::normalize) by
//!   log-sum-exp, ESS, and the Augmented-MCL average `ℓ_avg = ln Σ w̃_{t−1,i} p(z | x_i)`
//!   (`probrob.md` §0.3, §5.6, §6.2); degenerate states as typed errors.
//! * [`Resampler`] with a [`Scheme`]: [`Multinomial`](Scheme::Multinomial) (sorted uniforms in
//!   O(N)), [`Stratified`](Scheme::Stratified), [`Systematic`](Scheme::Systematic) (the book's
//!   low-variance sampler, offset in (0, 1/M]) and [`Residual`](Scheme::Residual), writing `u32`
//!   ancestor indices (`probrob.md` §5).
//! * [`SoaGather`]: applies ancestors to `(x, y, θ)` columns through reusable spare columns;
//!   [`Resampler::resample_gather`] resamples and gathers in one pass (what a filter runs).
//! * [`ResamplePolicy`]: ESS below a fraction of N (default 0.5), every k updates, or always.
//! * [`stream_rng`]: the per-chunk random stream derivation that the whole project uses.
//!
//! # Determinism
//! The chunk, not the thread, owns randomness and round-off. Particles are cut into chunks of a
//! fixed length ([`Execution`]); every float reduction is a per-chunk partial combined in chunk
//! order (never a rayon float sum), and every random draw comes from a stream derived from the
//! caller's one `u64` key and the chunk index. Results are bit-identical at any thread count and
//! with the `parallel` cargo feature (on by default) off.
//!
//! # Memory
//! A filter keeps one [`LogWeights`] (8 bytes per particle, resampled in place) and one
//! ancestors `Vec<u32>` (4 bytes), plus spare columns for the gather: one (8 bytes) for
//! [`SoaGather::gather_columns`], which gathers column by column, or one per column for
//! [`Resampler::resample_gather`], which resamples and gathers in one pass. With `(x, y, θ)`
//! that is 44 or 60 bytes per particle, allocated once.
//!
//! # Example: one MCL resampling step
//! ```
//! use mcl_resample::{LogWeights, ResamplePolicy, Resampler, Scheme, SoaGather};
//! use rand::SeedableRng;
//! use rand_xoshiro::Xoshiro256PlusPlus;
//!
//! let n = 4;
//! let (mut x, mut y, mut theta) = (vec![0.0, 1.0, 2.0, 3.0], vec![0.0; 4], vec![0.0; 4]);
//! let mut weights = LogWeights::uniform(n);
//! let mut ancestors = vec![0u32; n];
//! let mut gather = SoaGather::with_capacity(n);
//! let resampler = Resampler::new(Scheme::Systematic);
//! let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
//!
//! weights.accumulate(&[-1e4, -1e4 + 6f64.ln(), f64::NEG_INFINITY, -1e4])?;
//! let stats = weights.normalize()?;
//! if ResamplePolicy::default().should_resample(stats.ess, n, 1) {
//!     resampler.resample(&mut weights, &mut ancestors, &mut rng)?;
//!     gather.gather_columns(&ancestors, &mut [&mut x, &mut y, &mut theta])?;
//! }
//! // N·w̃ = (0.5, 3, 0, 0.5): three copies of particle 1, one of particle 0 or 3.
//! assert_eq!(x, [1.0, 1.0, 1.0, 3.0]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod core;
mod exec;
mod gather;
#[cfg(target_arch = "x86_64")]
mod merge512;
mod policy;
mod scheme;
mod stream;
mod weights;

pub use exec::{Execution, ExecutionError};
pub use gather::SoaGather;
pub use policy::{PolicyError, ResamplePolicy};
pub use scheme::{
    AncestorError, ParseSchemeError, ResampleError, Resampler, Scheme, offspring_counts,
};
pub use stream::{stream_key, stream_rng};
pub use weights::{LogWeights, Normalized, WeightError};
