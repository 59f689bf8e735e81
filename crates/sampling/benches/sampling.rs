//! Criterion bench group `sampling`: per-particle cost of the batch motion update
//! (`MotionModel::sample_batch`) for the velocity and odometry models, 1 thread.
//!
//! `cargo bench -p mcl-sampling --bench sampling -- --warm-up-time 1 --measurement-time 2`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mcl_geometry::Pose2;
use mcl_sampling::{
    MotionModel, OdometryControl, OdometryModel, Precision, VelocityControl, VelocityModel,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

/// A fixed-seed particle cloud spread over a 20 m square and all headings.
fn particles(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    let x = (0..n).map(|_| 20.0 * rng.random::<f64>() - 10.0).collect();
    let y = (0..n).map(|_| 20.0 * rng.random::<f64>() - 10.0).collect();
    let t = (0..n)
        .map(|_| std::f64::consts::PI * (2.0 * rng.random::<f64>() - 1.0))
        .collect();
    (x, y, t)
}

fn bench_model<M: MotionModel>(c: &mut Criterion, name: &str, model: &M, control: &M::Control) {
    let mut group = c.benchmark_group("sampling");
    for &n in &SIZES {
        let (mut x, mut y, mut t) = particles(n);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        group.throughput(Throughput::Elements(n as u64));
        if n >= 100_000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                model.sample_batch(control, &mut x, &mut y, &mut t, &mut rng);
                black_box(&x);
            })
        });
    }
    group.finish();
}

/// The baseline the issue quotes: a plain loop of scalar `sample` calls (rand_distr normals,
/// std `sin_cos`), for comparison in the same run.
fn bench_scalar_loop<M: MotionModel>(
    c: &mut Criterion,
    name: &str,
    model: &M,
    control: &M::Control,
) {
    let mut group = c.benchmark_group("sampling");
    for &n in &[100_000, 1_000_000] {
        let (mut x, mut y, mut t) = particles(n);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        group.throughput(Throughput::Elements(n as u64));
        group.sample_size(10);
        group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
            b.iter(|| {
                for i in 0..x.len() {
                    let p =
                        model.sample(&Pose2::new_unchecked(x[i], y[i], t[i]), control, &mut rng);
                    (x[i], y[i], t[i]) = (p.x(), p.y(), p.theta());
                }
                black_box(&x);
            })
        });
    }
    group.finish();
}

fn sampling(c: &mut Criterion) {
    let odo = OdometryModel::new([0.01, 0.001, 0.01, 0.001]).expect("valid alphas");
    let prev = Pose2::new(0.0, 0.0, 0.1).expect("finite");
    let now = Pose2::new(0.30, 0.12, 0.5).expect("finite");
    let u = OdometryControl::from_poses(&prev, &now);
    bench_model(c, "odometry", &odo, &u);
    // The same model with the single-precision batch sampler (`Precision::Single`).
    let odo_single = odo.with_precision(Precision::Single);
    bench_model(c, "odometry-single", &odo_single, &u);
    bench_scalar_loop(c, "odometry_scalar_loop", &odo, &u);
    let vel = VelocityModel::new([1e-3; 6]).expect("valid alphas");
    let u = VelocityControl::new(1.0, 0.6, 0.1).expect("valid control");
    bench_model(c, "velocity", &vel, &u);
    let vel_single = vel.with_precision(Precision::Single);
    bench_model(c, "velocity-single", &vel_single, &u);
}

criterion_group!(benches, sampling);
criterion_main!(benches);
