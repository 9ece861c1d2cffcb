//! PNG figures of an evaluation: the network's error distribution on the training and test rows,
//! the mean squared error of each method, and the network's training curve. They are drawn with
//! the primitives of [`crate::plot`], which also finds the font.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::evaluate::{CrossValidationReport, Evaluation};
use crate::plot::{bars_on, chart, draw_error, ensure_font, figure, finish, Bar, Layout, FAMILY};
pub use crate::plot::{PlotError, FONT_ENV};

/// The layout of every figure: 900×600 pixels.
const LAYOUT: Layout = Layout {
    size: (900, 600),
    margin: 15,
    x_label_area: 45,
    y_label_area: 60,
    caption_font: 24,
    label_font: 15,
    legend_font: 16,
    legend_background: 0.8,
};
/// Width of a histogram bin, in sensation units.
const BIN_WIDTH: f64 = 0.25;
/// Residuals beyond ±this are counted in the outermost bins.
const RESIDUAL_LIMIT: f64 = 4.0;

/// One histogram to draw: its label, its bins (centre, share) and its colour.
type Histogram<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// Creates the directory the figures go into.
fn create_dir(dir: &Path) -> Result<(), PlotError> {
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_owned(),
        source,
    })
}

/// Writes the three figures into `dir` and returns their paths.
pub fn write_plots(evaluation: &Evaluation, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ensure_font()?;
    create_dir(dir)?;
    let error_path = dir.join("error_distribution.png");
    let mse_path = dir.join("mse_by_method.png");
    let curve_path = dir.join("training_curve.png");
    error_distribution(evaluation, &error_path).map_err(draw_error(&error_path))?;
    mse_by_method(evaluation, &mse_path).map_err(draw_error(&mse_path))?;
    training_curve(evaluation, &curve_path).map_err(draw_error(&curve_path))?;
    Ok(vec![error_path, mse_path, curve_path])
}

/// Share of residuals in each bin, bins centred on multiples of [`BIN_WIDTH`].
fn histogram(residuals: &[f64]) -> Vec<(f64, f64)> {
    let n_bins = (2.0 * RESIDUAL_LIMIT / BIN_WIDTH).round() as usize + 1;
    let mut counts = vec![0usize; n_bins];
    for r in residuals {
        let clamped = r.clamp(-RESIDUAL_LIMIT, RESIDUAL_LIMIT);
        let bin = ((clamped + RESIDUAL_LIMIT) / BIN_WIDTH).round() as usize;
        counts[bin.min(n_bins - 1)] += 1;
    }
    let total = residuals.len().max(1) as f64;
    counts
        .into_iter()
        .enumerate()
        .map(|(i, c)| (-RESIDUAL_LIMIT + i as f64 * BIN_WIDTH, c as f64 / total))
        .collect()
}

fn error_distribution(evaluation: &Evaluation, path: &Path) -> Result<(), String> {
    let root = figure(path, &LAYOUT)?;
    let sets = [
        ("train", &evaluation.train_residuals, BLUE),
        ("test", &evaluation.test_residuals, RED),
    ];
    let hists: Vec<Histogram> = sets
        .iter()
        .filter(|(_, residuals, _)| !residuals.is_empty())
        .map(|(name, residuals, color)| (*name, histogram(residuals), *color))
        .collect();
    let y_max = hists
        .iter()
        .flat_map(|(_, h, _)| h.iter().map(|(_, v)| *v))
        .fold(0.01, f64::max)
        * 1.1;
    let mut chart = chart(
        &root,
        &LAYOUT,
        "Comfort network: error distribution (prediction − vote)",
        -RESIDUAL_LIMIT..RESIDUAL_LIMIT,
        0.0..y_max,
    )?;
    chart
        .configure_mesh()
        .x_desc("error (sensation units)")
        .y_desc("share of rows")
        .label_style((FAMILY, LAYOUT.label_font))
        .draw()
        .map_err(|e| e.to_string())?;
    let half = BIN_WIDTH / 2.0;
    for (index, (name, hist, color)) in hists.iter().enumerate() {
        // Train and test bars sit side by side inside each bin.
        let (left, right) = if hists.len() == 1 {
            (-half, half)
        } else if index == 0 {
            (-half, 0.0)
        } else {
            (0.0, half)
        };
        let style = color.mix(0.7).filled();
        chart
            .draw_series(
                hist.iter()
                    .map(|(x, v)| Rectangle::new([(x + left, 0.0), (x + right, *v)], style)),
            )
            .map_err(|e| e.to_string())?
            .label(format!(
                "{name} ({} rows)",
                if *name == "train" {
                    evaluation.train_residuals.len()
                } else {
                    evaluation.test_residuals.len()
                }
            ))
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
    }
    finish(&mut chart, &root, &LAYOUT)
}

fn mse_by_method(evaluation: &Evaluation, path: &Path) -> Result<(), String> {
    let report = &evaluation.report;
    let bars: Vec<MethodBar> = report
        .methods
        .iter()
        .map(|m| MethodBar {
            method: &m.method,
            mse: m.mse,
            folds: &[],
        })
        .collect();
    let caption = format!(
        "Test MSE by method ({} split, {} test rows)",
        report.split, report.n_test
    );
    mse_chart(&bars, &caption, path)
}

/// One method's bar: its MSE, and the folds' MSE drawn as points over it.
struct MethodBar<'a> {
    method: &'a str,
    mse: f64,
    folds: &'a [f64],
}

/// Each method's MSE as a bar, the network's red and the others blue, its folds' MSE as points
/// over it and its MSE printed above.
fn mse_chart(bars: &[MethodBar], caption: &str, path: &Path) -> Result<(), String> {
    let root = figure(path, &LAYOUT)?;
    let y_max = bars
        .iter()
        .flat_map(|bar| std::iter::once(&bar.mse).chain(bar.folds))
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.1, f64::max)
        * 1.15;
    let plain: Vec<Bar> = bars
        .iter()
        .map(|bar| Bar {
            label: bar.method.to_owned(),
            value: bar.mse,
            error: None,
            color: if bar.method == "bayesian_net" { RED } else { BLUE },
        })
        .collect();
    let mut chart = bars_on(&root, &LAYOUT, caption, "mean squared error", &plain, 0.0..y_max)?;
    chart
        .draw_series(bars.iter().enumerate().flat_map(|(i, bar)| {
            let n = bar.folds.len().max(1) as f64;
            bar.folds.iter().enumerate().map(move |(fold, mse)| {
                let x = i as f64 + 0.25 + 0.5 * (fold as f64 + 0.5) / n;
                Circle::new((x, *mse), 4, BLACK.filled())
            })
        }))
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(bars.iter().enumerate().map(|(i, bar)| {
            // Above the bar and its points.
            let top = bar.folds.iter().copied().fold(bar.mse, f64::max);
            Text::new(
                format!("{:.3}", bar.mse),
                (i as f64 + 0.3, top + y_max * 0.05),
                (FAMILY, LAYOUT.label_font),
            )
        }))
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// Writes `mse_by_method.png` of a cross-validation into `dir`: each method's pooled MSE as a
/// bar, each fold's MSE as a point, left to right from fold 1.
pub fn write_fold_plot(report: &CrossValidationReport, dir: &Path) -> Result<PathBuf, PlotError> {
    ensure_font()?;
    create_dir(dir)?;
    let path = dir.join("mse_by_method.png");
    let bars: Vec<MethodBar> = report
        .methods
        .iter()
        .map(|m| MethodBar {
            method: &m.pooled.method,
            mse: m.pooled.mse,
            folds: &m.fold_mse,
        })
        .collect();
    let caption = format!(
        "Test MSE by method ({} split, {} folds; points: folds)",
        report.split, report.folds
    );
    mse_chart(&bars, &caption, &path).map_err(draw_error(&path))?;
    Ok(path)
}

fn training_curve(evaluation: &Evaluation, path: &Path) -> Result<(), String> {
    let root = figure(path, &LAYOUT)?;
    let curve = &evaluation.curve;
    let last = curve.len().max(2) as f64;
    let values = curve
        .iter()
        .flat_map(|p| std::iter::once(p.train_mse).chain(p.monitor_mse));
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    let (lo, hi) = if lo.is_finite() {
        (lo * 0.95, hi * 1.05)
    } else {
        (0.0, 1.0)
    };
    let mut chart = chart(
        &root,
        &LAYOUT,
        "Comfort network: Levenberg-Marquardt training curve",
        1.0..last,
        lo..hi.max(lo + 1e-6),
    )?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc("mean squared error")
        .label_style((FAMILY, LAYOUT.label_font))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            curve.iter().map(|p| (p.iteration as f64, p.train_mse)),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("training rows")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
    if curve.iter().any(|p| p.monitor_mse.is_some()) {
        chart
            .draw_series(LineSeries::new(
                curve
                    .iter()
                    .filter_map(|p| p.monitor_mse.map(|m| (p.iteration as f64, m))),
                RED.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("test rows (watched, not used)")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(2)));
    }
    finish(&mut chart, &root, &LAYOUT)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_shares_sum_to_one_and_clamp_outliers() {
        let hist = histogram(&[0.0, 0.1, -0.2, 9.0]);
        let total: f64 = hist.iter().map(|(_, v)| v).sum();
        assert!((total - 1.0).abs() < 1e-12);
        assert_eq!(hist.last().unwrap().1, 0.25);
        let zero = hist.iter().find(|(x, _)| x.abs() < 1e-9).unwrap();
        assert_eq!(zero.1, 0.5);
    }
}
