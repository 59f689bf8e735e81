//! Subcommands of the `mcl` binary, one module each, and the argument types they share.

/// `print!` that returns an error instead of panicking when standard output cannot be written
/// (`> /dev/full`: "failed printing to stdout" was a panic, exit 101); use inside a function
/// returning `anyhow::Result`. A closed pipe ends the process before this (SIGPIPE, `main`).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut stdout = std::io::stdout().lock();
        write!(stdout, $($arg)*)
            .and_then(|()| stdout.flush())
            .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))?;
    }};
}

/// [`out!`] with a newline, as `println!`.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut stdout = std::io::stdout().lock();
        writeln!(stdout, $($arg)*)
            .and_then(|()| stdout.flush())
            .map_err(|e| anyhow::anyhow!("cannot write to standard output: {e}"))?;
    }};
}

// Shared argument types.
pub(crate) mod args;
pub(crate) mod bench;
pub(crate) mod calibrate;
pub(crate) mod data;
pub(crate) mod likelihood;
pub(crate) mod resample;
pub(crate) mod run;
pub(crate) mod sample;
pub(crate) mod sample_measurement;
pub(crate) mod simulate;
