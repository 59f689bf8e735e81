//! Statistical tests of `fill_standard_normal` (fixed seeds, so deterministic), with the power
//! of each test shown by running it on a deliberately wrong sample.

use mcl_math::{NORMAL_BLOCK, NORMAL_BLOCK_WORDS, box_muller, fill_standard_normal};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use statrs::distribution::{ContinuousCDF, Normal};

/// n = 2^18 = 262144 ≥ 2e5 draws per KS test.
const N: usize = 1 << 18;

/// Kolmogorov–Smirnov critical value at α = 1e-3 for sample size n, from the asymptotic
/// Kolmogorov distribution: P(√n·D > K) ≈ 2·exp(−2K²) = α ⇒ K = sqrt(ln(2/α)/2) = 1.94947.
/// For n = 2^18: D_crit = 1.94947 / 512 = 0.0038076.
fn ks_critical(n: usize) -> f64 {
    let alpha: f64 = 1e-3;
    ((2.0 / alpha).ln() / 2.0).sqrt() / (n as f64).sqrt()
}

/// The KS statistic D = sup |F_n − F| of `sample` against the continuous CDF `cdf`.
fn ks_statistic(sample: &[f64], cdf: impl Fn(f64) -> f64) -> f64 {
    let mut v = sample.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    v.iter().enumerate().fold(0.0f64, |d, (i, &x)| {
        let f = cdf(x);
        d.max((i as f64 + 1.0) / n - f).max(f - i as f64 / n)
    })
}

fn normals(seed: u64, n: usize) -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut z = vec![0.0; n];
    fill_standard_normal(&mut rng, &mut z);
    z
}

fn std_normal_cdf() -> impl Fn(f64) -> f64 {
    let nd = Normal::new(0.0, 1.0).unwrap();
    move |x| nd.cdf(x)
}

#[test]
fn ks_critical_value_is_as_written() {
    assert!((ks_critical(N) - 0.003_807_6).abs() < 1e-7);
}

#[test]
fn ks_against_standard_normal() {
    let z = normals(20_261_214, N);
    let d = ks_statistic(&z, std_normal_cdf());
    let crit = ks_critical(N);
    println!("KS D = {d:.5}, critical {crit:.5} (alpha 1e-3, n = {N})");
    assert!(d < crit, "D = {d} >= {crit}");
}

#[test]
fn ks_has_power_against_a_five_percent_wrong_std() {
    // sup |Φ(x/1.05) − Φ(x)| = 0.0114 at x ≈ ±1.02, three times D_crit: the test rejects.
    let z: Vec<f64> = normals(20_261_214, N).iter().map(|v| 1.05 * v).collect();
    let d = ks_statistic(&z, std_normal_cdf());
    println!("KS D (std 1.05) = {d:.5}, critical {:.5}", ks_critical(N));
    assert!(
        d > ks_critical(N),
        "KS did not reject a 5%-wrong std: D = {d}"
    );
    // And a mean shifted by 0.02 (sup |Φ(x−0.02) − Φ(x)| = 0.008).
    let z: Vec<f64> = normals(5, N).iter().map(|v| v + 0.02).collect();
    assert!(ks_statistic(&z, std_normal_cdf()) > ks_critical(N));
}

#[test]
fn ks_per_lane_class_and_radius() {
    // The cos outputs (block positions 0..16) and the sin outputs (16..32), and within those the
    // angles from low and high word halves, take different code paths: test each class alone.
    let z = normals(99, 4 * N);
    let crit = ks_critical(N);
    for (name, lo, hi) in [
        ("cos/low", 0, 8),
        ("cos/high", 8, 16),
        ("sin/low", 16, 24),
        ("sin/high", 24, 32),
    ] {
        let class: Vec<f64> = z
            .iter()
            .enumerate()
            .filter(|(i, _)| (lo..hi).contains(&(i % NORMAL_BLOCK)))
            .map(|(_, v)| *v)
            .collect();
        assert_eq!(class.len(), N);
        let d = ks_statistic(&class, std_normal_cdf());
        println!("KS D ({name}) = {d:.5}, critical {crit:.5}");
        assert!(d < crit, "{name}: D = {d}");
    }
    // z_cos² + z_sin² of one pair is χ²₂ (exponential with mean 2): checks the radius and that
    // the pair shares it. The CDF is 1 − exp(−x/2).
    let r2: Vec<f64> = z
        .chunks_exact(NORMAL_BLOCK)
        .flat_map(|b| (0..16).map(move |i| b[i] * b[i] + b[16 + i] * b[16 + i]))
        .take(N)
        .collect();
    let d = ks_statistic(&r2, |x| 1.0 - (-x / 2.0).exp());
    println!("KS D (z0^2 + z1^2 vs chi2_2) = {d:.5}, critical {crit:.5}");
    assert!(d < crit, "radius: D = {d}");
}

struct Moments {
    mean: f64,
    var: f64,
    skew: f64,
    exkurt: f64,
}

fn moments(z: &[f64]) -> Moments {
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let m = |k: i32| z.iter().map(|v| (v - mean).powi(k)).sum::<f64>() / n;
    let var = m(2);
    Moments {
        mean,
        var,
        skew: m(3) / var.powf(1.5),
        exkurt: m(4) / (var * var) - 3.0,
    }
}

#[test]
fn moments_match_standard_normal() {
    let n = 1 << 20;
    let z = normals(7, n);
    let m = moments(&z);
    let sn = (n as f64).sqrt();
    // 4-sigma bounds from the sampling distributions under N(0,1): sd(mean) = 1/√n,
    // sd(var) = √(2/n), sd(skew) = √(6/n), sd(excess kurtosis) = √(24/n). With n = 2^20:
    // 0.0039, 0.0055, 0.0096, 0.019.
    println!(
        "mean {:.5} var {:.5} skew {:.5} exkurt {:.5}",
        m.mean, m.var, m.skew, m.exkurt
    );
    assert!(m.mean.abs() < 4.0 / sn, "mean {}", m.mean);
    assert!(
        (m.var - 1.0).abs() < 4.0 * 2f64.sqrt() / sn,
        "var {}",
        m.var
    );
    assert!(m.skew.abs() < 4.0 * 6f64.sqrt() / sn, "skew {}", m.skew);
    assert!(
        m.exkurt.abs() < 4.0 * 24f64.sqrt() / sn,
        "kurtosis {}",
        m.exkurt
    );
    // Power: std 1.05 gives var 1.1025, 19 bounds away; a uniform with the same variance has
    // excess kurtosis −1.2, 60 bounds away.
    let w = moments(&z.iter().map(|v| 1.05 * v).collect::<Vec<_>>());
    assert!((w.var - 1.0).abs() > 4.0 * 2f64.sqrt() / sn);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(8);
    let u: Vec<f64> = (0..n)
        .map(|_| (rng.next_u64() >> 11) as f64 * 2f64.powi(-53) - 0.5)
        .collect();
    assert!(moments(&u).exkurt.abs() > 4.0 * 24f64.sqrt() / sn);

    // Tail frequencies: P(|Z| > 3) = 0.0026998, P(|Z| > 4) = 6.334e-5; binomial 4-sigma bounds.
    for (c, p) in [(3.0, 0.002_699_796), (4.0, 6.334_248e-5)] {
        let k = z.iter().filter(|v| v.abs() > c).count() as f64;
        let sd = (n as f64 * p * (1.0 - p)).sqrt();
        assert!(
            (k - n as f64 * p).abs() < 4.0 * sd,
            "|Z| > {c}: {k} vs {}",
            n as f64 * p
        );
    }
}

#[test]
fn no_correlation_within_pairs_or_between_neighbours() {
    let n = 1 << 20;
    let z = normals(11, n);
    // Under independence the sample correlation has sd ≈ 1/√m; bound 4/√m.
    let corr = |a: &[f64], b: &[f64]| {
        let m = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / m, b.iter().sum::<f64>() / m);
        let cov: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / m;
        let va: f64 = a.iter().map(|x| (x - ma) * (x - ma)).sum::<f64>() / m;
        let vb: f64 = b.iter().map(|y| (y - mb) * (y - mb)).sum::<f64>() / m;
        (cov / (va * vb).sqrt(), 4.0 / m.sqrt())
    };
    let (c0, c1): (Vec<f64>, Vec<f64>) = z
        .chunks_exact(NORMAL_BLOCK)
        .flat_map(|b| (0..16).map(move |i| (b[i], b[16 + i])))
        .unzip();
    let (rho, bound) = corr(&c0, &c1);
    assert!(rho.abs() < bound, "pair correlation {rho}");
    // Squares too: cos and sin of one pair share the radius, so z0² and z1² would correlate if
    // the angle were not uniform (a bug giving angle 2π·T/2 gives corr(z0², z1²) ≠ 0).
    let sq = |v: &[f64]| v.iter().map(|x| x * x).collect::<Vec<_>>();
    let (rho, bound) = corr(&sq(&c0), &sq(&c1));
    assert!(rho.abs() < bound, "pair squared correlation {rho}");
    let (rho, bound) = corr(&z[..n - 1], &z[1..]);
    assert!(rho.abs() < bound, "lag-1 correlation {rho}");
}

#[test]
fn same_seed_same_bits_and_documented_consumption() {
    let a = normals(3, 1000);
    let b = normals(3, 1000);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    // Block-multiple prefixes agree; a partial block consumes a whole block of words.
    let c = normals(3, 992);
    assert!(c.iter().zip(&a).all(|(x, y)| x.to_bits() == y.to_bits()));
    let mut r1 = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut z = vec![0.0; 1000];
    fill_standard_normal(&mut r1, &mut z);
    let mut r2 = Xoshiro256PlusPlus::seed_from_u64(3);
    for _ in 0..NORMAL_BLOCK_WORDS * 1000_usize.div_ceil(NORMAL_BLOCK) {
        r2.next_u64();
    }
    assert_eq!(r1.next_u64(), r2.next_u64());
}

#[test]
fn first_pair_matches_box_muller_computed_with_std() {
    // Independent recomputation of the first pair from the raw words with std ln/sqrt/sin_cos.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(42);
    let words: Vec<u64> = (0..NORMAL_BLOCK_WORDS).map(|_| rng.next_u64()).collect();
    let z = normals(42, NORMAL_BLOCK);
    for i in [0usize, 5, 9, 15] {
        let u = ((words[i] >> 12) as f64 + 0.5) * 2f64.powi(-52);
        let a = if i < 8 {
            words[16 + i % 8] as u32
        } else {
            (words[16 + i % 8] >> 32) as u32
        };
        let t = (a as f64 + 0.5) * 2f64.powi(-32);
        let r = (-2.0 * u.ln()).sqrt();
        let (s, c) = (core::f64::consts::TAU * t).sin_cos();
        // 1e-14: a few ulp of ln, sqrt, the std reference's rounding of 2πt, times |z| ≤ 8.6.
        assert!(
            (z[i] - r * c).abs() < 1e-14 && (z[16 + i] - r * s).abs() < 1e-14,
            "lane {i}"
        );
        assert_eq!(box_muller(words[i], a), (z[i], z[16 + i]));
    }
}
