//! Extreme but type-valid scenarios built programmatically (the third adversarial pass).

use mcl_sim::{Kidnap, MotionSpec, Scenario, ScenarioError, simulate};

/// The robustness tests' small scenario (`data/small.toml`, shared with the crate's unit tests
/// and the CLI's), its waypoints replaced by one control script of the same 5 s.
const BASE: &str = include_str!("data/small.toml");
const WAYPOINTS: &str = "waypoints = [[5.0, 0.0], [5.0, 5.0]]\nspeed = 0.5\nmax_turn_rate = 0.6\n";
const SCRIPT: &str = "script = [ { duration = 5.0, v = 0.3, omega = 0.1 } ]\n";

fn base() -> Scenario {
    assert!(
        BASE.contains(WAYPOINTS),
        "data/small.toml changed its waypoints"
    );
    Scenario::from_toml_str(&BASE.replace(WAYPOINTS, SCRIPT)).unwrap()
}

/// Catches: with a control script, the steering law's keys (`speed`, `max_turn_rate`,
/// `tolerance`, `repeat`) were accepted and ignored, even NaN or negative values, and a scenario
/// built in code or read from TOML ran as if they were absent.
#[test]
fn waypoint_keys_with_a_script_are_errors() {
    let mut cases: Vec<(Scenario, &str)> = Vec::new();
    let mut s = base();
    s.trajectory.speed = Some(f64::NAN);
    cases.push((s, "trajectory.speed"));
    let mut s = base();
    s.trajectory.max_turn_rate = Some(-1.0);
    cases.push((s, "trajectory.max_turn_rate"));
    let mut s = base();
    s.trajectory.tolerance = Some(0.25);
    cases.push((s, "trajectory.tolerance"));
    let mut s = base();
    s.trajectory.repeat = true;
    cases.push((s, "trajectory.repeat"));
    for (s, key) in cases {
        for e in [
            simulate(&s).unwrap_err(),
            Scenario::from_toml_str(&s.to_toml_string().unwrap()).unwrap_err(),
        ] {
            match &e {
                ScenarioError::Invalid { parameter, .. } => assert_eq!(parameter, key, "{e}"),
                other => panic!("{key}: {other}"),
            }
            assert!(e.to_string().contains("only with waypoints"), "{e}");
        }
    }
    simulate(&base()).unwrap();
}

/// Catches: a noise-free trajectory that drives out of the dataset bounds (100 m/s for 1e11 s)
/// was reported as "motion.alpha is too large", blaming a noise that is zero; and with the
/// odometry model, odometry poses beyond `MAX_ABS_COORDINATE` (the true pose kidnapped back
/// in bounds) surfaced as `ScenarioError::Data`, documented as "a bug if it ever happens".
#[test]
fn trajectories_beyond_the_bounds_are_named_for_what_they_are() {
    let mut s = base();
    s.duration = 1e11;
    s.control_rate = 1e-10;
    s.measurement_rate = 1e-10;
    s.trajectory.script[0].duration = 1e11;
    s.trajectory.script[0].v = 100.0;
    s.trajectory.script[0].omega = 0.0;
    s.motion = MotionSpec::Velocity { alpha: [0.0; 6] };
    let e = simulate(&s).unwrap_err();
    assert!(matches!(e, ScenarioError::Diverged { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("trajectory") && !msg.contains("too large"),
        "{msg}"
    );

    let mut s = base();
    s.duration = 2e4;
    s.control_rate = 1.0;
    s.measurement_rate = 1.0;
    s.trajectory.script[0].duration = 2e4;
    s.trajectory.script[0].v = 100.0;
    s.trajectory.script[0].omega = 0.0;
    s.motion = MotionSpec::Odometry { alpha: [0.0; 4] };
    s.sensor.false_detection_rate = 0.0;
    s.kidnap = vec![Kidnap {
        at: 5000.0,
        to: [5e5, 0.0, std::f64::consts::PI],
    }];
    let e = simulate(&s).unwrap_err();
    match e {
        ScenarioError::OdometryDiverged { t, pose } => {
            assert!(pose[0] > 1e6 && t > 1e4 && t < 1.01e4, "{t} {pose:?}");
        }
        other => panic!("{other}"),
    }
}
