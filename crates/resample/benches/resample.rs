//! Criterion benches of mcl-resample, group `resample`: each scheme at N = 1e3..1e6 on 1 and 2
//! threads, resampling normalised log-weights into `u32` ancestors plus the gather of
//! (x, y, θ), as two calls (`+gather`) and fused in one (`+gather-fused`,
//! `Resampler::resample_gather`, what the filter runs); and a breakdown of the systematic step (normalise, ancestors, gather).
//! For systematic also from unnormalised log-weights: `normalize` then `resample_gather`
//! (`+normalize+gather-fused`) against the one call `normalize_resample_gather`
//! (`+normalize-fused`, what the filter runs when the resample is due whatever the ESS).
//!
//! `resample/copy-floor/<T>t/<N>` (next to each systematic entry, same N, threads, pool and
//! untimed weight restore) is the memory-traffic floor of the fused systematic call: a plain
//! chunked parallel copy (rayon, chunks of the execution's chunk length) that moves exactly the
//! bytes that call must move at minimum, and nothing else: it reads the N `f64` log-weights,
//! writes N `u32` ancestors (the identity), and reads the three `f64` columns and writes them
//! into three output columns (swapped in afterwards, as the fused call does), 60 bytes per
//! particle. It computes nothing (the weights are only OR-ed together so that they are read),
//! so a resampler that moves these bytes with ordinary loads and stores cannot be faster than
//! it at the same N and thread count (see crates/resample/NOTES.md, fourth session). The
//! fused call itself moves more (the in-place `exp` writes the weights back as running sums,
//! the merge reads them again and writes the uniform log-weights over them: 84 bytes per
//! particle; since the eleventh session that last write is the merge's, into lines it has
//! just read, not a pass of its own).
//! `resample/copy-floor-nt/<T>t/<N>` (x86-64) is the same copy with streaming stores, which
//! skip reading each written line in first (60 bytes of memory traffic per particle instead of
//! 88); whichever of the two is faster at a size is the floor there.
//!
//! Short runs: `cargo bench -p mcl-resample --bench resample -- --warm-up-time 1
//! --measurement-time 2`. For tuning, `MCL_RESAMPLE_CHUNK` and `MCL_RESAMPLE_THRESHOLD` override
//! the chunk length and the parallel threshold (bench-only knobs).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mcl_resample::{Execution, LogWeights, Resampler, Scheme, SoaGather, stream_rng};
use rand::Rng;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
const THREADS: [usize; 2] = [1, 2];

fn execution() -> Execution {
    let mut exec = Execution::new();
    if let Some(c) = std::env::var("MCL_RESAMPLE_CHUNK")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        exec = exec.with_chunk_len(c).expect("MCL_RESAMPLE_CHUNK in range");
    }
    if let Some(t) = std::env::var("MCL_RESAMPLE_THRESHOLD")
        .ok()
        .and_then(|v| v.parse().ok())
    {
        exec = exec.with_parallel_threshold(t);
    }
    exec
}

/// Normalised log-weights of a Gaussian likelihood over a spread cloud, from a fixed seed.
fn log_weights(n: usize, exec: Execution) -> LogWeights {
    let mut rng = stream_rng(0xbe7c, 0, 0);
    let raw = (0..n)
        .map(|_| {
            let z = ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0;
            -0.5 * z * z
        })
        .collect();
    let mut w = LogWeights::from_log_weights(raw).with_execution(exec);
    w.normalize().expect("finite log-weights");
    w
}

fn columns(n: usize) -> [Vec<f64>; 3] {
    let x = (0..n).map(|i| i as f64).collect();
    let y = (0..n).map(|i| -(i as f64)).collect();
    let t = (0..n).map(|i| (i as f64 * 1e-3).sin()).collect();
    [x, y, t]
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

/// Runs `f` `iters` times on `pool`, restoring `w` from `template` before each run, untimed;
/// returns the time spent in `f`.
fn timed_from(
    pool: &rayon::ThreadPool,
    iters: u64,
    w: &mut LogWeights,
    template: &LogWeights,
    mut f: impl FnMut(&mut LogWeights) + Send,
) -> Duration {
    pool.install(|| {
        let mut total = Duration::ZERO;
        for _ in 0..iters {
            w.clone_from(template);
            let t0 = Instant::now();
            f(w);
            total += t0.elapsed();
        }
        total
    })
}

/// How a copy floor writes: the identity ancestors of a chunk starting at an index, each
/// column's copy, and what ends a chunk.
#[derive(Clone, Copy)]
struct Stores {
    identity: fn(&mut [u32], usize),
    copy: fn(&mut [f64], &[f64]),
    end_chunk: fn(),
}

/// Ordinary stores.
const PLAIN: Stores = Stores {
    identity: |anc, start| {
        for (j, a) in anc.iter_mut().enumerate() {
            *a = (start + j) as u32;
        }
    },
    copy: |dst, src| dst.copy_from_slice(src),
    end_chunk: || {},
};

/// Non-temporal (streaming) stores: the written lines are not read in first, so the memory
/// moves the 60 bytes per particle the floor counts rather than 88 (every ordinary store of a
/// new line reads the line first). x86-64 only (SSE2, always present).
#[cfg(target_arch = "x86_64")]
const STREAMING: Stores = Stores {
    identity: |anc, start| {
        use std::arch::x86_64::{__m128i, _mm_set_epi32, _mm_stream_si128};
        let mut j = 0;
        // Streaming stores need 16-byte alignment: plain stores up to it and after the last.
        while j < anc.len() && !(anc[j..].as_ptr() as usize).is_multiple_of(16) {
            anc[j] = (start + j) as u32;
            j += 1;
        }
        while j + 4 <= anc.len() {
            let v = (start + j) as i32;
            // SAFETY: j + 4 ≤ len; anc + j is 16-byte aligned (above).
            unsafe {
                _mm_stream_si128(
                    anc.as_mut_ptr().add(j).cast::<__m128i>(),
                    _mm_set_epi32(v + 3, v + 2, v + 1, v),
                )
            };
            j += 4;
        }
        for (k, a) in anc.iter_mut().enumerate().skip(j) {
            *a = (start + k) as u32;
        }
    },
    copy: |dst, src| {
        use std::arch::x86_64::{_mm_loadu_pd, _mm_stream_pd};
        let n = dst.len().min(src.len());
        let mut j = 0;
        while j < n && !(dst[j..].as_ptr() as usize).is_multiple_of(16) {
            dst[j] = src[j];
            j += 1;
        }
        while j + 2 <= n {
            // SAFETY: j + 2 ≤ n bounds both accesses; dst + j is 16-byte aligned (above).
            unsafe { _mm_stream_pd(dst.as_mut_ptr().add(j), _mm_loadu_pd(src.as_ptr().add(j))) };
            j += 2;
        }
        dst[j..n].copy_from_slice(&src[j..n]);
    },
    // SAFETY: SSE2 is part of x86-64; orders the chunk's streaming stores before what follows.
    end_chunk: || unsafe { std::arch::x86_64::_mm_sfence() },
};

/// The copy floors the bench runs: name and stores.
fn floors() -> Vec<(&'static str, Stores)> {
    #[allow(unused_mut)]
    let mut v = vec![("copy-floor", PLAIN)];
    #[cfg(target_arch = "x86_64")]
    v.push(("copy-floor-nt", STREAMING));
    v
}

/// The memory-traffic floor of the fused systematic resample + gather (see the file's doc
/// comment): per chunk of `chunk` particles, on the current rayon pool, reads the log-weights
/// (OR-ed together, the result kept from the optimiser), writes the identity into `ancestors`,
/// and copies each column into its spare, with `stores`; then swaps each column with its
/// spare.
fn copy_floor(
    chunk: usize,
    log_w: &[f64],
    ancestors: &mut [u32],
    cols: [&mut Vec<f64>; 3],
    spares: &mut [Vec<f64>; 3],
    stores: Stores,
) {
    use rayon::prelude::*;
    let [x, y, t] = cols;
    let [sx, sy, st] = spares;
    let (src_x, src_y, src_t) = (x.as_slice(), y.as_slice(), t.as_slice());
    ancestors
        .par_chunks_mut(chunk)
        .zip(sx.par_chunks_mut(chunk))
        .zip(sy.par_chunks_mut(chunk))
        .zip(st.par_chunks_mut(chunk))
        .enumerate()
        .for_each(|(c, (((anc, ox), oy), ot))| {
            let r = c * chunk..c * chunk + anc.len();
            let bits = log_w[r.clone()].iter().fold(0u64, |a, l| a | l.to_bits());
            black_box(bits);
            (stores.identity)(anc, r.start);
            (stores.copy)(ox, &src_x[r.clone()]);
            (stores.copy)(oy, &src_y[r.clone()]);
            (stores.copy)(ot, &src_t[r]);
            (stores.end_chunk)();
        });
    std::mem::swap(x, sx);
    std::mem::swap(y, sy);
    std::mem::swap(t, st);
}

fn resample(c: &mut Criterion) {
    let exec = execution();
    let mut g = c.benchmark_group("resample");
    for scheme in Scheme::ALL {
        for threads in THREADS {
            let pool = pool(threads);
            for n in SIZES {
                g.throughput(Throughput::Elements(n as u64));
                let template = log_weights(n, exec);
                let resampler = Resampler::new(scheme).with_execution(exec);
                let mut ancestors = vec![0u32; n];
                let [mut x, mut y, mut t] = columns(n);
                let mut gather = SoaGather::with_capacity(n).with_execution(exec);
                let mut rng = stream_rng(1, 2, 3);
                let mut w = template.clone();
                if scheme == Scheme::Systematic {
                    let mut spares = columns(n);
                    for (name, stores) in floors() {
                        let id = BenchmarkId::new(format!("{name}/{threads}t"), n);
                        g.bench_function(id, |b| {
                            b.iter_custom(|iters| {
                                timed_from(&pool, iters, &mut w, &template, |w| {
                                    copy_floor(
                                        exec.chunk_len(),
                                        w.log_weights(),
                                        &mut ancestors,
                                        [&mut x, &mut y, &mut t],
                                        &mut spares,
                                        stores,
                                    );
                                    black_box(&x);
                                })
                            })
                        });
                    }
                }
                g.bench_function(
                    BenchmarkId::new(format!("{scheme}+gather-fused/{threads}t"), n),
                    |b| {
                        b.iter_custom(|iters| {
                            timed_from(&pool, iters, &mut w, &template, |w| {
                                resampler
                                    .resample_gather(
                                        w,
                                        &mut ancestors,
                                        &mut gather,
                                        [&mut x, &mut y, &mut t],
                                        &mut rng,
                                    )
                                    .expect("valid weights");
                                black_box(&x);
                            })
                        })
                    },
                );
                if scheme == Scheme::Systematic {
                    // Unnormalised: a log-likelihood added to the normalised template.
                    let mut raw = template.clone();
                    let add: Vec<f64> = (0..n).map(|i| -((i % 13) as f64) * 0.5).collect();
                    raw.accumulate(&add).expect("same length");
                    let id =
                        BenchmarkId::new(format!("{scheme}+normalize+gather-fused/{threads}t"), n);
                    g.bench_function(id, |b| {
                        b.iter_custom(|iters| {
                            timed_from(&pool, iters, &mut w, &raw, |w| {
                                w.normalize().expect("valid weights");
                                resampler
                                    .resample_gather(
                                        w,
                                        &mut ancestors,
                                        &mut gather,
                                        [&mut x, &mut y, &mut t],
                                        &mut rng,
                                    )
                                    .expect("valid weights");
                                black_box(&x);
                            })
                        })
                    });
                    let id = BenchmarkId::new(format!("{scheme}+normalize-fused/{threads}t"), n);
                    g.bench_function(id, |b| {
                        b.iter_custom(|iters| {
                            timed_from(&pool, iters, &mut w, &raw, |w| {
                                let norm = resampler
                                    .normalize_resample_gather(
                                        w,
                                        &mut ancestors,
                                        &mut gather,
                                        [&mut x, &mut y, &mut t],
                                        &mut rng,
                                    )
                                    .expect("valid weights");
                                black_box((&x, norm.ess));
                            })
                        })
                    });
                }
                let id = BenchmarkId::new(format!("{scheme}+gather/{threads}t"), n);
                g.bench_function(id, |b| {
                    b.iter_custom(|iters| {
                        timed_from(&pool, iters, &mut w, &template, |w| {
                            resampler
                                .resample(w, &mut ancestors, &mut rng)
                                .expect("valid weights");
                            gather
                                .gather_columns(&ancestors, &mut [&mut x, &mut y, &mut t])
                                .expect("in range");
                            black_box(&x);
                        })
                    })
                });
            }
        }
    }
    g.finish();
}

/// The systematic step at N = 1e5 and 1e6, in parts: normalise, ancestors only, gather only.
fn breakdown(c: &mut Criterion) {
    let exec = execution();
    let mut g = c.benchmark_group("resample-parts");
    for threads in THREADS {
        let pool = pool(threads);
        for n in [100_000, 1_000_000] {
            g.throughput(Throughput::Elements(n as u64));
            let template = log_weights(n, exec);
            let raw: Vec<f64> = template.log_weights().iter().map(|l| l * 3.0).collect();
            let resampler = Resampler::new(Scheme::Systematic).with_execution(exec);
            let mut ancestors = vec![0u32; n];
            let mut rng = stream_rng(1, 2, 3);
            let mut w = template.clone();
            let fresh = LogWeights::from_log_weights(raw).with_execution(exec);
            g.bench_function(BenchmarkId::new(format!("normalize/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    timed_from(&pool, iters, &mut w, &fresh, |w| {
                        black_box(w.normalize().expect("valid"));
                    })
                })
            });
            g.bench_function(BenchmarkId::new(format!("systematic/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    timed_from(&pool, iters, &mut w, &template, |w| {
                        resampler
                            .resample(w, &mut ancestors, &mut rng)
                            .expect("valid");
                    })
                })
            });
            let [mut x, mut y, mut t] = columns(n);
            let mut gather = SoaGather::with_capacity(n).with_execution(exec);
            g.bench_function(BenchmarkId::new(format!("gather3/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let t0 = Instant::now();
                        for _ in 0..iters {
                            gather
                                .gather_columns(&ancestors, &mut [&mut x, &mut y, &mut t])
                                .expect("in range");
                        }
                        t0.elapsed()
                    })
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, resample, breakdown);
criterion_main!(benches);
