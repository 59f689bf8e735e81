//! Criterion benches of mcl-resample (placeholder).
fn main() {}
