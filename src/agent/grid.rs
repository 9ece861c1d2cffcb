//! Discretizations for the value-based baselines: an action grid (the paper's set-points, T_set
//! 18..30 °C in steps of 1 °C × RH_set 40..80 % in steps of 5 %) and state bins, both mapping
//! between physical vectors and table indices.

use crate::env::observation::HVAC_SWITCH_RANGE;
use crate::env::Bounds;

/// A Cartesian grid of actions, one list of values per action component.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActionGrid {
    /// Values of each component.
    pub axes: Vec<Vec<f32>>,
}

impl ActionGrid {
    /// Evenly spaced values from `low` to `high` (both included) with the given step, per axis.
    pub fn stepped(axes: &[(f32, f32, f32)]) -> Self {
        let axes = axes
            .iter()
            .map(|&(low, high, step)| {
                let n = ((high - low) / step).round() as usize + 1;
                (0..n).map(|k| low + step * k as f32).collect()
            })
            .collect();
        Self { axes }
    }

    /// The paper's building grid: 13 temperatures × 9 humidities = 117 actions.
    pub fn paper() -> Self {
        Self::stepped(&[(18.0, 30.0, 1.0), (40.0, 80.0, 5.0)])
    }

    /// The paper's grid, with the HVAC switch (off, on) as a third axis when `hvac_off_action`
    /// ([`HVAC_SWITCH_RANGE`]): 234 actions, of which the 117 off ones act alike.
    pub fn paper_for(hvac_off_action: bool) -> Self {
        let mut grid = Self::paper();
        if hvac_off_action {
            grid.axes.push(vec![HVAC_SWITCH_RANGE.0, HVAC_SWITCH_RANGE.1]);
        }
        grid
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.axes.iter().map(Vec::len).product()
    }

    /// True when some axis is empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The action with a given index (the last axis varies fastest).
    pub fn action(&self, mut index: usize) -> Vec<f32> {
        let mut out = vec![0.0; self.axes.len()];
        for (k, axis) in self.axes.iter().enumerate().rev() {
            out[k] = axis[index % axis.len()];
            index /= axis.len();
        }
        out
    }

    /// The index of the grid action nearest to `action`, component by component.
    pub fn nearest(&self, action: &[f32]) -> usize {
        self.axes.iter().zip(action).fold(0, |index, (axis, &value)| {
            let best = axis
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - value).abs().total_cmp(&(b.1 - value).abs()))
                .map_or(0, |(k, _)| k);
            index * axis.len() + best
        })
    }
}

/// Equal-width bins over the observation bounds, clamping values outside them.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StateBins {
    /// Range binned per component.
    pub bounds: Bounds,
    /// Bins per component.
    pub bins: Vec<usize>,
}

impl StateBins {
    /// The same number of bins on every component, except that a flag (a component bounded by
    /// exactly 0..1, such as the working day) gets two, one per value.
    pub fn uniform(bounds: Bounds, bins_per_dim: usize) -> Self {
        let bins = (0..bounds.dim())
            .map(|k| {
                let flag = bounds.low[k] == 0.0 && bounds.high[k] == 1.0;
                if flag {
                    2.min(bins_per_dim.max(1))
                } else {
                    bins_per_dim.max(1)
                }
            })
            .collect();
        Self { bounds, bins }
    }

    /// Number of discrete states.
    pub fn len(&self) -> usize {
        self.bins.iter().product()
    }

    /// True when there are no states.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The discrete state of an observation.
    pub fn index(&self, observation: &[f32]) -> usize {
        let mut index = 0;
        for (k, &n) in self.bins.iter().enumerate() {
            let (low, high) = (self.bounds.low[k], self.bounds.high[k]);
            let frac = ((observation[k] - low) / (high - low)).clamp(0.0, 1.0);
            let bin = ((frac * n as f32) as usize).min(n - 1);
            index = index * n + bin;
        }
        index
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_grid_round_trips() {
        let grid = ActionGrid::paper();
        assert_eq!(grid.len(), 117);
        for k in 0..grid.len() {
            assert_eq!(grid.nearest(&grid.action(k)), k);
        }
        assert_eq!(grid.action(0), vec![18.0, 40.0]);
        assert_eq!(grid.action(116), vec![30.0, 80.0]);
        assert_eq!(grid.action(grid.nearest(&[24.2, 61.0])), vec![24.0, 60.0]);
    }

    #[test]
    fn the_off_grid_adds_the_switch_as_its_last_axis() {
        assert_eq!(ActionGrid::paper_for(false), ActionGrid::paper());
        let grid = ActionGrid::paper_for(true);
        assert_eq!(grid.len(), 234);
        assert_eq!(grid.action(0), vec![18.0, 40.0, -1.0]);
        assert_eq!(grid.action(1), vec![18.0, 40.0, 1.0]);
        for k in 0..grid.len() {
            assert_eq!(grid.nearest(&grid.action(k)), k);
        }
    }

    #[test]
    fn a_flag_gets_one_bin_per_value() {
        let bins = StateBins::uniform(Bounds::new(vec![0.0, 0.0], vec![10.0, 1.0]), 6);
        assert_eq!(bins.bins, [6, 2]);
        assert_eq!(bins.index(&[0.0, 0.0]), 0);
        assert_eq!(bins.index(&[0.0, 1.0]), 1);
    }

    #[test]
    fn bins_clamp_and_cover() {
        let bins = StateBins::uniform(Bounds::new(vec![0.0, 0.0], vec![2.0, 10.0]), 4);
        assert_eq!(bins.len(), 16);
        assert_eq!(bins.index(&[-5.0, -5.0]), 0);
        assert_eq!(bins.index(&[5.0, 50.0]), 15);
        assert_eq!(bins.index(&[0.6, 9.0]), 4 + 3);
    }
}
