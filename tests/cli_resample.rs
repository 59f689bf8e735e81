//! `mcl resample` through the real binary: output shape, per-scheme properties, unbiasedness,
//! determinism, and clear errors with exit code 2.

mod common;

use common::{fails_with, mcl};

use std::process::Output;

fn counts(out: &Output) -> Vec<Vec<u32>> {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout.clone())
        .expect("utf-8")
        .lines()
        .map(|l| l.split(',').map(|c| c.parse().expect("a count")).collect())
        .collect()
}

const SCHEMES: [&str; 4] = ["multinomial", "stratified", "systematic", "residual"];

#[test]
fn one_line_per_trial_counts_in_index_order() {
    // Unnormalised weights (sum 8): N·w̃ = (0.5, 0, 1.5, 2).
    for s in SCHEMES {
        let c = counts(&mcl(&[
            "resample",
            "--scheme",
            s,
            "--weights",
            "1,0,3,4",
            "--trials",
            "50",
            "--seed",
            "3",
        ]));
        assert_eq!(c.len(), 50);
        for line in &c {
            assert_eq!(line.len(), 4);
            assert_eq!(line.iter().sum::<u32>(), 4, "{s}");
            assert_eq!(line[1], 0, "{s}: zero weight chosen");
            match s {
                "systematic" => {
                    assert!(line[0] <= 1 && (1..=2).contains(&line[2]) && line[3] == 2)
                }
                "residual" => assert!(line[2] >= 1 && line[3] >= 2),
                _ => {}
            }
        }
    }
}

#[test]
fn same_seed_same_output_other_seed_other_output() {
    let args = |seed| {
        [
            "resample",
            "--scheme",
            "multinomial",
            "--weights",
            "1,1,1,1,1",
            "--trials",
            "20",
            "--seed",
            seed,
        ]
    };
    let a = mcl(&args("7")).stdout;
    assert_eq!(a, mcl(&args("7")).stdout);
    assert_ne!(a, mcl(&args("8")).stdout);
}

#[test]
fn every_scheme_is_unbiased_through_the_cli() {
    // Weights (0.05, 0.3, 0.65) with N = M = 3, 20 000 trials. The multinomial variance
    // N w̃(1 − w̃) bounds every scheme's per-index variance (probrob.md §5.5), so
    // |mean − N w̃| < 4.5·sqrt(N w̃(1 − w̃)/T) holds for all four (Bonferroni over 3 indices).
    let w = [0.05, 0.3, 0.65];
    let t = 20_000.0;
    for s in SCHEMES {
        let c = counts(&mcl(&[
            "resample",
            "--scheme",
            s,
            "--weights",
            "0.05,0.3,0.65",
            "--trials",
            "20000",
            "--seed",
            "11",
        ]));
        for i in 0..3 {
            let mean = c.iter().map(|l| f64::from(l[i])).sum::<f64>() / t;
            let sd = (3.0 * w[i] * (1.0 - w[i]) / t).sqrt();
            assert!(
                (mean - 3.0 * w[i]).abs() < 4.5 * sd,
                "{s} index {i}: mean {mean}, expected {}",
                3.0 * w[i]
            );
        }
    }
}

#[test]
fn weights_file_and_count() {
    // A private file in the system temp dir (the root package has no tempfile dependency).
    let path = std::env::temp_dir().join(format!("mcl-cli-resample-{}.txt", std::process::id()));
    std::fs::write(&path, "# weights\n1, 0\n 3\t4 # trailing\n").expect("write");
    let p = path.to_str().expect("utf-8 path");
    let c = counts(&mcl(&[
        "resample",
        "--scheme",
        "systematic",
        "--weights-file",
        p,
        "--count",
        "16",
    ]));
    assert_eq!(c, vec![vec![2, 0, 6, 8]]);

    std::fs::write(&path, "1, 2\n3 x\n").expect("write");
    fails_with(
        &["resample", "--scheme", "residual", "--weights-file", p],
        "line 2, field 2: \"x\" is not a number",
    );
    std::fs::write(&path, "1, nan\n").expect("write");
    fails_with(
        &["resample", "--scheme", "residual", "--weights-file", p],
        "line 1, field 2: weight \"nan\" is not finite",
    );
    fails_with(
        &[
            "resample",
            "--scheme",
            "residual",
            "--weights-file",
            "/nonexistent/w.txt",
        ],
        "--weights-file",
    );
    let _ = std::fs::remove_file(&path);
}

#[test]
fn bad_weights_are_clear_errors_with_exit_code_2() {
    fails_with(
        &[
            "resample",
            "--scheme",
            "systematic",
            "--weights",
            "1,-0.5,2",
        ],
        "negative, the first at index 1 (-0.5)",
    );
    fails_with(
        &["resample", "--scheme", "systematic", "--weights", "0,0,0"],
        "all 3 are zero",
    );
    fails_with(
        &["resample", "--scheme", "systematic", "--weights", "1,nan"],
        "not finite",
    );
    fails_with(
        &["resample", "--scheme", "lowvar", "--weights", "1"],
        "lowvar",
    );
    fails_with(&["resample", "--scheme", "residual"], "--weights");
    fails_with(
        &[
            "resample",
            "--scheme",
            "residual",
            "--weights",
            "1",
            "--count",
            "0",
        ],
        "--count",
    );
}

#[test]
fn count_has_a_documented_upper_bound() {
    // Used to panic (capacity overflow, exit 101) or abort (allocation failure, exit 134).
    for count in ["18446744073709551615", "10000000000", "100000001"] {
        fails_with(
            &[
                "resample",
                "--scheme",
                "systematic",
                "--weights",
                "0.2,0.5",
                "--count",
                count,
            ],
            &format!("--count {count} is too large: at most 100000000 draws per trial"),
        );
    }
    // --trials 1.8e19 ran until it was killed: at most 1e9.
    for trials in ["18446744073709551615", "1000000001"] {
        fails_with(
            &[
                "resample",
                "--scheme",
                "systematic",
                "--weights",
                "1",
                "--trials",
                trials,
            ],
            &format!("--trials {trials} is too large: at most 1000000000 trials"),
        );
    }
}

#[test]
fn weights_file_is_strict_and_names_the_file_line_and_field() {
    let path = std::env::temp_dir().join(format!(
        "mcl-cli-resample-strict-{}.txt",
        std::process::id()
    ));
    let p = path.to_str().expect("utf-8 path");
    let args = ["resample", "--scheme", "systematic", "--weights-file", p];
    // Empty fields are errors, as in --weights 1,,2.
    for (text, at) in [
        ("0.2,,0.5\n", "line 1, field 2"),
        (",0.5\n", "line 1, field 1"),
        ("0.5,\n", "line 1, field 2"),
        ("# c\n1 2\n3, ,4\n", "line 3, field 2"),
    ] {
        std::fs::write(&path, text).expect("write");
        fails_with(&args, &format!("{p}: {at}: empty field"));
    }
    // Value errors give the 1-based line and field, not an index into the list.
    std::fs::write(&path, "0.2\n0.5\n-1\n").expect("write");
    fails_with(
        &args,
        &format!("{p}: line 3, field 1: weight -1 is negative"),
    );
    std::fs::write(&path, "0.2 0.5, inf\n").expect("write");
    fails_with(
        &args,
        &format!("{p}: line 1, field 3: weight \"inf\" is not finite"),
    );
    // Bytes that are not UTF-8: the line and column.
    std::fs::write(&path, b"0.2\n0.5 \xff\n").expect("write");
    fails_with(&args, &format!("{p}: line 2, column 5: not valid UTF-8"));
    let _ = std::fs::remove_file(&path);
}

/// A leading byte-order mark (as some editors write) is skipped, as the TOML and CSV readers
/// skip it; it was "\u{feff}0.2 is not a number".
#[test]
fn weights_file_may_start_with_a_byte_order_mark() {
    let path =
        std::env::temp_dir().join(format!("mcl-cli-resample-bom-{}.txt", std::process::id()));
    std::fs::write(&path, "\u{feff}0.2,0.8\n").expect("temp file");
    let p = path.to_str().expect("utf-8 path");
    let o = mcl(&[
        "resample",
        "--scheme",
        "systematic",
        "--weights-file",
        p,
        "--trials",
        "2",
    ]);
    std::fs::remove_file(&path).ok();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&o.stdout).lines().count(), 2);
}
