//! Issue 9's "plain scalar Rust loop": the step workload written the way a Rust user would
//! write it without this library, timed on one thread, to set beside `mcl bench`.
//!
//! ```text
//! cargo run --release --example scalar_step -- [N,N,...] [STEPS]   (defaults: 1000,100000,1000000 and 10)
//! ```
//!
//! The workload is `mcl bench`'s (src/cli/bench.rs): an odometry predict (Probabilistic
//! Robotics table 5.6, alphas 0.05, 0.001, 0.05, 0.01) with `rand_distr`'s normals, K = 6
//! range-bearing log-likelihoods with known correspondence (σ_r 0.1 m, σ_φ 0.05 rad) with std's
//! `sqrt`, `atan2` and `exp`, a log-sum-exp normalisation, and the book's low-variance
//! resampler with a gather into a second buffer, every step. Particles are an array of
//! structs; every buffer is allocated once. Nothing is vectorised by hand and nothing runs in
//! parallel: it is the straightforward code, compiled with the release profile, that the
//! issue's "≈ 180 ns on one thread" describes. Prints one JSON object
//! `{"runs":[{"particles":N,"ns_per_particle_step":...}, ...]}`, each figure the best of three
//! timings.

use std::f64::consts::{PI, TAU};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal, StandardNormal};
use rand_xoshiro::Xoshiro256PlusPlus;

const ALPHAS: [f64; 4] = [0.05, 0.001, 0.05, 0.01];
const SIGMA_R: f64 = 0.1;
const SIGMA_PHI: f64 = 0.05;
const CONTROL: (f64, f64, f64) = (0.02, 0.1, 0.02);
const K: usize = 6;

#[derive(Clone, Copy, Default)]
struct Particle {
    x: f64,
    y: f64,
    theta: f64,
}

fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// Table 5.6: the noisy increments, then the pose update.
fn sample_odometry(p: &mut Particle, rng: &mut Xoshiro256PlusPlus) {
    let (rot1, trans, rot2) = CONTROL;
    let [a1, a2, a3, a4] = ALPHAS;
    let n = |rng: &mut Xoshiro256PlusPlus, var: f64| -> f64 {
        let z: f64 = StandardNormal.sample(rng);
        var.sqrt() * z
    };
    let r1 = rot1 - n(rng, a1 * rot1 * rot1 + a2 * trans * trans);
    let tr = trans - n(rng, a3 * trans * trans + a4 * (rot1 * rot1 + rot2 * rot2));
    let r2 = rot2 - n(rng, a1 * rot2 * rot2 + a2 * trans * trans);
    let heading = p.theta + r1;
    p.x += tr * heading.cos();
    p.y += tr * heading.sin();
    p.theta = wrap(heading + r2);
}

fn log_likelihood(p: &Particle, landmarks: &[(f64, f64)], frame: &[(f64, f64)]) -> f64 {
    let mut ll = 0.0;
    for (&(lx, ly), &(r, b)) in landmarks.iter().zip(frame) {
        let (dx, dy) = (lx - p.x, ly - p.y);
        let er = ((dx * dx + dy * dy).sqrt() - r) / SIGMA_R;
        let eb = wrap(dy.atan2(dx) - p.theta - b) / SIGMA_PHI;
        ll -= 0.5 * (er * er + eb * eb);
    }
    ll
}

struct Filter {
    particles: Vec<Particle>,
    spare: Vec<Particle>,
    log_w: Vec<f64>,
    rng: Xoshiro256PlusPlus,
}

impl Filter {
    fn new(n: usize, seed: u64) -> Self {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let (sx, sy, st) = (
            Normal::new(0.0, 0.1).unwrap(),
            Normal::new(-3.0, 0.1).unwrap(),
            Normal::new(0.0, 0.05).unwrap(),
        );
        let particles = (0..n)
            .map(|_| Particle {
                x: sx.sample(&mut rng),
                y: sy.sample(&mut rng),
                theta: st.sample(&mut rng),
            })
            .collect();
        Self {
            particles,
            spare: vec![Particle::default(); n],
            log_w: vec![0.0; n],
            rng,
        }
    }

    fn step(&mut self, landmarks: &[(f64, f64)], frame: &[(f64, f64)]) {
        for (p, lw) in self.particles.iter_mut().zip(&mut self.log_w) {
            sample_odometry(p, &mut self.rng);
            *lw = log_likelihood(p, landmarks, frame);
        }
        // Log-sum-exp: the weights relative to the largest, then their sum.
        let max = self.log_w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut total = 0.0;
        for lw in &mut self.log_w {
            *lw = (*lw - max).exp();
            total += *lw;
        }
        // The low-variance sampler (table 4.4), the offset in (0, 1/N], the index clamped.
        let n = self.particles.len();
        let step = total / n as f64;
        let mut u = (1.0 - self.rng.random::<f64>()) * step;
        let (mut i, mut c) = (0, self.log_w[0]);
        for out in self.spare.iter_mut() {
            while u > c && i + 1 < n {
                i += 1;
                c += self.log_w[i];
            }
            *out = self.particles[i];
            u += step;
        }
        std::mem::swap(&mut self.particles, &mut self.spare);
    }
}

/// The command line: particle counts and the number of timed steps, or what is wrong with it.
fn parse_args() -> Result<(Vec<usize>, usize), String> {
    let mut args = std::env::args().skip(1);
    let list = args.next().unwrap_or_else(|| "1000,100000,1000000".into());
    let sizes = list
        .split(',')
        .map(|s| match s.parse::<usize>() {
            Ok(n) if n > 0 => Ok(n),
            _ => Err(format!(
                "particle counts `{list}`: `{s}` is not a positive integer"
            )),
        })
        .collect::<Result<Vec<_>, _>>()?;
    let steps = match args.next() {
        None => 10,
        Some(s) => match s.parse::<usize>() {
            Ok(n) if n > 0 => n,
            _ => return Err(format!("steps `{s}`: not a positive integer")),
        },
    };
    Ok((sizes, steps))
}

fn main() {
    let (sizes, steps) = parse_args().unwrap_or_else(|e| {
        eprintln!("scalar_step: {e}");
        std::process::exit(2)
    });
    let landmarks: Vec<(f64, f64)> = (0..K)
        .map(|i| {
            let a = TAU * i as f64 / K as f64;
            (8.0 * a.cos(), 8.0 * a.sin())
        })
        .collect();
    // The frames, from a true path driven with the same model.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let mut truth = Particle {
        x: 0.0,
        y: -3.0,
        theta: 0.0,
    };
    let frames: Vec<Vec<(f64, f64)>> = (0..steps + 1)
        .map(|_| {
            sample_odometry(&mut truth, &mut rng);
            landmarks
                .iter()
                .map(|&(lx, ly)| {
                    let (dx, dy) = (lx - truth.x, ly - truth.y);
                    let r =
                        (dx * dx + dy * dy).sqrt() + SIGMA_R * rng.sample::<f64, _>(StandardNormal);
                    let b = wrap(
                        dy.atan2(dx) - truth.theta
                            + SIGMA_PHI * rng.sample::<f64, _>(StandardNormal),
                    );
                    (r, b)
                })
                .collect()
        })
        .collect();
    let mut runs = Vec::new();
    for &n in &sizes {
        let mut best = f64::INFINITY;
        for round in 0..3 {
            let mut f = Filter::new(n, round);
            f.step(&landmarks, &frames[0]);
            let t0 = Instant::now();
            for z in &frames[1..] {
                f.step(&landmarks, z);
            }
            best = best.min(t0.elapsed().as_secs_f64());
            std::hint::black_box(&f.particles);
        }
        runs.push(format!(
            r#"{{"particles":{n},"ns_per_particle_step":{:.2}}}"#,
            best * 1e9 / (n * steps) as f64
        ));
    }
    println!(r#"{{"runs":[{}]}}"#, runs.join(","));
}
