//! Experiments 3 and 4: DDPG trained at each value of the comfort threshold D or the energy
//! weight β, over seeds, and what the value does to comfort and cooling load.

use std::fmt::Write as _;
use std::path::Path;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{
    evaluate, train_all, Controller, Job, SlotTrace, PAPER_BETA, THRESHOLDS, TIME_SERIES_DAYS, WEIGHTS,
};
use crate::agent::mean_std;
use crate::experiment::{slope, Findings, Settings};
use crate::plot::{bar_chart, histogram_points, line_chart, palette, Bar, Series};
use crate::train::LearnerKind;

/// One point of a sweep (a value of D or β), over its seeds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepPoint {
    /// The swept value.
    pub value: f64,
    /// Mean sensation over the test slots (mean over seeds).
    pub mean_comfort: f64,
    /// Mean |sensation|.
    pub mean_abs_comfort: f64,
    /// Standard deviation of the sensation over the test slots.
    pub comfort_std: f64,
    /// Mean coil cooling load per slot, kWh thermal.
    pub mean_cooling_load_kwh: f64,
    /// HVAC electricity over the test hours, kWh.
    pub hvac_kwh: f64,
    /// Share of slots with |M| > D.
    pub violation_share: f64,
    /// Mean episode reward.
    pub mean_reward: f64,
}

/// What a sweep measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SweepFindings {
    /// `threshold` (D) or `weight` (β).
    pub parameter: String,
    /// One point per value, ascending.
    pub points: Vec<SweepPoint>,
    /// Least-squares slope of the HVAC electricity against the value, kWh per unit.
    pub energy_slope: f64,
    /// Slope of the mean |M| against the value.
    pub abs_comfort_slope: f64,
    /// Slope of the sensation's standard deviation against the value.
    pub comfort_std_slope: f64,
}

/// The slots of one evaluation, with the swept value it ran at.
type ValueTrace = (f64, Vec<SlotTrace>);

/// Trains DDPG for every value and seed, evaluates each, and averages over seeds.
fn sweep(
    settings: &Settings,
    dir: &Path,
    parameter: &str,
    values: &[f64],
    problem_of: impl Fn(f64) -> (f64, f64),
) -> anyhow::Result<(SweepFindings, Vec<ValueTrace>)> {
    let mut jobs = Vec::new();
    for &v in values {
        for &seed in &settings.scale.sweep_seeds {
            let (beta, threshold) = problem_of(v);
            jobs.push(Job {
                agent: LearnerKind::Ddpg,
                seed,
                beta,
                threshold,
                timetable: false,
                realistic: false,
                tuned: false,
                radiant: false,
                taught: false,
                dir: dir.join(format!("policy-{parameter}-{v}-seed{seed}")),
            });
        }
    }
    let trained = train_all(settings, jobs, parameter)?;
    let evaluated = trained
        .into_par_iter()
        .map(|mut t| {
            let (metrics, trace) = evaluate(
                settings,
                t.job.beta,
                t.job.threshold,
                false,
                Controller::Learned(t.agent.as_mut()),
            )?;
            Ok((t.job, metrics, trace))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut points = Vec::new();
    let mut traces = Vec::new();
    let mut csv = format!("{parameter},seed,mean_reward,hvac_kwh,cooling_load_kwh,mean_comfort,mean_abs_comfort,comfort_std,violation_share\n");
    for &v in values {
        let runs: Vec<_> = evaluated
            .iter()
            .filter(|(job, _, _)| (problem_value(parameter, job) - v).abs() < 1e-12)
            .collect();
        let mut acc = [0.0f64; 7];
        for (job, m, trace) in &runs {
            let sensations: Vec<f64> = trace.iter().map(|s| s.sensation).collect();
            let std = mean_std(&sensations).1;
            let cooling = trace.iter().map(|s| s.cooling_load_kwh).sum::<f64>() / trace.len().max(1) as f64;
            let _ = writeln!(
                csv,
                "{v},{},{:.6},{:.4},{:.4},{:.6},{:.6},{:.6},{:.6}",
                job.seed,
                m.mean_reward,
                m.hvac_kwh,
                m.cooling_load_kwh,
                m.mean_comfort,
                m.mean_abs_comfort,
                std,
                m.violation_share
            );
            for (a, x) in acc.iter_mut().zip([
                m.mean_comfort,
                m.mean_abs_comfort,
                std,
                cooling,
                m.hvac_kwh,
                m.violation_share,
                m.mean_reward,
            ]) {
                *a += x / runs.len() as f64;
            }
        }
        points.push(SweepPoint {
            value: v,
            mean_comfort: acc[0],
            mean_abs_comfort: acc[1],
            comfort_std: acc[2],
            mean_cooling_load_kwh: acc[3],
            hvac_kwh: acc[4],
            violation_share: acc[5],
            mean_reward: acc[6],
        });
        // The first seed's slots stand for the value in the distributions and time series.
        if let Some((_, _, trace)) = runs.first() {
            traces.push((v, trace.clone()));
        }
    }
    std::fs::write(dir.join(format!("{parameter}.csv")), csv)?;
    let line = |f: fn(&SweepPoint) -> f64| points.iter().map(|p| (p.value, f(p))).collect::<Vec<_>>();
    Ok((
        SweepFindings {
            parameter: parameter.into(),
            energy_slope: slope(&line(|p| p.hvac_kwh)),
            abs_comfort_slope: slope(&line(|p| p.mean_abs_comfort)),
            comfort_std_slope: slope(&line(|p| p.comfort_std)),
            points,
        },
        traces,
    ))
}

fn problem_value(parameter: &str, job: &Job) -> f64 {
    if parameter == "threshold" {
        job.threshold
    } else {
        job.beta
    }
}

fn sweep_table(f: &SweepFindings, symbol: &str) -> String {
    let mut md = format!(
        "| {symbol} | mean M | mean abs M | std of M | violations | mean cooling load (kWh/slot) | HVAC (kWh) | mean reward |\n\
         |---|---|---|---|---|---|---|---|\n"
    );
    for p in &f.points {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.3} | {:.3} | {:.1} % | {:.2} | {:.0} | {:.2} |",
            p.value,
            p.mean_comfort,
            p.mean_abs_comfort,
            p.comfort_std,
            100.0 * p.violation_share,
            p.mean_cooling_load_kwh,
            p.hvac_kwh,
            p.mean_reward
        );
    }
    md
}

/// Experiment 3: the comfort threshold D.
pub fn threshold(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let (f, traces) = sweep(settings, dir, "threshold", &THRESHOLDS, |d| (PAPER_BETA, d))?;
    let label = |v: f64| format!("D = {v}");
    let labels: Vec<String> = traces.iter().map(|(v, _)| label(*v)).collect();
    let comfort_series: Vec<Series<'_>> = traces
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(i, ((_, t), l))| Series {
            label: l,
            points: histogram_points(&t.iter().map(|s| s.sensation).collect::<Vec<_>>(), -2.0, 2.0, 40),
            color: palette(i),
        })
        .collect();
    line_chart(
        &dir.join("comfort_distribution.png"),
        "Distribution of the comfort value per slot, by threshold D",
        "comfort value M",
        "share of slots",
        &comfort_series,
    )?;
    let max_load = traces
        .iter()
        .flat_map(|(_, t)| t.iter().map(|s| s.cooling_load_kwh))
        .fold(1.0, f64::max);
    let load_series: Vec<Series<'_>> = traces
        .iter()
        .zip(&labels)
        .enumerate()
        .map(|(i, ((_, t), l))| Series {
            label: l,
            points: histogram_points(
                &t.iter().map(|s| s.cooling_load_kwh).collect::<Vec<_>>(),
                0.0,
                max_load,
                30,
            ),
            color: palette(i),
        })
        .collect();
    line_chart(
        &dir.join("cooling_load_distribution.png"),
        "Distribution of the cooling load per slot, by threshold D",
        "cooling load (kWh thermal per slot)",
        "share of slots",
        &load_series,
    )?;
    line_chart(
        &dir.join("comfort_vs_threshold.png"),
        "Mean comfort value against the threshold D",
        "threshold D",
        "comfort value",
        &[
            Series {
                label: "mean M",
                points: f.points.iter().map(|p| (p.value, p.mean_comfort)).collect(),
                color: palette(0),
            },
            Series {
                label: "mean |M|",
                points: f.points.iter().map(|p| (p.value, p.mean_abs_comfort)).collect(),
                color: palette(2),
            },
            Series {
                label: "M = D",
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                color: palette(7),
            },
        ],
    )?;
    bar_chart(
        &dir.join("cooling_load_vs_threshold.png"),
        "Mean cooling load per slot against the threshold D",
        "kWh thermal per slot",
        &f.points
            .iter()
            .enumerate()
            .map(|(i, p)| Bar {
                label: label(p.value),
                value: p.mean_cooling_load_kwh,
                error: None,
                color: palette(i),
            })
            .collect::<Vec<_>>(),
    )?;
    let markdown = format!(
        "DDPG trained for each threshold D (β = {PAPER_BETA}, {} training hours, seeds {:?}), scored on \
         {} test hours.\n\n{}\n\
         ![mean comfort against D](threshold/comfort_vs_threshold.png)\n\n\
         ![comfort distribution](threshold/comfort_distribution.png)\n\n\
         ![mean cooling load against D](threshold/cooling_load_vs_threshold.png)\n\n\
         ![cooling load distribution](threshold/cooling_load_distribution.png)\n\n\
         Slope of the HVAC electricity against D: {:.0} kWh per unit of D; of mean |M|: {:.2}. \
         Data: [`threshold/threshold.csv`](threshold/threshold.csv).\n",
        settings.scale.train_hours,
        settings.scale.sweep_seeds,
        settings.scale.test_hours,
        sweep_table(&f, "D"),
        f.energy_slope,
        f.abs_comfort_slope
    );
    Ok(("Comfort threshold D".into(), markdown, Findings::Threshold(f)))
}

/// Experiment 4: the energy weight β, with D = 0.
pub fn weight(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let (f, traces) = sweep(settings, dir, "weight", &WEIGHTS, |b| (b, 0.0))?;
    let slots = TIME_SERIES_DAYS * 48;
    let labels: Vec<String> = traces.iter().map(|(v, _)| format!("β = {v}")).collect();
    let series = |pick: fn(&SlotTrace) -> f64| -> Vec<Series<'_>> {
        traces
            .iter()
            .zip(&labels)
            .enumerate()
            .map(|(i, ((_, t), l))| Series {
                label: l,
                points: t
                    .iter()
                    .take(slots)
                    .enumerate()
                    .map(|(k, s)| (k as f64 * 0.5, pick(s)))
                    .collect(),
                color: palette(i),
            })
            .collect()
    };
    line_chart(
        &dir.join("comfort_over_time.png"),
        &format!("Comfort value over the first {TIME_SERIES_DAYS} test days, by energy weight β (D = 0)"),
        "hours",
        "comfort value M",
        &series(|s| s.sensation),
    )?;
    line_chart(
        &dir.join("cooling_load_over_time.png"),
        &format!("Cooling load over the first {TIME_SERIES_DAYS} test days, by energy weight β (D = 0)"),
        "hours",
        "cooling load (kWh thermal per slot)",
        &series(|s| s.cooling_load_kwh),
    )?;
    let mut csv = String::from("beta,slot,sensation,cooling_load_kwh,hvac_kwh,occupied\n");
    for (v, t) in &traces {
        for (k, s) in t.iter().take(slots).enumerate() {
            let _ = writeln!(
                csv,
                "{v},{k},{:.5},{:.5},{:.5},{}",
                s.sensation, s.cooling_load_kwh, s.hvac_kwh, s.occupied
            );
        }
    }
    std::fs::write(dir.join("weight_time_series.csv"), csv)?;
    let markdown = format!(
        "DDPG trained for each energy weight β with D = 0 ({} training hours, seeds {:?}), scored on {} \
         test hours.\n\n{}\n\
         ![comfort over time](weight/comfort_over_time.png)\n\n\
         ![cooling load over time](weight/cooling_load_over_time.png)\n\n\
         Slope of the HVAC electricity against β: {:.0} kWh per unit of β; of the standard deviation of \
         M: {:.2}. Data: [`weight/weight.csv`](weight/weight.csv), \
         [`weight/weight_time_series.csv`](weight/weight_time_series.csv).\n",
        settings.scale.train_hours,
        settings.scale.sweep_seeds,
        settings.scale.test_hours,
        sweep_table(&f, "β"),
        f.energy_slope,
        f.comfort_std_slope
    );
    Ok(("Energy weight β".into(), markdown, Findings::Weight(f)))
}
