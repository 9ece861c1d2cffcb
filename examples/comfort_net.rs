//! Trains only the comfort network on one split and prints its test MSE: a fast harness for
//! network variants (the full comparison with the baselines is `setpoint comfort evaluate`).
//!
//! `cargo run --release --example comfort_net -- DATA random|building SEED K H1xH2 [pmv]`

use setpoint::comfort::bayes_net::{features, BayesNet, BayesNetConfig, Provenance, TrainingData};
use setpoint::comfort::dataset::split;

mod common;

fn main() {
    let (args, dataset, kind, seed, k) = common::leading_args();
    let hidden: Vec<usize> = args[5].split('x').map(|s| s.parse().unwrap()).collect();
    let pmv_input = args.get(6).is_some_and(|a| a == "pmv");
    let indices = split(&dataset.records, kind, seed);
    let names = BayesNetConfig {
        pmv_input,
        ..Default::default()
    }
    .input_names();
    let pick = |idx: &[usize]| -> (Vec<Vec<f64>>, Vec<f64>) {
        idx.iter()
            .map(|&i| {
                (
                    features(&dataset.records[i].inputs, &names),
                    dataset.records[i].sensation,
                )
            })
            .unzip()
    };
    let (xr, yr) = pick(&indices.train);
    let (xt, yt) = pick(&indices.test);
    let config = BayesNetConfig {
        hidden_sizes: hidden,
        pmv_input,
        seed: 0,
        committee_size: k,
        // The unconstrained network the documented figures were measured with.
        ..BayesNetConfig::paper()
    };
    let data = TrainingData::new(&xr, &yr);
    let net = BayesNet::train(&config, &data, Provenance::default(), &mut |_| {}).unwrap();
    let mse = |p: &dyn Fn(&[f64]) -> f64| {
        xt.iter().zip(&yt).map(|(x, y)| (p(x) - y).powi(2)).sum::<f64>() / yt.len() as f64
    };
    let each: Vec<Vec<f64>> = xt.iter().map(|x| net.member_predictions(x)).collect();
    for (i, member) in net.members.iter().enumerate() {
        let m = each.iter().zip(&yt).map(|(p, y)| (p[i] - y).powi(2)).sum::<f64>() / yt.len() as f64;
        let c = each
            .iter()
            .zip(&yt)
            .map(|(p, y)| (p[..=i].iter().sum::<f64>() / (i + 1) as f64 - y).powi(2))
            .sum::<f64>()
            / yt.len() as f64;
        println!(
            "member {i}: test {m:.4} gamma {:.1}/{} iters {} {:.1}s | committee of {}: {c:.4}",
            member.training.gamma,
            member.training.n_weights,
            member.training.iterations,
            member.training.duration_s,
            i + 1
        );
    }
    println!(
        "committee test {:.4} train {:.4}; training {:.1}s",
        mse(&|x| net.predict_row(x)),
        net.training.train_mse,
        net.training.duration_s
    );
}
