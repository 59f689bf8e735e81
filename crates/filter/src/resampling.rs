//! The filter's use of the resamplers.

use crate::particles::Particles;

/// Placeholder until mcl-resample lands: the systematic scheme only.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scheme {
    /// Systematic (low-variance) resampling.
    #[default]
    Systematic,
}

/// Converts normalised log-weights to cumulative normalised weights in place; the last is 1.
pub(crate) fn cumulative_in_place(lw: &mut [f64]) {
    let mut acc = 0.0;
    for l in lw.iter_mut() {
        acc += l.exp();
        *l = acc;
    }
    if let Some(last) = lw.last_mut() {
        *last = 1.0;
    }
}

/// First index with `cum[i] > u`, clamped to the last index.
pub(crate) fn search(cum: &[f64], u: f64) -> usize {
    cum.partition_point(|&c| c <= u).min(cum.len() - 1)
}

/// Resamples `particles` by `scheme`, using `scratch` as the second buffer.
pub(crate) fn resample_in_place(
    _scheme: Scheme,
    lw: &mut [f64],
    ancestors: &mut Vec<u32>,
    particles: &mut Particles,
    scratch: &mut Particles,
    seed: u64,
    step: u64,
) {
    use rand::RngExt;
    let n = lw.len();
    cumulative_in_place(lw);
    let mut rng = crate::streams::stream_rng(seed, step, crate::streams::Stage::Resample, 0);
    let r = (1.0 - rng.random::<f64>()) / n as f64;
    ancestors.clear();
    let mut i = 0;
    for m in 0..n {
        let u = r + m as f64 / n as f64;
        while u > lw[i] && i < n - 1 {
            i += 1;
        }
        ancestors.push(i as u32);
    }
    scratch.resize(n);
    for (j, &a) in ancestors.iter().enumerate() {
        scratch.x[j] = particles.x[a as usize];
        scratch.y[j] = particles.y[a as usize];
        scratch.theta[j] = particles.theta[a as usize];
    }
    std::mem::swap(particles, scratch);
}
