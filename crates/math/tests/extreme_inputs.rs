//! Extreme but type-valid inputs to the public API: each test names the defect it catches.

use core::f64::consts::PI;
use mcl_math::wrap_angle;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Catches: `wrap_angle` returning values outside (−π, π] without a NaN for finite |a| beyond
/// about 2⁵⁶: a = 1.3690942867206307e17 gave −9.7168, 2.7e17 gave −25.7 (the rounding of
/// `2π·⌊(a + π)/2π⌋` outgrew its one ±2π correction). Now every |a| < 2⁵⁴ lands in (−π, π]
/// (sampled densely below the bound, where the rounding is largest) and |a| ≥ 2⁵⁴ gives NaN,
/// as non-finite input does.
#[test]
fn wrap_angle_is_in_range_or_nan_for_every_finite_angle() {
    let in_range = |w: f64| w > -PI && w <= PI;
    let bound = 2f64.powi(54);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(54);
    // Dense just below the bound, and over every binade below it.
    for _ in 0..1_000_000 {
        for a in [
            bound * (0.5 + 0.5 * rng.random::<f64>()),
            2f64.powi(rng.random_range(-1074..54)) * (1.0 + rng.random::<f64>()),
        ] {
            let a = a.min(bound.next_down());
            for a in [a, -a] {
                let w = wrap_angle(a);
                assert!(in_range(w), "wrap_angle({a:e}) = {w:e}");
            }
        }
    }
    for a in [bound.next_down(), -bound.next_down(), 2f64.powi(53), 1e16] {
        assert!(in_range(wrap_angle(a)), "{a:e}");
    }
    // At and beyond the bound: NaN, never a value outside (−π, π].
    for a in [
        bound,
        1.369_094_286_720_630_7e17,
        2.738_188_573_441_261_4e17,
        1e300,
        f64::MAX,
    ] {
        for a in [a, -a] {
            assert!(
                wrap_angle(a).is_nan(),
                "wrap_angle({a:e}) = {}",
                wrap_angle(a)
            );
        }
    }
    for _ in 0..100_000 {
        let a = 2f64.powi(rng.random_range(54..1024)) * (1.0 + rng.random::<f64>());
        if a.is_finite() {
            assert!(wrap_angle(a).is_nan() && wrap_angle(-a).is_nan(), "{a:e}");
        }
    }
    for a in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(wrap_angle(a).is_nan());
    }
}
