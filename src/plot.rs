//! Line charts (PNG) for the demo and the experiments, drawn with plotters on the font the comfort
//! figures use.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::comfort::plots::{draw_error, ensure_font, PlotError};

/// One line: its label, its points and its colour.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Colour.
    pub color: RGBColor,
}

/// Draws `series` into a 1000×500 PNG at `path`.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<PathBuf, PlotError> {
    ensure_font()?;
    let err = draw_error(path);
    let all = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let pad = ((y1 - y0) * 0.08).max(1e-3);
    let root = BitMapBackend::new(path, (1000, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1.max(x0 + 1e-9), (y0 - pad)..(y1 + pad))
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for s in series {
        let color = s.color;
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(path.to_owned())
}

/// One bar: its label, its height and an optional ± error (a standard deviation).
pub struct Bar {
    /// Label under the bar.
    pub label: String,
    /// Height.
    pub value: f64,
    /// Half-length of the error bar, when known.
    pub error: Option<f64>,
    /// Colour.
    pub color: RGBColor,
}

/// Draws `bars` into a 1000×500 PNG at `path`, with their values printed above them.
pub fn bar_chart(path: &Path, title: &str, y_label: &str, bars: &[Bar]) -> Result<PathBuf, PlotError> {
    ensure_font()?;
    let err = draw_error(path);
    let top = |b: &Bar| b.value.max(b.value + b.error.unwrap_or(0.0));
    let bottom = |b: &Bar| b.value.min(b.value - b.error.unwrap_or(0.0));
    let y1 = bars.iter().map(top).filter(|v| v.is_finite()).fold(0.0, f64::max);
    let y0 = bars
        .iter()
        .map(bottom)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::min);
    let pad = ((y1 - y0) * 0.12).max(1e-3);
    let (y0, y1) = (
        if y0 < 0.0 { y0 - pad } else { 0.0 },
        if y1 > 0.0 { y1 + pad } else { 0.0 },
    );
    let root = BitMapBackend::new(path, (1000, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let n = bars.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..n as f64, y0..y1.max(y0 + 1e-9))
        .map_err(|e| err(e.to_string()))?;
    let labels: Vec<String> = bars.iter().map(|b| b.label.clone()).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let index = x.floor() as usize;
            if (x - index as f64 - 0.5).abs() < 1e-6 {
                labels.get(index).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(bars.iter().enumerate().map(|(i, b)| {
            Rectangle::new(
                [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, b.value)],
                b.color.mix(0.75).filled(),
            )
        }))
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(bars.iter().enumerate().filter_map(|(i, b)| {
            b.error.map(|e| {
                let x = i as f64 + 0.5;
                PathElement::new(vec![(x, b.value - e), (x, b.value + e)], BLACK.stroke_width(2))
            })
        }))
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(bars.iter().enumerate().map(|(i, b)| {
            let text = match b.error {
                Some(e) => format!("{:.3} ± {:.3}", b.value, e),
                None => format!("{:.3}", b.value),
            };
            Text::new(
                text,
                (i as f64 + 0.2, top(b) + (y1 - y0) * 0.04),
                ("sans-serif", 14),
            )
        }))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(path.to_owned())
}

/// The share of `values` in each of `bins` equal bins over `[lo, hi]` (values outside fall in the
/// end bins), as (bin centre, share) points for [`line_chart`].
pub fn histogram_points(values: &[f64], lo: f64, hi: f64, bins: usize) -> Vec<(f64, f64)> {
    let bins = bins.max(1);
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in values.iter().filter(|v| v.is_finite()) {
        let bin = ((v - lo) / width).floor().clamp(0.0, (bins - 1) as f64) as usize;
        counts[bin] += 1;
    }
    let total = values.len().max(1) as f64;
    counts
        .into_iter()
        .enumerate()
        .map(|(i, c)| (lo + (i as f64 + 0.5) * width, c as f64 / total))
        .collect()
}

/// A palette of distinguishable colours, for series indexed 0, 1, 2, …
pub fn palette(index: usize) -> RGBColor {
    const COLORS: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
    ];
    COLORS[index % COLORS.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_shares_sum_to_one_with_outliers_in_the_end_bins() {
        let points = histogram_points(&[-5.0, 0.1, 0.2, 0.9, 7.0], 0.0, 1.0, 4);
        assert_eq!(points.len(), 4);
        assert!((points.iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-12);
        assert_eq!(points[0], (0.125, 0.6));
        assert_eq!(points[3], (0.875, 0.4));
    }

    #[test]
    fn bar_charts_are_written() {
        let dir = tempfile::tempdir().unwrap();
        let bars = [("a", 1.0, Some(0.2)), ("b", -0.5, None)].map(|(l, v, e)| Bar {
            label: l.into(),
            value: v,
            error: e,
            color: palette(0),
        });
        let path = bar_chart(&dir.path().join("bars.png"), "t", "y", &bars).unwrap();
        assert!(std::fs::metadata(path).unwrap().len() > 1000);
    }
}
