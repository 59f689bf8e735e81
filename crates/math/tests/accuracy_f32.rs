//! Accuracy of [`atan2_f32`] against `(y as f64).atan2(x as f64)` (std f64, the reference; it is
//! within ~1 ulp of f64, i.e. exact at f32 scale) over the whole `f32 × f32` range: random bit
//! patterns (every binade, subnormals, both signs), points on circles of every radius, dense
//! ulp-by-ulp sampling of the ratio y/x around tan(π/8), 1 (the swap, where the polynomial's
//! correction is largest) and tan(3π/8) and near 0 and the axes, and all the special values.
//!
//! Two error measures: `ulp` = distance in f32 units in the last place between our result and
//! the reference rounded to f32 (the asserted bound), and `exact_ulp` = |ours − reference| in
//! units of ulp_f32(reference) (a fraction: the error against the exact value, rounding of the
//! reference included). Run with `--nocapture` to print the maxima that `NOTES.md` quotes.
//!
//! Why these bounds catch a broken kernel: a wrong base angle or sign rule is off by a multiple
//! of π/2 or by 2·atan t, millions of ulp; a 1 % change of the smallest coefficient U[7] moves
//! atan t by 0.01 · 0.0029 · t¹⁵ ≈ 3e-5 rad at t = 1, hundreds of ulp, and the dense samples hit
//! t = 1 in every quadrant. Checked by mutation (seventh session, the current kernel), each of
//! which made these tests fail: U[7] · 1.01; the sign of atan t flipped by the swap alone
//! (`swap` instead of `swap != neg_x`); inf/inf and equal arguments taken as t = 0; the lo
//! halves of the base angles π/2 and π dropped (still 2 ulp, but 2.8e-7 rad: the absolute bound
//! below).

use core::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use mcl_math::{atan2_f32, atan2_f32_slice, ln_f32, sin_cos_f32, sin_cos_turns_f32};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

// Measured: 2 ulp vs the reference rounded to f32 (1.73 ulp vs the exact value), near the
// diagonal (t → 1, where the polynomial's correction t·z·u(z) is largest). Bound 2 ulp.
const ATAN2_F32_ULP: u32 = 2;
// Measured: 2.14e-7 rad for |x|, |y| ≤ 1e6 and over every input tested. Bound 2.4e-7 rad, the
// figure `mcl_likelihood::SINGLE_BEARING_ERROR` takes for atan2_f32: a result near ±π off by
// 2 ulp (4.8e-7) fails it, and so does the kernel without the lo halves of its base angles.
const ATAN2_F32_ABS: f64 = 2.4e-7;

/// Distance in units in the last place between two f32 (0 if both are NaN, `u32::MAX` if only
/// one is). ±0 are 0 apart.
fn ulp_diff(a: f32, b: f32) -> u32 {
    if a.is_nan() || b.is_nan() {
        return if a.is_nan() && b.is_nan() {
            0
        } else {
            u32::MAX
        };
    }
    let key = |v: f32| {
        let bits = v.to_bits() as i32;
        if bits < 0 { i32::MIN - bits } else { bits }
    };
    key(a).abs_diff(key(b))
}

/// The spacing of f32 numbers at |v| (v an f64 within the f32 range), subnormal spacing below.
fn ulp_f32_at(v: f64) -> f64 {
    let v = v.abs();
    if v < f64::from(f32::MIN_POSITIVE) {
        return 2f64.powi(-149);
    }
    let e = v.log2().floor() as i32;
    // log2 may be off by one right at a power of two: fix with an exact comparison.
    let e = if 2f64.powi(e) > v {
        e - 1
    } else if 2f64.powi(e + 1) <= v {
        e + 1
    } else {
        e
    };
    2f64.powi(e - 23)
}

/// Worst error seen so far and where.
#[derive(Default, Debug)]
struct Worst {
    ulp: u32,
    at: (f32, f32),
    exact_ulp: f64,
    exact_at: (f32, f32),
    abs: f64,
    count: usize,
}

impl Worst {
    fn check(&mut self, y: f32, x: f32) {
        let got = atan2_f32(y, x);
        let want = f64::from(y).atan2(f64::from(x));
        let u = ulp_diff(got, want as f32);
        if u > self.ulp {
            self.ulp = u;
            self.at = (y, x);
        }
        if want.is_finite() {
            let err = (f64::from(got) - want).abs();
            self.abs = self.abs.max(err);
            let eu = err / ulp_f32_at(want);
            if eu > self.exact_ulp {
                self.exact_ulp = eu;
                self.exact_at = (y, x);
            }
        }
        self.count += 1;
    }
    fn merge(&mut self, o: &Worst) {
        if o.ulp > self.ulp {
            (self.ulp, self.at) = (o.ulp, o.at);
        }
        if o.exact_ulp > self.exact_ulp {
            (self.exact_ulp, self.exact_at) = (o.exact_ulp, o.exact_at);
        }
        self.abs = self.abs.max(o.abs);
        self.count += o.count;
    }
    fn report(&self, name: &str) {
        println!(
            "{name}: n = {}, max {} ulp vs reference rounded to f32 (at y = {:e}, x = {:e}), \
             max {:.3} ulp vs exact (at {:e}, {:e}), max abs {:.3e} rad",
            self.count,
            self.ulp,
            self.at.0,
            self.at.1,
            self.exact_ulp,
            self.exact_at.0,
            self.exact_at.1,
            self.abs
        );
    }
}

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

/// An f32 with uniformly random bits that is finite (every binade and the subnormals equally).
fn random_finite(r: &mut Xoshiro256PlusPlus) -> f32 {
    loop {
        let v = f32::from_bits(r.next_u32());
        if v.is_finite() {
            return v;
        }
    }
}

/// All four sign combinations of (y, x).
fn quadrants(w: &mut Worst, y: f32, x: f32) {
    w.check(y, x);
    w.check(-y, x);
    w.check(y, -x);
    w.check(-y, -x);
}

/// The f32 `k` ulps away from `v` (v > 0, staying positive and finite).
fn step(v: f32, k: i32) -> f32 {
    f32::from_bits((v.to_bits() as i32 + k).max(0) as u32).min(f32::MAX)
}

#[test]
fn atan2_f32_random_bit_patterns() {
    let mut w = Worst::default();
    let mut r = rng(41);
    // (a) Uniform bit patterns in both arguments: all magnitudes and ratios, both signs.
    for _ in 0..4_000_000 {
        w.check(random_finite(&mut r), random_finite(&mut r));
    }
    // Both subnormal (or zero), and one subnormal against a small normal.
    for _ in 0..500_000 {
        let (s1, s2) = (r.next_u32() & 0x807F_FFFF, r.next_u32() & 0x807F_FFFF);
        w.check(f32::from_bits(s1), f32::from_bits(s2));
        let n = f32::from_bits(r.next_u32() & 0x87FF_FFFF); // |n| < 2^-111
        w.check(f32::from_bits(s1), n);
        w.check(n, f32::from_bits(s2));
    }
    // Both huge: b + a would overflow without the scaling.
    for _ in 0..500_000 {
        let (u, v): (f32, f32) = (r.random(), r.random());
        w.check(-f32::MAX * u, f32::MAX * v);
        w.check(f32::MAX * u, -f32::MAX * v);
    }
    // Points on circles of every radius 2^-149..2^127, uniform angle: every ratio at every scale.
    for _ in 0..2_000_000 {
        let th: f64 = r.random_range(-core::f64::consts::PI..=core::f64::consts::PI);
        let rad = 2f64.powi(r.random_range(-149..128));
        let (y, x) = ((rad * th.sin()) as f32, (rad * th.cos()) as f32);
        if y.is_finite() && x.is_finite() {
            w.check(y, x);
        }
    }
    w.report("atan2_f32 (random bits, subnormal, huge, circles)");
    assert!(w.ulp <= ATAN2_F32_ULP, "{w:?}");
}

#[test]
fn atan2_f32_dense_near_octant_boundaries_and_axes() {
    let mut total = Worst::default();
    let mut r = rng(42);
    // (b) For x at 64 scales (random mantissa, exponents -140..120), the ratios tan(π/8), 1,
    // tan(3π/8): y = the nearest f32 to ratio·x and the 2000 f32 each side of it, in all four
    // quadrants; the same with x and y swapped (ratios 1/r).
    let ratios = [2f64.sqrt() - 1.0, 1.0, 2f64.sqrt() + 1.0];
    for (ri, &ratio) in ratios.iter().enumerate() {
        let mut w = Worst::default();
        for s in 0..64 {
            let e = -140 + (s * 260) / 63;
            let x = (f64::from(r.random_range(1.0f32..2.0)) * 2f64.powi(e)) as f32;
            let y0 = (f64::from(x) * ratio) as f32;
            if !(y0.is_finite() && y0 > 0.0) {
                continue;
            }
            for k in -2000..=2000 {
                let y = step(y0, k);
                quadrants(&mut w, y, x);
                quadrants(&mut w, x, y);
            }
        }
        w.report(&format!(
            "atan2_f32 dense around ratio {}",
            ["tan(pi/8)", "1", "tan(3pi/8)"][ri]
        ));
        total.merge(&w);
    }
    // Dense sweep of the ratio over [0, 4] in each quadrant, 2^20 + 1 steps, at x = ±1.
    let mut w = Worst::default();
    let n = 1 << 20;
    for i in 0..=n {
        let q = 4.0 * (i as f32) / (n as f32);
        quadrants(&mut w, q, 1.0);
        quadrants(&mut w, 1.0, q);
    }
    w.report("atan2_f32 dense ratio sweep [0, 4]");
    total.merge(&w);
    // Near 0 and near the axes: ratio 2^-k (k = 0..=160) times 256 consecutive mantissas, x = 1
    // and x = 2^-60, both argument orders (atan2 ≈ ratio, and ≈ ±π/2 ∓ ratio, π ∓ ratio).
    let mut w = Worst::default();
    for k in 0..=160 {
        for scale in [1.0f32, 2f32.powi(-60), 2f32.powi(100)] {
            let base = (2f64.powi(-k) * f64::from(scale)) as f32;
            if base == 0.0 {
                continue;
            }
            for j in 0..256 {
                let y = step(base, j * 977);
                quadrants(&mut w, y, scale);
                quadrants(&mut w, scale, y);
            }
        }
    }
    w.report("atan2_f32 near 0 and the axes");
    total.merge(&w);
    total.report("atan2_f32 dense total");
    assert!(total.ulp <= ATAN2_F32_ULP, "{total:?}");
}

#[test]
fn atan2_f32_absolute_error_on_landmark_scales() {
    // |x|, |y| ≤ 1e6 (metres): uniform, and uniform in each ±1e6 / ±100 / ±1 box.
    let mut w = Worst::default();
    let mut r = rng(43);
    for lim in [1e6f32, 100.0, 1.0] {
        for _ in 0..1_000_000 {
            w.check(r.random_range(-lim..=lim), r.random_range(-lim..=lim));
        }
    }
    w.report("atan2_f32 |x|,|y| <= 1e6");
    assert!(w.ulp <= ATAN2_F32_ULP, "{w:?}");
    assert!(w.abs <= ATAN2_F32_ABS, "{w:?}");
}

#[test]
fn atan2_f32_special_values_match_std() {
    // (c) Every combination of these, against f32::atan2 / the f64 reference: zeros and
    // infinities exact (sign included), as for the f64 atan2.
    let vals = [
        0.0,
        -0.0,
        f32::from_bits(1),
        -f32::from_bits(1),
        f32::MIN_POSITIVE,
        -f32::MIN_POSITIVE,
        1.0,
        -1.0,
        PI,
        -PI,
        f32::MAX,
        -f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
    ];
    for &y in &vals {
        for &x in &vals {
            let got = atan2_f32(y, x);
            let want = f64::from(y).atan2(f64::from(x)) as f32;
            let want32 = y.atan2(x);
            if want.is_nan() {
                assert!(
                    got.is_nan() && want32.is_nan(),
                    "atan2_f32({y}, {x}) = {got}"
                );
                continue;
            }
            let exact = y == 0.0 || x == 0.0 || y.is_infinite() || x.is_infinite();
            let tol = if exact { 0 } else { ATAN2_F32_ULP };
            assert!(
                ulp_diff(got, want) <= tol && ulp_diff(got, want32) <= tol,
                "atan2_f32({y}, {x}) = {got}, reference {want}, f32::atan2 {want32}"
            );
            assert_eq!(
                got.is_sign_negative(),
                want.is_sign_negative(),
                "atan2_f32({y}, {x})"
            );
        }
    }
    // The documented list, spelled out.
    let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
    for s in [1.0f32, -1.0] {
        let z = 0.0f32.copysign(s);
        assert!(same(atan2_f32(z, 0.0), z));
        assert!(same(atan2_f32(z, -0.0), s * PI));
        assert!(same(atan2_f32(z, -3.0), s * PI));
        assert!(same(atan2_f32(s * 2.0, 0.0), s * FRAC_PI_2));
        assert!(same(atan2_f32(s * 2.0, -0.0), s * FRAC_PI_2));
        assert!(same(atan2_f32(s * 5.0, f32::INFINITY), z));
        assert!(same(atan2_f32(s * 5.0, f32::NEG_INFINITY), s * PI));
        assert!(same(atan2_f32(s * f32::INFINITY, 7.0), s * FRAC_PI_2));
        assert!(same(atan2_f32(s * f32::INFINITY, -f32::MAX), s * FRAC_PI_2));
        assert!(same(
            atan2_f32(s * f32::INFINITY, f32::INFINITY),
            s * FRAC_PI_4
        ));
        assert!(same(
            atan2_f32(s * f32::INFINITY, f32::NEG_INFINITY),
            s * 2.356_194_5
        ));
    }
    for v in [0.0, 1.0, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(atan2_f32(f32::NAN, v).is_nan() && atan2_f32(v, f32::NAN).is_nan());
    }
    let mut out = [0.0f32; 3];
    atan2_f32_slice(&[0.0, -1.0, f32::NAN], &[-0.0, 0.0, 1.0], &mut out).unwrap();
    assert!(same(out[0], PI) && same(out[1], -FRAC_PI_2) && out[2].is_nan());
}

#[test]
fn atan2_f32_slice_equals_lane_function_bitwise() {
    let mut r = rng(44);
    let y: Vec<f32> = (0..10_007).map(|_| random_finite(&mut r)).collect();
    let x: Vec<f32> = (0..10_007).map(|_| r.random_range(-50.0..50.0)).collect();
    let mut o = vec![0.0f32; x.len()];
    atan2_f32_slice(&y, &x, &mut o).unwrap();
    for i in 0..x.len() {
        assert_eq!(
            atan2_f32(std::hint::black_box(y[i]), x[i]).to_bits(),
            o[i].to_bits(),
            "{} {}",
            y[i],
            x[i]
        );
    }
}

// ---------------------------------------------------------------------------------------------
// ln_f32, sin_cos_turns_f32, sin_cos_f32 (the single-precision motion-sampler blocks).
//
// Mutations run against these tests (one at a time): caught — LN2_LO dropped (49 ulp at
// x = 0.6065, k = −1), the 2^25 subnormal scaling removed (2e6 ulp at 2^-149), sin_cos_f32's
// PIO2_3 dropped (abs 4.8e-4), KC1 · 1.001 (267 ulp, both sine/cosine functions), the angle
// tail `al` of sin_cos_turns_f32 dropped (caught only by the absolute bound: 6.35e-8 > 6e-8,
// the ulp maximum stays 1); not caught, because they stay below f32 resolution: LG4 · 1.01 and
// KS4 · 1.01 (the highest-order terms, ≤ 3e-9 relative on the domain).

/// Worst error of a one-argument function (ulp vs the reference rounded to f32, and absolute).
#[derive(Default, Debug)]
struct Worst1 {
    ulp: u32,
    at: f32,
    abs: f64,
    abs_at: f32,
    count: usize,
}

impl Worst1 {
    fn add(&mut self, x: f32, got: f32, want: f64) {
        let u = ulp_diff(got, want as f32);
        if u > self.ulp {
            (self.ulp, self.at) = (u, x);
        }
        if want.is_finite() {
            let e = (f64::from(got) - want).abs();
            if e > self.abs {
                (self.abs, self.abs_at) = (e, x);
            }
        }
        self.count += 1;
    }
    fn report(&self, name: &str) {
        println!(
            "{name}: n = {}, max {} ulp vs reference rounded to f32 (at {:e}), max abs {:.3e} (at {:e})",
            self.count, self.ulp, self.at, self.abs, self.abs_at
        );
    }
}

// Measured: 1 ulp over every positive f32 (exhaustive run). Bound 1 ulp.
const LN_F32_ULP: u32 = 1;

#[test]
fn ln_f32_over_all_positive_f32() {
    // (a) Every 7th positive f32 bit pattern from the smallest subnormal to MAX (3.1e8 inputs,
    // every binade and the subnormals), and every f32 in [0.5, 2) (the cancellation range of
    // f − f²/2 and the √2/2 boundary; 1.7e7), against (x as f64).ln() rounded to f32.
    // (An exhaustive run over all 2.1e9 positive f32, 100 s here, also gave 1 ulp.)
    let mut w = Worst1::default();
    let mut check = |x: f32| {
        let got = ln_f32(x);
        let want = f64::from(x).ln() as f32;
        let u = ulp_diff(got, want);
        if u > w.ulp {
            (w.ulp, w.at) = (u, x);
        }
        w.count += 1;
    };
    for b in (1u32..0x7F80_0000).step_by(7) {
        check(f32::from_bits(b));
    }
    for b in 0.5f32.to_bits()..2.0f32.to_bits() {
        check(f32::from_bits(b));
    }
    w.report("ln_f32 (every 7th positive f32, every f32 in [0.5, 2))");
    assert!(w.ulp <= LN_F32_ULP, "{w:?}");
}

#[test]
fn ln_f32_special_values_and_negative_inputs() {
    let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
    for x in [
        0.0f32,
        -0.0,
        1.0,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -f32::NAN,
        -1.0,
        -f32::from_bits(1),
        -f32::MAX,
        f32::from_bits(1),
        f32::MIN_POSITIVE,
        f32::MAX,
    ] {
        assert!(
            same(ln_f32(x), x.ln()) || ulp_diff(ln_f32(x), x.ln()) <= LN_F32_ULP,
            "{x}"
        );
    }
    assert_eq!(ln_f32(0.0), f32::NEG_INFINITY);
    assert_eq!(ln_f32(-0.0), f32::NEG_INFINITY);
    assert_eq!(ln_f32(1.0).to_bits(), 0);
    assert_eq!(ln_f32(f32::INFINITY), f32::INFINITY);
    // Every negative bit pattern (sampled) gives NaN.
    let mut r = rng(51);
    for _ in 0..1_000_000 {
        let x = f32::from_bits(r.next_u32() | 0x8000_0000);
        assert!(ln_f32(x).is_nan() || x == 0.0, "{x}");
    }
}

/// sin and cos of 2π·t computed in f64 with the same exact reduction (t − round t, then
/// quarter turns), std f64 sin/cos of the reduced angle mapped to the quadrant: the exact value
/// to ~1e-16, with exact zeros at the quarter turns.
fn turns_reference(t: f32) -> (f64, f64) {
    let t = f64::from(t);
    let tr = t - t.round();
    let q = (4.0 * tr).round();
    let f = 4.0 * tr - q;
    let (s, c) = (f * core::f64::consts::FRAC_PI_2).sin_cos();
    match (q as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

// Measured: 1 ulp (sin and cos) over the 1.3e7 inputs below; absolute 4.61e-8 (4.55e-8 before the
// ninth session's FMA). Bounds 1 ulp, 6e-8 (one ulp of a result in [0.5, 1) is 5.96e-8).
const TURNS_F32_ULP: u32 = 1;
const TURNS_F32_ABS: f64 = 6e-8;

fn check_turns(ws: &mut Worst1, wc: &mut Worst1, t: f32) {
    let (s, c) = sin_cos_turns_f32(t);
    let (rs, rc) = turns_reference(t);
    ws.add(t, s, rs);
    wc.add(t, c, rc);
}

#[test]
fn sin_cos_turns_f32_over_the_domain() {
    let (mut ws, mut wc) = (Worst1::default(), Worst1::default());
    let mut r = rng(52);
    // Random bit patterns with |t| < 2^22 (every binade, subnormals, both signs).
    let mut k = 0;
    while k < 4_000_000 {
        let t = f32::from_bits(r.next_u32());
        if t.abs() < 4_194_304.0 {
            check_turns(&mut ws, &mut wc, t);
            k += 1;
        }
    }
    // Uniform on (−1, 1) and on (−2^21, 2^21).
    for _ in 0..2_000_000 {
        check_turns(&mut ws, &mut wc, r.random_range(-1.0f32..1.0));
        check_turns(
            &mut ws,
            &mut wc,
            r.random_range(-2_097_152.0f32..2_097_152.0),
        );
    }
    // Dense: ±3000 ulp around every eighth of a turn k/8 (quadrant and octant boundaries, where
    // the kernels meet) shifted by the integers 0, 1, 7, 1000, 2^20, both signs.
    for shift in [0.0f32, 1.0, 7.0, 1000.0, 1_048_576.0] {
        for k in 0..8 {
            let t0 = shift + k as f32 / 8.0;
            for d in -3000..=3000 {
                let t = f32::from_bits((t0.to_bits() as i32 + d).max(0) as u32);
                check_turns(&mut ws, &mut wc, t);
                check_turns(&mut ws, &mut wc, -t);
            }
        }
    }
    // Dense sweep of [0, 1] with 2^22 steps.
    let n = 1 << 22;
    for i in 0..=n {
        check_turns(&mut ws, &mut wc, i as f32 / n as f32);
    }
    ws.report("sin_cos_turns_f32 sin");
    wc.report("sin_cos_turns_f32 cos");
    assert!(
        ws.ulp <= TURNS_F32_ULP && wc.ulp <= TURNS_F32_ULP,
        "{ws:?} {wc:?}"
    );
    assert!(
        ws.abs <= TURNS_F32_ABS && wc.abs <= TURNS_F32_ABS,
        "{ws:?} {wc:?}"
    );
}

#[test]
fn sin_cos_turns_f32_special_values() {
    let same = |a: (f32, f32), b: (f32, f32)| a.0.to_bits() == b.0.to_bits() && a.1 == b.1;
    assert!(same(sin_cos_turns_f32(0.0), (0.0, 1.0)));
    assert!(same(sin_cos_turns_f32(-0.0), (-0.0, 1.0)));
    for k in -8i32..=8 {
        // Exact at quarter turns, sin ±0 or ±1, cos ±1 or ±0.
        let t = 0.25 * k as f32 + 4096.0;
        let (s, c) = sin_cos_turns_f32(t);
        let (rs, rc) = turns_reference(t);
        assert!(f64::from(s) == rs && f64::from(c) == rc, "{t}: {s} {c}");
    }
    let tiny = f32::from_bits(1);
    assert_eq!(sin_cos_turns_f32(tiny).1, 1.0);
    let big = 4_194_304.0f32; // 2^22
    assert!(sin_cos_turns_f32(big).0.is_nan() && sin_cos_turns_f32(-big).1.is_nan());
    let below = f32::from_bits(big.to_bits() - 1);
    assert_eq!(sin_cos_turns_f32(below), (-1.0, 0.0)); // 2^22 − ¼: minus a quarter turn
    for v in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MAX] {
        let (s, c) = sin_cos_turns_f32(v);
        assert!(s.is_nan() && c.is_nan(), "{v}");
    }
}

// Measured over the 3.8e7 inputs below: absolute 4.62e-8 over the domain; 1 ulp for |x| ≤ 2π
// where |result| ≥ 2^-10. On the tiny results next to multiples of π/2 the ulp error is large
// (974 ulp at x = 6715.15, 14 ulp at 3π/2 ≈ 4.712389) while the absolute error stays ~1e-14:
// the rounding of n·PIO2_3 and the 1.7e-15 left of π/2. Bounds: 2e-7 absolute, 1 ulp where
// |result| ≥ 2^-10 and |x| ≤ 2π.
const SIN_COS_F32_ABS: f64 = 2e-7;
const SIN_COS_F32_ULP: u32 = 1;

fn check_sin_cos(w: &mut Worst1, wu: &mut Worst1, x: f32) {
    let (s, c) = sin_cos_f32(x);
    let (rs, rc) = f64::from(x).sin_cos();
    w.add(x, s, rs);
    w.add(x, c, rc);
    if x.abs() <= 6.3 {
        for (g, v) in [(s, rs), (c, rc)] {
            if v.abs() >= 2f64.powi(-10) {
                wu.add(x, g, v);
            }
        }
    }
}

#[test]
fn sin_cos_f32_over_the_domain() {
    let (mut w, mut wu) = (Worst1::default(), Worst1::default());
    let mut r = rng(53);
    // Uniform on [−2π, 2π] (the sampler's headings) and on [−1e4, 1e4].
    for _ in 0..4_000_000 {
        check_sin_cos(&mut w, &mut wu, r.random_range(-6.3f32..6.3));
    }
    for _ in 0..2_000_000 {
        check_sin_cos(&mut w, &mut wu, r.random_range(-1e4f32..=1e4));
    }
    // Random bit patterns with |x| ≤ 1e4 (every binade, subnormals).
    let mut k = 0;
    while k < 3_000_000 {
        let x = f32::from_bits(r.next_u32());
        if x.abs() <= 1e4 {
            check_sin_cos(&mut w, &mut wu, x);
            k += 1;
        }
    }
    // Dense: ±200 ulp around the f32 nearest k·π/4 for every k ≤ 1e4/(π/4) (quadrant and
    // octant boundaries, results near 0 and ±1), both signs; and around the domain bound.
    for k in 0..=12_732 {
        let x0 = (f64::from(k) * core::f64::consts::FRAC_PI_4) as f32;
        for d in -200..=200 {
            let x = f32::from_bits((x0.to_bits() as i32 + d).max(0) as u32);
            if x <= 1e4 {
                check_sin_cos(&mut w, &mut wu, x);
                check_sin_cos(&mut w, &mut wu, -x);
            }
        }
    }
    w.report("sin_cos_f32 |x| <= 1e4 (abs vs std f64 sin/cos)");
    wu.report("sin_cos_f32 |x| <= 2pi, |result| >= 2^-10 (ulp)");
    assert!(w.abs <= SIN_COS_F32_ABS, "{w:?}");
    assert!(wu.ulp <= SIN_COS_F32_ULP, "{wu:?}");
}

#[test]
fn sin_cos_f32_special_values_and_domain() {
    assert_eq!(sin_cos_f32(0.0), (0.0, 1.0));
    assert!(sin_cos_f32(-0.0).0.is_sign_negative());
    let tiny = f32::from_bits(3);
    assert_eq!(sin_cos_f32(tiny), (tiny, 1.0));
    assert_eq!(sin_cos_f32(-tiny), (-tiny, 1.0));
    assert_eq!(sin_cos_f32(1e-20), (1e-20, 1.0));
    // The bound is inside, the next f32 outside.
    let (s, c) = sin_cos_f32(1e4);
    assert!(
        (f64::from(s) - 1e4f64.sin()).abs() < 2e-7 && (f64::from(c) - 1e4f64.cos()).abs() < 2e-7
    );
    let above = f32::from_bits(1e4f32.to_bits() + 1);
    for v in [
        above,
        -above,
        1e6,
        f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ] {
        let (s, c) = sin_cos_f32(v);
        assert!(s.is_nan() && c.is_nan(), "{v}");
    }
}
