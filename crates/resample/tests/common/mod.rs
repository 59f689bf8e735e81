//! Shared helpers of the integration tests: exact per-index count variances (`probrob.md` §5.7).

#![allow(dead_code, unreachable_pub)]

use mcl_resample::Scheme;

/// The count of index `i` is a constant plus a sum of independent Bernoulli(q_k): the constant
/// and the q_k of every index, for `m` outputs from the normalised weights `w`.
pub struct Exact {
    pub constant: Vec<f64>,
    pub q: Vec<Vec<f64>>,
}

impl Exact {
    /// `Var_i = Σ_k q_k (1 − q_k)`.
    pub fn var(&self, i: usize) -> f64 {
        self.q[i].iter().map(|q| q * (1.0 - q)).sum()
    }

    /// The fourth cumulant `κ4,i = Σ_k q_k(1 − q_k)(1 − 6 q_k(1 − q_k))`.
    pub fn kappa4(&self, i: usize) -> f64 {
        self.q[i]
            .iter()
            .map(|q| {
                let v = q * (1.0 - q);
                v * (1.0 - 6.0 * v)
            })
            .sum()
    }

    /// `E[c_i] = constant + Σ q_k`.
    pub fn mean(&self, i: usize) -> f64 {
        self.constant[i] + self.q[i].iter().sum::<f64>()
    }
}

/// Normalises non-negative weights.
pub fn normalised(raw: &[f64]) -> Vec<f64> {
    let t: f64 = raw.iter().sum();
    raw.iter().map(|w| w / t).collect()
}

/// Stratified with `m` strata on weights `w` (summing to 1): q_{i,k} = m·|I_i ∩ [k/m, (k+1)/m)|.
fn stratified_q(w: &[f64], m: usize) -> Vec<Vec<f64>> {
    let mut q = vec![Vec::new(); w.len()];
    let mut lo = 0.0;
    for (i, &wi) in w.iter().enumerate() {
        let hi = lo + wi;
        // Strata overlapping [lo, hi), in units of 1/m.
        let (a, b) = (lo * m as f64, hi * m as f64);
        let mut k = a.floor() as usize;
        while (k as f64) < b && k < m {
            let overlap = b.min(k as f64 + 1.0) - a.max(k as f64);
            if overlap > 0.0 {
                q[i].push(overlap);
            }
            k += 1;
        }
        lo = hi;
    }
    q
}

/// The exact description of `scheme` with `m` outputs from normalised weights `w`.
pub fn exact(scheme: Scheme, w: &[f64], m: usize) -> Exact {
    let n = w.len();
    let mf = m as f64;
    match scheme {
        Scheme::Multinomial => Exact {
            constant: vec![0.0; n],
            q: w.iter().map(|&wi| vec![wi; m]).collect(),
        },
        Scheme::Systematic => Exact {
            constant: w.iter().map(|&wi| (mf * wi).floor()).collect(),
            q: w.iter()
                .map(|&wi| {
                    let f = mf * wi - (mf * wi).floor();
                    vec![f]
                })
                .collect(),
        },
        Scheme::Stratified => Exact {
            constant: vec![0.0; n],
            q: stratified_q(w, m),
        },
        Scheme::Residual => {
            let floors: Vec<f64> = w.iter().map(|&wi| (mf * wi).floor()).collect();
            let r = m - floors.iter().sum::<f64>() as usize;
            let rem: Vec<f64> = w.iter().zip(&floors).map(|(&wi, f)| mf * wi - f).collect();
            let q = if r == 0 {
                vec![Vec::new(); n]
            } else {
                stratified_q(&normalised(&rem), r)
            };
            Exact {
                constant: floors,
                q,
            }
        }
        _ => unreachable!("a scheme this test does not know"),
    }
}

/// Mean and unbiased sample variance of each index's count over the trials.
pub struct Moments {
    pub trials: usize,
    pub mean: Vec<f64>,
    pub var: Vec<f64>,
    pub min: Vec<u32>,
    pub max: Vec<u32>,
}

pub fn moments(counts: impl Iterator<Item = Vec<u32>>, n: usize) -> Moments {
    let mut s1 = vec![0.0; n];
    let mut s2 = vec![0.0; n];
    let mut min = vec![u32::MAX; n];
    let mut max = vec![0; n];
    let mut t = 0;
    for c in counts {
        t += 1;
        for i in 0..n {
            let x = f64::from(c[i]);
            s1[i] += x;
            s2[i] += x * x;
            min[i] = min[i].min(c[i]);
            max[i] = max[i].max(c[i]);
        }
    }
    let tf = t as f64;
    let mean: Vec<f64> = s1.iter().map(|s| s / tf).collect();
    let var = (0..n)
        .map(|i| (s2[i] - tf * mean[i] * mean[i]) / (tf - 1.0))
        .collect();
    Moments {
        trials: t,
        mean,
        var,
        min,
        max,
    }
}

/// FNV-1a over the little-endian bytes of the ancestors: a compact golden value.
pub fn fnv1a(ancestors: &[u32]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for a in ancestors {
        for b in a.to_le_bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}
