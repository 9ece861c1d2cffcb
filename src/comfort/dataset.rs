//! Loading the ASHRAE Global Thermal Comfort Database II measurement table (plain or gzipped CSV)
//! into labelled comfort records, and the random and building-grouped train/test splits.

use std::collections::{BTreeSet, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sha2::{Digest, Sha256};

use super::ComfortInputs;

/// The input columns a record needs, in the order of [`ComfortInputs`]' fields as models see them.
pub const INPUT_COLUMNS: [&str; 6] = ["ta", "tr", "rh", "vel", "met", "clo"];
/// The label column: the vote on the ASHRAE seven-point scale.
pub const LABEL_COLUMN: &str = "thermal_sensation";
/// The grouping column for building-level splits.
pub const BUILDING_COLUMN: &str = "building_id";
/// The optional column of the outdoor air temperature, °C ([`ComfortInputs::t_out_c`]); a row
/// without a value is kept, with none.
pub const T_OUT_COLUMN: &str = "t_out";
/// The optional column of the outdoor relative humidity, % ([`ComfortInputs::rh_out_pct`]); a
/// row without a value is kept, with none.
pub const RH_OUT_COLUMN: &str = "rh_out";

/// Why a data file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The CSV could not be parsed.
    #[error("{path}: malformed CSV: {source}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: csv::Error,
    },
    /// A column the loader needs is absent from the header.
    #[error("{path}: the header has no column `{column}`")]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        column: &'static str,
    },
    /// A cell is present but is not a finite number.
    #[error("{path}:{line}: column `{column}` holds `{value}`, which is not a finite number")]
    MalformedValue {
        /// The file.
        path: PathBuf,
        /// One-based line number in the (decompressed) file, the header being line 1.
        line: u64,
        /// The column.
        column: &'static str,
        /// The cell's text.
        value: String,
    },
    /// No usable row was found.
    #[error("{path}: no row has all six inputs, a thermal sensation and a building id")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// One labelled observation.
#[derive(Debug, Clone, PartialEq)]
pub struct ComfortRecord {
    /// The six model inputs.
    pub inputs: ComfortInputs,
    /// The voted thermal sensation, −3…+3.
    pub sensation: f64,
    /// The building the vote was taken in, for grouped splits.
    pub building_id: String,
}

/// A loaded data file.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The records kept, in file order.
    pub records: Vec<ComfortRecord>,
    /// Data rows read (header excluded).
    pub n_rows_read: usize,
    /// Rows skipped because an input, the label or the building id was empty.
    pub n_rows_skipped_missing: usize,
    /// SHA-256 of the file's bytes as stored (compressed when gzipped), hex.
    pub file_sha256: String,
}

/// The RP-884 records of the ASHRAE Global Thermal Comfort Database II, when present in a data
/// directory (see [`crate::sim::data_path`]: `$SETPOINT_DATA_DIR`, then `./data`).
pub fn rp884_measurements_path() -> Option<PathBuf> {
    crate::sim::data_path::find("ashrae-db2/rp884_measurements.csv.gz").filter(|path| path.is_file())
}

/// SHA-256 of a byte slice as lowercase hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

/// The largest measurement table read, in bytes, as stored and after decompression (the whole
/// ASHRAE Global Thermal Comfort Database II is well under it); a larger one, a gzip bomb
/// included, is refused before it fills memory.
pub const MAX_DECODED_BYTES: u64 = 128 << 20;

/// Reads at most [`MAX_DECODED_BYTES`] from `reader`, or fails saying the input is larger.
fn read_bounded(reader: impl Read, what: &str) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    reader.take(MAX_DECODED_BYTES + 1).read_to_end(&mut out)?;
    if out.len() as u64 > MAX_DECODED_BYTES {
        return Err(std::io::Error::other(format!(
            "{what} is larger than {} MiB",
            MAX_DECODED_BYTES >> 20
        )));
    }
    Ok(out)
}

/// Loads a measurement table. Gzip is recognised by its magic bytes, not the file name.
pub fn load(path: &Path) -> Result<Dataset, DatasetError> {
    let io_error = |source| DatasetError::Io {
        path: path.to_owned(),
        source,
    };
    let raw = std::fs::File::open(path)
        .and_then(|f| read_bounded(f, "the file"))
        .map_err(io_error)?;
    let file_sha256 = sha256_hex(&raw);
    let text = if raw.starts_with(&[0x1f, 0x8b]) {
        read_bounded(
            flate2::read::MultiGzDecoder::new(raw.as_slice()),
            "the decompressed file",
        )
        .map_err(io_error)?
    } else {
        raw
    };
    let mut dataset = parse_csv(path, text.as_slice())?;
    dataset.file_sha256 = file_sha256;
    Ok(dataset)
}

fn parse_csv(path: &Path, reader: impl Read) -> Result<Dataset, DatasetError> {
    let csv_error = |source| DatasetError::Csv {
        path: path.to_owned(),
        source,
    };
    let mut reader = csv::ReaderBuilder::new().flexible(false).from_reader(reader);
    let headers = reader.headers().map_err(csv_error)?.clone();
    let column_index = |column: &'static str| {
        headers
            .iter()
            .position(|name| name.trim() == column)
            .ok_or(DatasetError::MissingColumn {
                path: path.to_owned(),
                column,
            })
    };
    let mut numeric_columns = Vec::with_capacity(7);
    for column in INPUT_COLUMNS.iter().copied().chain([LABEL_COLUMN]) {
        numeric_columns.push((column, column_index(column)?));
    }
    let building_index = column_index(BUILDING_COLUMN)?;
    let t_out_index = column_index(T_OUT_COLUMN).ok();
    let rh_out_index = column_index(RH_OUT_COLUMN).ok();

    let mut records = Vec::new();
    let mut n_rows_read = 0;
    let mut n_rows_skipped_missing = 0;
    let mut row = csv::StringRecord::new();
    let mut values = [0.0; 7];
    while reader.read_record(&mut row).map_err(csv_error)? {
        n_rows_read += 1;
        let line = row.position().map_or(0, |position| position.line());
        let building_id = row.get(building_index).unwrap_or("").trim();
        // A cell's number: none when the cell is empty (or the column absent), an error naming
        // the line and column when it is not a finite number.
        let number = |index: Option<usize>, column: &'static str| match index
            .map_or("", |index| row.get(index).unwrap_or("").trim())
        {
            "" => Ok(None),
            cell => match cell.parse::<f64>() {
                Ok(value) if value.is_finite() => Ok(Some(value)),
                _ => Err(DatasetError::MalformedValue {
                    path: path.to_owned(),
                    line,
                    column,
                    value: cell.to_owned(),
                }),
            },
        };
        let mut missing = building_id.is_empty();
        for (slot, (column, index)) in values.iter_mut().zip(&numeric_columns) {
            match number(Some(*index), column)? {
                Some(value) => *slot = value,
                None => missing = true,
            }
        }
        if missing {
            n_rows_skipped_missing += 1;
            continue;
        }
        let t_out_c = number(t_out_index, T_OUT_COLUMN)?;
        let rh_out_pct = number(rh_out_index, RH_OUT_COLUMN)?;
        let [ta_c, tr_c, rh_pct, vel_m_s, met, clo, sensation] = values;
        records.push(ComfortRecord {
            inputs: ComfortInputs {
                t_out_c,
                rh_out_pct,
                ..ComfortInputs::indoors(ta_c, tr_c, rh_pct, vel_m_s, met, clo)
            },
            sensation,
            building_id: building_id.to_owned(),
        });
    }
    if records.is_empty() {
        return Err(DatasetError::Empty {
            path: path.to_owned(),
        });
    }
    Ok(Dataset {
        records,
        n_rows_read,
        n_rows_skipped_missing,
        file_sha256: String::new(),
    })
}

/// How the records are divided into training and test sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SplitKind {
    /// 80 % of the records, drawn at random, for training; the rest for testing.
    Random,
    /// 20 % of the buildings, drawn at random, held out with all their records.
    Building,
}

impl SplitKind {
    /// The name used on the command line and in reports.
    pub fn as_str(self) -> &'static str {
        match self {
            SplitKind::Random => "random",
            SplitKind::Building => "building",
        }
    }

    /// What a split of this kind deals out: `records` or `buildings`.
    pub fn unit_name(self) -> &'static str {
        match self {
            SplitKind::Random => "records",
            SplitKind::Building => "buildings",
        }
    }
}

/// Share of records (random split) or buildings (building split) held out for testing.
pub const TEST_FRACTION: f64 = 0.2;

/// Indices of the training and test records.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Split {
    /// Indices into the record list, ascending.
    pub train: Vec<usize>,
    /// Indices into the record list, ascending.
    pub test: Vec<usize>,
}

/// Splits the records with a seeded generator, so the same seed gives the same split.
pub fn split(records: &[ComfortRecord], kind: SplitKind, seed: u64) -> Split {
    // Buildings are numbered in sorted order, so the draw is independent of the file's row order.
    let (unit_of, n_units) = units(records, kind);
    let mut order: Vec<usize> = (0..n_units).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let n_test = (n_units as f64 * TEST_FRACTION).round() as usize;
    let n_test = match kind {
        SplitKind::Random => n_test,
        SplitKind::Building => n_test.clamp(1, n_units.max(1)),
    };
    let mut held_out = vec![false; n_units];
    for &unit in &order[..n_test.min(n_units)] {
        held_out[unit] = true;
    }
    let (test, train) = (0..records.len()).partition(|&i| held_out[unit_of[i]]);
    Split { train, test }
}

/// The units a split of this kind keeps together (one per record, or one per building, numbered
/// in sorted order): each record's unit, and the number of units.
fn units(records: &[ComfortRecord], kind: SplitKind) -> (Vec<usize>, usize) {
    match kind {
        SplitKind::Random => ((0..records.len()).collect(), records.len()),
        SplitKind::Building => {
            let buildings: BTreeSet<&str> =
                records.iter().map(|record| record.building_id.as_str()).collect();
            let number: HashMap<&str, usize> = buildings.into_iter().zip(0..).collect();
            let unit_of = records
                .iter()
                .map(|record| number[record.building_id.as_str()])
                .collect();
            (unit_of, number.len())
        }
    }
}

/// Divides the records into `k` folds for cross-validation, each the test set of one split
/// whose training set is the other folds: records (random) or buildings (building) are
/// shuffled with the seed and dealt out in turn, so every record is tested exactly once and
/// no building is on both sides of any split. `None` when `k` is below 2 or above the number
/// of records or buildings.
pub fn folds(records: &[ComfortRecord], kind: SplitKind, k: usize, seed: u64) -> Option<Vec<Split>> {
    let (unit_of, n_units) = units(records, kind);
    if k < 2 || k > n_units {
        return None;
    }
    let mut order: Vec<usize> = (0..n_units).collect();
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let mut fold_of_unit = vec![0; n_units];
    for (position, &unit) in order.iter().enumerate() {
        fold_of_unit[unit] = position % k;
    }
    Some(
        (0..k)
            .map(|fold| {
                let (test, train) = (0..records.len()).partition(|&i| fold_of_unit[unit_of[i]] == fold);
                Split { train, test }
            })
            .collect(),
    )
}

/// The number of records (random) or buildings (building) a split of this kind deals out.
pub fn n_units(records: &[ComfortRecord], kind: SplitKind) -> usize {
    units(records, kind).1
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "index,building_id,ta,tr,rh,vel,met,clo,thermal_sensation,pmv\n";

    fn parse(text: &str) -> Result<Dataset, DatasetError> {
        parse_csv(Path::new("test.csv"), text.as_bytes())
    }

    #[test]
    fn skips_and_counts_rows_with_missing_fields() {
        let text = format!(
            "{HEADER}0,1,22,22,50,0.1,1.1,0.5,0,0.1\n1,1,22,,50,0.1,1.1,0.5,1,\n2,,22,22,50,0.1,1.1,0.5,1,\n3,2,23,23.5,40,0.2,1.2,0.6,-1,\n"
        );
        let dataset = parse(&text).unwrap();
        assert_eq!(dataset.n_rows_read, 4);
        assert_eq!(dataset.n_rows_skipped_missing, 2);
        assert_eq!(dataset.records.len(), 2);
        assert_eq!(dataset.records[1].inputs.tr_c, 23.5);
        assert_eq!(dataset.records[1].sensation, -1.0);
        assert_eq!(dataset.records[1].building_id, "2");
    }

    #[test]
    fn malformed_value_names_its_line_and_column() {
        let text = format!("{HEADER}0,1,22,22,50,0.1,1.1,0.5,0,\n1,1,22,22,wet,0.1,1.1,0.5,0,\n");
        let error = parse(&text).unwrap_err();
        match &error {
            DatasetError::MalformedValue {
                line, column, value, ..
            } => {
                assert_eq!((*line, *column, value.as_str()), (3, "rh", "wet"));
            }
            other => panic!("unexpected {other:?}"),
        }
        assert!(error.to_string().contains("test.csv:3"));
    }

    #[test]
    fn outdoor_air_is_read_where_present_and_checked() {
        let header = "building_id,ta,tr,rh,vel,met,clo,thermal_sensation,t_out,rh_out\n";
        let dataset = parse(&format!(
            "{header}1,22,22,50,0.1,1.1,0.5,0,31.5,82\n1,22,22,50,0.1,1.1,0.5,0,,\n1,22,22,50,0.1,1.1,0.5,0,30,\n"
        ))
        .unwrap();
        assert_eq!(dataset.records.len(), 3, "a row without t_out or rh_out is kept");
        let outdoor = |i: usize| {
            let inputs = &dataset.records[i].inputs;
            (inputs.t_out_c, inputs.rh_out_pct)
        };
        assert_eq!(outdoor(0), (Some(31.5), Some(82.0)));
        assert_eq!(outdoor(1), (None, None));
        assert_eq!(outdoor(2), (Some(30.0), None));
        let without = parse(&format!("{HEADER}0,1,22,22,50,0.1,1.1,0.5,0,0.1\n")).unwrap();
        let inputs = without.records[0].inputs;
        assert_eq!(
            (inputs.t_out_c, inputs.rh_out_pct),
            (None, None),
            "the columns are optional"
        );
        for (row, column, value) in [("hot,80", "t_out", "hot"), ("30,wet", "rh_out", "wet")] {
            let error = parse(&format!("{header}1,22,22,50,0.1,1.1,0.5,0,{row}\n")).unwrap_err();
            assert!(
                matches!(&error, DatasetError::MalformedValue { line: 2, column: c, value: v, .. } if *c == column && v == value),
                "{error}"
            );
        }
    }

    #[test]
    fn missing_column_is_an_error() {
        let error = parse("building_id,ta\n1,2\n").unwrap_err();
        assert!(matches!(error, DatasetError::MissingColumn { column: "tr", .. }));
    }

    fn synthetic(n_buildings: usize, per_building: usize) -> Vec<ComfortRecord> {
        let inputs = ComfortInputs::indoors(22.0, 22.0, 50.0, 0.1, 1.1, 0.5);
        (0..n_buildings * per_building)
            .map(|i| ComfortRecord {
                inputs,
                sensation: 0.0,
                building_id: (i / per_building).to_string(),
            })
            .collect()
    }

    #[test]
    fn random_split_is_eighty_twenty_and_seeded() {
        let records = synthetic(10, 100);
        let first = split(&records, SplitKind::Random, 0);
        assert_eq!(first.test.len(), 200);
        assert_eq!(first.train.len(), 800);
        assert_eq!(first, split(&records, SplitKind::Random, 0));
        assert_ne!(first, split(&records, SplitKind::Random, 1));
    }

    #[test]
    fn building_split_keeps_buildings_on_one_side() {
        let records = synthetic(10, 7);
        let result = split(&records, SplitKind::Building, 3);
        let test_buildings: BTreeSet<&str> = result
            .test
            .iter()
            .map(|&i| records[i].building_id.as_str())
            .collect();
        assert_eq!(test_buildings.len(), 2);
        assert!(result
            .train
            .iter()
            .all(|&i| !test_buildings.contains(records[i].building_id.as_str())));
        assert_eq!(result.train.len() + result.test.len(), records.len());
    }

    #[test]
    fn folds_test_every_record_once_and_keep_buildings_together() {
        let records = synthetic(10, 7);
        for kind in [SplitKind::Random, SplitKind::Building] {
            let folds = folds(&records, kind, 3, 5).unwrap();
            assert_eq!(folds.len(), 3);
            let mut tested: Vec<usize> = folds.iter().flat_map(|f| f.test.clone()).collect();
            tested.sort_unstable();
            assert_eq!(tested, (0..records.len()).collect::<Vec<_>>(), "{kind:?}");
            for fold in &folds {
                assert_eq!(fold.train.len() + fold.test.len(), records.len());
                assert!(fold.train.iter().all(|i| !fold.test.contains(i)));
            }
            assert_eq!(super::folds(&records, kind, 3, 5), Some(folds), "seeded");
        }
        let by_building = folds(&records, SplitKind::Building, 3, 5).unwrap();
        let sizes: Vec<usize> = by_building
            .iter()
            .map(|fold| {
                let buildings: BTreeSet<&str> = fold
                    .test
                    .iter()
                    .map(|&i| records[i].building_id.as_str())
                    .collect();
                assert!(fold
                    .train
                    .iter()
                    .all(|&i| !buildings.contains(records[i].building_id.as_str())));
                buildings.len()
            })
            .collect();
        assert_eq!(sizes, [4, 3, 3], "10 buildings dealt out in turn");
        assert_eq!(n_units(&records, SplitKind::Building), 10);
        assert_eq!(folds(&records, SplitKind::Building, 11, 5), None);
        assert_eq!(folds(&records, SplitKind::Random, 1, 5), None);
    }
}
