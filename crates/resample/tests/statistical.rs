//! Statistical tests of the four schemes against their exact per-index count distributions
//! (`probrob.md` §5.5, §5.7). Fixed seeds, so they are deterministic; each test states its alpha
//! and critical value, and `*_has_power` tests show that a wrong formula fails them.

mod common;

use common::{Exact, Moments, exact, moments, normalised};
use mcl_resample::{Resampler, Scheme, offspring_counts};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A skewed weight vector of N = 20: an exact 0 (twice, one leading), weights above 1/N, and
/// indices with N·w̃ ≪ 1 (0.002·20/54.15 ≈ 7e-4). No N·w̃ is an integer except the zeros.
const RAW: [f64; 20] = [
    0.0, 5.0, 0.06, 1.0, 2.0, 3.0, 0.5, 8.0, 1.5, 0.3, 2.2, 0.0, 4.0, 0.7, 1.1, 0.9, 6.0, 0.002,
    2.5, 14.388,
];

/// Trials per scheme (§5.7).
const T: usize = 100_000;

/// Bonferroni critical value over ≤ 20 indices at family-wise α ≈ 1e-4 (two-sided normal
/// tail 2·Φ(−4.5) = 6.8e-6 per index, × 20 = 1.4e-4).
const Z_CRIT: f64 = 4.5;

fn run(scheme: Scheme, w: &[f64], m: usize, trials: usize, seed: u64) -> Moments {
    let r = Resampler::new(scheme);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut ancestors = vec![0u32; m];
    let n = w.len();
    moments(
        (0..trials).map(|_| {
            r.ancestors_from_weights(w, &mut ancestors, &mut rng)
                .expect("valid weights");
            offspring_counts(&ancestors, n).expect("ancestors in range")
        }),
        n,
    )
}

/// max_i |z_i| of the means against the exact means and variances; indices with Var_i = 0 must
/// have the exact count in every trial (`None` if one does not).
fn max_mean_z(mo: &Moments, ex: &Exact) -> Option<f64> {
    let mut worst: f64 = 0.0;
    for i in 0..mo.mean.len() {
        let v = ex.var(i);
        if v == 0.0 {
            let c = ex.mean(i);
            if f64::from(mo.min[i]) != c || f64::from(mo.max[i]) != c {
                return None;
            }
        } else {
            let z = (mo.mean[i] - ex.mean(i)) / (v / mo.trials as f64).sqrt();
            worst = worst.max(z.abs());
        }
    }
    Some(worst)
}

/// max_i |s_i² − Var_i| / SE_i over indices with T·Var_i ≥ 100, with
/// SE_i = sqrt((κ4,i + 2 Var_i²)/T), against the variances `var`.
fn max_var_z(mo: &Moments, ex: &Exact, var: impl Fn(usize) -> f64) -> f64 {
    let t = mo.trials as f64;
    let mut worst: f64 = 0.0;
    for i in 0..mo.var.len() {
        let v = ex.var(i);
        if t * v < 100.0 {
            continue; // the normal approximation of s² is poor there (§5.7)
        }
        let se = ((ex.kappa4(i) + 2.0 * v * v) / t).sqrt();
        worst = worst.max((mo.var[i] - var(i)).abs() / se);
    }
    worst
}

#[test]
fn counts_are_unbiased_and_have_the_exact_variance() {
    let w = normalised(&RAW);
    let n = w.len();
    for (k, scheme) in Scheme::ALL.into_iter().enumerate() {
        let ex = exact(scheme, &w, n);
        // The exact description is itself unbiased: E[c_i] = N·w̃_i (tolerance: f64 round-off of
        // sums of ≤ 20 terms of size ≤ 20).
        for i in 0..n {
            assert!((ex.mean(i) - n as f64 * w[i]).abs() < 1e-12, "{scheme} {i}");
        }
        let mo = run(scheme, &w, n, T, 1000 + k as u64);
        let zm = max_mean_z(&mo, &ex).unwrap_or_else(|| panic!("{scheme}: a Var = 0 count varied"));
        assert!(zm < Z_CRIT, "{scheme}: max |z| of the means {zm}");
        let zv = max_var_z(&mo, &ex, |i| ex.var(i));
        assert!(zv < Z_CRIT, "{scheme}: max |z| of the variances {zv}");
        eprintln!("{scheme}: max |z| of the means {zm:.2}, of the variances {zv:.2}");
        // Zero weights are never chosen.
        assert_eq!((mo.max[0], mo.max[11]), (0, 0), "{scheme}");
    }
}

#[test]
fn unequal_input_and_output_counts_are_unbiased() {
    // M ≠ N (KLD changes the particle count): M = 7 from 20, and M = 45 from 20.
    let w = normalised(&RAW);
    for m in [7, 45] {
        for (k, scheme) in Scheme::ALL.into_iter().enumerate() {
            let ex = exact(scheme, &w, m);
            let mo = run(scheme, &w, m, 20_000, 77 + k as u64 + m as u64);
            let zm = max_mean_z(&mo, &ex).unwrap_or_else(|| panic!("{scheme} M={m}"));
            assert!(zm < Z_CRIT, "{scheme} M={m}: max |z| {zm}");
        }
    }
}

#[test]
fn mean_and_variance_checks_have_power() {
    let w = normalised(&RAW);
    let n = w.len();
    let mult = exact(Scheme::Multinomial, &w, n);
    let mo = run(Scheme::Multinomial, &w, n, T, 5);
    // A sampler whose counts had the right mean would pass; one biased by 3 % at every index
    // (for example weights normalised by a sum off by 3 %) fails the mean check.
    let mut biased = exact(Scheme::Multinomial, &w, n);
    for q in &mut biased.q {
        for x in q.iter_mut() {
            *x *= 1.03;
        }
    }
    assert!(max_mean_z(&mo, &biased).is_some_and(|z| z > Z_CRIT));
    // σ passed where a variance belongs fails the variance check...
    let zv = max_var_z(&mo, &mult, |i| mult.var(i).sqrt());
    assert!(zv > Z_CRIT, "σ for σ² not detected: {zv}");
    // ...and so does the stratified variance for multinomial counts (a mixed-up formula).
    let strat = exact(Scheme::Stratified, &w, n);
    let zv = max_var_z(&mo, &mult, |i| strat.var(i));
    assert!(zv > Z_CRIT, "wrong scheme's variance not detected: {zv}");
    // Systematic counts tested against the multinomial variance fail too.
    let sys = run(Scheme::Systematic, &w, n, 20_000, 6);
    let zv = max_var_z(&sys, &mult, |i| mult.var(i));
    assert!(zv > Z_CRIT, "systematic passed as multinomial: {zv}");
}

#[test]
fn variance_ordering_holds_per_index_on_exact_variances() {
    // §5.5: systematic ≤ stratified ≤ multinomial and residual ≤ multinomial, per index, for
    // every weight vector; checked on the exact variances (no sampling). Tolerance 1e-12:
    // round-off of the interval arithmetic; at N·w̃ ≪ 1 systematic and stratified are equal.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let mut vectors = vec![RAW.to_vec()];
    for len in [1, 2, 5, 20, 64] {
        for _ in 0..20 {
            let v: Vec<f64> = (0..len)
                .map(|_| {
                    let u = rand::RngExt::random::<f64>(&mut rng);
                    if u < 0.15 { 0.0 } else { u.powi(3) }
                })
                .collect();
            if v.iter().any(|&x| x > 0.0) {
                vectors.push(v);
            }
        }
    }
    let mut strict_somewhere = false;
    for raw in &vectors {
        let w = normalised(raw);
        for m in [w.len(), 2 * w.len() + 1, 3] {
            let v = |s| {
                let e = exact(s, &w, m);
                (0..w.len()).map(|i| e.var(i)).collect::<Vec<_>>()
            };
            let (mu, st, sy, re) = (
                v(Scheme::Multinomial),
                v(Scheme::Stratified),
                v(Scheme::Systematic),
                v(Scheme::Residual),
            );
            for i in 0..w.len() {
                assert!(
                    sy[i] <= st[i] + 1e-12,
                    "syst > strat at {i} of {raw:?}, M={m}"
                );
                assert!(
                    st[i] <= mu[i] + 1e-12,
                    "strat > mult at {i} of {raw:?}, M={m}"
                );
                assert!(
                    re[i] <= mu[i] + 1e-12,
                    "resid > mult at {i} of {raw:?}, M={m}"
                );
                strict_somewhere |= sy[i] + 1e-3 < st[i] && st[i] + 1e-3 < mu[i];
            }
        }
    }
    assert!(
        strict_somewhere,
        "the orderings were never strict: the test has no power"
    );
}

#[test]
fn exact_variances_by_hand() {
    // N = 4, w̃ = (0.1, 0.2, 0.3, 0.4): N·w̃ = (0.4, 0.8, 1.2, 1.6).
    let w = [0.1, 0.2, 0.3, 0.4];
    let v = |s| {
        let e = exact(s, &w, 4);
        (0..4).map(|i| e.var(i)).collect::<Vec<f64>>()
    };
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
    // multinomial N w(1 − w).
    assert!(close(&v(Scheme::Multinomial), &[0.36, 0.64, 0.84, 0.96]));
    // systematic f(1 − f), f = frac(N w).
    assert!(close(&v(Scheme::Systematic), &[0.24, 0.16, 0.16, 0.24]));
    // stratified: intervals [0,.4), [.4,1.2), [1.2,2.4), [2.4,4) in stratum units.
    // index 1: q = (.6, .2) → .24 + .16 = .40; index 2: q = (.8, .4) → .16 + .24 = .40.
    assert!(close(&v(Scheme::Stratified), &[0.24, 0.40, 0.40, 0.24]));
    // residual: floors (0, 0, 1, 1), R = 2, remainders (.4, .8, .2, .6)/2 over 2 strata:
    // intervals [0,.4), [.4,1.2), [1.2,1.4), [1.4,2) → q = (.4), (.6,.2), (.2), (.6).
    assert!(close(&v(Scheme::Residual), &[0.24, 0.40, 0.16, 0.24]));
}
