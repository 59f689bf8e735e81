//! The same loop compiled for every vector level this CPU supports gives the same bits, and the
//! slice functions (which dispatch to the widest level) agree with the baseline build's bits.
//! `exp_single` is among the `f64` kernels. The f32 functions (`atan2_f32`, `ln_f32`, `sin_cos_turns_f32`, `sin_cos_f32`,
//! `box_muller_f32`, `LaneRng::normal_block_f32`) are checked the same way (twice the lanes per
//! register, same promise).

use mcl_math::{
    LaneRng, NORMAL_BLOCK, NORMAL_BLOCK_F32, NORMAL_BLOCK_WORDS, SimdLevel, atan2, atan2_f32,
    atan2_f32_slice, atan2_slice, box_muller, box_muller_f32, dispatch, dispatch_at, exp,
    exp_single, exp_slice, fill_standard_normal, ln, ln_f32, ln_slice, sin_cos, sin_cos_f32,
    sin_cos_slice, sin_cos_turns_f32,
};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const LEVELS: [SimdLevel; 3] = [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512];

/// All outputs of the six kernels on fixed inputs, computed at `level` (None if unsupported):
/// `exp_single(x)` last, after the normals (x includes random bit patterns, NaNs among them:
/// their payloads must not depend on the level either).
fn run_all(level: SimdLevel, x: &[f64], y: &[f64], words: &[u64]) -> Option<Vec<u64>> {
    let n = x.len();
    let normals = words.len() / NORMAL_BLOCK_WORDS * NORMAL_BLOCK;
    let mut out = vec![0.0; 6 * n + normals];
    dispatch_at(
        level,
        #[inline(always)]
        || {
            let (a, rest) = out.split_at_mut(n);
            let (b, rest) = rest.split_at_mut(n);
            let (c, rest) = rest.split_at_mut(n);
            let (d, rest) = rest.split_at_mut(n);
            let (e, rest) = rest.split_at_mut(n);
            let (z, f) = rest.split_at_mut(normals);
            for i in 0..n {
                (a[i], b[i]) = sin_cos(x[i]);
                c[i] = atan2(y[i], x[i]);
                d[i] = ln(x[i]);
                e[i] = exp(y[i]);
                f[i] = exp_single(x[i]);
            }
            for (wb, zb) in words
                .chunks_exact(NORMAL_BLOCK_WORDS)
                .zip(z.chunks_exact_mut(NORMAL_BLOCK))
            {
                for i in 0..NORMAL_BLOCK / 2 {
                    let aw = wb[NORMAL_BLOCK / 2 + i % (NORMAL_BLOCK / 4)];
                    let ang = if i < NORMAL_BLOCK / 4 {
                        aw as u32
                    } else {
                        (aw >> 32) as u32
                    };
                    (zb[i], zb[NORMAL_BLOCK / 2 + i]) = box_muller(wb[i], ang);
                }
            }
        },
    )
    .ok()?;
    Some(out.iter().map(|v| v.to_bits()).collect())
}

fn inputs() -> (Vec<f64>, Vec<f64>, Vec<u64>) {
    let mut r = Xoshiro256PlusPlus::seed_from_u64(17);
    let mut x: Vec<f64> = (0..20_000).map(|_| r.random_range(-800.0..800.0)).collect();
    x.extend((0..10_000).map(|_| f64::from_bits(r.next_u64())));
    let y: Vec<f64> = (0..x.len()).map(|_| r.random_range(-20.0..20.0)).collect();
    let words = (0..NORMAL_BLOCK_WORDS * 500)
        .map(|_| r.next_u64())
        .collect();
    (x, y, words)
}

#[test]
fn every_supported_level_gives_the_baseline_bits() {
    let (x, y, words) = inputs();
    let base = run_all(SimdLevel::Baseline, &x, &y, &words).expect("baseline always runs");
    let mut tested = vec![];
    for level in LEVELS {
        if let Some(bits) = run_all(level, &x, &y, &words) {
            let first_diff = bits.iter().zip(&base).position(|(a, b)| a != b);
            assert_eq!(first_diff, None, "{level:?} differs from baseline");
            tested.push(level);
        } else {
            assert!(!level.is_supported());
        }
    }
    println!(
        "levels compared bit for bit: {tested:?} (detected {:?})",
        SimdLevel::detect()
    );
}

#[test]
fn slice_functions_match_the_baseline_loop() {
    let (x, y, words) = inputs();
    let n = x.len();
    let base = run_all(SimdLevel::Baseline, &x, &y, &words).unwrap();
    let bits = |v: &[f64]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
    let (mut s, mut c, mut o) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    sin_cos_slice(&x, &mut s, &mut c).unwrap();
    // sin_cos_slice differs from the lane function only where |x| > 2^20 (std fallback).
    let small: Vec<usize> = (0..n)
        .filter(|&i| x[i].abs() <= mcl_math::SIN_COS_MAX || x[i].is_nan())
        .collect();
    assert!(
        small
            .iter()
            .all(|&i| s[i].to_bits() == base[i] && c[i].to_bits() == base[n + i])
    );
    atan2_slice(&y, &x, &mut o).unwrap();
    assert_eq!(bits(&o), base[2 * n..3 * n]);
    ln_slice(&x, &mut o).unwrap();
    assert_eq!(bits(&o), base[3 * n..4 * n]);
    exp_slice(&y, &mut o).unwrap();
    assert_eq!(bits(&o), base[4 * n..5 * n]);
    // fill_standard_normal reads the same words from the same seed.
    let mut r2 = ReplayRng {
        words: &words,
        pos: 0,
    };
    let mut z = vec![0.0; 500 * NORMAL_BLOCK];
    fill_standard_normal(&mut r2, &mut z);
    assert_eq!(bits(&z), base[5 * n..5 * n + z.len()]);
}

/// `atan2_f32` over fixed inputs, computed at `level` (None if unsupported), as bits.
fn run_atan2_f32(level: SimdLevel, y: &[f32], x: &[f32]) -> Option<Vec<u32>> {
    let mut out = vec![0.0f32; y.len()];
    dispatch_at(
        level,
        #[inline(always)]
        || {
            for ((yi, xi), oi) in y.iter().zip(x).zip(out.iter_mut()) {
                *oi = atan2_f32(*yi, *xi);
            }
        },
    )
    .ok()?;
    Some(out.iter().map(|v| v.to_bits()).collect())
}

/// f32 pairs: landmark-scale values, random bit patterns (all binades, subnormals, NaN, inf),
/// both-subnormal and both-huge pairs (the scaling paths), and every special-value combination.
fn inputs_f32() -> (Vec<f32>, Vec<f32>) {
    let mut r = Xoshiro256PlusPlus::seed_from_u64(18);
    let mut y: Vec<f32> = (0..20_000).map(|_| r.random_range(-20.0..20.0)).collect();
    let mut x: Vec<f32> = (0..20_000).map(|_| r.random_range(-800.0..800.0)).collect();
    for _ in 0..10_000 {
        y.push(f32::from_bits(r.next_u32()));
        x.push(f32::from_bits(r.next_u32()));
        y.push(f32::from_bits(r.next_u32() & 0x807F_FFFF));
        x.push(f32::from_bits(r.next_u32() & 0x807F_FFFF));
        y.push(f32::from_bits(r.next_u32() | 0x7E00_0000).min(f32::MAX));
        x.push(f32::from_bits(r.next_u32() | 0x7E00_0000).min(f32::MAX));
    }
    let special = [
        0.0,
        -0.0,
        f32::from_bits(1),
        -1.0,
        f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ];
    for &a in &special {
        for &b in &special {
            y.push(a);
            x.push(b);
        }
    }
    (y, x)
}

#[test]
fn atan2_f32_every_supported_level_gives_the_baseline_bits() {
    let (y, x) = inputs_f32();
    let base = run_atan2_f32(SimdLevel::Baseline, &y, &x).expect("baseline always runs");
    let mut tested = vec![];
    for level in LEVELS {
        if let Some(bits) = run_atan2_f32(level, &y, &x) {
            let first_diff = bits.iter().zip(&base).position(|(a, b)| a != b);
            assert_eq!(
                first_diff, None,
                "atan2_f32: {level:?} differs from baseline"
            );
            tested.push(level);
        } else {
            assert!(!level.is_supported());
            println!("atan2_f32: {level:?} not supported by this CPU, skipped");
        }
    }
    println!(
        "atan2_f32 levels compared bit for bit: {tested:?} (detected {:?})",
        SimdLevel::detect()
    );
    // The slice function (dispatched to the widest level) equals the per-element baseline.
    let mut o = vec![0.0f32; y.len()];
    atan2_f32_slice(&y, &x, &mut o).unwrap();
    let got: Vec<u32> = o.iter().map(|v| v.to_bits()).collect();
    let first_diff = got.iter().zip(&base).position(|(a, b)| a != b);
    assert_eq!(
        first_diff, None,
        "atan2_f32_slice differs from the baseline loop"
    );
}

/// `ln_f32`, `sin_cos_turns_f32`, `sin_cos_f32` over `x`, `box_muller_f32` over `words` and
/// 200 blocks of `normal_block_f32` from `lanes`, computed at `level` (None if unsupported),
/// as bits.
fn run_f32_motion(level: SimdLevel, x: &[f32], words: &[u64], lanes: &LaneRng) -> Option<Vec<u32>> {
    let n = x.len();
    let mut out = vec![0.0f32; 5 * n + 2 * words.len() + 200 * NORMAL_BLOCK_F32];
    let mut lanes = lanes.clone();
    dispatch_at(
        level,
        #[inline(always)]
        || {
            let (a, rest) = out.split_at_mut(n);
            let (b, rest) = rest.split_at_mut(n);
            let (c, rest) = rest.split_at_mut(n);
            let (d, rest) = rest.split_at_mut(n);
            let (e, rest) = rest.split_at_mut(n);
            let (f, rest) = rest.split_at_mut(2 * words.len());
            for i in 0..n {
                a[i] = ln_f32(x[i]);
                (b[i], c[i]) = sin_cos_turns_f32(x[i]);
                (d[i], e[i]) = sin_cos_f32(x[i]);
            }
            for (w, o) in words.iter().zip(f.chunks_exact_mut(2)) {
                (o[0], o[1]) = box_muller_f32(*w);
            }
            for blk in rest.chunks_exact_mut(NORMAL_BLOCK_F32) {
                blk.copy_from_slice(&lanes.normal_block_f32());
            }
        },
    )
    .ok()?;
    Some(out.iter().map(|v| v.to_bits()).collect())
}

#[test]
fn f32_motion_blocks_every_supported_level_gives_the_baseline_bits() {
    let mut r = Xoshiro256PlusPlus::seed_from_u64(19);
    // Headings and phases (±8), domain-scale values (±1e4), random bit patterns (every binade,
    // subnormals, negatives, NaN, inf) and the special values.
    let mut x: Vec<f32> = (0..20_000).map(|_| r.random_range(-8.0..8.0)).collect();
    x.extend((0..10_000).map(|_| r.random_range(-1e4f32..1e4)));
    x.extend((0..20_000).map(|_| f32::from_bits(r.next_u32())));
    x.extend([
        0.0,
        -0.0,
        f32::from_bits(1),
        f32::MIN_POSITIVE,
        1.0,
        -1.0,
        0.25,
        1e4,
        4_194_304.0,
        f32::MAX,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
    ]);
    let mut words: Vec<u64> = (0..20_000).map(|_| r.next_u64()).collect();
    words.extend([0, u64::MAX, 0xFFFF_FF80_0000_0000, 0x8000_0000_8000_0000]);
    let lanes = LaneRng::from_rng(&mut r);
    let base = run_f32_motion(SimdLevel::Baseline, &x, &words, &lanes).expect("baseline runs");
    let mut tested = vec![];
    for level in LEVELS {
        if let Some(bits) = run_f32_motion(level, &x, &words, &lanes) {
            let first_diff = bits.iter().zip(&base).position(|(a, b)| a != b);
            assert_eq!(
                first_diff, None,
                "f32 motion blocks: {level:?} differs from baseline"
            );
            tested.push(level);
        } else {
            assert!(!level.is_supported());
            println!("f32 motion blocks: {level:?} not supported by this CPU, skipped");
        }
    }
    println!(
        "ln_f32, sin_cos_turns_f32, sin_cos_f32, box_muller_f32, normal_block_f32 levels \
         compared bit for bit: {tested:?} (detected {:?})",
        SimdLevel::detect()
    );
    // And the plain (non-dispatched, inlined at the test's own level) calls agree too.
    let mut lanes2 = lanes.clone();
    let blk = lanes2.normal_block_f32();
    let off = 5 * x.len() + 2 * words.len();
    assert!(blk.iter().zip(&base[off..]).all(|(v, b)| v.to_bits() == *b));
}

#[test]
fn dispatch_returns_the_closure_value() {
    assert_eq!(dispatch(|| 40 + 2), 42);
    assert!(SimdLevel::Baseline.is_supported());
    assert_eq!(dispatch_at(SimdLevel::Baseline, || 7).ok(), Some(7));
}

/// Replays a fixed list of words (so the slice function sees exactly the test's words).
struct ReplayRng<'a> {
    words: &'a [u64],
    pos: usize,
}

impl rand::TryRng for ReplayRng<'_> {
    type Error = core::convert::Infallible;
    fn try_next_u32(&mut self) -> Result<u32, Self::Error> {
        Ok(self.try_next_u64()? as u32)
    }
    fn try_next_u64(&mut self) -> Result<u64, Self::Error> {
        let w = self.words[self.pos];
        self.pos += 1;
        Ok(w)
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Self::Error> {
        for b in dst {
            *b = self.try_next_u64()? as u8;
        }
        Ok(())
    }
}

/// `SimdLevel::detect` (cached after its first call) names what this CPU has: AVX-512F first,
/// then AVX2 with FMA (the level's `mul_add`s need both), else the baseline; the same answer on
/// every call and from many threads at once (the first calls may race to fill the cache).
#[test]
fn detect_names_the_cpu_and_is_stable() {
    #[cfg(target_arch = "x86_64")]
    let want = if std::is_x86_feature_detected!("avx512f") {
        SimdLevel::Avx512
    } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
        SimdLevel::Avx2
    } else {
        SimdLevel::Baseline
    };
    #[cfg(not(target_arch = "x86_64"))]
    let want = SimdLevel::Baseline;
    let seen: Vec<SimdLevel> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..8).map(|_| s.spawn(SimdLevel::detect)).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert!(seen.iter().all(|&l| l == want), "{seen:?} vs {want:?}");
    assert_eq!(SimdLevel::detect(), want);
    assert!(want.is_supported());
    println!("detected {want:?}");
}
