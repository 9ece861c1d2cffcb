//! PNG figures of an evaluation: the network's error distribution on the training and test rows,
//! the mean squared error of each method, and the network's training curve.
//!
//! Text is drawn with a TrueType font found on the system (`$SETPOINT_FONT`, else DejaVu Sans or
//! Liberation Sans in the usual places), since the bitmap backend has no built-in font.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::FontStyle;

use super::evaluate::{CrossValidationReport, Evaluation};

/// The font family name the figures ask for.
const FAMILY: &str = "sans-serif";
/// Figure size in pixels.
const SIZE: (u32, u32) = (900, 600);
/// Width of a histogram bin, in sensation units.
const BIN_WIDTH: f64 = 0.25;
/// Residuals beyond ±this are counted in the outermost bins.
const RESIDUAL_LIMIT: f64 = 4.0;

/// One histogram to draw: its label, its bins (centre, share) and its colour.
type Histogram<'a> = (&'a str, Vec<(f64, f64)>, RGBColor);

/// Environment variable naming a TrueType font file for the figures.
pub const FONT_ENV: &str = "SETPOINT_FONT";
const FONT_CANDIDATES: [&str; 4] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
];

/// Why the figures could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No font file was found or it could not be used.
    #[error("no usable TrueType font for the figures ({0}); set {FONT_ENV} to a .ttf file")]
    Font(String),
    /// The output directory could not be created.
    #[error("cannot create {path}: {source}")]
    Io {
        /// The directory.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Drawing failed.
    #[error("drawing {path} failed: {message}")]
    Draw {
        /// The figure.
        path: PathBuf,
        /// The backend's message.
        message: String,
    },
}

/// Registers the font once per process; later calls return the first outcome.
pub(crate) fn ensure_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            let candidates: Vec<PathBuf> = std::env::var_os(FONT_ENV)
                .map(PathBuf::from)
                .into_iter()
                .chain(FONT_CANDIDATES.iter().map(PathBuf::from))
                .collect();
            let path = candidates
                .iter()
                .find(|path| path.is_file())
                .ok_or_else(|| format!("looked in {candidates:?}"))?;
            let bytes = std::fs::read(path).map_err(|error| format!("{}: {error}", path.display()))?;
            // The font registry keeps a reference for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FAMILY, FontStyle::Normal, bytes)
                .map_err(|_| format!("{} is not a TrueType font", path.display()))
        })
        .clone()
        .map_err(PlotError::Font)
}

pub(crate) fn draw_error(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError::Draw {
        path: path.to_owned(),
        message,
    }
}

/// Writes the three figures into `dir` and returns their paths.
pub fn write_plots(evaluation: &Evaluation, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_owned(),
        source,
    })?;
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
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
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
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Comfort network: error distribution (prediction − vote)",
            (FAMILY, 24),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-RESIDUAL_LIMIT..RESIDUAL_LIMIT, 0.0..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("error (sensation units)")
        .y_desc("share of rows")
        .label_style((FAMILY, 15))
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
    chart
        .configure_series_labels()
        .label_font((FAMILY, 16))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

fn mse_by_method(evaluation: &Evaluation, path: &Path) -> Result<(), String> {
    let report = &evaluation.report;
    let bars: Vec<Bar> = report
        .methods
        .iter()
        .map(|m| Bar {
            method: &m.method,
            mse: m.mse,
            folds: &[],
        })
        .collect();
    let caption = format!(
        "Test MSE by method ({} split, {} test rows)",
        report.split, report.n_test
    );
    bar_chart(&bars, &caption, path)
}

/// One method's bar: its MSE, and the folds' MSE drawn as points over it.
struct Bar<'a> {
    method: &'a str,
    mse: f64,
    folds: &'a [f64],
}

fn bar_chart(bars: &[Bar], caption: &str, path: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let y_max = bars
        .iter()
        .flat_map(|bar| std::iter::once(&bar.mse).chain(bar.folds))
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.1, f64::max)
        * 1.15;
    let names: Vec<&str> = bars.iter().map(|bar| bar.method).collect();
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, (FAMILY, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..bars.len() as f64, 0.0..y_max)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(bars.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let index = x.floor() as usize;
            if (x - index as f64 - 0.5).abs() < 1e-6 {
                names.get(index).map(|name| name.to_string()).unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("mean squared error")
        .label_style((FAMILY, 15))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(bars.iter().enumerate().map(|(i, bar)| {
            let color = if bar.method == "bayesian_net" { RED } else { BLUE };
            Rectangle::new(
                [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, bar.mse)],
                color.mix(0.75).filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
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
                (FAMILY, 15),
            )
        }))
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// Writes `mse_by_method.png` of a cross-validation into `dir`: each method's pooled MSE as a
/// bar, each fold's MSE as a point, left to right from fold 1.
pub fn write_fold_plot(report: &CrossValidationReport, dir: &Path) -> Result<PathBuf, PlotError> {
    ensure_font()?;
    std::fs::create_dir_all(dir).map_err(|source| PlotError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let path = dir.join("mse_by_method.png");
    let bars: Vec<Bar> = report
        .methods
        .iter()
        .map(|m| Bar {
            method: &m.pooled.method,
            mse: m.pooled.mse,
            folds: &m.fold_mse,
        })
        .collect();
    let caption = format!(
        "Test MSE by method ({} split, {} folds; points: folds)",
        report.split, report.folds
    );
    bar_chart(&bars, &caption, &path).map_err(draw_error(&path))?;
    Ok(path)
}

fn training_curve(evaluation: &Evaluation, path: &Path) -> Result<(), String> {
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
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
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Comfort network: Levenberg-Marquardt training curve",
            (FAMILY, 24),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(1.0..last, lo..hi.max(lo + 1e-6))
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("iteration")
        .x_label_formatter(&|x| format!("{x:.0}"))
        .y_desc("mean squared error")
        .label_style((FAMILY, 15))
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
    chart
        .configure_series_labels()
        .label_font((FAMILY, 16))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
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
