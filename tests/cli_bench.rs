//! `mcl bench` through the real binary, at tiny sizes: the JSON object has the issue's shape
//! and keys, the table has a row per configuration, and bad flags exit with code 2. Timings
//! are never asserted (the machine is shared).

mod common;

use common::{fails_with, mcl};

const KEYS: [&str; 8] = [
    "particles",
    "threads",
    "landmarks",
    "ns_per_particle_step",
    "predict_ns",
    "update_ns",
    "resample_ns",
    "bytes_per_particle",
];

/// Runs `mcl bench ARGS`, asserts success (with its stderr), returns the table.
fn bench_text(args: &[&str]) -> String {
    let mut all = vec!["bench"];
    all.extend_from_slice(args);
    let out = mcl(&all);
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

/// Runs `mcl bench ARGS --json` ([`bench_text`] with `--json`), parses the object.
fn bench_json(args: &[&str]) -> serde_json::Value {
    let mut all = args.to_vec();
    all.push("--json");
    serde_json::from_str(&bench_text(&all)).expect("valid JSON")
}

#[test]
fn json_has_one_run_per_configuration_with_the_issue_keys() {
    let v = bench_json(&[
        "--particles",
        "100,5000",
        "--threads",
        "1,2",
        "--landmarks",
        "3",
        "--steps",
        "2",
    ]);
    let obj = v.as_object().expect("an object");
    assert_eq!(obj.keys().collect::<Vec<_>>(), ["runs"], "exactly one key");
    let runs = v["runs"].as_array().expect("runs is an array");
    assert_eq!(runs.len(), 4);
    let mut configs = Vec::new();
    for r in runs {
        let r = r.as_object().expect("a run is an object");
        let mut keys: Vec<&str> = r.keys().map(String::as_str).collect();
        keys.sort_unstable();
        let mut want = KEYS.to_vec();
        want.sort_unstable();
        assert_eq!(keys, want);
        for k in KEYS {
            let x = r[k].as_f64().expect("a number");
            assert!(x.is_finite() && x > 0.0, "{k} = {x}");
        }
        assert_eq!(r["landmarks"].as_u64(), Some(3));
        // The filter's buffers: x, y, θ, log-weight, one gather spare per column (8 bytes each),
        // ancestor (4).
        assert_eq!(r["bytes_per_particle"].as_f64(), Some(60.0));
        configs.push((r["particles"].as_u64(), r["threads"].as_u64()));
    }
    assert_eq!(
        configs,
        [
            (Some(100), Some(1)),
            (Some(5000), Some(1)),
            (Some(100), Some(2)),
            (Some(5000), Some(2)),
        ]
    );
}

#[test]
fn rounds_add_the_speedups_and_keep_the_run_keys() {
    let v = bench_json(&[
        "--particles",
        "100,300",
        "--threads",
        "1,2",
        "--landmarks",
        "2",
        "--steps",
        "1",
        "--rounds",
        "3",
    ]);
    let mut top: Vec<&str> = v
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    top.sort_unstable();
    assert_eq!(top, ["rounds", "runs", "speedups"]);
    assert_eq!(v["rounds"].as_u64(), Some(3));
    let runs = v["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4, "one (median) run per configuration");
    for r in runs {
        assert_eq!(r.as_object().expect("object").len(), KEYS.len());
    }
    let s = v["speedups"].as_array().expect("speedups");
    let at: Vec<(Option<u64>, Option<u64>)> = s
        .iter()
        .map(|u| (u["particles"].as_u64(), u["threads"].as_u64()))
        .collect();
    assert_eq!(at, [(Some(100), Some(2)), (Some(300), Some(2))]);
    for u in s {
        let [lo, mid, hi] = ["min", "median", "max"].map(|k| u[k].as_f64().expect("a number"));
        assert!(0.0 < lo && lo <= mid && mid <= hi && hi.is_finite(), "{u}");
        for k in ["predict", "update", "resample"] {
            let x = u[k].as_f64().expect("a stage speed-up");
            assert!(x.is_finite() && x > 0.0, "{k} = {x}");
        }
    }
}

#[test]
fn table_has_a_row_per_configuration_and_the_rates() {
    let text = bench_text(&["--particles", "200", "--threads", "1", "--steps", "1"]);
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("200"))
        .collect();
    assert_eq!(rows.len(), 1, "{text}");
    assert!(text.contains("10 / 50 / 100 Hz, 1 thread(s)"), "{text}");
    assert!(text.contains("buffer_bytes"), "{text}");
}

#[test]
fn bad_flags_are_named_and_exit_2() {
    fails_with(&["bench", "--particles", "0"], "--particles 0");
    fails_with(&["bench", "--particles", "10,x"], "--particles");
    fails_with(&["bench", "--threads", "0"], "--threads 0");
    fails_with(&["bench", "--steps", "0"], "--steps 0");
    fails_with(&["bench", "--landmarks", "0"], "--landmarks 0");
    fails_with(&["bench", "--rounds", "0"], "--rounds 0");
    fails_with(&["bench", "--precision", "half"], "--precision");
    fails_with(&["bench", "--simd", "sse4"], "`sse4` is not a vector level");
}

/// A set too large for the process's memory limit (`ulimit -v`, 4 GB here, for 100 million
/// particles' 5.6 GiB of buffers) is an error naming the size, exit 2, not an abort in the
/// allocator (exit 134 before the filter reserved its buffers up front).
#[test]
fn too_many_particles_for_the_memory_limit_is_an_error() {
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(r#"ulimit -v 4000000 && exec "$0" bench --particles 100000000 --steps 1"#)
        .arg(env!("CARGO_BIN_EXE_mcl"))
        .output()
        .expect("sh runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("the buffers of 100000000 particles (5.6 GiB) could not be allocated"),
        "{err}"
    );
}

/// `--simd`: the JSON names the level, the table the level in effect; a level above this CPU's
/// is an error naming both.
#[test]
fn simd_level_is_capped_and_reported() {
    let args = ["--particles", "300", "--threads", "1", "--steps", "1"];
    let mut base = args.to_vec();
    base.extend(["--simd", "baseline"]);
    let v = bench_json(&base);
    assert_eq!(v["simd"], "baseline", "{v}");
    assert_eq!(v["runs"].as_array().map(Vec::len), Some(1), "{v}");
    let text = bench_text(&base);
    assert!(
        text.contains("vector level: baseline (this CPU: "),
        "{text}"
    );
    let cpu = mcl_math::SimdLevel::cpu();
    if cpu < mcl_math::SimdLevel::Avx512 {
        fails_with(
            &["bench", "--particles", "300", "--simd", "avx512"],
            &format!("--simd avx512: this CPU runs at most {cpu}"),
        );
    } else {
        eprintln!("skipped the too-wide --simd case: this CPU has AVX-512, the widest level");
    }
}

/// `--precision single`: the JSON says so and keeps every run key; the table says so.
#[test]
fn single_precision_is_reported() {
    let args = [
        "--particles",
        "300",
        "--threads",
        "1",
        "--landmarks",
        "4",
        "--steps",
        "2",
    ];
    let mut single = args.to_vec();
    single.extend(["--precision", "single"]);
    let v = bench_json(&single);
    assert_eq!(v["precision"], "single", "{v}");
    let runs = v["runs"].as_array().expect("runs is an array");
    assert_eq!(runs.len(), 1);
    for k in KEYS {
        assert!(runs[0][k].as_f64().is_some_and(f64::is_finite), "{k}");
    }
    // `--precision double` (the default) keeps the object to `runs` alone.
    let mut double = args.to_vec();
    double.extend(["--precision", "double"]);
    let v = bench_json(&double);
    assert_eq!(v.as_object().expect("an object").len(), 1, "{v}");
    single.retain(|a| *a != "--json");
    let text = bench_text(&single);
    assert!(
        text.contains("single precision (--precision single"),
        "{text}"
    );
}
