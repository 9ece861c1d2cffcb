//! The training curve: one [`EpisodeRecord`] per episode, and the CSV file it is written to,
//! a line per episode so that a long run can be watched.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;

/// File name of the training curve in a policy directory.
pub const CURVE_FILE: &str = "training_curve.csv";
/// The training curve's header line.
pub const CURVE_HEADER: &str =
    "episode,slots,episode_return,moving_avg_return,exploration,hvac_kwh,mean_abs_comfort";

/// Episodes in the moving average of the returns.
pub const MOVING_AVERAGE_EPISODES: usize = 20;

/// One row of the training curve.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EpisodeRecord {
    /// Episode index (1-based, counting resumed runs).
    pub episode: usize,
    /// Slots trained so far.
    pub slots: u64,
    /// Episode return.
    pub episode_return: f64,
    /// Moving average of the last [`MOVING_AVERAGE_EPISODES`] returns.
    pub moving_avg_return: f64,
    /// Exploration scale at the episode's start.
    pub exploration: f64,
    /// HVAC electricity in the episode, kWh.
    pub hvac_kwh: f64,
    /// Mean |sensation| in the episode.
    pub mean_abs_comfort: f64,
}

/// The training curve's file.
#[derive(Debug)]
pub struct CurveWriter {
    file: std::fs::File,
    path: PathBuf,
}

impl CurveWriter {
    /// Opens the curve at `path`: a new file with its header, or (`append`) the existing one.
    pub fn open(path: &Path, append: bool) -> anyhow::Result<Self> {
        let existed = path.is_file();
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(append)
            .write(true)
            .truncate(!append)
            .open(path)
            .with_context(|| format!("while opening {}", path.display()))?;
        if !(append && existed) {
            writeln!(file, "{CURVE_HEADER}").with_context(|| format!("while writing {}", path.display()))?;
        }
        Ok(Self {
            file,
            path: path.to_path_buf(),
        })
    }

    /// Appends one episode.
    pub fn append(&mut self, r: &EpisodeRecord) -> anyhow::Result<()> {
        writeln!(
            self.file,
            "{},{},{:.6},{:.6},{:.4},{:.4},{:.4}",
            r.episode,
            r.slots,
            r.episode_return,
            r.moving_avg_return,
            r.exploration,
            r.hvac_kwh,
            r.mean_abs_comfort
        )
        .with_context(|| format!("while writing the training curve {}", self.path.display()))
    }
}

/// Reads a training curve written by [`CurveWriter`]; an error naming the file and the line when
/// it is malformed.
pub fn read_curve(path: &Path) -> anyhow::Result<Vec<EpisodeRecord>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("while reading {}", path.display()))?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, header)) if header == CURVE_HEADER => {}
        _ => anyhow::bail!(
            "{} does not start with the header {CURVE_HEADER:?}",
            path.display()
        ),
    }
    lines
        .filter(|(_, line)| !line.trim().is_empty())
        .map(|(i, line)| {
            parse_record(line).with_context(|| format!("{} line {}: {line:?}", path.display(), i + 1))
        })
        .collect()
}

fn parse_record(line: &str) -> anyhow::Result<EpisodeRecord> {
    let fields: Vec<&str> = line.split(',').collect();
    anyhow::ensure!(
        fields.len() == 7,
        "{} fields where the header has 7",
        fields.len()
    );
    let real = |i: usize| -> anyhow::Result<f64> {
        fields[i]
            .trim()
            .parse()
            .with_context(|| format!("field {} is not a number", i + 1))
    };
    Ok(EpisodeRecord {
        episode: fields[0]
            .trim()
            .parse()
            .context("the episode is not an integer")?,
        slots: fields[1].trim().parse().context("the slots are not an integer")?,
        episode_return: real(2)?,
        moving_avg_return: real(3)?,
        exploration: real(4)?,
        hvac_kwh: real(5)?,
        mean_abs_comfort: real(6)?,
    })
}
