//! The determinism promise: the same seed gives bit-identical particles and estimates at 1, 2
//! and 8 threads, and with the `parallel` feature off.
//!
//! Within one binary the thread counts are compared directly. Across builds (feature on and
//! off) the comparison goes through a golden digest of the bits: `.ci/run` runs this test once
//! more with `--no-default-features`, and both builds must reproduce the same digest.

mod common;

use common::{arena, filter, motion_model, prior, sensor_model, world};
use mcl_filter::{
    AugmentedConfig, FilterConfig, Initialization, Injection, KldConfig, ParticleFilter,
};
use mcl_likelihood::{LandmarkModel, Precision};
use mcl_resample::ResamplePolicy;
use mcl_sampling::OdometryModel;

/// FNV-1a over the bits of every particle, log-weight and estimate coordinate.
fn digest(f: &ParticleFilter<OdometryModel, LandmarkModel>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |v: f64| {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    let p = f.particles();
    for i in 0..p.len() {
        eat(p.x[i]);
        eat(p.y[i]);
        eat(p.theta[i]);
        eat(f.log_weights()[i]);
    }
    let e = f.estimate().expect("defined estimate");
    for v in [e.mean.x(), e.mean.y(), e.mean.theta(), e.ess] {
        eat(v);
    }
    for c in 0..3 {
        for r in 0..3 {
            eat(e.cov.col(c)[r]);
        }
    }
    h
}

/// 25 steps of three configurations (plain MCL with 10 chunks of particles, Augmented MCL with
/// sensor resetting after a kidnapping, KLD-sampling from a uniform start); one digest each.
fn run_all() -> [u64; 3] {
    let steps = 25;
    let w = world(21, 10, steps, Some(12));
    let prior = prior();
    let mut plain = filter(
        FilterConfig::new(10 * mcl_filter::PARTICLE_CHUNK + 17, 5),
        prior.clone(),
    );
    let mut aug_cfg = FilterConfig::new(3 * mcl_filter::PARTICLE_CHUNK, 6);
    aug_cfg.augmented = Some(AugmentedConfig::new(Injection::SensorResetting {
        fallback: arena(),
    }));
    let mut aug = filter(aug_cfg, prior);
    let mut kld_cfg = FilterConfig::new(20_000, 7);
    kld_cfg.kld = Some(KldConfig::new(0.02, 500, 30_000).expect("valid"));
    let mut kld = filter(kld_cfg, Initialization::Uniform(arena()));
    for t in 0..steps {
        for f in [&mut plain, &mut aug, &mut kld] {
            f.step(&w.controls[t], &w.frames[t], &w.map)
                .expect("valid frame");
        }
    }
    [digest(&plain), digest(&aug), digest(&kld)]
}

/// The plain configuration of [`run_all`] with both models and the weights' exponentials in
/// single precision (`Precision::Single`: the likelihood's pair loop, the odometry sampler and
/// `FilterConfig::weight_precision`, as `mcl run` sets them): its digest, and that of the same
/// with the policy "always" (the fused normalise-and-resample path).
fn run_single() -> [u64; 2] {
    let steps = 25;
    let w = world(21, 10, steps, Some(12));
    let prior = prior();
    let mut cfg = FilterConfig::new(10 * mcl_filter::PARTICLE_CHUNK + 17, 5);
    cfg.weight_precision = Precision::Single;
    let mut always_cfg = cfg;
    always_cfg.policy = ResamplePolicy::always();
    let single = |cfg| {
        ParticleFilter::new(
            motion_model().with_precision(Precision::Single),
            sensor_model().with_precision(Precision::Single),
            cfg,
            prior.clone(),
        )
        .expect("valid filter")
    };
    let (mut plain, mut always) = (single(cfg), single(always_cfg));
    for t in 0..steps {
        for f in [&mut plain, &mut always] {
            f.step(&w.controls[t], &w.frames[t], &w.map)
                .expect("valid frame");
        }
    }
    [digest(&plain), digest(&always)]
}

/// The plain configuration of [`run_all`] with the policy "always", and its Augmented
/// configuration with "every 3 updates": steps whose resample is due take the fused
/// normalise-and-resample path (`Resampler::normalize_resample_gather`). One digest each.
fn run_due() -> [u64; 2] {
    let steps = 25;
    let w = world(21, 10, steps, Some(12));
    let prior = prior();
    let mut cfg = FilterConfig::new(10 * mcl_filter::PARTICLE_CHUNK + 17, 5);
    cfg.policy = ResamplePolicy::always();
    let mut always = filter(cfg, prior.clone());
    let mut aug_cfg = FilterConfig::new(3 * mcl_filter::PARTICLE_CHUNK, 6);
    aug_cfg.policy = ResamplePolicy::every(3).expect("valid");
    aug_cfg.augmented = Some(AugmentedConfig::new(Injection::SensorResetting {
        fallback: arena(),
    }));
    let mut every = filter(aug_cfg, prior);
    for t in 0..steps {
        for f in [&mut always, &mut every] {
            f.step(&w.controls[t], &w.frames[t], &w.map)
                .expect("valid frame");
        }
    }
    [digest(&always), digest(&every)]
}

fn in_pool<T: Send>(threads: usize, run: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
        .install(run)
}

/// The digests on x86-64 Linux. Any change to them is a value-breaking change (CHANGELOG.md).
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
const GOLDEN: Option<[u64; 3]> = Some([
    0xde56_2ddc_d087_8f93,
    0x9792_eb6a_4c3d_32e0,
    0x71ab_7b60_df3f_d4db,
]);
#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
const GOLDEN: Option<[u64; 3]> = None;

/// The digests of [`run_single`] on x86-64 Linux. Both are the digest this test had before
/// the weights' exponentials moved to `exp_single` (fourteenth session), when it ran the first
/// configuration alone: in these 25 steps neither their 1e-8 nor the fused path moved an
/// ancestor, which is not guaranteed.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
const GOLDEN_SINGLE: Option<[u64; 2]> = Some([0x9241_4b57_1602_4b9c, 0x9241_4b57_1602_4b9c]);
#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
const GOLDEN_SINGLE: Option<[u64; 2]> = None;

/// The digests of [`run_due`] on x86-64 Linux. The first equals [`run_all`]'s plain digest
/// (`GOLDEN[0]`): after those 25 steps the fused path left the same bits as the separate
/// calls with the ESS policy, which is not guaranteed (an ancestor can differ where a uniform
/// falls within round-off of a cumulative weight) and not asserted.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
const GOLDEN_DUE: Option<[u64; 2]> = Some([0xde56_2ddc_d087_8f93, 0x9ab8_98db_d85a_c6f7]);
#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
const GOLDEN_DUE: Option<[u64; 2]> = None;

/// `run` at 1, 2 and 8 threads gives the same digests, and this platform's golden ones if it
/// has them (else says it skipped that part); returns the digests.
fn same_at_any_thread_count<T>(what: &str, run: fn() -> T, golden: Option<T>) -> T
where
    T: PartialEq + std::fmt::Debug + Send,
{
    let one = in_pool(1, run);
    eprintln!("{what} digests: {one:#x?}");
    assert_eq!(one, in_pool(2, run), "{what}: 1 vs 2 threads");
    assert_eq!(one, in_pool(8, run), "{what}: 1 vs 8 threads");
    if let Some(golden) = golden {
        assert_eq!(
            one, golden,
            "{what}: digest differs from the golden value of this platform"
        );
    } else {
        eprintln!(
            "SKIPPED: {what}: no golden digest for this platform; thread counts still compared"
        );
    }
    one
}

/// Sets below `SMALL_SET`, cut into chunks of `SMALL_CHUNK` (`mcl_filter::chunk_len`), which
/// two threads share from two chunks on: 1000 particles (one full chunk and one of 488, the
/// size of issue 9's small target) in double precision with the ESS policy, and `SMALL_SET − 1`
/// particles (eight chunks, the last one short) in single precision with the policy "always".
/// 25 steps each; one digest each.
fn run_small() -> [u64; 2] {
    use mcl_filter::{SMALL_CHUNK, SMALL_SET, chunk_len};
    assert_eq!(
        (chunk_len(1000), chunk_len(SMALL_SET - 1)),
        (SMALL_CHUNK, SMALL_CHUNK)
    );
    let steps = 25;
    let w = world(21, 10, steps, Some(12));
    let prior = prior();
    let mut plain = filter(FilterConfig::new(1000, 5), prior.clone());
    let mut cfg = FilterConfig::new(SMALL_SET - 1, 8);
    cfg.weight_precision = Precision::Single;
    cfg.policy = ResamplePolicy::always();
    let mut single = ParticleFilter::new(
        motion_model().with_precision(Precision::Single),
        sensor_model().with_precision(Precision::Single),
        cfg,
        prior,
    )
    .expect("valid filter");
    for t in 0..steps {
        plain
            .step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        single
            .step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
    }
    [digest(&plain), digest(&single)]
}

/// The digests of [`run_small`] on x86-64 Linux.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
const GOLDEN_SMALL: Option<[u64; 2]> = Some([0x2d9c_a844_d634_5776, 0x7e1a_2780_a7ca_feeb]);
#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
const GOLDEN_SMALL: Option<[u64; 2]> = None;

/// The promise for small sets, whose chunks are `SMALL_CHUNK` long.
#[test]
fn small_sets_bit_identical_at_any_thread_count() {
    same_at_any_thread_count("small-set", run_small, GOLDEN_SMALL);
}

/// The same promise for steps whose resample is due (the fused normalise-and-resample call).
#[test]
fn due_resample_bit_identical_at_any_thread_count() {
    same_at_any_thread_count("due-resample", run_due, GOLDEN_DUE);
}

/// A step whose resample is due reports the update of the separate calls: `step` (fused)
/// against `predict_update` then `resample` on a twin filter, over 10 steps with the policy
/// "always". On the first step the log-likelihood is the same bit for bit, and so is the ESS
/// (against `ess()`, which recomputes it from the normalised weights); afterwards the particle
/// sets may differ by an ancestor where a uniform fell within round-off, so the ESS is compared
/// within 1e-9 relative: such a swap moves it in the last bits only (a swapped particle lies
/// within round-off of the cumulative weight it replaces), while a wrong normalisation (a
/// missing maximum, the wrong sum) moves it by orders of magnitude more or makes it NaN.
#[test]
fn due_resample_reports_the_separate_normalisation() {
    let steps = 10;
    let w = world(22, 10, steps, Some(12));
    let prior = prior();
    let mut cfg = FilterConfig::new(3 * mcl_filter::PARTICLE_CHUNK + 5, 9);
    cfg.policy = ResamplePolicy::always();
    let mut fused = filter(cfg, prior.clone());
    let mut separate = filter(cfg, prior);
    for t in 0..steps {
        let r = fused
            .step(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        let u = separate
            .predict_update(&w.controls[t], &w.frames[t], &w.map)
            .expect("valid frame");
        let ess = separate.ess();
        separate.resample();
        assert!(r.resampled);
        if t == 0 {
            assert_eq!(format!("{:?}", r.update), format!("{u:?}"));
            assert_eq!(r.ess.to_bits(), ess.to_bits());
        } else {
            assert!(
                (r.ess - ess).abs() <= 1e-9 * ess,
                "step {t}: {} vs {ess}",
                r.ess
            );
        }
        assert_eq!(fused.len(), separate.len());
    }
}

#[test]
fn bit_identical_at_any_thread_count() {
    same_at_any_thread_count("double-precision", run_all, GOLDEN);
}

/// The promise across vector levels: under each `SimdLevel::cap` this CPU allows (SSE2 with
/// the runtime's software `fma`, AVX2 + FMA, AVX-512F: two, four or eight `f64` lanes, and
/// different kernels in the resampler and the RNG), both precisions give the golden digests.
/// The cap holds for the whole process, so the other tests of this file may run at a capped
/// level meanwhile: the promise is that they cannot tell. Levels above this CPU's say so.
/// Power: one rotation changed in the AVX2 build of `LaneRng`'s step alone (a shift of 41 made
/// 40) fails it, at the baseline level, on a CPU whose widest level is AVX2.
#[test]
fn bit_identical_at_every_vector_level() {
    use mcl_math::SimdLevel;
    let cpu = SimdLevel::cpu();
    let (double, single) = (in_pool(2, run_all), in_pool(2, run_single));
    for level in SimdLevel::ALL {
        if level > cpu {
            eprintln!("SKIPPED: vector level {level}: this CPU runs at most {cpu}");
            continue;
        }
        assert_eq!(SimdLevel::cap(level), level);
        assert_eq!(in_pool(2, run_all), double, "double precision at {level}");
        assert_eq!(
            in_pool(2, run_single),
            single,
            "single precision at {level}"
        );
    }
    SimdLevel::cap(SimdLevel::Avx512);
    if let (Some(golden), Some(golden_single)) = (GOLDEN, GOLDEN_SINGLE) {
        assert_eq!(
            (double, single),
            (golden, golden_single),
            "the golden digests"
        );
    }
}

/// The same promise in single precision. Power: its digests differ from the
/// double-precision runs of the same configurations (the single-precision loops ran).
#[test]
fn single_precision_bit_identical_at_any_thread_count() {
    let one = same_at_any_thread_count("single-precision", run_single, GOLDEN_SINGLE);
    assert_ne!(one[0], in_pool(1, run_all)[0], "single vs double precision");
    assert_ne!(
        one[1],
        in_pool(1, run_due)[0],
        "single vs double precision, policy always"
    );
}

/// The per-call and per-block fallbacks for extreme accepted inputs (sixteenth session) in a
/// filter, in single precision: particles 1e20 m out, where the likelihood's `f32` squares would
/// overflow (their blocks run the double-precision kernel), and 4e154 m out, beyond the
/// kernels' 2⁵¹⁰ m (the scalar path rescores them), interleaved with ordinary ones so that
/// blocks of each kind and mixed blocks occur in every chunk; and odometry controls turning by
/// 2e4 rad, past `sin_cos_f32`'s domain (the sampler runs its double-precision kernel).
/// Returns a digest of every particle and log-weight after 6 steps (no estimate: the far
/// particles' covariance exceeds f64 until a resample drops them), and checks that the first
/// update scored the 1e20 m particles finitely, so the test does exercise those paths.
fn run_extreme() -> u64 {
    use mcl_geometry::Pose2;
    use mcl_sampling::OdometryControl;
    let steps = 6;
    let w = world(23, 10, steps, None);
    let n = 3 * mcl_filter::PARTICLE_CHUNK + 301;
    let poses: Vec<Pose2> = (0..n)
        .map(|i| {
            let f = i as f64;
            match (i / 97) % 3 {
                0 => Pose2::new(1e20 + f * 1e5, -1e20, 0.1),
                1 => Pose2::new(0.5 + 1e-4 * f, -0.2, 0.05),
                _ => Pose2::new(4e154, 1e3 * f, -0.3),
            }
            .expect("finite")
        })
        .collect();
    let mut cfg = FilterConfig::new(n, 8);
    cfg.weight_precision = Precision::Single;
    let mut f = ParticleFilter::new(
        motion_model().with_precision(Precision::Single),
        sensor_model().with_precision(Precision::Single),
        cfg,
        Initialization::Particles(poses),
    )
    .expect("valid filter");
    let turn = OdometryControl::from_increments(2e4, 0.3, -2e4).expect("finite");
    f.predict_update(&turn, &w.frames[0], &w.map)
        .expect("valid frame");
    let lw = f.log_weights();
    for i in (0..n).filter(|i| (i / 97) % 3 == 0) {
        assert!(
            lw[i].is_finite(),
            "particle {i} at 1e20 m: log-weight {}",
            lw[i]
        );
    }
    for t in 1..steps {
        let u = if t % 2 == 0 { turn } else { w.controls[t] };
        f.step(&u, &w.frames[t], &w.map).expect("valid frame");
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let p = f.particles();
    for v in
        p.x.iter()
            .chain(&p.y)
            .chain(&p.theta)
            .chain(f.log_weights())
    {
        for b in v.to_bits().to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The digest of [`run_extreme`] on x86-64 Linux (sixteenth session).
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
const GOLDEN_EXTREME: Option<u64> = Some(0xfbe1_07e0_c155_f604);
#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
const GOLDEN_EXTREME: Option<u64> = None;

/// The determinism promise on the fallback paths for extreme inputs ([`run_extreme`]): their
/// choices are made per call (the samplers) and per block of a fixed chunk (the likelihood), so
/// that no thread count can change them.
#[test]
fn extreme_input_fallbacks_bit_identical_at_any_thread_count() {
    same_at_any_thread_count("extreme-input fallbacks", run_extreme, GOLDEN_EXTREME);
}
