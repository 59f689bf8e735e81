//! The one inverse-CDF merge core under all four schemes.
//!
//! A weight function `w(i) ≥ 0` over `n` inputs is cut into chunks of the execution's chunk
//! length. Pass 1 computes each chunk's total (in parallel); the chunk start offsets are the
//! prefix sums of the totals, taken in chunk order. The cumulative weight of input `i` in chunk
//! `c` is then always computed the same way,
//!
//! ```text
//! C_i = offset_c + (((0 + w(start_c)) + w(start_c + 1)) + … + w(i))
//! ```
//!
//! so that `C` at the last input of chunk `c` is bit for bit `offset_{c+1}`, `C` is
//! non-decreasing, and a zero weight gives `C_i = C_{i−1}` exactly. Nothing but the per-chunk
//! offsets is stored: the weights are read, never overwritten, and the cumulative sums are fused
//! into the merge.
//!
//! Outputs are cut into chunks too; each output chunk draws its points (non-decreasing within the
//! chunk) from its own stream and walks a [`Cursor`]: it finds its first input by a binary
//! search over the chunk end offsets, then merges linearly. Points are in units of the total
//! weight. Two selection rules (`probrob.md` §5.6):
//! * strict (`INCLUSIVE = false`), for points `p ∈ [0, T)`: the first `i` with `C_i > p`;
//! * inclusive (`INCLUSIVE = true`), for the systematic points `p ∈ (0, T]`: the first `i` with
//!   `C_i ≥ p` (Table 4.4's `while U > c`).
//!
//! Either way a zero-width interval is never hit. Round-off can put a point at or past the
//! last cumulative weight; the cursor is clamped at the last input with a positive weight, so it
//! never selects past the end nor a trailing zero-weight input.

use std::ops::Range;

use crate::exec::{Execution, map_chunks};
use crate::weights::Scan;

/// The systematic scheme's [`CountRule`]: the number of points `m + s ≤ c·per_weight`
/// (`m = 0, 1, …`), with `per_weight = M/T` (outputs over the total weight) and `s ∈ (0, 1]`
/// the offset. The one rule the vector merge knows.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SystematicRule {
    pub(crate) per_weight: f64,
    pub(crate) s: f64,
}

/// A closed-form count of the points `≤ c`, non-decreasing in `c`, for [`Cdf::merge_counts`].
pub(crate) trait CountRule: Copy + Sync {
    /// The number of points `≤ c`.
    fn count(self, c: f64) -> usize;

    /// The rule as a [`SystematicRule`], if it is one: the vector merge's counts.
    fn systematic(self) -> Option<SystematicRule> {
        None
    }
}

impl CountRule for SystematicRule {
    #[inline(always)]
    fn count(self, c: f64) -> usize {
        crate::scheme::systematic_count(c * self.per_weight, self.s)
    }

    fn systematic(self) -> Option<SystematicRule> {
        Some(self)
    }
}

/// The points 0, 1, 2, …: `⌊c⌋` of them are `≤ c` for `c ≥ 0` (the residual scheme's
/// deterministic copies, whose cumulative counts are exact integers).
#[derive(Clone, Copy, Debug)]
pub(crate) struct IntegerPoints;

impl CountRule for IntegerPoints {
    #[inline(always)]
    fn count(self, c: f64) -> usize {
        c as usize
    }
}

/// How [`Cdf::merge_counts`] computes a systematic rule's counts when the running sums are
/// stored.
#[derive(Clone, Copy, Debug)]
pub(crate) enum CountPath {
    /// The AVX-512 kernel (`merge512.rs`): counts and runs both in vectors.
    Avx512(SystematicRule),
    /// Every other CPU: the counts of a block of [`COUNT_BLOCK`] inputs in one loop that
    /// vectorises (32-bit counts, [`crate::scheme::systematic_count32`]: the same counts),
    /// then the block's runs by the one-loop merge's stores. Why: in the one-loop merge each
    /// input's count is a chain of about nine dependent instructions (two conversions, the
    /// floor's correction, the clamp) ahead of the stores that need it; split, the fused
    /// systematic call took 0.84–0.94× the time at N = 1e3 and 1e5 on the AVX2 VM
    /// (`NOTES.md`, thirteenth session).
    Blocked(SystematicRule),
}

/// Inputs per block of [`CountPath::Blocked`] (1 KiB of counts on the stack).
const COUNT_BLOCK: usize = 256;

/// The most outputs the vector merge handles: every count `x ≤ M·(1 + nε)` then truncates
/// exactly to a 32-bit integer (`vcvttpd2dq`), and output positions fit 32-bit lanes.
pub(crate) const MAX_VECTOR_OUTPUTS: usize = 1 << 30;

/// Reusable per-chunk scratch space: a few values per chunk of particles, kept by
/// [`crate::LogWeights`] so that a resample allocates nothing after the first.
#[derive(Clone, Debug, Default)]
pub(crate) struct Scratch {
    pub(crate) scan: Vec<Scan>,
    pub(crate) pairs: Vec<(f64, f64)>,
    pub(crate) totals: Vec<Totals>,
    pub(crate) residual: Vec<ResidualTotals>,
    pub(crate) off_w: Vec<f64>,
    pub(crate) off_a: Vec<f64>,
    pub(crate) off_b: Vec<f64>,
    pub(crate) out_totals: Vec<f64>,
    pub(crate) off_out: Vec<f64>,
    pub(crate) bounds: Vec<usize>,
}

/// A chunk's total weight and its last input with a positive weight.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Totals {
    pub(crate) total: f64,
    pub(crate) last_positive: Option<usize>,
}

/// A chunk's totals of the residual scheme's two weight functions (floors and remainders).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ResidualTotals {
    pub(crate) floors: Totals,
    pub(crate) remainders: Totals,
}

/// The total of `w` over `range`, summed from 0 in index order, and the last positive index.
#[inline]
pub(crate) fn chunk_totals(w: &impl Fn(usize) -> f64, range: Range<usize>) -> Totals {
    let mut t = Totals::default();
    for i in range {
        let x = w(i);
        t.total += x;
        if x > 0.0 {
            t.last_positive = Some(i);
        }
    }
    t
}

/// [`chunk_totals`] of `G` consecutive chunks of length `b` (`data.len() = G·b`, the first
/// at index `start`), in one loop: the same additions in the same order per chunk, so the same
/// bits, but `G` independent add chains, where one chain is bound by the add's latency.
///
/// With `PREFIX` each weight is also overwritten with its chunk's running sum up to and
/// including it (`data[i] = w_start + … + w_i`, from 0 in index order: the very additions of
/// the total and of [`Cdf::merge_counts`]'s running sum, so the same bits), for a merge that
/// reads the sums instead of adding them up again ([`RunningSums`]); without, `data` is
/// only read.
pub(crate) fn chunk_sums_n<const G: usize, const PREFIX: bool>(
    data: &mut [f64],
    b: usize,
    start: usize,
) -> [Totals; G] {
    let chunks: [&mut [f64]; G] = {
        let mut rest = &mut data[..G * b];
        std::array::from_fn(|_| {
            let (head, tail) = std::mem::take(&mut rest).split_at_mut(b);
            rest = tail;
            head
        })
    };
    let mut t = [0.0; G];
    let mut last = [usize::MAX; G];
    for j in 0..b {
        for l in 0..G {
            let x = chunks[l][j];
            t[l] += x;
            if PREFIX {
                chunks[l][j] = t[l];
            }
            if x > 0.0 {
                last[l] = j;
            }
        }
    }
    std::array::from_fn(|l| Totals {
        total: t[l],
        last_positive: (last[l] != usize::MAX).then(|| start + l * b + last[l]),
    })
}

/// Per-chunk totals of a task's chunks of length `b` (the last one may be shorter), `out[k]`
/// for the chunk at `start + k·b`: four or two chunks per loop when the task is a full group
/// of them ([`chunk_sums_n`]), one at a time otherwise; with `PREFIX` the running sums stored
/// as well.
pub(crate) fn group_sums<const PREFIX: bool>(
    data: &mut [f64],
    out: &mut [Totals],
    b: usize,
    start: usize,
) {
    let full = data.len() == out.len() * b;
    if let (Ok(out), true) = (<&mut [Totals; 4]>::try_from(&mut *out), full) {
        *out = chunk_sums_n::<4, PREFIX>(data, b, start);
    } else if let (Ok(out), true) = (<&mut [Totals; 2]>::try_from(&mut *out), full) {
        *out = chunk_sums_n::<2, PREFIX>(data, b, start);
    } else {
        for (k, (o, chunk)) in out.iter_mut().zip(data.chunks_mut(b)).enumerate() {
            let len = chunk.len();
            [*o] = chunk_sums_n::<1, PREFIX>(chunk, len, start + k * b);
        }
    }
}

/// Chunks per task for [`chunk_sums_n`] with `nc` chunks: four when there are many, fewer
/// when four would leave too few tasks to share between two threads evenly (13 chunks at
/// N = 1e5 in groups of four give 8 + 5 chunks; in groups of two, 6 + 7).
pub(crate) fn totals_group(nc: usize) -> usize {
    if nc >= 32 {
        4
    } else if nc >= 8 {
        2
    } else {
        1
    }
}

/// Per-chunk totals of `w` over `n` inputs into `out`.
pub(crate) fn totals_of<W>(exec: &Execution, par: bool, n: usize, w: &W, out: &mut Vec<Totals>)
where
    W: Fn(usize) -> f64 + Sync,
{
    out.clear();
    out.resize(exec.chunks(n), Totals::default());
    map_chunks(exec, par, n, out, |_, r| chunk_totals(w, r));
}

/// Chunk start offsets (prefix sums in chunk order; `offsets[nc]` is the total) and the last
/// positive index over all chunks.
pub(crate) fn prefix(
    totals: impl Iterator<Item = Totals>,
    offsets: &mut Vec<f64>,
) -> Option<usize> {
    offsets.clear();
    offsets.push(0.0);
    let mut acc = 0.0;
    let mut last = None;
    for t in totals {
        acc += t.total;
        offsets.push(acc);
        if t.last_positive.is_some() {
            last = t.last_positive;
        }
    }
    last
}

/// A cumulative distribution over `n` inputs: the weight function, the chunk offsets, and
/// the last input with a positive weight (where the cursor is clamped).
pub(crate) struct Cdf<'a, W> {
    pub(crate) w: W,
    pub(crate) n: usize,
    pub(crate) chunk_len: usize,
    pub(crate) offsets: &'a [f64],
    pub(crate) last_positive: usize,
}

/// The running sums of a count merge's inputs: entry `i` is the sum of its chunk's weights up
/// to and including `i` ([`chunk_sums_n`] with `PREFIX`), which [`Cdf::merge_counts`] reads
/// instead of adding the weights up.
///
/// With `refill`, each chunk's entries are overwritten with that value as soon as the chunk's
/// merge is done, and the chunks the merge does not visit (past the last positive weight)
/// after it: the buffer the sums live in is then the uniform log-weights of the resampled set,
/// without a pass of its own (the chunk was just read, so its lines are in cache).
pub(crate) struct RunningSums<'a> {
    pub(crate) sums: &'a mut [f64],
    pub(crate) refill: Option<f64>,
}

impl<W: Fn(usize) -> f64> Cdf<'_, W> {
    /// The total weight.
    pub(crate) fn total(&self) -> f64 {
        self.offsets[self.offsets.len() - 1]
    }

    /// A cursor that has not yet seen a point.
    pub(crate) fn cursor<const INCLUSIVE: bool>(&self) -> Cursor<'_, '_, W, INCLUSIVE> {
        Cursor {
            cdf: self,
            i: 0,
            chunk: 0,
            chunk_end: 0,
            acc: 0.0,
            cum: 0.0,
            started: false,
        }
    }
}

impl<W: Fn(usize) -> f64 + Sync> Cdf<'_, W> {
    /// The same merge driven from the input side, for points whose count is known in closed
    /// form: `count_upto(c)` is the number of points `≤ c` (a non-decreasing function, so the
    /// inclusive rule "first `i` with `C_i ≥ p`" gives point `m` to the first `i` with
    /// `count_upto(C_i) > m`). Input `i` owns the outputs `[count_upto(C_{i−1}),
    /// count_upto(C_i))`, `C_{−1} = 0`. Fills every output of `outs`, and with each ancestor
    /// `a` the value `src[j][a]` into column `j` (the gather fused into the merge).
    ///
    /// # Why from the input side, one task per input chunk
    /// Input chunk `c` owns exactly the outputs `[count_upto(offset_c), count_upto(offset_{c+1}))`,
    /// because the running sum at its last input is bit for bit the next offset. So the chunks
    /// write disjoint output ranges, known before the merge, and run in parallel with no
    /// search. Each walks its inputs once: the running sum (the same additions as
    /// [`Cursor::seek`], so the same ancestors), the closed-form count, and the input's run
    /// written with a fixed number of stores (a longer run takes a short extra loop; a zero
    /// weight has an empty run, and whatever its fixed stores put past it is overwritten by the
    /// next input, which starts there). Inputs past the last positive one are never visited;
    /// outputs past `count_upto(total)` (round-off at the end) go to the last positive input,
    /// as in [`Cursor::seek`]. The columns are read at the chunk's own inputs, in order, and
    /// written in output order: the gather costs no random access and no second pass.
    ///
    /// `bounds` is scratch (one value per chunk, reused).
    ///
    /// `count_upto` is `rule`'s count. For a [`SystematicRule`] with at most
    /// [`MAX_VECTOR_OUTPUTS`] outputs, the chunks with stored running sums take a
    /// [`CountPath`]: the AVX-512 kernel (`merge512.rs`) when this CPU has AVX-512F, else the
    /// blocked counts; both give the scalar loop's outputs.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn merge_counts<R: CountRule, const K: usize>(
        &self,
        exec: &Execution,
        par: bool,
        rule: R,
        bounds: &mut Vec<usize>,
        src: [&[f64]; K],
        outs: Outs<'_, K>,
        sums: Option<RunningSums<'_>>,
    ) {
        let avx512 = mcl_math::SimdLevel::detect() == mcl_math::SimdLevel::Avx512;
        self.merge_counts_at(exec, par, rule, avx512, bounds, src, outs, sums)
    }

    /// [`merge_counts`](Self::merge_counts), with the AVX-512 kernel allowed or not: with
    /// `avx512` false, or on a CPU without AVX-512F, the blocked counts of [`CountPath`] run
    /// instead (the tests compare both on such a CPU).
    #[allow(clippy::too_many_arguments)]
    fn merge_counts_at<R: CountRule, const K: usize>(
        &self,
        exec: &Execution,
        par: bool,
        rule: R,
        avx512: bool,
        bounds: &mut Vec<usize>,
        src: [&[f64]; K],
        outs: Outs<'_, K>,
        sums: Option<RunningSums<'_>>,
    ) {
        let count_upto = move |c: f64| rule.count(c);
        let count_upto = &count_upto;
        let m = outs.len();
        // Checked here as well, so that no caller can choose the kernel on a CPU without it.
        let avx512 = avx512 && mcl_math::SimdLevel::detect() == mcl_math::SimdLevel::Avx512;
        let path = rule
            .systematic()
            .filter(|_| m <= MAX_VECTOR_OUTPUTS && self.n as u64 <= u64::from(u32::MAX) + 1)
            .map(|r| {
                if avx512 {
                    CountPath::Avx512(r)
                } else {
                    CountPath::Blocked(r)
                }
            });
        let last = self.last_positive;
        let last_chunk = last / self.chunk_len;
        // Chunk c's first output; the last positive input's chunk takes the rest, up to m.
        bounds.clear();
        bounds.extend(
            self.offsets[..=last_chunk]
                .iter()
                .map(|&off| count_upto(off).min(m)),
        );
        bounds.push(m);
        let bounds: &[usize] = bounds;
        let prefix = sums.is_some();
        let (sums, refill) = match sums {
            Some(RunningSums { sums, refill }) => {
                assert_eq!(sums.len(), self.n, "one running sum per input");
                (sums, refill)
            }
            // No sums: each task gets an empty slice.
            None => (&mut [][..], None),
        };
        let (visited, rest) =
            sums.split_at_mut(((last_chunk + 1) * self.chunk_len).min(sums.len()));
        let task = |c: usize, outs: Outs<'_, K>, sums: &mut [f64]| {
            if prefix {
                self.merge_chunk::<_, K, true>(c, count_upto, path, bounds[c], &src, sums, outs);
                if let Some(v) = refill {
                    sums.fill(v);
                }
            } else {
                self.merge_chunk::<_, K, false>(c, count_upto, None, bounds[c], &src, &[], outs)
            }
        };
        let chunks = 0..last_chunk + 1;
        split_outputs(
            exec,
            par,
            chunks,
            bounds,
            outs,
            visited,
            self.chunk_len,
            &task,
        );
        if let Some(v) = refill {
            // Past the last positive weight: chunks no merge task visits.
            rest.fill(v);
        }
    }

    /// Chunk `c`'s share of [`merge_counts`](Self::merge_counts): its outputs start at `first`.
    /// With `PREFIX` the running sums are read from `chunk_sums` (the chunk's entries of
    /// [`RunningSums`]) instead of added up.
    ///
    /// # Why raw pointers
    /// The loop keeps a dozen slices live (the sums or weights, `K` source columns, the
    /// ancestors and `K` output columns); with checked indexing LLVM spilled their lengths and
    /// re-checked every access, about 60 instructions per input. The accesses are in bounds by
    /// construction (below), and unchecked they made the fused systematic call another 10–15 %
    /// faster on one thread (`MCL_SERIAL=1 /usr/bin/time stage_timing fused N ITERS`, user
    /// time, alternated; 15–25 % with the stored sums in criterion's entries; both with their
    /// commands in NOTES.md, sixth session).
    #[inline]
    fn merge_chunk<C, const K: usize, const PREFIX: bool>(
        &self,
        c: usize,
        count_upto: &C,
        path: Option<CountPath>,
        first: usize,
        src: &[&[f64]; K],
        chunk_sums: &[f64],
        outs: Outs<'_, K>,
    ) where
        C: Fn(f64) -> usize + Copy,
    {
        let start = c * self.chunk_len;
        let end = ((c + 1) * self.chunk_len)
            .min(self.n)
            .min(self.last_positive + 1);
        let off = self.offsets[c];
        let r_len = end - start;
        // Checked once here: every slice the loop reads has length r_len.
        let src: [&[f64]; K] = std::array::from_fn(|j| &src[j][start..end]);
        // With PREFIX, `chunk_sums` is this chunk's entries from its first input on.
        let sums: &[f64] = if PREFIX { &chunk_sums[..r_len] } else { &[] };
        let len = outs.len();
        let end_count = first + len;
        // The closure, copied: a local the stores cannot alias, so nothing is reloaded.
        let count_upto = *count_upto;
        let w = &self.w;
        let out = RawOuts::new(outs);
        #[cfg(target_arch = "x86_64")]
        if let (true, Some(CountPath::Avx512(rule))) = (PREFIX, path) {
            // SAFETY: `CountPath::Avx512` is only chosen on a CPU with AVX-512F, with at most
            // MAX_VECTOR_OUTPUTS outputs and 2³² inputs (`merge_counts`); every `src` slice and
            // `sums` have length r_len ≥ 1 (the chunk reaches the last positive input); the
            // output pointers are this chunk's share, `len` long, borrowed by `out`.
            unsafe {
                crate::merge512::merge_chunk(
                    rule, off, sums, first, len, start, &src, out.anc, out.cols,
                )
            };
            return;
        }
        let blocked = match (PREFIX, path) {
            (true, Some(CountPath::Blocked(rule))) => Some(rule),
            _ => None,
        };
        // Under `dispatch` for the wider stores (integer and exact float operations only: the
        // same bits on every level).
        // `move`: the closure owns copies of every value it reads, which then stay in
        // registers (through captured references they were reloaded after every store).
        mcl_math::dispatch(
            #[inline(always)]
            move || {
                // Positions relative to this chunk's outputs; `prev` starts at
                // 0 = count_upto(off) − first (counts clamped: a chunk whose first count is
                // past the end owns nothing).
                let mut prev = 0;
                if let Some(rule) = blocked {
                    // `CountPath::Blocked`: each block's counts in one vector loop, then its
                    // runs; the same counts as `count_upto` (`systematic_count32`).
                    let (first32, len32) = (first as u32, len as u32);
                    let mut ks = [0u32; COUNT_BLOCK];
                    let mut base = 0;
                    while base < r_len {
                        let b_len = COUNT_BLOCK.min(r_len - base);
                        let (sb, kb) = (&sums[base..base + b_len], &mut ks[..b_len]);
                        for (k, &acc) in kb.iter_mut().zip(sb) {
                            let c = crate::scheme::systematic_count32(
                                (off + acc) * rule.per_weight,
                                rule.s,
                            );
                            // count_upto(C_j) ≥ count_upto(off) ≥ first (non-decreasing).
                            *k = c.min(first32 + len32) - first32;
                        }
                        for (t, &k) in kb.iter().enumerate() {
                            let j = base + t;
                            let k = k as usize;
                            // SAFETY: j < r_len, the length of every `src` slice.
                            let vals: [f64; K] =
                                std::array::from_fn(|c| unsafe { *src[c].get_unchecked(j) });
                            // SAFETY: prev ≤ k ≤ len (the counts are non-decreasing, clamped).
                            unsafe { out.write_run((start + j) as u32, vals, prev, k) };
                            prev = k;
                        }
                        base += b_len;
                    }
                } else {
                    let mut acc = 0.0;
                    // Every input is visited (no early exit: the loop stays branch-free; runs
                    // past the share are clipped to empty).
                    for j in 0..r_len {
                        acc = if PREFIX {
                            // SAFETY: j < r_len = sums.len().
                            unsafe { *sums.get_unchecked(j) }
                        } else {
                            acc + w(start + j)
                        };
                        // Non-decreasing in j (the running sum of non-negative weights and the
                        // count are), so prev ≤ k ≤ len.
                        let k = count_upto(off + acc).min(end_count) - first;
                        // SAFETY: j < r_len, the length of every `src` slice.
                        let vals: [f64; K] =
                            std::array::from_fn(|c| unsafe { *src[c].get_unchecked(j) });
                        // SAFETY: prev ≤ k ≤ len (above).
                        unsafe { out.write_run((start + j) as u32, vals, prev, k) };
                        prev = k;
                    }
                }
                if prev < len {
                    // Only the last positive input's chunk ends short of its share: round-off
                    // at the end of the cumulative weights, the rest is that input's, as in
                    // `Cursor::seek`.
                    let vals: [f64; K] = std::array::from_fn(|c| src[c][r_len - 1]);
                    // SAFETY: prev < len.
                    unsafe { out.write_run((end - 1) as u32, vals, prev, len) };
                }
            },
        );
    }
}

/// The outputs of one chunk's share as raw pointers, for [`Cdf::merge_chunk`]'s loop; borrows
/// the slices they come from for `'a`.
#[derive(Clone, Copy)]
struct RawOuts<'a, const K: usize> {
    anc: *mut u32,
    cols: [*mut f64; K],
    len: usize,
    _outs: std::marker::PhantomData<&'a mut [f64]>,
}

impl<'a, const K: usize> RawOuts<'a, K> {
    fn new(outs: Outs<'a, K>) -> Self {
        let len = outs.len();
        let Outs { anc, cols } = outs;
        Self {
            anc: anc.as_mut_ptr(),
            cols: cols.map(|c| {
                assert_eq!(
                    c.len(),
                    len,
                    "the output columns have the ancestors' length"
                );
                c.as_mut_ptr()
            }),
            len,
            _outs: std::marker::PhantomData,
        }
    }

    /// Writes one input's run `[start, end)` of ancestor `v` and column values `vals`:
    /// [`RUN`] unconditional stores when they fit (most runs, without a data-dependent
    /// branch; stores past the run's end are overwritten by the next input, which starts
    /// there, or by the chunk's last run), then the rest of a longer run.
    ///
    /// # Safety
    /// `start ≤ end ≤ self.len`.
    #[inline(always)]
    unsafe fn write_run(&self, v: u32, vals: [f64; K], start: usize, end: usize) {
        debug_assert!(
            start <= end && end <= self.len,
            "{start}..{end} of {}",
            self.len
        );
        // SAFETY (every store below): at an index < self.len, the length of the ancestors and
        // of every column: [start, start + RUN) when start + RUN ≤ len, else [start, end) with
        // end ≤ len (the caller's contract).
        unsafe {
            let mut o = start;
            if start + RUN <= self.len {
                // One unaligned array store per column: one vector store each (written as
                // loops over RUN, LLVM made them RUN scalar stores in some callers).
                self.anc
                    .add(start)
                    .cast::<[u32; RUN]>()
                    .write_unaligned([v; RUN]);
                for (col, x) in self.cols.iter().zip(vals) {
                    col.add(start)
                        .cast::<[f64; RUN]>()
                        .write_unaligned([x; RUN]);
                }
                o = start + RUN;
            }
            // The rest of a longer run (rare), position by position.
            while o < end {
                *self.anc.add(o) = v;
                for (col, x) in self.cols.iter().zip(vals) {
                    *col.add(o) = x;
                }
                o += 1;
            }
        }
    }
}

/// The outputs of a count merge: ancestors and `K` gathered columns, all the same length.
pub(crate) struct Outs<'a, const K: usize> {
    pub(crate) anc: &'a mut [u32],
    pub(crate) cols: [&'a mut [f64]; K],
}

impl<'a, const K: usize> Outs<'a, K> {
    fn len(&self) -> usize {
        self.anc.len()
    }

    /// The first `mid` outputs and the rest.
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (a, b) = self.anc.split_at_mut(mid);
        let mut pairs = self.cols.map(|c| Some(c.split_at_mut(mid)));
        let mut hi: [Option<&'a mut [f64]>; K] = std::array::from_fn(|_| None);
        let lo = std::array::from_fn(|j| {
            let (l, h) = pairs[j].take().expect("each column split once");
            hi[j] = Some(h);
            l
        });
        let hi = hi.map(|h| h.expect("each column split once"));
        (Outs { anc: a, cols: lo }, Outs { anc: b, cols: hi })
    }
}

/// Runs `task(c, outputs of c, inputs of c)` for each chunk of `chunks`, chunk `c` owning
/// outputs `[bounds[c], bounds[c + 1])` (relative to `outs`, which starts at
/// `bounds[chunks.start]`) and the entries `[c·b, (c + 1)·b)` of `ins` (relative to `ins`,
/// which starts at chunk `chunks.start`; clipped to its end, so an empty `ins` gives each task
/// an empty slice): recursive halving with `rayon::join` when `par`, so that nothing is
/// allocated.
#[allow(clippy::too_many_arguments)]
fn split_outputs<const K: usize, T>(
    exec: &Execution,
    par: bool,
    chunks: Range<usize>,
    bounds: &[usize],
    outs: Outs<'_, K>,
    ins: &mut [f64],
    b: usize,
    task: &T,
) where
    T: Fn(usize, Outs<'_, K>, &mut [f64]) + Sync,
{
    #[cfg(feature = "parallel")]
    if par && chunks.len() > 1 {
        let mid = chunks.start + chunks.len() / 2;
        let (lo, hi) = outs.split_at(bounds[mid] - bounds[chunks.start]);
        let (ins_lo, ins_hi) = ins.split_at_mut(((mid - chunks.start) * b).min(ins.len()));
        rayon::join(
            || split_outputs(exec, par, chunks.start..mid, bounds, lo, ins_lo, b, task),
            || split_outputs(exec, par, mid..chunks.end, bounds, hi, ins_hi, b, task),
        );
        return;
    }
    let _ = (exec, par);
    let mut outs = outs;
    let mut ins = ins;
    for c in chunks {
        let (mine, rest) = outs.split_at(bounds[c + 1] - bounds[c]);
        let len = b.min(ins.len());
        let (mine_in, rest_in) = std::mem::take(&mut ins).split_at_mut(len);
        task(c, mine, mine_in);
        outs = rest;
        ins = rest_in;
    }
}

/// Outputs written unconditionally per input by [`Cdf::merge_counts`].
const RUN: usize = 4;

/// Whether cumulative weight `c` has not yet reached point `p` under the selection rule.
#[inline(always)]
fn below<const INCLUSIVE: bool>(c: f64, p: f64) -> bool {
    if INCLUSIVE { c < p } else { c <= p }
}

/// A position in a [`Cdf`], moved forward by non-decreasing points.
pub(crate) struct Cursor<'c, 'a, W, const INCLUSIVE: bool> {
    cdf: &'c Cdf<'a, W>,
    i: usize,
    chunk: usize,
    chunk_end: usize,
    acc: f64,
    cum: f64,
    started: bool,
}

impl<W: Fn(usize) -> f64, const INCLUSIVE: bool> Cursor<'_, '_, W, INCLUSIVE> {
    /// The input selected by point `p`; points must be non-decreasing over calls.
    #[inline]
    pub(crate) fn seek(&mut self, p: f64) -> usize {
        if !self.started {
            self.start(p);
        }
        let last = self.cdf.last_positive;
        while below::<INCLUSIVE>(self.cum, p) && self.i < last {
            self.advance();
        }
        self.i
    }

    /// Positions the cursor at the start of the first chunk whose end reaches `p` (clamped to
    /// the chunk of the last positive input).
    #[cold]
    fn start(&mut self, p: f64) {
        let cdf = self.cdf;
        let last_chunk = cdf.last_positive / cdf.chunk_len;
        let ends = &cdf.offsets[1..=last_chunk + 1];
        let c = ends
            .partition_point(|&end| below::<INCLUSIVE>(end, p))
            .min(last_chunk);
        self.start_at_chunk(c);
    }

    /// Positions the cursor at the first input of chunk `c`.
    #[inline(always)]
    fn start_at_chunk(&mut self, c: usize) {
        let cdf = self.cdf;
        self.chunk = c;
        self.i = c * cdf.chunk_len;
        self.chunk_end = (self.i + cdf.chunk_len).min(cdf.n);
        self.acc = 0.0 + (cdf.w)(self.i);
        self.cum = cdf.offsets[c] + self.acc;
        self.started = true;
    }

    #[inline(always)]
    fn advance(&mut self) {
        self.i += 1;
        if self.i == self.chunk_end {
            self.chunk += 1;
            self.chunk_end = (self.chunk_end + self.cdf.chunk_len).min(self.cdf.n);
            self.acc = 0.0;
        }
        self.acc += (self.cdf.w)(self.i);
        self.cum = self.cdf.offsets[self.chunk] + self.acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cdf_of<'a>(
        w: &'a [f64],
        chunk_len: usize,
        off: &'a mut Vec<f64>,
    ) -> Cdf<'a, impl Fn(usize) -> f64 + 'a> {
        let exec = Execution::new().with_chunk_len(chunk_len).unwrap();
        let f = move |i: usize| w[i];
        let mut t = Vec::new();
        totals_of(&exec, false, w.len(), &f, &mut t);
        let last = prefix(t.into_iter(), off).unwrap();
        Cdf {
            w: f,
            n: w.len(),
            chunk_len,
            offsets: off,
            last_positive: last,
        }
    }

    #[test]
    fn strict_and_inclusive_rules_by_hand() {
        // Dyadic weights: cumulative sums 0, .25, .25, .75, 1, 1 are exact.
        let w = [0.0, 0.25, 0.0, 0.5, 0.25, 0.0];
        for chunk_len in [1, 2, 3, 4, 6] {
            let mut off = Vec::new();
            let cdf = cdf_of(&w, chunk_len, &mut off);
            assert_eq!(cdf.total(), 1.0);
            let pick = |p: f64, incl: bool| {
                if incl {
                    cdf.cursor::<true>().seek(p)
                } else {
                    cdf.cursor::<false>().seek(p)
                }
            };
            // Strict: first C_i > p.
            assert_eq!(pick(0.0, false), 1, "chunk_len {chunk_len}");
            assert_eq!(pick(0.25, false), 3);
            assert_eq!(pick(0.74, false), 3);
            assert_eq!(pick(0.75, false), 4);
            // Past the end: clamped to the last positive index, never the trailing zero.
            assert_eq!(pick(1.0, false), 4);
            assert_eq!(pick(7.0, false), 4);
            // Inclusive: first C_i ≥ p.
            assert_eq!(pick(f64::MIN_POSITIVE, true), 1);
            assert_eq!(pick(0.25, true), 1);
            assert_eq!(pick(0.2500001, true), 3);
            assert_eq!(pick(0.75, true), 3);
            assert_eq!(pick(1.0, true), 4);
            // One cursor fed increasing points gives the same picks.
            let mut cur = cdf.cursor::<false>();
            let picks: Vec<usize> = [0.0, 0.1, 0.25, 0.5, 0.75, 0.99, 1.5]
                .iter()
                .map(|&p| cur.seek(p))
                .collect();
            assert_eq!(picks, vec![1, 1, 3, 3, 4, 4, 4]);
        }
    }

    #[test]
    fn merge_counts_by_hand_and_past_the_total() {
        // Weights (1, 0, 2, 0) → C = (1, 1, 3, 3); points m = 0, 1, 2, … go to the first i with
        // C_i > m (count form: count_upto(c) = ⌊c⌋).
        let merge = |w: &[f64], chunk_len: usize, m: usize, par: bool| {
            let exec = Execution::new()
                .with_chunk_len(chunk_len)
                .unwrap()
                .with_parallel_threshold(0);
            let mut off = Vec::new();
            let cdf = cdf_of(w, chunk_len, &mut off);
            let mut out = vec![9u32; m];
            let mut col = vec![f64::NAN; m];
            let src: Vec<f64> = (0..w.len()).map(|i| 10.0 * i as f64).collect();
            let outs = Outs {
                anc: &mut out,
                cols: [&mut col],
            };
            cdf.merge_counts(
                &exec,
                par,
                IntegerPoints,
                &mut Vec::new(),
                [&src],
                outs,
                None,
            );
            let expect: Vec<f64> = out.iter().map(|&a| 10.0 * f64::from(a)).collect();
            assert_eq!(col, expect, "the fused column follows the ancestors");
            out
        };
        for chunk_len in [1, 2, 3, 4] {
            for par in [false, true] {
                let w = [1.0, 0.0, 2.0, 0.0];
                assert_eq!(
                    merge(&w, chunk_len, 3, par),
                    [0, 2, 2],
                    "chunk_len {chunk_len}"
                );
                // Outputs past the total (3) go to the last positive input, never the trailing 0.
                assert_eq!(merge(&w, chunk_len, 7, par), [0, 2, 2, 2, 2, 2, 2]);
                // Fewer outputs than the total: the counts are clipped.
                assert_eq!(merge(&w, chunk_len, 2, par), [0, 2]);
                // Runs longer than the fixed stores, and a leading zero weight.
                let w = [0.0, 7.0, 0.0, 1.0];
                assert_eq!(merge(&w, chunk_len, 8, par), [1, 1, 1, 1, 1, 1, 1, 3]);
                // Runs shorter than the fixed stores next to the end of a chunk's share.
                let w = [1.0, 1.0, 0.0, 3.0, 1.0, 0.0, 0.0];
                assert_eq!(merge(&w, chunk_len, 6, par), [0, 1, 3, 3, 3, 4]);
            }
        }
    }

    /// A systematic rule that does not say so: `merge_counts` takes the scalar loop.
    #[derive(Clone, Copy)]
    struct Scalar(SystematicRule);

    impl CountRule for Scalar {
        fn count(self, c: f64) -> usize {
            self.0.count(c)
        }
    }

    /// The systematic merge's two count paths ([`CountPath`]: the AVX-512 kernel of
    /// `merge512.rs` on a CPU with AVX-512F, and the blocked counts on every CPU) against the
    /// scalar loop, output for output
    /// (ancestors and three gathered columns), on weight vectors made to hit its edges: sizes
    /// around the block of sixteen and the chunk length, zero runs (leading, trailing, whole
    /// blocks), one input carrying nearly everything (runs over many blocks of outputs), a wide
    /// dynamic range, exact quarter sums (so that `x − ⌊x⌋ = s`), fewer and more outputs than
    /// inputs, offsets `s` at both ends of (0, 1], counts scaled to end short of the outputs
    /// (the tail rule) or past them (the clamp), and one or two threads. Each of these mutants
    /// of the kernel fails it: `>` for `≥` in the offset's comparison, no clamp of the search
    /// to the chunk's last input, a three-step search, the last block not marked last when it
    /// is full, the low half's store mask for the high half, no clamp to the share's end; and
    /// of the blocked counts: `>` for `≥`, no clamp to the share's end, a block's last input
    /// skipped, the tail's run not written. The outputs are followed by guard entries that no
    /// merge may write.
    #[test]
    fn vector_merge_equals_the_scalar_merge() {
        use rand::{RngExt, SeedableRng};
        let avx512 = mcl_math::SimdLevel::detect() == mcl_math::SimdLevel::Avx512;
        if !avx512 {
            eprintln!(
                "note: this CPU has no AVX-512F: the AVX-512 kernel is not tested here, only \
                 the blocked counts"
            );
        }
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x5eed_0010);
        let sizes = [1usize, 2, 15, 16, 17, 31, 32, 33, 100, 1000, 4099];
        let mut runs = 0;
        for case in 0..800 {
            let n = sizes[case % sizes.len()];
            let chunk_len = [1usize, 3, 16, 17, 64, 1024][rng.random_range(0..6)];
            let m = [n, n / 2 + 1, 2 * n + 3, 1, n + 16][rng.random_range(0..5)];
            let kind = rng.random_range(0..6);
            let heavy = rng.random_range(0..n);
            let mut w: Vec<f64> = (0..n)
                .map(|i| match kind {
                    0 => rng.random::<f64>(),
                    1 if rng.random_bool(0.8) => 0.0,
                    1 => rng.random::<f64>(),
                    2 if i == heavy => 1.0,
                    2 => rng.random::<f64>() * 1e-6,
                    3 if i < n / 3 || i > 2 * n / 3 => 0.0,
                    3 => 1.0 + rng.random::<f64>(),
                    4 => (rng.random::<f64>() * 60.0 - 50.0).exp(),
                    // Quarters: exact sums, so that x − ⌊x⌋ = s happens (below).
                    _ => f64::from(rng.random_range(0..5u8)) * 0.25,
                })
                .collect();
            if w.iter().all(|&x| x == 0.0) {
                w[heavy] = 0.5;
            }
            let mut m = m;
            if kind == 5 {
                // An integer total and as many outputs: M/T = 1, the counts' x are the exact
                // quarter sums, and the comparison with s ∈ {¼, ½, ¾, 1} meets equality.
                let total: f64 = w.iter().sum();
                w[heavy] += total.ceil() - total + 1.0;
                m = w.iter().sum::<f64>() as usize;
            }
            // Each chunk's running sums from 0, the offsets and the last positive input.
            let mut sums = w.clone();
            let mut totals = Vec::new();
            for chunk in sums.chunks_mut(chunk_len) {
                let mut acc = 0.0;
                let mut last = None;
                for (j, x) in chunk.iter_mut().enumerate() {
                    if *x > 0.0 {
                        last = Some(j);
                    }
                    acc += *x;
                    *x = acc;
                }
                let start = totals.len() * chunk_len;
                totals.push(Totals {
                    total: acc,
                    last_positive: last.map(|j| start + j),
                });
            }
            let mut off = Vec::new();
            let last = prefix(totals.into_iter(), &mut off).expect("a positive weight");
            let wf = |i: usize| w[i];
            let cdf = Cdf {
                w: wf,
                n,
                chunk_len,
                offsets: &off,
                last_positive: last,
            };
            let s = match (kind, case % 7) {
                (5, _) => f64::from(rng.random_range(1..5u8)) * 0.25,
                (_, 0) => 1.0,
                (_, 1) => f64::EPSILON / 2.0,
                _ => 1.0 - rng.random::<f64>(),
            };
            // Scaled down, the counts end short of M and the tail rule (the rest to the last
            // positive input) takes up to a tenth of the outputs; scaled up, they pass the
            // shares' ends and are clamped. Round-off alone does either for an output or two.
            let scale = [1.0, 1.0, 0.9, 1.0 - f64::EPSILON * 64.0, 1.1][case % 5];
            let rule = SystematicRule {
                per_weight: m as f64 / cdf.total() * scale,
                s,
            };
            let src: [Vec<f64>; 3] =
                std::array::from_fn(|c| (0..n).map(|i| (i * 3 + c) as f64 + 0.25).collect());
            let par = case % 2 == 1;
            let exec = Execution::new()
                .with_chunk_len(chunk_len)
                .unwrap()
                .with_parallel_threshold(0);
            // Path 0: the scalar loop; 1: the blocked counts; 2: the AVX-512 kernel.
            let merge = |path: u8| {
                // GUARD entries past the outputs, which the kernel may not write.
                const GUARD: usize = 24;
                let mut anc = vec![u32::MAX; m + GUARD];
                let mut cols: [Vec<f64>; 3] = std::array::from_fn(|_| vec![f64::NAN; m + GUARD]);
                let [c0, c1, c2] = &mut cols;
                let outs = Outs {
                    anc: &mut anc[..m],
                    cols: [&mut c0[..m], &mut c1[..m], &mut c2[..m]],
                };
                let src = [&src[0][..], &src[1][..], &src[2][..]];
                // Every third case refills the sums (the uniform log-weight after a resample),
                // including the chunks past the last positive input that no task visits.
                let refill = (case % 3 == 0).then_some(-1.5);
                let mut buf = sums.clone();
                let run = RunningSums {
                    sums: &mut buf,
                    refill,
                };
                let bounds = &mut Vec::new();
                if path == 0 {
                    let scalar = Scalar(rule);
                    cdf.merge_counts_at(&exec, par, scalar, false, bounds, src, outs, Some(run));
                } else {
                    let avx512 = path == 2;
                    cdf.merge_counts_at(&exec, par, rule, avx512, bounds, src, outs, Some(run));
                }
                match refill {
                    Some(v) => assert!(buf.iter().all(|&x| x == v), "case {case}: refilled"),
                    None => assert_eq!(buf, sums, "case {case}: the sums are only read"),
                }
                assert!(
                    anc[m..].iter().all(|&a| a == u32::MAX)
                        && cols.iter().all(|c| c[m..].iter().all(|x| x.is_nan())),
                    "case {case}: written past the outputs"
                );
                anc.truncate(m);
                cols.iter_mut().for_each(|c| c.truncate(m));
                (
                    anc,
                    cols.map(|c| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>()),
                )
            };
            let scalar = merge(0);
            for path in if avx512 { 1..=2 } else { 1..=1 } {
                assert_eq!(
                    merge(path),
                    scalar,
                    "case {case}, path {path}: n {n}, chunk_len {chunk_len}, m {m}, kind {kind}, \
                     s {s}"
                );
            }
            assert!(
                scalar
                    .0
                    .iter()
                    .all(|&a| (a as usize) < n && w[a as usize] > 0.0)
            );
            runs += 1;
        }
        assert_eq!(runs, 800);
    }

    /// Four chunks of `b` weights with zeros (leading, trailing, the whole third chunk) and a
    /// wide dynamic range, where any change of the addition order would show in the low bits.
    fn four_chunks_of(b: usize) -> Vec<f64> {
        let mut w: Vec<f64> = (0..4 * b)
            .map(|i| match i % 11 {
                0 | 5 => 0.0,
                k => (k as f64 * 0.37).exp() * 1e-3 + 1e-17 * i as f64,
            })
            .collect();
        w[2 * b..3 * b].fill(0.0);
        w
    }

    #[test]
    fn four_chunk_totals_equal_one_at_a_time() {
        let b = 37;
        let w = four_chunks_of(b);
        let mut read = w.clone();
        let four = chunk_sums_n::<4, false>(&mut read, b, 1000);
        let two = chunk_sums_n::<2, false>(&mut read[2 * b..], b, 1000 + 2 * b);
        assert_eq!(read, w, "without PREFIX the weights are only read");
        assert_eq!(&four[2..], &two[..]);
        for (l, t) in four.iter().enumerate() {
            let one = chunk_totals(&|i| w[i - 1000], 1000 + l * b..1000 + (l + 1) * b);
            assert_eq!(t.total.to_bits(), one.total.to_bits(), "chunk {l}");
            assert_eq!(t.last_positive, one.last_positive, "chunk {l}");
        }
        assert_eq!(four[2].last_positive, None);
        assert_eq!(four[3].last_positive, Some(1000 + 4 * b - 1));
    }

    /// The prefix forms give the totals of [`chunk_totals`] bit for bit, and each entry is the
    /// running sum the count merge adds up (`acc += w` from 0 in index order), for groups of
    /// four, two and one chunk.
    #[test]
    fn chunk_prefix_sums_equal_the_running_sum() {
        let b = 37;
        let w = four_chunks_of(b);
        let mut four = w.clone();
        let t4 = chunk_sums_n::<4, true>(&mut four, b, 1000);
        let mut two = w[2 * b..].to_vec();
        let t2 = chunk_sums_n::<2, true>(&mut two, b, 1000 + 2 * b);
        assert_eq!(&t4[2..], &t2[..]);
        assert_eq!(&four[2 * b..], &two[..]);
        for l in 0..4 {
            let chunk = &w[l * b..(l + 1) * b];
            let mut one = chunk.to_vec();
            let [t1] = chunk_sums_n::<1, true>(&mut one, b, 1000 + l * b);
            let want = chunk_totals(&|i| w[i - 1000], 1000 + l * b..1000 + (l + 1) * b);
            assert_eq!(t4[l].total.to_bits(), want.total.to_bits(), "chunk {l}");
            assert_eq!(t4[l].last_positive, want.last_positive, "chunk {l}");
            assert_eq!(t1, t4[l], "chunk {l}");
            let mut acc = 0.0;
            for (j, x) in chunk.iter().enumerate() {
                acc += x;
                assert_eq!(four[l * b + j].to_bits(), acc.to_bits(), "chunk {l}, {j}");
                assert_eq!(one[j].to_bits(), acc.to_bits(), "chunk {l}, {j}");
            }
        }
        // Power: the sums are not the weights (a no-op would pass the totals).
        assert_ne!(four, w);
    }

    #[test]
    fn chunk_end_offsets_equal_the_running_sum() {
        let w: Vec<f64> = (0..50).map(|i| ((i * 7919) % 13) as f64 * 0.1).collect();
        let mut off = Vec::new();
        let cdf = cdf_of(&w, 7, &mut off);
        let mut cur = cdf.cursor::<false>();
        cur.seek(0.0);
        while cur.i + 1 < w.len() {
            cur.advance();
            if cur.i % 7 == 6 {
                assert_eq!(cur.cum, cdf.offsets[cur.chunk + 1], "index {}", cur.i);
            }
        }
    }
}
