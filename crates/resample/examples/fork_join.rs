//! The cost of rayon's fork-join on a two-thread pool, for the question whether the second
//! thread's loss at N = 1e5 is scheduling (docs/performance.md, eleventh session):
//!
//!     cargo run --release -p mcl-resample --example fork_join
//!
//! Prints, per round, the time of an empty `rayon::join` and of a parallel loop over 49 chunks
//! of 2048 `f64` that does almost nothing (one add per chunk), the shape of a step's passes at
//! N = 1e5, each averaged over 20 000 calls.

use rayon::prelude::*;
use std::time::Instant;

fn main() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("a two-thread pool");
    let mut v = vec![1.0f64; 100_000];
    let calls = 20_000u32;
    pool.install(|| {
        for round in 0..3 {
            let t = Instant::now();
            for _ in 0..calls {
                rayon::join(|| std::hint::black_box(1), || std::hint::black_box(2));
            }
            let join = t.elapsed().as_nanos() as f64 / f64::from(calls);
            let t = Instant::now();
            for _ in 0..calls {
                v.par_chunks_mut(2048).for_each(|c| c[0] += 1.0);
            }
            let pass = t.elapsed().as_nanos() as f64 / f64::from(calls);
            println!("round {round}: empty join {join:.0} ns, 49-chunk parallel pass {pass:.0} ns");
        }
    });
    std::hint::black_box(&v);
}
