//! `REPORT.md`: every section, and the paper's claims beside what we measured. The trend checks
//! that CI asserts at the quick scale are computed here too.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::baselines::BaselinesFindings;
use super::comfort::PAPER_MSE;
use super::control::{MethodsFindings, SweepFindings};
use super::{Findings, Section, Settings};

/// One claim of the paper, with our figure.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Claim {
    /// The claim.
    pub claim: String,
    /// The paper's figure.
    pub paper: String,
    /// Ours.
    pub ours: String,
    /// Whether it holds here (`None`: not measured in this run).
    pub holds: Option<bool>,
}

/// A trend that must hold at any scale (CI asserts these at the quick scale).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrendCheck {
    /// What is checked.
    pub trend: String,
    /// The measured figure behind it.
    pub measured: String,
    /// Whether it holds.
    pub holds: bool,
}

/// Text for a markdown table cell: a `|` would end the cell.
fn cell(text: &str) -> String {
    text.replace('|', "\\|")
}

/// A section as it appears in a report (and alone in `section.md`).
pub fn section_markdown(section: &Section) -> String {
    format!(
        "## {}\n\n{}\n_Command: `{}`; seed {}; weather {}; run time {:.0} s._\n",
        section.title, section.markdown, section.command, section.seed, section.weather, section.seconds
    )
}

fn find<'a, T>(findings: &'a [Findings], pick: impl Fn(&'a Findings) -> Option<&'a T>) -> Option<&'a T> {
    findings.iter().find_map(pick)
}

fn methods(findings: &[Findings]) -> Option<&MethodsFindings> {
    find(findings, |f| match f {
        Findings::Methods(m) => Some(m),
        _ => None,
    })
}

fn baselines(findings: &[Findings]) -> Option<&BaselinesFindings> {
    find(findings, |f| match f {
        Findings::Baselines(b) => Some(b),
        _ => None,
    })
}

fn sweep(findings: &[Findings], threshold: bool) -> Option<&SweepFindings> {
    find(findings, |f| match f {
        Findings::Threshold(s) if threshold => Some(s),
        Findings::Weight(s) if !threshold => Some(s),
        _ => None,
    })
}

/// The trends CI asserts: energy falls as D grows and as β grows, mean |M| follows D, and DDPG's
/// reward is above the fixed rule's. Only those whose experiments ran are returned.
pub fn trend_checks(findings: &[Findings]) -> Vec<TrendCheck> {
    let mut checks = Vec::new();
    if let Some(t) = sweep(findings, true) {
        checks.push(TrendCheck {
            trend: "HVAC electricity falls as the threshold D grows".into(),
            measured: format!("slope {:.1} kWh per unit of D", t.energy_slope),
            holds: t.energy_slope < 0.0,
        });
        checks.push(TrendCheck {
            trend: "mean |M| follows D".into(),
            measured: format!(
                "slope {:.2}; {}",
                t.abs_comfort_slope,
                t.points
                    .iter()
                    .map(|p| format!("D {} → {:.2}", p.value, p.mean_abs_comfort))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            holds: t.abs_comfort_slope > 0.0,
        });
    }
    if let Some(w) = sweep(findings, false) {
        checks.push(TrendCheck {
            trend: "HVAC electricity falls as the energy weight β grows".into(),
            measured: format!("slope {:.1} kWh per unit of β", w.energy_slope),
            holds: w.energy_slope < 0.0,
        });
    }
    if let Some(m) = methods(findings) {
        if let (Some(d), Some(f)) = (m.row("ddpg"), m.row("fixed")) {
            checks.push(TrendCheck {
                trend: "DDPG's mean reward is above the fixed rule's".into(),
                measured: format!("{:.2} against {:.2} per day", d.mean_reward.0, f.mean_reward.0),
                holds: d.mean_reward.0 > f.mean_reward.0,
            });
        }
    }
    checks
}

/// The paper's claims, each with our figure and whether it holds.
pub fn claims(findings: &[Findings]) -> Vec<Claim> {
    let mut claims = Vec::new();
    let paper = |m: &str| PAPER_MSE.iter().find(|(n, _)| *n == m).map_or(f64::NAN, |p| p.1);
    if let Some(Findings::Comfort(c)) = findings.iter().find(|f| matches!(f, Findings::Comfort(_))) {
        for split in ["random", "building"] {
            let Some(net) = c.mse(split, "bayesian_net") else {
                continue;
            };
            let others: Vec<(&str, f64)> = ["linear", "svr", "gpr", "ensemble"]
                .iter()
                .filter_map(|m| c.mse(split, m).map(|v| (*m, v)))
                .collect();
            let best = others
                .iter()
                .copied()
                .fold(("", f64::INFINITY), |b, o| if o.1 < b.1 { o } else { b });
            claims.push(Claim {
                claim: format!("the network predicts comfort better than the four baselines ({split} split)"),
                paper: format!(
                    "MSE {:.4} vs {:.4}, {:.4}, {:.4}, {:.4}",
                    paper("bayesian_net"),
                    paper("linear"),
                    paper("svr"),
                    paper("gpr"),
                    paper("ensemble")
                ),
                ours: format!(
                    "MSE {net:.4} vs {}",
                    others
                        .iter()
                        .map(|(m, v)| format!("{m} {v:.4}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ) + &format!(" (best baseline: {})", best.0),
                holds: Some(net < best.1),
            });
        }
    }
    let methods = methods(findings);
    if let Some(m) = methods {
        if let Some(d) = m.row("ddpg") {
            let learners: Vec<_> = ["qlearning", "sarsa", "dqn"]
                .iter()
                .filter_map(|n| m.row(n))
                .collect();
            let d_final = d.final_training_reward.map_or(f64::NAN, |v| v.0);
            let d_settle = d.settling_episode.map_or(f64::NAN, |v| v.0);
            let higher = learners
                .iter()
                .all(|r| r.final_training_reward.is_some_and(|v| d_final > v.0));
            let faster = learners
                .iter()
                .all(|r| r.settling_episode.is_some_and(|v| d_settle <= v.0));
            claims.push(Claim {
                claim: "DDPG converges, faster and higher than Q-learning, SARSA and DQN".into(),
                paper: "figure 7: DDPG settles within ~100 episodes at the highest reward".into(),
                ours: format!(
                    "final training reward (100-episode average) {}; settling episode {}",
                    std::iter::once(d)
                        .chain(learners.iter().copied())
                        .map(|r| format!(
                            "{} {:.2}",
                            r.agent,
                            r.final_training_reward.map_or(f64::NAN, |v| v.0)
                        ))
                        .collect::<Vec<_>>()
                        .join(", "),
                    std::iter::once(d)
                        .chain(learners.iter().copied())
                        .map(|r| format!("{} {:.0}", r.agent, r.settling_episode.map_or(f64::NAN, |v| v.0)))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                holds: Some(higher && faster),
            });
        }
    }
    if let Some(t) = sweep(findings, true) {
        let close = t
            .points
            .iter()
            .all(|p| (p.mean_abs_comfort - p.value).abs() <= 0.25);
        claims.push(Claim {
            claim: "the mean comfort value stays close to the threshold D, and a larger D uses less energy"
                .into(),
            paper: "figure 8: mean comfort tracks D; cooling load falls as D grows".into(),
            ours: format!(
                "mean |M| {}; HVAC slope {:.0} kWh per unit of D",
                t.points
                    .iter()
                    .map(|p| format!("{:.2} at D {}", p.mean_abs_comfort, p.value))
                    .collect::<Vec<_>>()
                    .join(", "),
                t.energy_slope
            ),
            holds: Some(close && t.energy_slope < 0.0),
        });
    }
    if let Some(w) = sweep(findings, false) {
        claims.push(Claim {
            claim: "a larger energy weight β uses less energy and lets comfort vary more".into(),
            paper: "figure 9: cooling load falls and comfort swings widen as β grows".into(),
            ours: format!(
                "HVAC {}; std of M {}",
                w.points
                    .iter()
                    .map(|p| format!("{:.0} kWh at β {}", p.hvac_kwh, p.value))
                    .collect::<Vec<_>>()
                    .join(", "),
                w.points
                    .iter()
                    .map(|p| format!("{:.2}", p.comfort_std))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            holds: Some(w.energy_slope < 0.0 && w.comfort_std_slope > 0.0),
        });
    }
    if let Some(m) = methods {
        if let Some(d) = m.row("ddpg") {
            let others: Vec<_> = ["qlearning", "sarsa", "dqn", "fixed"]
                .iter()
                .filter_map(|n| m.row(n))
                .collect();
            let less_energy = others.iter().all(|r| d.hvac_kwh.0 < r.hvac_kwh.0);
            let better_comfort = others
                .iter()
                .all(|r| d.violation_share.0 <= r.violation_share.0 + 0.02);
            claims.push(Claim {
                claim: "DDPG uses less energy than the baselines with better comfort".into(),
                paper: "table 4: lowest cooling load and comfort within the threshold".into(),
                ours: format!(
                    "HVAC {}; violations {} (gap to the oracle closed: {:.0} %)",
                    std::iter::once(d)
                        .chain(others.iter().copied())
                        .map(|r| format!("{} {:.0} kWh", r.agent, r.hvac_kwh.0))
                        .collect::<Vec<_>>()
                        .join(", "),
                    std::iter::once(d)
                        .chain(others.iter().copied())
                        .map(|r| format!("{} {:.1} %", r.agent, 100.0 * r.violation_share.0))
                        .collect::<Vec<_>>()
                        .join(", "),
                    100.0 * m.ddpg_gap_closed
                ) + &[
                    (
                        super::control::TIMETABLE_DDPG,
                        "with the hour and occupancy features",
                    ),
                    (super::control::TUNED_DDPG, "with them and the tuned settings"),
                ]
                .iter()
                .filter_map(|(name, what)| {
                    m.row(name).map(|t| {
                        format!(
                            "; {what}: {:.0} kWh, violations {:.1} %, gap closed {:.0} %",
                            t.hvac_kwh.0,
                            100.0 * t.violation_share.0,
                            100.0 * m.gap_closed(&t.agent).unwrap_or(f64::NAN)
                        )
                    })
                })
                .collect::<String>(),
                holds: Some(less_energy && better_comfort),
            });
        }
    }
    if let Some(t) = find(findings, |f| match f {
        Findings::Transfer(t) => t.kept_share.is_some().then_some(t),
        _ => None,
    }) {
        let arms = [
            ("", t.kept_share),
            ("from the mpc's demonstrations: ", t.ddpgfd_kept_share),
        ];
        let kept: Vec<_> = arms
            .iter()
            .filter_map(|(arm, kept)| {
                kept.map(|(transferred, tuned)| {
                    let text = format!(
                        "{arm}{:.0} % as transferred, {:.0} % after fine-tuning",
                        100.0 * transferred,
                        100.0 * tuned
                    );
                    (text, transferred >= 0.8 && tuned >= 0.95)
                })
            })
            .collect();
        claims.push(Claim {
            claim: "DDPG trained on the calibrated RC model keeps its saving in EnergyPlus".into(),
            paper: "not in the paper (goal: 80 % as transferred, 95 % after fine-tuning)".into(),
            ours: format!(
                "{} (section \"Transfer\")",
                kept.iter()
                    .map(|(text, _)| text.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            holds: Some(kept.iter().any(|(_, holds)| *holds)),
        });
    }
    claims
}

/// `REPORT.md` for a set of sections and their findings.
pub fn report_markdown(settings: &Settings, sections: &[Section], findings: &[Findings]) -> String {
    let mut md = String::from("# setpoint: the paper's evaluation, reproduced\n\n");
    let total: f64 = sections.iter().map(|s| s.seconds).sum();
    let _ = writeln!(
        md,
        "Scale `{}` ({} training hours per agent on the paper's problem, {} test hours; the sections \
         on the realistic problem state their own training hours), weather {}, comfort model Φ `{}`, \
         seed {}; {} experiments in {:.0} s. Each section ends with the command that regenerates it; \
         `setpoint experiment all` runs them all.\n",
        settings.scale.name,
        settings.scale.train_hours,
        settings.scale.test_hours,
        settings.weather_label(),
        settings.comfort.name(),
        settings.seed,
        sections.len(),
        total,
    );
    md.push_str(
        "## The paper's claims, side by side\n\n| claim | paper | ours | holds |\n|---|---|---|---|\n",
    );
    for c in claims(findings) {
        let holds = match c.holds {
            Some(true) => "yes",
            Some(false) => "no",
            None => "not measured",
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {holds} |",
            cell(&c.claim),
            cell(&c.paper),
            cell(&c.ours)
        );
    }
    md.push_str("\n### Trend checks (asserted in CI at the quick scale)\n\n| trend | measured | holds |\n|---|---|---|\n");
    for t in trend_checks(findings) {
        let _ = writeln!(
            md,
            "| {} | {} | {} |",
            t.trend,
            t.measured,
            if t.holds { "yes" } else { "no" }
        );
    }
    if let Some(b) = baselines(findings) {
        md.push_str(
            "\n### Beside them: the realistic problem\n\nThe paper's table counts comfort in every slot against one \
             fixed rule. On the realistic problem (comfort in occupied slots, every learner with the hour and \
             occupancy features) against the best constant rule tuned on training days and an oracle that no \
             controller beats on any test day (section \"Baselines a building engineer would use\"):\n\n\
             | goal | measured | holds |\n|---|---|---|\n",
        );
        for g in &b.goals {
            let _ = writeln!(
                md,
                "| {} | {} | {} |",
                cell(&g.goal),
                cell(&g.measured),
                if g.holds { "yes" } else { "no" }
            );
        }
    }
    md.push('\n');
    for s in sections {
        md.push_str(&section_markdown(s));
        md.push('\n');
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::transfer::TransferFindings;

    fn transfer_claim(kept: Option<(f64, f64)>, ddpgfd: Option<(f64, f64)>) -> Option<Claim> {
        let findings = [Findings::Transfer(TransferFindings {
            kept_share: kept,
            ddpgfd_kept_share: ddpgfd,
            ..TransferFindings::default()
        })];
        claims(&findings)
            .into_iter()
            .find(|c| c.claim.contains("EnergyPlus"))
    }

    #[test]
    fn the_transfer_claim_holds_when_either_learner_keeps_both_shares() {
        let claim = transfer_claim(Some((0.83, 0.83)), Some((0.84, 0.96))).unwrap();
        assert_eq!(
            claim.ours,
            "83 % as transferred, 83 % after fine-tuning; from the mpc's demonstrations: 84 % as \
             transferred, 96 % after fine-tuning (section \"Transfer\")"
        );
        assert_eq!(claim.holds, Some(true));
        // Fine-tuning short of 95 %, or the transferred share short of 80 %, does not hold.
        let short = transfer_claim(Some((0.83, 0.83)), Some((0.79, 0.96))).unwrap();
        assert_eq!(short.holds, Some(false));
        // The findings of a run before the `ddpgfd` row read as they did.
        let earlier = transfer_claim(Some((0.83, 0.83)), None).unwrap();
        assert_eq!(
            earlier.ours,
            "83 % as transferred, 83 % after fine-tuning (section \"Transfer\")"
        );
        assert_eq!(earlier.holds, Some(false));
        assert!(transfer_claim(None, None).is_none());
    }
}
