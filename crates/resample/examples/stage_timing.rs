//! Runs one stage of the resampling step many times, for `perf stat -e task-clock` (CPU time
//! is robust to other processes sharing the cores, wall time is not).
//!
//! `cargo run --release -p mcl-resample --example stage_timing -- STAGE N ITERS`, STAGE one of
//! `normalize`, `systematic`, `linear` (from linear weights), `gather3`, `step` (systematic + gather), `fused` (the same in one call), `copy` (restore only).

use mcl_resample::{Execution, LogWeights, Resampler, Scheme, SoaGather, stream_rng};
use rand::Rng;
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let stage = args.get(1).map_or("step", |s| s.as_str());
    let n: usize = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000);
    let iters: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(100);
    let scheme: Scheme = args
        .get(4)
        .and_then(|s| s.parse().ok())
        .unwrap_or(Scheme::Systematic);
    let mut rng = stream_rng(0xbe7c, 0, 0);
    let raw: Vec<f64> = (0..n)
        .map(|_| {
            let z = ((rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0;
            -0.5 * z * z
        })
        .collect();
    let exec = if std::env::var_os("MCL_SERIAL").is_some() {
        Execution::new().serial()
    } else {
        Execution::new()
    };
    let mut template = LogWeights::from_log_weights(raw.clone()).with_execution(exec);
    template.normalize().expect("valid");
    let mut w = template.clone();
    let mut ancestors = vec![0u32; n];
    let (mut x, mut y, mut t): (Vec<f64>, Vec<f64>, Vec<f64>) = (
        (0..n).map(|i| i as f64).collect(),
        vec![1.0; n],
        vec![2.0; n],
    );
    let mut gather = SoaGather::with_capacity(n).with_execution(exec);
    let r = Resampler::new(scheme).with_execution(exec);
    let fresh = LogWeights::from_log_weights(raw).with_execution(exec);
    let linear: Vec<f64> = template.log_weights().iter().map(|l| l.exp()).collect();
    for _ in 0..iters {
        match stage {
            "linear" => r
                .ancestors_from_weights(&linear, &mut ancestors, &mut rng)
                .expect("valid"),
            "copy" => w.clone_from(&template),
            "normalize" => {
                w.clone_from(&fresh);
                black_box(w.normalize().expect("valid"));
            }
            "systematic" => {
                w.clone_from(&template);
                r.resample(&mut w, &mut ancestors, &mut rng).expect("valid");
            }
            "fused" => {
                w.clone_from(&template);
                r.resample_gather(
                    &mut w,
                    &mut ancestors,
                    &mut gather,
                    [&mut x, &mut y, &mut t],
                    &mut rng,
                )
                .expect("valid");
            }
            "gather3" => gather
                .gather_columns(&ancestors, &mut [&mut x, &mut y, &mut t])
                .expect("ok"),
            _ => {
                w.clone_from(&template);
                r.resample(&mut w, &mut ancestors, &mut rng).expect("valid");
                gather
                    .gather_columns(&ancestors, &mut [&mut x, &mut y, &mut t])
                    .expect("ok");
            }
        }
    }
    black_box((&x, &ancestors));
}
