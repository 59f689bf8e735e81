//! The run's picture: landmarks, ground truth, the estimate and a few particle clouds.

use super::pipeline::RunOutput;
use mcl_data::Dataset;
use plotters::prelude::*;
use std::fmt;
use std::path::Path;

/// Why the plot could not be drawn.
#[derive(Debug)]
pub struct PlotError {
    /// What went wrong.
    pub message: String,
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plot: {}", self.message)
    }
}

impl std::error::Error for PlotError {}

fn err(e: impl fmt::Display) -> PlotError {
    PlotError {
        message: e.to_string(),
    }
}

/// Draws the run as SVG into `path` (the extension must be `.svg`).
///
/// # Errors
/// [`PlotError`] for another extension or a drawing failure.
pub fn plot(dataset: &Dataset, output: &RunOutput, path: &Path) -> Result<(), PlotError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("svg") => {}
        other => {
            return Err(err(format!(
                "{}: unsupported extension {:?}; use .svg",
                path.display(),
                other.unwrap_or("")
            )));
        }
    }
    let root = SVGBackend::new(path, (1000, 800)).into_drawing_area();
    draw(dataset, output, root)
}

fn draw<DB: DrawingBackend>(
    dataset: &Dataset,
    output: &RunOutput,
    root: DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let mut xs: Vec<f64> = dataset.landmarks.iter().map(|l| l.x).collect();
    let mut ys: Vec<f64> = dataset.landmarks.iter().map(|l| l.y).collect();
    xs.extend(output.track.iter().map(|r| r.x));
    ys.extend(output.track.iter().map(|r| r.y));
    xs.extend(output.truth.iter().flatten().map(|p| p.x()));
    ys.extend(output.truth.iter().flatten().map(|p| p.y()));
    let (x0, x1) = bounds(&xs);
    let (y0, y1) = bounds(&ys);
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("mcl run: {}", dataset.name), ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .draw()
        .map_err(err)?;
    let cloud_style = RGBColor(120, 170, 230).mix(0.35).filled();
    for (k, c) in output.clouds.iter().enumerate() {
        let series = chart
            .draw_series(
                c.points
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 1, cloud_style)),
            )
            .map_err(err)?;
        if k == 0 {
            series
                .label("particles")
                .legend(move |(x, y)| Circle::new((x, y), 3, cloud_style));
        }
    }
    let truth: Vec<(f64, f64)> = output
        .truth
        .iter()
        .flatten()
        .map(|p| (p.x(), p.y()))
        .collect();
    if !truth.is_empty() {
        chart
            .draw_series(LineSeries::new(truth, BLACK.stroke_width(2)))
            .map_err(err)?
            .label("ground truth")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2)));
    }
    let red = RGBColor(220, 40, 40);
    chart
        .draw_series(LineSeries::new(
            output.track.iter().map(|r| (r.x, r.y)),
            red.stroke_width(1),
        ))
        .map_err(err)?
        .label("estimate")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
    let green = RGBColor(20, 140, 60);
    chart
        .draw_series(
            dataset
                .landmarks
                .iter()
                .map(|l| TriangleMarker::new((l.x, l.y), 7, green.filled())),
        )
        .map_err(err)?
        .label("landmarks")
        .legend(move |(x, y)| TriangleMarker::new((x, y), 6, green.filled()));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// A range covering `v` with a 5 % margin (at least 1 m wide).
fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(0.5);
    (lo - pad, hi + pad)
}
