//! Criterion benches of the full MCL step (issue 6 item 8, issue 9), group `step`: odometry
//! predict (alphas 0.05, 0.001, 0.05, 0.01) + K = 6 range-bearing updates with known
//! correspondence (σ_r 0.1 m, σ_φ 0.05 rad) + log-sum-exp normalise + systematic resample every
//! step, through `ParticleFilter::step`, at N = 1e3, 1e4, 1e5, 1e6 on 1 and 2 threads
//! (`full/<T>t/<N>`), and the stages one by one (`predict`, `update` with the normalisation,
//! `resample`). `Throughput::Elements(N)`: criterion's elements/s is particle-steps per second.
//!
//! Short runs on the shared machine: `cargo bench --bench step -- --warm-up-time 1
//! --measurement-time 2` (add a filter such as `full/2t` to run a subset).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mcl_filter::{FilterConfig, Initialization, ParticleFilter, ResamplePolicy, Scheme};
use mcl_geometry::{Pose2, PoseGaussian};
use mcl_likelihood::{Detection, Landmark, LandmarkMap, LandmarkModel};
use mcl_sampling::{OdometryControl, OdometryModel};
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];
const THREADS: [usize; 2] = [1, 2];
const LANDMARKS: usize = 6;
/// Steps of the closed loop the robot drives; frames repeat with this period, and the
/// noise-free trajectory closes exactly, so the cycle has no jump.
const LOOP: usize = 64;

/// Landmarks on a circle of radius 8 m; the robot drives a circle of radius ≈ 2 m inside it.
struct World {
    motion: OdometryModel,
    sensor: LandmarkModel,
    map: LandmarkMap,
    start: Pose2,
    control: OdometryControl,
    frames: Vec<Vec<Detection>>,
}

fn world() -> World {
    let motion = OdometryModel::new([0.05, 0.001, 0.05, 0.01]).expect("valid alphas");
    let sensor = LandmarkModel::new(0.1, 0.05).expect("valid sigmas");
    let map = LandmarkMap::new(
        (0..LANDMARKS)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / LANDMARKS as f64;
                Landmark::new(i as u32 + 1, 8.0 * a.cos(), 8.0 * a.sin())
            })
            .collect(),
    )
    .expect("valid map");
    let turn = std::f64::consts::PI / LOOP as f64;
    let control = OdometryControl::from_increments(turn, 0.2, turn).expect("finite control");
    let start = Pose2::new(0.0, -2.0, 0.0).expect("finite pose");
    let mut rng = mcl_resample::stream_rng(0x57e9, 0, 0);
    let mut pose = start;
    let mut frames = Vec::new();
    for _ in 0..LOOP {
        let step = Pose2::new_unchecked(0.2 * turn.cos(), 0.2 * turn.sin(), 2.0 * turn);
        pose = pose.compose(&step);
        let mut frame = Vec::new();
        sensor.sample_frame(&pose, &map, &mut rng, &mut frame);
        frames.push(frame);
    }
    World {
        motion,
        sensor,
        map,
        start,
        control,
        frames,
    }
}

fn filter(w: &World, n: usize) -> ParticleFilter<OdometryModel, LandmarkModel> {
    let mut config = FilterConfig::new(n, 7);
    config.scheme = Scheme::Systematic;
    config.policy = ResamplePolicy::always();
    let prior = PoseGaussian::from_variances(w.start, [0.01, 0.01, 0.0025]).expect("prior");
    ParticleFilter::new(
        w.motion,
        w.sensor.clone(),
        config,
        Initialization::Gaussian(prior),
    )
    .expect("valid filter")
}

fn bench_step(c: &mut Criterion) {
    let w = world();
    let mut group = c.benchmark_group("step");
    for &threads in &THREADS {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("thread pool");
        for &n in &SIZES {
            group.throughput(Throughput::Elements(n as u64));
            if n >= 100_000 {
                group.sample_size(10);
            } else {
                group.sample_size(30);
            }
            // Each measurement runs inside the pool (`iter_custom`): calling `install` per
            // iteration would add a cross-thread hand-off to every step.
            let mut f = filter(&w, n);
            let mut t = 0usize;
            group.bench_function(BenchmarkId::new(format!("full/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            t += 1;
                            let r = f.step(&w.control, &w.frames[t % LOOP], &w.map);
                            black_box(r.expect("valid frame"));
                        }
                        start.elapsed()
                    })
                })
            });
            group.bench_function(BenchmarkId::new(format!("predict/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            f.predict(&w.control);
                        }
                        start.elapsed()
                    })
                })
            });
            group.bench_function(BenchmarkId::new(format!("update/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            t += 1;
                            let r = f.update(&w.frames[t % LOOP], &w.map);
                            black_box(r.expect("valid frame"));
                        }
                        start.elapsed()
                    })
                })
            });
            group.bench_function(BenchmarkId::new(format!("resample/{threads}t"), n), |b| {
                b.iter_custom(|iters| {
                    pool.install(|| {
                        let start = Instant::now();
                        for _ in 0..iters {
                            black_box(f.resample());
                        }
                        start.elapsed()
                    })
                })
            });
        }
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(2));
    targets = bench_step
}
criterion_main!(benches);
