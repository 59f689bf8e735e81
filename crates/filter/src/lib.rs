//! The `mcl` particle filter: MCL, Augmented MCL and KLD-sampling over a structure-of-arrays
//! particle set, with pose estimates and deterministic per-chunk random streams.

mod estimate;
mod filter;
mod kld;
mod particles;
mod recovery;
mod streams;

pub use estimate::{
    Cluster, ClusterWorkspace, CovarianceEstimator, ESTIMATE_CHUNK, Estimate, EstimateError,
    clusters, estimate, estimate_with,
};
pub use filter::{
    AugmentedConfig, FilterConfig, FilterError, Initialization, Injection, PARTICLE_CHUNK,
    ParticleFilter, SMALL_CHUNK, SMALL_SET, StepReport, UpdateStatus, chunk_len,
};
pub use kld::{BinKey, KldConfig, KldError, SingleBinPolicy};
pub use mcl_resample::{ResamplePolicy, Scheme, WeightError};
pub use particles::{Particles, Region, RegionError};
pub use recovery::{RecoveryError, RecoveryEstimator};
pub use streams::{Stage, stream_rng};

/// A number for a message: the shorter of Rust's plain and exponent forms, both exact (`1e308`,
/// not 309 digits).
pub(crate) fn short(v: f64) -> String {
    let (plain, exp) = (v.to_string(), format!("{v:e}"));
    if exp.len() < plain.len() { exp } else { plain }
}
