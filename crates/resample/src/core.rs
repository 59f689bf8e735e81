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

impl<W: Fn(usize) -> f64> Cdf<'_, W> {
    /// The same merge driven from the input side, for points whose count is known in closed
    /// form: `count_upto(c)` is the number of points `≤ c` (a non-decreasing function, so the
    /// inclusive rule "first `i` with `C_i ≥ p`" gives point `m` to the first `i` with
    /// `count_upto(C_i) > m`). Fills `out` with the ancestors of points `m0..m0 + out.len()`.
    ///
    /// Each input costs a few branch-free instructions: the loop writes each input's run of
    /// outputs `[count_upto(C_{i−1}), count_upto(C_i))` with a fixed number of stores (a longer
    /// run takes a short extra loop); a zero weight has an empty run, and whatever its fixed
    /// stores put past it is overwritten by the next input, which starts there.
    /// Inputs past the last positive one are never visited, so trailing outputs (round-off at
    /// the end) go to the last positive input, as in [`Cursor::seek`].
    pub(crate) fn fill_by_counts(
        &self,
        count_upto: &impl Fn(f64) -> usize,
        m0: usize,
        out: &mut [u32],
    ) {
        let m1 = m0 + out.len();
        let b = self.chunk_len;
        let last = self.last_positive;
        let last_chunk = last / b;
        // The owner of m0: the first chunk whose end count exceeds m0, then a scan.
        let c = self.offsets[1..=last_chunk + 1]
            .partition_point(|&end| count_upto(end) <= m0)
            .min(last_chunk);
        // The cursor's walk (the running sum of `Cursor::seek`, whose rule does not matter
        // here: the counts decide).
        let mut cur = self.cursor::<true>();
        cur.start_at_chunk(c);
        let mut k = count_upto(cur.cum);
        while k <= m0 && cur.i < last {
            cur.advance();
            k = count_upto(cur.cum);
        }
        // If even the last positive input's count does not pass m0 (points past the total, by
        // round-off), every output of the chunk is that input's.
        k = k.max(m0);
        // Input i owns the outputs [count_upto(C_{i−1}), count_upto(C_i)), clipped to the chunk.
        let len = out.len();
        let write_run = |owner: usize, start: usize, end: usize, out: &mut [u32]| {
            let v = owner as u32;
            if start + RUN <= len {
                // RUN unconditional stores cover most runs without a data-dependent branch; a
                // longer run continues below, and stores past the run's end are overwritten by
                // the next input (which starts there), or filled at the end of the loop.
                out[start..start + RUN].fill(v);
                if end > start + RUN {
                    out[start + RUN..end].fill(v);
                }
            } else if start < end {
                out[start..end].fill(v);
            }
        };
        write_run(cur.i, 0, k.min(m1) - m0, out);
        let mut prev = k;
        while prev < m1 && cur.i < last {
            cur.advance();
            k = count_upto(cur.cum);
            write_run(cur.i, prev - m0, k.min(m1) - m0, out);
            prev = k;
        }
        if prev < m1 {
            // Stopped at the last positive input before the chunk's end (round-off at the end
            // of the cumulative weights): the rest is its, as in `Cursor::seek`.
            out[prev - m0..].fill(cur.i as u32);
        }
    }
}

/// Outputs written unconditionally per input by [`Cdf::fill_by_counts`].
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
    fn fill_by_counts_by_hand_and_past_the_total() {
        // Weights (1, 0, 2, 0) → C = (1, 1, 3, 3); points m = 0, 1, 2, … go to the first i with
        // C_i > m (count form: count_upto(c) = ⌊c⌋).
        let w = [1.0, 0.0, 2.0, 0.0];
        let count = |c: f64| c as usize;
        for chunk_len in [1, 2, 4] {
            let mut off = Vec::new();
            let cdf = cdf_of(&w, chunk_len, &mut off);
            let mut out = [9u32; 3];
            cdf.fill_by_counts(&count, 0, &mut out);
            assert_eq!(out, [0, 2, 2], "chunk_len {chunk_len}");
            // Outputs past the total (3) go to the last positive input, never the trailing 0.
            let mut out = [9u32; 7];
            cdf.fill_by_counts(&count, 1, &mut out);
            assert_eq!(out, [2, 2, 2, 2, 2, 2, 2]);
            let mut out = [9u32; 2];
            cdf.fill_by_counts(&count, 5, &mut out);
            assert_eq!(out, [2, 2]);
            // Runs longer than the fixed stores.
            let w = [0.0, 7.0, 0.0, 1.0];
            let mut off = Vec::new();
            let cdf = cdf_of(&w, chunk_len, &mut off);
            let mut out = [9u32; 8];
            cdf.fill_by_counts(&count, 0, &mut out);
            assert_eq!(out, [1, 1, 1, 1, 1, 1, 1, 3]);
        }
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
