//! `ParticleFilter`: MCL, Augmented MCL and KLD-sampling over a structure-of-arrays particle set.

use crate::estimate::{
    Cluster, ClusterWorkspace, CovarianceEstimator, Estimate, EstimateError, clusters,
    estimate_with,
};
use crate::kld::{BinKey, KldConfig};
use crate::particles::{Particles, Region, RegionError};
use crate::recovery::{RecoveryError, RecoveryEstimator};
use crate::resampling::{self, Scheme};
use crate::streams::{Stage, stream_rng};
use mcl_geometry::{Pose2, PoseGaussian};
use mcl_likelihood::MeasurementModel;
use mcl_sampling::MotionModel;
use rand::RngExt;
use rand_distr::{Distribution, StandardNormal};
use std::collections::HashSet;
use std::fmt;

/// Particles per chunk. Every stage splits the set at these fixed boundaries and gives each chunk
/// its own random stream, so results do not depend on how chunks are scheduled on threads.
/// 2048 particles × 32 bytes (x, y, θ, log-weight) = 64 KiB: a chunk stays in L2 through the fused
/// predict + update pass.
pub const PARTICLE_CHUNK: usize = 2048;

/// When to resample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResamplePolicy {
    /// When ESS < `resample_threshold` · N (default, with threshold 0.5; amcl's
    /// `selective_resampling`).
    EssBelow(f64),
    /// Every `k`-th update.
    Every(u32),
    /// After every update (the book's MCL).
    Always,
}

impl Default for ResamplePolicy {
    fn default() -> Self {
        Self::EssBelow(0.5)
    }
}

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
    /// Resampling scheme.
    pub scheme: Scheme,
    /// When to resample (ignored with KLD-sampling, which draws a new set every step).
    pub policy: ResamplePolicy,
    /// Augmented MCL, if enabled.
    pub augmented: Option<AugmentedConfig>,
    /// KLD-sampling, if enabled.
    pub kld: Option<KldConfig>,
    /// Covariance estimator of the estimates.
    pub covariance: CovarianceEstimator,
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
    /// A given initial particle is not finite.
    NonFiniteParticle {
        /// Its index.
        index: usize,
    },
    /// The resample threshold is outside (0, 1], or the interval is 0.
    Policy(ResamplePolicy),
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
            Self::NonFiniteParticle { index } => {
                write!(f, "initial particle {index} has a non-finite coordinate")
            }
            Self::Policy(p) => write!(
                f,
                "resample policy {p:?} is invalid: the ESS threshold must lie in (0, 1], the interval be ≥ 1"
            ),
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

/// A weight state that normalisation cannot handle. The filter recovers by giving every particle
/// the same weight and keeping the set (probrob.md §5.6); the caller decides what else to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Degeneracy {
    /// Every log-weight is −∞: no particle explains the frame.
    AllWeightsZero,
    /// Some log-weights are NaN or +∞.
    NonFiniteWeight {
        /// How many.
        count: usize,
        /// The first such index.
        first: usize,
    },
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
    /// The update was degenerate; the weights were reset to uniform.
    Degenerate(Degeneracy),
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
/// Probabilistic Robotics, with log-weights and the corrections of probrob.md §5.6, §6.
///
/// # Determinism
/// Every stage works on fixed chunks of [`PARTICLE_CHUNK`] particles; chunk `c` of stage `s` at
/// step `t` draws from its own stream [`stream_rng`]`(seed, t, s, c)`; sums are formed per chunk
/// and combined in chunk order. The same seed therefore gives bit-identical particles and
/// estimates at any thread count and with the `parallel` feature off.
///
/// # Notes
/// Log-weights are kept normalised (`logsumexp = 0`) between updates, so an update's new
/// `logsumexp` is directly `ln Σ w̃_{t−1,i} p(z | x_i)`, the weighted predictive likelihood that
/// Augmented MCL averages (probrob.md §6.2), with no extra buffer. A predict never touches the
/// weights (the 2014 amcl fix, §3.2).
pub struct ParticleFilter<M: MotionModel, S: MeasurementModel> {
    motion: M,
    sensor: S,
    config: FilterConfig,
    particles: Particles,
    scratch: Particles,
    log_weights: Vec<f64>,
    ancestors: Vec<u32>,
    step: u64,
    updates_since_resample: u32,
    recovery: Option<RecoveryEstimator>,
    force_resample: bool,
    kld_bins: HashSet<BinKey>,
    clusters: ClusterWorkspace,
    sums: Vec<f64>,
    scans: Vec<WeightScan>,
}

/// Runs `f(chunk_index, x, y, theta, log_weights)` over the fixed chunks, in parallel when the
/// `parallel` feature is on and there is more than one chunk.
fn for_each_chunk<F>(p: &mut Particles, lw: &mut [f64], f: F)
where
    F: Fn(usize, &mut [f64], &mut [f64], &mut [f64], &mut [f64]) + Sync + Send,
{
    let c = PARTICLE_CHUNK;
    #[cfg(feature = "parallel")]
    if lw.len() > c {
        use rayon::prelude::*;
        p.x.par_chunks_mut(c)
            .zip(p.y.par_chunks_mut(c))
            .zip(p.theta.par_chunks_mut(c))
            .zip(lw.par_chunks_mut(c))
            .enumerate()
            .for_each(|(i, (((x, y), t), w))| f(i, x, y, t, w));
        return;
    }
    for (i, (((x, y), t), w)) in
        p.x.chunks_mut(c)
            .zip(p.y.chunks_mut(c))
            .zip(p.theta.chunks_mut(c))
            .zip(lw.chunks_mut(c))
            .enumerate()
    {
        f(i, x, y, t, w);
    }
}

/// Per-chunk reduction over a slice, combined in chunk order. `partials` is a reusable buffer,
/// so a reduction allocates nothing once it has grown to the number of chunks.
fn reduce_chunks<T, F, G>(v: &[f64], partials: &mut Vec<T>, f: F, init: T, combine: G) -> T
where
    T: Send + Copy,
    F: Fn(usize, &[f64]) -> T + Sync + Send,
    G: Fn(T, T) -> T,
{
    let c = PARTICLE_CHUNK;
    #[cfg(feature = "parallel")]
    if v.len() > c {
        use rayon::prelude::*;
        v.par_chunks(c)
            .enumerate()
            .map(|(i, s)| f(i, s))
            .collect_into_vec(partials);
        return partials.iter().copied().fold(init, combine);
    }
    let _ = &partials;
    v.chunks(c)
        .enumerate()
        .map(|(i, s)| f(i, s))
        .fold(init, combine)
}

/// Statistics of one pass over log-weights.
#[derive(Clone, Copy, Debug)]
struct WeightScan {
    max: f64,
    bad: usize,
    first_bad: usize,
}

fn scan(lw: &[f64], partials: &mut Vec<WeightScan>) -> WeightScan {
    reduce_chunks(
        lw,
        partials,
        |ci, s| {
            let mut r = WeightScan {
                max: f64::NEG_INFINITY,
                bad: 0,
                first_bad: usize::MAX,
            };
            for (j, &l) in s.iter().enumerate() {
                if l.is_nan() || l == f64::INFINITY {
                    r.bad += 1;
                    r.first_bad = r.first_bad.min(ci * PARTICLE_CHUNK + j);
                } else if l > r.max {
                    r.max = l;
                }
            }
            r
        },
        WeightScan {
            max: f64::NEG_INFINITY,
            bad: 0,
            first_bad: usize::MAX,
        },
        |a, b| WeightScan {
            max: a.max.max(b.max),
            bad: a.bad + b.bad,
            first_bad: a.first_bad.min(b.first_bad),
        },
    )
}

impl<M: MotionModel, S: MeasurementModel> ParticleFilter<M, S> {
    /// A filter with its particles drawn from `init` (stream stage `Init`, step 0).
    ///
    /// # Errors
    /// [`FilterError`] for zero particles, a bad policy, bad Augmented MCL rates, or a
    /// non-finite given particle.
    pub fn new(
        motion: M,
        sensor: S,
        config: FilterConfig,
        init: Initialization,
    ) -> Result<Self, FilterError> {
        match config.policy {
            ResamplePolicy::EssBelow(t) if !(t > 0.0 && t <= 1.0) => {
                return Err(FilterError::Policy(config.policy));
            }
            ResamplePolicy::Every(0) => return Err(FilterError::Policy(config.policy)),
            _ => {}
        }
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
        let mut particles = Particles::with_capacity(capacity);
        particles.resize(n);
        let mut log_weights = Vec::with_capacity(capacity);
        log_weights.resize(n, -(n as f64).ln());
        let seed = config.seed;
        match &init {
            Initialization::Particles(poses) => {
                for (i, p) in poses.iter().enumerate() {
                    if !p.is_finite() {
                        return Err(FilterError::NonFiniteParticle { index: i });
                    }
                    particles.x[i] = p.x();
                    particles.y[i] = p.y();
                    particles.theta[i] = p.theta();
                }
            }
            Initialization::Uniform(region) => {
                for_each_chunk(&mut particles, &mut log_weights, |c, x, y, t, _| {
                    let mut rng = stream_rng(seed, 0, Stage::Init, c as u64);
                    for j in 0..x.len() {
                        let p = region.sample(&mut rng);
                        (x[j], y[j], t[j]) = (p.x(), p.y(), p.theta());
                    }
                });
            }
            Initialization::Gaussian(g) => {
                let l = cholesky_lower(g);
                for_each_chunk(&mut particles, &mut log_weights, |c, x, y, t, _| {
                    let mut rng = stream_rng(seed, 0, Stage::Init, c as u64);
                    for j in 0..x.len() {
                        let z: [f64; 3] = [
                            StandardNormal.sample(&mut rng),
                            StandardNormal.sample(&mut rng),
                            StandardNormal.sample(&mut rng),
                        ];
                        let d = [
                            l[0][0] * z[0],
                            l[1][0] * z[0] + l[1][1] * z[1],
                            l[2][0] * z[0] + l[2][1] * z[1] + l[2][2] * z[2],
                        ];
                        let p = Pose2::new_unchecked(
                            g.mean.x() + d[0],
                            g.mean.y() + d[1],
                            g.mean.theta() + d[2],
                        );
                        (x[j], y[j], t[j]) = (p.x(), p.y(), p.theta());
                    }
                });
            }
        }
        Ok(Self {
            motion,
            sensor,
            config,
            particles,
            scratch: Particles::with_capacity(capacity),
            log_weights,
            ancestors: Vec::with_capacity(capacity),
            step: 0,
            updates_since_resample: 0,
            recovery,
            force_resample: false,
            kld_bins: HashSet::new(),
            clusters: ClusterWorkspace::default(),
            sums: Vec::with_capacity(capacity.div_ceil(PARTICLE_CHUNK)),
            scans: Vec::with_capacity(capacity.div_ceil(PARTICLE_CHUNK)),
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

    /// Normalised log-weights, one per particle (`logsumexp = 0`).
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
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

    /// Bytes held by every per-particle buffer of the filter.
    pub fn buffer_bytes(&self) -> usize {
        self.particles.capacity_bytes()
            + self.scratch.capacity_bytes()
            + self.log_weights.capacity() * size_of::<f64>()
            + self.ancestors.capacity() * size_of::<u32>()
    }

    /// Moves every particle by the motion model. Weights are untouched.
    pub fn predict(&mut self, control: &M::Control) {
        self.step += 1;
        let (seed, step, motion) = (self.config.seed, self.step, &self.motion);
        for_each_chunk(
            &mut self.particles,
            &mut self.log_weights,
            |c, x, y, t, _| {
                let mut rng = stream_rng(seed, step, Stage::Predict, c as u64);
                motion.sample_batch(control, x, y, t, &mut rng);
            },
        );
    }

    /// ESS `1 / Σ w̃²` of the current weights.
    pub fn ess(&mut self) -> f64 {
        let s = reduce_chunks(
            &self.log_weights,
            &mut self.sums,
            |_, s| s.iter().map(|l| (2.0 * l).exp()).sum::<f64>(),
            0.0,
            |a, b| a + b,
        );
        1.0 / s
    }

    /// Weighs the particles by a frame: `ℓ_i += ln p(frame | x_i)`, then normalises.
    ///
    /// # Errors
    /// [`FilterError::Measurement`] if the model rejects the frame (nothing changes then).
    /// A degenerate result is not an error: it is reported as [`UpdateStatus::Degenerate`],
    /// and the weights are reset to uniform.
    pub fn update(&mut self, frame: &S::Frame, map: &S::Map) -> Result<UpdateStatus, FilterError> {
        let sensor = &self.sensor;
        let first_error = std::sync::Mutex::new(None);
        // Models validate the frame before adding anything, so either every chunk fails or none.
        for_each_chunk(
            &mut self.particles,
            &mut self.log_weights,
            |_, x, y, t, w| {
                if let Err(e) = sensor.accumulate_log_likelihood(frame, map, x, y, t, w) {
                    if let Ok(mut slot) = first_error.lock() {
                        slot.get_or_insert(e);
                    }
                }
            },
        );
        if let Some(e) = first_error.into_inner().ok().flatten() {
            return Err(FilterError::Measurement(Box::new(e)));
        }
        self.updates_since_resample += 1;
        let status = self.normalise();
        if let Some(rec) = self.recovery.as_mut() {
            match status {
                UpdateStatus::Normal { log_likelihood } => {
                    rec.observe(log_likelihood);
                }
                UpdateStatus::Degenerate(_) => {
                    // The book's w_avg = 0, and resample with injection now (probrob.md §5.6).
                    rec.observe(f64::NEG_INFINITY);
                    self.force_resample = true;
                }
            }
        }
        Ok(status)
    }

    /// Log-sum-exp normalisation, or the uniform reset of a degenerate state.
    fn normalise(&mut self) -> UpdateStatus {
        let n = self.log_weights.len();
        let s = scan(&self.log_weights, &mut self.scans);
        let degenerate = if s.bad > 0 {
            Some(Degeneracy::NonFiniteWeight {
                count: s.bad,
                first: s.first_bad,
            })
        } else if s.max == f64::NEG_INFINITY {
            Some(Degeneracy::AllWeightsZero)
        } else {
            None
        };
        if let Some(d) = degenerate {
            self.log_weights.fill(-(n as f64).ln());
            return UpdateStatus::Degenerate(d);
        }
        let max = s.max;
        let sum = reduce_chunks(
            &self.log_weights,
            &mut self.sums,
            |_, c| c.iter().map(|l| (l - max).exp()).sum::<f64>(),
            0.0,
            |a, b| a + b,
        );
        let lse = max + sum.ln();
        for_each_chunk(
            &mut self.particles,
            &mut self.log_weights,
            |_, _, _, _, w| {
                for l in w.iter_mut() {
                    *l -= lse;
                }
            },
        );
        UpdateStatus::Normal {
            log_likelihood: lse,
        }
    }

    /// Whether the policy asks for a resample now.
    fn policy_wants_resample(&self, ess: f64) -> bool {
        match self.config.policy {
            ResamplePolicy::Always => true,
            ResamplePolicy::Every(k) => self.updates_since_resample >= k,
            ResamplePolicy::EssBelow(t) => ess < t * self.len() as f64,
        }
    }

    /// Resamples now (whatever the policy), injecting random particles with Augmented MCL's
    /// probability. Returns `(probability, injected)`.
    pub fn resample(&mut self) -> (f64, usize) {
        self.resample_inner(None)
    }

    fn injection_probability(&self) -> f64 {
        self.recovery
            .as_ref()
            .map_or(0.0, RecoveryEstimator::probability)
    }

    /// Draws one injected pose.
    fn inject_pose<R: rand::Rng + ?Sized>(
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

    fn resample_inner(&mut self, frame: Option<(&S::Frame, &S::Map)>) -> (f64, usize) {
        self.step_resample_ancestors();
        let p = self.injection_probability();
        let injected = if p > 0.0 { self.inject(p, frame) } else { 0 };
        if let Some(rec) = self.recovery.as_mut() {
            rec.after_resample(p);
        }
        (p, injected)
    }

    /// Ancestors by the scheme, gather, uniform weights.
    fn step_resample_ancestors(&mut self) {
        let n = self.len();
        let (seed, step) = (self.config.seed, self.step);
        resampling::resample_in_place(
            self.config.scheme,
            &mut self.log_weights,
            &mut self.ancestors,
            &mut self.particles,
            &mut self.scratch,
            seed,
            step,
        );
        self.log_weights.clear();
        self.log_weights.resize(n, -(n as f64).ln());
        self.updates_since_resample = 0;
        self.force_resample = false;
    }

    /// Replaces each particle with probability `p` by an injected pose. Returns the count.
    fn inject(&mut self, p: f64, frame: Option<(&S::Frame, &S::Map)>) -> usize {
        let Some(aug) = self.config.augmented else {
            return 0;
        };
        let (seed, step, sensor) = (self.config.seed, self.step, &self.sensor);
        let counts = std::sync::atomic::AtomicUsize::new(0);
        let injection = aug.injection;
        for_each_chunk(
            &mut self.particles,
            &mut self.log_weights,
            |c, x, y, t, _| {
                let mut rng = stream_rng(seed, step, Stage::Inject, c as u64);
                let mut k = 0;
                for j in 0..x.len() {
                    if rng.random::<f64>() < p {
                        let pose = Self::inject_pose(sensor, &injection, frame, &mut rng);
                        (x[j], y[j], t[j]) = (pose.x(), pose.y(), pose.theta());
                        k += 1;
                    }
                }
                // An integer sum: the same whatever order the chunks finish in.
                counts.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
            },
        );
        counts.into_inner()
    }

    /// KLD-sampling draw: a new set of adaptive size, each particle drawn ∝ w and moved by the
    /// motion model (or injected with Augmented MCL's probability), until the KLD bound is met.
    fn kld_predict(
        &mut self,
        control: &M::Control,
        kld: KldConfig,
        frame: Option<(&S::Frame, &S::Map)>,
    ) -> (f64, usize) {
        self.step += 1;
        let p = self.injection_probability();
        let n_old = self.len();
        // Cumulative normalised weights, in place (the set is replaced below).
        resampling::cumulative_in_place(&mut self.log_weights);
        let max = kld.max_particles();
        let (seed, step) = (self.config.seed, self.step);
        let injection = self.config.augmented.map(|a| a.injection);
        self.scratch.resize(0);
        self.kld_bins.clear();
        let mut count = 0usize;
        let mut injected = 0usize;
        let mut k = 0usize;
        // Fixed batches of chunks: chunk `c` depends only on (seed, step, c), so the set does
        // not depend on the batch size or the thread count.
        const BATCH: usize = 4;
        let mut chunk = 0usize;
        'outer: while count < max {
            let start_len = self.scratch.len();
            let batch_len = (BATCH * PARTICLE_CHUNK).min(max - start_len);
            self.scratch.resize(start_len + batch_len);
            self.ancestors.clear();
            self.ancestors.resize(batch_len, 0);
            let cum = &self.log_weights;
            let (px, py, pt) = (&self.particles.x, &self.particles.y, &self.particles.theta);
            let motion = &self.motion;
            let sensor = &self.sensor;
            let (sx, sy, st) = (
                &mut self.scratch.x[start_len..],
                &mut self.scratch.y[start_len..],
                &mut self.scratch.theta[start_len..],
            );
            let flags = &mut self.ancestors; // 1 = injected
            let work = |ci: usize, x: &mut [f64], y: &mut [f64], t: &mut [f64], f: &mut [u32]| {
                let mut rng = stream_rng(seed, step, Stage::Kld, (chunk + ci) as u64);
                for j in 0..x.len() {
                    let u: f64 = rng.random();
                    let i = resampling::search(cum, u);
                    (x[j], y[j], t[j]) = (px[i], py[i], pt[i]);
                }
                motion.sample_batch(control, x, y, t, &mut rng);
                if p > 0.0 {
                    if let Some(inj) = injection.as_ref() {
                        for j in 0..x.len() {
                            f[j] = 0;
                            if rng.random::<f64>() < p {
                                let pose = Self::inject_pose(sensor, inj, frame, &mut rng);
                                (x[j], y[j], t[j]) = (pose.x(), pose.y(), pose.theta());
                                f[j] = 1;
                            }
                        }
                    }
                }
            };
            let c = PARTICLE_CHUNK;
            #[cfg(feature = "parallel")]
            {
                use rayon::prelude::*;
                sx.par_chunks_mut(c)
                    .zip(sy.par_chunks_mut(c))
                    .zip(st.par_chunks_mut(c))
                    .zip(flags.par_chunks_mut(c))
                    .enumerate()
                    .for_each(|(ci, (((x, y), t), f))| work(ci, x, y, t, f));
            }
            #[cfg(not(feature = "parallel"))]
            for (ci, (((x, y), t), f)) in sx
                .chunks_mut(c)
                .zip(sy.chunks_mut(c))
                .zip(st.chunks_mut(c))
                .zip(flags.chunks_mut(c))
                .enumerate()
            {
                work(ci, x, y, t, f);
            }
            chunk += batch_len.div_ceil(c);
            // Sequential stopping rule, in particle order.
            for j in 0..batch_len {
                let i = start_len + j;
                let key = kld.bin(self.scratch.x[i], self.scratch.y[i], self.scratch.theta[i]);
                if self.kld_bins.insert(key) {
                    k += 1;
                }
                injected += self.ancestors[j] as usize;
                count += 1;
                if count >= kld.bound(k) {
                    break 'outer;
                }
            }
        }
        self.scratch.resize(count);
        std::mem::swap(&mut self.particles, &mut self.scratch);
        let _ = n_old;
        self.log_weights.clear();
        self.log_weights.resize(count, -(count as f64).ln());
        self.updates_since_resample = 0;
        self.force_resample = false;
        if let Some(rec) = self.recovery.as_mut() {
            rec.after_resample(p);
        }
        (p, injected)
    }

    /// One full step: predict, update, resample by policy (or, with KLD-sampling, an adaptive
    /// draw-and-predict followed by the update).
    ///
    /// # Errors
    /// As [`ParticleFilter::update`]; the prediction has happened by then.
    pub fn step(
        &mut self,
        control: &M::Control,
        frame: &S::Frame,
        map: &S::Map,
    ) -> Result<StepReport, FilterError> {
        if let Some(kld) = self.config.kld {
            let (p, injected) = self.kld_predict(control, kld, Some((frame, map)));
            let update = self.update(frame, map)?;
            return Ok(StepReport {
                update,
                ess: self.ess(),
                resampled: true,
                injection_probability: p,
                injected,
                particles: self.len(),
            });
        }
        self.predict(control);
        let update = self.update(frame, map)?;
        let ess = self.ess();
        let (resampled, injection_probability, injected) =
            if self.force_resample || self.policy_wants_resample(ess) {
                let (p, k) = self.resample_inner(Some((frame, map)));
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
    /// [`EstimateError::UndefinedHeading`] if the headings cancel out.
    pub fn estimate(&self) -> Result<Estimate, EstimateError> {
        let lw = &self.log_weights;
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
        let w: Vec<f64> = self.log_weights.iter().map(|l| l.exp()).collect();
        let p = &self.particles;
        clusters(
            &p.x,
            &p.y,
            &p.theta,
            &w,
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
