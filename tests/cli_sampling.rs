//! `mcl sample motion`: the real binary on golden inputs, bad flags and the plot.

mod common;

use common::{mcl, stderr, stdout};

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
