//! The `mcl` particle filter: MCL, Augmented MCL and KLD-sampling over a structure-of-arrays
//! particle set, with pose estimates and deterministic per-chunk random streams.

mod estimate;
mod filter;
mod kld;
mod particles;
mod recovery;
mod resampling;
mod streams;

pub use estimate::{
    Cluster, ClusterWorkspace, CovarianceEstimator, ESTIMATE_CHUNK, Estimate, EstimateError,
    clusters, estimate, estimate_with,
};
pub use filter::{
    AugmentedConfig, Degeneracy, FilterConfig, FilterError, Initialization, Injection,
    PARTICLE_CHUNK, ParticleFilter, ResamplePolicy, StepReport, UpdateStatus,
};
pub use kld::{BinKey, KldConfig, KldError, SingleBinPolicy};
pub use particles::{Particles, Region, RegionError};
pub use recovery::{RecoveryError, RecoveryEstimator};
pub use resampling::Scheme;
pub use streams::{Stage, stream_rng};
