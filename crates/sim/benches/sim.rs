//! Benches of the simulator on the bundled scenarios.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mcl_sim::{Scenario, simulate};
use std::hint::black_box;

fn scenario(name: &str) -> Scenario {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data/scenarios")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(path).expect("bundled scenario");
    Scenario::from_toml_str(&text).expect("valid scenario")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    let default = scenario("default");
    g.throughput(Throughput::Elements(1200));
    g.bench_function("default_1200_steps", |b| {
        b.iter(|| simulate(black_box(&default)).map(|d| d.frames.len()))
    });
    // Large world (1,000 landmarks), shortened to 60 s: 600 steps, 300 frames.
    let mut large = scenario("large");
    large.duration = 60.0;
    g.throughput(Throughput::Elements(600));
    g.bench_function("large_600_steps_1000_landmarks", |b| {
        b.iter(|| simulate(black_box(&large)).map(|d| d.frames.len()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
