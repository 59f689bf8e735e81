//! `ParticleFilter`: MCL, Augmented MCL and KLD-sampling over a structure-of-arrays particle set.

use crate::estimate::{
    Cluster, ClusterWorkspace, CovarianceEstimator, Estimate, EstimateError, clusters,
    estimate_with,
};
use crate::kld::{BinKey, KldConfig};
use crate::particles::{Particles, Region, RegionError};
use crate::recovery::{RecoveryError, RecoveryEstimator};
use crate::streams::{Stage, stream_rng};
use mcl_geometry::{Pose2, PoseGaussian};
use mcl_likelihood::MeasurementModel;
use mcl_likelihood::Precision;
use mcl_resample::{
    LogWeights, Normalized, ResampleError, ResamplePolicy, Resampler, Scheme, SoaGather,
    WeightError,
};
use mcl_sampling::MotionModel;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use std::collections::HashSet;
use std::fmt;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Particles per chunk of a set of at least [`SMALL_SET`] particles. Every stage splits the set
/// at fixed boundaries and gives each chunk its own random stream, so results do not depend on
/// how chunks are scheduled on threads. 2048 particles × 32 bytes (x, y, θ, log-weight) =
/// 64 KiB: a chunk stays in L2 through the fused predict + update pass. (8192 was no faster at
/// N = 1e6 on two threads, `docs/performance.md`, eighteenth session.)
pub const PARTICLE_CHUNK: usize = 2048;

/// Particles per chunk of a set smaller than [`SMALL_SET`]: 1000 particles are two chunks, so
/// two threads share them (16.1–16.2 against 21.7–21.9 µs per single-precision step at N = 1e3
/// on the AMD AVX2 VM, `docs/performance.md`, eighteenth session). Large sets keep
/// [`PARTICLE_CHUNK`]: with 512 there, the per-chunk work (the streams, the kernels' set-up)
/// cost 0.5–7 % at N = 1e6 on two threads.
pub const SMALL_CHUNK: usize = 512;

/// Sets of fewer particles than this are cut into chunks of [`SMALL_CHUNK`], larger ones into
/// chunks of [`PARTICLE_CHUNK`] ([`chunk_len`]).
pub const SMALL_SET: usize = 2 * PARTICLE_CHUNK;

/// The chunk length of a set of `n` particles: [`SMALL_CHUNK`] below [`SMALL_SET`], else
/// [`PARTICLE_CHUNK`]. A function of `n` alone, so the chunks, their streams and their sums,
/// and with them the bits, depend on the set's size and never on the thread count.
///
/// # Example
/// ```
/// use mcl_filter::{PARTICLE_CHUNK, SMALL_CHUNK, chunk_len};
/// assert_eq!(chunk_len(1000), SMALL_CHUNK);
/// assert_eq!(chunk_len(1_000_000), PARTICLE_CHUNK);
/// ```
pub const fn chunk_len(n: usize) -> usize {
    if n < SMALL_SET {
        SMALL_CHUNK
    } else {
        PARTICLE_CHUNK
    }
}

/// Whether a pass over `n` particles goes to rayon's pool: from two chunks on, when the pool
/// has more than one thread; a single chunk (or a one-thread pool) runs serially on the
/// calling thread. Speed only: the chunks, their streams and the order
/// their sums are combined in are the same either way, so the bits are too. Measured: two
/// threads beat one from two chunks on (fifth session: 1.24–1.47× at N = 4096 and 6144 in
/// chunks of 2048; eighteenth: 1.35–1.36× at N = 1e3 in chunks of 512, `docs/performance.md`).
/// A one-thread pool skips rayon: its splitting cost about 1 % of a step at N = 1e3 (22.1
/// against 21.9 µs).
#[cfg(feature = "parallel")]
#[inline]
fn parallel_for(n: usize) -> bool {
    n > chunk_len(n) && rayon::current_num_threads() > 1
}

// A set of SMALL_SET particles is at least two large chunks; one just below it, many small ones.
const _: () = assert!(SMALL_SET >= 2 * PARTICLE_CHUNK && SMALL_CHUNK < PARTICLE_CHUNK);

/// Where Augmented MCL's injected particles come from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Injection {
    /// Uniform over a region (the book: "uniform over free space").
    Uniform(Region),
    /// Drawn from the current frame by the measurement model's `sample_pose` (sensor
    /// resetting); from `fallback` when the frame has no usable detection or no frame is at
    /// hand.
    SensorResetting {
        /// Region used when no pose can be drawn from a measurement.
        fallback: Region,
    },
}

/// Augmented MCL settings (probrob.md §6.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AugmentedConfig {
    /// Long-term smoothing rate (amcl default 0.001).
    pub alpha_slow: f64,
    /// Short-term smoothing rate (amcl default 0.1).
    pub alpha_fast: f64,
    /// The amcl/Beluga reset after a resample with positive injection probability (default on).
    pub reset_on_positive_probability: bool,
    /// Where injected particles come from.
    pub injection: Injection,
}

impl AugmentedConfig {
    /// amcl's rates (0.001, 0.1), reset on.
    pub fn new(injection: Injection) -> Self {
        Self {
            alpha_slow: 0.001,
            alpha_fast: 0.1,
            reset_on_positive_probability: true,
            injection,
        }
    }
}

/// How the particle set starts.
#[derive(Clone, Debug, PartialEq)]
pub enum Initialization {
    /// Tracking: particles drawn from a Gaussian around a known pose.
    Gaussian(PoseGaussian),
    /// Global localisation: particles uniform over a region.
    Uniform(Region),
    /// The given particles, equally weighted.
    Particles(Vec<Pose2>),
}

/// Filter configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterConfig {
    /// Number of particles (with KLD-sampling: the initial count).
    pub particles: usize,
    /// Seed of every random stream of the run.
    pub seed: u64,
    /// Resampling scheme (default systematic, the book's low-variance sampler).
    pub scheme: Scheme,
    /// When to resample (ignored with KLD-sampling, which draws a new set every step).
    pub policy: ResamplePolicy,
    /// Augmented MCL, if enabled.
    pub augmented: Option<AugmentedConfig>,
    /// KLD-sampling, if enabled.
    pub kld: Option<KldConfig>,
    /// Covariance estimator of the estimates.
    pub covariance: CovarianceEstimator,
    /// The precision of the log-weights' exponentials in the normalisation and the resample
    /// ([`LogWeights::with_precision`]): `Double` (the default) or `Single`, the companion of
    /// the single-precision likelihood (`mcl_likelihood::LandmarkModel::with_precision`),
    /// about half the work for a relative error below 1.1e-8 (`mcl_math::exp_single`).
    pub weight_precision: Precision,
}

impl FilterConfig {
    /// `particles` particles, systematic resampling at ESS < N/2, no recovery, no KLD.
    pub fn new(particles: usize, seed: u64) -> Self {
        Self {
            particles,
            seed,
            scheme: Scheme::Systematic,
            policy: ResamplePolicy::default(),
            augmented: None,
            kld: None,
            covariance: CovarianceEstimator::Unbiased,
            weight_precision: Precision::Double,
        }
    }
}

/// Why a filter could not be built or a stage failed.
#[derive(Debug)]
#[non_exhaustive]
pub enum FilterError {
    /// `particles` is 0 (or the given particle list is empty).
    NoParticles,
    /// More particles than the `u32` ancestor indices can address.
    TooManyParticles(usize),
    /// The buffers for this many particles could not be reserved (the process's memory limit,
    /// e.g. `ulimit -v`, or the machine's): nothing was allocated.
    OutOfMemory {
        /// The particle capacity asked for.
        particles: usize,
        /// The bytes its buffers need (at most: [`ParticleFilter::buffer_bytes`] of the new
        /// filter once every buffer is in use).
        bytes: usize,
    },
    /// A given initial particle is not finite.
    NonFiniteParticle {
        /// Its index.
        index: usize,
    },
    /// Bad Augmented MCL rates.
    Recovery(RecoveryError),
    /// Bad region.
    Region(RegionError),
    /// The measurement model rejected the frame (e.g. an unknown landmark id); no weight changed.
    Measurement(Box<dyn std::error::Error + Send + Sync>),
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoParticles => write!(f, "the filter needs at least one particle"),
            Self::TooManyParticles(n) => {
                write!(f, "{n} particles exceed the limit of {}", u32::MAX)
            }
            Self::OutOfMemory { particles, bytes } => write!(
                f,
                "the buffers of {particles} particles ({:.1} GiB) could not be allocated",
                *bytes as f64 / (1u64 << 30) as f64
            ),
            Self::NonFiniteParticle { index } => {
                write!(f, "initial particle {index} has a non-finite coordinate")
            }
            Self::Recovery(e) => write!(f, "augmented MCL: {e}"),
            Self::Region(e) => write!(f, "{e}"),
            Self::Measurement(e) => write!(f, "measurement update rejected the frame: {e}"),
        }
    }
}

impl std::error::Error for FilterError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Recovery(e) => Some(e),
            Self::Region(e) => Some(e),
            Self::Measurement(e) => Some(e.as_ref()),
            _ => None,
        }
    }
}

/// Outcome of a measurement update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum UpdateStatus {
    /// Weights updated and normalised.
    Normal {
        /// `ln Σ w̃_{t−1,i} p(z | x_i)`: the log of the frame's predictive likelihood, the average
        /// Augmented MCL tracks.
        log_likelihood: f64,
    },
    /// The update was degenerate (every weight zero, or some NaN or +∞, with how many and the
    /// first index); the weights were reset to uniform and the particles kept (probrob.md
    /// §5.6). The caller decides what else to do.
    Degenerate(WeightError),
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// The measurement update's outcome.
    pub update: UpdateStatus,
    /// ESS after the update, before any resample.
    pub ess: f64,
    /// Whether the set was resampled (always true with KLD-sampling).
    pub resampled: bool,
    /// Augmented MCL's injection probability used at the resample (0 without it).
    pub injection_probability: f64,
    /// Particles replaced by injected ones.
    pub injected: usize,
    /// Particle count after the step.
    pub particles: usize,
}

/// A particle filter (Monte Carlo localisation), generic over the motion model `M` and the
/// measurement model `S`.
///
/// # Algorithm
/// `MCL` (Table 8.2), `Augmented_MCL` (Table 8.3) and `KLD_Sampling_MCL` (Table 8.4) of
/// Probabilistic Robotics, with log-weights and the corrections of probrob.md §5.6 and §6.
///
/// # Determinism
/// Every stage works on fixed chunks of [`chunk_len`]`(N)` particles (KLD-sampling's draw, whose
/// size is not known in advance, on chunks of [`PARTICLE_CHUNK`]); chunk `c` of stage `s` at
/// step `t` draws from its own stream [`stream_rng`]`(seed, t, s, c)`; sums are formed per chunk
/// and combined in chunk order (the resampler's own chunked passes likewise). The same seed
/// therefore gives bit-identical particles and estimates at any thread count and with the
/// `parallel` feature off.
///
/// # Memory
/// `(x, y, θ)`, one log-weight, one `u32` ancestor and the fused resample-gather's three spare
/// columns: 60 bytes per particle, allocated once ([`ParticleFilter::buffer_bytes`]). KLD-sampling adds a second
/// particle set of `max_particles` for its adaptive draw.
///
/// # Notes
/// * Log-weights stay normalised between updates, so an update's log-sum-exp is exactly
///   `ln Σ w̃_{t−1,i} p(z | x_i)`, the weighted predictive likelihood that Augmented MCL
///   averages (probrob.md §6.2), with no extra buffer.
/// * A predict never touches the weights (the 2014 amcl fix, §3.2), so selective resampling
///   multiplies weights across updates as it must (§5.6).
/// * Degenerate weights (all zero, NaN, +∞) reset the weights to uniform and keep the set
///   ([`UpdateStatus::Degenerate`]); without Augmented MCL the step does not resample, with it
///   `ℓ_avg = −∞` is fed to the averages and the step resamples with injection, so that the
///   raised injection probability takes effect (§5.6; amcl instead skips the update).
pub struct ParticleFilter<M: MotionModel, S: MeasurementModel> {
    motion: M,
    sensor: S,
    config: FilterConfig,
    resampler: Resampler,
    particles: Particles,
    weights: LogWeights,
    ancestors: Vec<u32>,
    gather: SoaGather,
    /// KLD-sampling's second particle set (empty without KLD).
    kld_set: Particles,
    kld_bins: HashSet<BinKey>,
    step: u64,
    updates_since_resample: u64,
    recovery: Option<RecoveryEstimator>,
    force_resample: bool,
    clusters: ClusterWorkspace,
    cluster_weights: Vec<f64>,
    /// The ESS of the last update (from its normalisation; N after a degenerate update).
    last_ess: f64,
}

/// Runs `f(chunk_index, x, y, theta, log_weights)` over the fixed chunks, in parallel when the
/// `parallel` feature is on and there is more than one chunk.
fn for_each_chunk<F>(x: &mut [f64], y: &mut [f64], t: &mut [f64], lw: &mut [f64], f: F)
where
    F: Fn(usize, &mut [f64], &mut [f64], &mut [f64], &mut [f64]) + Sync + Send,
{
    let c = chunk_len(x.len());
    #[cfg(feature = "parallel")]
    if parallel_for(x.len()) {
        use rayon::prelude::*;
        x.par_chunks_mut(c)
            .zip(y.par_chunks_mut(c))
            .zip(t.par_chunks_mut(c))
            .zip(lw.par_chunks_mut(c))
            .enumerate()
            .for_each(|(i, (((x, y), t), w))| f(i, x, y, t, w));
        return;
    }
    for (i, (((x, y), t), w)) in x
        .chunks_mut(c)
        .zip(y.chunks_mut(c))
        .zip(t.chunks_mut(c))
        .zip(lw.chunks_mut(c))
        .enumerate()
    {
        f(i, x, y, t, w);
    }
}

/// `for_each_chunk` over the particles only.
fn for_each_particle_chunk<F>(p: &mut Particles, f: F)
where
    F: Fn(usize, &mut [f64], &mut [f64], &mut [f64]) + Sync + Send,
{
    let c = chunk_len(p.x.len());
    #[cfg(feature = "parallel")]
    if parallel_for(p.x.len()) {
        use rayon::prelude::*;
        p.x.par_chunks_mut(c)
            .zip(p.y.par_chunks_mut(c))
            .zip(p.theta.par_chunks_mut(c))
            .enumerate()
            .for_each(|(i, ((x, y), t))| f(i, x, y, t));
        return;
    }
    for (i, ((x, y), t)) in
        p.x.chunks_mut(c)
            .zip(p.y.chunks_mut(c))
            .zip(p.theta.chunks_mut(c))
            .enumerate()
    {
        f(i, x, y, t);
    }
}

/// Lower Cholesky factor of a pose covariance, with zero rows where it is singular (a zero
/// variance then gives a zero spread instead of NaN).
fn cholesky_lower(g: &PoseGaussian) -> [[f64; 3]; 3] {
    let a = |r: usize, c: usize| g.cov.col(c)[r];
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let mut s = a(i, j);
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            if i == j {
                l[i][i] = s.max(0.0).sqrt();
            } else {
                l[i][j] = if l[j][j] > 0.0 { s / l[j][j] } else { 0.0 };
            }
        }
    }
    l
}

/// Draws one injected pose.
fn inject_pose<S: MeasurementModel, R: rand::Rng + ?Sized>(
    sensor: &S,
    injection: &Injection,
    frame: Option<(&S::Frame, &S::Map)>,
    rng: &mut R,
) -> Pose2 {
    match injection {
        Injection::Uniform(region) => region.sample(rng),
        Injection::SensorResetting { fallback } => frame
            .and_then(|(f, m)| sensor.sample_pose(f, m, rng))
            .unwrap_or_else(|| fallback.sample(rng)),
    }
}

impl<M: MotionModel, S: MeasurementModel> ParticleFilter<M, S> {
    /// A filter with its particles drawn from `init` (stream stage [`Stage::Init`], step 0).
    ///
    /// # Errors
    /// [`FilterError`] for zero particles, more than `u32::MAX`, bad Augmented MCL rates, or a
    /// non-finite given particle.
    pub fn new(
        motion: M,
        sensor: S,
        config: FilterConfig,
        init: Initialization,
    ) -> Result<Self, FilterError> {
        let recovery = match config.augmented {
            Some(a) => Some(
                RecoveryEstimator::new(a.alpha_slow, a.alpha_fast)
                    .map_err(FilterError::Recovery)?
                    .with_reset(a.reset_on_positive_probability),
            ),
            None => None,
        };
        let n = match &init {
            Initialization::Particles(p) => p.len(),
            _ => config.particles,
        };
        if n == 0 {
            return Err(FilterError::NoParticles);
        }
        let capacity = config.kld.map_or(n, |k| k.max_particles().max(n));
        if capacity > u32::MAX as usize {
            return Err(FilterError::TooManyParticles(capacity));
        }
        // Every per-particle buffer below, reserved once up front so that a set too large for
        // the process's memory limit is an error instead of an abort in the allocator. (x, y, θ)
        // and the KLD set: 24 bytes each, a log-weight 8, an ancestor 4, the gather's spare
        // columns 24: `buffer_bytes` of the result once all are in use (an upper bound of it
        // with KLD-sampling).
        let column = size_of::<f64>();
        let kld_set = if config.kld.is_some() { 3 * column } else { 0 };
        let per_particle = 3 * column + column + size_of::<u32>() + 3 * column + kld_set;
        let bytes = capacity.saturating_mul(per_particle);
        if Vec::<u8>::new().try_reserve_exact(bytes).is_err() {
            return Err(FilterError::OutOfMemory {
                particles: capacity,
                bytes,
            });
        }
        let mut particles = Particles::with_capacity(capacity);
        particles.resize(n);
        let seed = config.seed;
        match &init {
            Initialization::Particles(poses) => {
                for (i, p) in poses.iter().enumerate() {
                    if !p.is_finite() {
                        return Err(FilterError::NonFiniteParticle { index: i });
                    }
                    (particles.x[i], particles.y[i], particles.theta[i]) =
                        (p.x(), p.y(), p.theta());
                }
            }
            Initialization::Uniform(region) => {
                for_each_particle_chunk(&mut particles, |c, x, y, t| {
                    let mut rng = stream_rng(seed, 0, Stage::Init, c as u64);
                    for j in 0..x.len() {
                        let p = region.sample(&mut rng);
                        (x[j], y[j], t[j]) = (p.x(), p.y(), p.theta());
                    }
                });
            }
            Initialization::Gaussian(g) => {
                let l = cholesky_lower(g);
                for_each_particle_chunk(&mut particles, |c, x, y, t| {
                    let mut rng = stream_rng(seed, 0, Stage::Init, c as u64);
                    for j in 0..x.len() {
                        let z: [f64; 3] = [
                            StandardNormal.sample(&mut rng),
                            StandardNormal.sample(&mut rng),
                            StandardNormal.sample(&mut rng),
                        ];
                        let p = Pose2::new_unchecked(
                            g.mean.x() + l[0][0] * z[0],
                            g.mean.y() + l[1][0] * z[0] + l[1][1] * z[1],
                            g.mean.theta() + l[2][0] * z[0] + l[2][1] * z[1] + l[2][2] * z[2],
                        );
                        (x[j], y[j], t[j]) = (p.x(), p.y(), p.theta());
                    }
                });
            }
        }
        let mut weights = LogWeights::uniform(capacity).with_precision(config.weight_precision);
        weights.reset_uniform(n);
        let kld_capacity = if config.kld.is_some() { capacity } else { 0 };
        Ok(Self {
            motion,
            sensor,
            resampler: Resampler::new(config.scheme),
            config,
            particles,
            weights,
            ancestors: Vec::with_capacity(capacity),
            gather: SoaGather::with_capacity(capacity),
            kld_set: Particles::with_capacity(kld_capacity),
            kld_bins: HashSet::new(),
            step: 0,
            updates_since_resample: 0,
            recovery,
            force_resample: false,
            clusters: ClusterWorkspace::default(),
            cluster_weights: Vec::new(),
            last_ess: capacity as f64,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// The motion model.
    pub fn motion_model(&self) -> &M {
        &self.motion
    }

    /// The measurement model.
    pub fn measurement_model(&self) -> &S {
        &self.sensor
    }

    /// The particles.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// Log-weights, one per particle, normalised (`Σ exp ℓ_i = 1`) between updates.
    pub fn log_weights(&self) -> &[f64] {
        self.weights.log_weights()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.particles.len()
    }

    /// True when the filter holds no particles (never, after a successful `new`).
    pub fn is_empty(&self) -> bool {
        self.particles.is_empty()
    }

    /// Steps taken (predictions made).
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Augmented MCL's estimator, if enabled.
    pub fn recovery(&self) -> Option<&RecoveryEstimator> {
        self.recovery.as_ref()
    }

    /// Bytes held by every per-particle buffer of the filter (capacities, not lengths).
    pub fn buffer_bytes(&self) -> usize {
        self.particles.capacity_bytes()
            + self.kld_set.capacity_bytes()
            + self.weights.len().max(self.particles.x.capacity()) * size_of::<f64>()
            + self.ancestors.capacity() * size_of::<u32>()
            + self.gather.spare_capacity() * size_of::<f64>()
    }

    /// ESS `1 / Σ w̃²` of the current weights (N after a resample).
    pub fn ess(&self) -> f64 {
        self.weights.ess().unwrap_or(self.len() as f64)
    }

    /// Moves every particle by the motion model. Weights are untouched.
    pub fn predict(&mut self, control: &M::Control) {
        self.step += 1;
        let (seed, step, motion) = (self.config.seed, self.step, &self.motion);
        for_each_particle_chunk(&mut self.particles, |c, x, y, t| {
            let mut rng = stream_rng(seed, step, Stage::Predict, c as u64);
            motion.sample_batch(control, x, y, t, &mut rng);
        });
    }

    /// Weighs the particles by a frame, `ℓ_i += ln p(frame | x_i)`, and normalises.
    ///
    /// # Errors
    /// [`FilterError::Measurement`] if the model rejects the frame (e.g. an unknown landmark
    /// id); no weight has changed then. A degenerate result is not an error: it is reported as
    /// [`UpdateStatus::Degenerate`] and the weights are reset to uniform.
    pub fn update(&mut self, frame: &S::Frame, map: &S::Map) -> Result<UpdateStatus, FilterError> {
        self.weigh(None, frame, map)
    }

    /// The fused hot path of a step: [`predict`](Self::predict) then
    /// [`update`](Self::update) chunk by chunk, so that a chunk's x, y, θ and log-weights
    /// (64 KiB) are still in L2 when the likelihood reads what the motion model wrote, instead
    /// of two passes over the whole set. Each chunk draws from the same stream
    /// (`Stage::Predict`, this step, its index) and the likelihood is deterministic, so the
    /// result is bit-identical to `predict` followed by `update`.
    ///
    /// # Errors
    /// As [`ParticleFilter::update`]; the prediction has happened by then.
    pub fn predict_update(
        &mut self,
        control: &M::Control,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<UpdateStatus, FilterError> {
        self.step += 1;
        self.weigh(Some(control), frame, map)
    }

    /// One pass over the chunks: each chunk is moved by `control` first if there is one (with
    /// its stream `Stage::Predict`, this step, its index), then weighed by the frame; then the
    /// update is finished. Models validate the frame before adding anything, so either every
    /// chunk fails or none.
    fn weigh(
        &mut self,
        control: Option<&M::Control>,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<UpdateStatus, FilterError> {
        let first_error = self.weigh_pass(control, frame, map);
        self.finish_update(first_error)
    }

    /// The pass of [`weigh`](Self::weigh) over the chunks; returns the first error a chunk
    /// reported.
    fn weigh_pass(
        &mut self,
        control: Option<&M::Control>,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Mutex<Option<S::Error>> {
        let (seed, step) = (self.config.seed, self.step);
        let (motion, sensor) = (&self.motion, &self.sensor);
        let first_error = Mutex::new(None);
        let p = &mut self.particles;
        for_each_chunk(
            &mut p.x,
            &mut p.y,
            &mut p.theta,
            self.weights.log_weights_mut(),
            |c, x, y, t, w| {
                if let Some(u) = control {
                    let mut rng = stream_rng(seed, step, Stage::Predict, c as u64);
                    motion.sample_batch(u, x, y, t, &mut rng);
                }
                if let Err(e) = sensor.accumulate_log_likelihood(frame, map, x, y, t, w)
                    && let Ok(mut slot) = first_error.lock()
                {
                    slot.get_or_insert(e);
                }
            },
        );
        first_error
    }

    /// The rest of an update once the log-likelihoods are in: the error, if any chunk had one;
    /// else normalisation and Augmented MCL's averages.
    fn finish_update(
        &mut self,
        first_error: Mutex<Option<S::Error>>,
    ) -> Result<UpdateStatus, FilterError> {
        self.check_weighed(first_error)?;
        let normalized = self.weights.normalize();
        Ok(self.record_normalization(normalized))
    }

    /// The first error a chunk of the weighing pass reported, if any; else the update counts.
    fn check_weighed(&mut self, first_error: Mutex<Option<S::Error>>) -> Result<(), FilterError> {
        if let Some(e) = first_error.into_inner().ok().flatten() {
            return Err(FilterError::Measurement(Box::new(e)));
        }
        self.updates_since_resample += 1;
        Ok(())
    }

    /// The bookkeeping of an update's normalisation: the ESS, and Augmented MCL's average
    /// (a degenerate update, whose weights the normaliser reset to uniform, observes
    /// w_avg = 0 and forces a resample with injection, probrob.md §5.6).
    fn record_normalization(
        &mut self,
        normalized: Result<Normalized, WeightError>,
    ) -> UpdateStatus {
        let status = match normalized {
            Ok(n) => {
                self.last_ess = n.ess;
                UpdateStatus::Normal {
                    // The buffer is normalised before every update, so the average is defined.
                    log_likelihood: n.log_mean_likelihood.unwrap_or(n.log_total),
                }
            }
            Err(e) => {
                self.last_ess = self.particles.x.len() as f64;
                UpdateStatus::Degenerate(e)
            }
        };
        if let Some(rec) = self.recovery.as_mut() {
            match status {
                UpdateStatus::Normal { log_likelihood } => {
                    rec.observe(log_likelihood);
                }
                UpdateStatus::Degenerate(_) => {
                    rec.observe(f64::NEG_INFINITY);
                    self.force_resample = true;
                }
            }
        }
        status
    }

    fn injection_probability(&self) -> f64 {
        self.recovery
            .as_ref()
            .map_or(0.0, RecoveryEstimator::probability)
    }

    /// Resamples now (whatever the policy), injecting random particles with Augmented MCL's
    /// probability (sensor resetting falls back to its region: no frame is at hand). Returns
    /// `(probability, injected)`.
    pub fn resample(&mut self) -> (f64, usize) {
        self.resample_with(None)
    }

    fn resample_with(&mut self, frame: Option<(&S::Frame, &S::Map)>) -> (f64, usize) {
        let n = self.len();
        let mut rng = self.resample_stream();
        // The weights are normalised and non-degenerate here (a degenerate update reset them
        // to uniform), and the columns hold one value per weight, so this cannot fail; if it
        // did, the set stays as it is. Resample and gather in one pass (the same bits as the
        // two calls, `mcl-resample`'s tests/fused.rs).
        let p = &mut self.particles;
        let resampled = self
            .resampler
            .resample_gather(
                &mut self.weights,
                &mut self.ancestors,
                &mut self.gather,
                [&mut p.x, &mut p.y, &mut p.theta],
                &mut rng,
            )
            .is_ok();
        if !resampled {
            self.weights.reset_uniform(n);
        }
        self.after_resample(frame)
    }

    /// Before the resampler's call: the ancestor buffer at the set's length (the resampler
    /// overwrites every entry, so no serial zeroing) and this step's resample stream.
    fn resample_stream(&mut self) -> rand_xoshiro::Xoshiro256PlusPlus {
        self.ancestors.resize(self.len(), 0);
        stream_rng(self.config.seed, self.step, Stage::Resample, 0)
    }

    /// What follows the resampler's call: the counters, and Augmented MCL's injection.
    fn after_resample(&mut self, frame: Option<(&S::Frame, &S::Map)>) -> (f64, usize) {
        self.updates_since_resample = 0;
        self.force_resample = false;
        let p = self.injection_probability();
        let injected = if p > 0.0 { self.inject(p, frame) } else { 0 };
        if let Some(rec) = self.recovery.as_mut() {
            rec.after_resample(p);
        }
        (p, injected)
    }

    /// True when the policy resamples after the coming update whatever its ESS ("always", or
    /// the k-th update of an every-k policy).
    fn resample_is_due(&self) -> bool {
        self.config
            .policy
            .interval()
            .is_some_and(|k| self.updates_since_resample + 1 >= k)
    }

    /// [`finish_update`](Self::finish_update) then the resample, for a step whose resample is
    /// due ([`resample_is_due`](Self::resample_is_due)): the normalisation and the resample in
    /// one call ([`Resampler::normalize_resample_gather`]: each weight exponentiated once, no
    /// subtraction pass), then Augmented MCL's bookkeeping and injection as
    /// [`resample_by_policy`](Self::resample_by_policy) does them. The ancestors are those of
    /// the linear weights `exp(ℓ_i − max ℓ)` (value-breaking against the separate calls in the
    /// last bits; CHANGELOG.md).
    fn finish_update_and_resample(
        &mut self,
        first_error: Mutex<Option<S::Error>>,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        self.check_weighed(first_error)?;
        let mut rng = self.resample_stream();
        let p = &mut self.particles;
        let result = self.resampler.normalize_resample_gather(
            &mut self.weights,
            &mut self.ancestors,
            &mut self.gather,
            [&mut p.x, &mut p.y, &mut p.theta],
            &mut rng,
        );
        match result {
            Ok(norm) => {
                let update = self.record_normalization(Ok(norm));
                let (injection_probability, injected) = self.after_resample(Some((frame, map)));
                Ok(StepReport {
                    update,
                    ess: norm.ess,
                    resampled: true,
                    injection_probability,
                    injected,
                    particles: self.len(),
                })
            }
            Err(ResampleError::Weights(e)) => {
                // The call reset the weights to uniform and drew nothing: a degenerate update,
                // then the policy's resample (with injection under Augmented MCL).
                let update = self.record_normalization(Err(e));
                self.resample_by_policy(update, frame, map)
            }
            // The ancestors and the three columns hold one entry per weight, n ≥ 1 and
            // n ≤ u32::MAX (checked by `new`): no other error is possible.
            Err(e) => unreachable!("normalize_resample_gather on consistent buffers: {e}"),
        }
    }

    /// Replaces each particle with probability `p` by an injected pose. Returns the count.
    fn inject(&mut self, p: f64, frame: Option<(&S::Frame, &S::Map)>) -> usize {
        let Some(aug) = self.config.augmented else {
            return 0;
        };
        let (seed, step, sensor) = (self.config.seed, self.step, &self.sensor);
        let count = AtomicUsize::new(0);
        for_each_particle_chunk(&mut self.particles, |c, x, y, t| {
            let mut rng = stream_rng(seed, step, Stage::Inject, c as u64);
            let mut k = 0;
            for j in 0..x.len() {
                if rng.random::<f64>() < p {
                    let pose = inject_pose(sensor, &aug.injection, frame, &mut rng);
                    (x[j], y[j], t[j]) = (pose.x(), pose.y(), pose.theta());
                    k += 1;
                }
            }
            // An integer sum: the same whatever order the chunks finish in.
            count.fetch_add(k, Ordering::Relaxed);
        });
        count.into_inner()
    }

    /// KLD-sampling: a new set of adaptive size, each particle drawn ∝ w̃ and moved by the
    /// motion model (or, with Augmented MCL, replaced by an injected pose with its probability),
    /// until the KLD bound is met (Table 8.4, probrob.md §6.3). Returns `(probability, injected)`.
    fn kld_draw(
        &mut self,
        control: Option<&M::Control>,
        frame: Option<(&S::Frame, &S::Map)>,
    ) -> (f64, usize) {
        let Some(kld) = self.config.kld else {
            return (0.0, 0);
        };
        self.step += 1;
        let p = self.injection_probability();
        // Cumulative normalised weights, in place: the set is replaced below. The last entry
        // becomes +∞, so that round-off can never select past the end.
        let total = {
            let cum = self.weights.log_weights_mut();
            let mut acc = 0.0;
            for l in cum.iter_mut() {
                acc += l.exp();
                *l = acc;
            }
            if let Some(last) = cum.last_mut() {
                *last = f64::INFINITY;
            }
            acc
        };
        let max = kld.max_particles();
        let (seed, step) = (self.config.seed, self.step);
        let injection = self.config.augmented.map(|a| a.injection);
        self.kld_set.resize(0);
        self.kld_bins.clear();
        self.ancestors.clear();
        let (mut count, mut injected, mut k) = (0usize, 0usize, 0usize);
        // Batches of chunks of PARTICLE_CHUNK whatever the set's size (not known before the
        // draw ends): chunk `c` depends only on (seed, step, c), so the set depends neither on
        // the batch size nor on the thread count.
        const BATCH: usize = 4;
        let mut next_chunk = 0usize;
        'draw: while count < max {
            let start = self.kld_set.len();
            let len = (BATCH * PARTICLE_CHUNK).min(max - start);
            self.kld_set.resize(start + len);
            self.ancestors.resize(start + len, 0);
            let cum = self.weights.log_weights();
            let src = &self.particles;
            let (motion, sensor) = (&self.motion, &self.sensor);
            let first_chunk = next_chunk;
            let work =
                |ci: usize, x: &mut [f64], y: &mut [f64], t: &mut [f64], flag: &mut [u32]| {
                    let mut rng = stream_rng(seed, step, Stage::Kld, (first_chunk + ci) as u64);
                    for j in 0..x.len() {
                        // The first i with C_i > u·C_{N−1}: a zero-weight particle is never drawn.
                        let u = rng.random::<f64>() * total;
                        let i = cum.partition_point(|&c| c <= u).min(cum.len() - 1);
                        (x[j], y[j], t[j]) = (src.x[i], src.y[i], src.theta[i]);
                    }
                    if let Some(control) = control {
                        motion.sample_batch(control, x, y, t, &mut rng);
                    }
                    for j in 0..x.len() {
                        flag[j] = 0;
                    }
                    if let (true, Some(inj)) = (p > 0.0, injection.as_ref()) {
                        for j in 0..x.len() {
                            if rng.random::<f64>() < p {
                                let pose = inject_pose(sensor, inj, frame, &mut rng);
                                (x[j], y[j], t[j]) = (pose.x(), pose.y(), pose.theta());
                                flag[j] = 1;
                            }
                        }
                    }
                };
            let set = &mut self.kld_set;
            let (sx, sy, st, sf) = (
                &mut set.x[start..],
                &mut set.y[start..],
                &mut set.theta[start..],
                &mut self.ancestors[start..],
            );
            let c = PARTICLE_CHUNK;
            #[cfg(feature = "parallel")]
            {
                use rayon::prelude::*;
                sx.par_chunks_mut(c)
                    .zip(sy.par_chunks_mut(c))
                    .zip(st.par_chunks_mut(c))
                    .zip(sf.par_chunks_mut(c))
                    .enumerate()
                    .for_each(|(ci, (((x, y), t), f))| work(ci, x, y, t, f));
            }
            #[cfg(not(feature = "parallel"))]
            for (ci, (((x, y), t), f)) in sx
                .chunks_mut(c)
                .zip(sy.chunks_mut(c))
                .zip(st.chunks_mut(c))
                .zip(sf.chunks_mut(c))
                .enumerate()
            {
                work(ci, x, y, t, f);
            }
            next_chunk += len.div_ceil(c);
            // The stopping rule, sequentially in particle order.
            for i in start..start + len {
                if self
                    .kld_bins
                    .insert(kld.bin(set.x[i], set.y[i], set.theta[i]))
                {
                    k += 1;
                }
                injected += self.ancestors[i] as usize;
                count += 1;
                if count >= kld.bound(k) {
                    break 'draw;
                }
            }
        }
        self.kld_set.resize(count);
        std::mem::swap(&mut self.particles, &mut self.kld_set);
        self.weights.reset_uniform(count);
        self.updates_since_resample = 0;
        self.force_resample = false;
        if let Some(rec) = self.recovery.as_mut() {
            rec.after_resample(p);
        }
        (p, injected)
    }

    /// One full step: predict, update, resample by policy; with KLD-sampling, an adaptive
    /// draw-and-predict followed by the update. When the policy resamples whatever the ESS
    /// ("always", an every-k step), the update's normalisation and the resample are one call
    /// ([`Resampler::normalize_resample_gather`]: the same ESS and log-likelihood, each weight
    /// exponentiated once).
    ///
    /// # Errors
    /// As [`ParticleFilter::update`]; the prediction has happened by then.
    pub fn step(
        &mut self,
        control: &M::Control,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        self.step_controls(std::slice::from_ref(control), frame, map)
    }

    /// A step whose motion is several controls in sequence (e.g. the velocity commands held
    /// between two frames), then the update and a resample by policy. With KLD-sampling the
    /// first control goes through the adaptive draw and the rest through plain predictions;
    /// with no control at all the set is only weighed (and, with KLD, redrawn).
    ///
    /// # Errors
    /// As [`ParticleFilter::update`]; the predictions have happened by then.
    pub fn step_controls(
        &mut self,
        controls: &[M::Control],
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        if self.config.kld.is_some() {
            let (p, injected) = match controls.split_first() {
                Some((first, rest)) => {
                    let r = self.kld_draw(Some(first), Some((frame, map)));
                    for c in rest {
                        self.predict(c);
                    }
                    r
                }
                None => self.kld_draw(None, Some((frame, map))),
            };
            let update = self.update(frame, map)?;
            return Ok(StepReport {
                update,
                ess: self.last_ess,
                resampled: true,
                injection_probability: p,
                injected,
                particles: self.len(),
            });
        }
        let Some((last, first)) = controls.split_last() else {
            return self.correct(frame, map);
        };
        for c in first {
            self.predict(c);
        }
        // The last prediction fused with the update (bit-identical to predict then update).
        self.step += 1;
        let first_error = self.weigh_pass(Some(last), frame, map);
        self.finish_step(first_error, frame, map)
    }

    /// The second half of a step: the update, then a resample if the policy asks for one (or
    /// Augmented MCL needs one after a degenerate update).
    ///
    /// # Errors
    /// As [`ParticleFilter::update`].
    pub fn correct(&mut self, frame: &S::Frame, map: &S::Map) -> Result<StepReport, FilterError> {
        let first_error = self.weigh_pass(None, frame, map);
        self.finish_step(first_error, frame, map)
    }

    /// A step after its weighing pass: the update's normalisation and a resample by policy, in
    /// one call when the resample is due whatever the ESS.
    fn finish_step(
        &mut self,
        first_error: Mutex<Option<S::Error>>,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        if self.resample_is_due() {
            return self.finish_update_and_resample(first_error, frame, map);
        }
        let update = self.finish_update(first_error)?;
        self.resample_by_policy(update, frame, map)
    }

    /// After an update: the ESS, and a resample if the policy asks for one (or Augmented MCL
    /// needs one after a degenerate update).
    fn resample_by_policy(
        &mut self,
        update: UpdateStatus,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        let ess = self.last_ess;
        let wanted = match update {
            UpdateStatus::Normal { .. } => {
                self.config
                    .policy
                    .should_resample(ess, self.len(), self.updates_since_resample)
            }
            // Without recovery, a degenerate step does not resample (probrob.md §5.6).
            UpdateStatus::Degenerate(_) => false,
        };
        let (resampled, injection_probability, injected) = if self.force_resample || wanted {
            let (p, k) = self.resample_with(Some((frame, map)));
            (true, p, k)
        } else {
            (false, 0.0, 0)
        };
        Ok(StepReport {
            update,
            ess,
            resampled,
            injection_probability,
            injected,
            particles: self.len(),
        })
    }

    /// The weighted estimate of the whole set.
    ///
    /// # Errors
    /// [`EstimateError::UndefinedHeading`] if the headings cancel out,
    /// [`EstimateError::NonFinitePose`] if a particle's pose is NaN or infinite (a motion model
    /// can take it there), [`EstimateError::CovarianceOverflow`] if the particles are so far
    /// apart that their covariance exceeds `f64`.
    pub fn estimate(&self) -> Result<Estimate, EstimateError> {
        let lw = self.weights.log_weights();
        let p = &self.particles;
        estimate_with(
            &p.x,
            &p.y,
            &p.theta,
            |i| lw[i].exp(),
            self.config.covariance,
        )
    }

    /// The clusters of the set, heaviest first, binned as for KLD-sampling (the configured KLD
    /// bins, or 0.5 m × 0.5 m × 10°).
    ///
    /// # Errors
    /// As [`ParticleFilter::estimate`].
    pub fn clusters(&mut self) -> Result<Vec<Cluster>, EstimateError> {
        let bins = match self.config.kld {
            Some(k) => k,
            None => KldConfig::new(0.01, 1, 1).map_err(|_| EstimateError::Empty)?,
        };
        self.cluster_weights.clear();
        self.cluster_weights
            .extend(self.weights.log_weights().iter().map(|l| l.exp()));
        let p = &self.particles;
        clusters(
            &p.x,
            &p.y,
            &p.theta,
            &self.cluster_weights,
            &bins,
            self.config.covariance,
            &mut self.clusters,
        )
    }

    /// The estimate to report: the heaviest cluster's while the belief is multi-modal, else the
    /// whole set's. Returns it with the number of clusters.
    ///
    /// # Errors
    /// As [`ParticleFilter::estimate`].
    pub fn best_estimate(&mut self) -> Result<(Estimate, usize), EstimateError> {
        let cl = self.clusters()?;
        match cl.as_slice() {
            [] => Err(EstimateError::ZeroTotalWeight),
            [_] => Ok((self.estimate()?, 1)),
            [heaviest, ..] => Ok((heaviest.estimate, cl.len())),
        }
    }
}
