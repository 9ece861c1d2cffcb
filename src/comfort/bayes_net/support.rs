//! The training support: where the training rows have samples, so that a prediction can say
//! whether it interpolates the data or extrapolates from it.
//!
//! A point is in support when both hold:
//! 1. every input lies within the central 99 % of the training rows' values of that input (from
//!    the 0.5th to the 99.5th percentile), and
//! 2. in the standardized input space (each input less its training mean, over its training
//!    standard deviation), the Euclidean distance from the point to its [`K`]-th nearest
//!    reference row is at most `max_distance`. The reference rows are a seeded sample of up to
//!    [`REFERENCE_ROWS`] training rows (all of them when there are fewer), and `max_distance` is
//!    the 99th percentile of that same distance over all training rows (a reference row not
//!    counting itself): a point is in support when its neighbourhood holds reference rows as
//!    densely as it does around 99 % of the training rows. This is the k-nearest-neighbour
//!    distance test of novelty detection (Ramaswamy, Rastogi and Shim, SIGMOD 2000).

use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// The nearest neighbour whose distance is tested.
pub const K: usize = 5;
/// Reference rows kept at most.
pub const REFERENCE_ROWS: usize = 2000;
/// Share of the training rows inside `max_distance`.
const DISTANCE_QUANTILE: f64 = 0.99;
/// The per-input range: this share of the rows is below the low end, and above the high end.
const RANGE_TAIL: f64 = 0.005;

/// The training support of a network, as the model file stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Support {
    /// Per input, in the order of `input_names`: the 0.5th and 99.5th percentiles of the
    /// training rows, in the input's unit.
    pub ranges: Vec<[f64; 2]>,
    /// The reference rows, standardized, rounded to 0.001.
    pub reference: Vec<Vec<f64>>,
    /// The distance to the `k`-th nearest reference row within which a point is in support.
    pub max_distance: f64,
    /// Which nearest reference row's distance is tested.
    pub k: usize,
}

/// Where a point lies with respect to the training support.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupportCheck {
    /// Inside the ranges and close enough to the reference rows.
    pub in_support: bool,
    /// The inputs outside their training range, by name.
    pub outside_ranges: Vec<String>,
    /// The standardized distance to the `k`-th nearest reference row.
    pub distance: f64,
    /// The support's `max_distance`.
    pub max_distance: f64,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The `k`-th smallest distance from `row` to the reference rows, leaving out the reference row
/// `skip`.
fn kth_distance(reference: &[Vec<f64>], row: &[f64], k: usize, skip: Option<usize>) -> f64 {
    let mut nearest = vec![f64::INFINITY; k];
    for (j, other) in reference.iter().enumerate() {
        if Some(j) == skip {
            continue;
        }
        let d2: f64 = other.iter().zip(row).map(|(a, b)| (a - b) * (a - b)).sum();
        if d2 < nearest[k - 1] {
            let at = nearest.partition_point(|v| *v <= d2);
            nearest.insert(at, d2);
            nearest.pop();
        }
    }
    nearest[k - 1].sqrt()
}

impl Support {
    /// The support of the training rows `rows` (raw values) whose standardized matrix (row
    /// major, `d` per row) is `x`; the reference rows are drawn with `seed`.
    pub(super) fn fit(rows: &[Vec<f64>], x: &[f64], d: usize, seed: u64) -> Support {
        use rayon::prelude::*;
        let n = rows.len();
        let ranges = (0..d)
            .map(|j| {
                let mut values: Vec<f64> = rows.iter().map(|row| row[j]).collect();
                values.sort_by(f64::total_cmp);
                [quantile(&values, RANGE_TAIL), quantile(&values, 1.0 - RANGE_TAIL)]
            })
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        order.truncate(REFERENCE_ROWS);
        order.sort_unstable();
        let round = |v: f64| (v * 1000.0).round() / 1000.0;
        let reference: Vec<Vec<f64>> = order
            .iter()
            .map(|&i| x[i * d..(i + 1) * d].iter().map(|v| round(*v)).collect())
            .collect();
        let k = K.min(reference.len().saturating_sub(1)).max(1);
        let mut distances: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                let row: Vec<f64> = x[i * d..(i + 1) * d].iter().map(|v| round(*v)).collect();
                let skip = order.binary_search(&i).ok();
                kth_distance(&reference, &row, k, skip)
            })
            .collect();
        distances.sort_by(f64::total_cmp);
        Support {
            ranges,
            max_distance: quantile(&distances, DISTANCE_QUANTILE),
            reference,
            k,
        }
    }

    /// Where the feature row `row` (raw values, in the order of `names`) lies, with `means` and
    /// `stds` the network's standardization. A row with a non-finite value is out of support.
    pub fn check(&self, row: &[f64], names: &[String], means: &[f64], stds: &[f64]) -> SupportCheck {
        let outside_ranges: Vec<String> = row
            .iter()
            .zip(&self.ranges)
            .zip(names)
            .filter(|((v, [low, high]), _)| !(**v >= *low && **v <= *high))
            .map(|(_, name)| name.clone())
            .collect();
        let standardized: Vec<f64> = row
            .iter()
            .zip(means)
            .zip(stds)
            .map(|((v, m), s)| (v - m) / s)
            .collect();
        let distance = if standardized.iter().all(|v| v.is_finite()) {
            kth_distance(&self.reference, &standardized, self.k, None)
        } else {
            f64::INFINITY
        };
        SupportCheck {
            in_support: outside_ranges.is_empty() && distance <= self.max_distance,
            outside_ranges,
            distance,
            max_distance: self.max_distance,
        }
    }

    /// Checks that the support fits a network with `d` inputs.
    pub(super) fn validate(&self, d: usize) -> Result<(), String> {
        if self.ranges.len() != d {
            return Err(format!(
                "support.ranges has {} entries for {d} inputs",
                self.ranges.len()
            ));
        }
        if self.reference.is_empty() || self.reference.iter().any(|row| row.len() != d) {
            return Err(format!("support.reference must hold rows of {d} values"));
        }
        if self.k == 0 || self.k > self.reference.len() {
            return Err(format!(
                "support.k is {}, with {} reference rows",
                self.k,
                self.reference.len()
            ));
        }
        let finite = self
            .ranges
            .iter()
            .flatten()
            .chain(self.reference.iter().flatten());
        if finite.copied().any(|v| !v.is_finite()) || self.max_distance.is_nan() || self.max_distance < 0.0 {
            return Err("support holds a value that is not a finite number".to_owned());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_among_the_rows_is_in_support_and_a_far_one_is_not() {
        // A 20 × 20 lattice of rows on [0, 1]², standardized by hand.
        let rows: Vec<Vec<f64>> = (0..400)
            .map(|i| vec![(i % 20) as f64 / 19.0, (i / 20) as f64 / 19.0])
            .collect();
        let (means, stds) = (vec![0.5, 0.5], vec![0.3, 0.3]);
        let x: Vec<f64> = rows
            .iter()
            .flat_map(|r| r.iter().zip(&means).zip(&stds).map(|((v, m), s)| (v - m) / s))
            .collect();
        let support = Support::fit(&rows, &x, 2, 0);
        assert_eq!(support.reference.len(), 400);
        assert_eq!(support.k, K);
        support.validate(2).unwrap();
        let names = vec!["a".to_owned(), "b".to_owned()];
        let check = |row: &[f64]| support.check(row, &names, &means, &stds);
        // A training row itself, and a point beside it, are in support.
        assert!(check(&[10.0 / 19.0, 9.0 / 19.0]).in_support);
        assert!(check(&[10.0 / 19.0 + 0.005, 9.0 / 19.0]).in_support);
        assert!(check(&[1.0, 1.0]).outside_ranges.is_empty());
        let corner = check(&[1.2, 1.2]);
        assert!(!corner.in_support, "{corner:?}");
        assert_eq!(corner.outside_ranges, names);
        let out = check(&[0.5, 1.6]);
        assert_eq!(out.outside_ranges, ["b"]);
        assert!(out.distance > support.max_distance);
        assert!(!check(&[0.5, f64::NAN]).in_support);
    }

    #[test]
    fn a_gap_in_the_data_is_out_of_support_inside_the_ranges() {
        // Two clusters: the point between them is within both inputs' ranges but far from rows.
        let rows: Vec<Vec<f64>> = (0..600)
            .map(|i| {
                // Distinct rows along each cluster's diagonal (0 to 0.2 in steps of 1/1500).
                let jitter = (i / 2) as f64 / 1500.0;
                if i % 2 == 0 {
                    vec![jitter, jitter]
                } else {
                    vec![1.0 - jitter, 1.0 - jitter]
                }
            })
            .collect();
        let x: Vec<f64> = rows.iter().flatten().map(|v| (v - 0.5) / 0.5).collect();
        let support = Support::fit(&rows, &x, 2, 3);
        let names = vec!["a".to_owned(), "b".to_owned()];
        let gap = support.check(&[0.5, 0.5], &names, &[0.5, 0.5], &[0.5, 0.5]);
        assert!(gap.outside_ranges.is_empty() && !gap.in_support, "{gap:?}");
        let near = support.check(&[0.05, 0.05], &names, &[0.5, 0.5], &[0.5, 0.5]);
        assert!(near.in_support, "{near:?}");
    }
}
