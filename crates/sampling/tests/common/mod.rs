//! Statistics helpers shared by the statistical tests.
#![allow(dead_code, unreachable_pub)]

use mcl_geometry::{DMat3, angle_diff};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

/// One-sample Kolmogorov–Smirnov statistic of `z` against N(0, 1).
pub fn ks_standard_normal(mut z: Vec<f64>) -> f64 {
    z.sort_by(f64::total_cmp);
    let n = z.len() as f64;
    let phi = Normal::standard();
    let mut d: f64 = 0.0;
    for (i, &zi) in z.iter().enumerate() {
        let f = phi.cdf(zi);
        d = d.max((i as f64 + 1.0) / n - f).max(f - i as f64 / n);
    }
    d
}

/// Critical value of the KS statistic at α = 1e-3 (asymptotic Kolmogorov distribution):
/// `sqrt(−ln(α/2)/2)/sqrt(n) = 1.94947/sqrt(n)`; 0.004359 at n = 2e5.
pub fn ks_critical_1e3(n: usize) -> f64 {
    (-(1e-3f64 / 2.0).ln() / 2.0).sqrt() / (n as f64).sqrt()
}

/// Mean `(x̄, ȳ, θ̄)` (θ̄ the circular mean) and the unbiased sample covariance of a cloud, with
/// heading deviations `angle_diff(θ_i, θ̄)`.
pub fn cloud_mean_cov(x: &[f64], y: &[f64], t: &[f64]) -> ([f64; 3], [[f64; 3]; 3]) {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let (s, c) = t
        .iter()
        .fold((0.0, 0.0), |(s, c), a| (s + a.sin(), c + a.cos()));
    let mt = s.atan2(c);
    let mut cov = [[0.0; 3]; 3];
    for i in 0..x.len() {
        let d = [x[i] - mx, y[i] - my, angle_diff(t[i], mt)];
        for r in 0..3 {
            for q in 0..3 {
                cov[r][q] += d[r] * d[q];
            }
        }
    }
    for row in &mut cov {
        for v in row {
            *v /= n - 1.0;
        }
    }
    ([mx, my, mt], cov)
}

/// The §10 item 4 check: `e_ij = |C − P|_ij / sqrt(P_ii P_jj) < 4.5·sqrt((1 + ρ_ij²)/N)` for
/// every i ≤ j. Returns the largest ratio `e_ij / bound_ij` (pass when < 1).
pub fn linearisation_ratio(c: &[[f64; 3]; 3], p: &DMat3, n: usize) -> f64 {
    let pe = |r: usize, q: usize| p.col(q)[r];
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        for j in i..3 {
            let scale = (pe(i, i) * pe(j, j)).sqrt();
            let rho = pe(i, j) / scale;
            let e = (c[i][j] - pe(i, j)).abs() / scale;
            let bound = 4.5 * ((1.0 + rho * rho) / n as f64).sqrt();
            worst = worst.max(e / bound);
        }
    }
    worst
}

/// Critical value of χ² with `dof` degrees of freedom at α = 1e-3.
pub fn chi2_critical_1e3(dof: usize) -> f64 {
    ChiSquared::new(dof as f64)
        .expect("dof > 0")
        .inverse_cdf(1.0 - 1e-3)
}

/// 3-point Gauss–Legendre nodes and weights on [−1, 1].
pub const GL3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// A χ² goodness-of-fit test of a sampled cloud against a pose-space log-density, on a
/// `k × k × k` grid over `lo..hi`. Each bin's expected count is `n ×` the density integrated
/// with 3-point Gauss–Legendre per axis; bins with expected count < 5 are pooled with the mass
/// outside the grid into one cell whose expected count is `n` minus the rest (so a density that
/// does not integrate to 1 fails too). Returns `(χ², critical value at α = 1e-3, cells)`, or an
/// error when the density is not a candidate at all (it puts more than `n` counts in the bins,
/// or no bin reaches 5 expected counts).
pub fn chi2_pose_grid(
    x: &[f64],
    y: &[f64],
    t: &[f64],
    lo: [f64; 3],
    hi: [f64; 3],
    k: usize,
    log_density: impl Fn(f64, f64, f64) -> f64,
) -> Result<(f64, f64, usize), String> {
    let n = x.len();
    let w = [0, 1, 2].map(|a| (hi[a] - lo[a]) / k as f64);
    let mut observed = vec![0usize; k * k * k];
    for i in 0..n {
        let p = [x[i], y[i], t[i]];
        let idx = [0, 1, 2].map(|a| ((p[a] - lo[a]) / w[a]).floor());
        if idx.iter().all(|&v| v >= 0.0 && v < k as f64) {
            let [a, b, c] = idx.map(|v| v as usize);
            observed[(a * k + b) * k + c] += 1;
        }
    }
    let vol = w[0] * w[1] * w[2] / 8.0;
    let mut chi2 = 0.0;
    let (mut used_obs, mut used_exp, mut cells) = (0usize, 0.0, 0usize);
    for a in 0..k {
        for b in 0..k {
            for c in 0..k {
                let centre = [
                    lo[0] + (a as f64 + 0.5) * w[0],
                    lo[1] + (b as f64 + 0.5) * w[1],
                    lo[2] + (c as f64 + 0.5) * w[2],
                ];
                let mut integral = 0.0;
                for &(u0, w0) in &GL3 {
                    for &(u1, w1) in &GL3 {
                        for &(u2, w2) in &GL3 {
                            let px = centre[0] + 0.5 * w[0] * u0;
                            let py = centre[1] + 0.5 * w[1] * u1;
                            let pt = centre[2] + 0.5 * w[2] * u2;
                            integral += w0 * w1 * w2 * log_density(px, py, pt).exp();
                        }
                    }
                }
                let expected = n as f64 * integral * vol;
                if expected >= 5.0 {
                    let o = observed[(a * k + b) * k + c];
                    chi2 += (o as f64 - expected).powi(2) / expected;
                    used_obs += o;
                    used_exp += expected;
                    cells += 1;
                }
            }
        }
    }
    // The pooled cell: everything else.
    let rest_obs = (n - used_obs) as f64;
    let rest_exp = n as f64 - used_exp;
    if rest_exp <= 0.0 {
        return Err(format!("binned expected counts {used_exp} exceed n = {n}"));
    }
    if cells == 0 {
        return Err("no bin has 5 expected counts: the density misses the cloud".into());
    }
    chi2 += (rest_obs - rest_exp).powi(2) / rest_exp;
    cells += 1;
    Ok((chi2, chi2_critical_1e3(cells - 1), cells))
}
