//! ASHRAE Guideline 14 calibration statistics: the coefficient of variation of the root mean
//! squared error, CV(RMSE), and the normalized mean bias error, NMBE, of a model's series against
//! a reference series, and the plain RMSE for temperatures and humidities.
//!
//! With y the reference (EnergyPlus), ŷ the model, n values and p model parameters counted as
//! the guideline does (p = 1 for calibration to measured data):
//! CV(RMSE) = 100 · √(Σ(yᵢ − ŷᵢ)² / (n − p)) / ȳ and NMBE = 100 · Σ(yᵢ − ŷᵢ) / ((n − p) · ȳ).
//! A positive NMBE means the model under-predicts. The guideline calls a model calibrated to
//! hourly data at CV(RMSE) ≤ 30 % and |NMBE| ≤ 10 %.

use serde::{Deserialize, Serialize};

/// The guideline's parameter count for calibration statistics.
pub const GUIDELINE_14_P: usize = 1;

/// Why a statistic cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// The two series differ in length.
    #[error("the reference has {reference} values and the model {model}: they must pair up")]
    Length {
        /// Values of the reference.
        reference: usize,
        /// Values of the model.
        model: usize,
    },
    /// Not more values than parameters.
    #[error("{n} values are too few for p = {p}: the statistics divide by n − p")]
    TooFew {
        /// Values.
        n: usize,
        /// Parameters.
        p: usize,
    },
    /// The reference's mean is zero (or not a number): a relative error has no meaning.
    #[error("the reference's mean is {mean}: CV(RMSE) and NMBE are relative to it")]
    ZeroMean {
        /// The mean.
        mean: f64,
    },
    /// A value is not finite.
    #[error("value {index} is not finite")]
    NotFinite {
        /// Its index.
        index: usize,
    },
}

fn checked(reference: &[f64], model: &[f64], p: usize) -> Result<(f64, f64), StatsError> {
    if reference.len() != model.len() {
        return Err(StatsError::Length {
            reference: reference.len(),
            model: model.len(),
        });
    }
    let n = reference.len();
    if n <= p {
        return Err(StatsError::TooFew { n, p });
    }
    if let Some(index) = reference
        .iter()
        .chain(model)
        .position(|v| !v.is_finite())
        .map(|i| i % n)
    {
        return Err(StatsError::NotFinite { index });
    }
    let mean = reference.iter().sum::<f64>() / n as f64;
    Ok((mean, (n - p) as f64))
}

/// CV(RMSE), %.
pub fn cv_rmse_pct(reference: &[f64], model: &[f64], p: usize) -> Result<f64, StatsError> {
    let (mean, dof) = checked(reference, model, p)?;
    if mean.abs() < 1e-12 {
        return Err(StatsError::ZeroMean { mean });
    }
    let sse: f64 = reference.iter().zip(model).map(|(y, m)| (y - m).powi(2)).sum();
    Ok(100.0 * (sse / dof).sqrt() / mean)
}

/// NMBE, % (positive when the model under-predicts).
pub fn nmbe_pct(reference: &[f64], model: &[f64], p: usize) -> Result<f64, StatsError> {
    let (mean, dof) = checked(reference, model, p)?;
    if mean.abs() < 1e-12 {
        return Err(StatsError::ZeroMean { mean });
    }
    let bias: f64 = reference.iter().zip(model).map(|(y, m)| y - m).sum();
    Ok(100.0 * bias / (dof * mean))
}

/// Root mean squared error over all n values, in the series' unit.
pub fn rmse(reference: &[f64], model: &[f64]) -> Result<f64, StatsError> {
    checked(reference, model, 0)?;
    let sse: f64 = reference.iter().zip(model).map(|(y, m)| (y - m).powi(2)).sum();
    Ok((sse / reference.len() as f64).sqrt())
}

/// Sums consecutive pairs of 30-minute values into hourly ones (an odd last value is dropped).
pub fn hourly_sums(slots: &[f64]) -> Vec<f64> {
    slots.chunks_exact(2).map(|c| c[0] + c[1]).collect()
}

/// Averages consecutive pairs of 30-minute values into hourly ones.
pub fn hourly_means(slots: &[f64]) -> Vec<f64> {
    slots.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect()
}

/// The goals of the calibration: tighter than the guideline's hourly criteria.
pub const GOAL_CV_RMSE_PCT: f64 = 15.0;
/// See [`GOAL_CV_RMSE_PCT`].
pub const GOAL_ABS_NMBE_PCT: f64 = 5.0;
/// See [`GOAL_CV_RMSE_PCT`].
pub const GOAL_T_RMSE_K: f64 = 0.5;

/// The statistics of one period, hourly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PeriodStatistics {
    /// Hours compared.
    pub hours: usize,
    /// Mean hourly cooling load of the reference, kWh thermal (sensible and latent).
    pub cooling_mean_kwh: f64,
    /// CV(RMSE) of the hourly cooling load, %.
    pub cooling_cv_rmse_pct: Option<f64>,
    /// NMBE of the hourly cooling load, %.
    pub cooling_nmbe_pct: Option<f64>,
    /// CV(RMSE) of the hourly heating, %; `None` when the reference never heats.
    pub heating_cv_rmse_pct: Option<f64>,
    /// NMBE of the hourly heating, %; `None` when the reference never heats.
    pub heating_nmbe_pct: Option<f64>,
    /// RMSE of the hourly mean zone air temperature, K.
    pub t_rmse_k: f64,
    /// RMSE of the hourly mean zone relative humidity, percentage points.
    pub rh_rmse_pct: f64,
    /// RMSE of the hourly mean zone mean radiant temperature, K: the comfort models take it, so
    /// a model that gets the air right and the surfaces wrong misjudges comfort.
    #[serde(default)]
    pub t_mrt_rmse_k: f64,
}

/// 30-minute series of one period, reference or model.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Cooling load of each slot, kWh thermal.
    pub cooling_kwh: Vec<f64>,
    /// Heating of each slot, kWh thermal.
    pub heating_kwh: Vec<f64>,
    /// Zone air temperature at the end of each slot, °C.
    pub t_in_c: Vec<f64>,
    /// Zone relative humidity at the end of each slot, %.
    pub rh_in_pct: Vec<f64>,
    /// Zone mean radiant temperature at the end of each slot, °C.
    pub t_mrt_c: Vec<f64>,
}

impl PeriodStatistics {
    /// Compares `model` with `reference` hour by hour.
    pub fn of(reference: &Series, model: &Series) -> Result<Self, StatsError> {
        let (q_ref, q_mod) = (
            hourly_sums(&reference.cooling_kwh),
            hourly_sums(&model.cooling_kwh),
        );
        let (h_ref, h_mod) = (
            hourly_sums(&reference.heating_kwh),
            hourly_sums(&model.heating_kwh),
        );
        let heats = h_ref.iter().sum::<f64>() > 1e-9;
        let t_rmse_k = rmse(&hourly_means(&reference.t_in_c), &hourly_means(&model.t_in_c))?;
        let rh_rmse_pct = rmse(
            &hourly_means(&reference.rh_in_pct),
            &hourly_means(&model.rh_in_pct),
        )?;
        let t_mrt_rmse_k = rmse(&hourly_means(&reference.t_mrt_c), &hourly_means(&model.t_mrt_c))?;
        let p = GUIDELINE_14_P;
        Ok(Self {
            hours: q_ref.len(),
            cooling_mean_kwh: q_ref.iter().sum::<f64>() / q_ref.len().max(1) as f64,
            cooling_cv_rmse_pct: cv_rmse_pct(&q_ref, &q_mod, p).ok(),
            cooling_nmbe_pct: nmbe_pct(&q_ref, &q_mod, p).ok(),
            heating_cv_rmse_pct: heats.then(|| cv_rmse_pct(&h_ref, &h_mod, p).ok()).flatten(),
            heating_nmbe_pct: heats.then(|| nmbe_pct(&h_ref, &h_mod, p).ok()).flatten(),
            t_rmse_k,
            rh_rmse_pct,
            t_mrt_rmse_k,
        })
    }

    /// Whether the goals hold: cooling CV(RMSE) ≤ 15 %, |NMBE| ≤ 5 %, zone temperature RMSE ≤
    /// 0.5 K (and the heating criteria where the reference heats).
    pub fn meets_goals(&self) -> bool {
        let relative = |cv: Option<f64>, nmbe: Option<f64>| {
            cv.is_some_and(|c| c <= GOAL_CV_RMSE_PCT) && nmbe.is_some_and(|b| b.abs() <= GOAL_ABS_NMBE_PCT)
        };
        let heating_ok = match (self.heating_cv_rmse_pct, self.heating_nmbe_pct) {
            (None, None) => true,
            (cv, nmbe) => relative(cv, nmbe),
        };
        relative(self.cooling_cv_rmse_pct, self.cooling_nmbe_pct)
            && heating_ok
            && self.t_rmse_k <= GOAL_T_RMSE_K
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_perfect_model_scores_zero() {
        let y = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(cv_rmse_pct(&y, &y, 1).unwrap(), 0.0);
        assert_eq!(nmbe_pct(&y, &y, 1).unwrap(), 0.0);
        assert_eq!(rmse(&y, &y).unwrap(), 0.0);
    }

    #[test]
    fn the_statistics_follow_guideline_14_by_hand() {
        // y = 2, 4, 6, 8 (mean 5), ŷ = 1, 5, 5, 9: errors 1, −1, 1, −1.
        let (y, m) = ([2.0, 4.0, 6.0, 8.0], [1.0, 5.0, 5.0, 9.0]);
        // √(4 / 3) / 5.
        assert!((cv_rmse_pct(&y, &m, 1).unwrap() - 100.0 * (4.0f64 / 3.0).sqrt() / 5.0).abs() < 1e-12);
        assert!(nmbe_pct(&y, &m, 1).unwrap().abs() < 1e-12, "the errors cancel");
        assert!((rmse(&y, &m).unwrap() - 1.0).abs() < 1e-12);
        // A model 10 % low everywhere: NMBE = 100·Σ0.1y / ((n − 1)ȳ) = 10·n/(n − 1) %.
        let low: Vec<f64> = y.iter().map(|v| 0.9 * v).collect();
        assert!((nmbe_pct(&y, &low, 1).unwrap() - 10.0 * 4.0 / 3.0).abs() < 1e-9);
        assert!(
            nmbe_pct(&y, &low, 0).unwrap() > 0.0,
            "under-prediction is positive"
        );
        let high: Vec<f64> = y.iter().map(|v| 1.1 * v).collect();
        assert!((nmbe_pct(&y, &high, 0).unwrap() + 10.0).abs() < 1e-9);
    }

    #[test]
    fn bad_series_are_named() {
        assert_eq!(
            cv_rmse_pct(&[1.0, 2.0], &[1.0], 1),
            Err(StatsError::Length {
                reference: 2,
                model: 1
            })
        );
        assert_eq!(
            nmbe_pct(&[1.0], &[1.0], 1),
            Err(StatsError::TooFew { n: 1, p: 1 })
        );
        assert!(matches!(
            cv_rmse_pct(&[0.0, 0.0, 0.0], &[1.0, 0.0, 0.0], 1),
            Err(StatsError::ZeroMean { .. })
        ));
        assert_eq!(
            rmse(&[1.0, 2.0], &[1.0, f64::NAN]),
            Err(StatsError::NotFinite { index: 1 })
        );
    }

    #[test]
    fn hours_pair_up_slots_and_the_goals_are_checked() {
        assert_eq!(hourly_sums(&[1.0, 2.0, 3.0, 4.0, 5.0]), vec![3.0, 7.0]);
        assert_eq!(hourly_means(&[1.0, 2.0, 3.0, 4.0]), vec![1.5, 3.5]);
        let reference = Series {
            cooling_kwh: vec![1.0, 1.0, 2.0, 2.0, 3.0, 3.0],
            heating_kwh: vec![0.0; 6],
            t_in_c: vec![24.0; 6],
            rh_in_pct: vec![60.0; 6],
            t_mrt_c: vec![25.0; 6],
        };
        let mut model = reference.clone();
        let exact = PeriodStatistics::of(&reference, &model).unwrap();
        assert!(exact.meets_goals(), "{exact:?}");
        assert_eq!((exact.hours, exact.heating_cv_rmse_pct), (3, None));
        model.t_in_c = vec![24.6; 6];
        assert!(
            !PeriodStatistics::of(&reference, &model).unwrap().meets_goals(),
            "0.6 K off"
        );
        model.t_in_c = reference.t_in_c.clone();
        model.t_mrt_c = vec![25.3; 6];
        let warm_surfaces = PeriodStatistics::of(&reference, &model).unwrap();
        assert!(
            (warm_surfaces.t_mrt_rmse_k - 0.3).abs() < 1e-9,
            "{warm_surfaces:?}"
        );
        model.t_mrt_c = reference.t_mrt_c.clone();
        model.cooling_kwh = reference.cooling_kwh.iter().map(|q| 0.9 * q).collect();
        let low = PeriodStatistics::of(&reference, &model).unwrap();
        assert!(
            low.cooling_nmbe_pct.unwrap() > 5.0 && !low.meets_goals(),
            "{low:?}"
        );
    }

    #[test]
    fn heating_counts_only_where_the_reference_heats() {
        let reference = Series {
            cooling_kwh: vec![1.0; 6],
            heating_kwh: vec![0.5, 0.5, 1.0, 1.0, 0.0, 0.0],
            t_in_c: vec![21.0; 6],
            rh_in_pct: vec![50.0; 6],
            t_mrt_c: vec![22.0; 6],
        };
        let mut model = reference.clone();
        let exact = PeriodStatistics::of(&reference, &model).unwrap();
        assert_eq!(
            (exact.heating_cv_rmse_pct, exact.heating_nmbe_pct),
            (Some(0.0), Some(0.0))
        );
        assert!(exact.meets_goals());
        // Hourly heating 1, 2, 0 against 1, 1, 0: mean 1, CV(RMSE) = 100·√(1/2), NMBE = 100·1/2.
        model.heating_kwh = vec![0.5, 0.5, 0.5, 0.5, 0.0, 0.0];
        let under = PeriodStatistics::of(&reference, &model).unwrap();
        assert!(
            (under.heating_cv_rmse_pct.unwrap() - 100.0 * 0.5f64.sqrt()).abs() < 1e-9,
            "{under:?}"
        );
        assert!((under.heating_nmbe_pct.unwrap() - 50.0).abs() < 1e-9, "{under:?}");
        assert!(
            !under.meets_goals(),
            "the cooling is exact but the heating is not"
        );
    }
}
