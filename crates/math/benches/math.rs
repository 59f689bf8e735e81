//! Criterion bench group `math`: each function against std, per element, at N = 1e3..1e6
//! (`atan2-f32`: the single-precision `atan2_f32` against `f32::atan2`; `ln-f32`,
//! `sin_cos_turns-f32`, `sin_cos-f32`: the single-precision motion-sampler blocks against the
//! f32 std functions; `normal-block-f32`: `LaneRng::normal_block_f32` against the f64
//! `normal/mcl_lanes`; `exp_single/mcl`: the single-precision weights' `exp_single` in the
//! dispatched loop of `exp/mcl`), and
//! two sketches of the downstream kernels (odometry sampling, landmark likelihood) built on the
//! lane functions, to show the per-particle budget is reachable.
//!
//! `cargo bench -p mcl-math --bench math -- --warm-up-time 1 --measurement-time 2`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mcl_math::{
    NORMAL_BLOCK_F32, SimdLevel, atan2, atan2_f32, dispatch, dispatch_at, exp,
    fill_standard_normal, ln, ln_f32, sin_cos, sin_cos_f32, sin_cos_slice, sin_cos_turns,
    sin_cos_turns_f32, wrap_angle,
};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Runs `f` compiled for the build target's baseline (SSE2 on x86-64): what the slice
/// functions would cost without the runtime dispatch.
#[inline(always)]
fn baseline(f: impl FnOnce()) {
    if dispatch_at(SimdLevel::Baseline, f).is_err() {
        unreachable!("baseline is always supported");
    }
}

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

fn inputs(n: usize, lo: f64, hi: f64, seed: u64) -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n).map(|_| rng.random_range(lo..hi)).collect()
}

fn bench_unary(c: &mut Criterion) {
    let mut g = c.benchmark_group("math");
    for &n in &SIZES {
        g.throughput(Throughput::Elements(n as u64));
        let ang = inputs(
            n,
            -2.0 * std::f64::consts::PI,
            2.0 * std::f64::consts::PI,
            1,
        );
        let pos = inputs(n, 1e-3, 1e3, 2);
        let ex = inputs(n, -50.0, 10.0, 3);
        let (mut o1, mut o2) = (vec![0.0; n], vec![0.0; n]);

        g.bench_function(BenchmarkId::new("sin_cos/mcl", n), |b| {
            b.iter(|| sin_cos_slice(black_box(&ang), &mut o1, &mut o2))
        });
        g.bench_function(BenchmarkId::new("sin_cos/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for ((x, s), c) in black_box(&ang).iter().zip(&mut o1).zip(&mut o2) {
                        (*s, *c) = sin_cos(*x);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos/std", n), |b| {
            b.iter(|| {
                for ((x, s), c) in black_box(&ang).iter().zip(&mut o1).zip(&mut o2) {
                    (*s, *c) = x.sin_cos();
                }
            })
        });
        g.bench_function(BenchmarkId::new("atan2/mcl", n), |b| {
            b.iter(|| mcl_math::atan2_slice(black_box(&ang), black_box(&pos), &mut o1))
        });
        g.bench_function(BenchmarkId::new("atan2/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for ((y, x), o) in black_box(&ang).iter().zip(black_box(&pos)).zip(&mut o1) {
                        *o = atan2(*y, *x);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("atan2/std", n), |b| {
            b.iter(|| {
                for ((y, x), o) in black_box(&ang).iter().zip(black_box(&pos)).zip(&mut o1) {
                    *o = y.atan2(*x);
                }
            })
        });
        // The same inputs in f32 (single-precision mode of the likelihood loop).
        let (ang32, pos32): (Vec<f32>, Vec<f32>) = (
            ang.iter().map(|&v| v as f32).collect(),
            pos.iter().map(|&v| v as f32).collect(),
        );
        let mut o32 = vec![0.0f32; n];
        g.bench_function(BenchmarkId::new("atan2-f32/mcl", n), |b| {
            b.iter(|| mcl_math::atan2_f32_slice(black_box(&ang32), black_box(&pos32), &mut o32))
        });
        g.bench_function(BenchmarkId::new("atan2-f32/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for ((y, x), o) in black_box(&ang32)
                        .iter()
                        .zip(black_box(&pos32))
                        .zip(&mut o32)
                    {
                        *o = atan2_f32(*y, *x);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("atan2-f32/std", n), |b| {
            b.iter(|| {
                for ((y, x), o) in black_box(&ang32)
                    .iter()
                    .zip(black_box(&pos32))
                    .zip(&mut o32)
                {
                    *o = y.atan2(*x);
                }
            })
        });
        // Single-precision motion-sampler blocks: ln_f32 on the ln inputs rounded to f32,
        // sin_cos_turns_f32 on phases ang/2π ∈ (−1, 1), sin_cos_f32 on the headings. `mcl` =
        // the lane function in a loop under `dispatch` (there is no slice form), `std` = the
        // f32 std function per element.
        let turns32: Vec<f32> = ang
            .iter()
            .map(|&v| (v / std::f64::consts::TAU) as f32)
            .collect();
        let mut p32 = vec![0.0f32; n];
        g.bench_function(BenchmarkId::new("ln-f32/mcl", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for (x, o) in black_box(&pos32).iter().zip(&mut o32) {
                            *o = ln_f32(*x);
                        }
                    },
                )
            })
        });
        g.bench_function(BenchmarkId::new("ln-f32/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for (x, o) in black_box(&pos32).iter().zip(&mut o32) {
                        *o = ln_f32(*x);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("ln-f32/std", n), |b| {
            b.iter(|| {
                for (x, o) in black_box(&pos32).iter().zip(&mut o32) {
                    *o = x.ln();
                }
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos_turns-f32/mcl", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for ((t, s), c) in black_box(&turns32).iter().zip(&mut o32).zip(&mut p32) {
                            (*s, *c) = sin_cos_turns_f32(*t);
                        }
                    },
                )
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos_turns-f32/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for ((t, s), c) in black_box(&turns32).iter().zip(&mut o32).zip(&mut p32) {
                        (*s, *c) = sin_cos_turns_f32(*t);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos_turns-f32/mcl_f64", n), |b| {
            // The f64 sin_cos_turns on the same phases (as f64), same dispatch.
            let t64: Vec<f64> = turns32.iter().map(|&v| f64::from(v)).collect();
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for ((t, s), c) in black_box(&t64).iter().zip(&mut o1).zip(&mut o2) {
                            (*s, *c) = sin_cos_turns(*t);
                        }
                    },
                )
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos_turns-f32/std", n), |b| {
            b.iter(|| {
                for ((t, s), c) in black_box(&turns32).iter().zip(&mut o32).zip(&mut p32) {
                    (*s, *c) = (std::f32::consts::TAU * *t).sin_cos();
                }
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos-f32/mcl", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for ((x, s), c) in black_box(&ang32).iter().zip(&mut o32).zip(&mut p32) {
                            (*s, *c) = sin_cos_f32(*x);
                        }
                    },
                )
            })
        });
        g.bench_function(BenchmarkId::new("sin_cos-f32/std", n), |b| {
            b.iter(|| {
                for ((x, s), c) in black_box(&ang32).iter().zip(&mut o32).zip(&mut p32) {
                    (*s, *c) = x.sin_cos();
                }
            })
        });
        g.bench_function(BenchmarkId::new("ln/mcl", n), |b| {
            b.iter(|| mcl_math::ln_slice(black_box(&pos), &mut o1))
        });
        g.bench_function(BenchmarkId::new("ln/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for (x, o) in black_box(&pos).iter().zip(&mut o1) {
                        *o = ln(*x);
                    }
                })
            })
        });
        g.bench_function(BenchmarkId::new("ln/std", n), |b| {
            b.iter(|| {
                for (x, o) in black_box(&pos).iter().zip(&mut o1) {
                    *o = x.ln();
                }
            })
        });
        g.bench_function(BenchmarkId::new("exp/mcl", n), |b| {
            b.iter(|| mcl_math::exp_slice(black_box(&ex), &mut o1))
        });
        g.bench_function(BenchmarkId::new("exp/mcl_baseline", n), |b| {
            b.iter(|| {
                baseline(|| {
                    for (x, o) in black_box(&ex).iter().zip(&mut o1) {
                        *o = exp(*x);
                    }
                })
            })
        });
        // `exp_single` (the single-precision weights' exponential) in the same dispatched loop.
        g.bench_function(BenchmarkId::new("exp_single/mcl", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for (x, o) in black_box(&ex).iter().zip(&mut o1) {
                            *o = mcl_math::exp_single(*x);
                        }
                    },
                )
            })
        });
        g.bench_function(BenchmarkId::new("exp/std", n), |b| {
            b.iter(|| {
                for (x, o) in black_box(&ex).iter().zip(&mut o1) {
                    *o = x.exp();
                }
            })
        });
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
        g.bench_function(BenchmarkId::new("normal/mcl", n), |b| {
            b.iter(|| fill_standard_normal(&mut rng, &mut o1))
        });
        let mut lanes = mcl_math::LaneRng::from_rng(&mut rng);
        g.bench_function(BenchmarkId::new("normal/mcl_lanes", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        for chunk in o1.chunks_exact_mut(mcl_math::NORMAL_BLOCK) {
                            chunk.copy_from_slice(&lanes.normal_block());
                        }
                    },
                )
            })
        });
        // 64 f32 normals per block from 32 words (normal_block_f32) against the f64
        // normal_block above (32 normals from 24 words); the last partial block is filled too.
        let mut lanes32 = mcl_math::LaneRng::from_rng(&mut rng);
        g.bench_function(BenchmarkId::new("normal-block-f32/mcl_lanes", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || {
                        let mut chunks = o32.chunks_exact_mut(NORMAL_BLOCK_F32);
                        for chunk in &mut chunks {
                            chunk.copy_from_slice(&lanes32.normal_block_f32());
                        }
                        let rest = chunks.into_remainder();
                        let blk = lanes32.normal_block_f32();
                        rest.copy_from_slice(&blk[..rest.len()]);
                    },
                )
            })
        });
        g.bench_function(
            BenchmarkId::new("normal-block-f32/mcl_lanes_baseline", n),
            |b| {
                b.iter(|| {
                    baseline(|| {
                        for chunk in o32.chunks_exact_mut(NORMAL_BLOCK_F32) {
                            chunk.copy_from_slice(&lanes32.normal_block_f32());
                        }
                    })
                })
            },
        );
        g.bench_function(BenchmarkId::new("normal/rand_distr", n), |b| {
            b.iter(|| {
                for o in o1.iter_mut() {
                    *o = StandardNormal.sample(&mut rng);
                }
            })
        });
    }
    g.finish();
}

const CHUNK: usize = 256;

/// Odometry-model sampling sketch: 3 normals and one sin_cos per particle, in chunks of 256
/// with the normals drawn into a stack buffer first.
#[inline(always)]
fn odometry(x: &mut [f64], y: &mut [f64], th: &mut [f64], rng: &mut Xoshiro256PlusPlus) {
    let (rot1, trans, rot2) = (0.1, 0.5, -0.05);
    let (s1, s2, s3) = (0.01, 0.02, 0.01);
    let mut z = [0.0; 3 * CHUNK];
    for ((xc, yc), tc) in x
        .chunks_mut(CHUNK)
        .zip(y.chunks_mut(CHUNK))
        .zip(th.chunks_mut(CHUNK))
    {
        let m = xc.len();
        // Stack buffer of 3·CHUNK normals: z1 = z[..CHUNK], z2, z3 the next two thirds.
        fill_standard_normal(rng, &mut z);
        let (z1, rest) = z.split_at(CHUNK);
        let (z2, z3) = rest.split_at(CHUNK);
        // Re-slice everything to length m so the indexing below has no bounds checks (which
        // would stop vectorisation).
        let (z1, z2, z3) = (&z1[..m], &z2[..m], &z3[..m]);
        let (yc, tc) = (&mut yc[..m], &mut tc[..m]);
        for i in 0..m {
            let r1 = rot1 + s1 * z1[i];
            let t = trans + s2 * z2[i];
            let r2 = rot2 + s3 * z3[i];
            let (s, c) = sin_cos(tc[i] + r1);
            xc[i] += t * c;
            yc[i] += t * s;
            tc[i] = wrap_angle(tc[i] + r1 + r2);
        }
    }
}

/// The same with rand_distr's StandardNormal and std sin_cos (the scalar baseline).
fn odometry_std(x: &mut [f64], y: &mut [f64], th: &mut [f64], rng: &mut Xoshiro256PlusPlus) {
    let (rot1, trans, rot2) = (0.1, 0.5, -0.05);
    let (s1, s2, s3) = (0.01, 0.02, 0.01);
    for i in 0..x.len() {
        let z1: f64 = StandardNormal.sample(rng);
        let z2: f64 = StandardNormal.sample(rng);
        let z3: f64 = StandardNormal.sample(rng);
        let r1 = rot1 + s1 * z1;
        let t = trans + s2 * z2;
        let r2 = rot2 + s3 * z3;
        let (s, c) = (th[i] + r1).sin_cos();
        x[i] += t * c;
        y[i] += t * s;
        th[i] = wrap_angle(th[i] + r1 + r2);
    }
}

/// Landmark likelihood sketch for one landmark: range, bearing (atan2), Gaussian log terms.
#[inline(always)]
fn likelihood_one<const FAST: bool>(
    x: &[f64],
    y: &[f64],
    th: &[f64],
    lw: &mut [f64],
    lm: (f64, f64),
    z: (f64, f64),
) {
    let (ir2, ib2) = (-0.5 / (0.1 * 0.1), -0.5 / (0.05 * 0.05));
    let n = x.len();
    // Same length for every slice: no bounds checks in the loop, so it vectorises.
    let (y, th, lw) = (&y[..n], &th[..n], &mut lw[..n]);
    for i in 0..n {
        let dx = lm.0 - x[i];
        let dy = lm.1 - y[i];
        let r = (dx * dx + dy * dy).sqrt();
        let a = if FAST { atan2(dy, dx) } else { dy.atan2(dx) };
        let b = wrap_angle(a - th[i] - z.1);
        let dr = r - z.0;
        lw[i] += ir2 * dr * dr + ib2 * b * b;
    }
}

/// K landmarks, one pass over the particles each.
#[inline(always)]
fn likelihood_all(
    x: &[f64],
    y: &[f64],
    th: &[f64],
    lw: &mut [f64],
    lms: &[(f64, f64)],
    fast: bool,
) {
    for &lm in lms {
        if fast {
            likelihood_one::<true>(x, y, th, lw, lm, (7.0, 0.3));
        } else {
            likelihood_one::<false>(x, y, th, lw, lm, (7.0, 0.3));
        }
    }
}

fn bench_kernels(c: &mut Criterion) {
    let mut g = c.benchmark_group("math");
    for &n in &SIZES {
        let mut x = inputs(n, -10.0, 10.0, 5);
        let mut y = inputs(n, -10.0, 10.0, 6);
        let mut th = inputs(n, -3.1, 3.1, 7);
        let mut lw = vec![0.0; n];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function(BenchmarkId::new("odometry_kernel/mcl", n), |b| {
            b.iter(|| {
                dispatch(
                    #[inline(always)]
                    || odometry(&mut x, &mut y, &mut th, &mut rng),
                )
            })
        });
        g.bench_function(BenchmarkId::new("odometry_kernel/mcl_baseline", n), |b| {
            b.iter(|| baseline(|| odometry(&mut x, &mut y, &mut th, &mut rng)))
        });
        g.bench_function(BenchmarkId::new("odometry_kernel/std", n), |b| {
            b.iter(|| odometry_std(&mut x, &mut y, &mut th, &mut rng))
        });
        let lms = [
            (5.0, 3.0),
            (-4.0, 8.0),
            (9.0, -7.0),
            (-6.0, -2.0),
            (0.5, 12.0),
            (11.0, 1.0),
        ];
        // Throughput: particle-landmark pairs (K = 6 landmarks, one pass each).
        g.throughput(Throughput::Elements(6 * n as u64));
        for (name, fast, level) in [
            ("likelihood_kernel/mcl", true, None),
            (
                "likelihood_kernel/mcl_baseline",
                true,
                Some(SimdLevel::Baseline),
            ),
            ("likelihood_kernel/std", false, Some(SimdLevel::Baseline)),
        ] {
            g.bench_function(BenchmarkId::new(name, n), |b| {
                b.iter(|| match level {
                    None => dispatch(
                        #[inline(always)]
                        || likelihood_all(&x, &y, &th, &mut lw, &lms, fast),
                    ),
                    Some(l) => baseline_or(
                        l,
                        #[inline(always)]
                        || likelihood_all(&x, &y, &th, &mut lw, &lms, fast),
                    ),
                })
            });
        }
    }
    g.finish();
}

#[inline(always)]
fn baseline_or(level: SimdLevel, f: impl FnOnce()) {
    if let Err(f) = dispatch_at(level, f) {
        f()
    }
}

/// The divider's throughput, the floor under every kernel that takes a square root or a
/// division per element: `sqrt`, `div` and both per element (what one landmark pair of the
/// likelihood kernel needs: the range's square root and the division inside `atan2`), in f64
/// and in f32, under [`dispatch`] on L1-resident slices (N = 1000), per element. Nothing else
/// is computed, so no kernel with one square root and one division per element can beat
/// `sqrt+div/f64`.
fn bench_divider(c: &mut Criterion) {
    let mut g = c.benchmark_group("math/divider-floor");
    let n = 1_000;
    g.throughput(Throughput::Elements(n as u64));
    let a = inputs(n, 1e-3, 1e3, 4);
    let b = inputs(n, 1e-3, 1e3, 5);
    let a32: Vec<f32> = a.iter().map(|&v| v as f32).collect();
    let b32: Vec<f32> = b.iter().map(|&v| v as f32).collect();
    per_element(&mut g, "sqrt/f64", &a, &b, |x, _| x.sqrt());
    per_element(&mut g, "div/f64", &a, &b, |x, y| y / x);
    per_element(&mut g, "sqrt+div/f64", &a, &b, |x, y| x.sqrt() + y / x);
    per_element(&mut g, "sqrt+div/f32", &a32, &b32, |x, y| x.sqrt() + y / x);
    g.finish();
}

/// Benches `out[i] = f(a[i], b[i])` under [`dispatch`] as entry `name` of `g`. `f` is inlined
/// into the dispatched loop (a call per element would be compiled for the baseline).
fn per_element<T: Copy + Default>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    a: &[T],
    b: &[T],
    f: impl Fn(T, T) -> T + Copy,
) {
    let mut out = vec![T::default(); a.len()];
    g.bench_function(name, |bch| {
        bch.iter(|| {
            dispatch(
                #[inline(always)]
                || {
                    for ((x, y), o) in black_box(a).iter().zip(b).zip(&mut out) {
                        *o = f(*x, *y);
                    }
                },
            )
        })
    });
}

criterion_group!(benches, bench_unary, bench_kernels, bench_divider);
criterion_main!(benches);
