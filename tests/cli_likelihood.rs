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
        "sigma_range is 0",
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
