//! Benches of the readers, the writer, ground-truth interpolation and command integration.
//! Inputs are generated here from fixed values (no real data needed), at MRCLAM's scale:
//! 58,598 commands, 58,389 ground-truth samples.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mcl_data::{
    CommandIntegrator, GroundTruthTrack, MrclamFlavor, MrclamSource, SourceFile, TimedPose,
    VelocityCommand, native, parse_mrclam, parse_native,
};
use mcl_geometry::Pose2;
use std::hint::black_box;

const N: usize = 58_598;

/// MRCLAM-layout text: 4 comment lines, then `n` rows built by `row(i)`, TAB + padding, CRLF.
fn dat(n: usize, row: impl Fn(usize) -> String) -> Vec<u8> {
    let mut s = String::from("# a\r\n# b\r\n# c\r\n# d\r\n");
    for i in 0..n {
        s.push_str(&row(i));
        s.push_str(" \r\n");
    }
    s.into_bytes()
}

fn bench(c: &mut Criterion) {
    let stamp = |i: usize, step_ms: u64| {
        let t = 1_248_446_188_323u64 + i as u64 * step_ms;
        format!("{}.{:03}", t / 1000, t % 1000)
    };
    let barcodes = dat(20, |i| format!("{:3} \t {:3}", i + 1, i * 3 + 5));
    let landmarks = dat(15, |i| {
        format!("{:3} \t 1.5 \t -2.5 \t 0.00003949 \t 0.00059654", i + 6)
    });
    let odometry = dat(N, |i| format!("{} \t  0.086 \t -0.398", stamp(i, 15)));
    let measurements = dat(3_228, |i| {
        format!(
            "{} \t {:3} \t  1.682 \t  0.032",
            stamp(i / 2 * 2, 270),
            (i % 20) * 3 + 5
        )
    });
    let ground_truth = dat(58_389, |i| {
        format!(
            "{} \t 2.21390910 \t 4.22886590 \t -1.76340000",
            stamp(i, 15)
        )
    });
    let f = |name: &'static str, bytes: &'static [u8]| SourceFile {
        name,
        bytes,
        flavor: MrclamFlavor::Dat,
    };
    let leak = |v: Vec<u8>| -> &'static [u8] { Box::leak(v.into_boxed_slice()) };
    let src = MrclamSource {
        barcodes: f("Barcodes.dat", leak(barcodes)),
        landmarks: f("Landmark_Groundtruth.dat", leak(landmarks)),
        odometry: f("Robot1_Odometry.dat", leak(odometry)),
        measurements: f("Robot1_Measurement.dat", leak(measurements)),
        ground_truth: Some(f("Robot1_Groundtruth.dat", leak(ground_truth))),
    };
    let total_rows = (N + 3_228 + 58_389) as u64;
    let mut g = c.benchmark_group("data");
    g.throughput(Throughput::Elements(total_rows));
    g.bench_function("parse_mrclam_120k_rows", |b| {
        b.iter(|| parse_mrclam(black_box(&src), 1, "bench").map(|(d, _)| d.frames.len()))
    });
    let (dataset, _) = parse_mrclam(&src, 1, "bench").expect("bench input parses");
    let files = native::to_native_files(&dataset).expect("writes");
    g.bench_function("to_native_files_120k_rows", |b| {
        b.iter(|| native::to_native_files(black_box(&dataset)).map(|f| f.len()))
    });
    let get = |n: &str| files.iter().find(|f| f.0 == n).map(|f| f.1.as_slice());
    let nf = native::NativeFiles {
        manifest: get(native::MANIFEST).unwrap_or_default(),
        landmarks: get(native::LANDMARKS).unwrap_or_default(),
        controls: get(native::CONTROLS).unwrap_or_default(),
        measurements: get(native::MEASUREMENTS).unwrap_or_default(),
        ground_truth: get(native::GROUND_TRUTH),
    };
    g.bench_function("parse_native_120k_rows", |b| {
        b.iter(|| parse_native(black_box(&nf)).map(|d| d.frames.len()))
    });

    let samples: Vec<TimedPose> = (0..58_389)
        .map(|i| TimedPose {
            t: i as f64 * 0.0154,
            x: (i as f64 * 1e-3).sin(),
            y: (i as f64 * 1e-3).cos(),
            theta: mcl_geometry::wrap_angle(i as f64 * 1e-2),
        })
        .collect();
    let track = GroundTruthTrack::new(&samples, 0.05).expect("valid track");
    let queries: Vec<f64> = (0..10_000).map(|i| i as f64 * 0.0897).collect();
    g.throughput(Throughput::Elements(queries.len() as u64));
    g.bench_function("ground_truth_at_10k_queries", |b| {
        b.iter(|| {
            queries
                .iter()
                .filter_map(|&t| track.at(t))
                .map(|a| a.pose.x())
                .sum::<f64>()
        })
    });
    let commands: Vec<VelocityCommand> = (0..N)
        .map(|i| VelocityCommand {
            t: i as f64 * 0.015,
            v: 0.086,
            omega: ((i / 500) as f64).sin() * 0.4,
        })
        .collect();
    let integ = CommandIntegrator::new(&commands).expect("valid commands");
    let frame_times: Vec<f64> = (0..2_032).map(|i| i as f64 * 0.43).collect();
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("odometry_poses_58k_commands_2k_frames", |b| {
        b.iter(|| integ.odometry_poses(black_box(&frame_times), Pose2::default()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
