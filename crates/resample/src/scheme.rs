//! The four resampling schemes on the one inverse-CDF core, and the [`Resampler`] entry points.

use std::fmt;

use rand::Rng;

use crate::core::{
    Cdf, IntegerPoints, Outs, ResidualTotals, RunningSums, Scratch, SystematicRule, Totals,
    chunk_totals, group_sums, prefix, totals_group, totals_of,
};
use crate::exec::{Execution, for_each_chunk_mut, map_chunk_groups_mut, map_chunks};
use crate::gather::{SoaGather, gather_into};
use crate::stream::{stream_rng, unit_f64};
use crate::weights::{Bad, LogWeights, Normalized, WeightError, uniform_log_weight};

/// A resampling scheme. All four draw offspring counts `c_i` with `Σ c_i = M` (the number of
/// outputs) and `E[c_i] = M·w̃_i`; they differ in the variance of the counts.
///
/// # Algorithm
/// `probrob.md` §5; every scheme is one pass of the inverse-CDF merge of sorted points against
/// the cumulative weights (see the crate documentation), with `M` output points:
///
/// ```text
/// Multinomial:  u_(1) ≤ … ≤ u_(M), the order statistics of M iid U[0,1), generated already
///               sorted in O(M) as u_(m) = (E_1 + … + E_m)/(E_1 + … + E_{M+1}), E_k ~ Exp(1)
/// Stratified:   u_m = (m + U_m)/M, one U_m ~ U[0,1) per stratum        (m = 0..M−1)
/// Systematic:   U_m = (m + s)/M, one s ∈ (0, 1] for all m  (the book's low_variance_sampler,
///               Table 4.4, with its offset r = s/M drawn from (0, 1/M], §5.1)
/// Residual:     copy ⌊M·w̃_i + ε⌋ of each (ε = 1e-10), then the remaining R = M − Σ⌊·⌋ by a
///               stratified draw over R strata from the remainders max(M·w̃_i − ⌊·⌋, 0),
///               normalised by their actual sum (§5.4)
/// ```
/// Multinomial, stratified and residual points pick the first `i` with `C_i > u·T`; systematic
/// points the first `i` with `C_i ≥ U·T`, where `C` is the cumulative weight and `T` the total
/// (§5.6). A zero-weight particle is never chosen.
///
/// # Per-index count variances (`probrob.md` §5.5, §5.7)
/// multinomial `M w̃(1 − w̃)`; systematic `f(1 − f)` with `f = frac(M w̃)`, the minimum;
/// stratified in between; residual ≤ multinomial. Stratified and residual have no fixed order,
/// and the ordering is per index only: at the estimator level systematic can be worse than
/// multinomial (Douc, Cappé, Moulines 2005).
///
/// # Output order
/// Multinomial, stratified and systematic ancestors are non-decreasing. Residual ancestors are
/// the deterministic copies in index order, then the remainder draws in index order.
///
/// # Notes
/// * The systematic points are evenly spaced, so the number of them at or below a cumulative
///   weight `C` has a closed form, `⌊x⌋ + [frac(x) ≥ s]` with `x = C·M/T`. The systematic
///   merge uses it from the input side (one branch-free step per input instead of a
///   data-dependent loop per point): the same cumulative sums and the same inclusive rule.
/// * Residual floor guard: `⌊M·w̃_i + 1e-10⌋` (as nimbleSMC) keeps an exactly integer `M·w̃_i`
///   that round-off puts just below the integer deterministic; the remainders are then clamped
///   at 0. With at most 2³² inputs and chunks of at most 2²⁰ the guard and the round-off of
///   the chunked sums add less than 1 in total, so `Σ⌊·⌋ ≤ M`.
/// * Known bugs of other libraries this avoids: residual remainders computed as `w − c` instead
///   of `M·w − c` (filterpy); a point past the last cumulative weight (nav2); a multinomial that
///   scans the cumulative weights once per draw, O(M·N) (ROS amcl).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Scheme {
    /// Independent draws, as M sorted uniforms generated in O(M).
    Multinomial,
    /// One uniform per stratum of width 1/M.
    Stratified,
    /// One uniform offset for all strata (the book's low-variance sampler).
    Systematic,
    /// Deterministic copies of `⌊M·w̃_i⌋`, the rest stratified over the remainders.
    Residual,
}

impl Scheme {
    /// Every scheme, in a fixed order.
    pub const ALL: [Scheme; 4] = [
        Scheme::Multinomial,
        Scheme::Stratified,
        Scheme::Systematic,
        Scheme::Residual,
    ];

    /// The lower-case name used on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            Scheme::Multinomial => "multinomial",
            Scheme::Stratified => "stratified",
            Scheme::Systematic => "systematic",
            Scheme::Residual => "residual",
        }
    }
}

impl fmt::Display for Scheme {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown scheme name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseSchemeError {
    /// The rejected name.
    pub name: String,
}

impl fmt::Display for ParseSchemeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown resampling scheme {:?}; expected multinomial, stratified, systematic or residual",
            self.name
        )
    }
}

impl std::error::Error for ParseSchemeError {}

impl std::str::FromStr for Scheme {
    type Err = ParseSchemeError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scheme::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| ParseSchemeError { name: s.into() })
    }
}

/// Why a resample could not run. The ancestors are left unchanged.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ResampleError {
    /// The weights are empty or degenerate (see [`WeightError`]). From log-weights, the buffer
    /// has been reset to uniform weights.
    Weights(WeightError),
    /// The ancestors slice is empty: there is nothing to draw.
    NoOutputs,
    /// More inputs than `u32` ancestor indices can address.
    TooManyParticles {
        /// The number of inputs.
        len: usize,
    },
    /// A column given to [`Resampler::resample_gather`] does not hold one value per weight.
    ColumnLength {
        /// The column's position in the call.
        column: usize,
        /// Its length.
        len: usize,
        /// The number of weights.
        expected: usize,
    },
}

impl fmt::Display for ResampleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Weights(e) => e.fmt(f),
            Self::NoOutputs => write!(f, "ancestors: the output slice is empty (0 draws)"),
            Self::TooManyParticles { len } => write!(
                f,
                "weights: {len} particles, more than u32 ancestor indices address ({})",
                u64::from(u32::MAX) + 1
            ),
            Self::ColumnLength {
                column,
                len,
                expected,
            } => write!(
                f,
                "columns: column {column} holds {len} values, but there are {expected} weights"
            ),
        }
    }
}

// `Display` of `Weights` already shows the inner error, so there is no `source` (a chain
// printer would repeat it).
impl std::error::Error for ResampleError {}

impl From<WeightError> for ResampleError {
    fn from(e: WeightError) -> Self {
        Self::Weights(e)
    }
}

/// The residual scheme's floor guard (nimbleSMC's `1e-10`, `probrob.md` §5.4).
const FLOOR_GUARD: f64 = 1e-10;

/// A resampling scheme with its execution settings: the entry point of this crate.
///
/// # Algorithm
/// See [`Scheme`]. Each call draws **exactly one `u64`** (the key) from the caller's generator;
/// output chunk `k` draws its points from [`stream_rng`]`(key, 0, k)` (multinomial, stratified,
/// residual), and the systematic offset is `s = 1 − key·2⁻⁶⁴` rounded to 53 bits, in (0, 1].
/// Results depend only on the weights, the key and the chunk length, never on the thread
/// count or the `parallel` feature.
///
/// # Memory
/// [`resample`](Self::resample) works in the [`LogWeights`] buffer (converted in place to linear
/// weights, then reset to uniform: for the systematic scheme with as many outputs as inputs by
/// the merge itself, chunk by chunk) and writes `u32` ancestors; besides a few values per chunk,
/// kept in the `LogWeights`, it allocates nothing.
///
/// # Example
/// ```
/// use mcl_resample::{LogWeights, Resampler, Scheme};
/// use rand::SeedableRng;
/// use rand_xoshiro::Xoshiro256PlusPlus;
/// let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
/// let mut weights = LogWeights::from_log_weights(vec![0.0, f64::NEG_INFINITY, 3f64.ln()]);
/// let mut ancestors = vec![0u32; 4];
/// Resampler::new(Scheme::Systematic).resample(&mut weights, &mut ancestors, &mut rng)?;
/// // N·w̃ = (1, 0, 3): systematic counts are exactly these.
/// assert_eq!(ancestors, [0, 2, 2, 2]);
/// assert!(weights.is_normalized() && weights.len() == 4);
/// # Ok::<(), mcl_resample::ResampleError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Resampler {
    scheme: Scheme,
    exec: Execution,
}

impl Resampler {
    /// A resampler with the default [`Execution`].
    pub fn new(scheme: Scheme) -> Self {
        Self {
            scheme,
            exec: Execution::default(),
        }
    }

    /// Sets how the chunked passes run (the chunk length changes the bits of the results).
    pub fn with_execution(mut self, exec: Execution) -> Self {
        self.exec = exec;
        self
    }

    /// The scheme.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// The execution settings.
    pub fn execution(&self) -> Execution {
        self.exec
    }

    /// Resamples from log-weights: writes `ancestors.len()` ancestor indices and resets the
    /// weights to `ancestors.len()` uniform weights. Draws one `u64` from `rng`.
    ///
    /// The weights are normalised first unless [`LogWeights::is_normalized`]; the buffer is then
    /// converted in place to linear weights and used as the merge's input.
    ///
    /// # Errors
    /// [`ResampleError::Weights`] for empty or degenerate weights (the buffer is then reset to
    /// uniform and `rng` is not used), [`ResampleError::NoOutputs`] for an empty `ancestors`,
    /// [`ResampleError::TooManyParticles`] beyond 2³² weights.
    pub fn resample<R: Rng + ?Sized>(
        &self,
        weights: &mut LogWeights,
        ancestors: &mut [u32],
        rng: &mut R,
    ) -> Result<(), ResampleError> {
        check_sizes(weights.len(), ancestors.len())?;
        if !weights.is_normalized() {
            weights.normalize()?;
        }
        self.resample_keyed(weights, ancestors, rng.next_u64())
    }

    /// [`resample`](Self::resample) with the key given instead of drawn: the key is the call's
    /// only randomness (see the type's documentation).
    ///
    /// # Errors
    /// As [`resample`](Self::resample).
    pub fn resample_keyed(
        &self,
        weights: &mut LogWeights,
        ancestors: &mut [u32],
        key: u64,
    ) -> Result<(), ResampleError> {
        let outs = Outs {
            anc: ancestors,
            cols: [],
        };
        self.resample_outs(weights, outs, [], key, false)
    }

    /// Resamples and gathers in one pass: writes `ancestors.len()` ancestors, as
    /// [`resample`](Self::resample) does, and replaces each column by its values at the
    /// ancestors, as [`SoaGather::gather_columns`] does; the same ancestors and the same columns
    /// as the two calls, bit for bit. Draws one `u64` from `rng`.
    ///
    /// # Why
    /// The systematic merge knows, input by input, which outputs each input owns; writing the
    /// columns there reads each particle once, in order, and needs no second pass over the
    /// ancestors (`Cdf::merge_counts`), and the whole call has one parallel region for the
    /// merge instead of one per column. The other schemes merge first and then gather column
    /// by column, as [`SoaGather::gather_columns`] does (without its ancestor check: the
    /// merge's ancestors are in range).
    ///
    /// # Memory
    /// `gather` keeps one spare column per column here (allocated on the first call for a
    /// given particle count, reused after; the resampler's [`Execution`] runs the passes,
    /// `gather`'s own is not used); with `(x, y, θ)` a filter holds 60 bytes per
    /// particle in all (columns 24, spares 24, log-weight 8, ancestor 4).
    ///
    /// # Errors
    /// As [`resample`](Self::resample), and [`ResampleError::ColumnLength`] if a column does not
    /// hold one value per weight (then nothing has changed and `rng` is not used).
    pub fn resample_gather<R: Rng + ?Sized, const K: usize>(
        &self,
        weights: &mut LogWeights,
        ancestors: &mut [u32],
        gather: &mut SoaGather,
        columns: [&mut Vec<f64>; K],
        rng: &mut R,
    ) -> Result<(), ResampleError> {
        self.gather_with(weights, ancestors, gather, columns, rng, false)
            .map(|_| ())
    }

    /// Normalises the log-weights and resamples and gathers in one call: returns the
    /// [`Normalized`] that [`LogWeights::normalize`] returns (the same bits), writes the
    /// ancestors and gathers the columns as [`resample_gather`](Self::resample_gather) does.
    ///
    /// # Why
    /// A resample right after a normalisation needs the exponentials of the weights twice:
    /// once for the normaliser's sum, once for the merge. Here the normaliser's pass leaves
    /// `e_i = exp(ℓ_i − max ℓ)` in the buffer and the merge runs on those linear weights (as
    /// [`ancestors_from_weights`](Self::ancestors_from_weights) would), so each weight is
    /// exponentiated once and the normaliser's subtraction pass is skipped. For a filter that
    /// knows it will resample (policy "always", an every-k step), not for an ESS test, which
    /// needs the normalisation's ESS before deciding.
    ///
    /// # Values
    /// The ancestors are those of the linear weights `e_i`, not of `exp(ℓ_i − ln Σ)` as
    /// [`resample_gather`](Self::resample_gather) computes them: the same distribution, but
    /// the rounding of the cumulative sums differs, so an ancestor can differ where a
    /// uniform falls within round-off of a cumulative weight.
    ///
    /// # Errors
    /// As [`resample_gather`](Self::resample_gather); on a weight error the buffer is reset to
    /// uniform (as by [`LogWeights::normalize`]) and `rng` is not used.
    ///
    /// # Example
    /// ```
    /// use mcl_resample::{LogWeights, Resampler, Scheme, SoaGather};
    /// use rand::SeedableRng;
    /// use rand_xoshiro::Xoshiro256PlusPlus;
    /// let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    /// // Unnormalised log-weights with N·w̃ = (1, 0, 3) for N = 4 outputs.
    /// let mut weights =
    ///     LogWeights::from_log_weights(vec![2.0, f64::NEG_INFINITY, 2.0 + 3f64.ln()]);
    /// let mut x = vec![10.0, 20.0, 30.0];
    /// let mut ancestors = vec![0u32; 4];
    /// let norm = Resampler::new(Scheme::Systematic).normalize_resample_gather(
    ///     &mut weights,
    ///     &mut ancestors,
    ///     &mut SoaGather::new(),
    ///     [&mut x],
    ///     &mut rng,
    /// )?;
    /// assert_eq!(ancestors, [0, 2, 2, 2]);
    /// assert_eq!(x, [10.0, 30.0, 30.0, 30.0]);
    /// // (1 + 3)² / (1 + 9), up to the rounding of the exponentials and sums (a few ulp).
    /// assert!((norm.ess - 1.6).abs() < 1e-12);
    /// assert!(weights.is_normalized() && weights.len() == 4);
    /// # Ok::<(), mcl_resample::ResampleError>(())
    /// ```
    pub fn normalize_resample_gather<R: Rng + ?Sized, const K: usize>(
        &self,
        weights: &mut LogWeights,
        ancestors: &mut [u32],
        gather: &mut SoaGather,
        columns: [&mut Vec<f64>; K],
        rng: &mut R,
    ) -> Result<Normalized, ResampleError> {
        self.gather_with(weights, ancestors, gather, columns, rng, true)
            .map(|n| n.expect("normalised on the linear path"))
    }

    /// The body of [`resample_gather`](Self::resample_gather) (normalising first unless the
    /// weights are) and, with `linear`, of
    /// [`normalize_resample_gather`](Self::normalize_resample_gather) (always normalising, to
    /// linear weights; returns the normalisation).
    fn gather_with<R: Rng + ?Sized, const K: usize>(
        &self,
        weights: &mut LogWeights,
        ancestors: &mut [u32],
        gather: &mut SoaGather,
        columns: [&mut Vec<f64>; K],
        rng: &mut R,
        linear: bool,
    ) -> Result<Option<Normalized>, ResampleError> {
        check_sizes(weights.len(), ancestors.len())?;
        if let Some((column, c)) = columns
            .iter()
            .enumerate()
            .find(|(_, c)| c.len() != weights.len())
        {
            return Err(ResampleError::ColumnLength {
                column,
                len: c.len(),
                expected: weights.len(),
            });
        }
        let normalized = if linear {
            Some(weights.normalize_linear()?)
        } else {
            if !weights.is_normalized() {
                weights.normalize()?;
            }
            None
        };
        let key = rng.next_u64();
        let n_out = ancestors.len();
        let mut spares = gather.take_spares::<K>(n_out);
        {
            let src: [&[f64]; K] = std::array::from_fn(|j| columns[j].as_slice());
            let mut it = spares.iter_mut();
            let cols: [&mut [f64]; K] =
                std::array::from_fn(|_| it.next().expect("K spares").as_mut_slice());
            let outs = Outs {
                anc: ancestors,
                cols,
            };
            if let Err(e) = self.resample_outs(weights, outs, src, key, linear) {
                gather.return_spares(spares);
                return Err(e);
            }
        }
        for (column, spare) in columns.into_iter().zip(spares.iter_mut()) {
            std::mem::swap(column, spare);
        }
        gather.return_spares(spares);
        Ok(normalized)
    }

    /// [`resample_keyed`](Self::resample_keyed) writing `outs` (ancestors and the columns `src`
    /// gathered by them). With `linear` the buffer holds [`LogWeights::normalize_linear`]'s
    /// linear weights, which are used as they are.
    fn resample_outs<const K: usize>(
        &self,
        weights: &mut LogWeights,
        outs: Outs<'_, K>,
        src: [&[f64]; K],
        key: u64,
        linear: bool,
    ) -> Result<(), ResampleError> {
        let n = weights.len();
        let n_out = outs.anc.len();
        check_sizes(n, n_out)?;
        if !linear && !weights.is_normalized() {
            weights.normalize()?;
        }
        let exec = self.exec;
        let par = exec.parallel_for(n.max(n_out));
        let single = weights.precision() == mcl_math::Precision::Single;
        {
            let (buf, scratch) = weights.parts_mut();
            // Normalised log-weights are ≤ 0 up to round-off, so exp cannot overflow, and the
            // largest is ≥ −ln N, so the total cannot underflow. `mcl_math::exp` (1 ulp, the
            // same bits on every vector level) by `exp_in_place` (its scale one `vscalefpd` on
            // AVX-512F), then the chunk's total while the chunk is in cache; 1.3 against 4.0 ns
            // per element for libm in the math bench (`exp/mcl` vs `exp/std`); with single
            // precision `mcl_math::exp_single` (`LogWeights::with_precision`).
            let mut totals = std::mem::take(&mut scratch.totals);
            totals.clear();
            totals.resize(exec.chunks(n), Totals::default());
            let b = exec.chunk_len();
            let group = totals_group(totals.len());
            let prefix = self.scheme == Scheme::Systematic;
            // Linear weights (largest 1, total ≥ 1) are summed as they are.
            map_chunk_groups_mut(&exec, par, group, buf, &mut totals, |start, data, out| {
                if !linear {
                    if single {
                        crate::weights::exp_single_in_place(data);
                    } else {
                        mcl_math::exp_in_place(data);
                    }
                }
                // Each chunk's total in index order from 0, as the merge's running sum adds it
                // up; a full group's chunks at once (several add chains in flight). For the
                // systematic merge, each weight is replaced by its chunk's running sum on the
                // way (the same additions), so the merge reads the sums instead of adding up
                // again: no add chain through its loop.
                if prefix {
                    group_sums::<true>(data, out, b, start);
                } else {
                    group_sums::<false>(data, out, b, start);
                }
            });
            scratch.totals = totals;
            if prefix {
                // The merge reads the running sums, never the weight function; with as many
                // outputs as inputs it leaves the uniform log-weight `−ln n` behind, the value
                // `reset_uniform(n)` writes, chunk by chunk while each is in cache (a pass of
                // its own was 9 % of this call at 1e6 on two threads: crates/resample/NOTES.md,
                // eleventh session).
                let refill = (n_out == n).then(|| uniform_log_weight(n));
                let sums = RunningSums { sums: buf, refill };
                let no_weights = |_: usize| -> f64 { unreachable!("the merge reads the sums") };
                self.run(&no_weights, n, par, scratch, outs, src, key, Some(sums));
                if refill.is_some() {
                    weights.mark_uniform();
                    return Ok(());
                }
            } else {
                let buf: &[f64] = buf;
                self.run(&|i| buf[i], n, par, scratch, outs, src, key, None);
            }
        }
        weights.reset_uniform(n_out);
        Ok(())
    }

    /// Resamples from linear weights (non-negative, finite, any positive total): writes
    /// `ancestors.len()` ancestor indices. Draws one `u64` from `rng`.
    ///
    /// The weights are only read. This path allocates a few values per chunk; the filter's hot
    /// path is [`resample`](Self::resample).
    ///
    /// # Errors
    /// [`ResampleError::Weights`] with [`WeightError::Empty`], [`WeightError::NotANumber`],
    /// [`WeightError::PositiveInfinity`], [`WeightError::Negative`] or [`WeightError::AllZero`]
    /// (in that order of precedence; `rng` is then not used), [`ResampleError::NoOutputs`],
    /// [`ResampleError::TooManyParticles`].
    pub fn ancestors_from_weights<R: Rng + ?Sized>(
        &self,
        weights: &[f64],
        ancestors: &mut [u32],
        rng: &mut R,
    ) -> Result<(), ResampleError> {
        let scale = self.check_linear(weights, ancestors.len())?;
        self.linear_keyed(weights, scale, ancestors, rng.next_u64());
        Ok(())
    }

    /// [`ancestors_from_weights`](Self::ancestors_from_weights) with the key given instead of
    /// drawn. For the systematic scheme the key sets the offset: key 0 gives `s = 1` (the book's
    /// `r = 1/M`), key `u64::MAX` gives `s = 2⁻⁵³`, the smallest.
    ///
    /// # Errors
    /// As [`ancestors_from_weights`](Self::ancestors_from_weights).
    pub fn ancestors_from_weights_keyed(
        &self,
        weights: &[f64],
        ancestors: &mut [u32],
        key: u64,
    ) -> Result<(), ResampleError> {
        let scale = self.check_linear(weights, ancestors.len())?;
        self.linear_keyed(weights, scale, ancestors, key);
        Ok(())
    }

    /// Validates linear weights; returns a power-of-two scale that puts the largest weight in
    /// [0.5, 1) (exact for normal numbers), so the total can neither overflow nor underflow.
    fn check_linear(&self, weights: &[f64], n_out: usize) -> Result<f64, ResampleError> {
        let n = weights.len();
        check_sizes(n, n_out)?;
        let exec = self.exec;
        let par = exec.parallel_for(n.max(n_out));
        let mut checks = vec![LinearCheck::default(); exec.chunks(n)];
        map_chunks(&exec, par, n, &mut checks, |_, r| {
            let mut c = LinearCheck::default();
            for i in r {
                let x = weights[i];
                if x.is_nan() {
                    c.nan.note(i);
                } else if x == f64::INFINITY {
                    c.pos_inf.note(i);
                } else if x < 0.0 {
                    if c.neg.count == 0 {
                        c.neg_value = x;
                    }
                    c.neg.note(i);
                } else if x > c.max {
                    c.max = x;
                }
            }
            c
        });
        let t = checks
            .into_iter()
            .fold(LinearCheck::default(), |a, b| LinearCheck {
                max: a.max.max(b.max),
                nan: a.nan.then(b.nan),
                pos_inf: a.pos_inf.then(b.pos_inf),
                neg_value: if a.neg.count > 0 {
                    a.neg_value
                } else {
                    b.neg_value
                },
                neg: a.neg.then(b.neg),
            });
        let err = if t.nan.count > 0 {
            WeightError::NotANumber {
                count: t.nan.count,
                first: t.nan.first,
            }
        } else if t.pos_inf.count > 0 {
            WeightError::PositiveInfinity {
                count: t.pos_inf.count,
                first: t.pos_inf.first,
            }
        } else if t.neg.count > 0 {
            WeightError::Negative {
                count: t.neg.count,
                first: t.neg.first,
                value: t.neg_value,
            }
        } else if t.max <= 0.0 {
            WeightError::AllZero { len: n }
        } else {
            // k = −⌊log2 max⌋ − 1 puts max·2^k in [0.5, 1) (log2 may be off by one at a power of
            // two, which only moves it to [0.25, 2)); clamped so that 2^k is a normal number.
            let k = (-t.max.log2().floor() - 1.0).clamp(-1000.0, 1000.0) as i32;
            return Ok(f64::from_bits(((k + 1023) as u64) << 52));
        };
        Err(err.into())
    }

    fn linear_keyed(&self, weights: &[f64], scale: f64, ancestors: &mut [u32], key: u64) {
        let n = weights.len();
        let exec = self.exec;
        let par = exec.parallel_for(n.max(ancestors.len()));
        let mut scratch = Scratch::default();
        let w = |i: usize| weights[i] * scale;
        totals_of(&exec, par, n, &w, &mut scratch.totals);
        let outs = Outs {
            anc: ancestors,
            cols: [],
        };
        self.run(&w, n, par, &mut scratch, outs, [], key, None);
    }

    /// The scheme's merge, given the per-chunk totals of `w` in `scratch.totals`: the ancestors
    /// into `outs.anc`, and the columns `src` gathered by them into `outs.cols`.
    #[allow(clippy::too_many_arguments)]
    fn run<W, const K: usize>(
        &self,
        w: &W,
        n: usize,
        par: bool,
        scratch: &mut Scratch,
        outs: Outs<'_, K>,
        src: [&[f64]; K],
        key: u64,
        prefix_sums: Option<RunningSums<'_>>,
    ) where
        W: Fn(usize) -> f64 + Sync,
    {
        let exec = self.exec;
        let b = exec.chunk_len();
        let n_out = outs.anc.len();
        if self.scheme != Scheme::Systematic && K > 0 {
            // Merge, then gather column by column.
            let Outs { anc, cols } = outs;
            let none = Outs {
                anc: &mut *anc,
                cols: [],
            };
            self.run(w, n, par, scratch, none, [], key, prefix_sums);
            for (col, s) in cols.into_iter().zip(src) {
                gather_into(&exec, par, anc, s, col);
            }
            return;
        }
        let Outs {
            anc: ancestors,
            cols,
        } = outs;
        let Some(last) = prefix(scratch.totals.iter().copied(), &mut scratch.off_w) else {
            // Unreachable: both entry points reject an all-zero weight vector.
            debug_assert!(false, "run() on weights without a positive entry");
            return;
        };
        let cdf = Cdf {
            w,
            n,
            chunk_len: b,
            offsets: &scratch.off_w,
            last_positive: last,
        };
        let total = cdf.total();
        match self.scheme {
            Scheme::Systematic => {
                // s ∈ (0, 1]: the book's offset r = s/M is drawn from (0, 1/M] (§5.1).
                let s = 1.0 - unit_f64(key);
                let per_weight = n_out as f64 / total;
                let rule = SystematicRule { per_weight, s };
                let outs = Outs {
                    anc: ancestors,
                    cols,
                };
                let bounds = &mut scratch.bounds;
                cdf.merge_counts(&exec, par, rule, bounds, src, outs, prefix_sums);
            }
            Scheme::Stratified => stratified(&exec, par, &cdf, total, ancestors, key),
            Scheme::Multinomial => {
                let nco = exec.chunks(n_out);
                // Pass over output chunks: each chunk's sum of Exp(1) spacings (the last chunk
                // draws one more, the (M+1)-th), prefix-summed in chunk order.
                let sums = &mut scratch.out_totals;
                sums.clear();
                sums.resize(nco, 0.0);
                map_chunks(&exec, par, n_out, sums, |k, r| {
                    let mut rng = stream_rng(key, 0, k as u64);
                    let extra = usize::from(k + 1 == nco);
                    let mut acc = 0.0;
                    for _ in 0..r.len() + extra {
                        acc += exp1(&mut rng);
                    }
                    acc
                });
                let off = &mut scratch.off_out;
                off.clear();
                off.push(0.0);
                let mut acc = 0.0;
                for &t in sums.iter() {
                    acc += t;
                    off.push(acc);
                }
                let to_weight = total / acc;
                let off = &scratch.off_out;
                for_each_chunk_mut(&exec, par, ancestors, |k, _, out| {
                    let mut rng = stream_rng(key, 0, k as u64);
                    let mut cur = cdf.cursor::<false>();
                    let mut acc = 0.0;
                    for a in out.iter_mut() {
                        acc += exp1(&mut rng);
                        *a = cur.seek((off[k] + acc) * to_weight) as u32;
                    }
                });
            }
            Scheme::Residual => {
                let to_copies = n_out as f64 / total;
                // Truncation is the floor here (the argument is ≥ 0 and about M at most) and, unlike
                // `f64::floor` on baseline x86-64, not a libm call.
                let floor_of = |i: usize| (w(i) * to_copies + FLOOR_GUARD) as i64 as f64;
                let remainder_of = |i: usize| (w(i) * to_copies - floor_of(i)).max(0.0);
                let res = &mut scratch.residual;
                res.clear();
                res.resize(exec.chunks(n), ResidualTotals::default());
                map_chunks(&exec, par, n, res, |_, r| ResidualTotals {
                    floors: chunk_totals(&floor_of, r.clone()),
                    remainders: chunk_totals(&remainder_of, r),
                });
                let last_floor = prefix(res.iter().map(|t| t.floors), &mut scratch.off_a);
                let last_rem = prefix(res.iter().map(|t| t.remainders), &mut scratch.off_b);
                // Integer-valued sums of at most 2³² terms below 2⁵³: exact.
                let copies = (scratch.off_a[scratch.off_a.len() - 1] as usize).min(n_out);
                let (det, rest) = ancestors.split_at_mut(copies);
                if let Some(last_floor) = last_floor {
                    let floors = Cdf {
                        w: floor_of,
                        n,
                        chunk_len: b,
                        offsets: &scratch.off_a,
                        last_positive: last_floor,
                    };
                    // Copy m goes to the first input with F_i > m (F: the cumulative copy
                    // counts, exact integers): the count form of the strict rule with the
                    // points 0, 1, …, branch-free like the systematic merge.
                    let outs = Outs { anc: det, cols: [] };
                    let bounds = &mut scratch.bounds;
                    floors.merge_counts(&exec, par, IntegerPoints, bounds, [], outs, None);
                }
                if rest.is_empty() {
                    return;
                }
                match last_rem {
                    Some(last_rem) => {
                        let rems = Cdf {
                            w: remainder_of,
                            n,
                            chunk_len: b,
                            offsets: &scratch.off_b,
                            last_positive: last_rem,
                        };
                        let t = rems.total();
                        stratified(&exec, par, &rems, t, rest, key);
                    }
                    // No remainder mass left for R > 0 draws: possible only through round-off
                    // at the 1e-10 guard; draw them from the weights themselves.
                    None => stratified(&exec, par, &cdf, total, rest, key),
                }
            }
        }
    }
}

/// Stratified points `(m + U_m)/M·T` over the outputs, with `U_m` from output chunk `k`'s stream.
fn stratified<W>(
    exec: &Execution,
    par: bool,
    cdf: &Cdf<'_, W>,
    total: f64,
    out: &mut [u32],
    key: u64,
) where
    W: Fn(usize) -> f64 + Sync,
{
    let step = total / out.len() as f64;
    for_each_chunk_mut(exec, par, out, |k, m0, out| {
        let mut rng = stream_rng(key, 0, k as u64);
        let mut cur = cdf.cursor::<false>();
        for (j, a) in out.iter_mut().enumerate() {
            let u = unit_f64(rng.next_u64());
            *a = cur.seek(stratum_point((m0 + j) as f64, u) * step) as u32;
        }
    });
}

/// `m + u` for `u ∈ [0, 1)`, kept below `m + 1` when round-off would reach it (for `m ≥ 2⁵²·(1 − u)`
/// the sum rounds up), so that the point stays in its stratum [m, m + 1) and the strict rule
/// cannot pick an input whose interval ends exactly at the stratum's end.
#[inline]
fn stratum_point(m: f64, u: f64) -> f64 {
    let x = m + u;
    let end = m + 1.0;
    if x < end {
        x
    } else {
        f64::from_bits(end.to_bits() - 1)
    }
}

/// The number of systematic points `m + s ≤ x` (`m = 0, 1, …`; `s ∈ (0, 1]`), for
/// `x = C·M/T` a cumulative weight in units of the point spacing.
///
/// `m + s ≤ x ⇔ m ≤ ⌊x⌋ − 1 + [frac(x) ≥ s]`, so the count is `⌊x⌋ + [frac(x) ≥ s]`, with
/// `frac(x) = x − ⌊x⌋` exact in floating point. Evaluating `(m + s)·T/M` instead would round
/// `m + s` to `m` for a tiny `s` and break the (0, 1/M] offset rule (`probrob.md` §5.1: with
/// `w̃ = [0, .5, .5]`, `M = 4`, `s = 2⁻⁵³` that gives counts [0, 3, 1]).
#[inline(always)]
pub(crate) fn systematic_count(x: f64, s: f64) -> usize {
    // x ≥ 0, so truncation is the floor; through i64 it is one instruction each way on
    // baseline x86-64 (`f64::floor` is a libm call there, and u64 conversions are branchy).
    // x < 2⁶³ since it is at most about M.
    debug_assert!((0.0..9.2e18).contains(&x), "systematic count of {x}");
    // SAFETY: x is finite and in [0, 2⁶³): a cumulative weight times M / total, so at most about
    // M ≤ 2³² (the callers' invariant: finite non-negative weights with a positive total). The
    // unchecked conversion is one `cvttsd2si`; `as` would add the saturation's compares.
    let k: i64 = unsafe { x.to_int_unchecked() };
    (k + i64::from(x - k as f64 >= s)) as usize
}

/// [`systematic_count`] in 32 bits, for `x < 2³¹`: the same count, by the same exact
/// operations (the truncation of `x` to an integer and `x − ⌊x⌋`), in a form that vectorises
/// (`vcvttpd2dq` and back; x86-64 has no vector conversion of `f64` to 64-bit integers before
/// AVX-512). [`crate::core::CountPath::Blocked`]'s counts.
#[inline(always)]
pub(crate) fn systematic_count32(x: f64, s: f64) -> u32 {
    debug_assert!(
        (0.0..2_147_483_648.0).contains(&x),
        "systematic count of {x}"
    );
    // SAFETY: x is finite and in [0, 2³¹): the caller's invariant (at most about M ≤ 2³⁰
    // outputs, `MAX_VECTOR_OUTPUTS`).
    let k: i32 = unsafe { x.to_int_unchecked() };
    // 0 ≤ k < 2³¹, so k + 1 fits a u32.
    k as u32 + u32::from(x - f64::from(k) >= s)
}

/// An Exp(1) variate `−ln(1 − U)`, `U ∈ [0, 1)`.
#[inline]
fn exp1<R: Rng>(rng: &mut R) -> f64 {
    -(1.0 - unit_f64(rng.next_u64())).ln()
}

fn check_sizes(n: usize, n_out: usize) -> Result<(), ResampleError> {
    if n == 0 {
        return Err(WeightError::Empty.into());
    }
    if n_out == 0 {
        return Err(ResampleError::NoOutputs);
    }
    if (n as u64) > u64::from(u32::MAX) + 1 {
        return Err(ResampleError::TooManyParticles { len: n });
    }
    Ok(())
}

/// Per-chunk validation of linear weights.
#[derive(Clone, Copy, Debug, Default)]
struct LinearCheck {
    max: f64,
    nan: Bad,
    pos_inf: Bad,
    neg: Bad,
    neg_value: f64,
}

/// The offspring count of each of `n` inputs: `counts[i] = #{m : ancestors[m] = i}`.
///
/// # Errors
/// [`AncestorError`] if an ancestor is `≥ n`.
///
/// # Panics
/// As `vec![0; n]`: if `n` counts exceed `isize::MAX` bytes (and the process aborts if the
/// allocator cannot provide them).
///
/// # Example
/// ```
/// assert_eq!(mcl_resample::offspring_counts(&[0, 2, 2], 4)?, vec![1, 0, 2, 0]);
/// # Ok::<(), mcl_resample::AncestorError>(())
/// ```
pub fn offspring_counts(ancestors: &[u32], n: usize) -> Result<Vec<u32>, AncestorError> {
    let mut counts = vec![0u32; n];
    for (position, &a) in ancestors.iter().enumerate() {
        match counts.get_mut(a as usize) {
            Some(c) => *c += 1,
            None => {
                return Err(AncestorError {
                    position,
                    ancestor: a,
                    len: n,
                });
            }
        }
    }
    Ok(counts)
}

/// An ancestor index out of range of the particle set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AncestorError {
    /// Position in the ancestors slice.
    pub position: usize,
    /// The ancestor index found there.
    pub ancestor: u32,
    /// The number of particles it should index.
    pub len: usize,
}

impl fmt::Display for AncestorError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "ancestors[{}] = {} is out of range for {} particles",
            self.position, self.ancestor, self.len
        )
    }
}

impl std::error::Error for AncestorError {}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn counts(scheme: Scheme, w: &[f64], m: usize, key: u64) -> Vec<u32> {
        let mut a = vec![0; m];
        Resampler::new(scheme)
            .ancestors_from_weights_keyed(w, &mut a, key)
            .unwrap();
        offspring_counts(&a, w.len()).unwrap()
    }

    /// The 32-bit count is the 64-bit one wherever it is used (x < 2³¹): at integers and
    /// next to them (where the truncation and the offset's comparison decide), at x − ⌊x⌋ = s
    /// exactly, and at random x and s. A count that truncated through `f32`, or compared with
    /// `>`, fails at the hand-picked points.
    #[test]
    fn systematic_count32_is_systematic_count() {
        use rand::RngExt;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(32);
        let mut xs = vec![0.0, 0.25, 0.5, 1.0, 7.75, 16_777_219.0, 2_147_483_647.0];
        for k in [
            1.0f64,
            2.0,
            1e6,
            16_777_216.0,
            1_073_741_824.0,
            2_147_483_647.0,
        ] {
            xs.extend([k.next_down(), k, k.next_up()]);
        }
        let ss = [f64::EPSILON / 2.0, 0.25, 0.5, 0.75, 1.0, 1.0f64.next_down()];
        for &x in &xs {
            for &s in &ss {
                assert_eq!(
                    systematic_count32(x, s) as usize,
                    systematic_count(x, s),
                    "x {x}, s {s}"
                );
            }
        }
        for _ in 0..100_000 {
            let x = rng.random::<f64>() * 2_147_483_647.0 * rng.random::<f64>();
            let s = 1.0 - rng.random::<f64>();
            assert_eq!(systematic_count32(x, s) as usize, systematic_count(x, s));
        }
        // The hand cases: 7.75 with s = 0.75 counts 8 (frac = s), with s just above, 7.
        assert_eq!(systematic_count32(7.75, 0.75), 8);
        assert_eq!(systematic_count32(7.75, 0.75f64.next_up()), 7);
    }

    #[test]
    fn systematic_offset_endpoints_by_hand() {
        // probrob.md §5.1: w̃ = [0, .5, .5], M = 4. With r = 0 a strict test would give
        // [1, 2, 1]; with r ∈ (0, 1/M] the counts are [0, 2, 2] at both ends.
        for key in [0, u64::MAX, 1 << 63] {
            assert_eq!(
                counts(Scheme::Systematic, &[0.0, 0.5, 0.5], 4, key),
                [0, 2, 2]
            );
        }
    }

    #[test]
    fn residual_copies_then_remainders() {
        // M·w̃ = (2.5, 0, 1.25, 0.25): copies (2, 0, 1, 0), R = 1 drawn from (.5, 0, .25, .25).
        let w = [2.5, 0.0, 1.25, 0.25];
        for key in 0..50u64 {
            let mut a = vec![0; 4];
            Resampler::new(Scheme::Residual)
                .ancestors_from_weights_keyed(&w, &mut a, key.wrapping_mul(0x9e37_79b9_7f4a_7c15))
                .unwrap();
            assert_eq!(
                &a[..3],
                &[0, 0, 2],
                "deterministic copies first, in index order"
            );
            assert!(a[3] != 1, "zero weight drawn");
        }
    }

    #[test]
    fn schemes_parse_and_print() {
        for s in Scheme::ALL {
            assert_eq!(s.name().parse::<Scheme>(), Ok(s));
            assert_eq!(s.to_string(), s.name());
        }
        let e = "lowvar".parse::<Scheme>().unwrap_err();
        assert!(e.to_string().contains("\"lowvar\""));
    }

    #[test]
    fn errors_name_the_problem() {
        let r = Resampler::new(Scheme::Stratified);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(0);
        let mut a = [0u32; 3];
        let e = r
            .ancestors_from_weights(&[1.0, -2.0, f64::NEG_INFINITY], &mut a, &mut rng)
            .unwrap_err();
        assert_eq!(
            e,
            ResampleError::Weights(WeightError::Negative {
                count: 2,
                first: 1,
                value: -2.0
            })
        );
        assert!(e.to_string().contains("index 1") && e.to_string().contains("-2"));
        let e = r
            .ancestors_from_weights(&[0.0, 0.0], &mut a, &mut rng)
            .unwrap_err();
        assert_eq!(e, ResampleError::Weights(WeightError::AllZero { len: 2 }));
        let e = r
            .ancestors_from_weights(&[1.0, f64::NAN, f64::INFINITY], &mut a, &mut rng)
            .unwrap_err();
        assert_eq!(
            e,
            ResampleError::Weights(WeightError::NotANumber { count: 1, first: 1 })
        );
        assert_eq!(
            r.ancestors_from_weights(&[], &mut a, &mut rng),
            Err(ResampleError::Weights(WeightError::Empty))
        );
        assert_eq!(
            r.ancestors_from_weights(&[1.0], &mut [], &mut rng),
            Err(ResampleError::NoOutputs)
        );
        assert_eq!(
            offspring_counts(&[0, 5], 3),
            Err(AncestorError {
                position: 1,
                ancestor: 5,
                len: 3
            })
        );
    }

    #[test]
    fn scale_handles_tiny_and_huge_weights() {
        // The last pair sums past f64::MAX unless scaled first.
        for w in [
            [1e-310, 3e-310],
            [1e300, 3e300],
            [f64::MAX / 4.0, f64::MAX / 4.0 * 3.0],
        ] {
            for s in Scheme::ALL {
                let c = counts(s, &w, 4, 12345);
                assert_eq!(c.iter().sum::<u32>(), 4);
                if s == Scheme::Systematic || s == Scheme::Residual {
                    // 4·w̃ = (1, 3) up to the subnormal rounding of 1e-310 (relative 1e-14).
                    assert_eq!(c, [1, 3], "{s} {w:?}");
                }
            }
        }
        // Equal weights: one per stratum for every scheme but multinomial.
        for s in [Scheme::Stratified, Scheme::Systematic, Scheme::Residual] {
            assert_eq!(counts(s, &[0.9 * f64::MAX; 4], 4, 7), [1, 1, 1, 1], "{s}");
        }
    }

    #[test]
    fn one_u64_per_call() {
        let w = [0.3, 0.7];
        let mut a = [0u32; 5];
        for s in Scheme::ALL {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
            Resampler::new(s)
                .ancestors_from_weights(&w, &mut a, &mut rng)
                .unwrap();
            let mut reference = Xoshiro256PlusPlus::seed_from_u64(9);
            reference.next_u64();
            assert_eq!(rng.next_u64(), reference.next_u64(), "{s}");
        }
    }
}
