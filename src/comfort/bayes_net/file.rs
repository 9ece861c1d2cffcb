//! The model file: versioned JSON of a [`BayesNet`]. Format 2 stores a committee; format 1, a
//! single network, is still read, as a committee of one. A loaded file is validated so that it
//! can always be evaluated, and a file is written through a temporary file renamed into place.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::committee::{BayesNet, Member};
use super::config::BayesNetConfig;
use super::inputs::KNOWN_EXTRA_INPUTS;
use super::network::{n_weights, Activation};
use super::training::TrainingReport;
use super::BayesNetError;

/// Version of the model file format this code writes and reads.
pub const FORMAT_VERSION: u32 = 2;
/// The older single-network format, still read (as a committee of one).
pub const FORMAT_VERSION_SINGLE: u32 = 1;

/// The single-network model file of format version 1, read as a committee of one.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct SingleNetFile {
    format_version: u32,
    input_names: Vec<String>,
    input_means: Vec<f64>,
    input_stds: Vec<f64>,
    layer_sizes: Vec<usize>,
    activation: Activation,
    weights: Vec<f64>,
    config: BayesNetConfig,
    training: TrainingReport,
    provenance: Provenance,
    #[serde(default)]
    metrics: std::collections::BTreeMap<String, f64>,
}

impl From<SingleNetFile> for BayesNet {
    fn from(file: SingleNetFile) -> Self {
        let config = BayesNetConfig {
            committee_size: 1,
            ..file.config
        };
        BayesNet {
            format_version: FORMAT_VERSION,
            input_names: file.input_names,
            input_means: file.input_means,
            input_stds: file.input_stds,
            layer_sizes: file.layer_sizes,
            activation: file.activation,
            members: vec![Member {
                seed: config.seed,
                weights: file.weights,
                training: file.training.clone(),
            }],
            config,
            training: file.training,
            provenance: file.provenance,
            metrics: file.metrics,
            support: None,
        }
    }
}

/// Where a model's training data came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// The data file's name as given.
    pub data_file: String,
    /// SHA-256 of the data file's bytes.
    pub data_sha256: String,
    /// The command or description that produced the model.
    pub command: String,
}

impl BayesNet {
    /// Checks that the file's parts fit together, so a loaded network can always be evaluated.
    pub fn validate(&self) -> Result<(), BayesNetError> {
        let invalid = |message: String| Err(BayesNetError::InvalidModel(message));
        if self.format_version != FORMAT_VERSION {
            return invalid(format!(
                "format_version {} is not the supported {FORMAT_VERSION} \
                 ({FORMAT_VERSION_SINGLE}, the single-network format, is read when loading)",
                self.format_version
            ));
        }
        let expected = self.config.input_names();
        if self.input_names != expected {
            return invalid(format!(
                "input_names {:?} do not match the configuration's {:?}",
                self.input_names, expected
            ));
        }
        if let Some(unknown) = self
            .config
            .extra_inputs
            .iter()
            .find(|name| !KNOWN_EXTRA_INPUTS.iter().any(|known| known.name == name.as_str()))
        {
            let known: Vec<_> = KNOWN_EXTRA_INPUTS.iter().map(|known| known.name).collect();
            return invalid(format!(
                "extra input {unknown:?} is not one this build can supply (known: {})",
                known.join(", ")
            ));
        }
        let d = self.input_names.len();
        if self.input_means.len() != d || self.input_stds.len() != d {
            return invalid(format!("{d} inputs need {d} means and {d} standard deviations"));
        }
        let sizes = self.config.layer_sizes(d);
        if self.layer_sizes != sizes {
            return invalid(format!(
                "layer_sizes {:?} do not match the inputs and configuration ({sizes:?})",
                self.layer_sizes
            ));
        }
        if self.members.is_empty() || self.members.len() != self.config.committee_size {
            return invalid(format!(
                "{} committee members stored, the configuration's committee_size is {}",
                self.members.len(),
                self.config.committee_size
            ));
        }
        let parametrization = self.parametrization().map_err(BayesNetError::InvalidModel)?;
        let expected_weights = n_weights(&self.layer_sizes, self.config.linear_skip);
        for (i, member) in self.members.iter().enumerate() {
            if member.weights.len() != expected_weights {
                return invalid(format!(
                    "member {i}: {} weights stored, layer sizes {:?} need {expected_weights}",
                    member.weights.len(),
                    self.layer_sizes
                ));
            }
        }
        if self
            .members
            .iter()
            .flat_map(|member| &member.weights)
            .chain(&self.input_means)
            .any(|v| !v.is_finite())
        {
            return invalid("a weight or mean is not a finite number".to_owned());
        }
        if self.input_stds.iter().any(|s| !s.is_finite() || *s <= 0.0) {
            return invalid("a standard deviation is not a positive finite number".to_owned());
        }
        for (i, member) in self.members.iter().enumerate() {
            if let Some(k) = parametrization.first_violation(&member.weights) {
                return invalid(format!(
                    "member {i}: weight {k} ({}) has the wrong sign for a monotone network, or is \
                     not zero where an additive network has no connection",
                    member.weights[k]
                ));
            }
        }
        if let Some(support) = &self.support {
            support.validate(d).map_err(BayesNetError::InvalidModel)?;
        }
        if self.activation != self.config.activation {
            return invalid("activation differs from the configuration's".to_owned());
        }
        Ok(())
    }

    /// Parses and validates a model from JSON text.
    pub fn from_json(text: &str, path: &Path) -> Result<BayesNet, BayesNetError> {
        // serde_json reads NaN as an error already; validate catches the rest.
        let parse = parse_error(path);
        let value: serde_json::Value = serde_json::from_str(text).map_err(parse)?;
        let version = value.get("format_version").and_then(serde_json::Value::as_u64);
        let net: BayesNet = match version {
            Some(v) if v == u64::from(FORMAT_VERSION_SINGLE) => {
                serde_json::from_value::<SingleNetFile>(value)
                    .map_err(parse)?
                    .into()
            }
            Some(v) if v == u64::from(FORMAT_VERSION) => serde_json::from_value(value).map_err(parse)?,
            Some(v) => {
                return Err(BayesNetError::InvalidModel(format!(
                    "format_version {v} is not supported: this build reads \
                     {FORMAT_VERSION_SINGLE} (a single network) and {FORMAT_VERSION} (a committee)"
                )))
            }
            None => {
                return Err(BayesNetError::InvalidModel(
                    "format_version is missing or not a non-negative integer".to_owned(),
                ))
            }
        };
        net.validate()?;
        Ok(net)
    }

    /// Loads and validates a model file.
    pub fn load(path: &Path) -> Result<BayesNet, BayesNetError> {
        let text = std::fs::read_to_string(path).map_err(io_error(path))?;
        Self::from_json(&text, path)
    }

    /// Writes the model file as pretty JSON, through a temporary file renamed into place.
    pub fn save(&self, path: &Path) -> Result<(), BayesNetError> {
        let io = io_error(path);
        let text = serde_json::to_string_pretty(self).map_err(parse_error(path))?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(io)?;
        let mut temp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
        std::io::Write::write_all(&mut temp, text.as_bytes()).map_err(io)?;
        std::io::Write::write_all(&mut temp, b"\n").map_err(io)?;
        make_readable(temp.as_file()).map_err(io)?;
        temp.persist(path).map_err(|error| io(error.error))?;
        Ok(())
    }
}

/// The error of reading or writing the file at `path`.
fn io_error(path: &Path) -> impl Fn(std::io::Error) -> BayesNetError + Copy + '_ {
    move |source| BayesNetError::Io {
        path: path.to_owned(),
        source,
    }
}

/// The error of the file at `path` not being the JSON of a network.
fn parse_error(path: &Path) -> impl Fn(serde_json::Error) -> BayesNetError + Copy + '_ {
    move |source| BayesNetError::Parse {
        path: path.to_owned(),
        source,
    }
}

/// Temporary files are created private; a model file is meant to be shared.
fn make_readable(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::bayes_net::testing::{save_and_load, trained};

    #[test]
    fn single_network_files_load_as_a_committee_of_one() {
        let net = trained();
        let mut value = serde_json::to_value(&net).unwrap();
        value["format_version"] = FORMAT_VERSION_SINGLE.into();
        let weights = value["members"][0]["weights"].clone();
        let object = value.as_object_mut().unwrap();
        object.remove("members");
        object.insert("weights".to_owned(), weights);
        // Single-network files predate the recorded support.
        object.remove("support");
        object["config"].as_object_mut().unwrap().remove("committee_size");
        let path = std::path::Path::new("old.json");
        let loaded = BayesNet::from_json(&value.to_string(), path).unwrap();
        assert_eq!(loaded.format_version, FORMAT_VERSION);
        assert_eq!(loaded.config.committee_size, 1);
        assert_eq!(loaded.members.len(), 1);
        assert_eq!(loaded.members[0].weights, net.members[0].weights);
        let row = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        assert_eq!(loaded.predict_row(&row), net.predict_row(&row));
    }

    #[test]
    fn model_file_round_trips() {
        let net = trained();
        let loaded = save_and_load(&net);
        assert_eq!(loaded, net);
        let row = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
        assert_eq!(loaded.predict_row(&row), net.predict_row(&row));
    }

    #[test]
    fn mismatched_model_files_are_refused() {
        let net = trained();
        let path = std::path::Path::new("model.json");
        let mut value = serde_json::to_value(&net).unwrap();
        let check = |value: &serde_json::Value, needle: &str| {
            let error = BayesNet::from_json(&value.to_string(), path).unwrap_err();
            assert!(error.to_string().contains(needle), "{error} lacks {needle}");
        };
        value["format_version"] = 99.into();
        check(&value, "format_version 99");
        value["format_version"] = FORMAT_VERSION.into();
        value["input_names"][0] = "t_air".into();
        check(&value, "input_names");
        value["input_names"][0] = "ta".into();
        value["config"]["committee_size"] = 2.into();
        check(&value, "committee members stored");
        value["config"]["committee_size"] = 1.into();
        value["members"][0]["weights"].as_array_mut().unwrap().pop();
        check(&value, "weights stored");
        let text = serde_json::to_string(&net)
            .unwrap()
            .replacen("\"weights\":[", "\"weights\":[NaN,", 1);
        assert!(matches!(
            BayesNet::from_json(&text, path),
            Err(BayesNetError::Parse { .. })
        ));
        assert!(matches!(
            BayesNet::from_json("{", path),
            Err(BayesNetError::Parse { .. })
        ));
    }
}
