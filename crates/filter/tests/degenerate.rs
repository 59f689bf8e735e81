//! A degenerate update (every particle's likelihood zero) through `ParticleFilter::step`, on
//! both of its paths: the ESS policy (normalise, then decide) and the policy "always" (the
//! fused normalise-and-resample call). Either way the step reports `UpdateStatus::Degenerate`
//! with the error, the weights are uniform afterwards, and the set is resampled only with
//! Augmented MCL (probrob.md §5.6: the book's w_avg = 0 forces the resample with injection at
//! the estimator's probability, which is positive here: the averages are kept, not reset).

mod common;

use common::{arena, filter, normal_step, prior, world};
use mcl_filter::{AugmentedConfig, FilterConfig, Injection, UpdateStatus};
use mcl_likelihood::{Detection, RangeBearing};
use mcl_resample::{ResamplePolicy, WeightError};

#[test]
fn degenerate_update_on_both_resample_paths() {
    let w = world(23, 10, 3, None);
    let prior = prior();
    // A range no particle can explain: (r − r̂)² overflows, ln p = −∞ for every particle.
    let id = w.map.landmarks()[0].id;
    let hopeless = vec![Detection::known(id, RangeBearing::new(1e300, 0.0))];
    for (policy, name) in [
        (ResamplePolicy::default(), "ess"),
        (ResamplePolicy::always(), "always"),
    ] {
        for augmented in [false, true] {
            let what = format!("{name}, augmented {augmented}");
            let mut cfg = FilterConfig::new(3000, 4);
            cfg.policy = policy;
            if augmented {
                // Without the reset the averages stay defined, so w_avg = 0 gives p > 0.
                let mut aug = AugmentedConfig::new(Injection::Uniform(arena()));
                aug.reset_on_positive_probability = false;
                cfg.augmented = Some(aug);
            }
            let mut f = filter(cfg, prior.clone());
            // One normal step first: Augmented MCL's averages start equal (w_fast = w_slow), so the
            // degenerate step's w_avg = 0 gives p = 1 − 0.9/0.999 ≈ 0.1.
            normal_step(&mut f, &w, 0, &what);
            // The probability the step must use: the estimator's after observing w_avg = 0.
            let want_p = f
                .recovery()
                .cloned()
                .map_or(0.0, |mut rec| rec.observe(f64::NEG_INFINITY));
            let r = f
                .step(&w.controls[1], &hopeless, &w.map)
                .expect("a valid frame, if a hopeless one");
            match r.update {
                UpdateStatus::Degenerate(WeightError::AllZero { len }) => {
                    assert_eq!(len, 3000, "{what}")
                }
                ref other => panic!("{what}: {other:?}"),
            }
            assert_eq!(r.ess, 3000.0, "{what}");
            assert_eq!(r.resampled, augmented, "{what}: {r:?}");
            assert_eq!(r.injection_probability, want_p, "{what}: {r:?}");
            // p·N ≈ 0.1 · 3000 expected injections with recovery; none without.
            assert_eq!(want_p > 0.0, augmented, "{what}: p {want_p}");
            assert_eq!(r.injected > 0, augmented, "{what}: {r:?}");
            let u = -(3000f64).ln();
            assert!(f.log_weights().iter().all(|&l| l == u), "{what}");
        }
    }
}
