//! Value stability: the first outputs of the samplers for fixed seeds. A change here is a
//! value-breaking change (CHANGELOG). Tolerance 1e-12: the values pass through libm's sin, cos,
//! atan2 and the normal sampler, whose last bits may differ between platforms' libm.

use mcl_geometry::{DVec2, Pose2};
use mcl_likelihood::{Landmark, LandmarkModel, RangeBearing, RangeBearingNoise};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs().max(1.0)
}

#[test]
fn sample_measurement_first_values() {
    let model = LandmarkModel::new(0.1, 0.05).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let pose = Pose2::new(0.5, -0.5, 0.3).unwrap();
    let l = Landmark::new(6, 3.0, 4.0);
    let got: Vec<(f64, f64)> = (0..3)
        .map(|_| {
            let z = model.sample(&pose, &l, &mut rng);
            (z.range, z.bearing)
        })
        .collect();
    let want = WANT_MEASUREMENT;
    for (g, w) in got.iter().zip(want.iter()) {
        assert!(close(g.0, w.0) && close(g.1, w.1), "{got:?}");
    }
}

#[test]
fn sample_pose_first_values() {
    let noise = RangeBearingNoise::new(0.1, 0.05).unwrap();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let z = RangeBearing::new(4.0, 0.7);
    let got: Vec<[f64; 3]> = (0..3)
        .map(|_| {
            let p = noise
                .sample_sensor_pose(DVec2::new(1.0, -2.0), &z, &mut rng)
                .unwrap();
            [p.x(), p.y(), p.theta()]
        })
        .collect();
    for (g, w) in got.iter().zip(WANT_POSE.iter()) {
        assert!((0..3).all(|k| close(g[k], w[k])), "{got:?}");
    }
}

/// Recorded from this implementation (seed 1); plausibility: r̂ = 5.1478, φ̂ = 0.7638, σ = (0.1, 0.05).
const WANT_MEASUREMENT: [(f64, f64); 3] = [
    (5.232214931855718, 0.7994758580390894),
    (4.956227926131625, 0.7863226459217828),
    (5.066235949822361, 0.7816140792609286),
];
/// Recorded from this implementation (seed 1); each lies ≈ 4 m from the landmark (1, −2).
const WANT_POSE: [[f64; 3]; 3] = [
    [2.537108791375879, -5.770260654781774, 1.353710510406108],
    [0.906867503106073, -5.9173139426886205, 0.8291099669809112],
    [4.997516632193134, -2.3304350916996404, 2.398267724698682],
];
