//! A degenerate update (every particle's likelihood zero) through `ParticleFilter::step`, on
//! both of its paths: the ESS policy (normalise, then decide) and the policy "always" (the
//! fused normalise-and-resample call). Either way the step reports `UpdateStatus::Degenerate`
//! with the error, the weights are uniform afterwards, and the set is resampled only with
//! Augmented MCL (probrob.md §5.6: the book's w_avg = 0 forces the resample with injection at
//! the estimator's probability, which may be 0 when its averages were just reset).

mod common;

use common::{arena, filter, start_pose, world};
use mcl_filter::{AugmentedConfig, FilterConfig, Initialization, Injection, UpdateStatus};
use mcl_geometry::PoseGaussian;
use mcl_likelihood::{Detection, RangeBearing};
use mcl_resample::{ResamplePolicy, WeightError};

#[test]
fn degenerate_update_on_both_resample_paths() {
    let w = world(23, 10, 3, None);
    let prior = Initialization::Gaussian(
        PoseGaussian::from_variances(start_pose(), [0.01, 0.01, 0.0025]).expect("valid prior"),
    );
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
                cfg.augmented = Some(AugmentedConfig::new(Injection::Uniform(arena())));
            }
            let mut f = filter(cfg, prior.clone());
            // Two normal steps first (Augmented MCL's averages get defined).
            for t in 0..2 {
                let r = f
                    .step(&w.controls[t], &w.frames[t], &w.map)
                    .expect("valid frame");
                assert!(
                    matches!(r.update, UpdateStatus::Normal { .. }),
                    "{what}: {r:?}"
                );
            }
            let r = f
                .step(&w.controls[2], &hopeless, &w.map)
                .expect("a valid frame, if a hopeless one");
            match r.update {
                UpdateStatus::Degenerate(WeightError::AllZero { len }) => {
                    assert_eq!(len, 3000, "{what}")
                }
                ref other => panic!("{what}: {other:?}"),
            }
            assert_eq!(r.ess, 3000.0, "{what}");
            assert_eq!(r.resampled, augmented, "{what}: {r:?}");
            if augmented {
                assert_eq!(
                    r.injected > 0,
                    r.injection_probability > 0.0,
                    "{what}: {r:?}"
                );
            } else {
                assert_eq!((r.injection_probability, r.injected), (0.0, 0), "{what}");
            }
            let u = -(3000f64).ln();
            assert!(f.log_weights().iter().all(|&l| l == u), "{what}");
        }
    }
}
