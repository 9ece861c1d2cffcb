//! The network's inputs: the six comfort inputs, the optional PMV and outdoor inputs, and the
//! feature rows built from observations, with the values they lack filled in, and the
//! standardization of those rows.

use crate::comfort::pmv::{pmv_ppd, RangePolicy};
use crate::comfort::ComfortInputs;

/// The six inputs, in the order the network sees them.
pub const BASE_INPUT_NAMES: [&str; 6] = ["ta", "tr", "rh", "vel", "met", "clo"];
/// The optional input ISO 7730 PMV, computed from the six.
pub const PMV_INPUT_NAME: &str = "pmv";
/// The optional input outdoor air temperature ([`ComfortInputs::t_out_c`]).
pub const T_OUT_INPUT_NAME: &str = "t_out";
/// The optional input outdoor relative humidity ([`ComfortInputs::rh_out_pct`]).
pub const RH_OUT_INPUT_NAME: &str = "rh_out";
/// An input beyond the six that a saved network may take and a record may lack.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtraInput {
    /// The input's name in a model file, which is also its data column and request field.
    pub name: &'static str,
    /// What it is, for messages.
    pub what: &'static str,
    /// Its unit, for messages.
    pub unit: &'static str,
}

/// The extra inputs a saved network may take: [`feature`] supplies them from [`ComfortInputs`].
pub const KNOWN_EXTRA_INPUTS: [ExtraInput; 2] = [
    ExtraInput {
        name: T_OUT_INPUT_NAME,
        what: "outdoor air temperature",
        unit: "°C",
    },
    ExtraInput {
        name: RH_OUT_INPUT_NAME,
        what: "outdoor relative humidity",
        unit: "%",
    },
];

/// The direction in which the thermal sensation moves, all else equal, when the named input
/// rises: +1 warmer (air and mean radiant temperature, humidity, metabolic rate, clothing, and
/// PMV, which rises with all of these), −1 cooler (air speed), 0 no direction imposed (the
/// outdoor air, which the controller cannot move, and any other input). The signs are those of
/// the heat balance of ISO 7730:2005 (clauses 4 and D): more heat gained or less lost, by
/// radiation, convection or evaporation from the skin, or more produced, means a warmer
/// sensation, and faster air takes heat away from the body as long as the air is cooler than
/// the skin.
pub fn input_direction(name: &str) -> i8 {
    match name {
        "ta" | "tr" | "rh" | "met" | "clo" | PMV_INPUT_NAME => 1,
        "vel" => -1,
        _ => 0,
    }
}

/// The value of one named input for an observation: one of [`BASE_INPUT_NAMES`], PMV (computed
/// outside the standard's ranges too) or the outdoor temperature; NaN where the observation has
/// no value for it (no outdoor temperature, a PMV that cannot be computed, an unknown name).
pub fn feature(inputs: &ComfortInputs, name: &str) -> f64 {
    match name {
        "ta" => inputs.ta_c,
        "tr" => inputs.tr_c,
        "rh" => inputs.rh_pct,
        "vel" => inputs.vel_m_s,
        "met" => inputs.met,
        "clo" => inputs.clo,
        PMV_INPUT_NAME => pmv_ppd(inputs, RangePolicy::AllowOutOfRange).map_or(f64::NAN, |r| r.pmv),
        T_OUT_INPUT_NAME => inputs.t_out_c.unwrap_or(f64::NAN),
        RH_OUT_INPUT_NAME => inputs.rh_out_pct.unwrap_or(f64::NAN),
        _ => f64::NAN,
    }
}

/// The feature vector a network with these input names sees for one observation.
pub fn features(inputs: &ComfortInputs, names: &[String]) -> Vec<f64> {
    names.iter().map(|name| feature(inputs, name)).collect()
}

/// Feature rows for many observations, with the values they lack filled in.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureRows {
    /// One row per observation, in the order of the input names.
    pub rows: Vec<Vec<f64>>,
    /// The value each input took where an observation had none.
    pub fill: Vec<f64>,
    /// Values filled in, over all rows and inputs.
    pub n_filled: usize,
}

/// Builds the feature rows of `observations`. A value an observation lacks (see [`feature`])
/// takes `fill` for its input, or without `fill` the mean of the rows that have it (training
/// rows: the mean is then also that input's standardization mean, which a saved network keeps as
/// `input_means`). An input no row has is filled with 0.
pub fn feature_rows<'a>(
    observations: impl IntoIterator<Item = &'a ComfortInputs>,
    names: &[String],
    fill: Option<&[f64]>,
) -> FeatureRows {
    let mut rows: Vec<Vec<f64>> = observations
        .into_iter()
        .map(|inputs| features(inputs, names))
        .collect();
    let fill: Vec<f64> = match fill {
        Some(fill) => fill.to_vec(),
        None => (0..names.len())
            .map(|j| {
                let (sum, count) = rows
                    .iter()
                    .map(|row| row[j])
                    .filter(|v| v.is_finite())
                    .fold((0.0, 0usize), |(sum, count), v| (sum + v, count + 1));
                if count == 0 {
                    0.0
                } else {
                    sum / count as f64
                }
            })
            .collect(),
    };
    let mut n_filled = 0;
    for row in &mut rows {
        for (value, fill) in row.iter_mut().zip(&fill) {
            if !value.is_finite() {
                *value = *fill;
                n_filled += 1;
            }
        }
    }
    FeatureRows { rows, fill, n_filled }
}

/// Mean and standard deviation of each column of a row-major matrix.
pub(super) fn column_stats(x: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let n = (x.len() / d) as f64;
    let mut means = vec![0.0; d];
    for row in x.chunks(d) {
        for (m, v) in means.iter_mut().zip(row) {
            *m += v / n;
        }
    }
    let mut stds = vec![0.0; d];
    for row in x.chunks(d) {
        for ((s, v), m) in stds.iter_mut().zip(row).zip(&means) {
            *s += (v - m) * (v - m) / n;
        }
    }
    // A constant column carries no information; a unit scale keeps it harmless.
    let stds = stds
        .into_iter()
        .map(|v| if v > 1e-12 { v.sqrt() } else { 1.0 })
        .collect();
    (means, stds)
}

/// One row standardized with these means and standard deviations.
pub(super) fn standardize_row<'a>(
    row: &'a [f64],
    means: &'a [f64],
    stds: &'a [f64],
) -> impl Iterator<Item = f64> + 'a {
    row.iter().zip(means).zip(stds).map(|((v, m), s)| (v - m) / s)
}

/// Rows standardized with these means and standard deviations, as one row-major matrix.
pub(super) fn standardize(rows: &[Vec<f64>], means: &[f64], stds: &[f64]) -> Vec<f64> {
    rows.iter()
        .flat_map(|row| standardize_row(row, means, stds))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::bayes_net::testing::{office, office_indoors};
    use crate::comfort::bayes_net::BayesNetConfig;

    #[test]
    fn features_follow_the_input_names_and_missing_values_are_filled() {
        let config = BayesNetConfig {
            pmv_input: true,
            extra_inputs: vec![T_OUT_INPUT_NAME.to_owned(), RH_OUT_INPUT_NAME.to_owned()],
            ..BayesNetConfig::default()
        };
        let names = config.input_names();
        assert_eq!(
            names,
            ["ta", "tr", "rh", "vel", "met", "clo", "pmv", "t_out", "rh_out"]
        );
        let row = features(&office(Some(31.0)), &names);
        assert_eq!(&row[..6], &[24.0, 25.0, 55.0, 0.1, 1.1, 0.5]);
        assert!(
            row[6].is_finite() && row[6] > -3.0 && row[6] < 3.0,
            "pmv {}",
            row[6]
        );
        assert_eq!((row[7], row[8]), (31.0, 38.0));
        assert!(features(&office(None), &names)[7..].iter().all(|v| v.is_nan()));
        assert!(features(&office_indoors(Some(31.0)), &names)[8].is_nan());

        let observations = [office(Some(30.0)), office(None), office(Some(26.0))];
        let train = feature_rows(&observations, &names, None);
        assert_eq!(train.n_filled, 2);
        assert_eq!(
            train.rows[1][7..],
            [28.0, 44.0],
            "the mean of the rows that have it"
        );
        assert_eq!(train.fill[7..], [28.0, 44.0]);
        let test = feature_rows(&[office(None)], &names, Some(&train.fill));
        assert_eq!((&test.rows[0][7..], test.n_filled), (&[28.0, 44.0][..], 2));
    }
}
