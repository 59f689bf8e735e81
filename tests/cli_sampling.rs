//! `mcl sample motion`: the real binary on golden inputs, bad flags and the plot.

mod common;

use common::{fails_with, mcl, stderr, stdout};

use std::process::Output;

/// The CSV rows after the `x,y,theta` header.
fn rows(o: &Output) -> Vec<[f64; 3]> {
    assert!(o.status.success(), "mcl failed: {}", stderr(o));
    let text = stdout(o);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,theta"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().expect("a number")).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// All numbers in a JSON text, in order (the keys' letters split off as non-numbers; the
/// callers check the count).
fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c)))
        .filter_map(|t| t.parse().ok())
        .collect()
}

#[test]
fn velocity_noise_free_golden_vector() {
    // probrob.md §1.3 test 1; 1e-9: the vector's ten digits.
    let o = mcl(&[
        "sample",
        "motion",
        "--model",
        "velocity",
        "--alphas",
        "0,0,0,0,0,0",
        "--pose",
        "1,2,0.3",
        "--control",
        "1,0.5",
        "--dt",
        "0.5",
        "-n",
        "3",
    ]);
    let r = rows(&o);
    assert_eq!(r.len(), 3);
    for p in r {
        assert!((p[0] - 1.4543340445).abs() < 1e-9 && (p[1] - 2.2056239341).abs() < 1e-9);
        assert!((p[2] - 0.55).abs() < 1e-9);
    }
}

#[test]
fn odometry_noise_free_golden_vector_with_negative_values() {
    // probrob.md §3.3 test 1: heading wraps to −2.98.
    let o = mcl(&[
        "sample",
        "motion",
        "--model",
        "odometry",
        "--alphas",
        "0,0,0,0",
        "--odom-from",
        "0,0,0.1",
        "--odom-to",
        "0.30,0.12,0.5",
        "--pose",
        "2,-1,2.9",
        "-n",
        "2",
    ]);
    for p in rows(&o) {
        assert!((p[0] - 1.6771347198).abs() < 1e-9, "{p:?}");
        assert!((p[1] + 1.0125702358).abs() < 1e-9, "{p:?}");
        assert!((p[2] + 2.9831853072).abs() < 1e-9, "{p:?}");
    }
}

#[test]
fn seeded_samples_are_reproducible() {
    let args = [
        "sample",
        "motion",
        "--model",
        "velocity",
        "--alphas",
        "0.01,0.01,0.01,0.01,0.01,0.01",
        "--control",
        "1,0.5",
        "-n",
        "50",
        "--seed",
        "7",
    ];
    let a = mcl(&args);
    let b = mcl(&args);
    assert_eq!(stdout(&a), stdout(&b));
    let mut other = args.to_vec();
    let last = other.len() - 1;
    other[last] = "8";
    assert_ne!(stdout(&a), stdout(&mcl(&other)));
    assert_eq!(rows(&a).len(), 50);
}

#[test]
fn linearized_prints_mean_and_covariance_json() {
    // Odometry straight 1 m, only α3 = 0.01: var(x) = α3·1² = 0.01; start cov adds 1e-4 to x.
    let o = mcl(&[
        "sample",
        "motion",
        "--model",
        "odometry",
        "--alphas",
        "0,0,0.01,0",
        "--odom-from",
        "0,0,0",
        "--odom-to",
        "1,0,0",
        "--linearized",
        "--cov",
        "1e-4,0,0",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.starts_with("{\"mean\":[") && text.contains("\"cov\":[["),
        "{text}"
    );
    let v = numbers(&text);
    assert_eq!(v.len(), 12, "{text}");
    // 1e-15: two roundings.
    assert!((v[0] - 1.0).abs() < 1e-15 && v[1].abs() < 1e-15 && v[2].abs() < 1e-15);
    assert!((v[3] - 0.0101).abs() < 1e-15, "{text}");
    // Linear growth gives the same here (|δ| = 1), and the velocity model's Σθθ carries the γ̂ term.
    let o = mcl(&[
        "sample",
        "motion",
        "--model",
        "velocity",
        "--alphas",
        "0,0,0,0,1e-4,0",
        "--control",
        "1,0",
        "--dt",
        "0.5",
        "--linearized",
    ]);
    let v = numbers(&stdout(&o));
    // Σθθ = Δt²·α5·v² = 0.25e-4; 1e-18: round-off.
    assert!((v[11] - 0.25e-4).abs() < 1e-18, "{v:?}");
}

#[test]
fn the_simple_models_run_with_state_and_action_noise() {
    for args in [
        vec![
            "--model",
            "point",
            "--control",
            "1,0",
            "--noise",
            "state",
            "--R",
            "0.01,0.01",
        ],
        vec!["--model", "point", "--control", "1,0", "--M", "0.01,0.01"],
        vec![
            "--model",
            "omni",
            "--control",
            "1,0,0.5",
            "--M",
            "0.01,0.01,0.01",
        ],
        vec!["--model", "euler", "--control", "1,0.5", "--M", "0.01,0.01"],
        vec![
            "--model",
            "euler",
            "--control",
            "1,0.5",
            "--noise",
            "state",
            "--R",
            "0.01,0.01,0.001",
        ],
    ] {
        let mut full = vec!["sample", "motion", "-n", "20"];
        full.extend(args.iter());
        let r = rows(&mcl(&full));
        assert_eq!(r.len(), 20, "{args:?}");
        assert!(
            r.iter()
                .all(|p| p[2] > -std::f64::consts::PI && p[2] <= std::f64::consts::PI)
        );
    }
}

#[test]
fn bad_values_name_the_flag_and_exit_2() {
    for (args, needle) in [
        (
            vec!["--model", "velocity", "--alphas", "1,2", "--control", "1,0"],
            "--alphas",
        ),
        (
            vec![
                "--model",
                "velocity",
                "--alphas",
                "0,0,0,0,0,-1",
                "--control",
                "1,0",
            ],
            "alpha6",
        ),
        (
            vec![
                "--model",
                "velocity",
                "--alphas",
                "0,0,0,0,0,0",
                "--control",
                "1,0",
                "--dt",
                "0",
            ],
            "--dt",
        ),
        (
            vec!["--model", "velocity", "--alphas", "0,0,0,0,0,0"],
            "--control",
        ),
        (
            vec![
                "--model",
                "odometry",
                "--alphas",
                "0,0,0,0",
                "--odom-from",
                "0,0,0",
            ],
            "--odom-to",
        ),
        (vec!["--model", "point", "--control", "1,0"], "--M"),
        (
            vec![
                "--model",
                "point",
                "--control",
                "1,0",
                "--noise",
                "state",
                "--M",
                "1,1",
            ],
            "--M",
        ),
        (
            vec!["--model", "omni", "--control", "1,0", "--M", "1,1,1"],
            "--control",
        ),
        (
            vec!["--model", "euler", "--control", "1,0", "--alphas", "1,1"],
            "--alphas",
        ),
        (
            vec![
                "--model",
                "velocity",
                "--alphas",
                "0,0,0,0,0,0",
                "--control",
                "1,0",
                "--pose",
                "1,x,0",
            ],
            "--pose",
        ),
        (vec!["--model", "bogus"], "--model"),
        (
            vec![
                "--model",
                "velocity",
                "--alphas",
                "0,0,0,0,0,0",
                "--control",
                "1,0",
                "-n",
                "0",
            ],
            "-n",
        ),
    ] {
        let mut full = vec!["sample", "motion"];
        full.extend(args.iter());
        let o = mcl(&full);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn plot_writes_an_svg() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_sampling_cloud.svg");
    let _ = std::fs::remove_file(&path);
    let p = path.to_str().expect("utf-8 path");
    let o = mcl(&[
        "sample",
        "motion",
        "--model",
        "velocity",
        "--alphas",
        "0.01,0.01,0.01,0.01,0.01,0.01",
        "--control",
        "1,0.5",
        "-n",
        "200",
        "--plot",
        p,
    ]);
    assert_eq!(rows(&o).len(), 200);
    let svg = std::fs::read_to_string(&path).expect("the plot was written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    // 200 sample dots plus the start-pose dot.
    assert_eq!(svg.matches("<circle").count(), 201);
}

/// `mcl sample motion args` is refused with `needle` in the message (see `fails_with`).
fn motion_fails_with(args: &[&str], needle: &str) {
    fails_with(&with(&["sample", "motion"], args), needle);
}

const VEL: [&str; 4] = [
    "--model",
    "velocity",
    "--alphas",
    "0.01,0.01,0.01,0.01,0.01,0.01",
];
const ODO: [&str; 8] = [
    "--model",
    "odometry",
    "--alphas",
    "0.01,0.01,0.01,0.01",
    "--odom-from",
    "0,0,0",
    "--odom-to",
    "1,1,0",
];

/// `base` followed by `extra`.
fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(extra).copied().collect()
}

#[test]
fn inputs_that_would_overflow_are_refused_with_the_flag_named() {
    // Each used to print NaN or inf.
    for (args, needle) in [
        (
            with(&VEL, &["--control", "1,0.5", "--dt", "1e308"]),
            "--dt = 1e308 is out of range",
        ),
        (
            with(&VEL, &["--control", "1e308,0.5"]),
            "--control 1e308,0.5: v = 1e308",
        ),
        (
            with(
                &[
                    "--model",
                    "velocity",
                    "--alphas",
                    "1e308,0.01,0.01,0.01,0.01,0.01",
                ],
                &["--control", "1,0.5"],
            ),
            "alpha1 = 1e308",
        ),
        (
            with(&VEL, &["--control", "1e300,1e300", "--linearized"]),
            "--control 1e300,1e300: v = 1e300",
        ),
        (
            with(
                &[
                    "--model",
                    "odometry",
                    "--alphas",
                    "0.01,0.01,0.01,0.01",
                    "--odom-from",
                    "0,0,0",
                ],
                &["--odom-to", "1e308,1e308,0"],
            ),
            "--odom-to 1e308,1e308,0: x = 1e308",
        ),
        (
            with(
                &VEL,
                &[
                    "--control",
                    "1,0.5",
                    "--linearized",
                    "--cov",
                    "1e308,1e308,1e308",
                ],
            ),
            "--cov 1e308,1e308,1e308: variance 1 = 1e308",
        ),
        (
            with(
                &["--model", "point", "--noise", "state", "--R", "1e308,1e308"],
                &["--control", "1,1", "--linearized"],
            ),
            "--R 1e308,1e308: variance 1 = 1e308",
        ),
        (
            with(
                &["--model", "point", "--control", "1e308,1e308", "--M", "0,0"],
                &["--dt", "10"],
            ),
            "--control 1e308,1e308: vx = 1e308",
        ),
        (
            with(
                &["--model", "point", "--control", "1,1", "--M", "0,1e10"],
                &[],
            ),
            "--M 0,1e10: variance 2 = 1e10",
        ),
        (
            with(&VEL, &["--control", "1,0.5", "-n", "100000000000"]),
            "-n 100000000000 is too large",
        ),
    ] {
        motion_fails_with(&args, needle);
    }
}

#[test]
fn angles_beyond_1e6_rad_are_refused_not_collapsed() {
    // θ = 1e17 used to wrap to 0 (the true remainder mod 2π is about 1.24).
    let omni = ["--model", "omni", "--M", "0,0,0", "-n", "1"];
    motion_fails_with(
        &with(&omni, &["--control", "1,1,1e17"]),
        "--control 1,1,1e17: omega = 1e17",
    );
    motion_fails_with(
        &with(&omni, &["--control", "1,1,1e5", "--dt", "100"]),
        "the heading change omega·dt = 1e7 is out of range",
    );
    motion_fails_with(
        &with(&omni, &["--control", "1,1,1", "--pose", "0,0,1e17"]),
        "--pose 0,0,1e17: theta = 1e17",
    );
    motion_fails_with(
        &with(
            &[
                "--model",
                "odometry",
                "--alphas",
                "0,0,0,0",
                "--odom-from",
                "0,0,0",
            ],
            &["--odom-to", "1,1,-2e6"],
        ),
        "--odom-to 1,1,-2e6: theta = -2e6",
    );
    // Just inside the bound works.
    let r = rows(&mcl(&[
        "sample",
        "motion",
        "--model",
        "omni",
        "--M",
        "0,0,0",
        "-n",
        "1",
        "--control",
        "0,0,1e6",
    ]));
    assert!(r[0][2].abs() <= std::f64::consts::PI);
}

#[test]
fn options_that_do_not_apply_are_errors() {
    motion_fails_with(
        &with(&VEL, &["--control", "1,0.5", "--growth", "linear"]),
        "--growth applies only to --model odometry",
    );
    motion_fails_with(
        &with(&ODO, &["--dt=-5"]),
        "--dt does not apply to --model odometry",
    );
    motion_fails_with(
        &with(&ODO, &["--dt", "2"]),
        "--dt does not apply to --model odometry",
    );
    motion_fails_with(
        &with(&ODO, &["--noise", "state"]),
        "--noise does not apply to --model odometry",
    );
    motion_fails_with(
        &with(&VEL, &["--control", "1,0.5", "--noise", "action"]),
        "--noise does not apply to --model velocity",
    );
    // Negative values as a separate argument reach the model's check.
    motion_fails_with(
        &[
            "--model",
            "velocity",
            "--alphas",
            "-1,0,0,0,0,0",
            "--control",
            "1,0",
        ],
        "alpha1 is -1",
    );
    // --growth is accepted where it applies.
    let ok = with(&["sample", "motion"], &ODO);
    let r = rows(&mcl(&with(&ok, &["--growth", "linear", "-n", "5"])));
    assert_eq!(r.len(), 5);
}

#[test]
fn plot_refuses_a_name_it_would_not_write() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli_sampling_cloud.png");
    let _ = std::fs::remove_file(&path);
    let p = path.to_str().expect("utf-8 path");
    motion_fails_with(
        &with(&VEL, &["--control", "1,0.5", "-n", "20", "--plot", p]),
        "the cloud is written as SVG only; give a file name ending in .svg",
    );
    assert!(!path.exists(), "an SVG was written into a .png file");
}

/// `--linearized` draws no samples: `-n` and `--seed` with it were silently ignored; clap
/// refuses the pair now (exit 2, naming both).
#[test]
fn linearized_takes_neither_a_count_nor_a_seed() {
    let lin = with(&ODO, &["--linearized"]);
    motion_fails_with(
        &with(&lin, &["-n", "5"]),
        "'--linearized' cannot be used with '-n <N>'",
    );
    motion_fails_with(
        &with(&lin, &["--seed", "3"]),
        "'--linearized' cannot be used with '--seed <SEED>'",
    );
    assert_eq!(
        mcl(&with(&["sample", "motion"], &lin)).status.code(),
        Some(0)
    );
}
