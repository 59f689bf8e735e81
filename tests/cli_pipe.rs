//! A closed standard output ends `mcl` quietly, as any Unix tool: `mcl … | head -1` once
//! panicked with "failed printing to stdout: Broken pipe" (Rust ignores SIGPIPE; `main`
//! restores its default action).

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
