//! Measurement harness: the comfort network with inputs beyond the six, to see what the six
//! inputs miss.
//!
//! `cargo run --release --example comfort_extra_input -- DATA random|building SEED K EXTRAS [baselines]`
//!
//! `EXTRAS` is one or more extra inputs separated by `|` (`t_out|cooling_type`), each its own
//! input of the network after the six, in the order given (`BayesNetConfig::extra_inputs`).
//! One input can also carry a comma-separated list of extras (`t_out,cooling_type`) or a
//! weighted sum of them (`t_out+5*cooling_type`), as below. With `baselines`, the baselines of
//! `setpoint comfort evaluate` are fitted on the same inputs and scored on the same rows.
//!
//! # Several extras in one input
//!
//! A single extra is the input's value as described under Extras. A comma-separated list is
//! folded into one number without losing information:
//!
//! * the categorical extras (`cooling_type`, `season`) number the groups of their combinations,
//!   g = 0 … G − 1 (the first extra varies fastest);
//! * with no continuous extra, the value is g / (G − 1);
//! * with one continuous extra v (at most one is allowed), the value is
//!   clamp(v, min, max) + 2·(max − min)·g, with min and max over the training rows: each group
//!   keeps v in its own band, the bands apart by a gap as wide as the range of v (a continuous
//!   extra alone is not clamped).
//!
//! The input is standardized like every input, so in the banded encoding the offsets dominate its
//! spread and the continuous extra varies little within it. A weighted sum `W1*A+W2*B+…` (a
//! weight of 1 may be left out) instead adds the single-extra values, `t_out+5*cooling_type`
//! being the outdoor temperature shifted by 5 K in naturally ventilated buildings and 2.5 K in
//! mixed-mode ones; it keeps the continuous extra's resolution but is not one-to-one.
//!
//! # Extras
//!
//! Continuous (a missing value takes the training rows' mean):
//! * `t_out`: the outdoor air temperature of the record, °C;
//! * `rh_out`: the outdoor relative humidity of the record, %;
//! * `building_mean`: the mean training vote of the record's building, leaving a training row's
//!   own vote out (the training mean for a building without other training rows).
//!
//! Categorical, as a single extra an ordinal number in [0, 1]:
//! * `cooling_type`: the building's cooling type from the metadata table beside `DATA` (its
//!   name with `measurements` replaced by `metadata`, not gzipped, e.g. `rp884_metadata.csv`),
//!   joined on `building_id`: air conditioned 0, mixed mode 0.5, naturally ventilated 1;
//! * `season`: the record's season, cool (`winter`, `cool/dry`) 0 or warm (`summer`,
//!   `hot/wet`) 1.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use setpoint::comfort::baselines::{fit_predict, Baseline, BaselineConfig};
use setpoint::comfort::bayes_net::{features, BayesNet, BayesNetConfig, Provenance, TrainingData};
use setpoint::comfort::dataset::{split, Dataset};

mod common;

/// The columns the loader requires; a row is kept when all are present.
const KEPT: [&str; 8] = [
    "ta",
    "tr",
    "rh",
    "vel",
    "met",
    "clo",
    "thermal_sensation",
    "building_id",
];

/// The levels of `cooling_type`, in ordinal order.
const COOLING_TYPES: [&str; 3] = ["air conditioned", "mixed mode", "naturally ventilated"];

/// One extra input's value for every kept record, in the loader's order.
enum Column {
    /// A number; `None` where the record has none.
    Continuous(Vec<Option<f64>>),
    /// A level index below `levels`.
    Categorical { codes: Vec<usize>, levels: usize },
}

/// The measurement columns of the kept records that the extras are built from.
struct RawColumns {
    t_out: Vec<Option<f64>>,
    rh_out: Vec<Option<f64>>,
    season: Vec<String>,
}

/// The index of a named column of a CSV header.
fn column(headers: &csv::StringRecord, name: &str, path: &Path) -> usize {
    headers
        .iter()
        .position(|h| h.trim() == name)
        .unwrap_or_else(|| panic!("no column {name} in {}", path.display()))
}

/// Reads the columns the loader does not keep, for the rows it keeps, in its order.
fn read_raw_columns(path: &Path, dataset: &Dataset) -> RawColumns {
    let mut text = Vec::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(path).expect("data file"))
        .read_to_end(&mut text)
        .expect("gzipped data file");
    let mut reader = csv::Reader::from_reader(text.as_slice());
    let headers = reader.headers().expect("header row").clone();
    let col = |name: &str| column(&headers, name, path);
    let kept: Vec<usize> = KEPT.iter().map(|c| col(c)).collect();
    let (t_out_col, rh_out_col, season_col) = (col("t_out"), col("rh_out"), col("season"));
    let mut raw = RawColumns {
        t_out: Vec::new(),
        rh_out: Vec::new(),
        season: Vec::new(),
    };
    for record in reader.records() {
        let record = record.expect("CSV record");
        let field = |i: usize| record.get(i).unwrap_or("").trim();
        if kept.iter().all(|&i| !field(i).is_empty()) {
            raw.t_out.push(field(t_out_col).parse().ok());
            raw.rh_out.push(field(rh_out_col).parse().ok());
            raw.season.push(field(season_col).to_owned());
        }
    }
    assert_eq!(raw.t_out.len(), dataset.records.len(), "rows out of step");
    raw
}

/// The metadata table beside the measurement file: `rp884_measurements.csv.gz` →
/// `rp884_metadata.csv`.
fn metadata_path(data: &Path) -> PathBuf {
    let name = data.file_name().expect("data file name").to_string_lossy();
    let name = name.replace("measurements", "metadata");
    data.with_file_name(name.strip_suffix(".gz").unwrap_or(&name))
}

/// `building_id` → `cooling_type` from the metadata table.
fn read_cooling_types(path: &Path) -> HashMap<String, String> {
    let mut reader =
        csv::Reader::from_path(path).unwrap_or_else(|e| panic!("metadata {}: {e}", path.display()));
    let headers = reader.headers().expect("header row").clone();
    let col = |name: &str| column(&headers, name, path);
    let (id_col, cooling_col) = (col("building_id"), col("cooling_type"));
    reader
        .records()
        .map(|record| {
            let record = record.expect("CSV record");
            let field = |i: usize| record.get(i).unwrap_or("").trim().to_owned();
            (field(id_col), field(cooling_col))
        })
        .collect()
}

/// Builds one extra's column; `train` are the training rows (for `building_mean`).
fn extra_column(name: &str, data: &Path, dataset: &Dataset, raw: &RawColumns, train: &[usize]) -> Column {
    match name {
        "t_out" => Column::Continuous(raw.t_out.clone()),
        "rh_out" => Column::Continuous(raw.rh_out.clone()),
        "building_mean" => {
            let mut sums: HashMap<&str, (f64, usize)> = HashMap::new();
            for &i in train {
                let r = &dataset.records[i];
                let e = sums.entry(r.building_id.as_str()).or_default();
                e.0 += r.sensation;
                e.1 += 1;
            }
            let mut in_train = vec![false; dataset.records.len()];
            for &i in train {
                in_train[i] = true;
            }
            Column::Continuous(
                dataset
                    .records
                    .iter()
                    .zip(&in_train)
                    .map(|(r, &own)| {
                        let &(sum, count) = sums.get(r.building_id.as_str())?;
                        if own {
                            // Leave the row's own vote out, as a test row's is.
                            (count > 1).then(|| (sum - r.sensation) / (count - 1) as f64)
                        } else {
                            Some(sum / count as f64)
                        }
                    })
                    .collect(),
            )
        }
        "cooling_type" => {
            let path = metadata_path(data);
            let cooling = read_cooling_types(&path);
            let codes = dataset
                .records
                .iter()
                .map(|r| {
                    let value = cooling
                        .get(&r.building_id)
                        .unwrap_or_else(|| panic!("building {} not in {}", r.building_id, path.display()));
                    COOLING_TYPES
                        .iter()
                        .position(|c| c == value)
                        .unwrap_or_else(|| panic!("unknown cooling_type {value:?}"))
                })
                .collect();
            Column::Categorical {
                codes,
                levels: COOLING_TYPES.len(),
            }
        }
        "season" => Column::Categorical {
            codes: raw
                .season
                .iter()
                .map(|s| match s.as_str() {
                    "winter" | "cool/dry" => 0,
                    "summer" | "hot/wet" => 1,
                    other => panic!("unknown season {other:?}"),
                })
                .collect(),
            levels: 2,
        },
        other => panic!("unknown extra input {other}"),
    }
}

/// Folds the extras' columns into the one value per record an input carries (see the
/// module documentation); statistics come from the `train` rows only.
fn slot_values(columns: &[Column], train: &[usize], n: usize) -> Vec<f64> {
    let mut group = vec![0usize; n];
    let mut groups = 1;
    let mut continuous = None;
    for column in columns {
        match column {
            Column::Categorical { codes, levels } => {
                for (g, code) in group.iter_mut().zip(codes) {
                    *g += code * groups;
                }
                groups *= levels;
            }
            Column::Continuous(values) => {
                assert!(continuous.is_none(), "at most one continuous extra input");
                continuous = Some(values);
            }
        }
    }
    let Some(values) = continuous else {
        let top = (groups - 1).max(1) as f64;
        return group.iter().map(|&g| g as f64 / top).collect();
    };
    let known: Vec<f64> = train.iter().filter_map(|&i| values[i]).collect();
    let mean = known.iter().sum::<f64>() / known.len() as f64;
    let (min, max) = known
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if groups == 1 {
        return values.iter().map(|v| v.unwrap_or(mean)).collect();
    }
    let spacing = 2.0 * (max - min);
    values
        .iter()
        .zip(&group)
        .map(|(v, &g)| v.unwrap_or(mean).clamp(min, max) + spacing * g as f64)
        .collect()
}

fn mse(predicted: impl Iterator<Item = f64>, targets: &[f64]) -> f64 {
    predicted.zip(targets).map(|(p, y)| (p - y).powi(2)).sum::<f64>() / targets.len() as f64
}

fn main() {
    if std::env::args().len() < 6 {
        eprintln!(
            "usage: comfort_extra_input DATA random|building SEED K EXTRA[,EXTRA…|+W*EXTRA…] [baselines]"
        );
        std::process::exit(2);
    }
    let (args, dataset, kind, seed, k) = common::leading_args();
    let path = Path::new(&args[1]);
    let extras = args[5].as_str();
    let with_baselines = args.get(6).is_some_and(|a| a == "baselines");

    let raw = read_raw_columns(path, &dataset);
    let indices = split(&dataset.records, kind, seed);
    let n = dataset.records.len();
    let column = |name: &str| extra_column(name.trim(), path, &dataset, &raw, &indices.train);
    let slot = |spec: &str| -> Vec<f64> {
        if spec.contains('+') {
            let mut sum = vec![0.0; n];
            for term in spec.split('+') {
                let (weight, name) = match term.split_once('*') {
                    Some((w, name)) => (w.trim().parse::<f64>().expect("weight"), name),
                    None => (1.0, term),
                };
                let values = slot_values(&[column(name)], &indices.train, n);
                for (s, v) in sum.iter_mut().zip(values) {
                    *s += weight * v;
                }
            }
            sum
        } else {
            let columns: Vec<Column> = spec.split(',').map(column).collect();
            slot_values(&columns, &indices.train, n)
        }
    };
    let specs: Vec<&str> = extras.split('|').map(str::trim).collect();
    let six = BayesNetConfig::default().input_names();
    let slots: Vec<Vec<f64>> = specs.iter().map(|spec| slot(spec)).collect();

    let pick = |idx: &[usize]| -> (Vec<Vec<f64>>, Vec<f64>) {
        idx.iter()
            .map(|&i| {
                let mut row = features(&dataset.records[i].inputs, &six);
                row.extend(slots.iter().map(|slot| slot[i]));
                (row, dataset.records[i].sensation)
            })
            .unzip()
    };
    let (xr, yr) = pick(&indices.train);
    let (xt, yt) = pick(&indices.test);
    let config = BayesNetConfig {
        committee_size: k,
        extra_inputs: specs.iter().map(|spec| spec.to_string()).collect(),
        seed: 0,
        // The unconstrained network the documented figures were measured with.
        ..BayesNetConfig::paper()
    };
    let data = TrainingData::new(&xr, &yr);
    let net = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
    println!(
        "{} split, six inputs + {extras}, committee of {k}: test MSE {:.4}, train MSE {:.4}, {:.1} s",
        args[2],
        mse(xt.iter().map(|x| net.predict_row(x)), &yt),
        net.training.train_mse,
        net.training.duration_s
    );
    if with_baselines {
        let config = BaselineConfig {
            seed,
            ..BaselineConfig::default()
        };
        for method in Baseline::ALL {
            let started = std::time::Instant::now();
            let predicted = fit_predict(method, &config, &xr, &yr, &xt).unwrap();
            println!(
                "{} split, six inputs + {extras}, {}: test MSE {:.4}, {:.1} s",
                args[2],
                method.name(),
                mse(predicted.into_iter(), &yt),
                started.elapsed().as_secs_f64()
            );
        }
    }
}
