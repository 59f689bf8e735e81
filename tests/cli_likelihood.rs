//! `mcl likelihood`, `mcl sample measurement`, `mcl sample pose`: the real binary on hand-computed
//! inputs, seeds, and bad flags (exit code 2 with a message naming the flag).

mod common;

use common::{fails_with, mcl, stderr, stdout};

use std::process::Output;

/// The CSV rows after the header, which must be `header`.
fn rows(o: &Output, header: &str) -> Vec<Vec<f64>> {
    assert!(o.status.success(), "mcl failed: {}", stderr(o));
    let text = stdout(o);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header));
    lines
        .map(|l| l.split(',').map(|f| f.parse().expect("a number")).collect())
        .collect()
}

/// Table 6.4 by hand: pose (0, 0, 0.5), landmark (3, 4), z = (5.1, 0.4), σ = (0.2, 0.05):
/// ln q = 2.4932873344276394 (see the crate's unit test for the derivation).
#[test]
fn likelihood_hand_computed() {
    let o = mcl(&[
        "likelihood",
        "--pose",
        "0,0,0.5",
        "--landmark",
        "3,4",
        "--measurement",
        "5.1,0.4",
        "--sigmas",
        "0.2,0.05",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: f64 = stdout(&o).trim().parse().expect("one number");
    // 1e-12: the printed f64 round-trips; the formula is a handful of operations.
    assert!((v - 2.493_287_334_427_639_4).abs() < 1e-12, "{v}");
    // Robust: ln(0.9 q + 0.1 / (10 · 2π)).
    let o = mcl(&[
        "likelihood",
        "--pose",
        "0,0,0.5",
        "--landmark",
        "3,4",
        "--measurement",
        "5.1,0.4",
        "--sigmas",
        "0.2,0.05",
        "--robust",
        "0.1",
        "--max-range",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let r: f64 = stdout(&o).trim().parse().expect("one number");
    let want = (0.9 * 2.493_287_334_427_639_4f64.exp() + 0.1 / (10.0 * std::f64::consts::TAU)).ln();
    assert!((r - want).abs() < 1e-12, "{r} vs {want}");
}

/// Zero noise: every sampled measurement is h exactly; the same seed gives the same output.
#[test]
fn sample_measurement_zero_noise_and_seeded() {
    let o = mcl(&[
        "sample",
        "measurement",
        "--pose",
        "1,1,-3",
        "--landmark",
        "-2,-3,7",
        "--sigmas",
        "0,0,0",
        "-n",
        "5",
    ]);
    let rs = rows(&o, "range,bearing,signature");
    assert_eq!(rs.len(), 5);
    // r = 5; φ = atan2(−4, −3) − (−3) = −2.214297435588181 + 3 = 0.785702564411819.
    for r in &rs {
        assert!((r[0] - 5.0).abs() < 1e-12 && (r[1] - 0.785_702_564_411_819).abs() < 1e-12);
        assert_eq!(r[2], 7.0);
    }
    let args = [
        "sample",
        "measurement",
        "--pose",
        "0,0,0",
        "--landmark",
        "3,4",
        "--sigmas",
        "0.1,0.05",
        "-n",
        "50",
        "--seed",
        "9",
    ];
    let a = rows(&mcl(&args), "range,bearing");
    assert_eq!(a, rows(&mcl(&args), "range,bearing"));
    // 50 draws of N(5, 0.1²): the mean is within 4·0.1/√50 = 0.057 of 5.
    let mean = a.iter().map(|r| r[0]).sum::<f64>() / 50.0;
    assert!((mean - 5.0).abs() < 0.057, "{mean}");
}

/// Zero noise: every sampled pose sees the landmark at exactly the measured range and bearing.
#[test]
fn sample_pose_zero_noise() {
    let o = mcl(&[
        "sample",
        "pose",
        "--landmark",
        "2,-1",
        "--measurement",
        "4,0.3",
        "--sigmas",
        "0,0",
        "-n",
        "20",
        "--seed",
        "3",
    ]);
    let rs = rows(&o, "x,y,theta");
    assert_eq!(rs.len(), 20);
    for r in rs {
        let (dx, dy) = (2.0 - r[0], -1.0 - r[1]);
        assert!(((dx * dx + dy * dy).sqrt() - 4.0).abs() < 1e-12);
        let phi = dy.atan2(dx) - r[2];
        let d = (phi - 0.3 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        assert!(d.abs() < 1e-12, "{d}");
    }
}

#[test]
fn bad_flags_exit_2_with_a_message() {
    fails_with(
        &[
            "likelihood",
            "--pose",
            "0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,0",
            "--sigmas",
            "0.1,0.1",
        ],
        "--pose takes 3",
    );
    fails_with(
        &[
            "likelihood",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,0",
            "--sigmas",
            "0,0.1",
        ],
        "sigma_range = 0 is out of range",
    );
    fails_with(
        &[
            "likelihood",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,x",
            "--sigmas",
            "0.1,0.1",
        ],
        "--measurement",
    );
    fails_with(
        &[
            "likelihood",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,0",
            "--sigmas",
            "0.1,0.1",
            "--robust",
            "1.5",
            "--max-range",
            "10",
        ],
        "z_rand is 1.5",
    );
    fails_with(
        &[
            "likelihood",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,0",
            "--sigmas",
            "0.1,0.1",
            "--robust",
            "0.1",
        ],
        "--max-range",
    );
    fails_with(
        &[
            "sample",
            "measurement",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--sigmas",
            "-1,0.1",
        ],
        "sigma_range is -1",
    );
    fails_with(
        &[
            "sample",
            "measurement",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4,1",
            "--sigmas",
            "0.1,0.1",
        ],
        "--sigmas takes 3",
    );
    fails_with(
        &[
            "sample",
            "measurement",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--sigmas",
            "0.1,0.1",
            "-n",
            "0",
        ],
        "-n must be at least 1",
    );
    fails_with(
        &[
            "sample",
            "pose",
            "--landmark",
            "3,4",
            "--measurement",
            "0,0.2",
            "--sigmas",
            "0.1,0.1",
        ],
        "range must be > 0",
    );
    fails_with(
        &[
            "sample",
            "pose",
            "--landmark",
            "3,4",
            "--measurement",
            "2,0.2",
            "--sigmas",
            "0.1,nan",
        ],
        "--sigmas",
    );
    fails_with(
        &["sample", "pose", "--landmark", "3,4", "--sigmas", "0.1,0.1"],
        "--measurement",
    );
}

/// `mcl likelihood` with the given pose, landmark, measurement, sigmas and extra flags.
fn likelihood_args<'a>(
    pose: &'a str,
    landmark: &'a str,
    measurement: &'a str,
    sigmas: &'a str,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let mut v = vec![
        "likelihood",
        "--pose",
        pose,
        "--landmark",
        landmark,
        "--measurement",
        measurement,
        "--sigmas",
        sigmas,
    ];
    v.extend_from_slice(extra);
    v
}

#[test]
fn likelihood_rejects_inputs_whose_result_would_not_be_finite() {
    // Used to print -inf (huge coordinates) or NaN (sigmas whose squares underflow).
    for (pose, landmark, z, sigmas, needle) in [
        (
            "1e308,0,0",
            "3,4",
            "5,0.93",
            "0.1,0.05",
            "--pose 1e308,0,0: x = 1e308 is out of range",
        ),
        (
            "0,0,0",
            "1e308,0",
            "5,0.93",
            "0.1,0.05",
            "--landmark 1e308,0: x = 1e308",
        ),
        (
            "0,0,0",
            "3,4",
            "1e308,0",
            "0.1,0.05",
            "--measurement 1e308,0: range = 1e308",
        ),
        (
            "0,0,0",
            "3,4",
            "5,0.93",
            "1e-320,0.05",
            "--sigmas 1e-320,0.05: sigma_range = 1e-320",
        ),
        (
            "0,0,0",
            "3,4",
            "5,0.93",
            "1e-200,1e-200",
            "must be in [1e-100, 1e9]",
        ),
        (
            "0,0,0",
            "3,4,1",
            "5,0.93,1",
            "0.1,0.05,1e-200",
            "sigma_signature = 1e-200",
        ),
        // Angles beyond 1e6 rad used to collapse to 0.
        (
            "0,0,1e17",
            "3,4",
            "5,0.93",
            "0.1,0.05",
            "--pose 0,0,1e17: theta = 1e17",
        ),
        (
            "0,0,0",
            "3,4",
            "5,1e17",
            "0.1,0.05",
            "--measurement 5,1e17: bearing = 1e17",
        ),
    ] {
        fails_with(&likelihood_args(pose, landmark, z, sigmas, &[]), needle);
    }
    // The bounds themselves are accepted and give a finite number.
    let o = mcl(&likelihood_args(
        "1e9,0,1e6",
        "-1e9,0",
        "1e9,0",
        "1e-100,1e-100",
        &[],
    ));
    let ll: f64 = stdout(&o).trim().parse().expect("a number");
    assert!(ll.is_finite(), "{ll}");
}

#[test]
fn likelihood_sensor_flags_need_robust_and_take_negative_numbers() {
    let base = ("0,0,0", "3,4", "5,0.93", "0.1,0.05");
    let run = |extra: &[&str], needle: &str| {
        fails_with(
            &likelihood_args(base.0, base.1, base.2, base.3, extra),
            needle,
        );
    };
    // Options that did nothing without --robust.
    run(
        &["--max-range", "10"],
        "--max-range applies only with --robust",
    );
    run(&["--fov", "1"], "--fov applies only with --robust");
    // Negative values as a separate argument reach the range checks (were "unexpected
    // argument '-0'").
    run(
        &["--robust", "-0.1", "--max-range", "10"],
        "--robust -0.1: outlier weight z_rand is -0.1",
    );
    run(&["--robust", "0.1", "--max-range", "-1"], "max_range is -1");
    run(
        &["--robust", "0.1", "--max-range", "10", "--fov", "-1"],
        "field_of_view is -1",
    );
    run(
        &["--robust", "0.1", "--max-range", "1e308"],
        "--max-range = 1e308 is out of range",
    );
    // A sensor so small that max_range·fov underflows to 0 (1e-320 m × 1e-320 rad): the
    // outlier density is still finite, ln z_rand − ln max_range − ln fov (it was +inf, which
    // the CLI refused); the Gaussian term (ln 31.8) is far below it and drops out.
    let o = mcl(&likelihood_args(
        base.0,
        base.1,
        base.2,
        base.3,
        &[
            "--robust",
            "0.5",
            "--max-range",
            "1e-320",
            "--fov",
            "1e-320",
        ],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let ll: f64 = stdout(&o).trim().parse().expect("a number");
    let want = 0.5f64.ln() - 2.0 * 1e-320f64.ln();
    // 1e-12 relative: the printed value's 17 digits and two ln roundings; the Gaussian term it
    // drops is e^(3.5 − 1473) relative, far below.
    assert!((ll - want).abs() <= 1e-12 * want, "{ll} vs {want}");
    let o = mcl(&likelihood_args(
        base.0,
        base.1,
        base.2,
        base.3,
        &["--robust", "0.1", "--max-range", "10", "--fov", "1"],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn sample_measurement_rejects_a_landmark_at_the_sensor_and_huge_values() {
    let args = |pose: &'static str, landmark: &'static str, n: &'static str| {
        vec![
            "sample",
            "measurement",
            "--pose",
            pose,
            "--landmark",
            landmark,
            "--sigmas",
            "0.1,0.05",
            "-n",
            n,
        ]
    };
    fails_with(
        &args("0,0,0", "0,0", "10"),
        "--landmark 0,0 is at the sensor's position (--pose 0,0,0)",
    );
    fails_with(
        &args("1,2,3", "1,2", "10"),
        "--landmark 1,2 is at the sensor's position (--pose 1,2,3)",
    );
    // Used to print a range of inf.
    fails_with(
        &args("0,0,0", "1e308,1e308", "10"),
        "--landmark 1e308,1e308: x = 1e308",
    );
    fails_with(
        &args("0,0,1e17", "3,4", "10"),
        "--pose 0,0,1e17: theta = 1e17",
    );
    fails_with(
        &args("0,0,0", "3,4", "18446744073709551615"),
        "-n 18446744073709551615 is too large",
    );
    // The book's sampler does not truncate: a landmark within σ_r gives negative ranges
    // (documented in --help).
    let r = rows(&mcl(&args("0,0,0", "0.01,0", "200")), "range,bearing");
    assert_eq!(r.len(), 200);
    assert!(r.iter().any(|z| z[0] < 0.0));
    assert!(r.iter().all(|z| z[0].is_finite() && z[1].is_finite()));
}

#[test]
fn sample_pose_range_checks_name_the_flag() {
    for (landmark, z, needle) in [
        ("1e308,0", "2,0.2", "--landmark 1e308,0: x = 1e308"),
        ("3,4", "1e308,0.2", "--measurement 1e308,0.2: range = 1e308"),
        ("3,4", "2,1e17", "--measurement 2,1e17: bearing = 1e17"),
    ] {
        fails_with(
            &[
                "sample",
                "pose",
                "--landmark",
                landmark,
                "--measurement",
                z,
                "--sigmas",
                "0.1,0.1",
            ],
            needle,
        );
    }
    fails_with(
        &[
            "sample",
            "pose",
            "--landmark",
            "3,4",
            "--measurement",
            "2,0.2",
            "--sigmas",
            "1e308,0.1",
        ],
        "--sigmas 1e308,0.1: sigma_range = 1e308",
    );
}

/// Signatures without σ_s were dropped without a word (the result was the range-bearing term
/// alone): an error, exit 2.
#[test]
fn signatures_without_a_signature_sigma_are_an_error() {
    for (lm, z) in [
        ("3,4,1", "5,0.93,1"),
        ("3,4,1", "5,0.93"),
        ("3,4", "5,0.93,1"),
    ] {
        fails_with(
            &[
                "likelihood",
                "--pose",
                "0,0,0",
                "--landmark",
                lm,
                "--measurement",
                z,
                "--sigmas",
                "0.1,0.05",
            ],
            "--sigmas has no σ_s",
        );
    }
}
