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

/// The image formats [`plot`] writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotFormat {
    /// Scalable vector graphics.
    Svg,
    /// A 1000 × 800 raster, rendered from the SVG by resvg; text needs a system font (without
    /// one the labels are left out).
    Png,
}

impl PlotFormat {
    /// The format a file name asks for, by its extension (`.svg` or `.png`).
    ///
    /// # Errors
    /// [`PlotError`] naming the path for any other extension.
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("svg") => Ok(Self::Svg),
            Some("png") => Ok(Self::Png),
            other => Err(err(format!(
                "{}: unsupported extension {:?}; use .svg or .png",
                path.display(),
                other.unwrap_or("")
            ))),
        }
    }
}

/// Draws the run: landmarks, ground truth, the estimate and a few particle clouds. Returns the
/// file's bytes (the caller writes them, e.g. atomically).
///
/// # Errors
/// [`PlotError`] for a drawing or encoding failure.
pub fn plot(
    dataset: &Dataset,
    output: &RunOutput,
    format: PlotFormat,
) -> Result<Vec<u8>, PlotError> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 800)).into_drawing_area();
        draw(dataset, output, root)?;
    }
    match format {
        PlotFormat::Svg => Ok(svg.into_bytes()),
        PlotFormat::Png => {
            use resvg::{tiny_skia, usvg};
            let mut opt = usvg::Options::default();
            let db = opt.fontdb_mut();
            db.load_system_fonts();
            // plotters asks for "sans-serif"; point the generic family at an installed face
            // (fontdb's default, Arial, is rarely present on Linux).
            let family = db
                .faces()
                .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
                .find(|n| n.contains("Sans") && !n.contains("Mono"))
                .or_else(|| {
                    db.faces()
                        .flat_map(|f| f.families.first().map(|(n, _)| n.clone()))
                        .next()
                });
            if let Some(family) = family {
                db.set_sans_serif_family(family);
            }
            let tree = usvg::Tree::from_str(&svg, &opt).map_err(err)?;
            let size = tree.size().to_int_size();
            let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
                .ok_or_else(|| err("cannot allocate the image"))?;
            resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
            pixmap.encode_png().map_err(err)
        }
    }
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
    let cloud_style = RGBColor(70, 130, 220).mix(0.5).filled();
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
