//! Helpers shared by the CLI tests: run the real binary, read its output, check a refusal.
//!
//! Each test file uses only some of them, hence the `dead_code` allowances.

use std::process::{Command, Output};

/// Runs the `mcl` binary with `args` and waits for it.
#[allow(dead_code)]
pub(crate) fn mcl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mcl"))
        .args(args)
        .output()
        .expect("the mcl binary runs")
}

/// The process's standard output as UTF-8.
#[allow(dead_code)]
pub(crate) fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).expect("utf-8 stdout")
}

/// The process's standard error as UTF-8.
#[allow(dead_code)]
pub(crate) fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).expect("utf-8 stderr")
}

/// `mcl args` is refused: exit code 2, `needle` in the message, nothing on standard output.
#[allow(dead_code)]
pub(crate) fn fails_with(args: &[&str], needle: &str) {
    let o = mcl(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(
        err.contains(needle),
        "{args:?}: stderr lacks {needle:?}: {err}"
    );
    assert!(o.stdout.is_empty(), "{args:?}: something on stdout");
}

/// A fresh scratch folder for one test (its name starts with `prefix`), removed when dropped.
#[allow(dead_code)]
pub(crate) fn scratch(prefix: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(prefix)
        .tempdir()
        .expect("temp dir")
}
