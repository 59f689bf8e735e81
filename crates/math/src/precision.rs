//! [`Precision`]: the floating-point precision of a model's hot loop.

/// The floating-point precision of a model's batch loop (the filter's hot path).
///
/// `Double` (the default) computes everything in `f64`. `Single` is an opt-in speed-for-
/// precision trade: the loop's arithmetic runs in `f32`, at twice the lanes per vector
/// register, while the state it updates (poses, log-weights) stays `f64`. Which parts move to
/// `f32`, and the resulting error bound, are documented by each model that accepts it:
/// `mcl_likelihood::LandmarkModel::with_precision` (the likelihood's pair loop),
/// `mcl_sampling::OdometryModel::with_precision` and `mcl_sampling::VelocityModel::with_precision`
/// (the motion samplers' noise and heading), `mcl_resample::LogWeights::with_precision` (the
/// weights' exponentials, by [`crate::exp_single`]; `mcl_filter::FilterConfig::with_precision`
/// sets it for a filter).
/// Either precision gives the same bits at every thread count and every vector level; only
/// `Double` reproduces the golden outputs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Precision {
    /// Every operation in `f64` (the default).
    #[default]
    Double,
    /// The loop's arithmetic in `f32`, the state in `f64` (see the model's docs for the bound).
    Single,
}
