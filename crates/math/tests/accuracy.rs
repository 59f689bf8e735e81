//! Accuracy of the lane functions against Rust `std` (the platform libm) over their whole input
//! range: dense sweeps, random inputs with fixed seeds (uniform in the value and uniform in the
//! bit pattern, which covers every binade and the subnormals), the known hard cases, and the
//! special values.
//!
//! Run with `--nocapture` to print the measured maxima that `NOTES.md` quotes.
//! Bounds are "measured maximum rounded up to a round number"; std itself is within ~0.5 ulp of
//! the true value for these functions (glibc documents ≤ 1 ulp), so an error of b ulp vs std is
//! ≤ b + 1 ulp vs the exact value.

use core::f64::consts::{FRAC_PI_2, PI};

use mcl_math::{
    EXP_SINGLE_FLUSH, SIN_COS_MAX, atan2, atan2_slice, exp, exp_single, exp_slice, ln, ln_slice,
    sin_cos, sin_cos_slice, sin_cos_turns,
};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Distance in units in the last place between two f64 (0 if both are NaN, `u64::MAX` if only
/// one is). ±0 are 0 apart.
fn ulp_diff(a: f64, b: f64) -> u64 {
    if a.is_nan() || b.is_nan() {
        return if a.is_nan() && b.is_nan() {
            0
        } else {
            u64::MAX
        };
    }
    let key = |v: f64| {
        let bits = v.to_bits() as i64;
        if bits < 0 { i64::MIN - bits } else { bits }
    };
    key(a).abs_diff(key(b))
}

/// Worst error seen so far: ulp, absolute, and the argument(s) where the ulp maximum occurred.
#[derive(Default, Debug)]
struct Worst {
    ulp: u64,
    abs: f64,
    rel: f64,
    at: (f64, f64),
    count: usize,
}

impl Worst {
    fn add(&mut self, got: f64, want: f64, at: (f64, f64)) {
        let u = ulp_diff(got, want);
        if u > self.ulp || self.count == 0 {
            self.ulp = self.ulp.max(u);
            if u == self.ulp {
                self.at = at;
            }
        }
        if want.is_finite() {
            self.abs = self.abs.max((got - want).abs());
            if want != 0.0 {
                self.rel = self.rel.max(((got - want) / want).abs());
            }
        }
        self.count += 1;
    }
    fn report(&self, name: &str) {
        println!(
            "{name}: n = {}, max {} ulp (at {:e}, {:e}), max abs {:.3e}, max rel {:.3e}",
            self.count, self.ulp, self.at.0, self.at.1, self.abs, self.rel
        );
    }
}

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// A double with uniformly random bits that is finite.
fn random_finite(r: &mut Xoshiro256PlusPlus) -> f64 {
    loop {
        let v = f64::from_bits(r.next_u64());
        if v.is_finite() {
            return v;
        }
    }
}

fn check_sin_cos(w_s: &mut Worst, w_c: &mut Worst, x: f64) {
    let (s, c) = sin_cos(x);
    let (rs, rc) = x.sin_cos();
    w_s.add(s, rs, (x, 0.0));
    w_c.add(c, rc, (x, 0.0));
}

// Measured: 1 ulp for sin and cos (see NOTES.md). Bound 1 ulp.
const SIN_COS_ULP: u64 = 1;

#[test]
fn sin_cos_dense_and_random() {
    let (mut ws, mut wc) = (Worst::default(), Worst::default());
    // Dense sweep of [-4π, 4π]: 2e6 points.
    let n = 2_000_000;
    for i in 0..=n {
        let x = -4.0 * PI + 8.0 * PI * (i as f64) / (n as f64);
        check_sin_cos(&mut ws, &mut wc, x);
    }
    let mut r = rng(1);
    // Uniform on the whole fast domain, and on [-π, π].
    for _ in 0..1_000_000 {
        check_sin_cos(&mut ws, &mut wc, r.random_range(-SIN_COS_MAX..=SIN_COS_MAX));
        check_sin_cos(&mut ws, &mut wc, r.random_range(-PI..=PI));
    }
    // Uniform bit patterns restricted to the domain: every binade down to the subnormals.
    let mut k = 0;
    while k < 1_000_000 {
        let x = random_finite(&mut r);
        if x.abs() <= SIN_COS_MAX {
            check_sin_cos(&mut ws, &mut wc, x);
            k += 1;
        }
    }
    ws.report("sin (dense + random, |x| <= 2^20)");
    wc.report("cos (dense + random, |x| <= 2^20)");
    assert!(
        ws.ulp <= SIN_COS_ULP && wc.ulp <= SIN_COS_ULP,
        "{ws:?} {wc:?}"
    );
}

#[test]
fn sin_cos_near_multiples_of_half_pi() {
    // The doubles nearest to k·π/2 for every k with k·π/2 ≤ 2^20, and 2 neighbours each side:
    // there sin or cos is tiny and a short reduction loses all its bits.
    let (mut ws, mut wc) = (Worst::default(), Worst::default());
    let kmax = (SIN_COS_MAX / FRAC_PI_2) as u64;
    for k in 1..=kmax {
        let x0 = (k as f64) * FRAC_PI_2;
        for d in -2i64..=2 {
            let x = f64::from_bits((x0.to_bits() as i64 + d) as u64);
            check_sin_cos(&mut ws, &mut wc, x);
            check_sin_cos(&mut ws, &mut wc, -x);
        }
    }
    ws.report("sin (near k*pi/2)");
    wc.report("cos (near k*pi/2)");
    assert!(
        ws.ulp <= SIN_COS_ULP && wc.ulp <= SIN_COS_ULP,
        "{ws:?} {wc:?}"
    );
}

#[test]
fn sin_cos_special_values() {
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    let (s, _) = sin_cos(-0.0);
    assert!(s == 0.0 && s.is_sign_negative());
    let tiny = f64::from_bits(1);
    assert_eq!(sin_cos(tiny), (tiny, 1.0));
    assert_eq!(sin_cos(-f64::MIN_POSITIVE), (-f64::MIN_POSITIVE, 1.0));
    for x in [PI, -PI, FRAC_PI_2, -FRAC_PI_2] {
        let (s, c) = sin_cos(x);
        let (rs, rc) = x.sin_cos();
        assert!(
            ulp_diff(s, rs) <= SIN_COS_ULP && ulp_diff(c, rc) <= SIN_COS_ULP,
            "{x}"
        );
    }
    // Out of the lane function's domain: NaN (documented); the slice form uses std there.
    for x in [
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1.1e6,
        -1e300,
        f64::MAX,
    ] {
        let (s, c) = sin_cos(x);
        assert!(s.is_nan() && c.is_nan(), "{x}");
    }
    assert!(!sin_cos(SIN_COS_MAX).0.is_nan());
}

#[test]
fn sin_cos_slice_whole_range() {
    let mut r = rng(2);
    let mut x: Vec<f64> = (0..200_000).map(|_| random_finite(&mut r)).collect();
    x.extend([
        0.0,
        -0.0,
        PI,
        -PI,
        1e300,
        -1e300,
        f64::MAX,
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
    ]);
    x.extend([
        SIN_COS_MAX,
        -SIN_COS_MAX,
        SIN_COS_MAX * (1.0 + f64::EPSILON),
    ]);
    let (mut s, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    sin_cos_slice(&x, &mut s, &mut c).unwrap();
    let (mut ws, mut wc) = (Worst::default(), Worst::default());
    for i in 0..x.len() {
        let (rs, rc) = x[i].sin_cos();
        ws.add(s[i], rs, (x[i], 0.0));
        wc.add(c[i], rc, (x[i], 0.0));
        if x[i].abs() > SIN_COS_MAX {
            // Falls back to std exactly (NaN for ±inf and NaN, as std).
            assert_eq!(ulp_diff(s[i], rs), 0, "{}", x[i]);
            assert_eq!(ulp_diff(c[i], rc), 0, "{}", x[i]);
        } else {
            // The slice gives the lane function's bits (vectorised = scalar).
            let (ls, lc) = sin_cos(std::hint::black_box(x[i]));
            assert_eq!(
                (s[i].to_bits(), c[i].to_bits()),
                (ls.to_bits(), lc.to_bits())
            );
        }
    }
    ws.report("sin_cos_slice sin (all finite bit patterns)");
    wc.report("sin_cos_slice cos (all finite bit patterns)");
    assert!(ws.ulp <= SIN_COS_ULP && wc.ulp <= SIN_COS_ULP);
}

#[test]
fn sin_cos_turns_matches_std_on_the_reduced_angle() {
    // sin_cos_turns reduces exactly (f = 4t − round(4t), no π), then evaluates the kernels at
    // a = fl(f·π/2). Reference: std at the same a, mapped to the quadrant round(4t) mod 4. The
    // one rounding of a adds at most 0.5 ulp(π/4) = 5.6e-17 absolute on top of this.
    let mut w = Worst::default();
    let mut r = rng(3);
    let n = 1_000_000;
    for i in 0..3 * n {
        let t = match i / n {
            0 => (i as f64 + 0.5) / n as f64,
            1 => r.random::<f64>(),
            _ => r.random_range(-1e6..1e6),
        };
        let tr = t - t.round_ties_even();
        let q4 = (4.0 * tr).round_ties_even();
        let a = (4.0 * tr - q4) * FRAC_PI_2;
        let (ks, kc) = a.sin_cos();
        let (rs, rc) = match (q4 as i64).rem_euclid(4) {
            0 => (ks, kc),
            1 => (kc, -ks),
            2 => (-ks, -kc),
            _ => (-kc, ks),
        };
        let (s, c) = sin_cos_turns(t);
        w.add(s, rs, (t, 0.0));
        w.add(c, rc, (t, 0.0));
        // Against std on fl(2πt) in absolute terms: fl(2πt) is itself off by ≤ 2 ulp(2πt).
        let (fs, fc) = (core::f64::consts::TAU * t).sin_cos();
        let tol = 2.0 * f64::EPSILON * (core::f64::consts::TAU * t).abs() + f64::EPSILON;
        assert!((s - fs).abs() <= tol && (c - fc).abs() <= tol, "t = {t}");
    }
    w.report("sin_cos_turns vs std at the reduced angle (t dense/uniform in (0,1), |t| < 1e6)");
    assert!(w.ulp <= SIN_COS_ULP, "{w:?}");
    assert_eq!(sin_cos_turns(0.25), (1.0, 0.0));
    assert_eq!(sin_cos_turns(-0.5).1, -1.0);
}

// Measured: 2 ulp, in the π/4 sector (t = (b−a)/(b+a) carries up to 1.5 ulp of rounding that
// the cancellation π/4 − |atan t| doubles). Bound 2 ulp.
const ATAN2_ULP: u64 = 2;

#[test]
fn atan2_random_and_dense() {
    let mut w = Worst::default();
    let mut r = rng(4);
    let mut check = |y: f64, x: f64| w.add(atan2(y, x), y.atan2(x), (y, x));
    // Uniform bit patterns: all magnitudes, all ratios, subnormals, both signs.
    for _ in 0..1_000_000 {
        check(random_finite(&mut r), random_finite(&mut r));
    }
    // Points on circles of random radius, uniform angle: every ratio near every octant boundary.
    for _ in 0..1_000_000 {
        let th: f64 = r.random_range(-PI..=PI);
        let rad = 2f64.powi(r.random_range(-1070..1020));
        check(rad * th.sin(), rad * th.cos());
    }
    // Dense sweep of the ratio y/x over [0, 4] in each quadrant (covers tan π/8, 1, tan 3π/8).
    let n = 500_000;
    for i in 0..=n {
        let q = 4.0 * (i as f64) / (n as f64);
        for (sy, sx) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
            check(sy * q, sx * 1.0);
            check(sy * 1.0, sx * q);
        }
    }
    // Both subnormal; both huge (b + a would overflow without the scaling).
    for _ in 0..200_000 {
        let (a, b) = (r.next_u64() >> 12, r.next_u64() >> 12);
        check(f64::from_bits(a), f64::from_bits(b));
        check(-f64::MAX * r.random::<f64>(), f64::MAX * r.random::<f64>());
    }
    w.report("atan2 (random bits, circles, dense ratios, subnormal, huge)");
    assert!(w.ulp <= ATAN2_ULP, "{w:?}");
}

#[test]
fn atan2_special_values_match_std() {
    let vals = [
        0.0,
        -0.0,
        f64::from_bits(1),
        -f64::from_bits(1),
        1.0,
        -1.0,
        PI,
        -PI,
        f64::MAX,
        -f64::MAX,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ];
    for &y in &vals {
        for &x in &vals {
            let (got, want) = (atan2(y, x), y.atan2(x));
            if want.is_nan() {
                assert!(got.is_nan(), "atan2({y}, {x}) = {got}");
            } else {
                // Zeros and infinities exact (sign included); π/4, 3π/4, π/2, π exact too.
                let exact = y == 0.0 || x == 0.0 || y.is_infinite() || x.is_infinite();
                let tol = if exact { 0 } else { ATAN2_ULP };
                assert!(
                    ulp_diff(got, want) <= tol,
                    "atan2({y}, {x}) = {got}, std {want}"
                );
                assert_eq!(
                    got.is_sign_negative(),
                    want.is_sign_negative(),
                    "atan2({y}, {x})"
                );
            }
        }
    }
    let mut out = [0.0; 2];
    atan2_slice(&[0.0, -1.0], &[-0.0, 0.0], &mut out).unwrap();
    assert_eq!(out, [PI, -FRAC_PI_2]);
}

// Measured: 1 ulp (see NOTES.md). Bound 1 ulp.
const LN_ULP: u64 = 1;

#[test]
fn ln_random_and_dense() {
    let mut w = Worst::default();
    let mut r = rng(5);
    let mut check = |x: f64| w.add(ln(x), x.ln(), (x, 0.0));
    // Every positive finite bit pattern is equally likely: all binades and subnormals.
    for _ in 0..2_000_000 {
        check(f64::from_bits(r.next_u64() >> 1).min(f64::MAX));
    }
    // Dense around 1 (where ln is tiny and relative accuracy is hardest) and over [0.5, 2].
    let n = 1_000_000;
    for i in 0..=n {
        check(0.5 + 1.5 * (i as f64) / (n as f64));
        check(1.0 + (i as f64 - n as f64 / 2.0) * 1e-12);
    }
    // Around the reduction boundary √2/2 · 2^k.
    for k in -1074..1024 {
        let b = core::f64::consts::FRAC_1_SQRT_2
            * 2f64.powi(k.max(-1022))
            * 2f64.powi((k + 1022).min(0));
        for d in -3i64..=3 {
            let x = f64::from_bits((b.to_bits() as i64 + d).max(1) as u64);
            check(x);
        }
    }
    // Uniform on (0, 1): the Box–Muller input.
    for _ in 0..1_000_000 {
        check(r.random::<f64>());
    }
    w.report("ln (random bits, dense [0.5,2] and near 1, near sqrt(2)/2 * 2^k, (0,1))");
    assert!(w.ulp <= LN_ULP, "{w:?}");
}

#[test]
fn ln_special_values() {
    assert_eq!(ln(1.0), 0.0);
    assert!(ln(1.0).is_sign_positive());
    assert_eq!(ln(0.0), f64::NEG_INFINITY);
    assert_eq!(ln(-0.0), f64::NEG_INFINITY);
    assert_eq!(ln(f64::INFINITY), f64::INFINITY);
    for x in [
        -1.0,
        -f64::from_bits(1),
        f64::NEG_INFINITY,
        f64::NAN,
        -f64::MAX,
    ] {
        assert!(ln(x).is_nan(), "{x}");
    }
    for x in [
        f64::from_bits(1),
        f64::MIN_POSITIVE,
        f64::MAX,
        core::f64::consts::E,
    ] {
        assert!(ulp_diff(ln(x), x.ln()) <= LN_ULP, "{x}");
    }
    let mut out = [0.0; 3];
    ln_slice(&[1.0, 0.0, -1.0], &mut out).unwrap();
    assert!(out[0] == 0.0 && out[1] == f64::NEG_INFINITY && out[2].is_nan());
}

// Measured: 1 ulp (see NOTES.md). Bound 1 ulp, also for subnormal results.
const EXP_ULP: u64 = 1;

#[test]
fn exp_random_and_dense() {
    let mut w = Worst::default();
    let mut r = rng(6);
    let mut check = |x: f64| w.add(exp(x), x.exp(), (x, 0.0));
    // Uniform over the whole finite-nonzero-result range.
    for _ in 0..2_000_000 {
        check(r.random_range(-746.0..710.0));
    }
    // Dense on [-1, 1] and over the subnormal-result range [-745.2, -708].
    let n = 1_000_000;
    for i in 0..=n {
        let f = (i as f64) / (n as f64);
        check(-1.0 + 2.0 * f);
        check(-745.2 + 37.2 * f);
    }
    // Random bit patterns (most overflow to inf or give 1 or 0: the edges of the range).
    for _ in 0..500_000 {
        check(random_finite(&mut r));
    }
    // Near the overflow threshold ln(MAX) = 709.782712893384 and at half-integers of k.
    for d in -1000i64..=1000 {
        check(f64::from_bits(
            (709.782_712_893_384f64.to_bits() as i64 + d) as u64,
        ));
        check(core::f64::consts::LN_2 * (d as f64 + 0.5));
    }
    w.report("exp (uniform [-746,710], dense [-1,1] and subnormal range, random bits)");
    assert!(w.ulp <= EXP_ULP, "{w:?}");
}

#[test]
fn exp_special_values() {
    assert_eq!(exp(0.0), 1.0);
    assert_eq!(exp(-0.0), 1.0);
    assert_eq!(exp(f64::INFINITY), f64::INFINITY);
    assert_eq!(exp(f64::NEG_INFINITY), 0.0);
    assert_eq!(exp(f64::MAX), f64::INFINITY);
    assert_eq!(exp(-f64::MAX), 0.0);
    assert!(exp(f64::NAN).is_nan());
    assert_eq!(exp(709.782_712_893_384), 709.782_712_893_384f64.exp()); // finite, near MAX
    assert_eq!(exp(709.782_712_893_385), f64::INFINITY);
    assert_eq!(exp(f64::from_bits(1)), 1.0);
    let mut out = [0.0; 2];
    exp_slice(&[1.0, -1.0], &mut out).unwrap();
    assert!(ulp_diff(out[1], (-1f64).exp()) <= EXP_ULP);
}

// Measured: 7.0e-9 (NOTES.md). Bound: the truncation |r|⁸/8!·e^{2|r|} = 1.04e-8 plus rounding.
const EXP_SINGLE_REL: f64 = 1.1e-8;

#[test]
fn exp_single_random_and_dense() {
    let mut worst = (0.0f64, 0.0f64);
    let mut check = |x: f64| {
        let (got, want) = (exp_single(x), x.exp());
        if x < EXP_SINGLE_FLUSH {
            assert_eq!(got.to_bits(), 0, "x = {x:e}: not flushed to +0");
        } else if want.is_infinite() {
            assert_eq!(got, f64::INFINITY, "x = {x:e}");
        } else {
            // want ≥ e^-708 > 0: a relative error.
            let rel = ((got - want) / want).abs();
            if rel > worst.0 {
                worst = (rel, x);
            }
        }
    };
    let mut r = rng(16);
    // Uniform over the whole range, both ends included.
    for _ in 0..2_000_000 {
        check(r.random_range(-746.0..710.0));
    }
    // Dense on [-1, 1] (k = -1, 0, 1: both ends of r) and on the weights' range [-40, 0].
    let n = 1_000_000;
    for i in 0..=n {
        let f = (i as f64) / (n as f64);
        check(-1.0 + 2.0 * f);
        check(-40.0 * f);
    }
    // r at its extremes: x = ln 2 · (k ± ½) for every k, ± 3 ulp.
    for k in -1022i64..=1024 {
        let x = core::f64::consts::LN_2 * (k as f64 + 0.5);
        for d in -3i64..=3 {
            check(f64::from_bits((x.to_bits() as i64 + d) as u64));
        }
    }
    // Both edges, ± 1000 ulp: the flush bound and the overflow threshold ln(MAX).
    for x0 in [EXP_SINGLE_FLUSH, 709.782_712_893_384] {
        for d in -1000i64..=1000 {
            check(f64::from_bits((x0.to_bits() as i64 + d) as u64));
        }
    }
    // Random bit patterns.
    for _ in 0..500_000 {
        check(random_finite(&mut r));
    }
    println!(
        "exp_single: max relative error {:.3e} at x = {:e} (bound {EXP_SINGLE_REL:e})",
        worst.0, worst.1
    );
    assert!(worst.0 < EXP_SINGLE_REL, "{worst:?}");
    // Power: the Taylor polynomial one degree shorter (to r⁶) errs by up to
    // |r|⁷/7!·e^{|r|} ≈ 1.7e-7 at |r| = ln 2 / 2, 15 times this bound, so a dropped term fails.
}

#[test]
fn exp_single_special_values() {
    assert_eq!(exp_single(0.0), 1.0);
    assert_eq!(exp_single(-0.0), 1.0);
    assert_eq!(exp_single(f64::INFINITY), f64::INFINITY);
    assert_eq!(exp_single(f64::MAX), f64::INFINITY);
    assert_eq!(exp_single(709.782_712_893_385), f64::INFINITY);
    assert!(exp_single(709.782_712_893_384).is_finite());
    assert_eq!(exp_single(f64::NEG_INFINITY).to_bits(), 0);
    assert_eq!(exp_single(-f64::MAX).to_bits(), 0);
    assert_eq!(exp_single(-708.000_000_000_001).to_bits(), 0);
    // The flush bound itself is not flushed: e^-708 = 3.3e-308, a normal double.
    let at = exp_single(EXP_SINGLE_FLUSH);
    assert!(at > 3.2e-308 && at < 3.4e-308, "{at:e}");
    assert!(exp_single(f64::NAN).is_nan());
    assert_eq!(exp_single(f64::from_bits(1)), 1.0);
    // Exact at the integers of k with r = 0: e^(k ln 2) to within the bound of 2^k.
    let x = 10.0 * core::f64::consts::LN_2;
    assert!((exp_single(x) / 1024.0 - 1.0).abs() < 1e-15);
}

#[test]
fn slices_equal_lane_functions_bitwise() {
    // Vectorised slice loops and scalar calls give identical bits (FMA only as explicit, correctly
    // rounded `mul_add`, no reassociation).
    let mut r = rng(7);
    let x: Vec<f64> = (0..10_007).map(|_| r.random_range(-800.0..800.0)).collect();
    let y: Vec<f64> = (0..10_007).map(|_| r.random_range(-10.0..10.0)).collect();
    let mut o = vec![0.0; x.len()];
    exp_slice(&x, &mut o).unwrap();
    assert!(
        x.iter()
            .zip(&o)
            .all(|(a, b)| exp(std::hint::black_box(*a)).to_bits() == b.to_bits())
    );
    ln_slice(&x, &mut o).unwrap();
    assert!(
        x.iter()
            .zip(&o)
            .all(|(a, b)| ulp_diff(ln(std::hint::black_box(*a)), *b) == 0)
    );
    atan2_slice(&y, &x, &mut o).unwrap();
    for i in 0..x.len() {
        assert_eq!(
            atan2(std::hint::black_box(y[i]), x[i]).to_bits(),
            o[i].to_bits()
        );
    }
}

#[test]
fn wrap_angle_is_bit_identical_to_geometry() {
    use mcl_math::wrap_angle;
    let mut r = rng(9);
    let check = |a: f64| {
        let (got, want) = (wrap_angle(a), mcl_geometry::wrap_angle(a));
        if a.abs() >= 2f64.powi(54) {
            // Beyond the domain: NaN, where geometry's formula may leave (−π, π].
            assert!(got.is_nan(), "{a}: {got}");
            return;
        }
        assert!(
            got.to_bits() == want.to_bits() || (got.is_nan() && want.is_nan()),
            "{a}: {got} vs {want}"
        );
    };
    for _ in 0..500_000 {
        check(r.random_range(-20.0..20.0));
        check(r.random_range(-1e6..1e6));
        check(random_finite(&mut r));
    }
    // The boundaries ±π, ±3π, odd multiples, and their neighbours.
    for k in -50i64..=50 {
        let b = (2 * k + 1) as f64 * PI;
        for d in -4i64..=4 {
            check(f64::from_bits((b.to_bits() as i64 + d) as u64));
        }
    }
    for a in [
        0.0,
        -0.0,
        PI,
        -PI,
        f64::MAX,
        -f64::MAX,
        2f64.powi(52),
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ] {
        check(a);
    }
    assert_eq!(wrap_angle(-PI), PI);
    assert_eq!(wrap_angle(PI), PI);
}
