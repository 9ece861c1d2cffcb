//! Measurement harness: the comfort network with one input beyond the six, to see what the six
//! inputs miss. The extra column travels in the seventh input slot (the one `--pmv-input` uses),
//! so a network trained here is for measurement only and is not saved.
//!
//! `cargo run --release --example comfort_extra_input -- DATA random|building SEED K t_out|building_mean [baselines]`
//!
//! With `baselines`, the baselines of `setpoint comfort evaluate` are fitted on the same seven
//! inputs and scored on the same rows.
//!
//! `t_out`: the outdoor air temperature of the record (missing values take the training mean);
//! `building_mean`: the mean training vote of the record's building (the training mean for a
//! building without training rows).

use std::collections::HashMap;
use std::io::Read;

use setpoint::comfort::baselines::{fit_predict, Baseline, BaselineConfig};
use setpoint::comfort::bayes_net::{features, BayesNet, BayesNetConfig, Provenance, TrainingData};
use setpoint::comfort::dataset::{load, split, SplitKind};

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

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = std::path::Path::new(&args[1]);
    let dataset = load(path).expect("data");
    let kind = if args[2] == "building" {
        SplitKind::Building
    } else {
        SplitKind::Random
    };
    let seed: u64 = args[3].parse().unwrap();
    let k: usize = args[4].parse().unwrap();
    let extra = args[5].as_str();

    // The outdoor temperature of each kept record, in the loader's order.
    let mut text = Vec::new();
    flate2::read::MultiGzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_end(&mut text)
        .unwrap();
    let mut reader = csv::Reader::from_reader(text.as_slice());
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h.trim() == name).unwrap();
    let kept: Vec<usize> = KEPT.iter().map(|c| col(c)).collect();
    let t_out_col = col("t_out");
    let mut t_out = Vec::new();
    for record in reader.records() {
        let record = record.unwrap();
        if kept
            .iter()
            .all(|&i| !record.get(i).unwrap_or("").trim().is_empty())
        {
            t_out.push(record.get(t_out_col).unwrap_or("").trim().parse::<f64>().ok());
        }
    }
    assert_eq!(t_out.len(), dataset.records.len());

    let indices = split(&dataset.records, kind, seed);
    let train_mean = |f: &dyn Fn(usize) -> Option<f64>| {
        let v: Vec<f64> = indices.train.iter().filter_map(|&i| f(i)).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let extra_value: Vec<f64> = match extra {
        "t_out" => {
            let mean = train_mean(&|i| t_out[i]);
            t_out.iter().map(|t| t.unwrap_or(mean)).collect()
        }
        "building_mean" => {
            let mut sums: HashMap<&str, (f64, usize)> = HashMap::new();
            for &i in &indices.train {
                let r = &dataset.records[i];
                let e = sums.entry(r.building_id.as_str()).or_default();
                e.0 += r.sensation;
                e.1 += 1;
            }
            let mean = train_mean(&|i| Some(dataset.records[i].sensation));
            dataset
                .records
                .iter()
                .map(|r| {
                    sums.get(r.building_id.as_str())
                        .map_or(mean, |(s, n)| s / *n as f64)
                })
                .collect()
        }
        other => panic!("unknown extra input {other}"),
    };
    let pick = |idx: &[usize]| -> (Vec<Vec<f64>>, Vec<f64>) {
        idx.iter()
            .map(|&i| {
                let mut row = features(&dataset.records[i].inputs, false);
                row.push(extra_value[i]);
                (row, dataset.records[i].sensation)
            })
            .unzip()
    };
    let (xr, yr) = pick(&indices.train);
    let (xt, yt) = pick(&indices.test);
    let config = BayesNetConfig {
        pmv_input: true,
        committee_size: k,
        seed: 0,
        ..Default::default()
    };
    let data = TrainingData {
        rows: &xr,
        targets: &yr,
        monitor: None,
    };
    let net = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
    let mse = xt
        .iter()
        .zip(&yt)
        .map(|(x, y)| (net.predict_row(x) - y).powi(2))
        .sum::<f64>()
        / yt.len() as f64;
    println!(
        "{} split, six inputs + {extra}, committee of {k}: test MSE {mse:.4}, train MSE {:.4}, {:.1} s",
        args[2], net.training.train_mse, net.training.duration_s
    );
    if args.get(6).is_some_and(|a| a == "baselines") {
        let config = BaselineConfig {
            seed,
            ..BaselineConfig::default()
        };
        for method in Baseline::ALL {
            let started = std::time::Instant::now();
            let predicted = fit_predict(method, &config, &xr, &yr, &xt).unwrap();
            let mse = predicted
                .iter()
                .zip(&yt)
                .map(|(p, y)| (p - y).powi(2))
                .sum::<f64>()
                / yt.len() as f64;
            println!(
                "{} split, six inputs + {extra}, {}: test MSE {mse:.4}, {:.1} s",
                args[2],
                method.name(),
                started.elapsed().as_secs_f64()
            );
        }
    }
}
