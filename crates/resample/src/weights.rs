//! Log-weights: accumulation, log-sum-exp normalisation, ESS, the Augmented-MCL likelihood
//! average, and typed degenerate states.

use std::fmt;

use crate::core::Scratch;
use crate::exec::{Execution, for_each_chunk_mut, map_chunk_groups_mut, map_chunks};
use mcl_math::Precision;

/// The importance weights of a particle set, kept as natural logarithms.
///
/// # Algorithm
/// `probrob.md` §0.3 and §5.6: weights are kept in log space, because a product of a few
/// hundred likelihoods underflows `f64` in linear space; they are normalised by log-sum-exp.
/// The same buffer is resampled in place ([`crate::Resampler::resample`]), so a filter keeps one
/// `LogWeights` and one ancestors `Vec<u32>` for its whole life: 12 bytes per particle.
///
/// # Formula
/// ```text
/// accumulate:  ℓ_i ← ℓ_i + log p(z | x_i)
/// normalise:   m = max_i ℓ_i,  S = Σ_i exp(ℓ_i − m),  Q = Σ_i exp(2(ℓ_i − m))
///              log_total = m + ln S,   ℓ_i ← ℓ_i − log_total   (so Σ exp ℓ_i = 1)
///              ESS = S² / Q = 1 / Σ w̃_i²
/// ```
/// When the rounding of `m + ln S` is above 2⁻³² (only for |log_total| ≥ 2²², where it can
/// swallow ln S whole), the update is `ℓ_i ← (ℓ_i − m) − ln S` instead, so that the weights
/// still sum to 1.
/// If the buffer held normalised log-weights `ln w̃_{t−1,i}` when the log-likelihoods `ℓ_i` of
/// this step were accumulated, `log_total = logsumexp_i(ln w̃_{t−1,i} + ℓ_i)` is exactly the
/// log of the likelihood average weighted by the previous normalised weights,
/// `ℓ_avg = ln Σ_i w̃_{t−1,i} p(z_t | x_i)` that Augmented MCL needs (`probrob.md` §6.2,
/// errata register #16). Right after a resample (`w̃ = 1/N`) it is the book's plain mean.
/// [`Normalized::log_mean_likelihood`] returns it when that precondition holds.
///
/// # Degenerate states
/// [`normalize`](Self::normalize) reports, in this order of precedence: any NaN
/// ([`WeightError::NotANumber`]), any +∞ ([`WeightError::PositiveInfinity`]), all −∞
/// ([`WeightError::AllZero`]), each with how many and the first index. On any of these errors
/// the buffer is **reset to uniform weights** (`probrob.md` §5.6: "keep the particle set with
/// uniform weights"), so the filter can go on; whether to resample on such a step is the
/// caller's choice (for Augmented MCL, `AllZero` means `ℓ_avg = −∞`).
///
/// # Example
/// ```
/// use mcl_resample::LogWeights;
/// // Previous normalised weights (0.99, 0.01), then likelihoods 1e-3 and 1 (probrob.md §6.2).
/// let mut w = LogWeights::from_log_weights(vec![0.99f64.ln(), 0.01f64.ln()]);
/// w.normalize()?;
/// w.accumulate(&[1e-3f64.ln(), 0.0])?;
/// let n = w.normalize()?;
/// let w_avg = n.log_mean_likelihood.map(f64::exp);
/// assert!((w_avg.unwrap_or(0.0) - 0.01099).abs() < 1e-15);
/// assert!((n.ess - 1.0 / (0.09009_f64.powi(2) + 0.90991_f64.powi(2))).abs() < 1e-3);
/// # Ok::<(), mcl_resample::WeightError>(())
/// ```
///
/// # Notes
/// * The spec asks for a debug assertion on NaN as well as an error; this crate returns the
///   error only, because a debug assertion would panic on user data in debug builds.
/// * The partial sums are per chunk and combined in chunk order (see [`Execution`]), so the
///   results are bit-identical at any thread count.
#[derive(Debug)]
pub struct LogWeights {
    log_w: Vec<f64>,
    /// The buffer sums to 1 in linear space (up to round-off).
    normalized: bool,
    /// The buffer was normalised when the current accumulation began.
    base_normalized: bool,
    exec: Execution,
    /// The precision of the exponentials ([`LogWeights::with_precision`]).
    precision: Precision,
    pub(crate) scratch: Scratch,
}

impl Clone for LogWeights {
    fn clone(&self) -> Self {
        Self {
            log_w: self.log_w.clone(),
            normalized: self.normalized,
            base_normalized: self.base_normalized,
            exec: self.exec,
            precision: self.precision,
            scratch: self.scratch.clone(),
        }
    }

    /// Copies the weights and their state, reusing this buffer's allocation when it is large
    /// enough (the scratch space is kept, not copied).
    fn clone_from(&mut self, source: &Self) {
        self.log_w.clone_from(&source.log_w);
        self.normalized = source.normalized;
        self.base_normalized = source.base_normalized;
        self.exec = source.exec;
        self.precision = source.precision;
    }
}

/// What [`LogWeights::normalize`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normalized {
    /// `ln Σ_i exp(ℓ_i)` of the buffer before normalising: the log of the total weight.
    pub log_total: f64,
    /// `log_total` when the buffer was normalised before this step's log-likelihoods were
    /// accumulated (after [`LogWeights::uniform`], [`LogWeights::normalize`],
    /// [`LogWeights::reset_uniform`] or a resample): then it is
    /// `ℓ_avg = ln Σ_i w̃_{t−1,i} p(z_t | x_i)`, the Augmented-MCL average (`probrob.md` §6.2).
    /// `None` after [`LogWeights::from_log_weights`], whose base is unknown.
    pub log_mean_likelihood: Option<f64>,
    /// The effective sample size `1 / Σ w̃_i²`, in [1, N] up to round-off (for nearly
    /// uniform weights it can come out a few ulp above N).
    pub ess: f64,
}

/// A degenerate or invalid weight vector. Each variant says how many entries are bad and where
/// the first one is.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum WeightError {
    /// There are no weights.
    Empty,
    /// Log-likelihoods to accumulate do not match the number of weights.
    LengthMismatch {
        /// Number of weights.
        expected: usize,
        /// Number of log-likelihoods given.
        got: usize,
    },
    /// Some (log-)weights are NaN.
    NotANumber {
        /// How many are NaN.
        count: usize,
        /// Index of the first.
        first: usize,
    },
    /// Some (log-)weights are +∞.
    PositiveInfinity {
        /// How many are +∞.
        count: usize,
        /// Index of the first.
        first: usize,
    },
    /// Some linear weights are negative (including −∞).
    Negative {
        /// How many are negative.
        count: usize,
        /// Index of the first.
        first: usize,
        /// Its value.
        value: f64,
    },
    /// Every weight is zero (every log-weight is −∞): the total weight is 0.
    AllZero {
        /// Number of weights, all zero; the first is index 0.
        len: usize,
    },
}

impl fmt::Display for WeightError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(f, "weights: there are none"),
            Self::LengthMismatch { expected, got } => {
                write!(f, "log_likelihoods: {got} values for {expected} weights")
            }
            Self::NotANumber { count, first } => {
                write!(f, "weights: {count} are NaN, the first at index {first}")
            }
            Self::PositiveInfinity { count, first } => {
                write!(f, "weights: {count} are +inf, the first at index {first}")
            }
            Self::Negative {
                count,
                first,
                value,
            } => write!(
                f,
                "weights: {count} are negative, the first at index {first} ({value})"
            ),
            Self::AllZero { len } => write!(
                f,
                "weights: all {len} are zero (log-weight -inf), the first at index 0"
            ),
        }
    }
}

impl std::error::Error for WeightError {}

/// Count and first index of one kind of bad entry within a chunk or the whole buffer.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Bad {
    pub(crate) count: usize,
    pub(crate) first: usize,
}

impl Bad {
    #[inline]
    pub(crate) fn note(&mut self, i: usize) {
        if self.count == 0 {
            self.first = i;
        }
        self.count += 1;
    }

    /// Combines with the partial of a later chunk.
    #[inline]
    pub(crate) fn then(self, later: Bad) -> Bad {
        match (self.count, later.count) {
            (0, _) => later,
            (_, 0) => self,
            _ => Bad {
                count: self.count + later.count,
                first: self.first,
            },
        }
    }
}

/// Pass 1 of normalisation, per chunk: the maximum finite log-weight and the bad entries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scan {
    max: f64,
    nan: Bad,
    pos_inf: Bad,
    neg_inf: usize,
}

impl Default for Scan {
    fn default() -> Self {
        Self {
            max: f64::NEG_INFINITY,
            nan: Bad::default(),
            pos_inf: Bad::default(),
            neg_inf: 0,
        }
    }
}

impl Scan {
    /// The scans of consecutive chunks combined in chunk order.
    fn combine(scans: impl Iterator<Item = Scan>) -> Scan {
        scans.fold(Scan::default(), |a, b| Scan {
            max: a.max.max(b.max),
            nan: a.nan.then(b.nan),
            pos_inf: a.pos_inf.then(b.pos_inf),
            neg_inf: a.neg_inf + b.neg_inf,
        })
    }

    /// The error of a scan of `n` log-weights, if any: NaN before +∞ before all −∞.
    fn check(&self, n: usize) -> Result<(), WeightError> {
        if self.nan.count > 0 {
            Err(WeightError::NotANumber {
                count: self.nan.count,
                first: self.nan.first,
            })
        } else if self.pos_inf.count > 0 {
            Err(WeightError::PositiveInfinity {
                count: self.pos_inf.count,
                first: self.pos_inf.first,
            })
        } else if self.neg_inf == n {
            Err(WeightError::AllZero { len: n })
        } else {
            Ok(())
        }
    }
}

fn scan(log_w: &[f64], start: usize) -> Scan {
    // Fast path, branch-free and vectorised: the maximum, whether anything is NaN or +∞, and
    // the −∞ count. Only a chunk with a NaN or a +∞ takes the exact scan that locates them.
    let (max, bad, neg_inf) = mcl_math::dispatch(
        #[inline(always)]
        || {
            // Eight lanes of partial results, so that the loop vectorises (a single running
            // maximum is a loop-carried compare-and-select that LLVM keeps scalar without
            // fast-math). The maximum's value does not depend on the order (NaN never wins
            // `l > max`; of ±0 either serves, ℓ − m and m + ln S come out the same).
            let mut max = [f64::NEG_INFINITY; SUM_LANES];
            let mut bad = [false; SUM_LANES];
            let mut neg_inf = [0usize; SUM_LANES];
            for_lanes(
                log_w,
                #[inline(always)]
                |k, l| {
                    max[k] = if l > max[k] { l } else { max[k] };
                    bad[k] |= l.is_nan() | (l == f64::INFINITY);
                    neg_inf[k] += usize::from(l == f64::NEG_INFINITY);
                },
            );
            let m = max
                .iter()
                .fold(f64::NEG_INFINITY, |a, &b| if b > a { b } else { a });
            (m, bad.iter().any(|&b| b), neg_inf.iter().sum::<usize>())
        },
    );
    if !bad {
        return Scan {
            max,
            neg_inf,
            ..Scan::default()
        };
    }
    let mut s = Scan::default();
    for (j, &l) in log_w.iter().enumerate() {
        if l.is_nan() {
            s.nan.note(start + j);
        } else if l == f64::INFINITY {
            s.pos_inf.note(start + j);
        } else if l == f64::NEG_INFINITY {
            s.neg_inf += 1;
        } else if l > s.max {
            s.max = l;
        }
    }
    s
}

/// The log-weight `−ln n` of `n` uniform weights: what [`LogWeights::reset_uniform`] writes, and
/// the value a systematic merge refills the buffer with (`RunningSums::refill`).
pub(crate) fn uniform_log_weight(n: usize) -> f64 {
    -(n as f64).ln()
}

/// The largest rounding error of `log_total = m + ln S` that [`LogWeights::normalize`]
/// subtracts as it is (a common factor within `e^{±2⁻³²}` of 1 on every weight); above it,
/// `m` and `ln S` are subtracted one at a time.
const MAX_TOTAL_ROUNDING: f64 = 1.0 / 4_294_967_296.0;

/// The rounding error `(a + b) − sum` of `sum = a + b` for finite `a`, `b` (Knuth's TwoSum).
fn rounding_error(a: f64, b: f64, sum: f64) -> f64 {
    let bb = sum - a;
    (a - (sum - bb)) + (b - bb)
}

/// Partial results kept by [`scan`] and [`sums`] (one per vector lane of an AVX-512 register).
const SUM_LANES: usize = 8;

/// `f(j mod SUM_LANES, x[j])` for every element in index order, written as whole blocks of
/// [`SUM_LANES`] plus the remainder, so that a loop over lane-indexed partials vectorises.
#[inline(always)]
fn for_lanes(x: &[f64], mut f: impl FnMut(usize, f64)) {
    let mut blocks = x.chunks_exact(SUM_LANES);
    for b in &mut blocks {
        for (k, &v) in b.iter().enumerate() {
            f(k, v);
        }
    }
    for (k, &v) in blocks.remainder().iter().enumerate() {
        f(k, v);
    }
}

/// `(S, Q) = (Σ exp(ℓ − m), Σ exp(2(ℓ − m)))` over a chunk, with `mcl_math::exp` (within 1 ulp
/// of libm's; the same bits on every vector level) or with [`Precision::Single`]
/// `mcl_math::exp_single`, under [`mcl_math::dispatch`].
///
/// The sums are taken in a fixed order that does not depend on the vector width: element `j`
/// goes to partial sum `j mod 8`, and the eight partials are added pairwise at the end
/// (`((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7))`). Eight independent chains instead of one
/// take the floating-point add latency off the critical path.
fn sums(log_w: &[f64], m: f64, precision: Precision) -> (f64, f64) {
    if precision == Precision::Single {
        sums_at::<true>(log_w, m)
    } else {
        sums_at::<false>(log_w, m)
    }
}

/// The exponential of a precision: [`mcl_math::exp`] or, with `SINGLE`,
/// [`mcl_math::exp_single`].
#[inline(always)]
fn exp_of<const SINGLE: bool>(x: f64) -> f64 {
    if SINGLE {
        mcl_math::exp_single(x)
    } else {
        mcl_math::exp(x)
    }
}

/// `x[i] = exp_single(x[i])` under [`mcl_math::dispatch`] (the resamplers' exponentials with
/// [`Precision::Single`]).
pub(crate) fn exp_single_in_place(x: &mut [f64]) {
    mcl_math::dispatch(
        #[inline(always)]
        || {
            for v in x.iter_mut() {
                *v = mcl_math::exp_single(*v);
            }
        },
    );
}

fn sums_at<const SINGLE: bool>(log_w: &[f64], m: f64) -> (f64, f64) {
    mcl_math::dispatch(
        #[inline(always)]
        || {
            let (mut s, mut q) = ([0.0; SUM_LANES], [0.0; SUM_LANES]);
            for_lanes(
                log_w,
                #[inline(always)]
                |k, l| {
                    let e = exp_of::<SINGLE>(l - m);
                    s[k] += e;
                    q[k] += e * e;
                },
            );
            let tree = |p: [f64; SUM_LANES]| {
                ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]))
            };
            (tree(s), tree(q))
        },
    )
}

/// [`sums`] that also leaves `e = exp(ℓ − m)` in place of each `ℓ`: the same exponentials
/// and the same additions in the same order, so the same `(S, Q)` bit for bit. Two loops over
/// the chunk (exponentiate in place, then sum), because LLVM does not vectorise the one loop
/// that stores `e` and adds it to lane-indexed partials (measured: scalar `exp` in the
/// AVX-512 build, and the fused step 5–6 ns per particle-step slower than the separate calls at
/// N = 1e6 on two threads, `mcl bench --rounds 3`, alternated).
fn sums_store(log_w: &mut [f64], m: f64, precision: Precision) -> (f64, f64) {
    if precision == Precision::Single {
        sums_store_at::<true>(log_w, m)
    } else {
        sums_store_at::<false>(log_w, m)
    }
}

fn sums_store_at<const SINGLE: bool>(log_w: &mut [f64], m: f64) -> (f64, f64) {
    mcl_math::dispatch(
        #[inline(always)]
        || {
            for l in log_w.iter_mut() {
                *l = exp_of::<SINGLE>(*l - m);
            }
            let (mut s, mut q) = ([0.0; SUM_LANES], [0.0; SUM_LANES]);
            for_lanes(
                log_w,
                #[inline(always)]
                |k, e| {
                    s[k] += e;
                    q[k] += e * e;
                },
            );
            let tree = |p: [f64; SUM_LANES]| {
                ((p[0] + p[1]) + (p[2] + p[3])) + ((p[4] + p[5]) + (p[6] + p[7]))
            };
            (tree(s), tree(q))
        },
    )
}

impl LogWeights {
    /// `n` equal weights `1/n` (log-weight `−ln n`), normalised.
    ///
    /// # Panics
    /// As `Vec`: if `n` values exceed `isize::MAX` bytes (and the process aborts if the
    /// allocator cannot provide them). `mcl_filter::ParticleFilter` reserves its buffers
    /// fallibly and reports `FilterError::OutOfMemory` instead.
    pub fn uniform(n: usize) -> Self {
        let mut w = Self {
            log_w: Vec::new(),
            normalized: true,
            base_normalized: true,
            exec: Execution::default(),
            precision: Precision::Double,
            scratch: Scratch::default(),
        };
        w.reset_uniform(n);
        w
    }

    /// Wraps raw (unnormalised) log-weights. Call [`normalize`](Self::normalize) before using
    /// [`Normalized::log_mean_likelihood`]: the first normalisation's is `None`.
    pub fn from_log_weights(log_weights: Vec<f64>) -> Self {
        Self {
            log_w: log_weights,
            normalized: false,
            base_normalized: false,
            exec: Execution::default(),
            precision: Precision::Double,
            scratch: Scratch::default(),
        }
    }

    /// Sets how the chunked passes run (the chunk length changes the bits of the sums).
    pub fn with_execution(mut self, exec: Execution) -> Self {
        self.exec = exec;
        self
    }

    /// How the chunked passes run.
    pub fn execution(&self) -> Execution {
        self.exec
    }

    /// Sets the precision of the exponentials `exp(ℓ_i − max ℓ)` in
    /// [`normalize`](Self::normalize), [`ess`](Self::ess) and the resamplers (default
    /// [`Precision::Double`]: [`mcl_math::exp`], within 1 ulp). With [`Precision::Single`] they
    /// are [`mcl_math::exp_single`]: relative error below 1.1e-8, and 0 for weights below e⁻⁷⁰⁸
    /// of the largest (a particle that far down is drawn with probability below N·3.3e-308);
    /// about half the floating-point work. For the opt-in single-precision likelihood, whose
    /// terms carry `f32` errors (6e-8 relative per rounding) already.
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self
    }

    /// The precision of the exponentials ([`with_precision`](Self::with_precision)).
    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// The number of weights.
    pub fn len(&self) -> usize {
        self.log_w.len()
    }

    /// Whether there are no weights.
    pub fn is_empty(&self) -> bool {
        self.log_w.is_empty()
    }

    /// Whether the buffer is normalised (`Σ exp ℓ_i = 1` up to round-off): after
    /// [`uniform`](Self::uniform), a successful or failed [`normalize`](Self::normalize),
    /// [`reset_uniform`](Self::reset_uniform), or a resample.
    pub fn is_normalized(&self) -> bool {
        self.normalized
    }

    /// The log-weights.
    pub fn log_weights(&self) -> &[f64] {
        &self.log_w
    }

    /// The log-weights, to add log-likelihoods in place (for example from a parallel likelihood
    /// pass). Marks the buffer as not normalised; the base for
    /// [`Normalized::log_mean_likelihood`] stays the state at the last normalisation.
    pub fn log_weights_mut(&mut self) -> &mut [f64] {
        self.normalized = false;
        &mut self.log_w
    }

    /// Adds `log_likelihoods[i]` to log-weight `i`.
    ///
    /// # Errors
    /// [`WeightError::LengthMismatch`] if the lengths differ (nothing is added).
    pub fn accumulate(&mut self, log_likelihoods: &[f64]) -> Result<(), WeightError> {
        if log_likelihoods.len() != self.log_w.len() {
            return Err(WeightError::LengthMismatch {
                expected: self.log_w.len(),
                got: log_likelihoods.len(),
            });
        }
        self.normalized = false;
        for (l, &d) in self.log_w.iter_mut().zip(log_likelihoods) {
            *l += d;
        }
        Ok(())
    }

    /// Resets to `n` uniform weights `−ln n`, normalised. Reuses the allocation when it is
    /// large enough.
    pub fn reset_uniform(&mut self, n: usize) {
        let l = uniform_log_weight(n);
        // Resize without touching the kept entries, then one (parallel, chunked) fill: after
        // every resample this is a pass over the whole buffer, which run serially was a
        // noticeable share of a 2-thread step at N = 1e6.
        self.log_w.resize(n, l);
        let exec = self.exec;
        for_each_chunk_mut(&exec, exec.parallel_for(n), &mut self.log_w, |_, _, c| {
            c.fill(l)
        });
        self.normalized = true;
        self.base_normalized = true;
    }

    /// Marks the buffer as the uniform weights that [`reset_uniform`](Self::reset_uniform)
    /// with its length would leave, for a resampler that has written `−ln n` into every entry
    /// itself (`RunningSums::refill`).
    pub(crate) fn mark_uniform(&mut self) {
        debug_assert!({
            let l = uniform_log_weight(self.log_w.len());
            self.log_w.iter().all(|&x| x.to_bits() == l.to_bits())
        });
        self.normalized = true;
        self.base_normalized = true;
    }

    /// The normalised weight `w̃_i = exp ℓ_i` of particle `i`, if the buffer is normalised
    /// (`None` otherwise, or if `i` is out of range).
    pub fn weight(&self, i: usize) -> Option<f64> {
        if self.normalized {
            self.log_w.get(i).map(|l| l.exp())
        } else {
            None
        }
    }

    /// Normalises in place by log-sum-exp and returns the log total, the Augmented-MCL average
    /// and the ESS (see the type's documentation for the formulas).
    ///
    /// # Errors
    /// [`WeightError::Empty`], [`WeightError::NotANumber`], [`WeightError::PositiveInfinity`],
    /// [`WeightError::AllZero`], in that order of precedence. On any error the buffer is reset to
    /// uniform weights.
    pub fn normalize(&mut self) -> Result<Normalized, WeightError> {
        self.normalize_as(false)
    }

    /// Passes 1 and 2 of [`normalize`](Self::normalize) (the same [`Normalized`], bit for bit),
    /// with pass 2 leaving the linear weights `e_i = exp(ℓ_i − max ℓ)` in the buffer (largest
    /// 1, total `S ≥ 1`) instead of a third pass writing `ℓ_i − ln Σ`: for a resample that
    /// follows at once ([`crate::Resampler::normalize_resample_gather`]), which then needs no
    /// exponential of its own. The buffer holds no log-weights afterwards (not normalised).
    pub(crate) fn normalize_linear(&mut self) -> Result<Normalized, WeightError> {
        self.normalize_as(true)
    }

    fn normalize_as(&mut self, linear: bool) -> Result<Normalized, WeightError> {
        let n = self.log_w.len();
        if n == 0 {
            return Err(WeightError::Empty);
        }
        let exec = self.exec;
        let precision = self.precision;
        let par = exec.parallel_for(n);
        let nc = exec.chunks(n);
        let log_w = &mut self.log_w;

        // Pass 1: maximum and bad entries, per chunk, combined in chunk order.
        let scans = &mut self.scratch.scan;
        scans.clear();
        scans.resize(nc, Scan::default());
        map_chunks(&exec, par, n, scans, |_, r| {
            scan(&log_w[r.clone()], r.start)
        });
        let total = Scan::combine(scans.iter().copied());
        if let Err(e) = total.check(n) {
            self.reset_uniform(n);
            return Err(e);
        }
        let m = total.max;

        // Pass 2: S and Q, per chunk, summed in chunk order.
        let parts = &mut self.scratch.pairs;
        parts.clear();
        parts.resize(nc, (0.0, 0.0));
        if linear {
            map_chunk_groups_mut(&exec, par, 1, log_w, parts, |_, chunk, out| {
                out[0] = sums_store(chunk, m, precision);
            });
        } else {
            map_chunks(&exec, par, n, parts, |_, r| sums(&log_w[r], m, precision));
        }
        let (s, q) = parts
            .iter()
            .fold((0.0, 0.0), |(s, q), &(ds, dq)| (s + ds, q + dq));
        let ln_s = s.ln();
        let log_total = m + ln_s;

        // Pass 3: subtract in place. `ℓ − log_total` scales every weight by e^δ, δ the rounding
        // error of `m + ln S`: below 2⁻³² wherever |log_total| < 2²² (ordinary log-weights),
        // but for |m| ≳ 1e16 all of ln S (ℓ = [−1e17, −1e17] gave log-weights (0, 0), Σ w̃ = 2).
        // Then m and ln S are subtracted one at a time: ℓ − m is exact near the maximum.
        if !linear {
            if rounding_error(m, ln_s, log_total).abs() > MAX_TOTAL_ROUNDING {
                for_each_chunk_mut(&exec, par, log_w, |_, _, chunk| {
                    for l in chunk {
                        *l = (*l - m) - ln_s;
                    }
                });
            } else {
                for_each_chunk_mut(&exec, par, log_w, |_, _, chunk| {
                    for l in chunk {
                        *l -= log_total;
                    }
                });
            }
        }

        let log_mean_likelihood = self.base_normalized.then_some(log_total);
        self.normalized = !linear;
        self.base_normalized = true;
        Ok(Normalized {
            log_total,
            log_mean_likelihood,
            // S ≥ 1 (the maximum contributes exp 0) and Q ≤ S, so ESS ∈ [1, N] up to round-off.
            ess: s * s / q,
        })
    }

    /// The effective sample size `(Σ e_i)² / Σ e_i²` with `e_i = exp(ℓ_i − max ℓ)`, without
    /// modifying the buffer (serial, chunked like [`normalize`](Self::normalize)).
    ///
    /// # Errors
    /// As [`normalize`](Self::normalize), but nothing is reset.
    pub fn ess(&self) -> Result<f64, WeightError> {
        let n = self.log_w.len();
        if n == 0 {
            return Err(WeightError::Empty);
        }
        let s = scan(&self.log_w, 0);
        s.check(n)?;
        let (mut sum, mut sq) = (0.0, 0.0);
        for chunk in self.log_w.chunks(self.exec.chunk_len()) {
            let (a, b) = sums(chunk, s.max, self.precision);
            sum += a;
            sq += b;
        }
        Ok(sum * sum / sq)
    }

    /// The buffer and the scratch space, for the resampler.
    pub(crate) fn parts_mut(&mut self) -> (&mut [f64], &mut Scratch) {
        self.normalized = false;
        (&mut self.log_w, &mut self.scratch)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_is_normalised() {
        let mut w = LogWeights::uniform(4);
        assert!(w.is_normalized());
        assert_eq!(w.weight(1), Some(0.25));
        let n = w.normalize().unwrap();
        // log_total of normalised uniform weights: 4·exp(−ln 4) = 1 up to 2 ulp of round-off.
        assert!(n.log_total.abs() < 1e-15, "{}", n.log_total);
        assert_eq!(n.log_mean_likelihood, Some(n.log_total));
        assert!((n.ess - 4.0).abs() < 1e-12);
    }

    #[test]
    fn log_sum_exp_and_ess_by_hand() {
        // Weights ∝ (1, 2, 0, 5) given as raw log-weights around −1000 (exp underflows to 0
        // in linear space, so a naive normalisation would give NaN).
        let base = -1000.0;
        let raw = vec![base, base + 2f64.ln(), f64::NEG_INFINITY, base + 5f64.ln()];
        let mut w = LogWeights::from_log_weights(raw);
        assert!(!w.is_normalized());
        assert_eq!(w.weight(0), None);
        let ess_before = w.ess().unwrap();
        let n = w.normalize().unwrap();
        // log_total = base + ln 8; tolerance: round-off of ln and one add at magnitude 1000.
        assert!((n.log_total - (base + 8f64.ln())).abs() < 1e-12);
        assert_eq!(n.log_mean_likelihood, None);
        // ESS = 1 / ((1/8)² + (2/8)² + (5/8)²) = 64/30.
        assert!((n.ess - 64.0 / 30.0).abs() < 1e-12);
        assert!((ess_before - 64.0 / 30.0).abs() < 1e-12);
        let expect = [0.125, 0.25, 0.0, 0.625];
        for (i, e) in expect.iter().enumerate() {
            // Tolerance: exp of a value near −2 after subtracting at magnitude 1000 (1e-13 abs).
            assert!((w.weight(i).unwrap() - e).abs() < 1e-12, "{i}");
        }
        assert_eq!(w.weight(2), Some(0.0));
    }

    #[test]
    fn weighted_likelihood_average_golden() {
        // probrob.md §6.2: previous weights (0.99, 0.01), likelihoods 1e-3 and 1 give
        // w_avg = 0.01099, the plain mean would be 0.5005.
        let mut w = LogWeights::from_log_weights(vec![0.99f64.ln(), 0.01f64.ln()]);
        w.normalize().unwrap();
        w.accumulate(&[1e-3f64.ln(), 0.0]).unwrap();
        let n = w.normalize().unwrap();
        let avg = n.log_mean_likelihood.unwrap().exp();
        // Tolerance: a few ulp of ln/exp round-off at magnitude 0.01.
        assert!((avg - 0.01099).abs() < 1e-15, "{avg}");
        // With equal previous weights it is the plain mean.
        let mut w = LogWeights::uniform(2);
        w.accumulate(&[1e-3f64.ln(), 0.0]).unwrap();
        let avg = w.normalize().unwrap().log_mean_likelihood.unwrap().exp();
        assert!((avg - 0.5005).abs() < 1e-15, "{avg}");
    }

    #[test]
    fn in_place_accumulation_keeps_the_base() {
        let mut w = LogWeights::uniform(2);
        for (l, d) in w.log_weights_mut().iter_mut().zip([1e-3f64.ln(), 0.0]) {
            *l += d;
        }
        assert!(!w.is_normalized());
        let avg = w.normalize().unwrap().log_mean_likelihood.unwrap().exp();
        assert!((avg - 0.5005).abs() < 1e-15, "{avg}");
    }

    #[test]
    fn degenerate_states_are_typed_and_reset_to_uniform() {
        let nan = f64::NAN;
        let inf = f64::INFINITY;
        let ninf = f64::NEG_INFINITY;
        let mut w = LogWeights::from_log_weights(vec![0.0, nan, inf, nan, ninf]);
        assert_eq!(w.ess(), Err(WeightError::NotANumber { count: 2, first: 1 }));
        assert_eq!(
            w.normalize(),
            Err(WeightError::NotANumber { count: 2, first: 1 })
        );
        assert!(w.is_normalized());
        assert_eq!(w.weight(4), Some(0.2));

        let mut w = LogWeights::from_log_weights(vec![0.0, 1.0, inf, 2.0, inf]);
        let e = w.normalize().unwrap_err();
        assert_eq!(e, WeightError::PositiveInfinity { count: 2, first: 2 });
        assert!(e.to_string().contains("2 are +inf") && e.to_string().contains("index 2"));

        let mut w = LogWeights::from_log_weights(vec![ninf; 3]);
        let e = w.normalize().unwrap_err();
        assert_eq!(e, WeightError::AllZero { len: 3 });
        assert!(e.to_string().contains("all 3"));
        assert_eq!(w.weight(0), Some(1.0 / 3.0));

        let mut w = LogWeights::from_log_weights(vec![]);
        assert_eq!(w.normalize(), Err(WeightError::Empty));

        let mut w = LogWeights::uniform(3);
        assert_eq!(
            w.accumulate(&[0.0; 2]),
            Err(WeightError::LengthMismatch {
                expected: 3,
                got: 2
            })
        );
        assert!(w.is_normalized(), "a rejected accumulate changes nothing");
    }

    #[test]
    fn clone_from_copies_state_and_reuses_the_buffer() {
        let src = LogWeights::from_log_weights(vec![0.0, -1.0, -2.0]);
        let mut dst = LogWeights::uniform(8);
        let ptr = dst.log_weights().as_ptr();
        dst.clone_from(&src);
        assert_eq!(dst.log_weights(), src.log_weights());
        assert!(!dst.is_normalized());
        assert_eq!(dst.log_weights().as_ptr(), ptr);
        assert_eq!(dst.clone().log_weights(), src.log_weights());
    }

    #[test]
    fn chunk_boundaries_dont_change_the_answer_beyond_round_off() {
        let raw: Vec<f64> = (0..1000).map(|i| -((i * 37 % 101) as f64) / 7.0).collect();
        let exec = Execution::new().with_chunk_len(7).unwrap();
        let mut a = LogWeights::from_log_weights(raw.clone()).with_execution(exec);
        let mut b = LogWeights::from_log_weights(raw);
        let (na, nb) = (a.normalize().unwrap(), b.normalize().unwrap());
        // Tolerance: different summation orders over 1000 terms of size ≤ 1 (1e-12 relative).
        assert!((na.log_total - nb.log_total).abs() < 1e-12);
        assert!((na.ess - nb.ess).abs() < 1e-9 * nb.ess);
    }
}
