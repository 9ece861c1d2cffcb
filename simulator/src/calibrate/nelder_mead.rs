//! The Nelder–Mead simplex minimizer (Nelder & Mead, 1965, with the standard coefficients of
//! Lagarias et al., 1998: reflection 1, expansion 2, contraction ½, shrink ½), for the few
//! parameters of a calibration, whose objective (a simulation) has no gradient.

/// The best point found and what it cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The point.
    pub x: Vec<f64>,
    /// The objective there.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// Minimizes `f` from `start`, with an initial simplex of `step` along each axis, until the
/// simplex's values differ by less than `tolerance` or `max_evaluations` is spent.
pub fn minimize(
    mut f: impl FnMut(&[f64]) -> f64,
    start: &[f64],
    step: f64,
    tolerance: f64,
    max_evaluations: usize,
) -> Minimum {
    let n = start.len();
    let evaluations = std::cell::Cell::new(0);
    let mut eval = |x: &[f64]| {
        evaluations.set(evaluations.get() + 1);
        let v = f(x);
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    };
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(n + 1);
    simplex.push((start.to_vec(), eval(start)));
    for i in 0..n {
        let mut x = start.to_vec();
        x[i] += step;
        let v = eval(&x);
        simplex.push((x, v));
    }
    let point = |base: &[f64], toward: &[f64], t: f64| -> Vec<f64> {
        base.iter().zip(toward).map(|(b, c)| b + t * (c - b)).collect()
    };
    while evaluations.get() < max_evaluations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[n].1);
        if (worst - best).abs() <= tolerance * (1.0 + best.abs()) {
            break;
        }
        let mut centroid = vec![0.0; n];
        for (x, _) in &simplex[..n] {
            for (c, xi) in centroid.iter_mut().zip(x) {
                *c += xi / n as f64;
            }
        }
        let worst_x = simplex[n].0.clone();
        let reflected = point(&centroid, &worst_x, -1.0);
        let fr = eval(&reflected);
        if fr < best {
            let expanded = point(&centroid, &worst_x, -2.0);
            let fe = eval(&expanded);
            simplex[n] = if fe < fr { (expanded, fe) } else { (reflected, fr) };
            continue;
        }
        if fr < simplex[n - 1].1 {
            simplex[n] = (reflected, fr);
            continue;
        }
        // Contract toward the better of the reflected and the worst point.
        let (contracted, fc) = if fr < worst {
            let x = point(&centroid, &worst_x, -0.5);
            let v = eval(&x);
            (x, v)
        } else {
            let x = point(&centroid, &worst_x, 0.5);
            let v = eval(&x);
            (x, v)
        };
        if fc < worst.min(fr) {
            simplex[n] = (contracted, fc);
            continue;
        }
        let best_x = simplex[0].0.clone();
        for vertex in simplex.iter_mut().skip(1) {
            let x = point(&best_x, &vertex.0, 0.5);
            let v = eval(&x);
            *vertex = (x, v);
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, value) = simplex.swap_remove(0);
    Minimum {
        x,
        value,
        evaluations: evaluations.get(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_finds_the_minimum_of_the_rosenbrock_valley() {
        let rosenbrock = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let m = minimize(rosenbrock, &[-1.2, 1.0], 0.5, 1e-14, 5_000);
        assert!(
            (m.x[0] - 1.0).abs() < 1e-3 && (m.x[1] - 1.0).abs() < 1e-3,
            "{m:?}"
        );
        assert!(m.evaluations < 5_000);
    }

    #[test]
    fn it_fits_a_shifted_quadratic_in_five_dimensions_within_budget() {
        let target = [0.3, -0.7, 1.1, 0.0, -0.2];
        let f = |x: &[f64]| x.iter().zip(&target).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
        let m = minimize(f, &[0.0; 5], 0.3, 1e-16, 3_000);
        assert!(m.value < 1e-8, "{m:?}");
        // A budget is a hard limit (give or take one iteration's evaluations).
        let capped = minimize(f, &[0.0; 5], 0.3, 0.0, 40);
        assert!(capped.evaluations <= 40 + 5, "{}", capped.evaluations);
    }

    #[test]
    fn a_nan_objective_counts_as_infinitely_bad() {
        let f = |x: &[f64]| {
            if x[0] < 0.0 {
                f64::NAN
            } else {
                (x[0] - 2.0).powi(2)
            }
        };
        let m = minimize(f, &[0.5], 0.5, 1e-12, 500);
        assert!((m.x[0] - 2.0).abs() < 1e-4, "{m:?}");
    }
}
