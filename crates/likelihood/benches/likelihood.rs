//! Criterion group `likelihood`: the batch form per particle-landmark pair, at N = 1e3..1e6
//! particles and K = 1, 6, 20 detections per frame, one thread. Throughput is N·K elements, so
//! criterion's "elem/s" reads as pairs per second. `robust` (the outlier mixture) and `common`
//! (a bearing error common to the frame, `with_common_bearing`: the residual sums and the
//! per-particle correction) run at K = 6 only.
//!
//! Run: `cargo bench -p mcl-likelihood --bench likelihood -- --warm-up-time 1 --measurement-time 2`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use mcl_geometry::Pose2;
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel, Precision, SensorSpec,
};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;

struct Input {
    map: LandmarkMap,
    frame: Vec<Detection>,
    x: Vec<f64>,
    y: Vec<f64>,
    theta: Vec<f64>,
}

fn input(n: usize, k: usize) -> Input {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    let landmarks: Vec<Landmark> = (0..k.max(20))
        .map(|i| {
            Landmark::new(
                i as u32,
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
            )
        })
        .collect();
    let map = LandmarkMap::new(landmarks).expect("finite, unique");
    let model = LandmarkModel::new(0.1, 0.05).expect("valid");
    let truth = Pose2::new(0.3, -0.2, 0.4).expect("finite");
    let frame = map.landmarks()[..k]
        .iter()
        .map(|l| Detection::known(l.id, model.sample(&truth, l, &mut rng)))
        .collect();
    let x = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let y = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let theta = (0..n).map(|_| rng.random_range(-3.1..3.1)).collect();
    Input {
        map,
        frame,
        x,
        y,
        theta,
    }
}

fn bench(c: &mut Criterion) {
    let plain = LandmarkModel::new(0.1, 0.05).expect("valid");
    let robust = plain
        .clone()
        .with_sensor(SensorSpec::new(20.0, std::f64::consts::TAU, 0.0).expect("valid"))
        .and_then(|m| m.with_robust(0.05))
        .expect("valid");
    let common = plain.clone().with_common_bearing(0.03).expect("valid");
    // The plain model with the single-precision range and bearing (`Precision::Single`).
    let single = plain.clone().with_precision(Precision::Single);
    let mut group = c.benchmark_group("likelihood");
    group.sample_size(10);
    for (name, model) in [
        ("gaussian", &plain),
        ("robust", &robust),
        ("common", &common),
        ("gaussian-single", &single),
    ] {
        for &n in &[1_000usize, 10_000, 100_000, 1_000_000] {
            for &k in &[1usize, 6, 20] {
                if !name.starts_with("gaussian") && k != 6 {
                    continue;
                }
                let inp = input(n, k);
                let mut lw = vec![0.0; n];
                group.throughput(Throughput::Elements((n * k) as u64));
                group.bench_with_input(
                    BenchmarkId::new(format!("{name}/K={k}"), n),
                    &inp,
                    |b, inp| {
                        b.iter(|| {
                            model
                                .accumulate_log_likelihood(
                                    &inp.frame, &inp.map, &inp.x, &inp.y, &inp.theta, &mut lw,
                                )
                                .expect("valid frame");
                            black_box(&mut lw);
                        })
                    },
                );
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
