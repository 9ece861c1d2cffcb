//! The monotonicity check: a comfort model's predicted sensation evaluated on a dense grid over
//! the inputs' ranges, and every pair of neighbouring grid points along an input with a physical
//! direction compared (non-decreasing in air and radiant temperature, humidity, metabolic rate
//! and clothing, non-increasing in air speed, as ISO 7730's heat balance has it).
//!
//! The grid ([`Grid::indoor`]) spans the ISO 7730:2005 validity ranges, with the air
//! temperature from 10 to 34 °C, beyond the standard's 30 °C, to cover a free-running room in the
//! tropics and every set-point the controller can give:
//!
//! | input | values |
//! |---|---|
//! | `ta` | 10, 12, …, 34 °C (13) |
//! | `tr` | 10, 12, …, 40 °C (16) |
//! | `rh` | 0, 10, …, 100 % (11) |
//! | `vel` | 0, 0.1, 0.2, 0.4, 0.7, 1.0 m/s (6) |
//! | `met` | 0.8, 1.0, 1.2, 1.4, 1.7, 2.0, 3.0, 4.0 met (8) |
//! | `clo` | 0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0 clo (7) |
//!
//! 768,768 points. A model that takes the outdoor air is checked at every combination of these
//! with `t_out` in {−5, 10, 25, 35} °C and `rh_out` in {20, 60, 100} % ([`Grid::for_inputs`]);
//! the outdoor inputs themselves have no direction imposed. A pair is a violation when the
//! sensation moves against the input's direction by more than [`TOLERANCE`]; pairs where the
//! model gives no finite value are not counted as checked.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::bayes_net::{input_direction, RH_OUT_INPUT_NAME, T_OUT_INPUT_NAME};
use super::{ComfortInputs, ComfortModel};

/// A move against the direction smaller than this (in sensation units) is rounding, not a
/// violation.
pub const TOLERANCE: f64 = 1e-9;

/// One input's values on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The input's name (`ta`, `tr`, `rh`, `vel`, `met`, `clo`, `t_out`, `rh_out`).
    pub name: &'static str,
    /// Its values, ascending.
    pub values: Vec<f64>,
}

/// The points a model is checked at: every combination of the axes' values.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The six indoor inputs, then the outdoor ones the model takes.
    pub axes: Vec<Axis>,
}

fn steps(from: f64, to: f64, step: f64) -> Vec<f64> {
    let n = ((to - from) / step).round() as usize;
    (0..=n).map(|i| from + step * i as f64).collect()
}

impl Grid {
    /// The grid over the six indoor inputs (the table in the module's documentation).
    pub fn indoor() -> Grid {
        let axis = |name, values| Axis { name, values };
        Grid {
            axes: vec![
                axis("ta", steps(10.0, 34.0, 2.0)),
                axis("tr", steps(10.0, 40.0, 2.0)),
                axis("rh", steps(0.0, 100.0, 10.0)),
                axis("vel", vec![0.0, 0.1, 0.2, 0.4, 0.7, 1.0]),
                axis("met", vec![0.8, 1.0, 1.2, 1.4, 1.7, 2.0, 3.0, 4.0]),
                axis("clo", vec![0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0]),
            ],
        }
    }

    /// The indoor grid, with the outdoor axes of the inputs among `input_names`.
    pub fn for_inputs(input_names: &[String]) -> Grid {
        let mut grid = Grid::indoor();
        let takes = |name: &str| input_names.iter().any(|n| n == name);
        if takes(T_OUT_INPUT_NAME) {
            grid.axes.push(Axis {
                name: T_OUT_INPUT_NAME,
                values: vec![-5.0, 10.0, 25.0, 35.0],
            });
        }
        if takes(RH_OUT_INPUT_NAME) {
            grid.axes.push(Axis {
                name: RH_OUT_INPUT_NAME,
                values: vec![20.0, 60.0, 100.0],
            });
        }
        grid
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// Whether the grid has no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Each axis's stride in the point index (the last axis varies fastest).
    fn strides(&self) -> Vec<usize> {
        let mut strides = vec![1; self.axes.len()];
        for k in (0..self.axes.len().saturating_sub(1)).rev() {
            strides[k] = strides[k + 1] * self.axes[k + 1].values.len();
        }
        strides
    }

    /// The comfort inputs at point `index`.
    fn point(&self, index: usize, strides: &[usize]) -> ComfortInputs {
        let mut inputs = ComfortInputs::indoors(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for (axis, stride) in self.axes.iter().zip(strides) {
            let value = axis.values[(index / stride) % axis.values.len()];
            match axis.name {
                "ta" => inputs.ta_c = value,
                "tr" => inputs.tr_c = value,
                "rh" => inputs.rh_pct = value,
                "vel" => inputs.vel_m_s = value,
                "met" => inputs.met = value,
                "clo" => inputs.clo = value,
                T_OUT_INPUT_NAME => inputs.t_out_c = Some(value),
                RH_OUT_INPUT_NAME => inputs.rh_out_pct = Some(value),
                _ => {}
            }
        }
        inputs
    }
}

/// The worst move against an input's direction that the check found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// The input that was raised.
    pub input: String,
    /// The direction the sensation should move in: +1 up, −1 down.
    pub direction: i8,
    /// The inputs before the step.
    pub at: ComfortInputs,
    /// The input's value after the step.
    pub to: f64,
    /// The sensation before the step.
    pub sensation: f64,
    /// The sensation after the step minus the sensation before it.
    pub change: f64,
}

/// The check's result, as `comfort evaluate` and `comfort train` report it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Monotonicity {
    /// Pairs of neighbouring grid points compared.
    pub checked: usize,
    /// Pairs along which the sensation moved against the input's direction.
    pub violations: usize,
    /// The largest such move; null when there is none.
    pub worst: Option<Violation>,
    /// Violations per input.
    pub by_input: BTreeMap<String, usize>,
    /// Grid points evaluated.
    pub grid_points: usize,
}

impl Monotonicity {
    /// The checks of several models (a cross-validation's folds) together: counts added, the
    /// worst of the worst.
    pub fn combine(parts: impl IntoIterator<Item = Monotonicity>) -> Option<Monotonicity> {
        parts.into_iter().reduce(|mut all, part| {
            all.checked += part.checked;
            all.violations += part.violations;
            all.grid_points += part.grid_points;
            for (input, n) in part.by_input {
                *all.by_input.entry(input).or_default() += n;
            }
            let worse = |v: &Option<Violation>| v.as_ref().map_or(0.0, |v| v.change * f64::from(v.direction));
            if worse(&part.worst) < worse(&all.worst) {
                all.worst = part.worst;
            }
            all
        })
    }
}

/// Checks `model` on `grid` along every input with a direction ([`input_direction`]).
pub fn check(model: &dyn ComfortModel, grid: &Grid) -> Monotonicity {
    let strides = grid.strides();
    let n = grid.len();
    let sensations: Vec<f64> = (0..n)
        .into_par_iter()
        .with_min_len(4096)
        .map(|i| model.sensation(&grid.point(i, &strides)))
        .collect();
    let mut result = Monotonicity {
        checked: 0,
        violations: 0,
        worst: None,
        by_input: BTreeMap::new(),
        grid_points: n,
    };
    let mut worst: Option<(f64, usize, usize)> = None;
    for (k, (axis, &stride)) in grid.axes.iter().zip(&strides).enumerate() {
        let direction = input_direction(axis.name);
        if direction == 0 {
            continue;
        }
        let mut violations = 0;
        for i in 0..n {
            if (i / stride) % axis.values.len() + 1 == axis.values.len() {
                continue;
            }
            let (before, after) = (sensations[i], sensations[i + stride]);
            if !(before.is_finite() && after.is_finite()) {
                continue;
            }
            result.checked += 1;
            let along = (after - before) * f64::from(direction);
            if along < -TOLERANCE {
                violations += 1;
                if worst.is_none_or(|(w, _, _)| along < w) {
                    worst = Some((along, i, k));
                }
            }
        }
        result.violations += violations;
        result.by_input.insert(axis.name.to_owned(), violations);
    }
    result.worst = worst.map(|(_, i, k)| {
        let (axis, stride) = (&grid.axes[k], strides[k]);
        Violation {
            input: axis.name.to_owned(),
            direction: input_direction(axis.name),
            at: grid.point(i, &strides),
            to: axis.values[(i / stride) % axis.values.len() + 1],
            sensation: sensations[i],
            change: sensations[i + stride] - sensations[i],
        }
    });
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model that is linear in every input, with the given coefficients.
    struct Linear([f64; 6]);

    impl ComfortModel for Linear {
        fn name(&self) -> &str {
            "linear"
        }

        fn sensation(&self, inputs: &ComfortInputs) -> f64 {
            inputs.named().iter().zip(&self.0).map(|((_, v), c)| v * c).sum()
        }
    }

    #[test]
    fn the_check_counts_every_pair_and_finds_a_wrong_sign() {
        let grid = Grid::indoor();
        assert_eq!(grid.len(), 768_768);
        let right = check(&Linear([0.3, 0.2, 0.01, -1.0, 1.0, 0.5]), &grid);
        let pairs: usize = grid
            .axes
            .iter()
            .map(|a| grid.len() / a.values.len() * (a.values.len() - 1))
            .sum();
        assert_eq!(right.checked, pairs);
        assert_eq!(right.violations, 0);
        assert!(right.worst.is_none());

        // Humid air "feels cooler": every step in humidity is a violation, and only those.
        let wrong = check(&Linear([0.3, 0.2, -0.01, -1.0, 1.0, 0.5]), &grid);
        let rh_pairs = grid.len() / 11 * 10;
        assert_eq!(wrong.violations, rh_pairs);
        assert_eq!(wrong.by_input["rh"], rh_pairs);
        assert_eq!(wrong.by_input["ta"], 0);
        let worst = wrong.worst.clone().unwrap();
        assert_eq!(worst.input, "rh");
        assert!((worst.change + 0.1).abs() < 1e-9, "{worst:?}");
        assert!((worst.to - worst.at.rh_pct - 10.0).abs() < 1e-9);

        let both = Monotonicity::combine([right, wrong.clone()]).unwrap();
        assert_eq!(both.violations, wrong.violations);
        assert_eq!(both.checked, 2 * pairs);
        assert_eq!(both.worst, wrong.worst);
    }

    #[test]
    fn outdoor_axes_join_the_grid_only_for_a_model_that_takes_them() {
        let names = |list: &[&str]| list.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(Grid::for_inputs(&names(&["ta", "pmv"])), Grid::indoor());
        let outdoor = Grid::for_inputs(&names(&["ta", "t_out", "rh_out"]));
        assert_eq!(outdoor.len(), Grid::indoor().len() * 12);
        let strides = outdoor.strides();
        let last = outdoor.point(outdoor.len() - 1, &strides);
        assert_eq!(
            (last.ta_c, last.t_out_c, last.rh_out_pct),
            (34.0, Some(35.0), Some(100.0))
        );
    }
}
