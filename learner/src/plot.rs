//! PNG learning curves: a grid of line charts, one series each, against
//! environment steps (plotters' bitmap backend; text through the system's
//! fonts).

use plotters::prelude::*;
use std::path::Path;

/// One chart: a title and its (x, y) points.
pub struct Series<'a> {
    pub title: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// Draws `charts` in a grid of `cols` columns into a PNG at `path`.
/// Non-finite points are skipped; an empty series draws an empty chart.
pub fn curves_png(
    path: &Path,
    x_label: &str,
    charts: &[Series<'_>],
    cols: usize,
) -> Result<(), String> {
    let rows = charts.len().div_ceil(cols.max(1));
    let root = BitMapBackend::new(path, (520 * cols as u32, 360 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((rows, cols));
    for (chart, area) in charts.iter().zip(areas.iter()) {
        let pts: Vec<(f64, f64)> = chart
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let (x0, x1) = bounds(pts.iter().map(|p| p.0));
        let (y0, y1) = bounds(pts.iter().map(|p| p.1));
        let mut c = ChartBuilder::on(area)
            .caption(chart.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        c.configure_mesh()
            .x_desc(x_label)
            .x_labels(6)
            .y_labels(6)
            .draw()
            .map_err(|e| e.to_string())?;
        c.draw_series(LineSeries::new(pts, &BLUE))
            .map_err(|e| e.to_string())?;
    }
    root.present()
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Axis range covering the values, padded; (0, 1) when there are none.
fn bounds(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 + lo.abs() * 1e-3);
    (lo - pad, hi + pad)
}
