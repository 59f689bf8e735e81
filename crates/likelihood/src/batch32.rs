//! The single-precision pair loops of the batch form ([`Precision::Single`](mcl_math::Precision::Single)).
//!
//! # Layout
//! A loop that mixes `f64` and `f32` is vectorised at the width of its `f64` values (8 lanes
//! with AVX-512), so the `f32` half would run at half the register width and gain nothing
//! (measured: a pair with only the square root and `atan2` in `f32` was no faster than the
//! `f64` one, 36.0 against 35.2 µs for `likelihood/gaussian/K=6/1000`; the command is in
//! DESIGN.md, "The precision lever"). So each (block, detection) runs three steps, the middle
//! one pure `f32`:
//!
//! 1. `Δx`, `Δy` from the landmark to the block's sensor poses, in `f64`, rounded to `f32`;
//! 2. the pair's log-term (without `c0`) and wrapped bearing residual in `f32`, in three loops
//!    over the block (16 lanes with AVX-512, 8 with AVX2): `atan2_f32`'s ratio (its one
//!    division, [`mcl_math::atan2_f32_ratio`]); the bearing from the ratio
//!    ([`mcl_math::atan2_f32_finish`]); range or depth, the residuals, the wrap, the weighted
//!    squares. The same bits as one loop, but shorter dependency chains per iteration, so the
//!    out-of-order core overlaps more iterations: 1.17–1.29× faster on the AMD AVX2 machine
//!    (`likelihood/gaussian-single/K={6,20}/{1e3,1e6}`; `docs/performance.md`, seventeenth
//!    session);
//! 3. the terms converted to `f64` and added to the log-weights with `c0` (or through the robust
//!    mixture), and for the common bearing error the residuals and counts to the block sums.
//!
//! Without the robust mixture or the common bearing error (the plain Gaussian model), step 3
//! runs once per block instead of once per detection: step 2 adds each detection's term to
//! an `f32` sum per particle, and [`Scratch32::flush`] adds `Σ c0` and that sum to the
//! log-weights after the frame's last detection (measured: step 3 was 12 % of the pair loops'
//! time with K = 6; `docs/performance.md`, seventh session).
//!
//! The sensor headings (and for depth their cosines and sines) are rounded to `f32` once per
//! block. Everything stays in L1 (9 KiB of `f32` scratch per block of 256).
//!
//! # Error
//! With `u = 2⁻²⁴` (one `f32` rounding) and `r̂`, `e_r`, `e_φ`, `φ`, `θ` the exact predicted
//! range, range residual, bearing residual, measured bearing and sensor heading, the computed
//! residuals are within
//! `ε_r = 16u·(|r̂| + |e_r|)` and `ε_φ = SINGLE_BEARING_ERROR + 8u·(|φ| + |θ| + 2π)` of the
//! exact ones (the `f32` rounding of `Δ`, of the wrapped heading and bearing and of every
//! operation, `atan2_f32`'s error, and the wrap by a rounded 2π), and the pair's log-term within
//! `k_r·ε_r·(2|e_r| + ε_r) + k_φ·ε_φ·(2|e_φ| + ε_φ) + 4u·(k_r e_r² + k_φ e_φ²)` (the last part
//! the rounding of the weighted squares). Summing a frame's K plain Gaussian terms in `f32`
//! adds at most `(K − 1)·u·Σ|q_k|` (the terms as computed), where `q_k` is the pair's term
//! without `c0`. The tests check this bound against the scalar `f64` path (`tests/batch.rs`).
//!
//! # The bearing wrap
//! The block's headings are wrapped to [−π, π] in `f64` when they are rounded to `f32` (once
//! per block and frame, any heading below 2⁵¹ rad) and each detection's bearing when its
//! constants are, so the residual `φ + θ − atan2` lies in [−3π, 3π] and one conditional ±2π
//! wraps it: two comparisons and selects of `e ∓ 2π`, all beside each other, where rounding
//! `e/2π` to an integer is four dependent steps on the loop's longest chain (ninth session:
//! `docs/performance.md`).

use super::{BLOCK, Block, Pair, Robust, mix};

const TAU32: f32 = std::f32::consts::TAU;
const PI32: f32 = std::f32::consts::PI;

/// The single-precision loops' per-block data and per-detection scratch (on the stack of
/// the batch call, reused by every block and detection; 9 KiB).
pub(crate) struct Scratch32 {
    /// The block's sensor headings, and for depth their cosines and sines, rounded to `f32`.
    t: [f32; BLOCK],
    c: [f32; BLOCK],
    s: [f32; BLOCK],
    /// One detection's differences, terms and residuals.
    dx: [f32; BLOCK],
    dy: [f32; BLOCK],
    q: [f32; BLOCK],
    e: [f32; BLOCK],
    /// One detection's `atan2_f32` ratios, then its predicted bearings `atan2_f32(Δy, Δx)`
    /// (loops of their own, module docs).
    a: [f32; BLOCK],
    /// The block's plain Gaussian terms summed over the frame's detections so far, and their
    /// `c0`s (in `f64`); added to the log-weights by [`Scratch32::flush`].
    acc: [f32; BLOCK],
    c0: f64,
    /// True when `acc` and `c0` hold terms not yet flushed.
    pending: bool,
}

impl Scratch32 {
    pub(crate) fn new() -> Self {
        Self {
            t: [0.0; BLOCK],
            c: [0.0; BLOCK],
            s: [0.0; BLOCK],
            dx: [0.0; BLOCK],
            dy: [0.0; BLOCK],
            q: [0.0; BLOCK],
            e: [0.0; BLOCK],
            a: [0.0; BLOCK],
            acc: [0.0; BLOCK],
            c0: 0.0,
            pending: false,
        }
    }

    /// Adds the block's plain Gaussian sum to its log-weights `lw` (the block's, as passed to
    /// the pair loops), `lw[i] += Σc0 + f64(acc_i)`, and clears it (nothing to add if no plain
    /// Gaussian term was summed).
    pub(crate) fn flush(&mut self, lw: &mut [f64]) {
        if !self.pending {
            return;
        }
        let n = lw.len();
        let c0 = self.c0;
        let acc = &mut self.acc[..n];
        let lw = &mut lw[..n];
        mcl_math::dispatch(
            #[inline(always)]
            || {
                for i in 0..n {
                    lw[i] += c0 + f64::from(acc[i]);
                    acc[i] = 0.0;
                }
            },
        );
        self.c0 = 0.0;
        self.pending = false;
    }

    /// Wraps a block's headings to [−π, π] and rounds them (and with `depth` their cosines and
    /// sines) to `f32`, through the widest vector build.
    pub(crate) fn load_block(&mut self, b: &Block<'_>, depth: bool) {
        debug_assert!(
            !self.pending,
            "a block's plain Gaussian sum was not flushed"
        );
        mcl_math::dispatch(
            #[inline(always)]
            || {
                let n = b.t.len();
                wrap_round_into(b.t, &mut self.t[..n]);
                if depth {
                    round_into(b.c, &mut self.c[..n]);
                    round_into(b.s, &mut self.s[..n]);
                }
            },
        )
    }
}

/// `dst[i] = f32(reduce_angle(src[i]))`: wrapped to [−π, π] in `f64`, then rounded
/// (|src| < 2⁵¹; non-finite stays non-finite or NaN).
#[inline(always)]
fn wrap_round_into(src: &[f64], dst: &mut [f32]) {
    let src = &src[..dst.len()];
    for (d, s) in dst.iter_mut().zip(src) {
        *d = mcl_math::reduce_angle(*s) as f32;
    }
}

#[inline(always)]
fn round_into(src: &[f64], dst: &mut [f32]) {
    let src = &src[..dst.len()];
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s as f32;
    }
}

/// A detection's constants in `f32`.
#[derive(Clone, Copy)]
struct Pair32 {
    r: f32,
    phi: f32,
    k_range: f32,
    k_bearing: f32,
    bearing_undefined: f32,
}

impl Pair32 {
    fn new(p: &Pair) -> Self {
        Self {
            r: p.r as f32,
            // Wrapped (module docs, "The bearing wrap"): |φ| ≤ π.
            phi: mcl_math::wrap_angle(p.phi) as f32,
            k_range: p.k_range as f32,
            k_bearing: p.k_bearing as f32,
            bearing_undefined: p.bearing_undefined as f32,
        }
    }

    /// The log-term (without c0) and wrapped bearing residual at one sensor pose, all in
    /// `f32`: the `f32` counterpart of `Pair::quad_and_residual` (and with `DEPTH` of
    /// `Pair::quad_depth_and_residual`, with the heading's cosine `c` and sine `s`). The bearing
    /// is undefined where `Δx = Δy = 0` in `f32`; the residual is 0 there.
    #[inline(always)]
    fn term<const DEPTH: bool>(
        &self,
        dx: f32,
        dy: f32,
        t: f32,
        c: f32,
        s: f32,
        at: f32,
    ) -> (f32, f32) {
        let defined = (dx != 0.0) | (dy != 0.0);
        let er = if DEPTH {
            self.r - dx.mul_add(c, dy * s)
        } else {
            self.r - dx.mul_add(dx, dy * dy).sqrt()
        };
        // |φ|, |θ| ≤ π (wrapped), so |e| ≤ 3π: one conditional 2π (module docs).
        let e = self.phi + t - at;
        let eb = if e > PI32 {
            e - TAU32
        } else if e < -PI32 {
            e + TAU32
        } else {
            e
        };
        let (b, eb) = if defined {
            (-self.k_bearing * eb * eb, eb)
        } else {
            (self.bearing_undefined, 0.0)
        };
        ((-self.k_range * er).mul_add(er, b), eb)
    }
}

/// Steps 1 and 2 of the module docs over a block of `n` particles: the differences, then the
/// `f32` terms (the bearings first, in two loops of their own), into `sc.q` (and the residuals
/// into `sc.e`), or with `SUM` added to the block's frame sum `sc.acc` (the residuals unused
/// then).
#[inline(always)]
fn terms<const DEPTH: bool, const SUM: bool>(
    p: &Pair,
    b: &Block<'_>,
    sc: &mut Scratch32,
    n: usize,
) {
    let (x, y) = (&b.x[..n], &b.y[..n]);
    let (dx, dy) = (&mut sc.dx[..n], &mut sc.dy[..n]);
    for i in 0..n {
        dx[i] = (p.mx - x[i]) as f32;
        dy[i] = (p.my - y[i]) as f32;
    }
    let p32 = Pair32::new(p);
    {
        let (dx, dy, a) = (&sc.dx[..n], &sc.dy[..n], &mut sc.a[..n]);
        for i in 0..n {
            a[i] = mcl_math::atan2_f32_ratio(dy[i], dx[i]);
        }
        for i in 0..n {
            a[i] = mcl_math::atan2_f32_finish(dy[i], dx[i], a[i]);
        }
    }
    let (dx, dy, t, a) = (&sc.dx[..n], &sc.dy[..n], &sc.t[..n], &sc.a[..n]);
    let (c, s) = (&sc.c[..n], &sc.s[..n]);
    let (q, e, acc) = (&mut sc.q[..n], &mut sc.e[..n], &mut sc.acc[..n]);
    for i in 0..n {
        let (qi, ei) = p32.term::<DEPTH>(dx[i], dy[i], t[i], c[i], s[i], a[i]);
        if SUM {
            acc[i] += qi;
        } else {
            (q[i], e[i]) = (qi, ei);
        }
    }
}

/// The Gaussian pair loops of a block in single precision, through the widest vector build.
/// With `COMMON`: `lw[i] += c0 + f64(q_i)`, and the residuals and counts of the defined
/// bearings added to `s1` and `k` (as the double-precision `gaussian_body`). Without: `q_i`
/// added to the block's `f32` sum and `c0` to its `Σc0`, for [`Scratch32::flush`] (`lw` only
/// gives the length).
pub(crate) fn gaussian<const DEPTH: bool, const COMMON: bool>(
    p: &Pair,
    b: Block<'_>,
    sc: &mut Scratch32,
    lw: &mut [f64],
    s1: &mut [f64],
    k: &mut [f64],
) {
    mcl_math::dispatch(
        #[inline(always)]
        || gaussian_body::<DEPTH, COMMON>(p, b, sc, lw, s1, k),
    )
}

/// The body of [`gaussian`] (for the vector-level tests).
#[inline(always)]
pub(crate) fn gaussian_body<const DEPTH: bool, const COMMON: bool>(
    p: &Pair,
    b: Block<'_>,
    sc: &mut Scratch32,
    lw: &mut [f64],
    s1: &mut [f64],
    k: &mut [f64],
) {
    let n = lw.len();
    if !COMMON {
        // Loops 1 and 2 only: the term goes to the block's f32 sum (module docs).
        terms::<DEPTH, true>(p, &b, sc, n);
        sc.c0 += p.c0;
        sc.pending = true;
        return;
    }
    terms::<DEPTH, false>(p, &b, sc, n);
    let q = &sc.q[..n];
    for i in 0..n {
        lw[i] += p.c0 + f64::from(q[i]);
    }
    {
        let (s1, k, e) = (&mut s1[..n], &mut k[..n], &sc.e[..n]);
        let (dx, dy) = (&sc.dx[..n], &sc.dy[..n]);
        for i in 0..n {
            s1[i] += f64::from(e[i]);
            k[i] += if (dx[i] != 0.0) | (dy[i] != 0.0) {
                1.0
            } else {
                0.0
            };
        }
    }
}

/// The robust pair loops of a block in single precision, through the widest vector build:
/// `lw[i] += mix(c0 − signature + ln(1 − z_rand) + f64(q_i))` (the mixture in `f64`).
pub(crate) fn robust<const DEPTH: bool>(
    p: &Pair,
    r: &Robust,
    b: Block<'_>,
    sc: &mut Scratch32,
    lw: &mut [f64],
) {
    mcl_math::dispatch(
        #[inline(always)]
        || robust_body::<DEPTH>(p, r, b, sc, lw),
    )
}

/// The body of [`robust`] (for the vector-level tests).
#[inline(always)]
pub(crate) fn robust_body<const DEPTH: bool>(
    p: &Pair,
    r: &Robust,
    b: Block<'_>,
    sc: &mut Scratch32,
    lw: &mut [f64],
) {
    let n = lw.len();
    terms::<DEPTH, false>(p, &b, sc, n);
    let q = &sc.q[..n];
    let g0 = p.c0 - r.signature + r.ln_in;
    for i in 0..n {
        lw[i] += mix(g0 + f64::from(q[i]), r);
    }
}
