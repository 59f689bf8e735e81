//! Statistical tests of `LaneRng::normal_block_f32` and hand checks of `box_muller_f32`
//! (fixed seeds, so deterministic), with the power of each test shown by running it on a
//! deliberately wrong sample, in the style of `tests/normal.rs`.

use mcl_math::{LaneRng, NORMAL_BLOCK_F32, box_muller_f32};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use statrs::distribution::{ContinuousCDF, Normal};

/// n = 2^18 = 262144 draws per KS test.
const N: usize = 1 << 18;

/// KS critical value at α = 1e-3 (asymptotic Kolmogorov: K = sqrt(ln(2/α)/2) = 1.94947):
/// for n = 2^18, D_crit = 1.94947 / 512 = 0.0038076.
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

fn std_normal_cdf() -> impl Fn(f64) -> f64 {
    let nd = Normal::new(0.0, 1.0).unwrap();
    move |x| nd.cdf(x)
}

/// `blocks` blocks of `normal_block_f32`, concatenated, as f64.
fn blocks(seed: u64, blocks: usize) -> Vec<f64> {
    let mut lanes = LaneRng::from_rng(&mut Xoshiro256PlusPlus::seed_from_u64(seed));
    (0..blocks)
        .flat_map(|_| lanes.normal_block_f32())
        .map(f64::from)
        .collect()
}

#[test]
fn ks_critical_value_is_as_written() {
    assert!((ks_critical(N) - 0.003_807_6).abs() < 1e-7);
}

#[test]
fn ks_against_standard_normal_with_power() {
    let z = blocks(20_261_214, N / NORMAL_BLOCK_F32);
    let crit = ks_critical(N);
    let d = ks_statistic(&z, std_normal_cdf());
    println!("normal_block_f32: KS D = {d:.5}, critical {crit:.5} (alpha 1e-3, n = {N})");
    assert!(d < crit, "D = {d} >= {crit}");
    // Power: a 5 % wrong std (sup |Φ(x/1.05) − Φ(x)| = 0.0114, 3 × D_crit) and a mean shifted
    // by 0.02 (sup |Φ(x − 0.02) − Φ(x)| = 0.008, 2 × D_crit) are rejected on the same sample.
    let scaled: Vec<f64> = z.iter().map(|v| 1.05 * v).collect();
    assert!(ks_statistic(&scaled, std_normal_cdf()) > crit);
    let shifted: Vec<f64> = z.iter().map(|v| v + 0.02).collect();
    assert!(ks_statistic(&shifted, std_normal_cdf()) > crit);
}

#[test]
fn ks_per_half_and_radius() {
    // The cos half (positions 0..32) and the sin half (32..64) alone, and R² = z_cos² + z_sin²
    // of each pair against χ²₂ (CDF 1 − exp(−x/2)): checks the radius and that a pair shares it.
    let z = blocks(99, 2 * N / NORMAL_BLOCK_F32);
    let crit = ks_critical(N);
    for (name, lo) in [("cos", 0), ("sin", NORMAL_BLOCK_F32 / 2)] {
        let half: Vec<f64> = z
            .chunks_exact(NORMAL_BLOCK_F32)
            .flat_map(|b| b[lo..lo + NORMAL_BLOCK_F32 / 2].to_vec())
            .collect();
        assert_eq!(half.len(), N);
        let d = ks_statistic(&half, std_normal_cdf());
        println!("normal_block_f32 {name} half: KS D = {d:.5}, critical {crit:.5}");
        assert!(d < crit, "{name}: D = {d}");
    }
    let r2: Vec<f64> = z
        .chunks_exact(NORMAL_BLOCK_F32)
        .flat_map(|b| (0..32).map(move |i| b[i] * b[i] + b[32 + i] * b[32 + i]))
        .take(N)
        .collect();
    let d = ks_statistic(&r2, |x| 1.0 - (-x / 2.0).exp());
    println!("normal_block_f32 R^2 vs chi2_2: KS D = {d:.5}, critical {crit:.5}");
    assert!(d < crit, "radius: D = {d}");
    // Power: R² from a radius 2 % too large (R² · 1.0404) gives sup |F(x/1.0404) − F(x)| =
    // 0.0146 at x = 2, 3.8 × D_crit.
    let wrong: Vec<f64> = r2.iter().map(|v| v * 1.0404).collect();
    assert!(ks_statistic(&wrong, |x| 1.0 - (-x / 2.0).exp()) > crit);
}

#[test]
fn mean_variance_and_tails() {
    let n = 1 << 20;
    let z = blocks(7, n / NORMAL_BLOCK_F32);
    let nf = n as f64;
    let mean = z.iter().sum::<f64>() / nf;
    let var = z.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / nf;
    // 4-sigma bounds under N(0,1): sd(mean) = 1/√n = 0.00098, sd(var) = √(2/n) = 0.00138.
    let (bm, bv) = (4.0 / nf.sqrt(), 4.0 * (2.0 / nf).sqrt());
    println!("normal_block_f32: mean {mean:.5} (bound {bm:.5}), var {var:.5} (bound 1 ± {bv:.5})");
    assert!(mean.abs() < bm, "mean {mean}");
    assert!((var - 1.0).abs() < bv, "var {var}");
    // Power: a mean shift of 0.004 (4.1 sd) or a std 1 % too large (var 1.0201, 14.6 sd) fail.
    assert!((mean + 0.004).abs() >= bm);
    assert!((var * 1.0201 - 1.0).abs() >= bv);
    // Tail frequencies: P(|Z| > 3) = 0.0026998, P(|Z| > 4) = 6.334e-5; binomial 4-sigma bounds.
    for (c, p) in [(3.0, 0.002_699_796), (4.0, 6.334_248e-5)] {
        let k = z.iter().filter(|v| v.abs() > c).count() as f64;
        let sd = (nf * p * (1.0 - p)).sqrt();
        assert!(
            (k - nf * p).abs() < 4.0 * sd,
            "|Z| > {c}: {k} vs {}",
            nf * p
        );
    }
    // The documented bound of the tail.
    assert!(z.iter().all(|v| v.abs() <= 6.763_706));
}

#[test]
fn no_lag1_or_pair_correlation_within_blocks() {
    let n = 1 << 20;
    let z = blocks(11, n / NORMAL_BLOCK_F32);
    // Under independence the sample correlation has sd ≈ 1/√m; bound 4/√m (α ≈ 6e-5 each).
    let corr = |pairs: &[(f64, f64)]| {
        let m = pairs.len() as f64;
        let (ma, mb) = pairs
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0 / m, b + p.1 / m));
        let (mut c, mut va, mut vb) = (0.0, 0.0, 0.0);
        for (x, y) in pairs {
            c += (x - ma) * (y - mb);
            va += (x - ma) * (x - ma);
            vb += (y - mb) * (y - mb);
        }
        (c / (va * vb).sqrt(), 4.0 / m.sqrt())
    };
    // Lag 1 inside each block: (z[j], z[j+1]) for j = 0..63 (63 pairs per block, m = 1.03e6;
    // a true correlation of 0.004 — 4.1 sd — would fail).
    let lag1: Vec<(f64, f64)> = z
        .chunks_exact(NORMAL_BLOCK_F32)
        .flat_map(|b| b.windows(2).map(|w| (w[0], w[1])).collect::<Vec<_>>())
        .collect();
    let (rho, bound) = corr(&lag1);
    println!("normal_block_f32 lag-1 correlation {rho:.5} (bound {bound:.5})");
    assert!(rho.abs() < bound, "lag-1 {rho}");
    // The two members of a pair (same radius), and their squares (non-uniform angle would
    // correlate z0² and z1²).
    let pairs: Vec<(f64, f64)> = z
        .chunks_exact(NORMAL_BLOCK_F32)
        .flat_map(|b| (0..32).map(move |i| (b[i], b[32 + i])))
        .collect();
    let (rho, bound) = corr(&pairs);
    assert!(rho.abs() < bound, "pair {rho}");
    let sq: Vec<(f64, f64)> = pairs.iter().map(|(a, b)| (a * a, b * b)).collect();
    let (rho, bound) = corr(&sq);
    assert!(rho.abs() < bound, "pair squares {rho}");
    // Power: a sample with z[j+1] += 0.01·z[j] (correlation 0.01, 10 sd) is rejected.
    let leaky: Vec<(f64, f64)> = lag1.iter().map(|&(a, b)| (a, b + 0.01 * a)).collect();
    assert!(corr(&leaky).0.abs() >= bound);
}

/// Independent f64 recomputation of `box_muller_f32(word)` from the formula in its docs.
fn reference(word: u64) -> (f64, f64) {
    let k = (word >> 32) as f64;
    let u = (k + 0.5) * 2f64.powi(-32);
    let s = f64::from((word as u32) >> 8) - 8_388_608.0;
    let t = (s + 0.5) * 2f64.powi(-24);
    let r = (-2.0 * u.ln()).sqrt();
    let (sn, cs) = (core::f64::consts::TAU * t).sin_cos();
    (r * cs, r * sn)
}

#[test]
fn box_muller_f32_by_hand() {
    // Words away from U ≈ 1 (where rounding U to f32 dominates, see below): the f32 result is
    // within 5e-7 · max(1, R) of the f64 formula — ln_f32 1 ulp, sqrt ½, sin/cos 1 ulp, the
    // product ½, U rounded to f32 (2^-24 relative, divided by |ln U| ≥ 0.1 here): ≈ 4 ulp.
    for word in [
        0x0000_0000_0000_0000u64, // U = 2^-33: R = sqrt(66 ln 2) = 6.7637, T = −½ + 2^-25
        0x0000_0000_8000_0000,    // T = 2^-25: (≈R, ≈0)
        0x0000_0001_4000_0000,    // k = 1, T = ¼ − ½ + … : (≈0, −R)
        0x8000_0000_C000_0000,    // U = ½ + 2^-33, T = ¼ + 2^-25
        0x1234_5678_9ABC_DEF0,
        0x9E37_79B9_7F4A_7C15,
        0xDEAD_BEEF_0BAD_F00D,
        0xE000_0000_FFFF_FFFF, // U = 0.875, T = ½ − 2^-25
    ] {
        let (z0, z1) = box_muller_f32(word);
        let (r0, r1) = reference(word);
        let tol = 5e-7 * r0.hypot(r1).max(1.0);
        assert!(
            (f64::from(z0) - r0).abs() < tol && (f64::from(z1) - r1).abs() < tol,
            "{word:#x}: ({z0}, {z1}) vs ({r0}, {r1})"
        );
    }
    // The tail bound: k = 0 gives the largest radius, sqrt(66 ln 2) = 6.7637056.
    let (z0, z1) = box_muller_f32(0);
    assert!(
        (f64::from(z0).hypot(f64::from(z1)) - (66.0 * core::f64::consts::LN_2).sqrt()).abs() < 1e-6
    );
    // Near U = 1: k ≥ 2^32 − 2^7 rounds U to 1, R = 0 exactly; k = 2^32 − 2^7 − 1 is the
    // largest k with U < 1 (U = 1 − 2^-24, R = sqrt(−2 ln(1 − 2^-24)) = 3.45e-4).
    assert_eq!(box_muller_f32(0xFFFF_FF80_1234_5678), (0.0, 0.0));
    assert_eq!(box_muller_f32(u64::MAX), (0.0, 0.0));
    let (z0, z1) = box_muller_f32(0xFFFF_FF7F_0000_0000 | 0x8000_0000);
    let want = (2f64 * 2f64.powi(-24)).sqrt();
    assert!(
        (f64::from(z0) - want).abs() < 1e-9 && z1.abs() < 1e-10,
        "{z0} {z1}"
    );
}

#[test]
fn normal_block_f32_layout_and_determinism() {
    let mut a = LaneRng::from_rng(&mut Xoshiro256PlusPlus::seed_from_u64(5));
    let mut b = a.clone();
    let z = a.normal_block_f32();
    let words: Vec<u64> = (0..4).flat_map(|_| b.next_words()).collect();
    for (i, &w) in words.iter().enumerate() {
        let (c, s) = box_muller_f32(w);
        assert_eq!(
            (z[i].to_bits(), z[32 + i].to_bits()),
            (c.to_bits(), s.to_bits()),
            "pair {i}"
        );
    }
    // Exactly four lane steps consumed.
    assert_eq!(a.next_words(), b.next_words());
}
