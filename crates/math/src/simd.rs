//! Runtime choice of the widest x86-64 vector instruction set, bit-identical on every path.
//!
//! The crate's kernels (and the callers' kernels built on them) use only correctly rounded IEEE
//! operations (`+ − × ÷ √` and the fused multiply-add `mul_add`), comparisons/selects and integer
//! bit operations, and Rust never contracts a plain `a * b + c` into a fused multiply-add, so
//! compiling the same loop for SSE2, AVX2 + FMA or AVX-512 changes how many lanes run at once but
//! not a single result bit (tested in `tests/dispatch.rs`). [`dispatch`] therefore may pick the
//! widest set the CPU has at run time without breaking "same seed, same bits" across machines,
//! and [`SimdLevel::cap`] may lower it for the whole process (to time a smaller CPU's path).
//!
//! `mul_add` is one rounding of the exact `a·b + c` wherever it runs: a hardware FMA on the AVX2 +
//! FMA and AVX-512 levels and on aarch64 (NEON), the Rust runtime's correctly rounded `fma`/`fmaf`
//! on baseline x86-64 (SSE2 has no FMA; compiler-builtins' port of musl's). So the baseline level
//! gives the same bits but runs the kernels several times slower; every x86-64 CPU with AVX2 has
//! FMA too (Intel since Haswell, AMD since Excavator), and [`SimdLevel::Avx2`] requires both.
//!
//! Measured on the 2-core x86-64 VM (see `NOTES.md`): AVX2/AVX-512 make the slice functions
//! 1.5–3× faster than the baseline SSE2 build; this is the benchmark that justifies the one
//! `unsafe` block below.
//!
//! On other architectures (aarch64: NEON is baseline) [`dispatch`] just calls the closure.

/// A vector instruction-set level [`dispatch_at`] can compile a closure for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[non_exhaustive]
pub enum SimdLevel {
    /// The build target's own features (SSE2 on baseline x86-64, NEON on aarch64).
    Baseline,
    /// x86-64 AVX2 with FMA (4 × f64 lanes).
    Avx2,
    /// x86-64 AVX-512F (8 × f64 lanes).
    Avx512,
}

/// [`SimdLevel::detect`]'s answer, cached: 0 before the first call, else `1 + level`.
#[cfg(target_arch = "x86_64")]
static DETECTED: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

impl SimdLevel {
    /// Every level, narrowest first (the order of `Ord`).
    pub const ALL: [SimdLevel; 3] = [Self::Baseline, Self::Avx2, Self::Avx512];

    /// The level the kernels run at: the widest this CPU supports, or lower under a
    /// [`SimdLevel::cap`].
    ///
    /// Cached in a static after the first call, so a call is one relaxed load and a compare:
    /// the kernels call it per block (std's `is_x86_feature_detected!`, a call into std per
    /// feature, took 1.6 % of the single-precision step's samples; ninth session).
    #[inline]
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            match DETECTED.load(std::sync::atomic::Ordering::Relaxed) {
                1 => Self::Baseline,
                2 => Self::Avx2,
                3 => Self::Avx512,
                _ => Self::detect_and_cache(),
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Self::Baseline
    }

    /// The first [`SimdLevel::detect`]: asks the CPU and caches the answer (racing first calls
    /// store the same value; a [`SimdLevel::cap`] racing it may be overwritten by it).
    #[cfg(target_arch = "x86_64")]
    #[cold]
    #[inline(never)]
    fn detect_and_cache() -> Self {
        let level = Self::cpu();
        Self::store(level);
        level
    }

    #[cfg(target_arch = "x86_64")]
    fn store(level: Self) {
        let code = match level {
            Self::Baseline => 1,
            Self::Avx2 => 2,
            Self::Avx512 => 3,
        };
        DETECTED.store(code, std::sync::atomic::Ordering::Relaxed);
    }

    /// The widest level this CPU supports, asked of the CPU on every call (a [`SimdLevel::cap`]
    /// does not change it). [`SimdLevel::detect`] is the level the kernels run at.
    #[cold]
    pub fn cpu() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                Self::Avx512
            } else if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")
            {
                Self::Avx2
            } else {
                Self::Baseline
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Self::Baseline
    }

    /// Caps the level every kernel runs at, for the whole process: from now on
    /// [`SimdLevel::detect`] (and so [`dispatch`] and every kernel of this workspace) answers
    /// the lower of `max` and [`SimdLevel::cpu`]. Returns the level now in effect. A later call
    /// replaces the cap: `cap(SimdLevel::Avx512)` lifts it.
    ///
    /// Every level gives the same bits (the module docs), so a cap changes speed only, never a
    /// result; it lets one CPU run and time the code path of a smaller one (`mcl bench
    /// --simd avx2`). Kernels running on other threads meanwhile switch at their next block.
    /// On other architectures than x86-64 there is only [`SimdLevel::Baseline`], and this does
    /// nothing.
    ///
    /// # Example
    /// (`standalone_crate`: in a process of its own, as the cap holds for the whole process.)
    /// ```standalone_crate
    /// use mcl_math::SimdLevel;
    ///
    /// let now = SimdLevel::cap(SimdLevel::Baseline);
    /// assert_eq!((now, SimdLevel::detect()), (SimdLevel::Baseline, SimdLevel::Baseline));
    /// let x = mcl_math::sin_cos(0.5).0; // the same bits at every level
    /// assert_eq!(SimdLevel::cap(SimdLevel::Avx512), SimdLevel::cpu());
    /// assert_eq!(mcl_math::sin_cos(0.5).0, x);
    /// ```
    pub fn cap(max: Self) -> Self {
        let level = Self::cpu().min(max);
        #[cfg(target_arch = "x86_64")]
        Self::store(level);
        level
    }

    /// The level's name, as [`SimdLevel::from_str`](std::str::FromStr) reads it: `baseline`,
    /// `avx2` or `avx512`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Baseline => "baseline",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
        }
    }

    /// Whether code compiled for `self` may run: `self` ≤ [`SimdLevel::detect`], so this CPU
    /// has it and no [`SimdLevel::cap`] is below it.
    #[inline]
    pub fn is_supported(self) -> bool {
        self <= Self::detect()
    }
}

impl std::fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is not a [`SimdLevel`]'s.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParseSimdLevelError {
    /// The rejected name.
    pub name: String,
}

impl std::fmt::Display for ParseSimdLevelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "`{}` is not a vector level: expected baseline, avx2 or avx512",
            self.name
        )
    }
}

impl std::error::Error for ParseSimdLevelError {}

impl std::str::FromStr for SimdLevel {
    type Err = ParseSimdLevelError;

    /// `baseline`, `avx2` or `avx512` (ASCII case ignored).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| ParseSimdLevelError { name: s.to_owned() })
    }
}

/// Runs `f` compiled for the widest vector instruction set of this CPU ([`SimdLevel::detect`]).
///
/// Results are bit-identical to calling `f()` directly as long as `f` does only what this
/// crate's kernels do (correctly rounded operations, `mul_add` included; no calls into libm
/// whose result depends on the CPU). For
/// `f`'s loop to be widened, everything it calls per element must be inlined into it: the
/// crate's lane functions are `#[inline(always)]`; mark your own chunk kernel the same way.
///
/// # Example
/// ```
/// let x = vec![0.5; 1000];
/// let mut out = vec![0.0; 1000];
/// mcl_math::dispatch(|| {
///     for (o, v) in out.iter_mut().zip(&x) {
///         *o = mcl_math::sin_cos(*v).0;
///     }
/// });
/// assert_eq!(out[7], mcl_math::sin_cos(0.5).0);
/// ```
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    let level = SimdLevel::detect();
    match dispatch_at(level, f) {
        Ok(r) => r,
        // `detect` only returns supported levels; this arm is unreachable in practice.
        Err(f) => f(),
    }
}

/// Runs `f` compiled for `level`, or gives `f` back if this CPU does not support `level`.
///
/// For tests and benchmarks that compare levels; production code calls [`dispatch`].
///
/// # Errors
/// Returns `Err(f)` when `level` is not supported by this CPU, or is above a
/// [`SimdLevel::cap`] (or is not an x86-64 level on this architecture).
#[inline(always)]
pub fn dispatch_at<R, F: FnOnce() -> R>(level: SimdLevel, f: F) -> Result<R, F> {
    if !level.is_supported() {
        return Err(f);
    }
    match level {
        SimdLevel::Baseline => Ok(f()),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `is_supported` checked above that this CPU has AVX2 and FMA.
        SimdLevel::Avx2 => Ok(unsafe { run_avx2(f) }),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `is_supported` checked above that this CPU has AVX-512F.
        SimdLevel::Avx512 => Ok(unsafe { run_avx512(f) }),
        #[cfg(not(target_arch = "x86_64"))]
        _ => Err(f),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn run_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}
