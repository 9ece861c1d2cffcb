//! The plotting primitives of every PNG figure, drawn with plotters: the font registration, the
//! plot error, the figure and chart frames with their legend, the line chart, the bar chart, a
//! histogram's points and a colour palette. The demo, the experiments and the comfort figures
//! draw through them.
//!
//! Text is drawn with a TrueType font found on the system (`$SETPOINT_FONT`, else DejaVu Sans or
//! Liberation Sans in the usual places), since the bitmap backend has no built-in font.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// The font family name the figures ask for.
pub(crate) const FAMILY: &str = "sans-serif";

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

/// The sizes of a figure: its pixels, its margin, its axis label areas and its type sizes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    /// Width and height, pixels.
    pub size: (u32, u32),
    /// Margin around the chart, pixels.
    pub margin: u32,
    /// Height of the area under the x axis, pixels.
    pub x_label_area: u32,
    /// Width of the area left of the y axis, pixels.
    pub y_label_area: u32,
    /// Size of the caption.
    pub caption_font: u32,
    /// Size of the axis labels.
    pub label_font: u32,
    /// Size of the legend's labels.
    pub legend_font: u32,
    /// Opacity of the legend's white background.
    pub legend_background: f64,
}

/// The layout of [`line_chart`].
const LINE_LAYOUT: Layout = Layout {
    size: (1000, 500),
    margin: 12,
    x_label_area: 40,
    y_label_area: 60,
    caption_font: 22,
    label_font: 14,
    legend_font: 14,
    legend_background: 0.85,
};

/// The layout of [`bar_chart`].
const BAR_LAYOUT: Layout = Layout {
    y_label_area: 70,
    ..LINE_LAYOUT
};

/// A chart over two real axes.
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// The drawing area of a PNG figure at `path`, filled white.
pub(crate) fn figure<'a>(
    path: &'a Path,
    layout: &Layout,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>, String> {
    let root = BitMapBackend::new(path, layout.size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    Ok(root)
}

/// A chart on `root` with the caption `title` over `x` and `y`.
pub(crate) fn chart<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    layout: &Layout,
    title: &str,
    x: Range<f64>,
    y: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    ChartBuilder::on(root)
        .caption(title, (FAMILY, layout.caption_font))
        .margin(layout.margin)
        .x_label_area_size(layout.x_label_area)
        .y_label_area_size(layout.y_label_area)
        .build_cartesian_2d(x, y)
        .map_err(|e| e.to_string())
}

/// Draws the legend of the chart's labelled series and writes the figure.
pub(crate) fn finish<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    root: &DrawingArea<DB, Shift>,
    layout: &Layout,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .label_font((FAMILY, layout.legend_font))
        .background_style(WHITE.mix(layout.legend_background))
        .border_style(BLACK)
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

/// A bar chart's frame and bars on `root`: one slot per bar along x, labelled under its middle,
/// a y axis over `y` described by `y_label`, and each bar from 0 to its value in its colour.
/// Marks over the bars are the caller's to draw on the chart returned.
pub(crate) fn bars_on<'a, DB: DrawingBackend>(
    root: &'a DrawingArea<DB, Shift>,
    layout: &Layout,
    title: &str,
    y_label: &str,
    bars: &[Bar],
    y: Range<f64>,
) -> Result<Chart<'a, DB>, String> {
    let n = bars.len().max(1);
    let mut chart = chart(root, layout, title, 0.0..n as f64, y)?;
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
        .label_style((FAMILY, layout.label_font))
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(bars.iter().enumerate().map(|(i, b)| {
            Rectangle::new(
                [(i as f64 + 0.15, 0.0), (i as f64 + 0.85, b.value)],
                b.color.mix(0.75).filled(),
            )
        }))
        .map_err(|e| e.to_string())?;
    Ok(chart)
}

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
    let layout = LINE_LAYOUT;
    let draw = || -> Result<(), String> {
        let root = figure(path, &layout)?;
        let mut chart = chart(
            &root,
            &layout,
            title,
            x0..x1.max(x0 + 1e-9),
            (y0 - pad)..(y1 + pad),
        )?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FAMILY, layout.label_font))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in series {
            let color = s.color;
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        finish(&mut chart, &root, &layout)
    };
    draw().map_err(draw_error(path))?;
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
    let layout = BAR_LAYOUT;
    let draw = || -> Result<(), String> {
        let root = figure(path, &layout)?;
        let mut chart = bars_on(&root, &layout, title, y_label, bars, y0..y1.max(y0 + 1e-9))?;
        chart
            .draw_series(bars.iter().enumerate().filter_map(|(i, b)| {
                b.error.map(|e| {
                    let x = i as f64 + 0.5;
                    PathElement::new(vec![(x, b.value - e), (x, b.value + e)], BLACK.stroke_width(2))
                })
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, b)| {
                let text = match b.error {
                    Some(e) => format!("{:.3} ± {:.3}", b.value, e),
                    None => format!("{:.3}", b.value),
                };
                Text::new(
                    text,
                    (i as f64 + 0.2, top(b) + (y1 - y0) * 0.04),
                    (FAMILY, layout.label_font),
                )
            }))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())
    };
    draw().map_err(draw_error(path))?;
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
