//! `mcl`: Monte Carlo localization for 2-D wheeled robots among point landmarks.
//!
//! This facade re-exports the member crates as modules; each module's documentation describes
//! one concept. See the README for the crate map.

pub use mcl_data as data;
pub use mcl_filter as filter;
pub use mcl_geometry as geometry;
pub use mcl_likelihood as likelihood;
pub use mcl_resample as resample;
pub use mcl_sampling as sampling;
pub use mcl_sim as sim;

pub mod run;

/// The README's code blocks, compiled and run as doctests so that the example stays true.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
