//! The batch form: a frame's log-likelihood for a structure-of-arrays slice of particles,
//! added to their log-weights. This is the filter's hot path.
//!
//! # Layout of the loop
//! Particles are processed in blocks of [`BLOCK`]; within a block, detection by detection, so
//! the inner loop runs over particles with the landmark and the measurement held in registers,
//! and a block's x, y, θ and log-weights stay in L1 across the frame's K detections (one pass
//! over memory per frame instead of K). The sensor poses of a block are computed once (a
//! `sin_cos` per particle) only when the sensor is mounted off the robot origin; a pure heading
//! offset is added to θ.
//!
//! The Gaussian kernels run each (block, detection) as two loops: the predicted bearings
//! `atan2(Δy, Δx)` into a block-sized array, then the rest of the pair. The same bits as one
//! loop (Δ is formed the same way in both), but the division and polynomial of `atan2` no
//! longer share an iteration's dependency chain with the square root and the wrap, so the
//! out-of-order core overlaps more iterations: `likelihood/gaussian/K=6` 1.14–1.18× faster
//! at 1e3 and 1e6 particles on the AMD AVX2 machine (`docs/performance.md`, seventeenth
//! session). The robust kernel runs three: the bearings, the Gaussian terms, then the mixture's
//! `exp` and `ln` (`likelihood/robust/K=6` 1.34–1.39× faster than one loop).
//!
//! # Bearing residual without a wrap branch
//! `angle_diff(φ, angle_diff(atan2(dy, dx), θ)) ≡ φ + θ − atan2(dy, dx) (mod 2π)`; the kernel
//! reduces `e = φ + θ − atan2(dy, dx)` by `e − 2π·round(e / 2π)` with the round done by the
//! 1.5·2⁵² add-and-subtract trick (exact round-to-nearest for |v| < 2⁵¹, branch-free). Only e²
//! is used, so the two representatives ±π of the seam give the same value.
//!
//! # Transcendentals
//! `atan2`, `sin_cos`, `exp` and `ln` come from `mcl-math`: branch-free polynomial versions
//! within 2 ulp of std that LLVM vectorises inside this loop (std's are libm calls, which keep
//! the loop scalar: ≈ 22 ns per pair here against the 6 ns target). The scalar reference path
//! ([`LandmarkModel::log_likelihood`](crate::LandmarkModel)) keeps std, and the tests compare
//! the two. No cross/dot trick is used: it would need the measured direction rotated into the
//! world frame per particle (a `sin_cos` per pair) and still an `atan2` for the angle.
//!
//! Unknown-id detections go through the scalar association per particle (grid lookups do not
//! vectorise); the robust mixture adds one `exp` and one `ln` per pair.
//!
//! # Depth ranges
//! With [`RangeMeasure::Depth`] the predicted range is the depth `d̂ = dx cos θ + dy sin θ`
//! (`= r̂ cos φ̂`), so a block also keeps the cosine and sine of its sensor headings (one more
//! `sin_cos` per particle, shared by the frame's detections), and the depth kernels skip the
//! square root (`r̂ > 0` is tested as `dx² + dy² > 0`, the same predicate). The distance
//! kernels are untouched, bit for bit.
//!
//! # Common bearing error
//! With `LandmarkModel::with_common_bearing` (τ > 0) the known-detection kernels also add
//! each particle's bearing residual and a count of defined bearings into two block sums
//! (`kernel_gaussian` with its `COMMON` parameter: the plain loop body with the sums
//! switched on, so the log-weights get the plain kernels' bits), and after the frame's detections one pass adds the closed-form
//! correction `τ² S₁² / (2σ²(σ² + kτ²)) − ½ ln(1 + kτ²/σ²)` (one `ln` and one division per
//! particle per frame). Unknown-id detections are scored on their own with the marginal
//! bearing noise.
//!
//! No allocation: the block buffers live on the stack.

#[path = "batch32.rs"]
mod single;

use crate::MeasurementModel;
use crate::map::LandmarkMap;
use crate::measurement::{Detection, RangeMeasure};
use crate::model::{CommonBearing, LandmarkModel, LikelihoodError};
use mcl_geometry::{DVec2, Pose2};
use mcl_math::Precision;

/// Particles per block: 4 slices × 256 × 8 bytes = 8 KiB of the block's data, plus 6 KiB of
/// sensor-pose scratch (and 4 KiB of heading cosines and sines for depth ranges), well inside
/// a 32 KiB L1.
pub(crate) const BLOCK: usize = 256;

/// Detections per frame whose landmarks and constants a batch call resolves once (1.5 KiB on
/// its stack); a longer frame resolves them per block.
const RESOLVED: usize = 16;

pub(crate) fn accumulate(
    model: &LandmarkModel,
    frame: &[Detection],
    map: &LandmarkMap,
    x: &[f64],
    y: &[f64],
    theta: &[f64],
    log_weights: &mut [f64],
) -> Result<(), LikelihoodError> {
    let n = log_weights.len();
    if x.len() != n || y.len() != n || theta.len() != n {
        return Err(LikelihoodError::LengthMismatch {
            lengths: [x.len(), y.len(), theta.len(), n],
        });
    }
    model.validate_frame(frame, map)?;
    let mount = *model.robot_from_sensor();
    let offset = mount.translation() != DVec2::ZERO;
    let dtheta = mount.theta();
    let depth = model.range_measure() == RangeMeasure::Depth;
    let dom = Domain::new(model, frame, map);
    // The common bearing error's sums (robust is off with it, by construction), and whether
    // its correction as written is exact for this frame (else the safe form).
    let common = (model.common_bearing() > 0.0).then(|| {
        let c = Common {
            s2: model.sigma_bearing() * model.sigma_bearing(),
            t2: model.common_bearing() * model.common_bearing(),
        };
        let cb = model.common_constants();
        (c, cb, cb.plain(dom.known))
    });
    // Block buffers only for what the model uses (sensor poses for a mounted sensor, heading
    // cosines and sines for depth, the common bearing error's sums): zeroing all seven on every
    // call was 5 % of the single-precision likelihood's samples at N = 1e3 (perf, tenth
    // session), where a call is one block. `None` costs no zeroing. `saved` (the block's
    // log-weights before its frame) only for a block with a particle outside the kernels'
    // domain, which is rescored by the scalar path.
    let mut poses = if offset || dtheta != 0.0 {
        Some([[0.0f64; BLOCK]; 3])
    } else {
        None
    };
    let mut heads = if depth {
        Some([[0.0f64; BLOCK]; 2])
    } else {
        None
    };
    let mut sums = if common.is_some() {
        Some([[0.0f64; BLOCK]; 2])
    } else {
        None
    };
    let mut saved: Option<[f64; BLOCK]> = None;
    // The double-precision kernels' bearings (scratch; zeroed once per call, when first used).
    let mut bearings: Option<[f64; BLOCK]> = None;
    let alone = model.alone();
    // Single precision only where the model's constants fit f32 (`Domain::xy32`).
    let single = model.precision() == Precision::Single && dom.xy32.is_some();
    let mut sc = single.then(single::Scratch32::new);
    // Each detection's landmark look-up (a SipHash) and constants, once per call instead of
    // once per block: for frames of up to RESOLVED detections (longer ones resolve per block).
    let resolve = |d: &Detection| {
        let m = &d.measurement;
        d.id.and_then(|id| map.get(id)).map(|l| {
            let c = model.signature_constant(m, l);
            let p = Pair {
                mx: l.landmark_in_world.x,
                my: l.landmark_in_world.y,
                r: m.range,
                phi: m.bearing,
                c0: model.k.log_norm_rb + c,
                k_range: model.k.k_range,
                k_bearing: model.k.k_bearing,
                bearing_undefined: model.k.bearing_undefined,
            };
            let robust = model.k.robust.map(|(ln_in, ln_out)| Robust {
                signature: c,
                ln_in,
                ln_out,
            });
            (p, robust)
        })
    };
    let mut resolved = [None; RESOLVED];
    let cached = frame.len() <= RESOLVED;
    if cached {
        for (r, d) in resolved.iter_mut().zip(frame) {
            *r = resolve(d);
        }
    }
    // The one bound the block check tests the coordinates against (xy32 ≤ xy64).
    let xy_check = if single {
        dom.xy32.unwrap_or(dom.xy64)
    } else {
        dom.xy64
    };
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        let len = end - start;
        let (bx, by, bt) = (&x[start..end], &y[start..end], &theta[start..end]);
        // Particles outside the kernels' domain (rare: never for ordinary inputs): the block
        // runs as usual (their values are discarded), in double precision if its coordinates
        // do not fit single precision, and the scalar path rescores the particles beyond the
        // double-precision kernels' domain.
        let (rescore, block_single) = if outside(bx, by, bt, xy_check, dom.theta) {
            (
                outside(bx, by, bt, dom.xy64, dom.theta),
                single && !outside(bx, by, &[], dom.xy32.unwrap_or(0.0), f64::INFINITY),
            )
        } else {
            (false, single)
        };
        if rescore {
            saved.get_or_insert([0.0; BLOCK])[..len].copy_from_slice(&log_weights[start..end]);
        }
        let (px, py, pt): (&[f64], &[f64], &[f64]) = match poses.as_mut() {
            Some([sx, sy, st]) if offset => {
                let m = [mount.x(), mount.y(), dtheta];
                sensor_poses(
                    m,
                    bx,
                    by,
                    bt,
                    &mut sx[..len],
                    &mut sy[..len],
                    &mut st[..len],
                );
                (&sx[..len], &sy[..len], &st[..len])
            }
            Some([_, _, st]) => {
                for i in 0..len {
                    st[i] = bt[i] + dtheta;
                }
                (bx, by, &st[..len])
            }
            None => (bx, by, bt),
        };
        // Empty without depth: only the depth loops read them.
        let (hc, hs): (&[f64], &[f64]) = match heads.as_mut() {
            Some([hc, hs]) => {
                headings(pt, &mut hc[..len], &mut hs[..len]);
                (&hc[..len], &hs[..len])
            }
            None => (&[], &[]),
        };
        let b = Block {
            x: px,
            y: py,
            t: pt,
            c: hc,
            s: hs,
        };
        let mut sc = sc.as_mut().filter(|_| block_single);
        if let Some(sc) = sc.as_mut() {
            sc.load_block(&b, depth);
        }
        let lw = &mut log_weights[start..end];
        // The common bearing error's block sums: `s1[i]` the bearing residuals, `k[i]` the
        // count of defined bearings (as f64), over the frame's known detections.
        // Empty without the common bearing error: only its loops read them.
        let (s1, k): (&mut [f64], &mut [f64]) = match sums.as_mut() {
            Some([cs1, ck]) => {
                let (s1, k) = (&mut cs1[..len], &mut ck[..len]);
                s1.fill(0.0);
                k.fill(0.0);
                (s1, k)
            }
            None => (&mut [], &mut []),
        };
        for (j, d) in frame.iter().enumerate() {
            let m = &d.measurement;
            let pair = if cached { resolved[j] } else { resolve(d) };
            match pair {
                Some((p, robust)) => {
                    // Robust and common are exclusive (the model refuses both).
                    let has_common = common.is_some();
                    if let Some(sc) = sc.as_mut() {
                        match (&robust, depth, has_common) {
                            (None, false, true) => {
                                single::gaussian::<false, true>(&p, b, sc, lw, s1, k)
                            }
                            (None, true, true) => {
                                single::gaussian::<true, true>(&p, b, sc, lw, s1, k)
                            }
                            (None, false, false) => {
                                single::gaussian::<false, false>(&p, b, sc, lw, s1, k)
                            }
                            (None, true, false) => {
                                single::gaussian::<true, false>(&p, b, sc, lw, s1, k)
                            }
                            (Some(r), false, _) => single::robust::<false>(&p, r, b, sc, lw),
                            (Some(r), true, _) => single::robust::<true>(&p, r, b, sc, lw),
                        }
                    } else {
                        let at = bearings.get_or_insert([0.0; BLOCK]);
                        match (&robust, depth, has_common) {
                            (None, false, true) => {
                                kernel_gaussian::<false, true>(&p, b, lw, s1, k, at)
                            }
                            (None, true, true) => {
                                kernel_gaussian::<true, true>(&p, b, lw, s1, k, at)
                            }
                            (None, false, false) => {
                                kernel_gaussian::<false, false>(&p, b, lw, s1, k, at)
                            }
                            (None, true, false) => {
                                kernel_gaussian::<true, false>(&p, b, lw, s1, k, at)
                            }
                            (Some(r), false, _) => kernel_robust::<false>(&p, r, b, lw, at),
                            (Some(r), true, _) => kernel_robust::<true>(&p, r, b, lw, at),
                        }
                    }
                }
                // Validated: a detection with an id not in the map was rejected above, so this
                // is an unknown-correspondence detection.
                // With a common bearing error it is scored on its own (marginal noise).
                None => {
                    for i in 0..len {
                        lw[i] += alone
                            .associate_sensor(px[i], py[i], pt[i], m, map)
                            .log_likelihood;
                    }
                }
            }
        }
        if let Some(sc) = sc.as_mut() {
            sc.flush(lw);
        }
        if let Some((c, cb, plain)) = &common {
            if *plain {
                common_correction(*c, s1, k, lw);
            } else {
                common_correction_safe(cb, s1, k, lw);
            }
        }
        if let Some(before) = saved.as_ref().filter(|_| rescore) {
            for i in 0..len {
                if outside(&bx[i..=i], &by[i..=i], &bt[i..=i], dom.xy64, dom.theta) {
                    let pose = Pose2::new_unchecked(bx[i], by[i], bt[i]);
                    lw[i] = before[i] + model.log_likelihood(&pose, frame, map)?;
                }
            }
        }
        start = end;
    }
    Ok(())
}

/// Where the pair kernels' results hold, for one call (a model and a frame): the robot
/// coordinates and headings beyond which a particle is rescored by the scalar path, and the
/// coordinates within which single precision cannot overflow.
struct Domain {
    /// |θ| beyond it: `mcl_math::sin_cos` (sensor mounts, depth) is NaN there, and the
    /// bearing residual's branch-free wrap loses its meaning further out: 2²⁰ rad.
    theta: f64,
    /// |x| or |y| beyond it: the differences to the frame's known landmarks may exceed 2⁵¹⁰
    /// (plus the mount's lever arm), whose squares may overflow.
    xy64: f64,
    /// Single precision: |x| and |y| within which no `f32` value of the pair terms can
    /// overflow (the differences, their squares, the residuals, the weighted squares and
    /// their sum over the frame); `None` where the model's constants do not fit `f32` at all
    /// (k = 1/(2σ²) beyond `f32`'s normal range, a measured range too large, …), or the
    /// bound is negative.
    xy32: Option<f64>,
    /// The number of known detections (the common bearing error's largest count).
    known: f64,
}

impl Domain {
    fn new(model: &LandmarkModel, frame: &[Detection], map: &LandmarkMap) -> Self {
        let mount = model.robot_from_sensor();
        // The sensor lies within |a| + |b| of the robot in each coordinate.
        let arm = mount.x().abs() + mount.y().abs();
        let (mut far, mut range, mut known) = (0.0f64, 0.0f64, 0.0f64);
        for d in frame {
            if let Some(l) = d.id.and_then(|id| map.get(id)) {
                let m = l.landmark_in_world;
                far = far.max(m.x.abs()).max(m.y.abs());
                range = range.max(d.measurement.range.abs());
                known += 1.0;
            }
        }
        let xy64 = 2f64.powi(510) - far - arm;
        // Single precision: k_r and k_φ normal f32 values, and with D the largest difference
        // (per coordinate) to a landmark, every term within k_r·(R + 2D)² + k_φ·(4π)² (the
        // residuals: |e_r| ≤ R + 2D, |e_φ| ≤ 3π), the frame's sum of them within 2¹²⁰, and D
        // ≤ 2⁶² (the squares within 2¹²⁵): 2⁸ below f32::MAX, a margin for the roundings.
        let (kr, kb) = (model.k.k_range, model.k.k_bearing);
        let f32_normal = |k: f64| (f64::from(f32::MIN_POSITIVE)..=2f64.powi(126)).contains(&k);
        let spare = 2f64.powi(120) / known.max(1.0) - kb * (4.0 * std::f64::consts::PI).powi(2);
        let xy32 = (f32_normal(kr) && f32_normal(kb) && spare > 0.0)
            .then(|| {
                let e = (spare / kr).sqrt();
                ((e - range) * 0.5).min(2f64.powi(62)) - far - arm
            })
            .filter(|b| *b >= 0.0);
        Self {
            theta: mcl_math::SIN_COS_MAX,
            xy64,
            xy32,
            known,
        }
    }
}

/// Whether a block has a particle with |x| or |y| beyond `xy` or |θ| beyond `theta` (`t` may
/// be empty: coordinates only), through the widest vector build. NaN is not beyond anything.
fn outside(x: &[f64], y: &[f64], t: &[f64], xy: f64, theta: f64) -> bool {
    mcl_math::dispatch(
        #[inline(always)]
        || {
            let n = x.len();
            let y = &y[..n];
            let mut any = false;
            for i in 0..n {
                any |= (x[i].abs() > xy) | (y[i].abs() > xy);
            }
            for v in t {
                any |= v.abs() > theta;
            }
            any
        },
    )
}

/// What one (landmark, measurement) pair contributes, hoisted out of the particle loop.
#[derive(Clone, Copy)]
struct Pair {
    mx: f64,
    my: f64,
    r: f64,
    phi: f64,
    /// −ln(2π σ_r σ_φ) plus the pose-independent signature factor.
    c0: f64,
    k_range: f64,
    k_bearing: f64,
    bearing_undefined: f64,
}

impl Pair {
    /// The Gaussian (r, φ) log-term at one sensor pose, without c0, the wrapped bearing
    /// residual and its count (see [`Pair::bearing_term_and_residual`]; `at` the pose's
    /// predicted bearing, [`Pair::bearing`]).
    #[inline(always)]
    fn quad_and_residual(&self, sx: f64, sy: f64, st: f64, at: f64) -> (f64, f64, f64) {
        let dx = self.mx - sx;
        let dy = self.my - sy;
        let r_hat = dx.mul_add(dx, dy * dy).sqrt();
        let er = self.r - r_hat;
        let (b, eb, one) = self.bearing_term_and_residual(at, st, r_hat > 0.0);
        ((-self.k_range * er).mul_add(er, b), eb, one)
    }

    /// The bearing log-term at one sensor pose (`at` = `atan2(dy, dx)` of the difference from
    /// the sensor to the landmark, [`Pair::bearing`]; heading `st`): wrapped residual squared,
    /// or `bearing_undefined` at the landmark itself (`defined` false, i.e. `dx = dy = 0`);
    /// with it the wrapped residual and 1, or 0 and 0 where the bearing is undefined (for the
    /// common bearing error's sums).
    #[inline(always)]
    fn bearing_term_and_residual(&self, at: f64, st: f64, defined: bool) -> (f64, f64, f64) {
        let e = self.phi + st - at;
        let eb = mcl_math::reduce_angle(e);
        if defined {
            (-self.k_bearing * eb * eb, eb, 1.0)
        } else {
            (self.bearing_undefined, 0.0, 0.0)
        }
    }

    /// The Gaussian (d, φ) log-term of a depth reading at one sensor pose with heading
    /// cosine and sine `(c, s)`, without c0 (`r` is the measured depth, `d̂ = dx c + dy s`),
    /// with the bearing residual and its count (`at` the predicted bearing, [`Pair::bearing`]).
    #[inline(always)]
    fn quad_depth_and_residual(
        &self,
        sx: f64,
        sy: f64,
        st: f64,
        c: f64,
        s: f64,
        at: f64,
    ) -> (f64, f64, f64) {
        let dx = self.mx - sx;
        let dy = self.my - sy;
        let ed = self.r - dx.mul_add(c, dy * s);
        let (b, eb, one) = self.bearing_term_and_residual(at, st, dx.mul_add(dx, dy * dy) > 0.0);
        ((-self.k_range * ed).mul_add(ed, b), eb, one)
    }
}

/// A block's sensor poses for the pair loops, with the cosines and sines of their headings for
/// depth readings (`c`, `s`: read only by the depth loops, and may be empty otherwise).
#[derive(Clone, Copy)]
struct Block<'a> {
    x: &'a [f64],
    y: &'a [f64],
    t: &'a [f64],
    c: &'a [f64],
    s: &'a [f64],
}

impl<'a> Block<'a> {
    /// Every slice the `DEPTH` loop reads cut to `n`, so that one length bounds them all and
    /// the loop runs without per-element checks.
    #[inline(always)]
    fn cut<const DEPTH: bool>(self, n: usize) -> Self {
        let (c, s) = if DEPTH {
            (&self.c[..n], &self.s[..n])
        } else {
            (self.c, self.s)
        };
        Block {
            x: &self.x[..n],
            y: &self.y[..n],
            t: &self.t[..n],
            c,
            s,
        }
    }

    /// The `m` poses from `lo` of a block cut to its length ([`Block::cut`]), cut to `m`.
    #[inline(always)]
    fn part<const DEPTH: bool>(self, lo: usize, m: usize) -> Self {
        let (c, s) = if DEPTH {
            (&self.c[lo..lo + m], &self.s[lo..lo + m])
        } else {
            (self.c, self.s)
        };
        Block {
            x: &self.x[lo..lo + m],
            y: &self.y[lo..lo + m],
            t: &self.t[lo..lo + m],
            c,
            s,
        }
    }
}

impl Pair {
    /// Particle `i`'s log-term (without c0), wrapped bearing residual and count: a depth
    /// reading's ([`Pair::quad_depth_and_residual`]) with `DEPTH`, a distance's
    /// ([`Pair::quad_and_residual`]) without.
    #[inline(always)]
    fn terms<const DEPTH: bool>(&self, b: &Block<'_>, i: usize, at: f64) -> (f64, f64, f64) {
        if DEPTH {
            self.quad_depth_and_residual(b.x[i], b.y[i], b.t[i], b.c[i], b.s[i], at)
        } else {
            self.quad_and_residual(b.x[i], b.y[i], b.t[i], at)
        }
    }

    /// The predicted bearing `atan2(Δy, Δx)` of particle `i` (Δ from its sensor pose to the
    /// landmark, as the terms form it).
    #[inline(always)]
    fn bearing(&self, b: &Block<'_>, i: usize) -> f64 {
        mcl_math::atan2(self.my - b.y[i], self.mx - b.x[i])
    }
}

/// The widest vector build of the Gaussian pair loop ([`mcl_math::dispatch`]: AVX-512F, AVX2 or
/// the baseline, chosen at run time). Same source, same IEEE operations in the same order, no
/// contraction into fused multiply-adds but explicit, correctly rounded `mul_add`s (here and in
/// `mcl_math`), so every build gives the same bits (`tests::vector_levels_agree_bitwise`).
/// The closure must be `#[inline(always)]`: a closure that is not inlined into the
/// `#[target_feature]` wrapper is compiled for the baseline and only called from it.
/// `DEPTH`, `COMMON`, `s1` and `k` as in [`gaussian_body`].
fn kernel_gaussian<const DEPTH: bool, const COMMON: bool>(
    p: &Pair,
    b: Block<'_>,
    lw: &mut [f64],
    s1: &mut [f64],
    k: &mut [f64],
    at: &mut [f64; BLOCK],
) {
    mcl_math::dispatch(
        #[inline(always)]
        || gaussian_body::<DEPTH, COMMON>(p, b, lw, s1, k, at),
    )
}

/// The Gaussian pair loop over a block, for depth readings with `DEPTH`. With `COMMON` it also
/// adds each particle's bearing residual to `s1` and its count to `k` (both of `lw`'s length
/// then; unused, and may be empty, without); the log-weights get the same bits either way.
/// `at` is scratch for the bearings (the caller's, so that it is not zeroed per call).
#[inline(always)]
fn gaussian_body<const DEPTH: bool, const COMMON: bool>(
    p: &Pair,
    b: Block<'_>,
    lw: &mut [f64],
    s1: &mut [f64],
    k: &mut [f64],
    at: &mut [f64; BLOCK],
) {
    // A local copy: read through the reference, the pair's constants were reloaded for every
    // vector of particles (the log-weight stores might alias them, as far as LLVM could tell),
    // the ones used in one arm of a select as masked gathers (two `vgatherdpd` per iteration
    // of the AVX-512 loop; ninth session).
    let p = *p;
    let n = lw.len();
    let b = b.cut::<DEPTH>(n);
    // One piece in the batch path (a block); the tests pass longer slices.
    for lo in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - lo);
        let b = b.part::<DEPTH>(lo, m);
        let lw = &mut lw[lo..lo + m];
        let (s1, k) = if COMMON {
            (&mut s1[lo..lo + m], &mut k[lo..lo + m])
        } else {
            (&mut s1[..], &mut k[..])
        };
        // The bearings in a loop of their own: the same bits, a shorter dependency chain per
        // iteration (module docs, "Layout of the loop").
        let at = &mut at[..m];
        for i in 0..m {
            at[i] = p.bearing(&b, i);
        }
        for i in 0..m {
            let (q, eb, one) = p.terms::<DEPTH>(&b, i, at[i]);
            lw[i] += p.c0 + q;
            if COMMON {
                s1[i] += eb;
                k[i] += one;
            }
        }
    }
}

/// The common bearing error's constants: σ_φ² (the independent part) and τ².
#[derive(Clone, Copy)]
struct Common {
    s2: f64,
    t2: f64,
}

/// Adds the common bearing error's correction `τ² S₁² / (2σ²(σ² + kτ²)) − ½ ln(1 + kτ²/σ²)`
/// to each particle of a block (see `LandmarkModel::common_correction`, its scalar
/// reference), through the widest vector build.
fn common_correction(c: Common, s1: &[f64], k: &[f64], lw: &mut [f64]) {
    mcl_math::dispatch(
        #[inline(always)]
        || correction_body(c, s1, k, lw),
    )
}

/// [`common_correction`] in the form that is finite over the whole accepted domain
/// ([`CommonBearing::safe`]), for a model and frame where the plain form over- or underflows.
fn common_correction_safe(c: &CommonBearing, s1: &[f64], k: &[f64], lw: &mut [f64]) {
    mcl_math::dispatch(
        #[inline(always)]
        || {
            let n = lw.len();
            let (s1, k) = (&s1[..n], &k[..n]);
            for i in 0..n {
                lw[i] += c.safe(s1[i], k[i], |x| mcl_math::ln(1.0 + x), mcl_math::ln);
            }
        },
    )
}

#[inline(always)]
fn correction_body(c: Common, s1: &[f64], k: &[f64], lw: &mut [f64]) {
    let n = lw.len();
    let (s1, k) = (&s1[..n], &k[..n]);
    let inv_s2 = 1.0 / c.s2;
    for i in 0..n {
        let kt = k[i] * c.t2;
        let gain = c.t2 * s1[i] * s1[i] / (2.0 * c.s2 * (c.s2 + kt));
        lw[i] += gain - 0.5 * mcl_math::ln(1.0 + kt * inv_s2);
    }
}

/// The cosines and sines of a block's sensor headings, for the depth kernels, through the
/// widest vector build.
fn headings(t: &[f64], c: &mut [f64], s: &mut [f64]) {
    mcl_math::dispatch(
        #[inline(always)]
        || headings_body(t, c, s),
    )
}

#[inline(always)]
fn headings_body(t: &[f64], c: &mut [f64], s: &mut [f64]) {
    let n = c.len();
    let (t, s) = (&t[..n], &mut s[..n]);
    for i in 0..n {
        let (sn, cs) = mcl_math::sin_cos(t[i]);
        c[i] = cs;
        s[i] = sn;
    }
}

/// Sensor poses of a block for a mount `m = (a, b, δθ)` off the robot origin:
/// `s = (x + a cos θ − b sin θ, y + a sin θ + b cos θ, θ + δθ)`, through the widest vector build
/// (one `sin_cos` per particle, shared by the frame's K detections).
fn sensor_poses(
    m: [f64; 3],
    x: &[f64],
    y: &[f64],
    t: &[f64],
    sx: &mut [f64],
    sy: &mut [f64],
    st: &mut [f64],
) {
    mcl_math::dispatch(
        #[inline(always)]
        || poses_body(m, x, y, t, sx, sy, st),
    )
}

#[inline(always)]
fn poses_body(
    m: [f64; 3],
    x: &[f64],
    y: &[f64],
    t: &[f64],
    sx: &mut [f64],
    sy: &mut [f64],
    st: &mut [f64],
) {
    let n = sx.len();
    let (x, y, t, sy, st) = (&x[..n], &y[..n], &t[..n], &mut sy[..n], &mut st[..n]);
    let [a, b, dtheta] = m;
    for i in 0..n {
        let (s, c) = mcl_math::sin_cos(t[i]);
        sx[i] = x[i] + c * a - s * b;
        sy[i] = y[i] + s * a + c * b;
        st[i] = t[i] + dtheta;
    }
}

/// The robust kernel's per-detection constants.
#[derive(Clone, Copy)]
struct Robust {
    signature: f64,
    ln_in: f64,
    ln_out: f64,
}

/// The robust pair loop through the widest vector build (see [`kernel_gaussian`]).
fn kernel_robust<const DEPTH: bool>(
    p: &Pair,
    r: &Robust,
    b: Block<'_>,
    lw: &mut [f64],
    at: &mut [f64; BLOCK],
) {
    mcl_math::dispatch(
        #[inline(always)]
        || robust_body::<DEPTH>(p, r, b, lw, at),
    )
}

/// The robust pair loop over a block, for depth readings with `DEPTH` (`at`: scratch, as for
/// [`gaussian_body`]).
#[inline(always)]
fn robust_body<const DEPTH: bool>(
    p: &Pair,
    r: &Robust,
    b: Block<'_>,
    lw: &mut [f64],
    at: &mut [f64; BLOCK],
) {
    let n = lw.len();
    let b = b.cut::<DEPTH>(n);
    let (p, r) = (*p, *r); // local copies, as in `gaussian_body`
    let g0 = p.c0 - r.signature + r.ln_in;
    // One piece in the batch path (a block); the tests pass longer slices.
    for lo in (0..n).step_by(BLOCK) {
        let m = BLOCK.min(n - lo);
        let b = b.part::<DEPTH>(lo, m);
        let lw = &mut lw[lo..lo + m];
        // The bearings, the Gaussian terms (in place) and the mixture in loops of their own
        // (module docs, "Layout of the loop").
        let at = &mut at[..m];
        for i in 0..m {
            at[i] = p.bearing(&b, i);
        }
        for i in 0..m {
            at[i] = g0 + p.terms::<DEPTH>(&b, i, at[i]).0;
        }
        for i in 0..m {
            lw[i] += mix(at[i], &r);
        }
    }
}

/// The robust mixture of a Gaussian log-term `a` (already with `ln(1 − z_rand)`), plus the
/// signature factor: `ln(eᵃ + e^ln_out) + signature`.
#[inline(always)]
fn mix(a: f64, r: &Robust) -> f64 {
    let ln_out = r.ln_out;
    // ln(eᵃ + eᵇ) = max + ln(1 + e^(min − max)), branch-free with mcl-math's exp and ln:
    // the argument of ln is in [1, 2], where ln(1 + u) and ln_1p(u) differ by < 1 ulp of 1.
    let hi = a.max(ln_out);
    let lo = a.min(ln_out);
    // Clamped at −50: e⁻⁵⁰ = 2e-22 is below any log-weight's resolution, and a subnormal
    // exp result (from a far-off particle, lo − hi ≪ −700) would be slow.
    let u = mcl_math::exp((lo - hi).max(-50.0));
    let t = hi + mcl_math::ln(1.0 + u);
    // Both −∞ (a particle with −∞ Gaussian term and z_rand = 0): −∞, not NaN.
    let m = if hi == f64::NEG_INFINITY { hi } else { t };
    m + r.signature
}

#[cfg(test)]
mod tests {
    use super::*;
    use mcl_math::{SimdLevel, dispatch_at};

    /// Sensor poses of the SIMD-level tests: x, y in [−5, 5], headings in [−3, 3].
    fn test_poses(n: usize) -> [Vec<f64>; 3] {
        [
            (0..n).map(|i| (i as f64 * 0.37).sin() * 5.0).collect(),
            (0..n).map(|i| (i as f64 * 0.11).cos() * 5.0).collect(),
            (0..n).map(|i| (i as f64 * 0.73).sin() * 3.0).collect(),
        ]
    }

    /// The pair of the SIMD-level tests: landmark (1, `my`), measured (3, 0.4).
    fn test_pair(my: f64) -> Pair {
        Pair {
            mx: 1.0,
            my,
            r: 3.0,
            phi: 0.4,
            c0: 1.5,
            k_range: 12.5,
            k_bearing: 200.0,
            bearing_undefined: -1.0,
        }
    }

    const TEST_ROBUST: Robust = Robust {
        signature: -0.3,
        ln_in: -0.05,
        ln_out: -4.0,
    };

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
    }

    /// The outputs of `at(level)` at every vector level this CPU has equal the baseline's bit
    /// for bit (the levels it lacks are skipped, and said so); returns the baseline's.
    fn levels_agree<const M: usize>(
        at: impl Fn(SimdLevel) -> Option<[Vec<f64>; M]>,
    ) -> [Vec<f64>; M] {
        let base = at(SimdLevel::Baseline).expect("the baseline always runs");
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            match at(level) {
                Some(v) => {
                    for (j, (a, b)) in v.iter().zip(&base).enumerate() {
                        assert!(same_bits(a, b), "{level:?}, output {j}");
                    }
                }
                None => eprintln!("skipped: {level:?} not supported by this CPU"),
            }
        }
        base
    }

    /// Every vector build of the six loops gives the bits of the baseline build: the
    /// dispatched kernels (the widest level) and each level this CPU has, forced. Elsewhere the
    /// levels the CPU lacks are skipped, and the dispatched kernel is the baseline itself.
    #[test]
    fn vector_levels_agree_bitwise() {
        let n = 1001;
        let [px, py, pt] = test_poses(n);
        let p = test_pair(-2.0);
        let r = TEST_ROBUST;
        let m = [-0.117, 0.029, 0.012];
        // The distance loops' block; the depth loops' adds the heading cosines and sines.
        let plain = Block {
            x: &px,
            y: &py,
            t: &pt,
            c: &[],
            s: &[],
        };
        // All six loops at one level: the Gaussian and robust log-weights, the sensor poses,
        // the heading cosines and sines, and the depth kernels' log-weights (on the headings
        // computed at that level).
        let at = |level: SimdLevel| {
            let mut g = vec![0.25; n];
            let mut rb = vec![0.25; n];
            let [mut sx, mut sy, mut st] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
            let [mut hc, mut hs] = [vec![0.0; n], vec![0.0; n]];
            let mut gd = vec![0.25; n];
            let mut rd = vec![0.25; n];
            let ran = dispatch_at(level, || {
                gaussian_body::<false, false>(
                    &p,
                    plain,
                    &mut g,
                    &mut [],
                    &mut [],
                    &mut [0.0; BLOCK],
                );
                robust_body::<false>(&p, &r, plain, &mut rb, &mut [0.0; BLOCK]);
                poses_body(m, &px, &py, &pt, &mut sx, &mut sy, &mut st);
                headings_body(&pt, &mut hc, &mut hs);
                let bd = Block {
                    c: &hc,
                    s: &hs,
                    ..plain
                };
                gaussian_body::<true, false>(&p, bd, &mut gd, &mut [], &mut [], &mut [0.0; BLOCK]);
                robust_body::<true>(&p, &r, bd, &mut rd, &mut [0.0; BLOCK]);
            });
            ran.ok().map(|()| [g, rb, sx, sy, st, hc, hs, gd, rd])
        };
        let base = levels_agree(at);
        // Power: the poses moved (a no-op would pass the comparisons).
        assert!(base[2].iter().zip(&px).all(|(s, x)| s != x));
        // The dispatched entry points, as the batch path calls them.
        let mut g = vec![0.25; n];
        kernel_gaussian::<false, false>(&p, plain, &mut g, &mut [], &mut [], &mut [0.0; BLOCK]);
        assert!(same_bits(&g, &base[0]));
        let mut rb = vec![0.25; n];
        kernel_robust::<false>(&p, &r, plain, &mut rb, &mut [0.0; BLOCK]);
        assert!(same_bits(&rb, &base[1]));
        let [mut sx, mut sy, mut st] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        sensor_poses(m, &px, &py, &pt, &mut sx, &mut sy, &mut st);
        assert!(same_bits(&sx, &base[2]) && same_bits(&sy, &base[3]) && same_bits(&st, &base[4]));
        let [mut hc, mut hs] = [vec![0.0; n], vec![0.0; n]];
        headings(&pt, &mut hc, &mut hs);
        assert!(same_bits(&hc, &base[5]) && same_bits(&hs, &base[6]));
        // Power: the depth term differs from the distance term.
        assert!(base[7].iter().zip(&base[0]).any(|(d, g)| d != g));
        let mut gd = vec![0.25; n];
        kernel_gaussian::<true, false>(
            &p,
            Block {
                c: &hc,
                s: &hs,
                ..plain
            },
            &mut gd,
            &mut [],
            &mut [],
            &mut [0.0; BLOCK],
        );
        assert!(same_bits(&gd, &base[7]));
        let mut rd = vec![0.25; n];
        kernel_robust::<true>(
            &p,
            &r,
            Block {
                c: &hc,
                s: &hs,
                ..plain
            },
            &mut rd,
            &mut [0.0; BLOCK],
        );
        assert!(same_bits(&rd, &base[8]));
    }

    /// The six single-precision loops (Gaussian, robust and common-bearing, each for distance
    /// and depth) over one block, at `level` (None: through the dispatched entry points);
    /// None if the CPU lacks the level. Outputs: per loop the log-weights, then for the
    /// common loops the residual sums and counts.
    fn single_all(
        level: Option<SimdLevel>,
        p: &Pair,
        r: &Robust,
        blocks: [Block<'_>; 2],
    ) -> Option<Vec<Vec<f64>>> {
        let n = blocks[0].x.len();
        let mut out = Vec::new();
        for (d, b) in blocks.into_iter().enumerate() {
            let mut sc = single::Scratch32::new();
            sc.load_block(&b, d == 1);
            let [mut g, mut rb, mut cg] = [vec![0.25; n], vec![0.25; n], vec![0.25; n]];
            let [mut s1, mut k] = [vec![0.0; n], vec![0.0; n]];
            let sc = &mut sc;
            let mut body = || match (level, d == 1) {
                (Some(_), false) => {
                    single::gaussian_body::<false, false>(p, b, sc, &mut g, &mut [], &mut []);
                    sc.flush(&mut g);
                    single::robust_body::<false>(p, r, b, sc, &mut rb);
                    single::gaussian_body::<false, true>(p, b, sc, &mut cg, &mut s1, &mut k);
                }
                (Some(_), true) => {
                    single::gaussian_body::<true, false>(p, b, sc, &mut g, &mut [], &mut []);
                    sc.flush(&mut g);
                    single::robust_body::<true>(p, r, b, sc, &mut rb);
                    single::gaussian_body::<true, true>(p, b, sc, &mut cg, &mut s1, &mut k);
                }
                (None, false) => {
                    single::gaussian::<false, false>(p, b, sc, &mut g, &mut [], &mut []);
                    sc.flush(&mut g);
                    single::robust::<false>(p, r, b, sc, &mut rb);
                    single::gaussian::<false, true>(p, b, sc, &mut cg, &mut s1, &mut k);
                }
                (None, true) => {
                    single::gaussian::<true, false>(p, b, sc, &mut g, &mut [], &mut []);
                    sc.flush(&mut g);
                    single::robust::<true>(p, r, b, sc, &mut rb);
                    single::gaussian::<true, true>(p, b, sc, &mut cg, &mut s1, &mut k);
                }
            };
            match level {
                Some(l) => dispatch_at(l, body).ok()?,
                None => body(),
            }
            out.extend([g, rb, cg, s1, k]);
        }
        Some(out)
    }

    /// The single-precision loops (`Precision::Single`): every vector build gives the
    /// baseline's bits (Gaussian, robust and common, distance and depth), the dispatched entry
    /// points equal it, and the results differ from the double-precision loops' (power: the
    /// `f32` path ran) by less than 1e-3 on these O(1–1000) terms (the bound itself is
    /// tested against the scalar path in tests/batch.rs). One block of 249 particles: a vector
    /// tail at 8 and at 16 lanes.
    #[test]
    fn single_levels_agree_bitwise() {
        let n = BLOCK - 7;
        let [mut px, py, pt] = test_poses(n);
        px[17] = 1.0;
        let p = test_pair(py[17]); // particle 17 sits on the landmark: bearing undefined
        let r = TEST_ROBUST;
        let [mut hc, mut hs] = [vec![0.0; n], vec![0.0; n]];
        headings(&pt, &mut hc, &mut hs);
        let plain = Block {
            x: &px,
            y: &py,
            t: &pt,
            c: &[],
            s: &[],
        };
        let depth = Block {
            c: &hc,
            s: &hs,
            ..plain
        };
        let blocks = [plain, depth];
        let base = single_all(Some(SimdLevel::Baseline), &p, &r, blocks).expect("baseline runs");
        for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
            match single_all(Some(level), &p, &r, blocks) {
                Some(v) => {
                    for (j, (a, b)) in v.iter().zip(&base).enumerate() {
                        assert!(same_bits(a, b), "{level:?}, output {j}");
                    }
                }
                None => eprintln!("skipped: {level:?} not supported by this CPU"),
            }
        }
        let dispatched = single_all(None, &p, &r, blocks).expect("dispatch runs");
        for (j, (a, b)) in dispatched.iter().zip(&base).enumerate() {
            assert!(same_bits(a, b), "dispatched, output {j}");
        }
        // Against the double-precision loops, output by output.
        let mut want: Vec<Vec<f64>> = Vec::new();
        for (d, b) in blocks.into_iter().enumerate() {
            let [mut g, mut rb, mut cg] = [vec![0.25; n], vec![0.25; n], vec![0.25; n]];
            let [mut s1, mut k] = [vec![0.0; n], vec![0.0; n]];
            if d == 0 {
                kernel_gaussian::<false, false>(&p, b, &mut g, &mut [], &mut [], &mut [0.0; BLOCK]);
                kernel_robust::<false>(&p, &r, b, &mut rb, &mut [0.0; BLOCK]);
                kernel_gaussian::<false, true>(&p, b, &mut cg, &mut s1, &mut k, &mut [0.0; BLOCK]);
            } else {
                kernel_gaussian::<true, false>(&p, b, &mut g, &mut [], &mut [], &mut [0.0; BLOCK]);
                kernel_robust::<true>(&p, &r, b, &mut rb, &mut [0.0; BLOCK]);
                kernel_gaussian::<true, true>(&p, b, &mut cg, &mut s1, &mut k, &mut [0.0; BLOCK]);
            }
            want.extend([g, rb, cg, s1, k]);
        }
        for (j, (got, want)) in base.iter().zip(&want).enumerate() {
            // The counts (outputs 4 and 9) are equal; every other output differs somewhere.
            if j % 5 == 4 {
                assert_eq!(got, want, "output {j}");
            } else {
                assert!(got.iter().zip(want).any(|(a, b)| a != b), "output {j}");
            }
            for (i, (a, b)) in got.iter().zip(want).enumerate() {
                assert!((a - b).abs() < 1e-3, "output {j}, particle {i}: {a} vs {b}");
            }
        }
        // The undefined bearing: no residual, no count.
        assert_eq!((base[3][17], base[4][17]), (0.0, 0.0));
    }

    /// The depth kernel by hand, one particle: sensor at (0, 0) heading 0.5, landmark (3, 4),
    /// measured depth 4.6 and bearing 0.4. d̂ = 3 cos 0.5 + 4 sin 0.5 = 4.55044984008793,
    /// e_d = 0.04955015991206935; e_φ = 0.4 + 0.5 − atan2(4, 3) = −0.027295218001612165.
    /// With k_range = 1/(2·0.2²) = 12.5, k_bearing = 1/(2·0.05²) = 200 and c0 = 0: the term is
    /// −12.5 e_d² − 200 e_φ² = −0.030690229341395554 − 0.14900578515110655
    /// = −0.1796960144925021.
    #[test]
    fn depth_kernel_hand_computed() {
        let p = Pair {
            mx: 3.0,
            my: 4.0,
            r: 4.6,
            phi: 0.4,
            c0: 0.0,
            k_range: 12.5,
            k_bearing: 200.0,
            bearing_undefined: -1.0,
        };
        let (px, py, pt) = ([0.0], [0.0], [0.5]);
        let [mut hc, mut hs] = [[0.0], [0.0]];
        headings(&pt, &mut hc, &mut hs);
        let b = Block {
            x: &px,
            y: &py,
            t: &pt,
            c: &hc,
            s: &hs,
        };
        let mut lw = [0.0];
        kernel_gaussian::<true, false>(&p, b, &mut lw, &mut [], &mut [], &mut [0.0; BLOCK]);
        // 1e-14: mcl-math's transcendentals are within 2 ulp of std.
        assert!((lw[0] + 0.179_696_014_492_502_1).abs() < 1e-14, "{}", lw[0]);
        // The distance kernel on the same numbers reads 4.6 as a distance (r̂ = 5): different.
        let mut lg = [0.0];
        kernel_gaussian::<false, false>(&p, b, &mut lg, &mut [], &mut [], &mut [0.0; BLOCK]);
        assert!((lg[0] - lw[0]).abs() > 1.0, "{}", lg[0]);
    }

    /// The common-bearing kernels: every vector build gives the baseline's bits (log-weights,
    /// the residual sums and counts, the correction), and their log-weights are bit for bit
    /// those of the plain kernels. The sums are checked against a scalar loop over the same
    /// residual formula, and the counts skip the particle on the landmark.
    #[test]
    fn common_kernels_agree_bitwise_and_sum_the_residuals() {
        let n = 1001;
        let [mut px, py, pt] = test_poses(n);
        let p = test_pair(py[17]);
        px[17] = 1.0; // particle 17 sits on the landmark: bearing undefined
        let c = Common {
            s2: 0.02 * 0.02,
            t2: 0.03 * 0.03,
        };
        // The distance loops' block; the depth loops' adds the heading cosines and sines.
        let plain = Block {
            x: &px,
            y: &py,
            t: &pt,
            c: &[],
            s: &[],
        };
        let at = |level: SimdLevel| {
            let [mut hc, mut hs] = [vec![0.0; n], vec![0.0; n]];
            let mut g = vec![0.25; n];
            let mut d = vec![0.25; n];
            let [mut s1, mut k] = [vec![0.0; n], vec![0.0; n]];
            let ran = dispatch_at(level, || {
                headings_body(&pt, &mut hc, &mut hs);
                gaussian_body::<false, true>(&p, plain, &mut g, &mut s1, &mut k, &mut [0.0; BLOCK]);
                gaussian_body::<true, true>(
                    &p,
                    Block {
                        c: &hc,
                        s: &hs,
                        ..plain
                    },
                    &mut d,
                    &mut s1,
                    &mut k,
                    &mut [0.0; BLOCK],
                );
                correction_body(c, &s1, &k, &mut g);
            });
            ran.ok().map(|()| [g, d, s1, k, hc, hs])
        };
        let base = levels_agree(at);
        let [g, d, s1, k, hc, hs] = &base;
        // The depth log-weights equal the plain depth kernel's, bit for bit.
        let mut plain_d = vec![0.25; n];
        kernel_gaussian::<true, false>(
            &p,
            Block {
                c: hc,
                s: hs,
                ..plain
            },
            &mut plain_d,
            &mut [],
            &mut [],
            &mut [0.0; BLOCK],
        );
        assert!(same_bits(d, &plain_d));
        // The Gaussian log-weights minus the correction equal the plain kernel's (the
        // correction is checked below): recompute both through the dispatched entry points.
        let mut plain_g = vec![0.25; n];
        kernel_gaussian::<false, false>(
            &p,
            plain,
            &mut plain_g,
            &mut [],
            &mut [],
            &mut [0.0; BLOCK],
        );
        let mut common_g = vec![0.25; n];
        let [mut s1b, mut kb] = [vec![0.0; n], vec![0.0; n]];
        kernel_gaussian::<false, true>(
            &p,
            plain,
            &mut common_g,
            &mut s1b,
            &mut kb,
            &mut [0.0; BLOCK],
        );
        assert!(same_bits(&common_g, &plain_g));
        // Sums: two detections' residuals (the same pair twice), by a scalar loop with std.
        for i in 0..n {
            let (dx, dy) = (p.mx - px[i], p.my - py[i]);
            let defined = dx * dx + dy * dy > 0.0;
            let e = mcl_geometry::angle_diff(p.phi + pt[i] - dy.atan2(dx), 0.0);
            let want_s1 = if defined { 2.0 * e } else { 0.0 };
            let want_k = if defined { 2.0 } else { 0.0 };
            // 1e-12: mcl-math's atan2 against std's, and the two wraps.
            assert!(
                (s1[i] - want_s1).abs() < 1e-12,
                "{i}: {} vs {want_s1}",
                s1[i]
            );
            assert_eq!(k[i], want_k, "{i}");
            let kt = k[i] * c.t2;
            let corr =
                c.t2 * s1[i] * s1[i] / (2.0 * c.s2 * (c.s2 + kt)) - 0.5 * (kt / c.s2).ln_1p();
            let want_g = plain_g[i] + corr;
            assert!(
                (g[i] - want_g).abs() <= 1e-12 * want_g.abs().max(1.0),
                "{i}: {} vs {want_g}",
                g[i]
            );
        }
        assert_eq!(k[17], 0.0);
        // Power: the correction moved the log-weights.
        assert!(g.iter().zip(&plain_g).filter(|(a, b)| a != b).count() > n / 2);
    }
}
