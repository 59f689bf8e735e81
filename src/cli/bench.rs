//! `mcl bench`: the "step" workload of issue 9 on synthetic data, timed through the real
//! `ParticleFilter` API.
//!
//! Workload per step: odometry predict (alphas 0.05, 0.001, 0.05, 0.01), K range-bearing
//! updates with known correspondence (σ_r 0.1 m, σ_φ 0.05 rad), log-sum-exp normalisation,
//! systematic resampling every step. Each configuration (N particles, T threads) runs in its own
//! rayon pool of T threads:
//!
//! * **total**: `ParticleFilter::step` (the fused predict + update pass, ESS, resample) over S
//!   steps, after 2 untimed warm-up steps; this gives `ns_per_particle_step` and steps per
//!   second;
//! * **stages**: S more steps with the stages called one by one (`predict`, `update`, which
//!   includes the normalisation, and `resample`), each timed on its own. They add up to a little
//!   more than the total: the fused pass saves one trip through memory, and the stage loop skips
//!   the ESS that `step` reports.
//!
//! `--precision single` runs the same workload with both models in single precision
//! (`mcl_math::Precision::Single`: the likelihood's pair loop, and the odometry sampler's noise
//! and heading, in `f32`; poses and log-weights in `f64`), and the log-weights' exponentials by
//! `mcl_math::exp_single` (`FilterConfig::weight_precision`, as `mcl run` sets it with
//! `measurement.precision = "single"`); the JSON object then also has `"precision": "single"`.
//!
//! `--simd LEVEL` caps the vector level the kernels run at (`mcl_math::SimdLevel::cap`:
//! `baseline`, `avx2` or `avx512`, at most this CPU's), to time a smaller CPU's code path on a
//! larger one; every level gives the same bits. The text output names the level in effect; the
//! JSON object then also has `"simd": LEVEL`.
//!
//! `bytes_per_particle` is `ParticleFilter::buffer_bytes() / N` (every per-particle buffer the
//! filter holds, by capacity); the text output also prints the process's peak RSS.
//!
//! **Rounds.** `--rounds R` measures every configuration R times. A round runs the
//! configurations particle count by particle count, all thread counts of one N back to back
//! (in reverse order every other round), so that the runs a speed-up compares are seconds
//! apart, not minutes: on a shared machine whose speed drifts, the drift then falls on both
//! sides of the ratio. Each figure printed is the median over the rounds, and each speed-up
//! (the 1-thread total over the T-thread total at the same N) is the median of the per-round
//! ratios, with their range; each stage's speed-up likewise (the median of its per-round
//! ratios). The JSON object then also has `"rounds"` and `"speedups"`; with
//! one round (the default) it is exactly `{"runs":[...]}`.

use std::fmt::Write as _;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use mcl_filter::{FilterConfig, Initialization, ParticleFilter, ResamplePolicy, Scheme};
use mcl_geometry::{Pose2, PoseGaussian};
use mcl_likelihood::{Detection, Landmark, LandmarkMap, LandmarkModel, Precision};
use mcl_math::SimdLevel;
use mcl_sampling::{MotionModel, OdometryControl, OdometryModel};

/// Time the full MCL step (predict, K landmark updates, normalise, systematic resample).
///
/// Prints, per configuration, ns per particle-step for each stage and in total, steps per
/// second and bytes per particle, then the largest N that keeps 10, 50 and 100 Hz. Timings are
/// wall-clock on whatever else the machine is running: quote them with the load (`uptime`).
#[derive(Debug, clap::Args)]
pub(crate) struct BenchArgs {
    /// Particle counts, comma-separated.
    #[arg(
        long,
        value_name = "N,...",
        value_delimiter = ',',
        default_value = "1000,10000,100000,1000000"
    )]
    particles: Vec<usize>,
    /// Landmarks seen in every frame (known correspondence).
    #[arg(long, value_name = "K", default_value_t = 6)]
    landmarks: usize,
    /// Thread counts, comma-separated (one rayon pool of that size per configuration).
    #[arg(
        long,
        value_name = "T,...",
        value_delimiter = ',',
        default_value = "1,2"
    )]
    threads: Vec<usize>,
    /// Timed steps per configuration (for the total, and again for the stages).
    #[arg(long, value_name = "S", default_value_t = 20)]
    steps: usize,
    /// Print one JSON object `{"runs":[...]}` instead of the table (with `--rounds` > 1 also
    /// `"rounds"` and `"speedups"`).
    #[arg(long)]
    json: bool,
    /// Measure every configuration R times, interleaved (see the module docs); report medians,
    /// and each speed-up as the median of its per-round ratios.
    #[arg(long, value_name = "R", default_value_t = 1)]
    rounds: usize,
    /// The seed of the synthetic world and of the filter.
    #[arg(long, value_name = "SEED", default_value_t = 1)]
    seed: u64,
    /// The precision of the likelihood's pair loop, of the odometry sampler and of the weights'
    /// exponentials: `double` (the default) or `single` (`mcl_math::Precision::Single` for both
    /// models and the filter's `weight_precision`).
    #[arg(long, value_enum, default_value_t = PrecisionArg::Double)]
    precision: PrecisionArg,
    /// Run the kernels at this vector level, at most: `baseline`, `avx2` or `avx512`
    /// (`mcl_math::SimdLevel::cap`; every level gives the same bits, so only the speed
    /// changes). Default: the widest this CPU has. A level above the CPU's is an error.
    #[arg(long, value_name = "LEVEL")]
    simd: Option<SimdLevel>,
}

/// `--precision`: the values of `mcl_likelihood::Precision`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
enum PrecisionArg {
    /// Every operation in f64.
    Double,
    /// Both models' batch loops in f32, the state in f64.
    Single,
}

impl From<PrecisionArg> for Precision {
    fn from(p: PrecisionArg) -> Self {
        match p {
            PrecisionArg::Double => Precision::Double,
            PrecisionArg::Single => Precision::Single,
        }
    }
}

/// Untimed steps before each measurement (buffers, pools and caches warm up).
const WARM_UP: usize = 2;
/// The most particles a configuration may ask for (the filter's `u32` ancestors allow more;
/// this keeps a typo from asking for terabytes).
const MAX_PARTICLES: usize = 100_000_000;

/// One configuration's figures.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct Run {
    particles: usize,
    threads: usize,
    landmarks: usize,
    ns_per_particle_step: f64,
    predict_ns: f64,
    update_ns: f64,
    resample_ns: f64,
    bytes_per_particle: f64,
    #[serde(skip)]
    steps_per_second: f64,
}

#[derive(serde::Serialize)]
struct Report<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    precision: Option<PrecisionArg>,
    /// The vector level, when `--simd` asked for one.
    #[serde(skip_serializing_if = "Option::is_none")]
    simd: Option<&'static str>,
    runs: &'a [Run],
    #[serde(skip_serializing_if = "Option::is_none")]
    rounds: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    speedups: Option<&'a [Speedup]>,
}

/// The speed-up of T threads over one at N particles: the 1-thread total over the T-thread
/// total, per round, and the median and range of those ratios; and the median of the per-round
/// ratios of each stage.
#[derive(Clone, Copy, Debug, serde::Serialize)]
struct Speedup {
    particles: usize,
    threads: usize,
    median: f64,
    min: f64,
    max: f64,
    predict: f64,
    update: f64,
    resample: f64,
}

/// The median of `v` (non-empty; the mean of the middle two for an even length).
fn median(v: &mut [f64]) -> f64 {
    v.sort_unstable_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// One run per configuration: the median over the rounds of each figure (`rounds[r][c]` is
/// configuration `c` of round `r`; every round has the configurations in the same order).
fn medians(rounds: &[Vec<Run>]) -> Vec<Run> {
    let figure = |c: usize, f: fn(&Run) -> f64| {
        let mut v: Vec<f64> = rounds.iter().map(|r| f(&r[c])).collect();
        median(&mut v)
    };
    (0..rounds[0].len())
        .map(|c| Run {
            ns_per_particle_step: figure(c, |r| r.ns_per_particle_step),
            predict_ns: figure(c, |r| r.predict_ns),
            update_ns: figure(c, |r| r.update_ns),
            resample_ns: figure(c, |r| r.resample_ns),
            steps_per_second: figure(c, |r| r.steps_per_second),
            ..rounds[0][c]
        })
        .collect()
}

/// The speed-up of every thread count but 1 over 1 thread, at every N measured on both.
fn speedups(rounds: &[Vec<Run>]) -> Vec<Speedup> {
    let mut out = Vec::new();
    for (c, one) in rounds[0].iter().enumerate() {
        if one.threads != 1 {
            continue;
        }
        for (d, many) in rounds[0].iter().enumerate() {
            if many.particles != one.particles || many.threads == 1 {
                continue;
            }
            let ratios = |f: fn(&Run) -> f64| -> Vec<f64> {
                rounds.iter().map(|r| f(&r[c]) / f(&r[d])).collect()
            };
            let mut v = ratios(|r| r.ns_per_particle_step);
            let (min, max) = v
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
            out.push(Speedup {
                particles: one.particles,
                threads: many.threads,
                median: median(&mut v),
                min,
                max,
                predict: median(&mut ratios(|r| r.predict_ns)),
                update: median(&mut ratios(|r| r.update_ns)),
                resample: median(&mut ratios(|r| r.resample_ns)),
            });
        }
    }
    out
}

/// The synthetic world: K landmarks on a circle of radius 8 m, a robot driving a slow loop
/// inside it, one frame of K detections per step sampled from the sensor model.
struct World {
    motion: OdometryModel,
    sensor: LandmarkModel,
    map: LandmarkMap,
    start: Pose2,
    controls: Vec<OdometryControl>,
    frames: Vec<Vec<Detection>>,
}

fn world(landmarks: usize, steps: usize, seed: u64, precision: Precision) -> anyhow::Result<World> {
    let motion = OdometryModel::new([0.05, 0.001, 0.05, 0.01]).context("odometry alphas")?;
    // The world is sampled in double precision; the filter's models get `precision`.
    let sensor = LandmarkModel::new(0.1, 0.05).context("sensor sigmas")?;
    let lms = (0..landmarks)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / landmarks as f64;
            Landmark::new(i as u32 + 1, 8.0 * a.cos(), 8.0 * a.sin())
        })
        .collect();
    let map = LandmarkMap::new(lms).context("landmark map")?;
    let start = Pose2::new(0.0, -3.0, 0.0).context("start pose")?;
    let control = OdometryControl::from_increments(0.02, 0.1, 0.02).context("control")?;
    let mut rng = mcl_resample::stream_rng(seed, 0, 0);
    let mut pose = start;
    let (mut controls, mut frames) = (Vec::new(), Vec::new());
    for _ in 0..steps {
        pose = motion.sample(&pose, &control, &mut rng);
        let mut frame = Vec::with_capacity(landmarks);
        sensor.sample_frame(&pose, &map, &mut rng, &mut frame);
        controls.push(control);
        frames.push(frame);
    }
    Ok(World {
        motion: motion.with_precision(precision),
        sensor: sensor.with_precision(precision),
        map,
        start,
        controls,
        frames,
    })
}

fn per_particle_step(d: Duration, particles: usize, steps: usize) -> f64 {
    d.as_secs_f64() * 1e9 / (particles as f64 * steps as f64)
}

/// Runs one configuration on the current thread pool.
fn measure(w: &World, particles: usize, steps: usize, seed: u64) -> anyhow::Result<Run> {
    let mut config = FilterConfig::new(particles, seed);
    config.scheme = Scheme::Systematic;
    config.policy = ResamplePolicy::always();
    // The weights' exponentials follow the likelihood's precision (as `mcl run` does).
    config.weight_precision = w.sensor.precision();
    let prior = PoseGaussian::from_variances(w.start, [0.01, 0.01, 0.0025]).context("prior")?;
    let mut f = ParticleFilter::new(
        w.motion,
        w.sensor.clone(),
        config,
        Initialization::Gaussian(prior),
    )
    .context("building the filter")?;
    let mut t = 0;
    let mut next = || {
        let i = t;
        t += 1;
        (&w.controls[i], w.frames[i].as_slice())
    };
    for _ in 0..WARM_UP {
        let (c, z) = next();
        f.step(c, z, &w.map).context("warm-up step")?;
    }
    let start = Instant::now();
    for _ in 0..steps {
        let (c, z) = next();
        f.step(c, z, &w.map).context("step")?;
    }
    let total = start.elapsed();
    let (mut predict, mut update, mut resample) = (Duration::ZERO, Duration::ZERO, Duration::ZERO);
    for _ in 0..steps {
        let (c, z) = next();
        let t0 = Instant::now();
        f.predict(c);
        let t1 = Instant::now();
        f.update(z, &w.map).context("update")?;
        let t2 = Instant::now();
        f.resample();
        let t3 = Instant::now();
        predict += t1 - t0;
        update += t2 - t1;
        resample += t3 - t2;
    }
    Ok(Run {
        particles,
        threads: rayon::current_num_threads(),
        landmarks: w.map.landmarks().len(),
        ns_per_particle_step: per_particle_step(total, particles, steps),
        predict_ns: per_particle_step(predict, particles, steps),
        update_ns: per_particle_step(update, particles, steps),
        resample_ns: per_particle_step(resample, particles, steps),
        bytes_per_particle: f.buffer_bytes() as f64 / particles as f64,
        steps_per_second: steps as f64 / total.as_secs_f64(),
    })
}

/// Peak resident set size of this process (`VmHWM` of `/proc/self/status`), in bytes.
fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// The largest N that keeps `rate` Hz at the per-particle cost of the largest measured N.
fn max_particles_at(rate: f64, ns_per_particle_step: f64) -> u64 {
    (1e9 / rate / ns_per_particle_step).floor() as u64
}

fn table(runs: &[Run], speedups: &[Speedup], steps: usize, rounds: usize, single: bool) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "step workload: odometry predict + {} range-bearing updates (known ids) + log-sum-exp \
         normalise + systematic resample every step; {steps} timed steps per configuration",
        runs.first().map_or(0, |r| r.landmarks)
    );
    let _ = writeln!(
        s,
        "vector level: {} (this CPU: {}; --simd caps it)",
        SimdLevel::detect(),
        SimdLevel::cpu()
    );
    if single {
        let _ = writeln!(
            s,
            "single precision (--precision single: the likelihood's pair loop and the odometry sampler in f32)"
        );
    }
    if rounds > 1 {
        let _ = writeln!(
            s,
            "medians over {rounds} interleaved rounds (speed-ups: median of the per-round ratios)"
        );
    }
    let _ = writeln!(
        s,
        "{:>10} {:>7} | {:>9} {:>9} {:>9} | {:>9} {:>11} {:>9}",
        "particles", "threads", "predict", "update", "resample", "total", "steps/s", "bytes/N"
    );
    let _ = writeln!(
        s,
        "{:>10} {:>7} | {:>29} | {:>9} {:>11} {:>9}",
        "", "", "ns per particle-step (stages)", "ns/p-step", "", ""
    );
    for r in runs {
        let _ = writeln!(
            s,
            "{:>10} {:>7} | {:>9.2} {:>9.2} {:>9.2} | {:>9.2} {:>11.1} {:>9.1}",
            r.particles,
            r.threads,
            r.predict_ns,
            r.update_ns,
            r.resample_ns,
            r.ns_per_particle_step,
            r.steps_per_second,
            r.bytes_per_particle
        );
    }
    let mut threads: Vec<usize> = runs.iter().map(|r| r.threads).collect();
    threads.sort_unstable();
    threads.dedup();
    for t in threads {
        let Some(big) = runs
            .iter()
            .filter(|r| r.threads == t)
            .max_by_key(|r| r.particles)
        else {
            continue;
        };
        let [a, b, c] =
            [10.0, 50.0, 100.0].map(|hz| max_particles_at(hz, big.ns_per_particle_step));
        let _ = writeln!(
            s,
            "largest N at 10 / 50 / 100 Hz, {t} thread(s): {a} / {b} / {c} (from the cost per \
             particle-step at N = {})",
            big.particles
        );
    }
    for u in speedups {
        let _ = writeln!(
            s,
            "speed-up of {} threads over 1 at N = {}: {:.2}x (per round {:.2}x to {:.2}x); \
             stages: predict {:.2}x, update {:.2}x, resample {:.2}x",
            u.threads, u.particles, u.median, u.min, u.max, u.predict, u.update, u.resample
        );
    }
    let _ = writeln!(
        s,
        "bytes/N = ParticleFilter::buffer_bytes() / N (every per-particle buffer, by capacity)"
    );
    if let Some(rss) = peak_rss() {
        let _ = writeln!(
            s,
            "peak RSS of the process: {:.1} MiB (all configurations, the synthetic world included)",
            rss as f64 / (1024.0 * 1024.0)
        );
    }
    s
}

pub(crate) fn run(args: BenchArgs) -> anyhow::Result<()> {
    if args.particles.is_empty() {
        bail!("--particles needs at least one count");
    }
    if let Some(&n) = args
        .particles
        .iter()
        .find(|&&n| n == 0 || n > MAX_PARTICLES)
    {
        bail!("--particles {n}: each count must be in 1..={MAX_PARTICLES}");
    }
    if args.threads.is_empty() {
        bail!("--threads needs at least one count");
    }
    if let Some(&t) = args.threads.iter().find(|&&t| t == 0 || t > 1024) {
        bail!("--threads {t}: each count must be in 1..=1024");
    }
    if args.landmarks == 0 || args.landmarks > 10_000 {
        bail!("--landmarks {}: must be in 1..=10000", args.landmarks);
    }
    if args.steps == 0 || args.steps > 1_000_000 {
        bail!("--steps {}: must be in 1..=1000000", args.steps);
    }
    if args.rounds == 0 || args.rounds > 1000 {
        bail!("--rounds {}: must be in 1..=1000", args.rounds);
    }
    if let Some(level) = args.simd {
        let cpu = SimdLevel::cpu();
        if level > cpu {
            bail!("--simd {level}: this CPU runs at most {cpu}");
        }
        SimdLevel::cap(level);
    }
    let w = world(
        args.landmarks,
        WARM_UP + 2 * args.steps,
        args.seed,
        args.precision.into(),
    )?;
    let pools = args
        .threads
        .iter()
        .map(|&t| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .with_context(|| format!("--threads {t}: building the thread pool"))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    // Configuration c = (thread index, particle index) in the output order: threads outer.
    let np = args.particles.len();
    let mut rounds = Vec::with_capacity(args.rounds);
    for r in 0..args.rounds {
        let mut runs: Vec<Option<Run>> = vec![None; pools.len() * np];
        for (pi, &n) in args.particles.iter().enumerate() {
            let order: Vec<usize> = if r % 2 == 0 {
                (0..pools.len()).collect()
            } else {
                (0..pools.len()).rev().collect()
            };
            for ti in order {
                runs[ti * np + pi] =
                    Some(pools[ti].install(|| measure(&w, n, args.steps, args.seed))?);
            }
        }
        rounds.push(runs.into_iter().flatten().collect::<Vec<Run>>());
    }
    let runs = medians(&rounds);
    let speedups = speedups(&rounds);
    if args.json {
        let many = args.rounds > 1;
        let report = Report {
            precision: (args.precision == PrecisionArg::Single).then_some(args.precision),
            simd: args.simd.map(SimdLevel::name),
            runs: &runs,
            rounds: many.then_some(args.rounds),
            speedups: many.then_some(&speedups[..]),
        };
        outln!("{}", serde_json::to_string(&report)?);
    } else {
        out!(
            "{}",
            table(
                &runs,
                &speedups,
                args.steps,
                args.rounds,
                args.precision == PrecisionArg::Single
            )
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(particles: usize, threads: usize, total: f64) -> Run {
        Run {
            particles,
            threads,
            landmarks: 6,
            ns_per_particle_step: total,
            predict_ns: total / 4.0,
            update_ns: total / 2.0,
            resample_ns: total / 4.0,
            bytes_per_particle: 60.0,
            steps_per_second: 1e3 / total,
        }
    }

    #[test]
    fn median_of_odd_and_even_lengths() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut [7.0]), 7.0);
    }

    #[test]
    fn medians_and_speedups_by_hand() {
        // Three rounds of (N = 10, 1 thread), (N = 10, 2 threads), (N = 20, 2 threads): the
        // 2-thread run at N = 20 has no 1-thread partner, so it gives no speed-up.
        let rounds = vec![
            vec![run(10, 1, 40.0), run(10, 2, 20.0), run(20, 2, 5.0)],
            vec![run(10, 1, 60.0), run(10, 2, 40.0), run(20, 2, 6.0)],
            vec![run(10, 1, 50.0), run(10, 2, 20.0), run(20, 2, 7.0)],
        ];
        let m = medians(&rounds);
        assert_eq!(m.len(), 3);
        assert_eq!(m[0].ns_per_particle_step, 50.0);
        assert_eq!(m[0].update_ns, 25.0);
        assert_eq!(m[1].ns_per_particle_step, 20.0);
        assert_eq!(m[2].ns_per_particle_step, 6.0);
        assert_eq!((m[2].particles, m[2].threads), (20, 2));
        // Per-round ratios 2.0, 1.5, 2.5: median 2.0, not the ratio of the medians (2.5).
        let s = speedups(&rounds);
        assert_eq!(s.len(), 1);
        assert_eq!((s[0].particles, s[0].threads), (10, 2));
        assert_eq!((s[0].median, s[0].min, s[0].max), (2.0, 1.5, 2.5));
        // The stages are fixed fractions of the total here, so they have the same ratios.
        assert_eq!((s[0].predict, s[0].update, s[0].resample), (2.0, 2.0, 2.0));
        // A stage with ratios of its own: resample 4/1, 3/3, 5/1 per round → median 4.
        let mut rounds = rounds;
        for (r, (one, two)) in [(4.0, 1.0), (3.0, 3.0), (5.0, 1.0)].into_iter().enumerate() {
            rounds[r][0].resample_ns = one;
            rounds[r][1].resample_ns = two;
        }
        assert_eq!(speedups(&rounds)[0].resample, 4.0);
    }
}
