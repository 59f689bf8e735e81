//! Gathering a structure-of-arrays particle set by ancestor indices, through one reusable
//! spare column.

use crate::exec::{Execution, for_each_chunk_mut};
use crate::scheme::AncestorError;

/// Applies ancestor indices to the columns of a structure-of-arrays particle set in place:
/// `column[m] ← column_old[ancestors[m]]`.
///
/// # Algorithm
/// Each column is gathered into a spare column, which is then swapped with it (`O(1)`); the old
/// column becomes the spare for the next one. One spare column serves any number of columns,
/// so gathering `(x, y, θ)` needs 8 extra bytes per particle, and after the first call (for a
/// constant particle count) nothing is allocated. The gather runs in parallel over fixed
/// chunks of outputs; it moves values only, so its result does not depend on the execution.
///
/// # Example
/// ```
/// use mcl_resample::SoaGather;
/// let (mut x, mut y) = (vec![10.0, 20.0, 30.0], vec![1.0, 2.0, 3.0]);
/// let mut gather = SoaGather::new();
/// gather.gather_columns(&[2, 2, 0], &mut [&mut x, &mut y])?;
/// assert_eq!(x, [30.0, 30.0, 10.0]);
/// assert_eq!(y, [3.0, 3.0, 1.0]);
/// # Ok::<(), mcl_resample::AncestorError>(())
/// ```
///
/// [`crate::Resampler::resample_gather`] resamples and gathers in one pass instead; it keeps
/// one spare column per column in the same `SoaGather`.
///
/// # Notes
/// The number of outputs (`ancestors.len()`) may differ from the column length (KLD-sampling
/// changes the particle count); the columns then take the new length.
#[derive(Clone, Debug, Default)]
pub struct SoaGather {
    spare: Vec<f64>,
    /// The further spare columns of [`crate::Resampler::resample_gather`] (one per column
    /// beyond the first).
    more: Vec<Vec<f64>>,
    exec: Execution,
}

impl SoaGather {
    /// A gather with no spare column yet (allocated on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// A gather whose spare column already holds `capacity` values.
    ///
    /// # Panics
    /// As [`Vec::with_capacity`]: if `capacity` values exceed `isize::MAX` bytes (and the
    /// process aborts if the allocator cannot provide them). `mcl_filter::ParticleFilter`
    /// reserves its buffers fallibly and reports `FilterError::OutOfMemory` instead.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            spare: Vec::with_capacity(capacity),
            more: Vec::new(),
            exec: Execution::default(),
        }
    }

    /// Values the spare columns can hold without reallocating, summed over the columns (their
    /// share of the memory budget): one column after [`gather_columns`](Self::gather_columns),
    /// one per column after [`crate::Resampler::resample_gather`].
    pub fn spare_capacity(&self) -> usize {
        self.spare.capacity() + self.more.iter().map(Vec::capacity).sum::<usize>()
    }

    /// `K` spare columns of `n` values each (the kept ones first, new ones allocated).
    pub(crate) fn take_spares<const K: usize>(&mut self, n: usize) -> [Vec<f64>; K] {
        std::array::from_fn(|j| {
            let mut v = if j == 0 {
                std::mem::take(&mut self.spare)
            } else {
                self.more.pop().unwrap_or_default()
            };
            v.resize(n, 0.0);
            v
        })
    }

    /// Keeps the spare columns of [`take_spares`](Self::take_spares) for the next call.
    pub(crate) fn return_spares<const K: usize>(&mut self, spares: [Vec<f64>; K]) {
        for (j, v) in spares.into_iter().enumerate() {
            if j == 0 {
                self.spare = v;
            } else {
                self.more.push(v);
            }
        }
    }

    /// Sets how the chunked passes run (speed only).
    pub fn with_execution(mut self, exec: Execution) -> Self {
        self.exec = exec;
        self
    }

    /// Gathers one column.
    ///
    /// # Errors
    /// [`AncestorError`] if an ancestor is out of range of the column; the column is then
    /// unchanged.
    pub fn gather(
        &mut self,
        ancestors: &[u32],
        column: &mut Vec<f64>,
    ) -> Result<(), AncestorError> {
        self.gather_columns(ancestors, &mut [column])
    }

    /// Gathers every column by the same ancestors.
    ///
    /// # Errors
    /// [`AncestorError`] if an ancestor is out of range of the shortest column; every column is
    /// then unchanged.
    pub fn gather_columns(
        &mut self,
        ancestors: &[u32],
        columns: &mut [&mut Vec<f64>],
    ) -> Result<(), AncestorError> {
        let len = columns.iter().map(|c| c.len()).min().unwrap_or(0);
        let n_out = ancestors.len();
        let exec = self.exec;
        let par = exec.parallel_for(n_out);
        if !columns.is_empty() {
            check_ancestors(par, ancestors, len)?;
        }
        for column in columns.iter_mut() {
            self.spare.resize(n_out, 0.0);
            gather_into(&exec, par, ancestors, &column[..len], &mut self.spare);
            std::mem::swap(&mut self.spare, *column);
        }
        Ok(())
    }
}

/// `out[m] = src[ancestors[m]]` over output chunks (in parallel when `par`). Every ancestor
/// must be `< src.len()` (the callers check it, or took the ancestors from a merge).
pub(crate) fn gather_into(
    exec: &Execution,
    par: bool,
    ancestors: &[u32],
    src: &[f64],
    out: &mut [f64],
) {
    // An empty `src` comes only with no outputs (nothing to gather, the closure never runs).
    let last = src.len().saturating_sub(1);
    for_each_chunk_mut(exec, par, out, |_, m0, out| {
        let anc = &ancestors[m0..m0 + out.len()];
        // Every ancestor is ≤ last, so the `min` changes nothing; it lets the compiler drop
        // the bounds check. LLVM keeps the loop scalar loads and stores even under `dispatch`
        // (no gather instruction in the `mcl` or `resample` bench binaries, ninth session);
        // values are moved, never computed.
        mcl_math::dispatch(
            #[inline(always)]
            || {
                for (o, &a) in out.iter_mut().zip(anc) {
                    *o = src[(a as usize).min(last)];
                }
            },
        );
    });
}

/// The first ancestor `≥ len`, if any.
fn check_ancestors(par: bool, ancestors: &[u32], len: usize) -> Result<(), AncestorError> {
    let bad = |&a: &u32| a as usize >= len;
    // Per chunk of 8192 ancestors, the first bad position; the minimum over chunks is exact
    // and order-free, and the parallel reduction allocates nothing.
    const CHECK_CHUNK: usize = 8192;
    // The chunk's largest ancestor first (a branch-free reduction that vectorises), the
    // position only when there is something to find.
    let first_bad = |(c, chunk): (usize, &[u32])| {
        let max = chunk.iter().fold(0u32, |m, &a| m.max(a));
        if (max as usize) < len {
            return None;
        }
        chunk.iter().position(bad).map(|j| c * CHECK_CHUNK + j)
    };
    #[cfg(feature = "parallel")]
    let found = if par {
        use rayon::prelude::*;
        ancestors
            .par_chunks(CHECK_CHUNK)
            .enumerate()
            .filter_map(first_bad)
            .min()
    } else {
        ancestors
            .chunks(CHECK_CHUNK)
            .enumerate()
            .find_map(first_bad)
    };
    #[cfg(not(feature = "parallel"))]
    let found = {
        let _ = par;
        ancestors
            .chunks(CHECK_CHUNK)
            .enumerate()
            .find_map(first_bad)
    };
    match found {
        Some(position) => Err(AncestorError {
            position,
            ancestor: ancestors[position],
            len,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathers_and_reuses_the_spare() {
        let mut x: Vec<f64> = (0..10).map(f64::from).collect();
        let mut y: Vec<f64> = (0..10).map(|i| f64::from(i) * 10.0).collect();
        let mut t: Vec<f64> = (0..10).map(|i| -f64::from(i)).collect();
        let anc = [9, 9, 3, 3, 3, 0, 1, 2, 5, 5];
        let mut g = SoaGather::with_capacity(10);
        g.gather_columns(&anc, &mut [&mut x, &mut y, &mut t])
            .unwrap();
        let expect: Vec<f64> = anc.iter().map(|&a| f64::from(a)).collect();
        assert_eq!(x, expect);
        assert_eq!(y, expect.iter().map(|v| v * 10.0).collect::<Vec<_>>());
        assert_eq!(t, expect.iter().map(|v| -v).collect::<Vec<_>>());
        let before = (x.capacity(), y.capacity(), t.capacity(), g.spare.capacity());
        g.gather_columns(&anc, &mut [&mut x, &mut y, &mut t])
            .unwrap();
        let after = (x.capacity(), y.capacity(), t.capacity(), g.spare.capacity());
        let total = |c: (usize, usize, usize, usize)| c.0 + c.1 + c.2 + c.3;
        assert_eq!(total(before), total(after), "no new buffer");
    }

    #[test]
    fn other_output_count_and_out_of_range() {
        let mut x = vec![1.0, 2.0, 3.0];
        let mut g = SoaGather::new().with_execution(Execution::new().with_chunk_len(2).unwrap());
        g.gather(&[2, 0, 0, 1, 2], &mut x).unwrap();
        assert_eq!(x, [3.0, 1.0, 1.0, 2.0, 3.0]);
        let e = g.gather(&[0, 1, 2, 5, 9], &mut x).unwrap_err();
        assert_eq!(
            e,
            AncestorError {
                position: 3,
                ancestor: 5,
                len: 5
            }
        );
        assert_eq!(x, [3.0, 1.0, 1.0, 2.0, 3.0], "unchanged on error");
    }
}
