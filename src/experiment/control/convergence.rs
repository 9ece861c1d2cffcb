//! Experiment 2: DDPG's episode reward and its moving average over training.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{
    enumerate, moving_average, settling_episode, train_all, Job, MOVING_AVERAGE, PAPER_BETA, PAPER_THRESHOLD,
};
use crate::agent::mean_std;
use crate::experiment::{Findings, Settings};
use crate::plot::{line_chart, palette, Series};
use crate::train::{EpisodeRecord, LearnerKind};

/// What the convergence experiment measured.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ConvergenceFindings {
    /// Training episodes.
    pub episodes: usize,
    /// Mean return of the first 10 % of episodes.
    pub early_return: f64,
    /// The 100-episode moving average at the end.
    pub final_moving_average: f64,
    /// Episode from which the moving average stays within 5 % of its range of the final value.
    pub settling_episode: usize,
    /// Training wall time, s.
    pub train_seconds: f64,
}

pub(super) fn curve_findings(curve: &[EpisodeRecord], seconds: f64) -> ConvergenceFindings {
    let returns: Vec<f64> = curve.iter().map(|r| r.episode_return).collect();
    let moving = moving_average(&returns, MOVING_AVERAGE);
    let early = (returns.len() / 10).max(1).min(returns.len());
    ConvergenceFindings {
        episodes: returns.len(),
        early_return: mean_std(&returns[..early]).0,
        final_moving_average: moving.last().copied().unwrap_or(f64::NAN),
        settling_episode: settling_episode(&moving),
        train_seconds: seconds,
    }
}

/// Experiment 2: DDPG's episode reward and its 100-episode moving average over training.
pub fn convergence(settings: &Settings, dir: &Path) -> anyhow::Result<(String, String, Findings)> {
    let job = Job {
        agent: LearnerKind::Ddpg,
        seed: settings.seed,
        beta: PAPER_BETA,
        threshold: PAPER_THRESHOLD,
        timetable: false,
        realistic: false,
        tuned: false,
        radiant: false,
        taught: false,
        dir: dir.join("policy-ddpg"),
    };
    let trained = train_all(settings, vec![job], "convergence")?
        .pop()
        .expect("one run");
    let returns: Vec<f64> = trained.curve.iter().map(|r| r.episode_return).collect();
    let moving = moving_average(&returns, MOVING_AVERAGE);
    let mut csv = String::from("episode,episode_return,moving_average_100\n");
    for (i, (r, m)) in returns.iter().zip(&moving).enumerate() {
        let _ = writeln!(csv, "{},{r:.6},{m:.6}", i + 1);
    }
    std::fs::write(dir.join("convergence.csv"), csv)?;
    line_chart(
        &dir.join("convergence.png"),
        "DDPG: episode reward during training",
        "episode",
        "reward per episode",
        &[
            Series {
                label: "episode reward",
                points: enumerate(&returns),
                color: palette(7),
            },
            Series {
                label: "100-episode moving average",
                points: enumerate(&moving),
                color: palette(1),
            },
        ],
    )?;
    let f = curve_findings(&trained.curve, trained.seconds);
    let markdown = format!(
        "DDPG with the paper's settings (β = {PAPER_BETA}, D = {PAPER_THRESHOLD}), {} training hours \
         ({} episodes of 48 slots), seed {}, trained in {:.0} s.\n\n\
         ![DDPG convergence](convergence/convergence.png)\n\n\
         The first 10 % of episodes average {:.2}; the 100-episode moving average ends at {:.2} and \
         stays within 5 % of its range from episode {} on. Data: \
         [`convergence/convergence.csv`](convergence/convergence.csv).\n",
        settings.scale.train_hours,
        f.episodes,
        settings.seed,
        f.train_seconds,
        f.early_return,
        f.final_moving_average,
        f.settling_episode
    );
    Ok(("Convergence of DDPG".into(), markdown, Findings::Convergence(f)))
}
