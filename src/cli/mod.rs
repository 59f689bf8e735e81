//! Subcommands of the `mcl` binary, one module each, and the argument types they share.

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
