//! How the chunked passes run: the fixed chunk length, the serial/parallel threshold, and the
//! drivers that run one closure per chunk on rayon's pool or in a plain loop.

use std::fmt;
use std::ops::Range;

#[cfg(feature = "parallel")]
use rayon::prelude::*;

/// How the chunked passes of this crate run.
///
/// Every pass over particles cuts them into chunks of [`chunk_len`](Self::chunk_len)
/// consecutive indices; each chunk computes its own partial result (a sum, a maximum, a range
/// of outputs), and partials are combined in chunk order. The chunk boundaries depend only on
/// the chunk length and the particle count, never on the thread count, so the results are
/// bit-identical at any thread count, below or above the threshold, and with the `parallel`
/// cargo feature off.
///
/// # Parameters
/// * `chunk_len`: particles per chunk, in `1..=`[`MAX_CHUNK_LEN`](Self::MAX_CHUNK_LEN);
///   default [`DEFAULT_CHUNK_LEN`](Self::DEFAULT_CHUNK_LEN). **Changing it changes the bits**
///   of every result (other chunk boundaries, other random streams): it is part of the
///   value-stability promise at its default.
/// * `parallel_threshold`: below this many particles (inputs or outputs, whichever is larger)
///   the passes run serially on the calling thread; default
///   [`DEFAULT_PARALLEL_THRESHOLD`](Self::DEFAULT_PARALLEL_THRESHOLD). It changes speed only.
/// * `serial`: run serially whatever the size. It changes speed only; the tests use it to
///   compare the serial and parallel paths in one binary.
///
/// The defaults come from runs on a 2-core x86-64 VM (the figures and their caveats are in the
/// crate's `NOTES.md`): 8192 was the fastest chunk length at N = 1e5 on 2 threads, and a chunk
/// of 8192 `f64` (64 KiB) stays in L2 between the passes that touch it. The threshold is two
/// chunks, the smallest size with two full chunks to share: `mcl bench --rounds 7` on the
/// idle VM (docs/performance.md, fifth session, has the commands) gave the filter's step a 2-thread speed-up of 1.86–1.92× at N = 16384 and
/// 1.48–1.96× at 24576 with it, against 1.27–1.49× with the earlier four chunks.
///
/// # Example
/// ```
/// use mcl_resample::Execution;
/// let exec = Execution::default().with_parallel_threshold(1 << 20);
/// assert_eq!(exec.chunk_len(), Execution::DEFAULT_CHUNK_LEN);
/// let serial = exec.serial();
/// assert!(serial.is_serial());
/// # Ok::<(), mcl_resample::ExecutionError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Execution {
    chunk_len: usize,
    parallel_threshold: usize,
    serial: bool,
}

/// An invalid [`Execution`] parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ExecutionError {
    /// `chunk_len` is 0 or larger than [`Execution::MAX_CHUNK_LEN`].
    ChunkLen {
        /// The rejected value.
        value: usize,
    },
}

impl fmt::Display for ExecutionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ChunkLen { value } => write!(
                f,
                "chunk_len must be in 1..={}, got {value}",
                Execution::MAX_CHUNK_LEN
            ),
        }
    }
}

impl std::error::Error for ExecutionError {}

impl Default for Execution {
    fn default() -> Self {
        Self {
            chunk_len: Self::DEFAULT_CHUNK_LEN,
            parallel_threshold: Self::DEFAULT_PARALLEL_THRESHOLD,
            serial: false,
        }
    }
}

impl Execution {
    /// The default chunk length (particles per chunk).
    pub const DEFAULT_CHUNK_LEN: usize = 8192;
    /// The default size below which passes run serially.
    pub const DEFAULT_PARALLEL_THRESHOLD: usize = 16_384;
    /// The largest accepted chunk length, 2²⁰. It bounds the round-off of the chunked sums,
    /// which the residual scheme's floor guard relies on (see [`crate::Scheme::Residual`]).
    pub const MAX_CHUNK_LEN: usize = 1 << 20;

    /// The defaults: [`DEFAULT_CHUNK_LEN`](Self::DEFAULT_CHUNK_LEN),
    /// [`DEFAULT_PARALLEL_THRESHOLD`](Self::DEFAULT_PARALLEL_THRESHOLD), not forced serial.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sets the chunk length. This changes the bits of every result.
    ///
    /// # Errors
    /// [`ExecutionError::ChunkLen`] unless `1 <= chunk_len <= MAX_CHUNK_LEN`.
    pub fn with_chunk_len(mut self, chunk_len: usize) -> Result<Self, ExecutionError> {
        if chunk_len == 0 || chunk_len > Self::MAX_CHUNK_LEN {
            return Err(ExecutionError::ChunkLen { value: chunk_len });
        }
        self.chunk_len = chunk_len;
        Ok(self)
    }

    /// Sets the size below which the passes run serially. Speed only.
    pub fn with_parallel_threshold(mut self, parallel_threshold: usize) -> Self {
        self.parallel_threshold = parallel_threshold;
        self
    }

    /// Forces every pass to run serially on the calling thread. Speed only: the results are
    /// bit-identical to the parallel ones.
    pub fn serial(mut self) -> Self {
        self.serial = true;
        self
    }

    /// The chunk length.
    pub fn chunk_len(&self) -> usize {
        self.chunk_len
    }

    /// The size below which passes run serially.
    pub fn parallel_threshold(&self) -> usize {
        self.parallel_threshold
    }

    /// Whether every pass is forced to run serially.
    pub fn is_serial(&self) -> bool {
        self.serial
    }

    /// Whether a pass over `size` items runs on rayon's pool.
    #[inline]
    pub(crate) fn parallel_for(&self, size: usize) -> bool {
        cfg!(feature = "parallel") && !self.serial && size >= self.parallel_threshold
    }

    /// The number of chunks covering `len` items.
    #[inline]
    pub(crate) fn chunks(&self, len: usize) -> usize {
        len.div_ceil(self.chunk_len)
    }

    /// The index range of chunk `c` of `len` items.
    #[inline]
    pub(crate) fn range(&self, c: usize, len: usize) -> Range<usize> {
        let start = c * self.chunk_len;
        start..(start + self.chunk_len).min(len)
    }
}

/// `out[c] = f(c, range of chunk c)` for every chunk of `len` items; `out.len()` must be the
/// chunk count.
pub(crate) fn map_chunks<T, F>(exec: &Execution, par: bool, len: usize, out: &mut [T], f: F)
where
    T: Send,
    F: Fn(usize, Range<usize>) -> T + Sync,
{
    debug_assert_eq!(out.len(), exec.chunks(len));
    #[cfg(feature = "parallel")]
    if par {
        out.par_iter_mut()
            .enumerate()
            .for_each(|(c, o)| *o = f(c, exec.range(c, len)));
        return;
    }
    let _ = par;
    for (c, o) in out.iter_mut().enumerate() {
        *o = f(c, exec.range(c, len));
    }
}

/// `f(start index, group g of data, out[g·G..(g + 1)·G])` for every group of `group`
/// consecutive chunks of `data` (the last group may hold fewer), with the data mutable;
/// `out.len()` must be the chunk count. Chunk boundaries are the execution's, so per-chunk
/// results do not depend on `group`; a group only lets one task work on several chunks at
/// once (several independent add chains in flight instead of one).
pub(crate) fn map_chunk_groups_mut<D, T, F>(
    exec: &Execution,
    par: bool,
    group: usize,
    data: &mut [D],
    out: &mut [T],
    f: F,
) where
    D: Send,
    T: Send,
    F: Fn(usize, &mut [D], &mut [T]) + Sync,
{
    debug_assert_eq!(out.len(), exec.chunks(data.len()));
    let g = exec.chunk_len * group;
    #[cfg(feature = "parallel")]
    if par {
        data.par_chunks_mut(g)
            .zip(out.par_chunks_mut(group))
            .enumerate()
            .for_each(|(k, (d, o))| f(k * g, d, o));
        return;
    }
    let _ = par;
    for (k, (d, o)) in data.chunks_mut(g).zip(out.chunks_mut(group)).enumerate() {
        f(k * g, d, o);
    }
}

/// `f(c, start index, chunk c of data)` for every chunk of `data`.
pub(crate) fn for_each_chunk_mut<D, F>(exec: &Execution, par: bool, data: &mut [D], f: F)
where
    D: Send,
    F: Fn(usize, usize, &mut [D]) + Sync,
{
    let b = exec.chunk_len;
    #[cfg(feature = "parallel")]
    if par {
        data.par_chunks_mut(b)
            .enumerate()
            .for_each(|(c, d)| f(c, c * b, d));
        return;
    }
    let _ = par;
    for (c, d) in data.chunks_mut(b).enumerate() {
        f(c, c * b, d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_len_is_validated() {
        assert!(Execution::new().with_chunk_len(0).is_err());
        assert!(
            Execution::new()
                .with_chunk_len(Execution::MAX_CHUNK_LEN + 1)
                .is_err()
        );
        let e = Execution::new().with_chunk_len(0).unwrap_err();
        assert!(e.to_string().contains("chunk_len") && e.to_string().contains("got 0"));
        assert_eq!(Execution::new().with_chunk_len(3).unwrap().chunk_len(), 3);
    }

    #[test]
    fn ranges_cover_exactly() {
        let exec = Execution::new().with_chunk_len(4).unwrap();
        assert_eq!(exec.chunks(10), 3);
        assert_eq!(exec.range(2, 10), 8..10);
        assert_eq!(exec.chunks(8), 2);
        assert_eq!(exec.chunks(0), 0);
    }

    #[test]
    fn serial_flag_disables_parallel() {
        let exec = Execution::new().with_parallel_threshold(0);
        assert_eq!(exec.parallel_for(10), cfg!(feature = "parallel"));
        assert!(!exec.serial().parallel_for(10));
        assert!(!Execution::new().parallel_for(10));
    }
}
