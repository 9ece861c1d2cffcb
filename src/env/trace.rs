//! The per-slot trace of an evaluation (`setpoint evaluate --trace FILE`): one CSV row per slot
//! with what the controller commanded, the state the room ended the slot in, and how the slot
//! was scored, so a controller's day can be plotted or compared hour by hour with another's.
//!
//! The trace is written to a file beside the target and renamed over it only when complete, so
//! a run that fails leaves any earlier trace of the same name as it was, and no partial file.

use super::building::SlotOutcome;
use crate::sim::env::SLOTS_PER_DAY;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The trace's columns. The room's state (`t_in_c` … `sensation`) is the one at the end of the
/// slot, which the reward scores; the energy is the slot's own.
pub const TRACE_COLUMNS: [&str; 19] = [
    "slot_idx",
    "day_of_year",
    "hour",
    "occupied",
    "hvac_on",
    "t_set_c",
    "rh_set_pct",
    "t_in_c",
    "rh_in_pct",
    "t_mrt_c",
    "t_out_c",
    "humidity_ratio",
    "sensation",
    "comfort_counted",
    "humidity_exceeded",
    "hvac_kwh",
    "cooling_load_kwh",
    "heating_kwh",
    "reward",
];

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// Creating, writing or renaming the file failed.
    #[error("cannot write the trace {path}: {source}")]
    Io {
        /// The trace's path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A trace being written.
pub struct TraceFile {
    path: PathBuf,
    partial: PathBuf,
    writer: csv::Writer<BufWriter<File>>,
    /// The first write error, reported by [`TraceFile::finish`].
    failed: Option<csv::Error>,
    finished: bool,
}

impl TraceFile {
    /// Starts a trace that [`TraceFile::finish`] will leave at `path`.
    pub fn create(path: &Path) -> Result<Self, TraceError> {
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(".partial");
        let partial = path.with_file_name(name);
        let io = |source| TraceError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(&partial).map_err(io)?;
        let mut writer = csv::Writer::from_writer(BufWriter::new(file));
        let failed = writer.write_record(TRACE_COLUMNS).err();
        Ok(Self {
            path: path.to_path_buf(),
            partial,
            writer,
            failed,
            finished: false,
        })
    }

    /// Adds the row of one slot.
    pub fn record(&mut self, outcome: &SlotOutcome) {
        if self.failed.is_some() {
            return;
        }
        let row = trace_row(outcome);
        if let Err(e) = self.writer.write_record(&row) {
            self.failed = Some(e);
        }
    }

    /// Completes the trace, putting it at its path; on failure the partial file is removed.
    pub fn finish(mut self) -> Result<PathBuf, TraceError> {
        let result = match self.failed.take() {
            Some(e) => Err(std::io::Error::other(e)),
            None => self.writer.flush(),
        }
        .and_then(|()| std::fs::rename(&self.partial, &self.path));
        self.finished = result.is_ok();
        result
            .map(|()| self.path.clone())
            .map_err(|source| TraceError::Io {
                path: self.path.clone(),
                source,
            })
    }
}

impl Drop for TraceFile {
    /// A trace that was not finished (the evaluation failed) leaves no partial file behind.
    fn drop(&mut self) {
        if !self.finished {
            let _ = std::fs::remove_file(&self.partial);
        }
    }
}

/// The fields of one slot's row, in the order of [`TRACE_COLUMNS`].
pub fn trace_row(outcome: &SlotOutcome) -> [String; TRACE_COLUMNS.len()] {
    let report = &outcome.report;
    let room = &report.next;
    let slot_idx = outcome.slot_idx();
    let (on, t_set, rh_set) = match report.applied {
        Some(sp) => ("1", format!("{:.2}", sp.t_set_c), format!("{:.2}", sp.rh_set_pct)),
        None => ("0", String::new(), String::new()),
    };
    let flag = |b: bool| if b { "1" } else { "0" }.to_string();
    [
        slot_idx.to_string(),
        (slot_idx / SLOTS_PER_DAY % super::problem::DAYS_PER_YEAR).to_string(),
        format!("{:.1}", outcome.hour_of_day()),
        flag(outcome.occupied),
        on.to_string(),
        t_set,
        rh_set,
        format!("{:.4}", room.t_in_c),
        format!("{:.4}", room.rh_in_pct),
        format!("{:.4}", room.t_mrt_c),
        format!("{:.4}", room.t_out_c),
        format!("{:.6}", outcome.humidity_ratio),
        format!("{:.4}", outcome.sensation),
        flag(outcome.comfort_counted),
        flag(outcome.humidity_exceeded),
        format!("{:.6}", report.hvac_kwh),
        format!("{:.6}", report.cooling_load_kwh()),
        format!("{:.6}", report.heating_kwh),
        format!("{:.6}", outcome.reward),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::building::{test_problem, BuildingProblemConfig, ComfortSlots};
    use crate::env::metrics::evaluate_commands_traced;
    use crate::sim::env::SetPoint;

    /// Two test days of a rule that turns the HVAC off overnight, traced to `path`.
    fn traced_days(path: &Path) -> (crate::env::metrics::BuildingMetrics, PathBuf) {
        let mut problem = test_problem(BuildingProblemConfig {
            comfort_slots: ComfortSlots::Occupied,
            ..BuildingProblemConfig::default()
        });
        let mut trace = TraceFile::create(path).unwrap();
        let metrics = evaluate_commands_traced(
            &mut problem,
            "rule",
            2,
            &[],
            |p, _| {
                let hour = p.simulator().observe().hour_of_day;
                (7.0..19.0).contains(&hour).then_some(SetPoint {
                    t_set_c: 24.5,
                    rh_set_pct: 60.0,
                })
            },
            |o| trace.record(o),
        );
        (metrics, trace.finish().unwrap())
    }

    #[test]
    fn the_trace_has_one_row_per_slot_that_adds_up_to_the_evaluation() {
        let dir = tempfile::tempdir().unwrap();
        let (metrics, path) = traced_days(&dir.path().join("trace.csv"));
        let mut reader = csv::Reader::from_path(&path).unwrap();
        assert_eq!(
            reader.headers().unwrap().iter().collect::<Vec<_>>(),
            TRACE_COLUMNS
        );
        let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
        assert_eq!(rows.len(), metrics.slots);
        let column = |name: &str| TRACE_COLUMNS.iter().position(|c| *c == name).unwrap();
        let sum = |name: &str| {
            rows.iter()
                .map(|r| r[column(name)].parse::<f64>().unwrap())
                .sum::<f64>()
        };
        assert!((sum("hvac_kwh") - metrics.hvac_kwh).abs() < 1e-3);
        assert!((sum("reward") / metrics.episodes as f64 - metrics.mean_reward).abs() < 1e-4);
        // The slots follow each other, and the commands are the rule's: off at night, and the
        // set-points, exactly as applied, by day.
        let slots: Vec<u64> = rows
            .iter()
            .map(|r| r[column("slot_idx")].parse().unwrap())
            .collect();
        assert!(slots.windows(2).take(47).all(|w| w[1] == w[0] + 1));
        for row in &rows {
            let hour: f64 = row[column("hour")].parse().unwrap();
            let on = &row[column("hvac_on")] == "1";
            assert_eq!(on, (7.0..19.0).contains(&hour), "slot at {hour} h");
            if on {
                assert_eq!(&row[column("t_set_c")], "24.50");
            } else {
                assert_eq!(&row[column("t_set_c")], "");
                assert_eq!(row[column("hvac_kwh")].parse::<f64>().unwrap(), 0.0);
            }
        }
    }

    #[test]
    fn an_unfinished_trace_leaves_the_earlier_one_and_no_partial_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trace.csv");
        std::fs::write(&path, "earlier\n").unwrap();
        let trace = TraceFile::create(&path).unwrap();
        // Dropped without finishing, as when the evaluation fails.
        drop(trace);
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "earlier\n");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_trace_in_a_missing_directory_is_refused_naming_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("absent").join("trace.csv");
        let err = TraceFile::create(&path).err().expect("no such directory");
        assert!(err.to_string().contains("absent"), "{err}");
    }
}
