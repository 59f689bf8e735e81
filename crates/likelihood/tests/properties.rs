//! Property tests: finite inputs give finite scores (never NaN), the batch path equals the scalar
//! path on arbitrary poses, and h's bearing is always in (−π, π].

use mcl_geometry::{DVec2, Pose2};
use mcl_likelihood::{
    Detection, Landmark, LandmarkMap, LandmarkModel, MeasurementModel, RangeBearing, SensorSpec,
    predict,
};
use proptest::prelude::*;
use std::f64::consts::PI;

fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![-1e3..1e3f64, Just(0.0), -1e-9..1e-9f64]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn predicted_bearing_is_wrapped(x in coord(), y in coord(), t in -10.0..10.0f64, mx in coord(), my in coord()) {
        let (r, phi) = predict(&Pose2::new_unchecked(x, y, t), DVec2::new(mx, my));
        prop_assert!(r >= 0.0 && r.is_finite());
        prop_assert!(phi > -PI && phi <= PI, "{}", phi);
    }

    #[test]
    fn scores_are_finite_and_batch_equals_scalar(
        poses in proptest::collection::vec((coord(), coord(), -PI..PI), 1..40),
        z in (0.0..50.0f64, -PI..PI),
        unknown in any::<bool>(),
        robust in any::<bool>(),
    ) {
        let map = LandmarkMap::new(vec![
            Landmark::new(6, 1.0, 2.0),
            Landmark::new(7, -3.0, 0.5),
            Landmark::new(8, 0.0, 0.0),
        ]).unwrap();
        let mut model = LandmarkModel::new(0.1, 0.02).unwrap();
        if robust {
            model = model
                .with_sensor(SensorSpec::new(60.0, 2.0 * PI, 0.0).unwrap()).unwrap()
                .with_robust(0.05).unwrap();
        }
        let m = RangeBearing::new(z.0, z.1);
        let frame = [
            Detection::known(6, m),
            Detection::known(8, RangeBearing::new(z.0 * 0.5, -z.1)),
            if unknown { Detection::unknown(m) } else { Detection::known(7, m) },
        ];
        let x: Vec<f64> = poses.iter().map(|p| p.0).collect();
        let y: Vec<f64> = poses.iter().map(|p| p.1).collect();
        let t: Vec<f64> = poses.iter().map(|p| p.2).collect();
        let mut lw = vec![0.0; poses.len()];
        model.accumulate_log_likelihood(&frame, &map, &x, &y, &t, &mut lw).unwrap();
        for (i, p) in poses.iter().enumerate() {
            let s = model.log_likelihood(&Pose2::new_unchecked(p.0, p.1, p.2), &frame, &map).unwrap();
            prop_assert!(s.is_finite() && !s.is_nan(), "{}", s);
            // Relative 1e-10, as in tests/batch.rs (terms up to ~1e8 at 1 km, σ_r = 0.1).
            prop_assert!((lw[i] - s).abs() <= 1e-10 * s.abs().max(1.0), "{} vs {}", lw[i], s);
        }
    }
}
