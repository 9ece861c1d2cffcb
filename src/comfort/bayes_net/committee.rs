//! The committee: [`BayesNet`], several networks trained from their own initial weights on the
//! same standardized rows (MacKay 1992), whose prediction is the mean of theirs. Training checks
//! the configuration and the rows, trains the members in parallel and sums up their reports.

use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::config::BayesNetConfig;
use super::file::{Provenance, FORMAT_VERSION};
use super::inputs::{
    column_stats, feature, features, input_direction, standardize, standardize_row, ExtraInput,
    KNOWN_EXTRA_INPUTS,
};
use super::network::{n_weights, Activation, Network, Parametrization};
use super::support::{Support, SupportCheck};
use super::training::{train_member, CurvePoint, StopReason, TrainingReport};
use super::BayesNetError;
use crate::comfort::{ComfortInputs, ComfortModel};

/// A trained network, as the model file stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BayesNet {
    /// Model file format version, [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Input names in order: the six of [`BASE_INPUT_NAMES`], then optionally `pmv`.
    pub input_names: Vec<String>,
    /// Means used to standardize each input.
    pub input_means: Vec<f64>,
    /// Standard deviations used to standardize each input.
    pub input_stds: Vec<f64>,
    /// Layer sizes from the inputs to the single output.
    pub layer_sizes: Vec<usize>,
    /// Transfer function of the hidden layers.
    pub activation: Activation,
    /// The committee's networks, in seed order; the prediction is the mean of their outputs.
    pub members: Vec<Member>,
    /// The configuration the network was trained with.
    pub config: BayesNetConfig,
    /// The committee's training: γ, α and β are the members' means, `train_mse` is the
    /// committee's, `iterations` the most any member ran, `duration_s` the whole training's
    /// wall-clock time and `curve` the first member's curve.
    pub training: TrainingReport,
    /// Provenance: the data the network learnt from.
    pub provenance: Provenance,
    /// Scores measured when the file was written, by name (for example `train_mse`).
    #[serde(default)]
    pub metrics: std::collections::BTreeMap<String, f64>,
    /// Where the training rows have samples; absent in files written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub support: Option<Support>,
}

/// One network of the committee.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Member {
    /// Seed of this network's initial weights.
    pub seed: u64,
    /// All weights: per layer, the weight matrix row by row (one row per unit), then the biases.
    pub weights: Vec<f64>,
    /// This network's training run.
    pub training: TrainingReport,
}

/// Rows to train on and, optionally, rows to watch (never to steer) during training.
pub struct TrainingData<'a> {
    /// Feature rows in the order of the configuration's input names.
    pub rows: &'a [Vec<f64>],
    /// Targets (voted sensations).
    pub targets: &'a [f64],
    /// Optional monitoring rows and targets, scored after every iteration for the curve.
    pub monitor: Option<(&'a [Vec<f64>], &'a [f64])>,
}

impl<'a> TrainingData<'a> {
    /// Rows and targets to train on, with none to watch.
    pub fn new(rows: &'a [Vec<f64>], targets: &'a [f64]) -> TrainingData<'a> {
        TrainingData {
            rows,
            targets,
            monitor: None,
        }
    }
}

impl BayesNet {
    /// Trains a network. `on_iteration` sees every curve point as it is made (for a progress bar).
    pub fn train(
        config: &BayesNetConfig,
        data: &TrainingData,
        provenance: Provenance,
        on_iteration: &mut dyn FnMut(&CurvePoint),
    ) -> Result<BayesNet, BayesNetError> {
        let started = Instant::now();
        let input_names = config.input_names();
        let d = input_names.len();
        if config.hidden_sizes.is_empty() || config.hidden_sizes.contains(&0) {
            return Err(BayesNetError::InvalidConfig(format!(
                "hidden_sizes must be non-empty and positive, got {:?}",
                config.hidden_sizes
            )));
        }
        let additive = additive_indices(config, &input_names).map_err(BayesNetError::InvalidConfig)?;
        if !(config.mu_decrease > 0.0 && config.mu_decrease < 1.0 && config.mu_increase > 1.0) {
            return Err(BayesNetError::InvalidConfig(
                "mu_decrease must lie in (0, 1) and mu_increase above 1".to_owned(),
            ));
        }
        let n = data.targets.len();
        if data.rows.len() != n {
            return Err(BayesNetError::InvalidData(format!(
                "{} rows but {n} targets",
                data.rows.len()
            )));
        }
        let layer_sizes = config.layer_sizes(d);
        let nw = n_weights(&layer_sizes, config.linear_skip);
        if n <= nw {
            return Err(BayesNetError::InvalidData(format!(
                "{n} training rows are too few for {nw} weights"
            )));
        }
        for (i, row) in data.rows.iter().enumerate() {
            if row.len() != d || row.iter().any(|v| !v.is_finite()) || !data.targets[i].is_finite() {
                return Err(BayesNetError::InvalidData(format!(
                    "row {i} does not have {d} finite inputs and a finite target"
                )));
            }
        }

        let flat: Vec<f64> = data.rows.iter().flatten().copied().collect();
        let (input_means, input_stds) = column_stats(&flat, d);
        let x = standardize(data.rows, &input_means, &input_stds);
        let support = Support::fit(data.rows, &x, d, config.seed);
        let y = data.targets;
        let monitor = data
            .monitor
            .map(|(rows, targets)| (standardize(rows, &input_means, &input_stds), targets));

        if config.committee_size == 0 {
            return Err(BayesNetError::InvalidConfig(
                "committee_size must be at least 1".to_owned(),
            ));
        }
        let net = Network {
            layer_sizes: &layer_sizes,
            activation: config.activation,
            linear_skip: config.linear_skip,
        };
        let parametrization = parametrization(config, &additive, &input_names, &layer_sizes);
        let monitor = monitor
            .as_ref()
            .map(|(rows, targets)| (rows.as_slice(), *targets));
        // The members train in parallel; the first one's curve points reach `on_iteration` live
        // through a channel, since the callback cannot leave this thread.
        let (sender, receiver) = std::sync::mpsc::channel::<CurvePoint>();
        let members: Vec<Member> = std::thread::scope(|scope| {
            let (net, x, parametrization) = (&net, &x, &parametrization);
            let worker = scope.spawn(move || {
                (0..config.committee_size)
                    .into_par_iter()
                    .map(|i| {
                        let seed = config.seed.wrapping_add(i as u64);
                        let sender = (i == 0).then(|| sender.clone());
                        let mut report = |point: &CurvePoint| {
                            if let Some(sender) = &sender {
                                let _ = sender.send(*point);
                            }
                        };
                        let watched = if i == 0 { monitor } else { None };
                        train_member(net, parametrization, config, seed, x, y, watched, &mut report)
                    })
                    .collect()
            });
            for point in receiver {
                on_iteration(&point);
            }
            worker.join().expect("a committee member's training panicked")
        });
        let committee_sse = sum_squared_errors_committee(&net, &members, &x, y);
        let k = members.len() as f64;
        let mean = |f: fn(&TrainingReport) -> f64| members.iter().map(|m| f(&m.training)).sum::<f64>() / k;
        let stop_reason = members
            .iter()
            .map(|m| m.training.stop_reason)
            .find(|reason| *reason != StopReason::Converged)
            .unwrap_or(StopReason::Converged);
        let training = TrainingReport {
            n_train: n,
            n_weights: nw,
            gamma: mean(|t| t.gamma),
            alpha: mean(|t| t.alpha),
            beta: mean(|t| t.beta),
            train_mse: committee_sse / n as f64,
            iterations: members.iter().map(|m| m.training.iterations).max().unwrap_or(0),
            stop_reason,
            duration_s: started.elapsed().as_secs_f64(),
            curve: members[0].training.curve.clone(),
        };
        let mut metrics = std::collections::BTreeMap::new();
        metrics.insert("train_mse".to_owned(), training.train_mse);
        Ok(BayesNet {
            format_version: FORMAT_VERSION,
            input_names,
            input_means,
            input_stds,
            layer_sizes,
            activation: config.activation,
            members,
            config: config.clone(),
            training,
            provenance,
            metrics,
            support: Some(support),
        })
    }

    /// Where the observation lies with respect to the training support; `None` for a file
    /// that does not record its support.
    pub fn support_check(&self, inputs: &ComfortInputs) -> Option<SupportCheck> {
        let support = self.support.as_ref()?;
        let row = features(inputs, &self.input_names);
        Some(support.check(&row, &self.input_names, &self.input_means, &self.input_stds))
    }

    /// Prediction for one feature row in the order of `input_names` (not standardized).
    pub fn predict_row(&self, row: &[f64]) -> f64 {
        self.member_outputs(row).sum::<f64>() / self.members.len() as f64
    }

    /// Each member's prediction for one feature row (the committee's spread).
    pub fn member_predictions(&self, row: &[f64]) -> Vec<f64> {
        self.member_outputs(row).collect()
    }

    /// The members' outputs for one feature row (not standardized), in member order.
    fn member_outputs(&self, row: &[f64]) -> impl Iterator<Item = f64> + '_ {
        let standardized: Vec<f64> = standardize_row(row, &self.input_means, &self.input_stds).collect();
        let net = self.network();
        let mut scratch = net.scratch();
        self.members
            .iter()
            .map(move |member| net.forward(&member.weights, &standardized, &mut scratch))
    }

    /// How the weights' signs are held (free, or those of a monotone network), or what is wrong
    /// with the additive inputs of the configuration.
    pub(super) fn parametrization(&self) -> Result<Parametrization, String> {
        let additive = additive_indices(&self.config, &self.input_names)?;
        Ok(parametrization(
            &self.config,
            &additive,
            &self.input_names,
            &self.layer_sizes,
        ))
    }

    /// The direction the prediction is held to along each input (+1 non-decreasing,
    /// −1 non-increasing, 0 none), in the order of `input_names`; all 0 for an unconstrained
    /// network.
    pub fn directions(&self) -> Vec<i8> {
        self.input_names
            .iter()
            .map(|name| {
                if self.config.monotone {
                    input_direction(name)
                } else {
                    0
                }
            })
            .collect()
    }

    /// The members' shared structure.
    fn network(&self) -> Network<'_> {
        Network {
            layer_sizes: &self.layer_sizes,
            activation: self.activation,
            linear_skip: self.config.linear_skip,
        }
    }

    /// Whether the network takes the named input (for example [`T_OUT_INPUT_NAME`]).
    pub fn takes_input(&self, name: &str) -> bool {
        self.input_names.iter().any(|input| input == name)
    }

    /// The first of [`KNOWN_EXTRA_INPUTS`] that the network takes and the observation lacks.
    pub fn missing_input(&self, inputs: &ComfortInputs) -> Option<&'static ExtraInput> {
        KNOWN_EXTRA_INPUTS
            .iter()
            .find(|input| self.takes_input(input.name) && feature(inputs, input.name).is_nan())
    }
}

/// The parametrization of a network with this configuration, additive inputs (their indices,
/// from [`additive_indices`]), inputs and layer sizes.
fn parametrization(
    config: &BayesNetConfig,
    additive: &[usize],
    input_names: &[String],
    layer_sizes: &[usize],
) -> Parametrization {
    if config.monotone {
        let directions: Vec<i8> = input_names.iter().map(|name| input_direction(name)).collect();
        Parametrization::monotone(layer_sizes, config.linear_skip, additive, &directions)
    } else {
        Parametrization::free(layer_sizes, config.linear_skip, additive)
    }
}

/// The indices of the additive inputs among `input_names`, or what is wrong: a name the
/// network does not take, or more than one hidden layer.
fn additive_indices(config: &BayesNetConfig, input_names: &[String]) -> Result<Vec<usize>, String> {
    if !config.additive_inputs.is_empty() && config.hidden_sizes.len() != 1 {
        return Err(format!(
            "an additive network (additive_inputs {:?}) has one hidden layer, not hidden_sizes {:?}",
            config.additive_inputs, config.hidden_sizes
        ));
    }
    config
        .additive_inputs
        .iter()
        .map(|name| {
            input_names.iter().position(|n| n == name).ok_or_else(|| {
                format!(
                    "additive input {name:?} is not an input of the network (inputs: {})",
                    input_names.join(", ")
                )
            })
        })
        .collect()
}

/// Sum of squared errors of the committee's mean prediction on standardized rows.
fn sum_squared_errors_committee(net: &Network, members: &[Member], x: &[f64], y: &[f64]) -> f64 {
    let d = net.n_inputs();
    let mut scratch = net.scratch();
    x.chunks(d)
        .zip(y)
        .map(|(row, target)| {
            let mean = members
                .iter()
                .map(|m| net.forward(&m.weights, row, &mut scratch))
                .sum::<f64>()
                / members.len() as f64;
            (mean - target).powi(2)
        })
        .sum()
}

impl ComfortModel for BayesNet {
    fn name(&self) -> &str {
        "bayesian_net"
    }

    fn sensation(&self, inputs: &ComfortInputs) -> f64 {
        self.predict_row(&features(inputs, &self.input_names))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::bayes_net::testing::{
        office, office_indoors, save_and_load, small_config, toy_data, train_on,
    };
    use crate::comfort::bayes_net::{PMV_INPUT_NAME, T_OUT_INPUT_NAME};

    #[test]
    fn training_is_deterministic_for_a_seed() {
        let (rows, targets) = toy_data(300, 2);
        let config = BayesNetConfig {
            max_iterations: 10,
            committee_size: 3,
            ..small_config()
        };
        let a = train_on(&config, &rows, &targets);
        let b = train_on(&config, &rows, &targets);
        let weights =
            |net: &BayesNet| -> Vec<Vec<f64>> { net.members.iter().map(|m| m.weights.clone()).collect() };
        // Everything but the wall-clock durations is reproduced.
        assert_eq!(weights(&a), weights(&b));
        assert_eq!(a.training.curve, b.training.curve);
        let other = train_on(&BayesNetConfig { seed: 1, ..config }, &rows, &targets);
        assert_ne!(a.members[0].weights, other.members[0].weights);
        // Member i starts from seed + i, so seed 1's first member is seed 0's second.
        assert_eq!(a.members[1].weights, other.members[0].weights);
    }

    #[test]
    fn committee_predicts_the_mean_of_its_members() {
        let (rows, targets) = toy_data(300, 4);
        let data = TrainingData {
            rows: &rows,
            targets: &targets,
            monitor: Some((&rows[..50], &targets[..50])),
        };
        let config = BayesNetConfig {
            max_iterations: 8,
            committee_size: 3,
            ..small_config()
        };
        let mut points = 0;
        let committee = BayesNet::train(&config, &data, Provenance::default(), &mut |_| points += 1).unwrap();
        assert_eq!(committee.members.len(), 3);
        assert_eq!(points, committee.members[0].training.curve.len());
        assert!(committee.training.curve.iter().all(|p| p.monitor_mse.is_some()));
        let single = BayesNet::train(
            &BayesNetConfig {
                committee_size: 1,
                ..config.clone()
            },
            &data,
            Provenance::default(),
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(single.members[0].weights, committee.members[0].weights);
        let row = &rows[7];
        let each = committee.member_predictions(row);
        let mean = each.iter().sum::<f64>() / 3.0;
        assert!((committee.predict_row(row) - mean).abs() < 1e-12);
        assert!(each[0] != each[1]);
        let mse = rows
            .iter()
            .zip(&targets)
            .map(|(r, y)| (committee.predict_row(r) - y).powi(2))
            .sum::<f64>()
            / rows.len() as f64;
        assert!((committee.training.train_mse - mse).abs() < 1e-9);
    }

    #[test]
    fn a_monotone_network_keeps_its_directions_and_a_file_that_breaks_them_is_refused() {
        // Targets that fall with the humidity (input 2) and rise with the air speed (input 3),
        // against both inputs' directions; the outdoor temperature (input 6) is free.
        let (mut rows, _) = toy_data(400, 6);
        let (outdoor_column, _) = toy_data(400, 7);
        for (row, extra) in rows.iter_mut().zip(&outdoor_column) {
            row.push(extra[0]);
        }
        let targets: Vec<f64> = rows.iter().map(|r| r[0] - r[2] + r[3] - 0.5 * r[6]).collect();
        for linear_skip in [false, true] {
            let config = |monotone| BayesNetConfig {
                max_iterations: 30,
                monotone,
                linear_skip,
                extra_inputs: vec![T_OUT_INPUT_NAME.to_owned()],
                ..small_config()
            };
            let monotone = train_on(&config(true), &rows, &targets);
            let free = train_on(&config(false), &rows, &targets);
            assert_eq!(monotone.directions(), [1, 1, 1, -1, 1, 1, 0]);
            assert_eq!(free.directions(), [0; 7]);
            let sweep = |net: &BayesNet, input: usize| -> Vec<f64> {
                (0..=40)
                    .map(|i| {
                        let mut row = vec![0.2, -0.1, 0.0, 0.0, 0.3, -0.4, 0.5];
                        row[input] = -3.0 + 0.15 * f64::from(i);
                        net.predict_row(&row)
                    })
                    .collect()
            };
            let rises = |values: &[f64]| values.windows(2).all(|w| w[1] >= w[0] - 1e-12);
            let falls = |values: &[f64]| values.windows(2).all(|w| w[1] <= w[0] + 1e-12);
            assert!(
                rises(&sweep(&monotone, 2)) && falls(&sweep(&monotone, 3)),
                "skip {linear_skip}"
            );
            assert!(
                falls(&sweep(&free, 2)) && rises(&sweep(&free, 3)),
                "the free one follows the data (skip {linear_skip})"
            );
            // Left free, the outdoor temperature's effect follows the data (falling).
            let outdoor = sweep(&monotone, 6);
            assert!(outdoor[40] < outdoor[0] - 0.5, "{outdoor:?}");
            assert!(monotone.training.train_mse > free.training.train_mse);
            let loaded = save_and_load(&monotone);
            assert_eq!(loaded, monotone);

            // The first weight from the air temperature (held ≥ 0) made negative, and with the
            // skip the air speed's skip weight (input 3 of 7, stored last; held ≤ 0) positive.
            let n = monotone.members[0].weights.len();
            let mut tampered = vec![(0, -0.1)];
            if linear_skip {
                assert_eq!(n, n_weights(&monotone.layer_sizes, false) + 7);
                tampered.push((n - 7 + 3, 0.1));
            }
            for (index, wrong) in tampered {
                let mut value = serde_json::to_value(&monotone).unwrap();
                value["members"][0]["weights"][index] = wrong.into();
                let error =
                    BayesNet::from_json(&value.to_string(), std::path::Path::new("m.json")).unwrap_err();
                assert!(
                    error.to_string().contains("wrong sign"),
                    "weight {index}: {error}"
                );
            }
        }
    }

    #[test]
    fn an_additive_network_is_a_plane_plus_one_function_per_named_input() {
        // A saturating effect of the metabolic rate (input 4) on top of a plane.
        let (rows, _) = toy_data(400, 6);
        let targets: Vec<f64> = rows
            .iter()
            .map(|r| r[0] + 0.5 * r[2] + (2.0 * r[4]).tanh())
            .collect();
        let config = BayesNetConfig {
            hidden_sizes: vec![2],
            linear_skip: true,
            additive_inputs: vec!["met".to_owned(), "vel".to_owned()],
            max_iterations: 40,
            monotone: true,
            ..small_config()
        };
        let net = train_on(&config, &rows, &targets);
        let plane = train_on(
            &BayesNetConfig {
                hidden_sizes: vec![1],
                additive_inputs: vec!["ta".to_owned()],
                ..config.clone()
            },
            &rows,
            &targets,
        );
        assert!(
            net.training.train_mse < 0.5 * plane.training.train_mse,
            "the met unit fits the saturation: {} vs {}",
            net.training.train_mse,
            plane.training.train_mse
        );
        // No interaction: the effect of a step in one input does not depend on another.
        let at = |ta: f64, met: f64| net.predict_row(&[ta, 0.1, 0.2, 0.0, met, -0.3]);
        let (step_low, step_high) = (at(0.5, -1.0) - at(-0.5, -1.0), at(0.5, 1.0) - at(-0.5, 1.0));
        assert!((step_low - step_high).abs() < 1e-9, "{step_low} vs {step_high}");
        let met: Vec<f64> = (0..=40).map(|i| at(0.0, -3.0 + 0.15 * f64::from(i))).collect();
        assert!(met.windows(2).all(|w| w[1] >= w[0] - 1e-12), "monotone in met");
        assert_eq!(save_and_load(&net), net);

        // A connection the network lacks (unit 0 from the air temperature) made non-zero.
        let mut value = serde_json::to_value(&net).unwrap();
        value["members"][0]["weights"][0] = 0.1.into();
        let error = BayesNet::from_json(&value.to_string(), std::path::Path::new("m.json")).unwrap_err();
        assert!(error.to_string().contains("additive"), "{error}");
        // Configurations that cannot be additive say why.
        let data = TrainingData::new(&rows, &targets);
        for (bad, expected) in [
            (
                BayesNetConfig {
                    hidden_sizes: vec![2, 2],
                    ..config.clone()
                },
                "one hidden layer",
            ),
            (
                BayesNetConfig {
                    additive_inputs: vec!["pmv".to_owned()],
                    ..config.clone()
                },
                "\"pmv\" is not an input",
            ),
        ] {
            let error = BayesNet::train(&bad, &data, Provenance::default(), &mut |_| {}).unwrap_err();
            assert!(error.to_string().contains(expected), "{error}");
        }
    }

    #[test]
    fn a_network_can_take_the_outdoor_temperature() {
        let (mut rows, targets) = toy_data(200, 4);
        for (row, y) in rows.iter_mut().zip(&targets) {
            row.push(10.0 * y + 20.0);
        }
        let config = BayesNetConfig {
            max_iterations: 5,
            extra_inputs: vec![T_OUT_INPUT_NAME.to_owned()],
            ..small_config()
        };
        let net = train_on(&config, &rows, &targets);
        assert_eq!(net.layer_sizes[0], 7);
        assert!(net.takes_input(T_OUT_INPUT_NAME) && !net.takes_input(PMV_INPUT_NAME));
        let loaded = save_and_load(&net);
        assert_eq!(loaded, net);
        let (hot, mild) = (
            loaded.sensation(&office(Some(35.0))),
            loaded.sensation(&office(Some(15.0))),
        );
        assert!(hot.is_finite() && mild.is_finite() && hot != mild, "{hot} {mild}");
        assert!(
            loaded.sensation(&office(None)).is_nan(),
            "no outdoor temperature, no answer"
        );
        assert_eq!(
            loaded.missing_input(&office(None)).map(|i| i.name),
            Some(T_OUT_INPUT_NAME)
        );
        assert_eq!(
            loaded.missing_input(&office_indoors(Some(30.0))),
            None,
            "rh_out is not taken"
        );

        let mut value = serde_json::to_value(&net).unwrap();
        value["config"]["extra_inputs"][0] = "wind".into();
        value["input_names"][6] = "wind".into();
        let path = std::path::Path::new("model.json");
        let error = BayesNet::from_json(&value.to_string(), path).unwrap_err();
        assert!(
            error
                .to_string()
                .contains("\"wind\" is not one this build can supply"),
            "{error}"
        );
    }
}
