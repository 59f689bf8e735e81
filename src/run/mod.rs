//! `mcl run`'s engine as a library: a [`RunConfig`], a dataset, and [`run`] produces the
//! estimate track, its accuracy against ground truth and a few particle clouds;
//! [`track_csv`] and [`plot`] turn them into files.

pub mod calibrate;
mod config;
mod output;
mod pipeline;
mod plot;

pub use config::{
    AugmentedSection, ConfigError, FilterSection, Growth, InitConfig, InitMode, InjectionKind,
    KldSection, MAX_ALPHA, MAX_COMMAND_LAG, MAX_LATENCY, MAX_PARTICLES, MAX_SCALE,
    MAX_SIGMA_BEARING, MAX_THREADS, MeasurementConfig, MotionConfig, MotionKind, PrecisionKind,
    RangeKind, RunConfig,
};
pub use output::{TRACK_HEADER, check_finite, summary_json, summary_text, track_csv};
pub use pipeline::{
    Accuracy, CLOUD_POINTS, CLOUDS, Cloud, RunError, RunOutput, RunSummary, TrackRow, accuracy, run,
};
pub use plot::{PlotError, PlotFormat, plot};
