//! A closed standard output ends `mcl` quietly, as any Unix tool: `mcl … | head -1` once
//! panicked with "failed printing to stdout: Broken pipe" (Rust ignores SIGPIPE; `main`
//! restores its default action). Any other failed write to standard output (a full disk) is
//! an error, exit 2, where it was a panic (exit 101).

#[cfg(unix)]
#[test]
fn a_closed_pipe_is_not_a_panic() {
    // 200 000 lines of output (1.2 MB, far beyond a pipe's buffer) into `head -1`.
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(r#""$0" resample --scheme systematic --weights 0.2,0.5,0.3 --trials 200000 | head -1"#)
        .arg(env!("CARGO_BIN_EXE_mcl"))
        .output()
        .expect("sh runs");
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(out.lines().count(), 1, "{out}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.is_empty(), "something on stderr: {err}");
}

/// `> /dev/full`: every write fails with ENOSPC.
#[cfg(target_os = "linux")]
#[test]
fn a_full_standard_output_is_an_error_not_a_panic() {
    let cases: [&[&str]; 3] = [
        &[
            "likelihood",
            "--pose",
            "0,0,0",
            "--landmark",
            "3,4",
            "--measurement",
            "5,0.93",
            "--sigmas",
            "0.1,0.05",
        ],
        &["data", "info", "data/datasets/default"],
        &["run", "--print-config"],
    ];
    for args in cases {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full on Linux");
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_mcl"))
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdout(full)
            .output()
            .expect("mcl runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("cannot write to standard output: No space left on device"),
            "{args:?}: {err}"
        );
    }
}
