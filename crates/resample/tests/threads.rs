//! Thread-count invariance: the same bits at 1, 2 and 8 threads and on the serial path (which
//! is also what the `parallel` feature off runs; `value_stability.rs` pins the same golden
//! values in both builds).

use mcl_resample::{Execution, LogWeights, Normalized, Resampler, Scheme, SoaGather};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Raw log-weights with a wide spread, some −∞, and a few dominant particles.
fn raw_log_weights(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let u: f64 = rand::RngExt::random(&mut rng);
            if i % 97 == 5 {
                f64::NEG_INFINITY
            } else {
                -300.0 * u * u - 1e4
            }
        })
        .collect()
}

/// Normalises, resamples (M outputs) and gathers (x, y, θ); returns every bit that came out.
fn pipeline(
    exec: Execution,
    scheme: Scheme,
    raw: &[f64],
    m: usize,
) -> (Normalized, Vec<u32>, Vec<f64>, Vec<u64>) {
    let mut w = LogWeights::from_log_weights(raw.to_vec()).with_execution(exec);
    // A second accumulation round, so the average of §6.2 is defined.
    let stats0 = w.normalize().expect("valid");
    assert!(stats0.ess >= 1.0);
    let ll: Vec<f64> = (0..raw.len())
        .map(|i| (i as f64 * 1e-3).sin() * 5.0)
        .collect();
    w.accumulate(&ll).expect("lengths");
    let stats = w.normalize().expect("valid");
    let normalised = w.log_weights().to_vec();
    let mut ancestors = vec![0u32; m];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    Resampler::new(scheme)
        .with_execution(exec)
        .resample(&mut w, &mut ancestors, &mut rng)
        .expect("valid");
    let n = raw.len();
    let mut x: Vec<f64> = (0..n).map(|i| i as f64).collect();
    let mut y: Vec<f64> = (0..n).map(|i| -(i as f64)).collect();
    let mut t: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
    SoaGather::new()
        .with_execution(exec)
        .gather_columns(&ancestors, &mut [&mut x, &mut y, &mut t])
        .expect("in range");
    let gathered = x.iter().chain(&y).chain(&t).map(|v| v.to_bits()).collect();
    (stats, ancestors, normalised, gathered)
}

fn bits(n: &Normalized) -> (u64, Option<u64>, u64) {
    (
        n.log_total.to_bits(),
        n.log_mean_likelihood.map(f64::to_bits),
        n.ess.to_bits(),
    )
}

#[test]
fn bit_identical_at_1_2_8_threads_and_serial() -> Result<(), Box<dyn std::error::Error>> {
    let n = 120_001;
    let raw = raw_log_weights(n, 8);
    // Small chunks, so that there are many per pass; and the default.
    let execs = [Execution::new().with_chunk_len(1000)?, Execution::new()];
    for exec in execs {
        for scheme in Scheme::ALL {
            for m in [n, 70_003] {
                let serial = pipeline(exec.serial(), scheme, &raw, m);
                assert!(serial.1.iter().all(|&a| (a as usize) < n));
                let par = exec.with_parallel_threshold(0);
                for threads in [1, 2, 8] {
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads)
                        .build()?;
                    let got = pool.install(|| pipeline(par, scheme, &raw, m));
                    let what = format!(
                        "{scheme}, M = {m}, chunk {}, {threads} threads",
                        exec.chunk_len()
                    );
                    assert_eq!(bits(&got.0), bits(&serial.0), "{what}: normalise");
                    assert_eq!(got.2.len(), serial.2.len());
                    assert!(
                        got.2
                            .iter()
                            .zip(&serial.2)
                            .all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{what}: normalised log-weights"
                    );
                    assert!(got.1 == serial.1, "{what}: ancestors");
                    assert!(got.3 == serial.3, "{what}: gather");
                }
            }
        }
    }
    Ok(())
}

#[test]
fn chunk_length_changes_bits_but_not_validity() -> Result<(), Box<dyn std::error::Error>> {
    // The chunk length is part of the value-stability promise: another one gives other bits
    // (other streams), which shows that the chunk, not the thread, owns the randomness.
    let raw = raw_log_weights(50_000, 9);
    let a = pipeline(
        Execution::new().with_chunk_len(1000)?,
        Scheme::Stratified,
        &raw,
        50_000,
    );
    let b = pipeline(
        Execution::new().with_chunk_len(4096)?,
        Scheme::Stratified,
        &raw,
        50_000,
    );
    assert_ne!(a.1, b.1);
    Ok(())
}
