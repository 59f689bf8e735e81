//! Value stability: the first samples for fixed seeds. A change here is a value-breaking change
//! (CHANGELOG). Tolerance 1e-12: libm and the batch kernels' sin_cos may differ by a few ulp across
//! platforms; the normal streams (rand_distr's ziggurat on Xoshiro256++ for the scalar samplers, mcl_math's
//! Box–Muller on a `LaneRng` seeded from it for the odometry and velocity batch kernels) are exact.

use mcl_geometry::Pose2;
use mcl_sampling::{
    FreePoint2, MotionModel, OdometryControl, OdometryModel, OmniControl, OmniPose, PointControl,
    UnicycleEuler, VelocityControl, VelocityModel, seeded_rng,
};

fn scalar<M: MotionModel>(m: &M, u: &M::Control) -> Vec<[f64; 3]> {
    let mut rng = seeded_rng(1);
    let mut p = Pose2::new(1.0, 2.0, 0.3).unwrap();
    (0..3)
        .map(|_| {
            p = m.sample(&p, u, &mut rng);
            [p.x(), p.y(), p.theta()]
        })
        .collect()
}

fn batch<M: MotionModel>(m: &M, u: &M::Control) -> Vec<[f64; 3]> {
    let mut rng = seeded_rng(1);
    let (mut x, mut y, mut t) = ([1.0, -1.0, 0.5], [2.0, 0.0, -3.0], [0.3, -3.0, 3.1]);
    m.sample_batch(u, &mut x, &mut y, &mut t, &mut rng);
    (0..3).map(|i| [x[i], y[i], t[i]]).collect()
}

fn check(label: &str, got: &[[f64; 3]], want: &[[f64; 3]]) {
    for (g, w) in got.iter().zip(want) {
        for k in 0..3 {
            assert!((g[k] - w[k]).abs() < 1e-12, "{label}: {got:?}");
        }
    }
}

#[test]
fn first_samples_are_stable() {
    let vel = VelocityModel::new([0.01, 0.02, 0.03, 0.04, 0.05, 0.06]).unwrap();
    let vu = VelocityControl::new(1.0, 0.5, 0.5).unwrap();
    let odo = OdometryModel::new([0.01, 0.02, 0.03, 0.04]).unwrap();
    let ou = OdometryControl::from_poses(
        &Pose2::new(0.0, 0.0, 0.1).unwrap(),
        &Pose2::new(0.3, 0.12, 0.5).unwrap(),
    );
    let pt = FreePoint2::with_action_noise([0.01, 0.02]).unwrap();
    let pu = PointControl::new(1.0, -1.0, 0.5).unwrap();
    let om = OmniPose::with_state_noise([0.01, 0.02, 0.03]).unwrap();
    let omu = OmniControl::new(1.0, -1.0, 0.5, 0.5).unwrap();
    let eu = UnicycleEuler::with_action_noise([0.01, 0.02]).unwrap();
    // Regression pins (recorded from this implementation), not correctness checks: those are
    // the golden vectors and the statistical tests.
    let want: [(&str, [[f64; 3]; 3]); 7] = [
        (
            "velocity scalar",
            [
                [1.4920210875089523, 2.2442482042392173, 0.3773294243593785],
                [1.9639570693380068, 2.4789741014537965, 0.5914279753539213],
                [2.473247626447094, 2.9274646099815067, 0.7527708962500638],
            ],
        ),
        (
            "velocity batch",
            [
                [1.4825901819030392, 2.1922701131354505, 0.4902795889089223],
                [
                    -1.4427711309003077,
                    -0.08737218055878744,
                    -2.7439145291714055,
                ],
                [
                    -0.08135111236499737,
                    -3.0463818655713824,
                    -2.7811845023253357,
                ],
            ],
        ),
        (
            "odometry scalar",
            [
                [1.2269775022127867, 2.1345966535088756, 0.7452358165556866],
                [1.4375495220259715, 2.463613492492803, 1.1040499487097315],
                [1.5435031357060538, 2.759071011959055, 1.3829464940362832],
            ],
        ),
        (
            "odometry batch",
            [
                [1.3374474052558292, 2.212963053573662, 0.6706092393337626],
                [
                    -1.3950763286740022,
                    -0.19798122967601603,
                    -2.6129892749415564,
                ],
                [0.17507482644566064, -3.05404284182384, -2.9164127349254136],
            ],
        ),
        (
            "point batch",
            [
                [1.5421999306811087, 1.5505977832322482, 0.3],
                [-0.595793572180938, -0.4680036677328168, -3.0],
                [0.9592104396644304, -3.4746625865639347, 3.1],
            ],
        ),
        (
            "omni batch",
            [
                [1.5843998613622177, 1.6011955664644963, 0.21816133188819792],
                [
                    -0.4547503529615537,
                    -0.6153702988595963,
                    -2.6879362656797015,
                ],
                [1.2948351470285973, -3.4842311217872983, -3.0687968048146157],
            ],
        ),
        (
            "euler batch",
            [
                [1.5179833781810375, 2.160231035566645, 0.6005977832322482],
                [-1.400161330618541, -0.05704161435167617, -2.718003667732817],
                [
                    0.041186708358820545,
                    -2.9809057257224705,
                    -2.907847893743521,
                ],
            ],
        ),
    ];
    let got = [
        scalar(&vel, &vu),
        batch(&vel, &vu),
        scalar(&odo, &ou),
        batch(&odo, &ou),
        batch(&pt, &pu),
        batch(&om, &omu),
        batch(&eu, &vu),
    ];
    for ((label, w), g) in want.iter().zip(&got) {
        check(label, g, w);
    }
}
