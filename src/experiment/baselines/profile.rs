//! The mean test day of each controller: HVAC electricity, reward and the sensation of the
//! comfort-counted slots by hour of day (`day_profile.csv`, `day_energy.png`,
//! `day_sensation.png`), and where in the day the oracle's margin over DDPG lies.

use std::fmt::Write as _;
use std::path::Path;

use super::{Day, Run};
use crate::plot::{line_chart, palette, Series};

/// Hours in a day.
const HOURS: usize = 24;

/// The controllers the plots show: the two tuned rules, DDPG and the oracle.
const PLOTTED: [&str; 4] = ["best-fixed", "setback", "ddpg", "oracle"];

/// A controller's mean test day, hour by hour.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct DayProfile {
    /// HVAC electricity per hour of day, kWh, averaged over the test days.
    pub kwh: [f64; HOURS],
    /// Reward per hour of day, averaged over the test days.
    pub reward: [f64; HOURS],
    /// Mean sensation M of the comfort-counted slots starting in each hour (NaN where none counts).
    pub sensation: [f64; HOURS],
}

impl DayProfile {
    /// The mean day of `days`.
    pub(super) fn of(days: &[Day]) -> Self {
        let mut kwh = [0.0; HOURS];
        let mut reward = [0.0; HOURS];
        let mut sum_m = [0.0; HOURS];
        let mut counted = [0usize; HOURS];
        for outcome in days.iter().flat_map(|d| &d.outcomes) {
            let h = (outcome.hour_of_day() as usize).min(HOURS - 1);
            kwh[h] += outcome.report.hvac_kwh;
            reward[h] += outcome.reward;
            if outcome.comfort_counted {
                sum_m[h] += outcome.sensation;
                counted[h] += 1;
            }
        }
        let n = days.len().max(1) as f64;
        Self {
            kwh: kwh.map(|v| v / n),
            reward: reward.map(|v| v / n),
            sensation: std::array::from_fn(|h| {
                if counted[h] > 0 {
                    sum_m[h] / counted[h] as f64
                } else {
                    f64::NAN
                }
            }),
        }
    }

    /// The hour-by-hour mean of several profiles (a learner's seeds).
    fn mean(profiles: &[&DayProfile]) -> Self {
        let n = profiles.len().max(1) as f64;
        let avg = |f: fn(&DayProfile) -> &[f64; HOURS]| -> [f64; HOURS] {
            std::array::from_fn(|h| profiles.iter().map(|p| f(p)[h]).sum::<f64>() / n)
        };
        Self {
            kwh: avg(|p| &p.kwh),
            reward: avg(|p| &p.reward),
            sensation: avg(|p| &p.sensation),
        }
    }
}

/// Each controller's mean day, in the order of `runs`, a learner's seeds averaged.
pub(super) fn by_controller(runs: &[Run]) -> Vec<(&'static str, DayProfile)> {
    let mut names: Vec<&'static str> = Vec::new();
    for r in runs {
        if !names.contains(&r.name) {
            names.push(r.name);
        }
    }
    names
        .into_iter()
        .map(|name| {
            let of: Vec<&DayProfile> = runs
                .iter()
                .filter(|r| r.name == name)
                .map(|r| &r.profile)
                .collect();
            (name, DayProfile::mean(&of))
        })
        .collect()
}

/// Writes `day_profile.csv` and the two plots of each controller's mean day ([`by_controller`])
/// into `dir`.
pub(super) fn write(
    dir: &Path,
    profiles: &[(&'static str, DayProfile)],
    threshold: f64,
) -> anyhow::Result<()> {
    let mut csv = String::from("hour");
    for (name, _) in profiles {
        let _ = write!(csv, ",{name}_kwh,{name}_reward,{name}_sensation");
    }
    csv.push('\n');
    for h in 0..HOURS {
        let _ = write!(csv, "{h}");
        for (_, p) in profiles {
            let m = if p.sensation[h].is_finite() {
                format!("{:.4}", p.sensation[h])
            } else {
                String::new()
            };
            let _ = write!(csv, ",{:.4},{:.5},{m}", p.kwh[h], p.reward[h]);
        }
        csv.push('\n');
    }
    std::fs::write(dir.join("day_profile.csv"), csv)?;

    let plotted: Vec<(usize, &(&'static str, DayProfile))> = profiles
        .iter()
        .filter(|(name, _)| PLOTTED.contains(name))
        .enumerate()
        .collect();
    let series = |value: fn(&DayProfile, usize) -> f64| -> Vec<Series<'_>> {
        plotted
            .iter()
            .map(|(i, (name, p))| Series {
                label: name,
                points: (0..HOURS)
                    .map(|h| (h as f64, value(p, h)))
                    .filter(|(_, y)| y.is_finite())
                    .collect(),
                color: palette(*i),
            })
            .collect()
    };
    line_chart(
        &dir.join("day_energy.png"),
        "HVAC electricity of the mean test day",
        "hour of day (start of the hour)",
        "kWh in the hour",
        &series(|p, h| p.kwh[h]),
    )?;
    let mut comfort = series(|p, h| p.sensation[h]);
    comfort.push(Series {
        label: "D",
        points: vec![(0.0, threshold), ((HOURS - 1) as f64, threshold)],
        color: palette(plotted.len()),
    });
    line_chart(
        &dir.join("day_sensation.png"),
        "Sensation M of the occupied slots, mean test day",
        "hour of day (start of the hour)",
        "mean M under Φ",
        &comfort,
    )?;
    Ok(())
}

/// Where in the day the oracle's margin over DDPG (seeds averaged) lies: the paragraph of the
/// report's section, or `None` when either is missing. The day splits at the end of the first
/// hour in which comfort counts: before it, the start (the HVAC switched on ahead of the first
/// arrivals, and their first hour), whose hours trade against each other (energy spent earlier
/// buys a better first hour), so they are summed before they are ranked; after it, the hours of
/// holding the room.
pub(super) fn gap_by_hour(profiles: &[(&'static str, DayProfile)], threshold: f64) -> Option<String> {
    let get = |name: &str| profiles.iter().find(|(n, _)| *n == name).map(|(_, p)| p);
    let (ddpg, oracle) = (get("ddpg")?, get("oracle")?);
    let margin: Vec<f64> = (0..HOURS).map(|h| oracle.reward[h] - ddpg.reward[h]).collect();
    let total: f64 = margin.iter().sum();
    let first = (0..HOURS).find(|&h| oracle.sensation[h].is_finite() || ddpg.sensation[h].is_finite())?;
    let start: f64 = margin[..=first].iter().sum();
    let mut rest: Vec<(usize, f64)> = (first + 1..HOURS).map(|h| (h, margin[h])).collect();
    rest.sort_by(|a, b| b.1.total_cmp(&a.1));
    let top: Vec<String> = rest
        .iter()
        .filter(|(_, m)| *m > 0.0)
        .take(3)
        .map(|(h, m)| format!("{h}–{} h ({m:+.3})", h + 1))
        .collect();
    let most = if top.is_empty() {
        String::new()
    } else {
        format!(", most in {}", top.join(", "))
    };
    let mean_m = |p: &DayProfile| {
        let v: Vec<f64> = p.sensation.iter().copied().filter(|m| m.is_finite()).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let kwh = |p: &DayProfile| p.kwh.iter().sum::<f64>();
    Some(format!(
        "The mean test day ([`baselines/day_energy.png`](baselines/day_energy.png), \
         [`baselines/day_sensation.png`](baselines/day_sensation.png), data \
         [`baselines/day_profile.csv`](baselines/day_profile.csv)) shows where the oracle's margin over \
         DDPG ({total:.3} per day, seeds averaged) comes from: {start:+.3} in the start of the day, \
         0–{} h (the HVAC switched on before the first arrivals, and their first hour, summed: energy \
         spent earlier buys a better first hour), and {:+.3} in holding the room after it{most}. DDPG \
         uses {:.1} kWh a day against the oracle's {:.1}, and holds the occupied room at a mean M of \
         {:.2} by hour against the oracle's {:.2} (D = {threshold}).\n",
        first + 1,
        total - start,
        kwh(ddpg),
        kwh(oracle),
        mean_m(ddpg),
        mean_m(oracle),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(reward: impl Fn(usize) -> f64, sensation: f64) -> DayProfile {
        DayProfile {
            kwh: [1.0; HOURS],
            reward: std::array::from_fn(reward),
            sensation: std::array::from_fn(|h| if (7..22).contains(&h) { sensation } else { f64::NAN }),
        }
    }

    /// An earlier start that the first hour pays back counts as the start's net margin, not as
    /// the first hour's; the margin after it is ranked by hour.
    #[test]
    fn the_start_of_the_day_is_netted_and_the_rest_ranked() {
        let ddpg = profile(|_| -0.2, 0.46);
        let oracle = profile(
            |h| match h {
                6 => -0.28,
                7 => -0.12,
                12 => -0.15,
                _ => -0.19,
            },
            0.49,
        );
        let text = gap_by_hour(&[("ddpg", ddpg), ("oracle", oracle)], 0.5).unwrap();
        // 0.01 in each of 21 hours, −0.08 at 6 h, +0.08 at 7 h, +0.05 at 12 h.
        assert!(text.contains("(0.260 per day"), "{text}");
        assert!(text.contains("+0.060 in the start of the day, 0–8 h"), "{text}");
        assert!(
            text.contains("+0.200 in holding the room after it, most in 12–13 h (+0.050)"),
            "{text}"
        );
        assert!(
            text.contains("mean M of 0.46 by hour against the oracle's 0.49"),
            "{text}"
        );
        assert_eq!(gap_by_hour(&[("oracle", profile(|_| 0.0, 0.4))], 0.5), None);
    }
}
