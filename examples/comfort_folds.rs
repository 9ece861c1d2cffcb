//! Measurement harness: K-fold cross-validation of linear regression with and without the
//! physical signs, and of one network variant, on the same folds as `setpoint comfort evaluate
//! --folds K`: what the monotonicity costs on buildings the model never saw.
//!
//! `cargo run --release --example comfort_folds -- DATA random|building SEED K [H1xH2|- [pmv] [free] [skip] [additive=IN,IN] [gpr]]`
//!
//! Without a network shape (`-`) only the two linear models run; `gpr` adds the Gaussian process
//! of `comfort evaluate` on the same folds, and `FOLD=k` runs fold k alone and prints its held-out
//! buildings one by one.

use nalgebra::{DMatrix, DVector};
use setpoint::comfort::baselines::{fit_predict, Baseline, BaselineConfig};
use setpoint::comfort::bayes_net::{
    features, input_direction, BayesNet, BayesNetConfig, Provenance, TrainingData,
};
use setpoint::comfort::dataset::folds;

mod common;

/// Least squares with an intercept, each coefficient of a signed input held to its sign: every
/// subset of the signed coefficients is tried pinned at zero, and the best fit that has every
/// free coefficient of the right sign wins (six inputs: 64 solves).
fn signed_least_squares(x: &[Vec<f64>], y: &[f64], signs: &[i8], constrained: bool) -> Vec<f64> {
    let d = x[0].len();
    let signed: Vec<usize> = (0..d).filter(|&j| constrained && signs[j] != 0).collect();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for mask in 0u32..(1 << signed.len()) {
        let pinned: Vec<usize> = signed
            .iter()
            .enumerate()
            .filter(|(b, _)| mask & (1 << b) != 0)
            .map(|(_, &j)| j)
            .collect();
        let kept: Vec<usize> = (0..d).filter(|j| !pinned.contains(j)).collect();
        let a = DMatrix::from_fn(x.len(), kept.len() + 1, |i, c| {
            if c == 0 {
                1.0
            } else {
                x[i][kept[c - 1]]
            }
        });
        let b = DVector::from_column_slice(y);
        let Some(cholesky) = (a.transpose() * &a).cholesky() else {
            continue;
        };
        let solution = cholesky.solve(&(a.transpose() * &b));
        let mut coef = vec![0.0; d + 1];
        coef[0] = solution[0];
        for (c, &j) in kept.iter().enumerate() {
            coef[j + 1] = solution[c + 1];
        }
        if signed.iter().any(|&j| coef[j + 1] * f64::from(signs[j]) < 0.0) {
            continue;
        }
        let sse: f64 = x
            .iter()
            .zip(y)
            .map(|(row, t)| (linear(&coef, row) - t).powi(2))
            .sum();
        if best.as_ref().is_none_or(|(s, _)| sse < *s) {
            best = Some((sse, coef));
        }
    }
    best.expect("a feasible fit: all signed coefficients at zero").1
}

fn linear(coef: &[f64], x: &[f64]) -> f64 {
    coef[0] + x.iter().zip(&coef[1..]).map(|(v, c)| v * c).sum::<f64>()
}

fn main() {
    let (args, dataset, kind, seed, k) = common::leading_args();
    let hidden: Option<Vec<usize>> = args
        .get(5)
        .filter(|s| *s != "-")
        .map(|s| s.split('x').map(|s| s.parse().unwrap()).collect());
    let pmv_input = args.iter().skip(6).any(|a| a == "pmv");
    let free = args.iter().skip(6).any(|a| a == "free");
    let linear_skip = args.iter().skip(6).any(|a| a == "skip");
    let additive_inputs: Vec<String> = args
        .iter()
        .skip(6)
        .find_map(|a| a.strip_prefix("additive="))
        .map(|list| list.split(',').map(str::to_owned).collect())
        .unwrap_or_default();
    let gpr = args.iter().skip(6).any(|a| a == "gpr");
    let names = BayesNetConfig {
        pmv_input,
        ..Default::default()
    }
    .input_names();
    let signs: Vec<i8> = names.iter().map(|n| input_direction(n)).collect();
    let row = |i: usize| features(&dataset.records[i].inputs, &names);
    let (mut sse_free, mut sse_signed, mut sse_net, mut sse_gp, mut n) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let only: Option<usize> = std::env::var("FOLD").ok().and_then(|f| f.parse().ok());
    for (f, split) in folds(&dataset.records, kind, k, seed)
        .expect("folds")
        .iter()
        .enumerate()
    {
        if only.is_some_and(|o| o != f) {
            continue;
        }
        let xr: Vec<Vec<f64>> = split.train.iter().map(|&i| row(i)).collect();
        let yr: Vec<f64> = split
            .train
            .iter()
            .map(|&i| dataset.records[i].sensation)
            .collect();
        let xt: Vec<Vec<f64>> = split.test.iter().map(|&i| row(i)).collect();
        let yt: Vec<f64> = split.test.iter().map(|&i| dataset.records[i].sensation).collect();
        let sse =
            |p: &dyn Fn(&[f64]) -> f64| xt.iter().zip(&yt).map(|(x, y)| (p(x) - y).powi(2)).sum::<f64>();
        let c_free = signed_least_squares(&xr, &yr, &signs, false);
        let c_signed = signed_least_squares(&xr, &yr, &signs, true);
        let (a, b) = (sse(&|x| linear(&c_free, x)), sse(&|x| linear(&c_signed, x)));
        sse_free += a;
        sse_signed += b;
        n += yt.len();
        let fmt = |c: &[f64]| c.iter().map(|v| format!("{v:+.4}")).collect::<Vec<_>>().join(" ");
        println!("fold {f}: linear {:.4} [{}]", a / yt.len() as f64, fmt(&c_free));
        println!("fold {f}: signed {:.4} [{}]", b / yt.len() as f64, fmt(&c_signed));
        let gp: Option<Vec<f64>> = gpr.then(|| {
            let config = BaselineConfig {
                seed,
                ..BaselineConfig::default()
            };
            fit_predict(Baseline::Gpr, &config, &xr, &yr, &xt).expect("the Gaussian process")
        });
        if let Some(gp) = &gp {
            let c: f64 = gp.iter().zip(&yt).map(|(p, y)| (p - y).powi(2)).sum();
            sse_gp += c;
            println!("fold {f}: gpr {:.4}", c / yt.len() as f64);
        }
        let net = hidden.as_ref().map(|hidden| {
            let config = BayesNetConfig {
                hidden_sizes: hidden.clone(),
                pmv_input,
                monotone: !free,
                linear_skip,
                additive_inputs: additive_inputs.clone(),
                seed,
                ..BayesNetConfig::default()
            };
            let net = BayesNet::train(
                &config,
                &TrainingData::new(&xr, &yr),
                Provenance::default(),
                &mut |_| {},
            )
            .unwrap();
            let c = sse(&|x| net.predict_row(x));
            sse_net += c;
            println!(
                "fold {f}: network {:.4} (train {:.4}, {:.0} s)",
                c / yt.len() as f64,
                net.training.train_mse,
                net.training.duration_s
            );
            net
        });
        if only.is_some() {
            // Per held-out building: rows, mean vote, and each model's MSE and mean prediction.
            let mut by: std::collections::BTreeMap<&str, Vec<usize>> = Default::default();
            for (t, &i) in split.test.iter().enumerate() {
                by.entry(dataset.records[i].building_id.as_str())
                    .or_default()
                    .push(t);
            }
            for (b, rows) in by {
                let n_rows = rows.len() as f64;
                let mean = |v: &dyn Fn(usize) -> f64| rows.iter().map(|&t| v(t)).sum::<f64>() / n_rows;
                let score = |name: &str, p: &dyn Fn(usize) -> f64| {
                    format!(
                        "{name} {:.3} ({:+.2})",
                        mean(&|t| (p(t) - yt[t]).powi(2)),
                        mean(p)
                    )
                };
                let mut models = vec![score("signed", &|t| linear(&c_signed, &xt[t]))];
                if let Some(gp) = &gp {
                    models.push(score("gpr", &|t| gp[t]));
                }
                if let Some(net) = &net {
                    models.push(score("network", &|t| net.predict_row(&xt[t])));
                }
                let inputs: Vec<String> = (0..names.len())
                    .map(|j| format!("{:.2}", mean(&|t| xt[t][j])))
                    .collect();
                println!(
                    "  building {b}: n {} vote {:+.2} | {} | inputs {}",
                    rows.len(),
                    mean(&|t| yt[t]),
                    models.join(" "),
                    inputs.join(" ")
                );
            }
        }
    }
    let n = n as f64;
    println!("pooled: linear {:.4} signed {:.4}", sse_free / n, sse_signed / n);
    if hidden.is_some() {
        println!("pooled: network {:.4}", sse_net / n);
    }
    if gpr {
        println!("pooled: gpr {:.4}", sse_gp / n);
    }
}
