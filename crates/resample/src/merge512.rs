//! The systematic merge of one input chunk ([`crate::core::Cdf::merge_counts`] with the
//! running sums stored) in AVX-512F: sixteen inputs at a time, the same outputs bit for bit
//! as the scalar loop.
//!
//! # Why
//! The scalar loop handles one input per iteration: its count, then a run of `1 + K` broadcast
//! stores (the ancestor and each gathered column). That is about 11 cycles per input
//! (`llvm-mca`), a fifth of the single-precision step (docs/performance.md, tenth session).
//! Here the counts of sixteen inputs are computed in two vectors, and each block of sixteen
//! outputs finds its ancestors among them by a four-step binary search in a register
//! (`vpermd`), then takes its column values from the sixteen inputs' values in two registers
//! (`vpermt2pd`): no per-input branch, and one masked vector store per output column per
//! sixteen outputs.
//!
//! # The same bits
//! The counts are the scalar [`systematic_count`](crate::scheme::systematic_count) of the same products,
//! `(offset + running sum) · M/T`, by the same correctly rounded operations: truncation to an
//! integer (`vcvttpd2dq`, exact for the counts below [`MAX_OUTPUTS`]), the exact difference
//! `x − ⌊x⌋` and its comparison with the offset `s`. Output `p` then goes to the first input
//! whose count exceeds `p`, which is exactly the input whose run `[count_{j−1}, count_j)` the
//! scalar loop writes over `p`; outputs past the last count (round-off at the end of the
//! cumulative weights) go to the chunk's last input, as in the scalar loop. The test
//! `core::tests::vector_merge_equals_the_scalar_merge` compares the two on many weight vectors.

use std::arch::x86_64::*;

use crate::core::{MAX_VECTOR_OUTPUTS as MAX_OUTPUTS, SystematicRule};

/// The merge of one input chunk: inputs with running sums `sums` (the chunk's offset `off`
/// not included), absolute index of the first input `start`; its share of the outputs is
/// `[first, first + len)`, written through `anc` and `cols` (relative to `first`).
///
/// # Safety
/// The CPU has AVX-512F. `sums` is non-empty, non-decreasing, non-negative and every `src`
/// slice has its length; `anc` and every `cols` pointer are valid for `len` writes, and
/// nothing else accesses them during the call. `rule.per_weight · (off + sum) < 2³¹` for every
/// sum, `first + len ≤` [`MAX_OUTPUTS`], and `start + sums.len() ≤ 2³²`. Outputs
/// `[0, len)` are then all written, with ancestors in `[start, start + sums.len())`.
#[allow(clippy::too_many_arguments)]
#[target_feature(enable = "avx512f")]
pub(crate) unsafe fn merge_chunk<const K: usize>(
    rule: SystematicRule,
    off: f64,
    sums: &[f64],
    first: usize,
    len: usize,
    start: usize,
    src: &[&[f64]; K],
    anc: *mut u32,
    cols: [*mut f64; K],
) {
    let r_len = sums.len();
    debug_assert!(r_len > 0 && src.iter().all(|s| s.len() == r_len));
    debug_assert!(first + len <= MAX_OUTPUTS);
    let off_v = _mm512_set1_pd(off);
    let per_weight = _mm512_set1_pd(rule.per_weight);
    let s = _mm512_set1_pd(rule.s);
    let end_count = _mm512_set1_epi32((first + len) as i32);
    let first_v = _mm512_set1_epi32(first as i32);
    let len_v = _mm512_set1_epi32(len as i32);
    let one = _mm512_set1_epi32(1);
    let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let (sp, src_p): (*const f64, [*const f64; K]) = (sums.as_ptr(), src.map(|s| s.as_ptr()));
    let mut prev = 0usize;
    let mut j0 = 0usize;
    while j0 < r_len {
        let rem = (r_len - j0).min(16);
        let last = j0 + 16 >= r_len;
        let lanes: __mmask16 = if rem == 16 { 0xFFFF } else { (1u16 << rem) - 1 };
        let (m_lo, m_hi) = (lanes as u8, (lanes >> 8) as u8);
        // SAFETY (every load of this block): masked loads touch only the lanes of the mask,
        // the inputs j0 + l < r_len; the pointers are formed with wrapping arithmetic, so a
        // partial block's masked-off lanes past the end are never dereferenced.
        let (x_lo, x_hi) = unsafe {
            (
                _mm512_maskz_loadu_pd(m_lo, sp.wrapping_add(j0)),
                _mm512_maskz_loadu_pd(m_hi, sp.wrapping_add(j0 + 8)),
            )
        };
        let x_lo = _mm512_mul_pd(_mm512_add_pd(off_v, x_lo), per_weight);
        let x_hi = _mm512_mul_pd(_mm512_add_pd(off_v, x_hi), per_weight);
        // ⌊x⌋ + [x − ⌊x⌋ ≥ s] (x ≥ 0: truncation is the floor).
        let t_lo = _mm512_cvttpd_epi32(x_lo);
        let t_hi = _mm512_cvttpd_epi32(x_hi);
        let ge_lo =
            _mm512_cmp_pd_mask::<_CMP_GE_OQ>(_mm512_sub_pd(x_lo, _mm512_cvtepi32_pd(t_lo)), s);
        let ge_hi =
            _mm512_cmp_pd_mask::<_CMP_GE_OQ>(_mm512_sub_pd(x_hi, _mm512_cvtepi32_pd(t_hi)), s);
        let k = _mm512_inserti64x4::<1>(_mm512_castsi256_si512(t_lo), t_hi);
        let k = _mm512_mask_add_epi32(k, u16::from(ge_lo) | (u16::from(ge_hi) << 8), k, one);
        // Clamped to the share's end, relative to its start; lanes past the chunk's end
        // count to the share's end, so the block stays sorted.
        let k = _mm512_sub_epi32(_mm512_min_epi32(k, end_count), first_v);
        let k = _mm512_mask_blend_epi32(lanes, len_v, k);
        // The last block's runs end at the share's end: the outputs past its last count go
        // to the chunk's last input (the search's answer is clamped to it below).
        let hi = if last {
            len
        } else {
            _mm_cvtsi128_si32(_mm_shuffle_epi32::<0xFF>(_mm512_extracti32x4_epi32::<3>(k))) as u32
                as usize
        };
        if prev < hi {
            let vals: [(__m512d, __m512d); K] = std::array::from_fn(|c| {
                // SAFETY: as for the sums above.
                unsafe {
                    (
                        _mm512_maskz_loadu_pd(m_lo, src_p[c].wrapping_add(j0)),
                        _mm512_maskz_loadu_pd(m_hi, src_p[c].wrapping_add(j0 + 8)),
                    )
                }
            });
            let base = _mm512_set1_epi32((start + j0) as u32 as i32);
            let top = _mm512_set1_epi32(rem as i32 - 1);
            let hi_v = _mm512_set1_epi32(hi as i32);
            let mut p = prev;
            while p < hi {
                let pv = _mm512_add_epi32(_mm512_set1_epi32(p as i32), iota);
                // The number of counts ≤ p, i.e. the first lane whose count exceeds p: a
                // branch-free binary search over the sixteen sorted counts.
                let mut t = _mm512_setzero_si512();
                for step in [8, 4, 2, 1] {
                    let probe = _mm512_permutexvar_epi32(
                        _mm512_add_epi32(t, _mm512_set1_epi32(step - 1)),
                        k,
                    );
                    let le = _mm512_cmple_epu32_mask(probe, pv);
                    t = _mm512_mask_add_epi32(t, le, t, _mm512_set1_epi32(step));
                }
                let t = _mm512_min_epu32(t, top);
                let store = _mm512_cmplt_epu32_mask(pv, hi_v);
                let i_lo = _mm512_cvtepu32_epi64(_mm512_castsi512_si256(t));
                let i_hi = _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64::<1>(t));
                // SAFETY: the stores are masked to the positions [p, hi) ⊂ [0, len); the
                // pointers are formed with wrapping arithmetic, so masked-off lanes past the
                // end are never dereferenced.
                unsafe {
                    _mm512_mask_storeu_epi32(
                        anc.wrapping_add(p).cast(),
                        store,
                        _mm512_add_epi32(base, t),
                    );
                    for (col, &(lo, hi)) in cols.iter().zip(&vals) {
                        _mm512_mask_storeu_pd(
                            col.wrapping_add(p),
                            store as u8,
                            _mm512_permutex2var_pd(lo, i_lo, hi),
                        );
                        _mm512_mask_storeu_pd(
                            col.wrapping_add(p + 8),
                            (store >> 8) as u8,
                            _mm512_permutex2var_pd(lo, i_hi, hi),
                        );
                    }
                }
                p += 16;
            }
            prev = hi;
        }
        j0 += 16;
    }
}
