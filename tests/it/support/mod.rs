//! Shared helpers of the integration tests: the comfort model of the building problem in tests,
//! which is the library's ISO 7730 PMV ([`setpoint::comfort::pmv::Pmv`]), and the reader of an
//! evaluation's per-slot trace.

use setpoint::comfort::ComfortModel;
use std::sync::Arc;

/// Fanger's PMV (ISO 7730:2005), computed outside the standard's ranges too.
pub use setpoint::comfort::pmv::Pmv as TestPmv;

/// The test comfort model, shared.
pub fn comfort() -> Arc<dyn ComfortModel> {
    Arc::new(TestPmv)
}

/// A per-slot trace written by `setpoint evaluate --trace`.
pub struct Trace {
    header: csv::StringRecord,
    /// One row per slot.
    pub rows: Vec<csv::StringRecord>,
}

impl Trace {
    /// Reads the trace at `path`.
    pub fn read(path: &std::path::Path) -> Self {
        let mut reader = csv::Reader::from_path(path).unwrap();
        let header = reader.headers().unwrap().clone();
        let rows = reader.records().map(Result::unwrap).collect();
        Self { header, rows }
    }

    /// The value of `column` in `row`.
    pub fn get<'a>(&self, row: &'a csv::StringRecord, column: &str) -> &'a str {
        let k = self
            .header
            .iter()
            .position(|h| h == column)
            .unwrap_or_else(|| panic!("{column}"));
        &row[k]
    }

    /// The sum of a numeric column over every row.
    pub fn sum(&self, column: &str) -> f64 {
        self.rows
            .iter()
            .map(|r| self.get(r, column).parse::<f64>().unwrap())
            .sum()
    }
}
